//! The results side by side: duration, collision-free with the grapple as planned and
//! swinging (the swing-aware replay), its largest swing and settling time, minimum clearance, goal error,
//! remaining grapple energy, worst limit ratios and compute time — the same numbers as
//! `craneplan plan --json` (`craneplan::planning::Metrics`).

use crate::gui::state::{PlanResult, State, egui_color, format_seconds, planner_color};

const ROWS: [&str; 12] = [
    "duration [s]",
    "collision-free",
    "… grapple swinging",
    "max swing [rad]",
    "settles after [s]",
    "min clearance [m]",
    "goal error [m]",
    "grapple energy left",
    "max velocity / limit",
    "max accel. / limit",
    "max position excess",
    "compute time",
];

fn cell(r: &PlanResult, row: usize) -> String {
    let t = r.outcome.trajectory.duration();
    let Some(m) = &r.metrics else {
        return match row {
            0 => format!("{t:.2}"),
            11 => format_seconds(r.outcome.compute_time_s),
            _ => "...".into(),
        };
    };
    let v = &m.validation;
    let swing = m.swing.as_ref().ok().map(|s| &s.report);
    match row {
        0 => format!("{t:.2}"),
        1 => if v.collision_free { "yes" } else { "NO" }.into(),
        2 => swing.map_or("n/a".into(), |s| if s.collision_free { "yes" } else { "NO" }.into()),
        3 => swing.map_or("n/a".into(), |s| format!("{:.2}", s.max_swing_rad)),
        4 => swing.map_or("n/a".into(), |s| s.settle_time_s.map_or("> cap".into(), |t| format!("{t:.1}"))),
        5 => fixed(v.min_clearance, 3),
        6 => fixed(v.goal_error, 3),
        7 => fixed(m.final_energy, 3),
        8 => format!("{:.2}", v.max_velocity_ratio),
        9 => format!("{:.2}", v.max_acceleration_ratio),
        10 => format!("{:.3}", v.max_position_violation),
        _ => format_seconds(r.outcome.compute_time_s),
    }
}

/// Whether a cell is a problem (drawn red): a collision, a limit exceeded.
fn bad(r: &PlanResult, row: usize) -> bool {
    let Some(m) = &r.metrics else { return false };
    let v = &m.validation;
    match row {
        1 | 5 => !v.collision_free,
        2 => !m.swing.as_ref().is_ok_and(|s| s.report.collision_free),
        8 => v.max_velocity_ratio > 1.0,
        9 => v.max_acceleration_ratio > 1.0,
        10 => v.max_position_violation > 0.0,
        _ => false,
    }
}

pub fn show(ui: &mut egui::Ui, state: &State) {
    ui.heading("Compare");
    if state.results.is_empty() {
        ui.small("No results yet.");
        return;
    }
    egui::Grid::new("metrics").striped(true).num_columns(state.results.len() + 1).show(ui, |ui| {
        ui.label("");
        for r in &state.results {
            let name = r.planner.label();
            let text = egui::RichText::new(name).color(egui_color(planner_color(r.planner))).strong();
            ui.label(text).on_hover_text(r.network.clone().unwrap_or_else(|| "expert".into()));
        }
        ui.end_row();
        for (row, label) in ROWS.iter().enumerate() {
            ui.small(*label);
            for r in &state.results {
                let text = egui::RichText::new(cell(r, row)).monospace().size(11.0);
                ui.label(if bad(r, row) { text.color(egui::Color32::from_rgb(200, 20, 20)) } else { text });
            }
            ui.end_row();
        }
        ui.small("");
        for r in &state.results {
            if state.is_stale(r) {
                ui.label(egui::RichText::new("stale").italics().color(egui::Color32::from_rgb(170, 110, 0)))
                    .on_hover_text("planned for an earlier goal or scene");
            } else {
                ui.small("current");
            }
        }
        ui.end_row();
    });
}

/// `x` with `digits` decimals, without the sign of a value that rounds to zero (a grapple
/// energy of -0.0001 is shown as 0.000, not -0.000).
fn fixed(x: f64, digits: usize) -> String {
    let s = format!("{x:.digits$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_string(),
        _ => s,
    }
}

#[cfg(test)]
mod tests {
    use super::fixed;

    #[test]
    fn negative_zero_loses_its_sign() {
        assert_eq!(fixed(-0.0004, 3), "0.000");
        assert_eq!(fixed(-0.0006, 3), "-0.001");
        assert_eq!(fixed(0.0751, 3), "0.075");
        assert_eq!(fixed(-0.002, 3), "-0.002");
    }
}
