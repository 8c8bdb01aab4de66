//! The two learned planners (thesis §3) built on a trained [`Network`]:
//!
//! * [`ViaPointPolicy`]: one network call gives the 8 free via-points; the clamped spline
//!   through start, via-points and goal is time-scaled to its minimal duration exactly as
//!   VP-STO's result is (limits kept at every phase), then sampled;
//! * [`ControlPolicy`]: the network gives `u_k` from the state at every step; the state is
//!   advanced with the crane's dynamics (4.10) — stopped after a given step count (the
//!   expert's, as in the thesis) or, without one, when the goal tolerance of the MPC is
//!   met or at a step cap.

use super::features::{Policy, control_input, via_point_input, via_points_from_output};
use super::mlp::Workspace;
use super::network::Network;
use crate::dynamics::{State, split_state, step};
use crate::model::{ACTUATED, ActuatedVector, Data, Model, NA};
use crate::planners::Trajectory;
use crate::planners::ilqr::{GoalCheck, GoalTolerance};
use crate::trajectory::{HangingOffset, Spline, crane_trajectory};

/// Why a network cannot serve as a policy.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    #[error("the network was trained as a {found:?} policy, not {expected:?}")]
    WrongPolicy { found: String, expected: &'static str },
    #[error(
        "the network takes {found} inputs; a {policy} net for this scenario needs {expected} ({obstacles} obstacle parameters)"
    )]
    WrongInputs { policy: &'static str, found: usize, expected: usize, obstacles: usize },
    #[error("the network gives {found} outputs; a {policy} net gives {expected}")]
    WrongOutputs { policy: &'static str, found: usize, expected: usize },
    #[error("the network output is not finite for this problem")]
    NonFinite,
}

fn check(net: &Network, policy: Policy, obstacles: usize) -> Result<(), PolicyError> {
    if net.policy != policy.name() {
        return Err(PolicyError::WrongPolicy { found: net.policy.clone(), expected: policy.name() });
    }
    let expected = policy.inputs(obstacles);
    if net.inputs() != expected {
        return Err(PolicyError::WrongInputs {
            policy: policy.name(),
            found: net.inputs(),
            expected,
            obstacles,
        });
    }
    if net.outputs() != policy.outputs() {
        return Err(PolicyError::WrongOutputs {
            policy: policy.name(),
            found: net.outputs(),
            expected: policy.outputs(),
        });
    }
    Ok(())
}

/// A via-point net's plan.
#[derive(Clone, Debug)]
pub struct ViaPointPlan {
    pub via_points: Vec<ActuatedVector>,
    /// Minimal duration of the spline under the velocity and acceleration limits, s.
    pub duration: f64,
    pub trajectory: Trajectory,
    /// Network call, spline and time scaling (not the dense sampling), s.
    pub plan_time_s: f64,
}

/// The trajectory-level policy (imitates VP-STO).
#[derive(Debug)]
pub struct ViaPointPolicy {
    net: Network,
    ws: Workspace,
    hanging: HangingOffset,
    v_max: Vec<f64>,
    a_max: Vec<f64>,
}

impl ViaPointPolicy {
    /// Wrap `net` for a scenario with `obstacles` obstacle parameters (0, 1 or 4).
    pub fn new(model: &Model, net: Network, obstacles: usize) -> Result<Self, PolicyError> {
        check(&net, Policy::ViaPoint, obstacles)?;
        let ws = net.workspace();
        Ok(ViaPointPolicy {
            net,
            ws,
            hanging: HangingOffset::new(model),
            v_max: ACTUATED.iter().map(|&i| model.limits.velocity[i]).collect(),
            a_max: model.limits.acceleration.iter().copied().collect(),
        })
    }

    pub fn network(&self) -> &Network {
        &self.net
    }

    /// Via-points and minimal duration for `start` → `goal` among `obstacles` (no sampling:
    /// what the workbench re-runs while the user drags).
    pub fn via_points(
        &mut self,
        start: &ActuatedVector,
        goal: &ActuatedVector,
        obstacles: &[f64],
    ) -> Result<(Spline, Vec<ActuatedVector>, f64), PolicyError> {
        let input = via_point_input(start, goal, obstacles);
        let mut out = vec![0.0f32; self.net.outputs()];
        self.net.predict(&input, &mut out, &mut self.ws);
        if out.iter().any(|v| !v.is_finite()) {
            return Err(PolicyError::NonFinite);
        }
        let via = via_points_from_output(&out);
        let via_rows: Vec<Vec<f64>> = via.iter().map(|v| v.iter().copied().collect()).collect();
        let spline = Spline::through(start.as_slice(), &via_rows, goal.as_slice());
        let t = spline.exact_min_duration(&self.v_max, &self.a_max);
        Ok((spline, via, t))
    }

    /// The full plan, sampled every `dt` seconds with the grapple hanging.
    pub fn plan(
        &mut self,
        start: &ActuatedVector,
        goal: &ActuatedVector,
        obstacles: &[f64],
        dt: f64,
    ) -> Result<ViaPointPlan, PolicyError> {
        let t0 = web_time::Instant::now();
        let (spline, via_points, duration) = self.via_points(start, goal, obstacles)?;
        let plan_time_s = t0.elapsed().as_secs_f64();
        let trajectory = crane_trajectory(&spline, duration, dt, &self.hanging);
        Ok(ViaPointPlan { via_points, duration, trajectory, plan_time_s })
    }
}

/// How a control-net rollout ends.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Horizon {
    /// Exactly this many steps (the expert's count, as in the thesis' evaluation).
    Steps(usize),
    /// Until the MPC's goal tolerance holds, at most `cap` steps.
    UntilGoal { tolerance: GoalTolerance, cap: usize },
}

/// A control-net rollout.
#[derive(Clone, Debug)]
pub struct ControlRollout {
    /// Samples every `model.sampling_time`, with the network's controls (not clamped:
    /// limit violations are part of what the evaluation measures).
    pub trajectory: Trajectory,
    /// The goal tolerance was met (only with [`Horizon::UntilGoal`]).
    pub reached: bool,
    /// Network calls and dynamics steps, s.
    pub compute_time_s: f64,
}

/// The state–action policy (imitates iLQR-MPC).
#[derive(Debug)]
pub struct ControlPolicy {
    net: Network,
    ws: Workspace,
}

impl ControlPolicy {
    pub fn new(net: Network, obstacles: usize) -> Result<Self, PolicyError> {
        check(&net, Policy::Control, obstacles)?;
        let ws = net.workspace();
        Ok(ControlPolicy { net, ws })
    }

    pub fn network(&self) -> &Network {
        &self.net
    }

    /// One network call: the control at state `x` towards `goal_q` (7 joints, grapple
    /// hanging).
    pub fn control(
        &mut self,
        x: &State,
        goal_q: &crate::model::JointVector,
        obstacles: &[f64],
    ) -> Result<ActuatedVector, PolicyError> {
        let input = control_input(x, goal_q, obstacles);
        let mut out = [0.0f32; NA];
        self.net.predict(&input, &mut out, &mut self.ws);
        if out.iter().any(|v| !v.is_finite()) {
            return Err(PolicyError::NonFinite);
        }
        Ok(ActuatedVector::from_fn(|i, _| f64::from(out[i])))
    }

    /// Roll the policy out from `x0` towards the actuated goal `goal_qa`.
    pub fn rollout(
        &mut self,
        model: &Model,
        x0: &State,
        goal_qa: &ActuatedVector,
        obstacles: &[f64],
        horizon: Horizon,
    ) -> Result<ControlRollout, PolicyError> {
        let t0 = web_time::Instant::now();
        let goal = GoalCheck::new(model, goal_qa);
        let mut data = Data::new(model);
        let (cap, tolerance) = match horizon {
            Horizon::Steps(n) => (n, None),
            Horizon::UntilGoal { tolerance, cap } => (cap, Some(tolerance)),
        };
        let reached = |data: &mut Data, x: &State| {
            tolerance.is_some_and(|tol| tol.holds(&goal.measure(model, data, x)))
        };
        let mut x = *x0;
        let (q, qd) = split_state(&x);
        let (mut qs, mut qds, mut us) = (vec![q], vec![qd], Vec::new());
        let mut done = reached(&mut data, &x);
        while !done && us.len() < cap {
            let u = self.control(&x, &goal.goal_q, obstacles)?;
            x = step(model, &mut data, &x, &u);
            let (q, qd) = split_state(&x);
            qs.push(q);
            qds.push(qd);
            us.push(u);
            done = reached(&mut data, &x);
        }
        Ok(ControlRollout {
            trajectory: Trajectory { dt: model.sampling_time, q: qs, qd: qds, u: Some(us) },
            reached: done,
            compute_time_s: t0.elapsed().as_secs_f64(),
        })
    }
}
