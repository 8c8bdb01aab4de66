//! A planner's result as the workbench keeps it (what was asked, what the planner gave,
//! how good it is) and the colours and words it is shown with.

use crate::render::scene::PATH_COLORS;
use craneplan::planning::{Metrics, PlanOutcome, Problem};
use nalgebra::Vector3;

pub use craneplan::planning::Planner;

/// Colour of a planner's gripper path in the 3D view (linear RGB).
pub fn planner_color(planner: Planner) -> [f32; 3] {
    PATH_COLORS[planner as usize % PATH_COLORS.len()]
}

/// Colour of a planner's crane during playback (linear RGB): the experts grey, the
/// networks dark, as in the thesis' figures.
pub fn crane_color(planner: Planner) -> [f32; 3] {
    match planner {
        Planner::Vpsto => [0.42, 0.42, 0.43],
        Planner::Ilqr => [0.22, 0.22, 0.23],
        Planner::VpstoNet => [0.035, 0.035, 0.04],
        Planner::OcNet => [0.02, 0.045, 0.06],
        Planner::VpstoHybrid => [0.30, 0.32, 0.40],
        Planner::OcHybrid => [0.32, 0.26, 0.30],
    }
}

/// A linear-RGB colour as egui's sRGB colour.
pub fn egui_color([r, g, b]: [f32; 3]) -> egui::Color32 {
    let enc = |c: f32| (c.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8;
    egui::Color32::from_rgb(enc(r), enc(g), enc(b))
}

/// A finished plan: what was asked, what the planner gave, how good it is.
#[derive(Clone, Debug)]
pub struct PlanResult {
    pub planner: Planner,
    pub problem: Problem,
    pub outcome: PlanOutcome,
    /// Dense validation and remaining energy; `None` until computed (the networks'
    /// results get theirs when the user stops dragging: validation takes ≈ 17 ms).
    pub metrics: Option<Metrics>,
    /// Gripper points along the trajectory, world, m.
    pub path: Vec<Vector3<f64>>,
    /// [`super::state::State::problem_revision`] this was planned for; older = stale.
    pub problem_revision: u64,
    /// Name of the network used (networks only), e.g. `shipped:via-point-wall.safetensors`.
    pub network: Option<String>,
}

impl PlanResult {
    /// One line: duration, compute time, validation verdict.
    pub fn summary(&self) -> String {
        let o = &self.outcome;
        let verdict = match &self.metrics {
            Some(m) if m.validation.collision_free => {
                format!("collision-free, goal error {:.3} m", m.validation.goal_error)
            }
            Some(m) => format!("IN COLLISION (depth {:.3} m)", -m.validation.min_clearance),
            None => "validating...".into(),
        };
        let swing = match self.metrics.as_ref().map(|m| &m.swing) {
            Some(Ok(s)) if !s.report.collision_free => ", IN COLLISION with the grapple swinging",
            _ => "",
        };
        let domain = match o.in_training_domain() {
            Some(false) => " (outside the net's training region)",
            _ => "",
        };
        format!(
            "{:.2} s motion in {}, {verdict}{swing}, stopped: {}{domain}",
            o.trajectory.duration(),
            format_seconds(o.compute_time_s),
            o.stop.kind.key()
        )
    }
}

/// A compute time for people: µs, ms or s.
pub fn format_seconds(s: f64) -> String {
    if s <= 0.0 {
        // Browsers coarsen their clock (`performance.now()`, 0.1 ms without cross-origin
        // isolation): a network plan there reads as 0.
        "< 0.1 ms".into()
    } else if s < 1e-3 {
        format!("{:.0} µs", s * 1e6)
    } else if s < 1.0 {
        format!("{:.1} ms", s * 1e3)
    } else {
        format!("{s:.2} s")
    }
}
