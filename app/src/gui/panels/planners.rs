//! Planners: the experts on a worker thread (progress, cancel), the networks re-run live
//! on every change of goal or obstacles; one result per planner, stale ones marked.

use crate::gui::state::{Planner, State, egui_color, planner_color};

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
            for planner in Planner::EXPERTS.into_iter().chain(Planner::HYBRIDS) {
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
        ui.checkbox(&mut state.settings.vpsto.swing_aware, "VP-STO swing-aware")
            .on_hover_text("Validate and refine VP-STO's plans with the grapple swinging");
    }
    ui.horizontal(|ui| {
        if ui.checkbox(&mut state.live_networks, "networks follow every edit").changed()
            && state.live_networks
        {
            state.run_networks();
        }
        if !state.live_networks
            && ui.add_enabled(state.goal_valid(), egui::Button::new("Run networks")).clicked()
        {
            state.run_networks();
        }
    });
    for (slot, planner) in [Planner::VpstoNet, Planner::OcNet].into_iter().enumerate() {
        if let Some(p) = &state.network_problem[slot] {
            ui.small(format!("{}: {p}", planner.label()));
        }
    }
    for r in &state.results {
        ui.horizontal_wrapped(|ui| {
            ui.colored_label(egui_color(planner_color(r.planner)), "——");
            let stale = if state.is_stale(r) { " (stale)" } else { "" };
            ui.label(format!("{}{stale}: {}", r.planner.label(), r.summary()));
        });
    }
    if !state.results.is_empty() && ui.small_button("Clear results").clicked() {
        state.results.clear();
        state.timeline.time = 0.0;
        state.revision += 1;
    }
}
