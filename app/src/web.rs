//! The workbench in the browser (`wasm32-unknown-unknown`): the same [`Workbench`] on a
//! canvas of `web/index.html`, with the shipped networks embedded and the planners
//! single-threaded. Built by `scripts/web-build.sh`; served and checked in headless
//! Chromium by `scripts/web-check.sh`.
//!
//! `index.html?plan=vpsto` (or `ilqr`) runs that expert once the page is up, so that a
//! link can show a result, and so that the browser test covers the web's planner path.

use crate::gui::{Workbench, viewport};
use craneplan::Model;
use craneplan::planning::Planner;
use std::sync::Arc;
use wasm_bindgen::JsCast;

/// The canvas `web/index.html` provides.
pub const CANVAS_ID: &str = "craneplan_canvas";

/// Start the workbench on the page's canvas. A failure replaces the loading message with
/// the reason (no WebGL2/WebGPU, missing canvas), so the page never stays silently blank.
pub fn start() {
    wasm_bindgen_futures::spawn_local(async {
        if let Err(message) = run().await {
            show_message(&format!("The craneplan workbench could not start: {message}"));
        }
    });
}

async fn run() -> Result<(), String> {
    let document = web_sys::window().and_then(|w| w.document()).ok_or("no document")?;
    let canvas = document
        .get_element_by_id(CANVAS_ID)
        .ok_or_else(|| format!("the page has no <canvas id=\"{CANVAS_ID}\">"))?
        .dyn_into::<web_sys::HtmlCanvasElement>()
        .map_err(|_| format!("#{CANVAS_ID} is not a canvas"))?;
    let options = eframe::WebOptions::default();
    eframe::WebRunner::new()
        .start(
            canvas,
            options,
            Box::new(|cc| {
                let rs =
                    cc.wgpu_render_state.as_ref().ok_or("the browser offers neither WebGPU nor WebGL2")?;
                viewport::register(rs);
                let mut app = Workbench::new(Arc::new(Model::default_crane()));
                if let Some(planner) = planner_in_query() {
                    let ctx = cc.egui_ctx.clone();
                    app.state.start_plan(planner, move || ctx.request_repaint());
                }
                Ok(Box::new(app))
            }),
        )
        .await
        .map_err(|e| format!("{e:?}"))?;
    // Running: the loading message goes.
    if let Some(el) = document.get_element_by_id("loading") {
        el.remove();
    }
    Ok(())
}

fn show_message(text: &str) {
    let el = web_sys::window().and_then(|w| w.document()).and_then(|d| d.get_element_by_id("loading"));
    if let Some(el) = el {
        el.set_text_content(Some(text));
    }
}

/// The expert named by `?plan=NAME` in the page's address, if any.
fn planner_in_query() -> Option<Planner> {
    let search = web_sys::window()?.location().search().ok()?;
    let name = search.trim_start_matches('?').split('&').find_map(|kv| kv.strip_prefix("plan="))?;
    Planner::EXPERTS.into_iter().find(|p| p.name() == name)
}
