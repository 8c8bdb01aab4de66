//! Planners: start VP-STO or iLQR-MPC off the UI thread, progress, cancel, results.

use crate::gui::state::{Planner, State};

pub fn show(ui: &mut egui::Ui, state: &mut State) {
    ui.heading("Planners");
    let ctx = ui.ctx().clone();
    if let Some(job) = &state.job {
        let (label, elapsed, progress) = (job.planner.label(), job.elapsed().as_secs_f64(), job.progress());
        ui.horizontal(|ui| {
            ui.spinner();
            ui.add(egui::ProgressBar::new(progress as f32).desired_width(120.0).show_percentage());
            ui.label(format!("{label} planning... {elapsed:.1} s"));
            if ui.button("Cancel").clicked() {
                state.cancel_plan();
            }
        });
        ctx.request_repaint_after(std::time::Duration::from_millis(100));
    } else {
        let ok = state.goal_valid();
        ui.horizontal(|ui| {
            for planner in Planner::EXPERTS {
                let b = ui.add_enabled(ok, egui::Button::new(format!("Plan with {}", planner.label())));
                if b.clicked() {
                    let c = ctx.clone();
                    state.start_plan(planner, move || c.request_repaint());
                }
            }
        });
        if !ok {
            ui.small("Needs a valid goal and scene.");
        }
    }
    for r in &state.results {
        ui.horizontal_wrapped(|ui| {
            let [cr, cg, cb] =
                crate::gui::state::planner_color(r.planner).map(|c| (c.powf(1.0 / 2.2) * 255.0) as u8);
            ui.colored_label(egui::Color32::from_rgb(cr, cg, cb), "——");
            ui.label(format!("{}: {}", r.planner.label(), r.summary));
        });
    }
    if !state.results.is_empty() && ui.small_button("Clear paths").clicked() {
        state.results.clear();
        state.revision += 1;
    }
}
