//! The hybrid planners: a network's guess refined by its expert, validated densely and
//! with the swinging grapple, the cold expert as the fallback.
//!
//! * `vpsto-hybrid` ([`vpsto_hybrid`]): the via-point net's via-points are the mean of a
//!   short CMA-ES search with a small step size and population that shortens the motion
//!   ([`vpsto::refine_from`]); its best candidate is validated, then the guess itself;
//!   where neither passes, a repair search from the guess stops at the first candidate
//!   that passes; cold (swing-aware) VP-STO only when that fails too.
//! * `oc-hybrid` ([`oc_hybrid`]): the control net's rollout until the goal tolerance is
//!   validated as it is (it obeys the planner's model, so it is a dynamically exact plan);
//!   where it misses the goal or fails the validation, the AL-iLQR MPC warm-started from
//!   its controls; the cold MPC only when that fails too.
//!
//! A result never claims more than its validation: `validated` is the verdict of the dense
//! check (and the swing-aware replay) on the returned trajectory.

use super::run::{PlanDetails, PlanError, PlanOutcome, PlannerSettings, control_net, via_point_net};
use super::{NetworkChoice, Planner, Problem};
use crate::collision::CollisionChecker;
use crate::dynamics::state_at_rest;
use crate::kinematics::hanging_configuration;
use crate::learning::policy::Horizon;
use crate::model::Model;
use crate::planners::ilqr::mpc::{MpcReport, plan_mpc_warm, plan_mpc_with};
use crate::planners::swing::SwingReplay;
use crate::planners::validation::{collision_free_dense, validate};
use crate::planners::vpsto::{self, RefineOptions, RefineStage};
use crate::planners::{RunControl, StopKind, StopReason, Trajectory};

/// Settings of the hybrid planners ([`Planner::VpstoHybrid`], [`Planner::OcHybrid`]).
/// In JSON one flat object: the fields of [`RefineOptions`] beside the iLQR hybrid's.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(default)]
pub struct HybridSettings {
    /// VP-STO hybrid: its shortening and repair searches; `swing_aware` (both hybrids):
    /// validate with the swing-aware replay as well as the dense check.
    #[serde(flatten)]
    pub refine: RefineOptions,
    /// iLQR hybrid: the short solve starts at the first rollout state within the MPC's goal
    /// tolerance scaled by this factor (energy by its square).
    pub near_scale: f64,
    /// iLQR hybrid: horizon (steps) and iteration cap of the short AL-iLQR solve from there.
    pub tail_steps: usize,
    pub tail_iterations: usize,
    /// iLQR hybrid: at most `tail_tries` short solves: after one that succeeds the next
    /// starts `tail_back` steps earlier (while they succeed); after one that fails with none
    /// succeeded yet, one from before the near state is followed by the near state, one
    /// from the near state or later by the state `tail_back` steps later; the shortest plan.
    pub tail_back: usize,
    pub tail_tries: usize,
    /// iLQR hybrid: roll the control net out only until the near tolerance (the short
    /// solve's start; its warm start is zero beyond), else for the horizon in effect.
    pub rollout_to_near: bool,
    /// iLQR hybrid: the first short solve starts where its tail would end at the MPC's
    /// horizon (`ilqr.horizon − tail_steps`) when that is before the near state; the near
    /// state only if it fails.
    pub arrive_by_horizon: bool,
    /// iLQR hybrid: a short solve stops at the first iterate that keeps every constraint
    /// within the solver's tolerance and reaches the goal tolerance
    /// ([`crate::planners::ilqr::AlIlqr::solve_until`]) instead of also lowering the cost
    /// until it converges.
    pub tail_stop_early: bool,
}

impl Default for HybridSettings {
    /// Tuned on seed 424242 (docs/DECISIONS.md "Hybrids").
    fn default() -> Self {
        HybridSettings {
            refine: RefineOptions::default(),
            near_scale: 8.0,
            tail_steps: 40,
            tail_iterations: 10,
            tail_back: 0,
            tail_tries: 2,
            rollout_to_near: true,
            arrive_by_horizon: true,
            tail_stop_early: true,
        }
    }
}

/// Where a hybrid's result came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum HybridSource {
    /// The network's guess, refined by the expert (possibly in zero generations).
    Refined,
    /// The cold expert, after the refinement failed the validation.
    Fallback,
}

/// Which step of a hybrid produced its result.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum HybridStage {
    /// The network's guess as it was (via-points, or the control rollout).
    Guess,
    /// VP-STO hybrid: the shortening search's best candidate.
    Shortened,
    /// The repair: VP-STO's repair search, or the MPC warm-started from the rollout.
    Repaired,
    /// VP-STO hybrid: a blend of the guess and the shortened candidate (their repair failed).
    Blended,
    /// The cold expert.
    Fallback,
}

impl HybridStage {
    /// Every stage, in the order of the reports.
    pub const ALL: [HybridStage; 5] = [
        HybridStage::Guess,
        HybridStage::Shortened,
        HybridStage::Repaired,
        HybridStage::Blended,
        HybridStage::Fallback,
    ];

    pub fn name(self) -> &'static str {
        match self {
            HybridStage::Guess => "guess",
            HybridStage::Shortened => "shortened",
            HybridStage::Repaired => "repaired",
            HybridStage::Blended => "blended",
            HybridStage::Fallback => "fallback",
        }
    }
}

/// Does a plan pass the dense validation and, with `swing_aware`, the swing-aware replay?
/// The verdicts alone ([`collision_free_dense`], [`SwingReplay::collision_free`]: the
/// same as those of [`crate::planners::validation::validate`] and the replay).
fn passes(model: &Model, checker: &CollisionChecker, traj: &Trajectory, swing_aware: bool) -> bool {
    let mut c = checker.clone();
    if swing_aware {
        SwingReplay::new(model).verdicts(model, &mut c, traj) == (true, true)
    } else {
        collision_free_dense(model, &mut c, traj)
    }
}

/// [`passes`] for a trajectory that obeys the planner's model: controls at `Ts`, every
/// state the model's step ([`crate::dynamics::step`]) of the one before with its control
/// (the control net's rollout, a rollout with a solved tail, an MPC plan). The swing-aware
/// replay of such a trajectory reproduces it (`tests/hybrid.rs`), so the dense check of
/// the trajectory itself is the check of the swinging motion: only the settling after it
/// is simulated ([`SwingReplay::settling_collision_free`]). Where the replay would not
/// use the discrete model for `traj`, the full [`passes`].
fn passes_model(model: &Model, checker: &CollisionChecker, traj: &Trajectory, swing_aware: bool) -> bool {
    let mut replay = SwingReplay::new(model);
    if replay.passive_model(model, traj) != crate::planners::swing::PassiveModel::Discrete {
        return passes(model, checker, traj, swing_aware);
    }
    let mut c = checker.clone();
    if !swing_aware {
        return collision_free_dense(model, &mut c, traj);
    }
    // The motion's check and the settling's simulation are independent: on two cores.
    let mut tail_checker = checker.clone();
    let (motion, settling) = crate::par::join(
        || collision_free_dense(model, &mut c, traj),
        || replay.settling_collision_free(model, &mut tail_checker, traj),
    );
    motion && settling
}

/// The goal tolerance `t` scaled by `f` (the energy by `f²`).
fn near_tolerance(t: &crate::planners::ilqr::GoalTolerance, f: f64) -> crate::planners::ilqr::GoalTolerance {
    crate::planners::ilqr::GoalTolerance {
        position: t.position * f,
        velocity: t.velocity * f,
        energy: t.energy * f * f,
        gripper: t.gripper * f,
    }
}

/// The iLQR hybrid's short solve: from a state of the control net's `rollout` — the first
/// within the goal tolerance scaled by `h.near_scale`, or with `h.arrive_by_horizon` the one
/// `h.tail_steps` before the MPC's horizon where that comes first — AL-iLQR over
/// `h.tail_steps` steps (at most `h.tail_iterations` iterations) warm-started with the
/// rollout's controls from there; its controls (clamped to the limits) applied to the model
/// until the goal tolerance holds; further starts as [`HybridSettings::tail_tries`] says.
/// The rollout up to the start followed by the applied tail of the shortest plan, and the
/// iterations of all solves; `None` where no rollout state is near or no tail reaches the
/// goal.
fn short_solve(
    model: &Model,
    scene: &crate::scene::Scene,
    goal_qa: &crate::model::ActuatedVector,
    rollout: &Trajectory,
    mpc: &crate::planners::ilqr::MpcSettings,
    h: &HybridSettings,
) -> Option<(Trajectory, usize)> {
    use crate::dynamics::{join_state, split_state, step};
    use crate::planners::ilqr::{AlIlqr, GoalCheck};
    let us = rollout.u.as_ref()?;
    let goal = GoalCheck::new(model, goal_qa);
    let mut data = crate::model::Data::new(model);
    let t = mpc.tolerance;
    let near = near_tolerance(&t, h.near_scale);
    let state = |k: usize| join_state(&rollout.q[k], &rollout.qd[k]);
    let k_near = (0..rollout.len()).find(|&k| goal.reached(model, &mut data, &state(k), &near))?;
    let n = h.tail_steps.max(1);
    let mut ilqr = mpc.ilqr;
    ilqr.horizon = n;
    let mut solver = AlIlqr::new(model, scene, goal_qa, ilqr);
    let u_max = model.limits.acceleration;
    let mut iterations = 0;
    // From state k: the rollout to k, then the solved tail until the tolerance holds.
    let mut tail_from = |k: usize, data: &mut crate::model::Data| -> Option<Trajectory> {
        let guess =
            (0..n).map(|i| us.get(k + i).copied().unwrap_or_else(crate::model::ActuatedVector::zeros));
        solver.initialize(&state(k), guess.collect());
        // Done once the iterate keeps every constraint and reaches the goal tolerance.
        let tol = ilqr.constraint_tolerance;
        let reaches = |xs: &[crate::dynamics::State], violation: f64| {
            h.tail_stop_early && violation <= tol && xs.iter().any(|x| goal.reached(model, data, x, &t))
        };
        iterations += solver.solve_until(h.tail_iterations, ilqr.max_outer, reaches).iterations;
        let mut out = Trajectory {
            dt: rollout.dt,
            q: rollout.q[..=k].to_vec(),
            qd: rollout.qd[..=k].to_vec(),
            u: Some(us[..k].to_vec()),
        };
        let mut x = state(k);
        // While no control is clamped, the applied states are the solver's own (the same
        // steps of the model from the same state): taken as they are.
        let mut as_solved = true;
        for (i, u) in solver.us.iter().enumerate() {
            if goal.reached(model, data, &x, &t) {
                return Some(out);
            }
            let clamped = crate::model::ActuatedVector::from_fn(|i, _| u[i].clamp(-u_max[i], u_max[i]));
            as_solved &= clamped == *u;
            let u = clamped;
            x = if as_solved { solver.xs[i + 1] } else { step(model, data, &x, &u) };
            let (q, qd) = split_state(&x);
            out.q.push(q);
            out.qd.push(qd);
            out.u.as_mut().expect("controls").push(u);
        }
        goal.reached(model, data, &x, &t).then_some(out)
    };
    // The near state first. While tails succeed, earlier starts `tail_back` steps apart (an
    // earlier start usually arrives earlier); while none has, later ones (nearer the goal,
    // easier to reach); at most `tail_tries` solves. The shortest plan.
    let mut best: Option<Trajectory> = None;
    // With `arrive_by_horizon`, first from the state whose tail ends at the MPC's horizon
    // (where the cold MPC's plans arrive), if that is before the near state.
    let k_first = if h.arrive_by_horizon { k_near.min(mpc.ilqr.horizon.saturating_sub(n)) } else { k_near };
    let mut k = Some(k_first);
    for _ in 0..h.tail_tries.max(1) {
        let Some(at) = k.filter(|&at| at < rollout.len()) else { break };
        match tail_from(at, &mut data) {
            Some(p) => {
                if best.as_ref().is_none_or(|b| p.len() < b.len()) {
                    best = Some(p);
                }
                if h.tail_back == 0 {
                    break;
                }
                k = at.checked_sub(h.tail_back);
            }
            None if best.is_some() => break,
            // A start before the near state failed: the near state next.
            None if at < k_near => k = Some(k_near),
            None if h.tail_back == 0 => break,
            None => k = Some(at + h.tail_back),
        }
    }
    best.map(|b| (b, iterations))
}

pub(super) fn vpsto_hybrid(
    model: &Model,
    problem: &Problem,
    settings: &PlannerSettings,
    network: NetworkChoice,
    control: &RunControl,
) -> Result<PlanOutcome, PlanError> {
    let t0 = web_time::Instant::now();
    let planner = Planner::VpstoHybrid;
    let (start_qa, goal_qa) = (&problem.start_qa, &problem.goal_qa);
    let policy_error = |source| PlanError::Policy { planner: planner.label(), source };
    let obstacles = problem.scenario.obstacle_parameters();
    let (mut policy, network, in_training_domain) = via_point_net(model, planner, problem, network)?;
    let (_, via, _) = policy.via_points(start_qa, goal_qa, &obstacles).map_err(policy_error)?;
    let checker = CollisionChecker::new(model, &problem.scenario.scene());
    let h = settings.hybrid;
    let s = &settings.vpsto;
    let r = vpsto::refine_from_with(
        model,
        &checker,
        policy.hanging(),
        start_qa,
        goal_qa,
        &via,
        s,
        &h.refine,
        control,
    );
    let refined_stage = match r.stage {
        RefineStage::Guess => HybridStage::Guess,
        RefineStage::Shortened => HybridStage::Shortened,
        RefineStage::Blended => HybridStage::Blended,
        RefineStage::Repaired | RefineStage::Failed => HybridStage::Repaired,
    };
    let details = |source, stage, validated, fallback_iterations, duration, cost| PlanDetails::VpstoHybrid {
        settings: s.clone(),
        hybrid: h,
        network: network.clone(),
        in_training_domain,
        source,
        stage,
        validated,
        generations: r.generations(),
        shorten_generations: r.shorten_generations,
        validations: r.validations,
        fallback_iterations,
        duration,
        cost,
    };
    if r.passed() || control.cancelled() {
        // The verdicts alone were computed: the full validation is left to who needs it.
        return Ok(PlanOutcome {
            planner,
            details: details(HybridSource::Refined, refined_stage, r.passed(), None, r.duration, r.cost),
            trajectory: r.trajectory,
            via_points: Some(r.via_points),
            validated: None,
            compute_time_s: t0.elapsed().as_secs_f64(),
            stop: r.stop,
        });
    }
    let mut cold = s.clone();
    cold.swing_aware |= h.refine.swing_aware;
    let f = vpsto::plan_with(model, &checker, start_qa, goal_qa, &cold, control);
    let ok = f.validation.collision_free && f.swing_collision_free != Some(false);
    let it = Some(f.iterations);
    // The fallback unless it fails where the refinement did not fail as badly.
    if (ok, f.validation.collision_free) >= (r.passed(), r.collision_free) {
        Ok(PlanOutcome {
            planner,
            details: details(HybridSource::Fallback, HybridStage::Fallback, ok, it, f.duration, f.cost),
            trajectory: f.trajectory,
            via_points: Some(f.via_points),
            validated: Some(f.validation),
            compute_time_s: t0.elapsed().as_secs_f64(),
            stop: f.stop,
        })
    } else {
        Ok(PlanOutcome {
            planner,
            details: details(HybridSource::Refined, refined_stage, false, it, r.duration, r.cost),
            trajectory: r.trajectory,
            via_points: Some(r.via_points),
            validated: None,
            compute_time_s: t0.elapsed().as_secs_f64(),
            stop: r.stop,
        })
    }
}

pub(super) fn oc_hybrid(
    model: &Model,
    problem: &Problem,
    settings: &PlannerSettings,
    network: NetworkChoice,
    control: &RunControl,
) -> Result<PlanOutcome, PlanError> {
    let t0 = web_time::Instant::now();
    let planner = Planner::OcHybrid;
    let (start_qa, goal_qa) = (&problem.start_qa, &problem.goal_qa);
    let policy_error = |source| PlanError::Policy { planner: planner.label(), source };
    let obstacles = problem.scenario.obstacle_parameters();
    let (mut policy, network, in_training_domain) = control_net(planner, problem, network)?;
    let x0 = state_at_rest(&hanging_configuration(model, start_qa));
    let h = settings.hybrid;
    // Rolled out until the near tolerance where the short solve starts (or the horizon
    // in effect, with `rollout_to_near` off).
    let horizon = match settings.horizon() {
        Horizon::UntilGoal { tolerance, cap } if h.rollout_to_near => {
            Horizon::UntilGoal { tolerance: near_tolerance(&tolerance, h.near_scale), cap }
        }
        horizon => horizon,
    };
    let rollout = policy.rollout(model, &x0, goal_qa, &obstacles, horizon).map_err(policy_error)?;
    let s = &settings.mpc;
    let scene = problem.scenario.scene();
    let checker = CollisionChecker::new(model, &scene);
    let guess_steps = rollout.trajectory.u.as_ref().map_or(0, Vec::len);
    // A plan that obeys the planner's model (the rollout, or the rollout with a solved
    // tail), reaches the MPC's goal tolerance and passes the validation.
    let exact_plan = |traj: Trajectory, stage: HybridStage, iterations: usize, why: String| {
        let last = traj.len() - 1;
        let goal = crate::planners::ilqr::GoalCheck::new(model, goal_qa);
        let x = crate::dynamics::join_state(&traj.q[last], &traj.qd[last]);
        let d = goal.measure(model, &mut crate::model::Data::new(model), &x);
        let steps = traj.u.as_ref().map_or(0, Vec::len);
        PlanOutcome {
            planner,
            details: PlanDetails::OcHybrid {
                settings: *s,
                hybrid: h,
                network: network.clone(),
                in_training_domain,
                source: HybridSource::Refined,
                stage,
                validated: true,
                iterations,
                fallback_iterations: None,
                guess_steps,
                success: true,
                steps,
                gripper_error: d.gripper,
                energy: d.energy,
            },
            trajectory: traj,
            via_points: None,
            validated: None,
            compute_time_s: t0.elapsed().as_secs_f64(),
            stop: StopReason::new(StopKind::GoalReached, why),
        }
    };
    let at_goal = {
        let last = rollout.trajectory.len() - 1;
        let x = crate::dynamics::join_state(&rollout.trajectory.q[last], &rollout.trajectory.qd[last]);
        let goal = crate::planners::ilqr::GoalCheck::new(model, goal_qa);
        goal.reached(model, &mut crate::model::Data::new(model), &x, &s.tolerance)
    };
    if at_goal && passes_model(model, &checker, &rollout.trajectory, h.refine.swing_aware) {
        let why = format!("the control net's rollout reached the goal in {guess_steps} steps, validated");
        return Ok(exact_plan(rollout.trajectory, HybridStage::Guess, 0, why));
    }
    if let Some((traj, it)) = short_solve(model, &scene, goal_qa, &rollout.trajectory, s, &h)
        && passes_model(model, &checker, &traj, h.refine.swing_aware)
    {
        let steps = traj.u.as_ref().map_or(0, Vec::len);
        let why = format!(
            "the rollout with a short AL-iLQR tail ({it} iterations) reached the goal in {steps} steps, validated"
        );
        return Ok(exact_plan(traj, HybridStage::Repaired, it, why));
    }
    let guess = rollout.trajectory.u.clone().unwrap_or_default();
    let r = plan_mpc_warm(model, &scene, &x0, goal_qa, s, &guess, control);
    let check = |r: &MpcReport| {
        let mut c = checker.clone();
        let v = validate(model, &mut c, &r.trajectory, goal_qa);
        // The MPC's plan obeys the model (its plant is the model): the dense validation
        // above is the swinging motion's; only the settling is simulated.
        let ok = v.collision_free
            && (!h.refine.swing_aware
                || SwingReplay::new(model).settling_collision_free(model, &mut c, &r.trajectory));
        (v, ok && r.success)
    };
    let (v, ok) = check(&r);
    let iterations = r.iterations;
    let (r, v, ok, source, stage, fallback_iterations) = if ok || control.cancelled() {
        (r, v, ok, HybridSource::Refined, HybridStage::Repaired, None)
    } else {
        let f = plan_mpc_with(model, &scene, &x0, goal_qa, s, control);
        let (fv, fok) = check(&f);
        let it = Some(f.iterations);
        if (fok, fv.collision_free) >= (ok, v.collision_free) {
            (f, fv, fok, HybridSource::Fallback, HybridStage::Fallback, it)
        } else {
            (r, v, ok, HybridSource::Refined, HybridStage::Repaired, it)
        }
    };
    Ok(PlanOutcome {
        planner,
        details: PlanDetails::OcHybrid {
            settings: *s,
            hybrid: h,
            network,
            in_training_domain,
            source,
            stage,
            validated: ok,
            iterations,
            fallback_iterations,
            guess_steps,
            success: r.success,
            steps: r.steps,
            gripper_error: r.gripper_error,
            energy: r.energy,
        },
        trajectory: r.trajectory,
        via_points: None,
        validated: Some(v),
        compute_time_s: t0.elapsed().as_secs_f64(),
        stop: r.stop,
    })
}
