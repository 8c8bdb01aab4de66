//! Review section: save the planned runs as a Rerun recording, open them in the Rerun
//! viewer (a separate program: its viewer uses another egui version and cannot be
//! embedded), and switch publishing on zenoh for the viser bridge (done by
//! [`crate::gui::review`] from the frame loop).

use crate::gui::review::Review;
use crate::gui::state::State;
use crate::record::{self, Run};
use craneplan::planning::Metrics;
use std::path::{Path, PathBuf};

pub fn show(ui: &mut egui::Ui, state: &State, review: &mut Review) {
    // Collapsed by default: the review tools are secondary to planning.
    egui::CollapsingHeader::new("Review").default_open(false).show(ui, |ui| body(ui, state, review));
}

fn body(ui: &mut egui::Ui, state: &State, review: &mut Review) {
    let have_runs = !state.results.is_empty();
    ui.horizontal(|ui| {
        ui.label("File");
        ui.text_edit_singleline(&mut review.path);
    });
    ui.horizontal(|ui| {
        if ui.add_enabled(have_runs, egui::Button::new("Save Rerun recording")).clicked() {
            let path = PathBuf::from(review.path.trim());
            review.message = Some(match save(state, &path) {
                Ok(n) => (true, format!("wrote {} ({n} runs)", path.display())),
                Err(e) => (false, e),
            });
        }
        if ui.add_enabled(have_runs, egui::Button::new("Open in Rerun")).clicked() {
            review.message = Some(open_in_rerun(state));
        }
    });
    if !have_runs {
        ui.weak("plan first: the recording holds the planned runs");
    }
    #[cfg(feature = "publish")]
    {
        let p = &mut review.publish;
        ui.horizontal(|ui| {
            if ui.checkbox(&mut p.on, "Publish on zenoh").changed() && !p.on {
                p.session = None;
                p.sent = None;
                p.sent_time = None;
                p.matched_since = None;
            }
            ui.add_enabled(!p.on, egui::TextEdit::singleline(&mut p.endpoint).desired_width(160.0));
        });
        if p.on && p.session.is_some() {
            ui.weak(format!("scene and {} runs on {} (viser_bridge.py)", state.results.len(), p.endpoint));
        }
    }
    match &review.message {
        Some((true, m)) => {
            ui.label(m);
        }
        Some((false, m)) => super::problem(ui, m),
        None => {}
    }
}

/// Record the workbench's current (not stale) runs into `path`; the number of runs.
fn save(state: &State, path: &Path) -> Result<usize, String> {
    let m = &*state.model;
    let fresh: Vec<_> = state.results.iter().filter(|r| !state.is_stale(r)).collect();
    if fresh.is_empty() {
        return Err("no current runs: the goal or the obstacles changed since planning (re-run)".into());
    }
    // The metrics table's validation where it is done (networks validate on release).
    let metrics: Vec<Metrics> = fresh.iter().map(|r| state.metrics_of(r)).collect();
    let runs: Vec<Run> = fresh
        .iter()
        .zip(&metrics)
        .map(|(r, metrics)| Run::of(r.planner.name(), &r.problem, &r.outcome, &metrics.validation))
        .collect();
    record::save(m, &fresh[0].problem.scenario, &runs, path).map(|s| s.runs).map_err(|e| format!("{e:#}"))
}

/// Save to a temporary recording and start the `rerun` viewer on it.
fn open_in_rerun(state: &State) -> (bool, String) {
    let path = std::env::temp_dir().join(format!("craneplan-review-{}.rrd", std::process::id()));
    if let Err(e) = save(state, &path) {
        return (false, e);
    }
    match std::process::Command::new("rerun").arg(&path).spawn() {
        Ok(mut child) => {
            // Reap the viewer when it is closed (no zombie), off the UI thread.
            std::thread::spawn(move || child.wait());
            (true, format!("opened {} in Rerun", path.display()))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => (
            false,
            format!(
                "the Rerun viewer is not installed (no `rerun` on PATH): `pip install rerun-sdk==0.36.3` \
                 provides it; the recording is saved at {}",
                path.display()
            ),
        ),
        Err(e) => (false, format!("cannot start rerun: {e}")),
    }
}
