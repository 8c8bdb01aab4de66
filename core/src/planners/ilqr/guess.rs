//! Initial control guess "lift, swing, lower" for goals whose direct path is blocked (the
//! start pose is parked above the truck bed, between the stake walls): joint-space PD
//! tracking of a piecewise reference — raise the boom to the pose of highest gripper,
//! slew q1 (and turn q7) to the goal, then go to the goal — simulated on the dynamics with
//! the controls and velocities clamped to 90 % of the limits.

use crate::dynamics::{State, split_state, step};
use crate::kinematics::{forward_kinematics, gripper_position, hanging_configuration};
use crate::model::{ACTUATED, ActuatedVector, Data, Model, NA, actuated_part};

/// Actuated pose `[q1 q2 q3 q4 q7]` with `q1`, `q4`, `q7` of `from` and the boom angles
/// `q2`, `q3` of highest hanging gripper over a coarse grid inside the limits.
pub fn lift_pose(model: &Model, data: &mut Data, from: &ActuatedVector) -> ActuatedVector {
    let l = &model.limits;
    let mut best = (*from, f64::NEG_INFINITY);
    let steps = 8;
    for i in 0..=steps {
        for j in 0..=steps {
            let mut qa = *from;
            let f = |k: usize, s: usize| {
                l.position_lower[k]
                    + 0.1
                    + (l.position_upper[k] - l.position_lower[k] - 0.2) * s as f64 / steps as f64
            };
            qa[1] = f(1, i);
            qa[2] = f(2, j);
            forward_kinematics(model, data, &hanging_configuration(model, &qa));
            let z = gripper_position(model, data).z;
            if z > best.1 {
                best = (qa, z);
            }
        }
    }
    best.0
}

/// `n` controls that drive the crane from `x0` through the lift pose to `goal_qa`.
pub fn lift_swing_guess(
    model: &Model,
    x0: &State,
    goal_qa: &ActuatedVector,
    n: usize,
) -> Vec<ActuatedVector> {
    let mut data = Data::new(model);
    let (q0, _) = split_state(x0);
    let start = actuated_part(&q0);
    let lift = lift_pose(model, &mut data, &start);
    let mut swung = lift;
    swung[0] = goal_qa[0];
    swung[4] = goal_qa[4];
    let (t1, t2) = (n * 3 / 10, n * 13 / 20);
    let smooth = |s: f64| {
        let s = s.clamp(0.0, 1.0);
        s * s * (3.0 - 2.0 * s)
    };
    let reference = |k: usize| -> ActuatedVector {
        if k < t1 {
            start + (lift - start) * smooth(k as f64 / t1 as f64)
        } else if k < t2 {
            lift + (swung - lift) * smooth((k - t1) as f64 / (t2 - t1) as f64)
        } else {
            swung + (goal_qa - swung) * smooth((k - t2) as f64 / (n - t2) as f64)
        }
    };
    let ts = model.sampling_time;
    let (kp, kd) = (4.0, 4.0);
    let mut x = *x0;
    let mut us = Vec::with_capacity(n);
    for k in 0..n {
        let (q, qd) = split_state(&x);
        let r = reference(k + 1);
        let mut u = ActuatedVector::zeros();
        for i in 0..NA {
            let j = ACTUATED[i];
            let a = 0.9 * model.limits.acceleration[i];
            let v = 0.9 * model.limits.velocity[j];
            let want = (kp * (r[i] - q[j]) - kd * qd[j]).clamp(-a, a);
            // Keep the next velocity inside ±v.
            u[i] = want.clamp((-v - qd[j]) / ts, (v - qd[j]) / ts).clamp(-a, a);
        }
        us.push(u);
        x = step(model, &mut data, &x, &u);
    }
    us
}
