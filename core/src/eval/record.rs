//! All metrics of one network trajectory against its expert ([`TrajectoryMetrics`]), their
//! CSV form, and the summary over a test set ([`Summary`]) that the report tables show.

use super::collisions::{CollisionSummary, collision_summary};
use super::metrics::{GoalErrors, LimitViolations, goal_errors, limit_violations, relative_duration};
use super::stats::{mean, median};
use super::test_set::TestProblem;
use crate::collision::CollisionChecker;
use crate::model::{Model, NQ};
use crate::planners::Trajectory;
use serde::Serialize;

/// Every measured value of one network trajectory (SI units; ratios are fractions).
#[derive(Clone, Debug, PartialEq)]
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
    pub goal: GoalErrors,
    /// Control steps of the net trajectory (0 for a via-point net).
    pub net_steps: usize,
    /// Wall time of the network planner for this trajectory, s.
    pub net_compute_s: f64,
    /// The goal tolerance was met (only for a rollout that stops at the goal).
    pub reached: Option<bool>,
}

/// Measure the network trajectory `net` of problem `p` (scene in `checker`).
pub fn evaluate(
    model: &Model,
    checker: &mut CollisionChecker,
    p: &TestProblem,
    net: &Trajectory,
    net_compute_s: f64,
    reached: Option<bool>,
) -> TrajectoryMetrics {
    let collision = collision_summary(model, checker, net);
    let goal = goal_errors(model, net, &p.goal_qa).unwrap_or(GoalErrors {
        gripper: f64::NAN,
        position: crate::model::JointVector::repeat(f64::NAN),
        velocity: crate::model::JointVector::repeat(f64::NAN),
        energy: f64::NAN,
    });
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
        h.extend(["energy", "net_steps", "net_compute_s", "reached"].map(String::from));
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
            f(self.goal.gripper),
        ]);
        r.extend(self.goal.position.iter().map(|&v| f(v)));
        r.extend(self.goal.velocity.iter().map(|&v| f(v)));
        r.extend([
            f(self.goal.energy),
            self.net_steps.to_string(),
            f(self.net_compute_s),
            self.reached.map_or(String::new(), |b| b.to_string()),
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

/// Median of a metric over the trajectories where it is positive (the thesis' violation
/// plots show only "values where the respective limit is actually exceeded"), and how many.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Exceeded {
    pub count: usize,
    pub median: Option<f64>,
}

fn exceeded(values: impl Iterator<Item = f64>) -> Exceeded {
    let v: Vec<f64> = values.filter(|&x| x > 0.0).collect();
    Exceeded { count: v.len(), median: median(&v) }
}

/// The numbers of the report's tables over one test set.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub trajectories: usize,
    pub collisions: usize,
    pub collision_rate: f64,
    /// Median penetration depth into the wall over the trajectories that hit it, m.
    pub wall_depth: Exceeded,
    /// Median largest overlap volume over the colliding trajectories, m³.
    pub overlap_volume: Exceeded,
    /// Median net/expert duration over the collision-free trajectories.
    pub median_relative_duration_free: Option<f64>,
    pub joint_violation: Exceeded,
    pub velocity_violation: Exceeded,
    pub control_violation: Exceeded,
    pub median_gripper_error_m: Option<f64>,
    /// Medians of the per-joint end errors, q1..q7 (rad, q4 m).
    pub median_joint_error: Vec<Option<f64>>,
    /// Medians of the per-joint end speeds, q̇1..q̇7 (rad/s, q4 m/s).
    pub median_joint_velocity_error: Vec<Option<f64>>,
    pub median_energy: Option<f64>,
    /// Mean network compute time per trajectory, s.
    pub mean_net_compute_s: Option<f64>,
    /// Mean network compute time per control step (control nets), s.
    pub mean_net_step_s: Option<f64>,
    /// Rollouts that met the goal tolerance (when stopping at the goal).
    pub reached: Option<usize>,
}

impl Summary {
    pub fn of(metrics: &[TrajectoryMetrics]) -> Summary {
        let col = |f: &dyn Fn(&TrajectoryMetrics) -> f64| metrics.iter().map(f).collect::<Vec<f64>>();
        let collided: Vec<bool> = metrics.iter().map(|m| m.collision.collided).collect();
        let free_ratios: Vec<f64> =
            metrics.iter().filter(|m| !m.collision.collided).filter_map(|m| m.relative_duration).collect();
        let steps: usize = metrics.iter().map(|m| m.net_steps).sum();
        let compute: f64 = metrics.iter().map(|m| m.net_compute_s).sum();
        Summary {
            trajectories: metrics.len(),
            collisions: collided.iter().filter(|&&c| c).count(),
            collision_rate: super::metrics::collision_rate(&collided),
            wall_depth: exceeded(metrics.iter().map(|m| m.collision.wall_depth)),
            overlap_volume: exceeded(metrics.iter().map(|m| m.collision.overlap_volume)),
            median_relative_duration_free: median(&free_ratios),
            joint_violation: exceeded(metrics.iter().map(|m| m.limits.joint)),
            velocity_violation: exceeded(metrics.iter().map(|m| m.limits.velocity)),
            control_violation: exceeded(metrics.iter().map(|m| m.limits.control)),
            median_gripper_error_m: median(&col(&|m| m.goal.gripper)),
            median_joint_error: (0..NQ).map(|j| median(&col(&|m| m.goal.position[j]))).collect(),
            median_joint_velocity_error: (0..NQ).map(|j| median(&col(&|m| m.goal.velocity[j]))).collect(),
            median_energy: median(&col(&|m| m.goal.energy)),
            mean_net_compute_s: mean(&col(&|m| m.net_compute_s)),
            mean_net_step_s: (steps > 0).then(|| compute / steps as f64),
            reached: metrics
                .iter()
                .any(|m| m.reached.is_some())
                .then(|| metrics.iter().filter(|m| m.reached == Some(true)).count()),
        }
    }
}
