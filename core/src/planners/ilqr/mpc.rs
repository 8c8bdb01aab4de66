//! The MPC driver (thesis §4.2): solve the AL-iLQR problem from the current state, apply
//! the first control to the simulated crane ([`crate::dynamics::step`] on the same model),
//! shift the controls and multipliers one stage, warm-start, repeat until the state is
//! within [`GoalTolerance`] of the goal (grapple calmed) or the step cap.
//!
//! Cost control: the first solve runs to convergence (caps of [`IlqrSettings`]); every
//! re-solve runs only [`MpcSettings::resolve_iterations`] iLQR iterations followed by one
//! dual update if constraints are violated. Because the plant is the model itself, the
//! shifted solution is exactly consistent with the new state, so only the last stage has
//! to be linearised anew before a re-solve, and once a feasible plan's prediction reaches
//! the goal tolerance the re-solves stop ([`MpcSettings::stop_resolving_at_goal`]).

use super::al_ilqr::{AlIlqr, IlqrSettings, SolveReport};
use super::guess::lift_swing_guess;
use super::profile::IlqrProfile;
use crate::dynamics::{State, grapple_energy, split_state, state_at_rest, step};
use crate::kinematics::{forward_kinematics, gripper_position, hanging_configuration};
use crate::model::{ActuatedVector, Data, Model, NA};
use crate::planners::{RunControl, StopKind, StopReason, Trajectory};
use crate::scene::Scene;
use web_time::Instant;

/// When the MPC counts the goal as reached.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(default)]
pub struct GoalTolerance {
    /// max |q_i − q_goal,i| over all 7 joints (q5, q6 against their hanging values), rad/m.
    pub position: f64,
    /// max |q̇_i| over all 7 joints, rad/s, m/s.
    pub velocity: f64,
    /// Normalised grapple energy ([`crate::dynamics::GrappleEnergy::normalized`]).
    pub energy: f64,
    /// Gripper distance from its goal position, m.
    pub gripper: f64,
}

impl GoalTolerance {
    /// Does a state at `d` from the goal count as arrived?
    pub fn holds(&self, d: &GoalDistance) -> bool {
        d.position <= self.position
            && d.velocity <= self.velocity
            && d.energy <= self.energy
            && d.gripper <= self.gripper
    }
}

/// How far a state is from a goal, in the measures of [`GoalTolerance`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalDistance {
    pub position: f64,
    pub velocity: f64,
    pub energy: f64,
    pub gripper: f64,
}

/// A goal at rest (actuated joints, grapple hanging) and its gripper position, for
/// measuring [`GoalDistance`]s.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalCheck {
    /// All 7 joints at the goal, q5 and q6 hanging.
    pub goal_q: crate::model::JointVector,
    /// Gripper position at the goal, world, m.
    pub goal_gripper: nalgebra::Vector3<f64>,
}

impl GoalCheck {
    pub fn new(model: &Model, goal_qa: &ActuatedVector) -> Self {
        let goal_q = hanging_configuration(model, goal_qa);
        let mut data = Data::new(model);
        forward_kinematics(model, &mut data, &goal_q);
        GoalCheck { goal_q, goal_gripper: gripper_position(model, &data) }
    }

    /// Distance of state `x` from the goal (`data` is scratch).
    pub fn measure(&self, model: &Model, data: &mut Data, x: &State) -> GoalDistance {
        let (q, qd) = split_state(x);
        let position = (q - self.goal_q).amax();
        let velocity = qd.amax();
        let energy = grapple_energy(model, data, &q, &qd).normalized;
        forward_kinematics(model, data, &q);
        let gripper = (gripper_position(model, data) - self.goal_gripper).norm();
        GoalDistance { position, velocity, energy, gripper }
    }

    /// `tolerance.holds(&self.measure(model, data, x))`, the cheapest measures first: the
    /// gripper position (one forward kinematics) only for a state within the joint
    /// tolerances, the grapple energy (a Newton solve for the hanging equilibrium) only
    /// where the gripper is within its tolerance too.
    pub fn reached(&self, model: &Model, data: &mut Data, x: &State, tolerance: &GoalTolerance) -> bool {
        let (q, qd) = split_state(x);
        // Each measure `<=` its tolerance, as in `holds` (a NaN measure fails).
        let joints = (q - self.goal_q).amax() <= tolerance.position && qd.amax() <= tolerance.velocity;
        if !joints {
            return false;
        }
        forward_kinematics(model, data, &q);
        let gripper = (gripper_position(model, data) - self.goal_gripper).norm() <= tolerance.gripper;
        if !gripper {
            return false;
        }
        grapple_energy(model, data, &q, &qd).normalized <= tolerance.energy
    }
}

impl Default for GoalTolerance {
    fn default() -> Self {
        GoalTolerance { position: 0.01, velocity: 0.01, energy: 1e-3, gripper: 0.03 }
    }
}

/// MPC settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(default)]
pub struct MpcSettings {
    pub ilqr: IlqrSettings,
    pub tolerance: GoalTolerance,
    /// Most control steps applied.
    pub step_cap: usize,
    /// iLQR iterations per warm-started re-solve.
    pub resolve_iterations: usize,
    /// Re-solve at every this many steps; in between the shifted plan is applied as is
    /// (exact here because the simulated plant is the model). 1 = classic MPC.
    pub resolve_every: usize,
    /// After a re-solve that leaves constraints violated the multipliers are updated;
    /// with this set the penalties are raised as well (μ ← φ μ).
    pub resolve_dual_update: bool,
    /// If the first solve ends farther than this from the goal (max joint error at x_N),
    /// it is retried from the other initial guess.
    pub retry_terminal_error: f64,
    /// Stop re-solving once the current plan is feasible (constraints within tolerance,
    /// controls inside the limits) and its prediction reaches the goal tolerance within
    /// the horizon: the simulated plant is the model, so the remaining steps follow the
    /// prediction exactly and further re-solves could only polish a plan that already
    /// does the job.
    pub stop_resolving_at_goal: bool,
}

impl Default for MpcSettings {
    fn default() -> Self {
        MpcSettings {
            ilqr: IlqrSettings::default(),
            tolerance: GoalTolerance::default(),
            step_cap: 150,
            resolve_iterations: 1,
            resolve_every: 1,
            resolve_dual_update: false,
            retry_terminal_error: 0.05,
            stop_resolving_at_goal: true,
        }
    }
}

/// Result of [`plan_mpc`].
#[derive(Clone, Debug, PartialEq)]
pub struct MpcReport {
    /// Goal reached within the tolerance before the step cap.
    pub success: bool,
    /// Control steps applied.
    pub steps: usize,
    /// Final gripper distance from the goal's, m.
    pub gripper_error: f64,
    /// Final max joint-position error (q5, q6 against hanging), rad/m.
    pub position_error: f64,
    /// Final max |q̇|.
    pub velocity: f64,
    /// Final normalised grapple energy.
    pub energy: f64,
    /// Wall time of the whole MPC run (solves and simulation), s.
    pub compute_time_s: f64,
    /// iLQR iterations over all solves.
    pub iterations: usize,
    /// The kept first solve started from the lift–swing–lower guess (else from zeros).
    pub used_lift_guess: bool,
    /// Report of the first (full) solve.
    pub initial_solve: SolveReport,
    /// Largest |u_i| / u_max,i the solver asked for, before the applied control was clamped
    /// to the limits (> 1: the clamp acted).
    pub max_control_ratio: f64,
    pub stop: StopReason,
    /// The applied trajectory (samples every `model.sampling_time`, with controls).
    pub trajectory: Trajectory,
    /// Wall time of the first solve (with its retry from the other guess), s.
    pub initial_solve_s: f64,
    /// Wall time of each applied MPC step (re-solve if any, plant step, shift, goal
    /// check), s; one entry per step.
    pub step_latency_s: Vec<f64>,
    /// Where the solver's time went over the whole run.
    pub profile: IlqrProfile,
}

/// Run the MPC from the model's start configuration (at rest) to `goal_qa`.
pub fn plan_mpc(model: &Model, scene: &Scene, goal_qa: &ActuatedVector, settings: &MpcSettings) -> MpcReport {
    plan_mpc_from(
        model,
        scene,
        &state_at_rest(&crate::kinematics::start_configuration(model)),
        goal_qa,
        settings,
    )
}

/// Run the MPC from state `x0` to `goal_qa`.
pub fn plan_mpc_from(
    model: &Model,
    scene: &Scene,
    x0: &State,
    goal_qa: &ActuatedVector,
    settings: &MpcSettings,
) -> MpcReport {
    plan_mpc_with(model, scene, x0, goal_qa, settings, &RunControl::default())
}

/// [`plan_mpc_from`] with a cancel flag (polled every step; a cancelled run returns the
/// steps applied so far, `stop.kind = StopKind::Cancelled`) and progress (steps / step cap).
pub fn plan_mpc_with(
    model: &Model,
    scene: &Scene,
    x0: &State,
    goal_qa: &ActuatedVector,
    settings: &MpcSettings,
    control: &RunControl,
) -> MpcReport {
    plan_mpc_guessed(model, scene, x0, goal_qa, settings, None, control)
}

/// [`plan_mpc_with`] whose first solve is warm-started from `guess` (a control sequence,
/// e.g. a control network's rollout: cut or padded with zeros to the horizon) instead of
/// the lift–swing–lower guess, and not retried from another guess: a caller that needs a
/// plan whatever the guess runs the cold MPC when this one fails.
pub fn plan_mpc_warm(
    model: &Model,
    scene: &Scene,
    x0: &State,
    goal_qa: &ActuatedVector,
    settings: &MpcSettings,
    guess: &[ActuatedVector],
    control: &RunControl,
) -> MpcReport {
    plan_mpc_guessed(model, scene, x0, goal_qa, settings, Some(guess), control)
}

fn plan_mpc_guessed(
    model: &Model,
    scene: &Scene,
    x0: &State,
    goal_qa: &ActuatedVector,
    settings: &MpcSettings,
    warm: Option<&[ActuatedVector]>,
    control: &RunControl,
) -> MpcReport {
    let t0 = Instant::now();
    let n = settings.ilqr.horizon;
    let mut solver = AlIlqr::new(model, scene, goal_qa, settings.ilqr);
    let mut data = Data::new(model);
    let goal = GoalCheck::new(model, goal_qa);

    // First guess: lift–swing–lower (the start is parked between the stake walls, so the
    // direct path is nearly always blocked); retried from zero controls if that solve
    // ends infeasible or short of the goal, keeping the better (feasible first, then
    // closer to the goal). A warm start uses the given guess alone.
    let first = match warm {
        Some(g) => (0..n).map(|k| g.get(k).copied().unwrap_or_else(ActuatedVector::zeros)).collect(),
        None => lift_swing_guess(model, x0, goal_qa, n),
    };
    solver.initialize(x0, first);
    let mut initial_solve = solver.solve();
    let mut iterations = initial_solve.iterations;
    let mut used_lift_guess = warm.is_none();
    let terminal_error = |s: &AlIlqr| (s.xs[n] - s.goal()).fixed_rows::<7>(0).amax();
    let tol_c = 10.0 * settings.ilqr.constraint_tolerance;
    let score = |s: &AlIlqr, r: &SolveReport| (r.max_violation > tol_c, terminal_error(s));
    if warm.is_none()
        && (terminal_error(&solver) > settings.retry_terminal_error || initial_solve.max_violation > tol_c)
    {
        let first_us = solver.us.clone();
        let first_report = initial_solve.clone();
        let first_score = score(&solver, &initial_solve);
        solver.initialize(x0, vec![ActuatedVector::zeros(); n]);
        let r = solver.solve();
        iterations += r.iterations;
        if score(&solver, &r) < first_score {
            initial_solve = r;
            used_lift_guess = false;
        } else {
            solver.initialize(x0, first_us);
            initial_solve = first_report;
            // A short solve so that the multipliers are meaningful again.
            let r = solver.solve_with(settings.resolve_iterations.max(5), 2);
            iterations += r.iterations;
        }
    }

    let initial_solve_s = t0.elapsed().as_secs_f64();
    let mut step_latency_s = Vec::with_capacity(settings.step_cap);
    let mut x = *x0;
    let (q, qd) = split_state(&x);
    let (mut qs, mut qds, mut us) = (vec![q], vec![qd], Vec::new());
    let mut max_control_ratio: f64 = 0.0;
    let tol = settings.tolerance;
    let measure = |data: &mut Data, x: &State| goal.measure(model, data, x);
    let reached = |m: GoalDistance| tol.holds(&m);
    let mut arrived = reached(measure(&mut data, &x));
    // Does the current plan reach the goal, feasibly and without clamped controls?
    let plan_reaches_goal = |solver: &AlIlqr, data: &mut Data| {
        settings.stop_resolving_at_goal
            && solver.max_violation() <= settings.ilqr.constraint_tolerance
            && solver.xs.iter().enumerate().any(|(k, xk)| {
                goal.reached(model, data, xk, &tol)
                    && solver.us[..k.min(n)]
                        .iter()
                        .all(|u| (0..NA).all(|i| u[i].abs() <= model.limits.acceleration[i]))
            })
    };
    let mut plan_done = plan_reaches_goal(&solver, &mut data);
    let mut steps = 0;
    let mut cancelled = false;
    while !arrived && steps < settings.step_cap {
        if control.cancelled() {
            cancelled = true;
            break;
        }
        control.report(steps as f64 / settings.step_cap as f64);
        let t_step = Instant::now();
        if steps > 0 && !plan_done && steps % settings.resolve_every.max(1) == 0 {
            let r = solver.solve_with(settings.resolve_iterations, 1);
            iterations += r.iterations;
            if r.max_violation > settings.ilqr.constraint_tolerance {
                // Multipliers only by default: raising μ at every MPC step blows up the
                // penalties within a few steps.
                solver.dual_update_with(if settings.resolve_dual_update {
                    settings.ilqr.penalty_scale
                } else {
                    1.0
                });
            }
            plan_done = plan_reaches_goal(&solver, &mut data);
        }
        let mut u = solver.us[0];
        for i in 0..NA {
            let a = model.limits.acceleration[i];
            max_control_ratio = max_control_ratio.max(u[i].abs() / a);
            u[i] = u[i].clamp(-a, a);
        }
        x = step(model, &mut data, &x, &u);
        let (q, qd) = split_state(&x);
        qs.push(q);
        qds.push(qd);
        us.push(u);
        steps += 1;
        if plan_done {
            // No re-solve will follow: the new stages need no linearisation.
            solver.shift_deferred(&x);
        } else {
            solver.shift(&x);
        }
        // The joint tolerances first; energy and gripper only near the goal (same boolean).
        arrived = goal.reached(model, &mut data, &x, &tol);
        step_latency_s.push(t_step.elapsed().as_secs_f64());
    }
    let m = measure(&mut data, &x);
    let success = reached(m);
    let stop = if cancelled {
        RunControl::cancelled_reason(format!("cancelled after {steps} steps"))
    } else if success {
        StopReason { kind: StopKind::GoalReached, detail: format!("within tolerance after {steps} steps") }
    } else {
        StopReason {
            kind: StopKind::StepCap,
            detail: format!(
                "{steps} steps: position error {:.3e}, velocity {:.3e}, energy {:.3e}, gripper {:.3} m",
                m.position, m.velocity, m.energy, m.gripper
            ),
        }
    };
    MpcReport {
        success,
        steps,
        gripper_error: m.gripper,
        position_error: m.position,
        velocity: m.velocity,
        energy: m.energy,
        compute_time_s: t0.elapsed().as_secs_f64(),
        iterations,
        used_lift_guess,
        initial_solve,
        max_control_ratio,
        stop,
        trajectory: Trajectory { dt: model.sampling_time, q: qs, qd: qds, u: Some(us) },
        initial_solve_s,
        step_latency_s,
        profile: solver.profile,
    }
}
