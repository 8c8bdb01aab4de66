//! Joint plots (egui_plot): the seven joints' positions and velocities of every result,
//! the limits as dashed red lines, the timeline's cursor as a vertical line. Clicking or
//! dragging in a plot moves the timeline (the thesis' Fig. 4.8 / 4.16, live).

use crate::gui::state::{State, egui_color, planner_color};
use craneplan::model::{Limits, NQ};
use egui_plot::{HLine, Line, LineStyle, Plot, PlotPoints, VLine};

const JOINTS: [&str; NQ] =
    ["q1 slew", "q2 boom", "q3 jib", "q4 telescope", "q5 - plumb", "q6 tilt", "q7 rotator"];
const UNITS: [&str; NQ] = ["rad", "rad", "rad", "m", "rad", "rad", "rad"];

/// Samples drawn per curve at most (the trajectories have ≈ 100–400; keeps plots cheap).
const MAX_POINTS: usize = 400;

/// Height of one plot, label included, egui points.
pub const PLOT_HEIGHT: f32 = 88.0;

pub fn show(ui: &mut egui::Ui, state: &mut State) {
    let end = state.playback_end();
    let limits = state.model.limits.clone();
    // A fixed height: a height taken from the panel's available space would feed back
    // into the panel's size and shrink it frame by frame.
    let height = PLOT_HEIGHT;
    let mut scrub: Option<f64> = None;
    ui.columns(NQ, |cols| {
        for (j, col) in cols.iter_mut().enumerate() {
            for velocity in [false, true] {
                let title = if velocity { format!("{} rate", JOINTS[j]) } else { JOINTS[j].to_string() };
                let unit = if velocity { format!("{}/s", UNITS[j]) } else { UNITS[j].to_string() };
                col.small(format!("{title} [{unit}]"));
                if let Some(t) = joint_plot(col, state, &limits, j, velocity, height - 16.0, end) {
                    scrub = Some(t);
                }
            }
        }
    });
    if let Some(t) = scrub {
        state.timeline.scrub(t, end);
        state.timeline.playing = false;
        state.revision += 1;
    }
}

/// Value plotted for joint `j`: q5 relative to its plumb hanging value (its limit is).
fn value(limits: &Limits, q: &craneplan::model::JointVector, j: usize) -> f64 {
    if j == 4 && limits.q5_relative_to_hanging { q[4] - Limits::q5_hanging(q[1], q[2]) } else { q[j] }
}

fn joint_plot(
    ui: &mut egui::Ui,
    state: &State,
    limits: &Limits,
    j: usize,
    velocity: bool,
    height: f32,
    end: f64,
) -> Option<f64> {
    let id = format!("joint-{j}-{}", if velocity { "v" } else { "q" });
    let curves: Vec<(&'static str, egui::Color32, bool, Vec<[f64; 2]>)> = state
        .results
        .iter()
        .map(|r| {
            let t = state.shown_trajectory(r);
            let step = t.len().div_ceil(MAX_POINTS).max(1);
            let pts = (0..t.len())
                .step_by(step)
                .chain(std::iter::once(t.len().saturating_sub(1)))
                .map(|k| {
                    let y = if velocity { t.qd[k][j] } else { value(limits, &t.q[k], j) };
                    [k as f64 * t.dt, y]
                })
                .collect();
            (r.planner.label(), egui_color(planner_color(r.planner)), state.is_stale(r), pts)
        })
        .collect();
    let (lo, hi) = if velocity {
        (-limits.velocity[j], limits.velocity[j])
    } else {
        (limits.position_lower[j], limits.position_upper[j])
    };
    let cursor = state.timeline.time;
    let limit_color = egui::Color32::from_rgb(200, 30, 30);
    let response = Plot::new(id)
        .height(height)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .allow_double_click_reset(false)
        .show_x(false)
        .show_y(false)
        .y_axis_min_width(28.0)
        .include_x(0.0)
        .include_x(end.max(1.0))
        .show(ui, move |plot| {
            for (name, color, stale, pts) in curves {
                let line = Line::new(name, PlotPoints::from(pts)).color(color).width(1.5);
                plot.line(if stale { line.style(LineStyle::dashed_dense()) } else { line });
            }
            for (name, y) in [("lower limit", lo), ("upper limit", hi)] {
                plot.hline(
                    HLine::new(name, y).color(limit_color).style(LineStyle::dashed_loose()).width(1.0),
                );
            }
            plot.vline(VLine::new("time", cursor).color(egui::Color32::from_gray(60)).width(1.0));
            let r = plot.response();
            if r.clicked() || r.dragged() { plot.pointer_coordinate().map(|p| p.x) } else { None }
        });
    response.inner
}
