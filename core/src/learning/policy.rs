//! The two learned planners (thesis §3) built on a trained [`Network`]:
//!
//! * [`ViaPointPolicy`]: one network call gives the 8 free via-points; the clamped spline
//!   through start, via-points and goal is time-scaled to its minimal duration exactly as
//!   VP-STO's result is (limits kept at every phase), then sampled;
//! * [`ControlPolicy`]: the network gives `u_k` from the state at every step; the state is
//!   advanced with the crane's dynamics (4.10) — stopped after a given step count (the
//!   expert's, as in the thesis) or, without one, when the goal tolerance of the MPC is
//!   met or at a step cap. Controls are clamped to the acceleration limits, and a
//!   rollout whose state leaves the crane's limits stops as not having reached the goal,
//!   so that goals outside the training data give a finite, failed plan.

use super::features::{Policy, control_input, via_point_input, via_points_from_output};
use super::mlp::Workspace;
use super::network::Network;
use crate::dynamics::{State, split_state, step};
use crate::model::{ACTUATED, ActuatedVector, Data, Model, NA, NQ};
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
    #[error("the start state is not finite or far outside the crane's limits")]
    BadStart,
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

    /// The hanging-offset table its plans are sampled with (built once per policy).
    pub fn hanging(&self) -> &HangingOffset {
        &self.hanging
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
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Horizon {
    /// Exactly this many steps (the expert's count, as in the thesis' evaluation).
    Steps(usize),
    /// Until the MPC's goal tolerance holds, at most `cap` steps.
    UntilGoal { tolerance: GoalTolerance, cap: usize },
}

/// Why a control-net rollout stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum RolloutEnd {
    /// The goal tolerance holds ([`Horizon::UntilGoal`]).
    Reached,
    /// The given step count was applied ([`Horizon::Steps`]).
    StepCount,
    /// The step cap of [`Horizon::UntilGoal`] came without reaching the goal.
    StepCap,
    /// The network gave a non-finite control at this step (for a finite state); the
    /// trajectory ends at the state it was given.
    NonFinite { step: usize },
    /// The state left the region a crane can be in at this step (see
    /// [`DIVERGENCE_MARGIN`]); the trajectory ends at the last state inside it.
    LeftLimits { step: usize, detail: String },
}

impl RolloutEnd {
    /// Short machine-readable key: `goal_reached`, `step_count`, `step_cap`,
    /// `non_finite_control`, `left_limits`.
    pub fn key(&self) -> &'static str {
        match self {
            RolloutEnd::Reached => "goal_reached",
            RolloutEnd::StepCount => "step_count",
            RolloutEnd::StepCap => "step_cap",
            RolloutEnd::NonFinite { .. } => "non_finite_control",
            RolloutEnd::LeftLimits { .. } => "left_limits",
        }
    }

    /// One line for people; says "did not reach the goal" for every end but
    /// [`RolloutEnd::Reached`] and [`RolloutEnd::StepCount`].
    pub fn describe(&self, steps: usize) -> String {
        match self {
            RolloutEnd::Reached => format!("within tolerance after {steps} steps"),
            RolloutEnd::StepCount => format!("stopped after the given {steps} steps"),
            RolloutEnd::StepCap => format!("did not reach the goal: {steps} steps without reaching it"),
            RolloutEnd::NonFinite { step } => {
                format!("did not reach the goal: the network output is not finite at step {step}")
            }
            RolloutEnd::LeftLimits { step, detail } => {
                format!("did not reach the goal: the state left the crane's limits at step {step} ({detail})")
            }
        }
    }
}

/// How far outside its limits the state of a rollout may go before the rollout is
/// stopped as diverged: positions beyond a limit by more than this share of the joint's
/// range, velocities above `1 + DIVERGENCE_MARGIN` times the limit. Smaller violations
/// are kept: they are part of what the evaluation measures.
pub const DIVERGENCE_MARGIN: f64 = 0.5;

/// A control-net rollout.
#[derive(Clone, Debug)]
pub struct ControlRollout {
    /// Samples every `model.sampling_time` with the applied controls: the network's,
    /// clamped to the acceleration limits, all finite.
    pub trajectory: Trajectory,
    /// The goal tolerance was met (only with [`Horizon::UntilGoal`]).
    pub reached: bool,
    /// Why the rollout stopped.
    pub end: RolloutEnd,
    /// Steps at which the clamp changed at least one control.
    pub clamped_steps: usize,
    /// Largest `|u_i| / u_max,i` the network asked for, before the clamp (> 1: it acted).
    pub max_control_ratio: f64,
    /// Network calls and dynamics steps, s.
    pub compute_time_s: f64,
}

/// The state–action policy (imitates iLQR-MPC).
#[derive(Debug)]
pub struct ControlPolicy {
    net: Network,
    ws: Workspace,
}

/// The first joint of `x` outside the rollout region (see [`DIVERGENCE_MARGIN`]), named.
fn outside_limits(model: &Model, x: &State) -> Option<String> {
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Some(format!("state entry {i} is {}", x[i]));
    }
    let (q, qd) = split_state(x);
    let l = &model.limits;
    let (lo, hi) = l.position_bounds(&q);
    for j in 0..NQ {
        let margin = DIVERGENCE_MARGIN * (hi[j] - lo[j]);
        if q[j] < lo[j] - margin || q[j] > hi[j] + margin {
            return Some(format!(
                "q{} = {:.3} outside [{:.3}, {:.3}] by more than the margin",
                j + 1,
                q[j],
                lo[j],
                hi[j]
            ));
        }
        if qd[j].abs() > (1.0 + DIVERGENCE_MARGIN) * l.velocity[j] {
            return Some(format!(
                "|q̇{}| = {:.3} above {:.2} times its limit {}",
                j + 1,
                qd[j].abs(),
                1.0 + DIVERGENCE_MARGIN,
                l.velocity[j]
            ));
        }
    }
    None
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
    /// hanging), as the network gives it (not clamped).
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

    /// Roll the policy out from `x0` towards the actuated goal `goal_qa`: each control
    /// clamped to the acceleration limits, the state advanced with (4.10). Stops at the
    /// horizon, or without reaching the goal when the network's control is not finite
    /// or the state leaves the limits by more than [`DIVERGENCE_MARGIN`]; every number
    /// returned is finite. Errors only for a non-finite or diverged `x0`.
    pub fn rollout(
        &mut self,
        model: &Model,
        x0: &State,
        goal_qa: &ActuatedVector,
        obstacles: &[f64],
        horizon: Horizon,
    ) -> Result<ControlRollout, PolicyError> {
        let t0 = web_time::Instant::now();
        if outside_limits(model, x0).is_some() {
            return Err(PolicyError::BadStart);
        }
        let goal = GoalCheck::new(model, goal_qa);
        let mut data = Data::new(model);
        let (cap, tolerance) = match horizon {
            Horizon::Steps(n) => (n, None),
            Horizon::UntilGoal { tolerance, cap } => (cap, Some(tolerance)),
        };
        let reached =
            |data: &mut Data, x: &State| tolerance.is_some_and(|tol| goal.reached(model, data, x, &tol));
        let u_max = model.limits.acceleration;
        let mut x = *x0;
        let (q, qd) = split_state(&x);
        let (mut qs, mut qds, mut us) = (vec![q], vec![qd], Vec::new());
        let (mut clamped_steps, mut max_control_ratio) = (0, 0.0f64);
        let mut end = None;
        if reached(&mut data, &x) {
            end = Some(RolloutEnd::Reached);
        }
        while end.is_none() && us.len() < cap {
            let step_index = us.len();
            let raw = match self.control(&x, &goal.goal_q, obstacles) {
                Ok(u) => u,
                Err(_) => {
                    end = Some(RolloutEnd::NonFinite { step: step_index });
                    break;
                }
            };
            let u = ActuatedVector::from_fn(|i, _| raw[i].clamp(-u_max[i], u_max[i]));
            if u != raw {
                clamped_steps += 1;
            }
            for i in 0..NA {
                max_control_ratio = max_control_ratio.max(raw[i].abs() / u_max[i]);
            }
            let next = step(model, &mut data, &x, &u);
            if let Some(detail) = outside_limits(model, &next) {
                end = Some(RolloutEnd::LeftLimits { step: step_index, detail });
                break;
            }
            x = next;
            let (q, qd) = split_state(&x);
            qs.push(q);
            qds.push(qd);
            us.push(u);
            if reached(&mut data, &x) {
                end = Some(RolloutEnd::Reached);
            }
        }
        let end = end.unwrap_or(match horizon {
            Horizon::Steps(_) => RolloutEnd::StepCount,
            Horizon::UntilGoal { .. } => RolloutEnd::StepCap,
        });
        Ok(ControlRollout {
            trajectory: Trajectory { dt: model.sampling_time, q: qs, qd: qds, u: Some(us) },
            reached: end == RolloutEnd::Reached,
            end,
            clamped_steps,
            max_control_ratio,
            compute_time_s: t0.elapsed().as_secs_f64(),
        })
    }
}
