//! Dense validation of a planned trajectory: exact collision queries and limit checks at
//! many more points than a planner looked at, so that collisions slipping between its
//! evaluation points are caught.

use super::Trajectory;
use crate::collision::CollisionChecker;
use crate::kinematics::{forward_kinematics, gripper_position, hanging_configuration};
use crate::model::{ACTUATED, ActuatedVector, Data, JointVector, Model, NQ};

/// Minimum number of points a trajectory is checked at.
pub const MIN_VALIDATION_POINTS: usize = 1000;

/// Result of [`validate`]. Ratios are relative to the control-safe limits (1 = at the
/// limit, > 1 = violated).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct Validation {
    /// Points checked.
    pub points: usize,
    /// No crane body touches an obstacle at any checked point.
    pub collision_free: bool,
    /// Smallest signed distance over all pairs and points, m (negative = deepest penetration).
    pub min_clearance: f64,
    /// Largest position-limit violation, normalised by the joint's range (0 = within).
    pub max_position_violation: f64,
    /// max |q̇_i| / q̇_max,i over joints and points.
    pub max_velocity_ratio: f64,
    /// max |q̈_i| / q̈_max,i over the actuated joints and intervals.
    pub max_acceleration_ratio: f64,
    /// Distance of the final gripper point from the goal's (grapple hanging), m.
    pub goal_error: f64,
}

/// Collision part of a dense check, see [`dense_clearance`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clearance {
    /// No crane body touches an obstacle at any checked point.
    pub collision_free: bool,
    /// Smallest signed distance over all pairs and points, m (negative = deepest
    /// penetration; infinite for a scene without obstacle pairs).
    pub min_clearance: f64,
}

/// Exact collision queries at `points` times equally spaced over `traj` (both ends
/// included; one point at `t = 0` for `points <= 1`), positions and velocities by
/// [`Trajectory::sample`]. `each` sees every checked `(q, q̇)` (for limit checks). The
/// dense collision check of [`validate`] and of the swing replay
/// ([`crate::planners::swing`]).
pub fn dense_clearance(
    model: &Model,
    checker: &mut CollisionChecker,
    data: &mut Data,
    traj: &Trajectory,
    points: usize,
    each: &mut dyn FnMut(&JointVector, &JointVector),
) -> Clearance {
    let duration = traj.duration();
    let n = points.max(1);
    let times = (0..n).map(|i| if n > 1 { duration * i as f64 / (n - 1) as f64 } else { 0.0 });
    clearance_at(model, checker, data, times.map(|t| traj.sample(t)), each)
}

/// [`dense_clearance`] at the given configurations and rates `(q, q̇)`.
pub fn clearance_at(
    model: &Model,
    checker: &mut CollisionChecker,
    data: &mut Data,
    points: impl IntoIterator<Item = (JointVector, JointVector)>,
    each: &mut dyn FnMut(&JointVector, &JointVector),
) -> Clearance {
    let mut c = Clearance { collision_free: true, min_clearance: f64::INFINITY };
    for (q, qd) in points {
        // The running minimum over every pair's signed distance; pairs whose bounding
        // boxes are farther apart than it are not queried (the same minimum, bit for bit).
        c.min_clearance = checker.min_signed_distance_folded(model, data, &q, c.min_clearance);
        if !checker.collision_free_at_update() {
            c.collision_free = false;
        }
        each(&q, &qd);
    }
    c
}

/// The collision verdict of [`dense_clearance`] alone: the same `points` times, the
/// boolean query ([`CollisionChecker::collision_free`]: bounding boxes, then GJK) instead
/// of every pair's signed distance, stopping at the first collision. Same verdict as
/// `dense_clearance(..).collision_free`, at a fraction of the cost.
pub fn points_collision_free(
    model: &Model,
    checker: &mut CollisionChecker,
    data: &mut Data,
    traj: &Trajectory,
    points: usize,
) -> bool {
    let duration = traj.duration();
    let n = points.max(1);
    (0..n).all(|i| {
        let t = if n > 1 { duration * i as f64 / (n - 1) as f64 } else { 0.0 };
        checker.collision_free(model, data, &traj.sample(t).0)
    })
}

/// The collision verdict of [`validate`] alone (`validate(..).collision_free`, same
/// points), by [`points_collision_free`]: what a planner that only needs to accept or
/// reject a plan computes.
pub fn collision_free_dense(model: &Model, checker: &mut CollisionChecker, traj: &Trajectory) -> bool {
    let n = MIN_VALIDATION_POINTS.max(traj.len());
    points_collision_free(model, checker, &mut Data::new(model), traj, n)
}

/// Check `traj` densely (at least [`MIN_VALIDATION_POINTS`] points, and every sample)
/// against the scene of `checker` and the limits of `model`; `goal_qa` is the goal.
pub fn validate(
    model: &Model,
    checker: &mut CollisionChecker,
    traj: &Trajectory,
    goal_qa: &ActuatedVector,
) -> Validation {
    let mut data = Data::new(model);
    let limits = &model.limits;
    let n = MIN_VALIDATION_POINTS.max(traj.len());
    let mut v = Validation {
        points: n,
        collision_free: true,
        min_clearance: f64::INFINITY,
        max_position_violation: 0.0,
        max_velocity_ratio: 0.0,
        max_acceleration_ratio: 0.0,
        goal_error: 0.0,
    };
    let clearance = dense_clearance(model, checker, &mut data, traj, n, &mut |q, qd| {
        let (lo, hi) = limits.position_bounds(q);
        for j in 0..NQ {
            let over = (lo[j] - q[j]).max(q[j] - hi[j]).max(0.0) / (hi[j] - lo[j]);
            v.max_position_violation = v.max_position_violation.max(over);
            v.max_velocity_ratio = v.max_velocity_ratio.max(qd[j].abs() / limits.velocity[j]);
        }
    });
    v.collision_free = clearance.collision_free;
    v.min_clearance = clearance.min_clearance;
    for k in 0..traj.len().saturating_sub(1) {
        let a = traj.acceleration(k);
        for (i, &j) in ACTUATED.iter().enumerate() {
            v.max_acceleration_ratio = v.max_acceleration_ratio.max(a[j].abs() / limits.acceleration[i]);
        }
    }
    if let Some(last) = traj.q.last() {
        forward_kinematics(model, &mut data, last);
        let end = gripper_position(model, &data);
        forward_kinematics(model, &mut data, &hanging_configuration(model, goal_qa));
        v.goal_error = (end - gripper_position(model, &data)).norm();
    }
    v
}
