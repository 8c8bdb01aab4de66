//! All metrics of one network trajectory against its expert ([`TrajectoryMetrics`]) and
//! their CSV form (`metrics.csv`: one line per test problem).

use super::collisions::{CollisionSummary, collision_summary};
use super::metrics::{GoalErrors, LimitViolations, goal_errors, limit_violations, relative_duration};
use super::test_set::TestProblem;
use crate::collision::CollisionChecker;
use crate::model::{JointVector, Model, NQ};
use crate::planners::Trajectory;
use crate::planners::swing::SwingReplay;
use serde::{Deserialize, Serialize};

/// Every measured value of one network trajectory (SI units; ratios are fractions).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryMetrics {
    /// Problem index in the test set.
    pub problem: usize,
    /// Obstacle parameters (wall height; tree x, y), m.
    pub obstacles: Vec<f64>,
    pub expert_duration_s: f64,
    pub net_duration_s: f64,
    /// `net / expert` duration.
    pub relative_duration: Option<f64>,
    pub collision: CollisionSummary,
    pub limits: LimitViolations,
    /// End state against the goal; `None` for an empty trajectory.
    pub goal: Option<GoalErrors>,
    /// Control steps of the net trajectory (0 for a via-point net).
    pub net_steps: usize,
    /// Wall time of the network planner for this trajectory, s.
    pub net_compute_s: f64,
    /// The goal tolerance was met (only for a rollout that stops at the goal).
    pub reached: Option<bool>,
    /// The swing-aware replay ([`crate::planners::swing`]): collided with the grapple
    /// swinging (motion and settling), and its largest swing, rad; `None` when the replay
    /// could not run (an empty or diverging trajectory).
    #[serde(default)]
    pub swing_collided: Option<bool>,
    #[serde(default)]
    pub max_swing_rad: Option<f64>,
}

/// Measure the network trajectory `net` of problem `p` (scene in `checker`).
pub fn measure(
    model: &Model,
    checker: &mut CollisionChecker,
    p: &TestProblem,
    net: &Trajectory,
    net_compute_s: f64,
    reached: Option<bool>,
) -> TrajectoryMetrics {
    let collision = collision_summary(model, checker, net);
    let goal = goal_errors(model, net, &p.goal_qa);
    let swing = SwingReplay::new(model).replay(model, checker, net, &p.goal_qa).ok().map(|s| s.report);
    TrajectoryMetrics {
        problem: p.index,
        obstacles: p.obstacles.clone(),
        expert_duration_s: p.expert_duration_s,
        net_duration_s: net.duration(),
        relative_duration: relative_duration(net.duration(), p.expert_duration_s),
        collision,
        limits: limit_violations(&model.limits, net),
        goal,
        net_steps: net.u.as_ref().map_or(0, Vec::len),
        net_compute_s,
        reached,
        swing_collided: swing.map(|s| !s.collision_free),
        max_swing_rad: swing.map(|s| s.max_swing_rad),
    }
}

impl TrajectoryMetrics {
    /// CSV header for `obstacles` obstacle parameters (matches [`Self::csv_row`]).
    pub fn csv_header(obstacles: usize) -> String {
        let mut h: Vec<String> = vec!["problem".into()];
        h.extend((0..obstacles).map(|i| format!("obstacle_{i}")));
        h.extend(
            [
                "expert_duration_s",
                "net_duration_s",
                "relative_duration",
                "collided",
                "first_collision_s",
                "depth_m",
                "depth_obstacle",
                "wall_depth_m",
                "overlap_m3",
                "overlap_error_m3",
                "overlap_obstacle",
                "joint_violation",
                "velocity_violation",
                "control_violation",
                "gripper_error_m",
            ]
            .map(String::from),
        );
        h.extend((1..=NQ).map(|j| format!("q{j}_error")));
        h.extend((1..=NQ).map(|j| format!("qd{j}_error")));
        h.extend(
            ["energy", "net_steps", "net_compute_s", "reached", "swing_collided", "max_swing_rad"]
                .map(String::from),
        );
        h.join(",")
    }

    /// One CSV line (no newline); empty fields for values that do not apply.
    pub fn csv_row(&self) -> String {
        let f = |v: f64| if v.is_finite() { format!("{v}") } else { String::new() };
        let o = |v: Option<f64>| v.map_or(String::new(), f);
        let s = |v: &Option<String>| v.clone().unwrap_or_default();
        let c = &self.collision;
        let mut r: Vec<String> = vec![self.problem.to_string()];
        r.extend(self.obstacles.iter().map(|&v| f(v)));
        r.extend([
            f(self.expert_duration_s),
            f(self.net_duration_s),
            o(self.relative_duration),
            c.collided.to_string(),
            o(c.first_collision_s),
            f(c.depth),
            s(&c.depth_obstacle),
            f(c.wall_depth),
            f(c.overlap_volume),
            f(c.overlap_error_bound),
            s(&c.overlap_obstacle),
            f(self.limits.joint),
            f(self.limits.velocity),
            f(self.limits.control),
        ]);
        // No goal errors (an empty trajectory): empty fields.
        let g = self.goal.as_ref();
        let joints = |v: Option<&JointVector>| -> Vec<String> {
            (0..NQ).map(|j| v.map_or(String::new(), |v| f(v[j]))).collect()
        };
        r.push(g.map_or(String::new(), |g| f(g.gripper)));
        r.extend(joints(g.map(|g| &g.position)));
        r.extend(joints(g.map(|g| &g.velocity)));
        r.extend([
            g.map_or(String::new(), |g| f(g.energy)),
            self.net_steps.to_string(),
            f(self.net_compute_s),
            self.reached.map_or(String::new(), |b| b.to_string()),
            self.swing_collided.map_or(String::new(), |b| b.to_string()),
            o(self.max_swing_rad),
        ]);
        r.join(",")
    }
}

/// The whole CSV (header and one line per trajectory).
pub fn to_csv(metrics: &[TrajectoryMetrics]) -> String {
    let p = metrics.first().map_or(0, |m| m.obstacles.len());
    let mut out = TrajectoryMetrics::csv_header(p);
    out.push('\n');
    for m in metrics {
        out.push_str(&m.csv_row());
        out.push('\n');
    }
    out
}
