//! The summary over a test set ([`Summary`]) that the report tables show: medians of the
//! per-trajectory metrics and rates with their Wilson 95 % intervals.

use super::per_problem::TrajectoryMetrics;
use super::stats::{Z95, mean, median, wilson_interval};
use crate::model::NQ;
use serde::{Deserialize, Serialize};

/// Median of a metric over the trajectories where it is positive (the thesis' violation
/// plots show only "values where the respective limit is actually exceeded"), how many
/// there are, and the Wilson 95 % interval of their share of the trajectories.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Exceeded {
    pub count: usize,
    pub median: Option<f64>,
    /// Wilson 95 % interval of `count / trajectories`.
    pub wilson95: [f64; 2],
}

fn exceeded(values: impl Iterator<Item = f64>, n: usize) -> Exceeded {
    let v: Vec<f64> = values.filter(|&x| x > 0.0).collect();
    Exceeded { count: v.len(), median: median(&v), wilson95: wilson_interval(v.len(), n, Z95) }
}

/// The numbers of the report's tables over one test set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub trajectories: usize,
    pub collisions: usize,
    pub collision_rate: f64,
    /// Wilson 95 % interval of the collision rate.
    pub collision_rate_wilson95: [f64; 2],
    /// Collisions with the grapple swinging (the swing-aware replay: motion and settling),
    /// of `swing_replayed` trajectories the replay ran on, with the rate's interval.
    #[serde(default)]
    pub swing_collisions: usize,
    #[serde(default)]
    pub swing_replayed: usize,
    #[serde(default)]
    pub swing_collision_rate_wilson95: [f64; 2],
    /// Median largest swing from the hanging equilibrium, rad.
    #[serde(default)]
    pub median_max_swing_rad: Option<f64>,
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
    /// Wilson 95 % interval of `reached / trajectories`.
    pub reached_wilson95: Option<[f64; 2]>,
}

impl Summary {
    pub fn of(metrics: &[TrajectoryMetrics]) -> Summary {
        let n = metrics.len();
        let goal = |f: &dyn Fn(&super::metrics::GoalErrors) -> f64| -> Vec<f64> {
            metrics.iter().filter_map(|m| m.goal.as_ref()).map(f).collect()
        };
        let collided: Vec<bool> = metrics.iter().map(|m| m.collision.collided).collect();
        let collisions = collided.iter().filter(|&&c| c).count();
        let free_ratios: Vec<f64> =
            metrics.iter().filter(|m| !m.collision.collided).filter_map(|m| m.relative_duration).collect();
        let steps: usize = metrics.iter().map(|m| m.net_steps).sum();
        let compute: Vec<f64> = metrics.iter().map(|m| m.net_compute_s).collect();
        let reached = metrics
            .iter()
            .any(|m| m.reached.is_some())
            .then(|| metrics.iter().filter(|m| m.reached == Some(true)).count());
        let swing: Vec<bool> = metrics.iter().filter_map(|m| m.swing_collided).collect();
        let swing_collisions = swing.iter().filter(|&&c| c).count();
        let swings: Vec<f64> = metrics.iter().filter_map(|m| m.max_swing_rad).collect();
        Summary {
            trajectories: n,
            collisions,
            swing_collisions,
            swing_replayed: swing.len(),
            swing_collision_rate_wilson95: wilson_interval(swing_collisions, swing.len(), Z95),
            median_max_swing_rad: median(&swings),
            collision_rate: super::metrics::collision_rate(&collided),
            collision_rate_wilson95: wilson_interval(collisions, n, Z95),
            wall_depth: exceeded(metrics.iter().map(|m| m.collision.wall_depth), n),
            overlap_volume: exceeded(metrics.iter().map(|m| m.collision.overlap_volume), n),
            median_relative_duration_free: median(&free_ratios),
            joint_violation: exceeded(metrics.iter().map(|m| m.limits.joint), n),
            velocity_violation: exceeded(metrics.iter().map(|m| m.limits.velocity), n),
            control_violation: exceeded(metrics.iter().map(|m| m.limits.control), n),
            median_gripper_error_m: median(&goal(&|g| g.gripper)),
            median_joint_error: (0..NQ).map(|j| median(&goal(&|g| g.position[j]))).collect(),
            median_joint_velocity_error: (0..NQ).map(|j| median(&goal(&|g| g.velocity[j]))).collect(),
            median_energy: median(&goal(&|g| g.energy)),
            mean_net_compute_s: mean(&compute),
            mean_net_step_s: (steps > 0).then(|| compute.iter().sum::<f64>() / steps as f64),
            reached,
            reached_wilson95: reached.map(|r| wilson_interval(r, n, Z95)),
        }
    }
}
