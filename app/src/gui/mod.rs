//! The egui workbench (`craneplan` with no subcommand, or `craneplan gui`).

pub mod app;
pub mod jobs;
pub mod panels;
pub mod playback;
pub mod result;
#[cfg(not(target_arch = "wasm32"))]
pub mod review;
pub mod state;
pub mod viewport;

pub use app::Workbench;

/// Open the workbench window on the shipped defaults.
#[cfg(not(target_arch = "wasm32"))]
pub fn run(model: craneplan::Model) -> eframe::Result {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1400.0, 860.0])
            .with_title("craneplan workbench"),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    eframe::run_native(
        "craneplan",
        options,
        Box::new(|cc| {
            let rs = cc.wgpu_render_state.as_ref().ok_or("the wgpu renderer is not available")?;
            viewport::register(rs);
            Ok(Box::new(Workbench::new(std::sync::Arc::new(model))))
        }),
    )
}
