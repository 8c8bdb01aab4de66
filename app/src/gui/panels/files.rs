//! Files: open/save the scenario (TOML), export each result as the `craneplan plan`
//! trajectory file and as CSV, show a trajectory file planned elsewhere, load trained networks (a file that does not fit says why), save a
//! screenshot of the 3D view. Paths are typed (no native dialog: works the same under
//! Xvfb, in the tests and over SSH); each action has a CLI equivalent (README).

use crate::export::trajectory_csv;
use crate::gui::state::State;
#[cfg(not(target_arch = "wasm32"))]
use crate::gui::state::policy_slot;
#[cfg(not(target_arch = "wasm32"))]
use craneplan::learning::features::Policy;
use craneplan::planning::TrajectoryFile;
use std::path::PathBuf;

/// Export every current result: `BASE-PLANNER.json` and `BASE-PLANNER.csv`.
pub fn export_results(state: &mut State, base: &str) -> Result<Vec<PathBuf>, String> {
    if state.results.is_empty() {
        return Err("nothing to export: run a planner first".into());
    }
    state.update_metrics();
    let mut written = Vec::new();
    for r in &state.results {
        let file = TrajectoryFile::new(&r.problem, &r.outcome, &state.metrics_of(r));
        let json = PathBuf::from(format!("{base}-{}.json", r.planner.name()));
        let csv = json.with_extension("csv");
        file.save(&json).map_err(|e| e.to_string())?;
        craneplan::io::write_atomic(&csv, trajectory_csv(&r.outcome.trajectory).as_bytes())
            .map_err(|e| format!("{}: {e}", csv.display()))?;
        written.extend([json, csv]);
    }
    Ok(written)
}

/// In the browser there is no file system: the panel says where to go instead.
#[cfg(target_arch = "wasm32")]
pub fn show(ui: &mut egui::Ui, _state: &mut State) {
    ui.heading("Files");
    ui.small(
        "Opening and saving files, exports, other networks and screenshots are in the desktop \
         workbench and the command line (`craneplan plan`, `craneplan render`).",
    );
}

#[cfg(not(target_arch = "wasm32"))]
pub fn show(ui: &mut egui::Ui, state: &mut State) {
    ui.heading("Files");
    let mut paths = std::mem::take(&mut state.files);
    let mut outcome: Option<Result<String, String>> = None;
    let field = |ui: &mut egui::Ui, name: &str, text: &mut String| {
        let label = ui.add_sized([62.0, 18.0], egui::Label::new(egui::RichText::new(name).small()));
        ui.add(egui::TextEdit::singleline(text).desired_width(140.0)).labelled_by(label.id);
    };
    ui.horizontal(|ui| {
        field(ui, "scenario", &mut paths.scenario);
        if ui.button("Open").clicked() {
            let p = PathBuf::from(&paths.scenario);
            outcome = Some(state.open_scenario(&p).map(|_| format!("opened {}", p.display())));
        }
        if ui.button("Save").clicked() {
            let p = PathBuf::from(&paths.scenario);
            outcome = Some(state.save_scenario(&p).map(|_| format!("saved {}", p.display())));
        }
    });
    ui.horizontal(|ui| {
        field(ui, "export base", &mut paths.export);
        let ok = !state.results.is_empty();
        if ui.add_enabled(ok, egui::Button::new("Export JSON+CSV")).clicked() {
            outcome = Some(export_results(state, &paths.export).map(|w| format!("wrote {} files", w.len())));
        }
    });
    ui.horizontal(|ui| {
        field(ui, "trajectory", &mut paths.trajectory);
        if ui
            .button("Show")
            .on_hover_text("a trajectory file from `craneplan plan --out` or an export")
            .clicked()
        {
            outcome = Some(state.open_trajectory(&PathBuf::from(&paths.trajectory)));
        }
    });
    ui.horizontal(|ui| {
        field(ui, "network", &mut paths.network);
        for (policy, label) in [(Policy::ViaPoint, "Load VP net"), (Policy::Control, "Load OC net")] {
            if ui.small_button(label).clicked() {
                outcome = Some(state.load_network(policy, &PathBuf::from(&paths.network)));
            }
        }
    });
    for policy in [Policy::ViaPoint, Policy::Control] {
        if let Some(l) = &state.loaded[policy_slot(policy)] {
            let name = l.name.clone();
            ui.horizontal(|ui| {
                ui.small(format!("{} net: {name}", policy.name()));
                if ui.small_button("use shipped").clicked() {
                    state.unload_network(policy);
                }
            });
        }
    }
    ui.horizontal(|ui| {
        field(ui, "image", &mut paths.screenshot);
        if ui.button("Screenshot").clicked() {
            let p = PathBuf::from(&paths.screenshot);
            outcome = Some(state.screenshot(&p, [1280, 720]).map(|_| format!("saved {}", p.display())));
        }
    });
    if let Some(o) = outcome {
        paths.message = Some(match o {
            Ok(text) => (text, false),
            Err(e) => (e, true),
        });
    }
    match &paths.message {
        Some((text, true)) => super::problem(ui, text),
        Some((text, false)) => {
            ui.small(text.as_str());
        }
        None => {}
    }
    state.files = paths;
}
