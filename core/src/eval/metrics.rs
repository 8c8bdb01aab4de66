//! Per-trajectory metrics of the thesis' evaluation (§4.2), as plain functions of a
//! trajectory, the crane's limits and the goal.

use crate::dynamics::grapple_energy;
use crate::kinematics::{forward_kinematics, gripper_position, hanging_configuration};
use crate::model::{ACTUATED, ActuatedVector, Data, JointVector, Limits, Model, NQ};
use crate::planners::Trajectory;

/// Share of `true` in `collided` (0 for an empty slice): the collision rate.
pub fn collision_rate(collided: &[bool]) -> f64 {
    if collided.is_empty() {
        return 0.0;
    }
    collided.iter().filter(|&&c| c).count() as f64 / collided.len() as f64
}

/// Duration of a net trajectory relative to the expert's (1 = as long; thesis Fig. 4.6
/// plots it in %). `None` when the expert duration is not positive.
pub fn relative_duration(net_s: f64, expert_s: f64) -> Option<f64> {
    (expert_s > 0.0 && net_s.is_finite()).then(|| net_s / expert_s)
}

/// Largest limit violations of a trajectory, normalised as in thesis §4.2.1 (Fig. 4.11):
/// the excess of a joint position over its limit divided by that joint's permissible
/// range, the excess of a speed or a control over its maximum divided by that maximum.
/// 0 = every value within its limit; 0.026 = 2.6 % over.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LimitViolations {
    /// max over joints and time of `max(0, q − q_max, q_min − q) / (q_max − q_min)`.
    pub joint: f64,
    /// max over joints and time of `max(0, |q̇| − q̇_max) / q̇_max`.
    pub velocity: f64,
    /// max over the actuated joints and steps of `max(0, |u| − u_max) / u_max`.
    pub control: f64,
}

/// [`LimitViolations`] of `traj` under `limits` (q5's range relative to its hanging value
/// where the limits say so).
///
/// Exact for the constant-acceleration motion between samples that the discrete dynamics
/// (4.10) and [`Trajectory::sample`] assume: speeds are linear between samples, so their
/// extremes are at samples; a position can peak inside an interval where the speed changes
/// sign, at `q − q̇²/(2a)`, and that point is checked too. Controls are the trajectory's
/// own (`traj.u`, the network's raw outputs) if it has them, else the accelerations
/// between samples.
pub fn limit_violations(limits: &Limits, traj: &Trajectory) -> LimitViolations {
    let mut v = LimitViolations::default();
    let mut position = |q: &JointVector| {
        let (lo, hi) = limits.position_bounds(q);
        for j in 0..NQ {
            let over = (lo[j] - q[j]).max(q[j] - hi[j]).max(0.0) / (hi[j] - lo[j]);
            v.joint = v.joint.max(over);
        }
    };
    for q in &traj.q {
        position(q);
    }
    for k in 0..traj.len().saturating_sub(1) {
        let (qd0, qd1) = (traj.qd[k], traj.qd[k + 1]);
        if (0..NQ).any(|j| qd0[j] * qd1[j] < 0.0) {
            let a = traj.acceleration(k);
            // Each joint that turns inside the interval peaks at its own time.
            let mut q = traj.q[k];
            for j in 0..NQ {
                if qd0[j] * qd1[j] < 0.0 && a[j] != 0.0 {
                    q[j] = traj.q[k][j] - qd0[j] * qd0[j] / (2.0 * a[j]);
                }
            }
            position(&q);
        }
    }
    for qd in &traj.qd {
        for j in 0..NQ {
            let vmax = limits.velocity[j];
            v.velocity = v.velocity.max((qd[j].abs() - vmax).max(0.0) / vmax);
        }
    }
    let mut control = |u: &ActuatedVector| {
        for i in 0..ACTUATED.len() {
            let umax = limits.acceleration[i];
            v.control = v.control.max((u[i].abs() - umax).max(0.0) / umax);
        }
    };
    match &traj.u {
        Some(us) => us.iter().for_each(&mut control),
        None => (0..traj.len().saturating_sub(1)).for_each(|k| {
            let a = traj.acceleration(k);
            control(&ActuatedVector::from_fn(|i, _| a[ACTUATED[i]]));
        }),
    }
    v
}

/// How far a trajectory's end state is from its goal (thesis Figs. 4.12–4.14).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GoalErrors {
    /// Distance of the final gripper point from the goal's (grapple hanging), m.
    pub gripper: f64,
    /// `|q_end − q_goal|` per joint, natural order (q5, q6 against their hanging values at
    /// the goal), rad (q4 in m).
    pub position: JointVector,
    /// `|q̇_end|` per joint (the goal is at rest), rad/s (q4 in m/s).
    pub velocity: JointVector,
    /// Normalised remaining grapple energy in the end state: 0 at rest in equilibrium, 1 at
    /// rest deflected 90° ([`crate::dynamics::GrappleEnergy::normalized`]).
    pub energy: f64,
}

/// [`GoalErrors`] of the last sample of `traj` against the goal `goal_qa` (actuated joints,
/// grapple hanging at rest). `None` for an empty trajectory.
pub fn goal_errors(model: &Model, traj: &Trajectory, goal_qa: &ActuatedVector) -> Option<GoalErrors> {
    let (q, qd) = (traj.q.last()?, traj.qd.last()?);
    let mut data = Data::new(model);
    let goal_q = hanging_configuration(model, goal_qa);
    forward_kinematics(model, &mut data, &goal_q);
    let goal_p = gripper_position(model, &data);
    forward_kinematics(model, &mut data, q);
    let gripper = (gripper_position(model, &data) - goal_p).norm();
    let energy = grapple_energy(model, &mut data, q, qd).normalized;
    Some(GoalErrors { gripper, position: (q - goal_q).abs(), velocity: qd.abs(), energy })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::hanging_equilibrium;

    /// A pose in the middle of every position range (q5's range follows q2, q3).
    fn mid_pose(model: &Model) -> JointVector {
        let lim = &model.limits;
        let (lo, hi) = lim.position_bounds(&crate::kinematics::start_configuration(model));
        let (lo, hi) = lim.position_bounds(&((lo + hi) * 0.5));
        (lo + hi) * 0.5
    }

    fn traj(q: Vec<JointVector>, qd: Vec<JointVector>, u: Option<Vec<ActuatedVector>>) -> Trajectory {
        Trajectory { dt: 0.1, q, qd, u }
    }

    #[test]
    fn rate_and_duration_ratio() {
        assert_eq!(collision_rate(&[true, false, false, true]), 0.5);
        assert_eq!(collision_rate(&[]), 0.0);
        assert!((relative_duration(11.4, 10.0).unwrap() - 1.14).abs() < 1e-12);
        assert_eq!(relative_duration(1.0, 0.0), None);
    }

    #[test]
    fn violations_are_normalised_by_range_and_maximum() {
        let model = Model::default_crane();
        let lim = &model.limits;
        // A pose in the middle of every range, at rest: no violation.
        let mid = mid_pose(&model);
        let rest = JointVector::zeros();
        let t = traj(vec![mid, mid], vec![rest, rest], Some(vec![ActuatedVector::zeros()]));
        assert_eq!(limit_violations(lim, &t), LimitViolations::default());

        // q2 above its upper limit by 10 % of its range; q̇1 at 1.5 × its maximum (with
        // the same speed at both samples, so no turning point); u3 at −2 × its maximum.
        let mut q = mid;
        q[1] = lim.position_upper[1] + 0.1 * (lim.position_upper[1] - lim.position_lower[1]);
        let mut qd = rest;
        qd[0] = 1.5 * lim.velocity[0];
        let mut u = ActuatedVector::zeros();
        u[2] = -2.0 * lim.acceleration[2];
        let t = traj(vec![q, q], vec![qd, qd], Some(vec![u]));
        let v = limit_violations(lim, &t);
        assert!((v.joint - 0.1).abs() < 1e-12, "{v:?}");
        assert!((v.velocity - 0.5).abs() < 1e-12, "{v:?}");
        assert!((v.control - 1.0).abs() < 1e-12, "{v:?}");
    }

    #[test]
    fn a_position_peak_between_samples_is_found() {
        let model = Model::default_crane();
        let lim = &model.limits;
        let mut q0 = mid_pose(&model);
        let (lo, hi) = lim.position_bounds(&q0);
        // q4 (index 3) starts 1 cm below its upper limit moving up at 0.2 m/s and is braked
        // to −0.2 m/s within dt = 0.1 s: a = −4 m/s², peak q0 + v²/(2|a|) = q0 + 5 mm — inside.
        // Starting 1 mm below instead, the peak is 4 mm over the limit.
        let range = hi[3] - lo[3];
        for (gap, expected) in [(0.01, 0.0), (0.001, 0.004 / range)] {
            q0[3] = hi[3] - gap;
            let mut q1 = q0;
            q1[3] = q0[3]; // symmetric braking ends where it started
            let (mut v0, mut v1) = (JointVector::zeros(), JointVector::zeros());
            v0[3] = 0.2;
            v1[3] = -0.2;
            let v = limit_violations(lim, &traj(vec![q0, q1], vec![v0, v1], None));
            assert!((v.joint - expected).abs() < 1e-12, "gap {gap}: {v:?}");
            // Without controls, the acceleration between samples is the control: 4 m/s² is
            // 3 × over q4's 1 m/s².
            assert!((v.control - (4.0 - lim.acceleration[3]) / lim.acceleration[3]).abs() < 1e-12);
        }
    }

    #[test]
    fn goal_errors_at_the_goal_are_zero_and_a_known_offset_is_measured() {
        let model = Model::default_crane();
        let goal_qa = ActuatedVector::from([0.3, 0.6, 0.4, 1.0, 0.5]);
        let eq = hanging_equilibrium(&model, &goal_qa);
        let at_goal = hanging_configuration(&model, &goal_qa);
        assert!((at_goal[4] - eq.q5).abs() < 1e-12);
        let rest = JointVector::zeros();
        let e = goal_errors(&model, &traj(vec![at_goal], vec![rest], None), &goal_qa).unwrap();
        assert!(e.gripper < 1e-12 && e.position.amax() < 1e-12 && e.velocity.amax() == 0.0);
        assert!(e.energy.abs() < 1e-9, "{e:?}");

        // Telescope 10 cm short, at rest, grapple hanging: each stage moves along the jib
        // (DH rows 4 and 5 both use q4), so the gripper is 2 × 10 cm off; q4's error 0.1 m.
        let mut qa = goal_qa;
        qa[3] -= 0.1;
        let short = hanging_configuration(&model, &qa);
        let mut qd = rest;
        qd[5] = 0.25;
        let e = goal_errors(&model, &traj(vec![short], vec![qd], None), &goal_qa).unwrap();
        assert!((e.gripper - 0.2).abs() < 1e-6, "{e:?}");
        assert!((e.position[3] - 0.1).abs() < 1e-12);
        assert_eq!(e.velocity[5], 0.25);
        assert!(e.energy > 0.0, "a swinging q6 leaves energy");

        // At rest deflected 90° in q5 from equilibrium: energy 1 by the normalisation.
        let mut q = at_goal;
        q[4] += std::f64::consts::FRAC_PI_2;
        let e = goal_errors(&model, &traj(vec![q], vec![rest], None), &goal_qa).unwrap();
        assert!((e.energy - 1.0).abs() < 1e-9, "{e:?}");
    }
}
