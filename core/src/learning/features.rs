//! Network inputs and targets of the two learned planners (SPEC §4, thesis eqs. 3.1 and
//! 3.3), shared by data generation and inference so that both encode a problem the same
//! way.
//!
//! * via-point net: `[q_a start (5), q_a goal (5), obstacle parameters]` → the 8 free
//!   via-points `[q1 q2 q3 q4 q7]`, via-point-major (40 values, rad and m);
//! * control net: `[x_k (14), q_goal (7 joints, grapple hanging), obstacle parameters]`
//!   → `u_k` (5 accelerations, rad/s², m/s²).
//!
//! Obstacle parameters: none `[]`, wall `[h]`, trees `[x1, y1, x2, y2]` (m).

use crate::dynamics::{NX, State};
use crate::model::{ActuatedVector, JointVector, NA, NQ};
use serde::{Deserialize, Serialize};

/// Free via-points predicted by the via-point net (N = 10 knots minus start and goal).
pub const VIA_POINTS: usize = 8;
/// Outputs of the via-point net.
pub const VIA_POINT_OUTPUTS: usize = VIA_POINTS * NA;
/// Outputs of the control net.
pub const CONTROL_OUTPUTS: usize = NA;

/// Which learned planner a data set or model is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Policy {
    /// Trajectory level: one call gives the via-points (imitates VP-STO).
    ViaPoint,
    /// State–action level: one call per step gives the control (imitates iLQR-MPC).
    Control,
}

impl Policy {
    /// Name used on the command line and in files: `via-point`, `control`.
    pub fn name(self) -> &'static str {
        match self {
            Policy::ViaPoint => "via-point",
            Policy::Control => "control",
        }
    }

    pub fn from_name(name: &str) -> Option<Policy> {
        match name {
            "via-point" => Some(Policy::ViaPoint),
            "control" => Some(Policy::Control),
            _ => None,
        }
    }

    /// Input width for `obstacle_parameters` obstacle values.
    pub fn inputs(self, obstacle_parameters: usize) -> usize {
        obstacle_parameters
            + match self {
                Policy::ViaPoint => 2 * NA,
                Policy::Control => NX + NQ,
            }
    }

    pub fn outputs(self) -> usize {
        match self {
            Policy::ViaPoint => VIA_POINT_OUTPUTS,
            Policy::Control => CONTROL_OUTPUTS,
        }
    }
}

/// Via-point net input.
pub fn via_point_input(start: &ActuatedVector, goal: &ActuatedVector, obstacles: &[f64]) -> Vec<f32> {
    start.iter().chain(goal.iter()).chain(obstacles).map(|&v| v as f32).collect()
}

/// Via-point net target: the free via-points, via-point-major.
pub fn via_point_target(via_points: &[ActuatedVector]) -> Vec<f32> {
    via_points.iter().flat_map(|v| v.iter().map(|&x| x as f32)).collect()
}

/// The free via-points of a via-point net output (inverse of [`via_point_target`]).
pub fn via_points_from_output(out: &[f32]) -> Vec<ActuatedVector> {
    out.chunks_exact(NA).map(|c| ActuatedVector::from_fn(|i, _| c[i] as f64)).collect()
}

/// Control net input at state `x` towards `goal_q` (all 7 joints, grapple hanging).
pub fn control_input(x: &State, goal_q: &JointVector, obstacles: &[f64]) -> Vec<f32> {
    x.iter().chain(goal_q.iter()).chain(obstacles).map(|&v| v as f32).collect()
}

/// Obstacle parameters with the two trees swapped (the trees scenario's symmetry: both
/// orders are training samples). Other scenarios are returned unchanged.
pub fn swapped_trees(obstacles: &[f64]) -> Vec<f64> {
    if obstacles.len() == 4 {
        vec![obstacles[2], obstacles[3], obstacles[0], obstacles[1]]
    } else {
        obstacles.to_vec()
    }
}
