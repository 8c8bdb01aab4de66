//! The crane planner on the via-point search: [`VpstoSettings`] (thesis Table 4.2), the
//! search with the crane cost (`cost`), the initial guess, refinement against collisions between the phases,
//! restarts, and the densely validated [`VpstoResult`] of [`plan`] / [`plan_with`].

use super::cmaes::{Cmaes, CmaesOptions};
use super::cost::{CostScratch, actuated_limits, add_swing_costs, crane_costs_filtered, is_penalty_free};
pub(super) use super::cost::{colliding_phases, crane_cost};
use super::optimize::eval_population;
use super::{Rollouts, ViaPointSpace};
use crate::collision::CollisionChecker;
use crate::model::{ACTUATED, ActuatedVector, Data, Model, NA};
use crate::planners::swing::SwingReplay;
use crate::planners::validation::{Validation, validate};
use crate::planners::{RunControl, StopKind, StopReason, Trajectory};
use crate::trajectory::{HangingOffset, crane_trajectory};

/// Settings of the crane planner (defaults: thesis Table 4.2).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct VpstoSettings {
    /// Joints D (the 5 actuated ones; fixed).
    pub dof: usize,
    /// Knots N including start and goal.
    pub n_knots: usize,
    /// Population M.
    pub population: usize,
    /// Evaluation phases K.
    pub eval_points: usize,
    /// CMA-ES generation cap.
    pub max_iterations: usize,
    /// Convergence: stop when the best cost of the last `stall_iterations` generations
    /// improved by less than `tol_cost` (s) and the best candidate is collision-free.
    pub stall_iterations: usize,
    pub tol_cost: f64,
    /// Initial CMA-ES step size in whitened coordinates.
    pub sigma0: f64,
    /// Penalty per evaluation point closer than `clearance` to an obstacle (plus
    /// `depth_penalty` per metre of `clearance − distance`, so that the search has a slope).
    pub collision_penalty: f64,
    pub depth_penalty: f64,
    /// Clearance the cost asks for at the evaluation points, m. The dense validation
    /// still counts only true contact; the margin keeps plans from grazing obstacles
    /// between the evaluation points.
    pub clearance: f64,
    /// Further searches from other seeds when the dense validation finds a collision;
    /// the first collision-free plan (else the shortest) is returned.
    pub restarts: usize,
    /// Penalty per unit of normalised position-limit violation, summed over points.
    pub limit_penalty: f64,
    /// Refinement rounds against collisions between the evaluation points, and the
    /// generation cap of each.
    pub refine_rounds: usize,
    pub refine_iterations: usize,
    /// Sampling step of the returned trajectory, s.
    pub dt: f64,
    pub seed: u64,
    /// Evaluate the population on the rayon pool (ignored without the `parallel` feature).
    pub parallel: bool,
    /// Swing-aware planning: the dense validation that decides restarts and refinement
    /// also replays the plan with the grapple swinging ([`SwingReplay`], the settling
    /// after the motion included); a plan that collides there is refined by short
    /// searches whose cost also sees the swinging grapple (clearance penalties at its
    /// samples) and the final swing energy ([`VpstoSettings::swing_energy_weight`]).
    pub swing_aware: bool,
    /// Cost per unit of normalised final grapple energy in the swing-aware refinement, s.
    /// 10 s: the settled threshold (0.01, about 8° of swing) weighs as 0.1 s of duration.
    pub swing_energy_weight: f64,
}

impl Default for VpstoSettings {
    fn default() -> Self {
        VpstoSettings {
            dof: NA,
            n_knots: 10,
            population: 50,
            eval_points: 100,
            max_iterations: 100,
            stall_iterations: 15,
            tol_cost: 1e-3,
            sigma0: 0.5,
            collision_penalty: 100.0,
            depth_penalty: 1000.0,
            clearance: 0.01,
            restarts: 2,
            limit_penalty: 100.0,
            refine_rounds: 4,
            refine_iterations: 25,
            dt: 0.02,
            seed: 1,
            parallel: true,
            swing_aware: false,
            swing_energy_weight: 10.0,
        }
    }
}

/// Result of [`plan`].
#[derive(Clone, Debug)]
pub struct VpstoResult {
    /// The 8 free via-points `[q1 q2 q3 q4 q7]`.
    pub via_points: Vec<ActuatedVector>,
    pub trajectory: Trajectory,
    /// Duration T, s.
    pub duration: f64,
    /// Cost of the returned candidate (T when penalty-free).
    pub cost: f64,
    pub iterations: usize,
    pub stop: StopReason,
    /// Wall-clock compute time, s (searches and the dense validations that decide restarts).
    pub compute_time_s: f64,
    pub validation: Validation,
    /// The swing-aware replay found no collision (motion and settling); `None` where it
    /// was not run (plain VP-STO).
    pub swing_collision_free: Option<bool>,
}

/// Does `traj` pass the dense validation and, with `swing_aware`, the swing-aware replay?
/// (validation, swing verdict: `None` when not asked; a replay error counts as a failure).
pub(crate) fn check_plan(
    model: &Model,
    checker: &CollisionChecker,
    traj: &Trajectory,
    goal: &ActuatedVector,
    swing_aware: bool,
) -> (Validation, Option<bool>) {
    let mut c = checker.clone();
    let validation = validate(model, &mut c, traj, goal);
    let swing = (swing_aware && validation.collision_free).then(|| {
        SwingReplay::new(model).replay(model, &mut c, traj, goal).is_ok_and(|r| r.report.collision_free)
    });
    let swing = if swing_aware && !validation.collision_free { Some(false) } else { swing };
    (validation, swing)
}

/// The via-point space of a crane plan from `start` to `goal`: the actuated joints'
/// velocity and acceleration limits, the settings' knots and evaluation phases.
pub(super) fn crane_space(
    model: &Model,
    start: &ActuatedVector,
    goal: &ActuatedVector,
    settings: &VpstoSettings,
) -> ViaPointSpace {
    let (v_max, a_max) = actuated_limits(model);
    ViaPointSpace::new(
        start.as_slice(),
        goal.as_slice(),
        &v_max,
        &a_max,
        settings.n_knots,
        settings.eval_points,
    )
}

/// Plan a crane motion from actuated start `start` to `goal` among the obstacles of
/// `checker` (its scene), with the grapple at its hanging value; the result is densely
/// validated.
pub fn plan(
    model: &Model,
    checker: &CollisionChecker,
    start: &ActuatedVector,
    goal: &ActuatedVector,
    settings: &VpstoSettings,
) -> VpstoResult {
    plan_with(model, checker, start, goal, settings, &RunControl::default())
}

/// [`plan`] with a cancel flag (polled every generation: the best plan so far is
/// returned with `stop.kind = StopKind::Cancelled`) and progress (generations done over the
/// generation budget of one search with its refinements).
pub fn plan_with(
    model: &Model,
    checker: &CollisionChecker,
    start: &ActuatedVector,
    goal: &ActuatedVector,
    settings: &VpstoSettings,
    control: &RunControl,
) -> VpstoResult {
    let t0 = web_time::Instant::now();
    let hanging = HangingOffset::new(model);
    let space = crane_space(model, start, goal, settings);
    let x0 = initial_guess(model, checker, &space, settings, &hanging);
    let mut best: Option<(Attempt, Trajectory, Validation, Option<bool>)> = None;
    let mut iterations = 0;
    let mut attempts = 0;
    for attempt in 0..=settings.restarts {
        attempts += 1;
        let seed = settings.seed.wrapping_add(1_000_003 * attempt as u64);
        let a = search_and_refine(model, checker, &space, &x0, goal, settings, &hanging, seed, control);
        iterations += a.iterations;
        let trajectory = crane_trajectory(&space.spline(&a.x), a.duration, settings.dt, &hanging);
        let (validation, swing) = check_plan(model, checker, &trajectory, goal, settings.swing_aware);
        let free = validation.collision_free && swing != Some(false);
        let better = match &best {
            None => true,
            Some((b, _, v, sw)) => {
                (free, validation.collision_free, -a.duration)
                    > (v.collision_free && *sw != Some(false), v.collision_free, -b.duration)
            }
        };
        if better {
            best = Some((a, trajectory, validation, swing));
        }
        if free || control.cancelled() {
            break;
        }
    }
    let (a, trajectory, validation, swing_collision_free) = best.expect("at least one attempt");
    let mut stop = a.stop;
    if attempts > 1 {
        stop.detail = format!("{}; {attempts} searches (restarts after a collision)", stop.detail);
    }
    let compute_time_s = t0.elapsed().as_secs_f64();
    VpstoResult {
        via_points: space.via_points(&a.x).iter().map(|v| ActuatedVector::from_column_slice(v)).collect(),
        trajectory,
        duration: a.duration,
        cost: a.cost,
        iterations,
        stop,
        compute_time_s,
        validation,
        swing_collision_free,
    }
}

/// One search with its refinement rounds.
struct Attempt {
    x: Vec<f64>,
    cost: f64,
    duration: f64,
    iterations: usize,
    stop: StopReason,
}

/// CMA-ES from `x0`, then refinement: collisions that slip between the K phases are found
/// by a dense check (1000 phases, exact collision query) and their phases (with
/// neighbours) join the evaluation set; a short search continues from the best candidate.
/// Same whitening throughout.
#[allow(clippy::too_many_arguments)]
fn search_and_refine(
    model: &Model,
    checker: &CollisionChecker,
    space: &ViaPointSpace,
    x0: &[f64],
    goal: &ActuatedVector,
    settings: &VpstoSettings,
    hanging: &HangingOffset,
    seed: u64,
    control: &RunControl,
) -> Attempt {
    let budget = (settings.max_iterations + settings.refine_rounds * settings.refine_iterations).max(1);
    let done = std::cell::Cell::new(0usize);
    let progress = |it: usize| control.report((done.get() + it) as f64 / budget as f64);
    let search_control = RunControl { cancel: control.cancel, progress: None };
    let (mut xb, mut fb, mut iterations, mut stop) = search(
        model,
        checker,
        space,
        x0,
        settings,
        hanging,
        settings.sigma0,
        settings.max_iterations,
        seed,
        &search_control,
        &progress,
        SearchExtras::default(),
    );
    done.set(iterations);
    let mut phases = space.basis.phases.clone();
    for round in 0..settings.refine_rounds {
        if control.cancelled() {
            break;
        }
        let spline = space.spline(&xb);
        let extra = colliding_phases(model, checker, &spline, hanging, 1000);
        if extra.is_empty() {
            break;
        }
        phases.extend(extra);
        phases.sort_by(f64::total_cmp);
        phases.dedup();
        let refined = space.at_phases(&phases, settings.eval_points);
        let (x, f, it, _) = search(
            model,
            checker,
            &refined,
            &xb,
            settings,
            hanging,
            settings.sigma0 * 0.2,
            settings.refine_iterations,
            seed + 1 + round as u64,
            &search_control,
            &progress,
            SearchExtras::default(),
        );
        done.set(done.get() + it);
        xb = x;
        fb = f;
        iterations += it;
        stop.detail = format!(
            "{}; refined {} time(s) against collisions between evaluation points",
            stop.detail.split("; refined").next().unwrap_or(""),
            round + 1
        );
    }
    if settings.swing_aware {
        let passes = |x: &[f64]| {
            let spline = space.spline(x);
            let t = spline.exact_min_duration(&space.v_max, &space.a_max);
            let traj = crane_trajectory(&spline, t, settings.dt, hanging);
            check_plan(model, checker, &traj, goal, true).1 == Some(true)
        };
        let mut round = 0;
        while round < settings.refine_rounds && !control.cancelled() && !passes(&xb) {
            let extras = SearchExtras { swing_cost: true, accept: Some(&passes) };
            let (x, f, it, _) = search(
                model,
                checker,
                space,
                &xb,
                settings,
                hanging,
                settings.sigma0 * 0.2,
                settings.refine_iterations,
                seed + 101 + round as u64,
                &search_control,
                &progress,
                extras,
            );
            done.set(done.get() + it);
            xb = x;
            fb = f;
            iterations += it;
            round += 1;
        }
        if round > 0 {
            stop.detail = format!("{}; {round} swing-aware refinement(s)", stop.detail);
        }
    }
    // The search keeps the limits at the K phases (as the thesis and the reference); the
    // returned time scaling keeps them everywhere.
    let duration = space.spline(&xb).exact_min_duration(&space.v_max, &space.a_max);
    Attempt { x: xb, cost: fb, duration, iterations, stop }
}

/// A test a candidate (whitened via-points) passes or fails.
pub(super) type Accept<'a> = dyn Fn(&[f64]) -> bool + 'a;

/// What a [`search`] does beyond the crane cost.
#[derive(Clone, Copy, Default)]
pub(super) struct SearchExtras<'a> {
    /// Add [`swing_cost`] to every candidate's cost.
    pub(super) swing_cost: bool,
    /// Stop at the first penalty-free best candidate this accepts.
    pub(super) accept: Option<&'a Accept<'a>>,
}

/// One CMA-ES search over `space` from `x0`: (best x, its cost, generations, stop reason).
#[allow(clippy::too_many_arguments)]
pub(super) fn search(
    model: &Model,
    checker: &CollisionChecker,
    space: &ViaPointSpace,
    x0: &[f64],
    settings: &VpstoSettings,
    hanging: &HangingOffset,
    sigma0: f64,
    max_iterations: usize,
    seed: u64,
    control: &RunControl,
    generation_done: &dyn Fn(usize),
    extra: SearchExtras,
) -> (Vec<f64>, f64, usize, StopReason) {
    let options = CmaesOptions {
        popsize: Some(settings.population),
        sigma0,
        max_iterations,
        tol_fun: 1e-9,
        tol_x: 1e-9,
        tol_fun_hist: None,
        active: true,
        seed,
    };
    // Scratch (checker, kinematics, buffers) pooled across the rayon workers: each task
    // takes one (or clones the template once) and returns it.
    let scratch = std::sync::Mutex::new(Vec::<CostScratch>::new());
    let filter = checker.lane_filter(model);
    let cost = |ro: &Rollouts, out: &mut [f64]| {
        let mut s = scratch.lock().unwrap().pop().unwrap_or_else(|| CostScratch::new(model, checker));
        crane_costs_filtered(model, settings, hanging, &filter, ro, out, &mut s);
        scratch.lock().unwrap().push(s);
    };
    let mut es = Cmaes::new(x0, options);
    let mut ro = space.rollout(&[]);
    let mut values = vec![0.0; settings.population];
    let mut best_hist: Vec<f64> = Vec::new();
    let mut checked: Option<Vec<f64>> = None;
    let stop = loop {
        if let Some(s) = es.stop() {
            break s;
        }
        if control.cancelled() {
            break RunControl::cancelled_reason(format!("cancelled after {} generations", es.generation()));
        }
        generation_done(es.generation());
        let pop = es.ask().to_vec();
        eval_population(space, &pop, &mut values, settings.parallel, &mut ro, &cost);
        if extra.swing_cost {
            add_swing_costs(model, settings, hanging, space, checker, &pop, &mut values);
        }
        es.tell(&values);
        let (xb, fb) = es.best();
        best_hist.push(fb);
        let n = best_hist.len();
        if let Some(accept) = extra.accept
            && checked.as_deref() != Some(xb)
            && is_penalty_free(space, xb, model, checker, hanging)
        {
            checked = Some(xb.to_vec());
            if accept(xb) {
                break StopReason {
                    kind: StopKind::Converged,
                    detail: format!("best candidate passed the validation after {n} generations"),
                };
            }
        }
        if n > settings.stall_iterations
            && best_hist[n - 1 - settings.stall_iterations] - fb < settings.tol_cost
            && is_penalty_free(space, es.best().0, model, checker, hanging)
        {
            break StopReason {
                kind: StopKind::Converged,
                detail: format!(
                    "best duration improved by < {:.0e} s over {} generations (after {n})",
                    settings.tol_cost, settings.stall_iterations
                ),
            };
        }
    };
    let (xb, fb) = es.best();
    (xb.to_vec(), fb, es.generation(), stop)
}

/// Initial CMA-ES mean: the cheapest of the straight line (thesis), a "boom first, slew
/// later" staggering, and a "lift, slew, lower" shape that raises the inner boom (q2) on the
/// way — the start has the grapple low over the truck bed between its stake walls, where a
/// straight line often sweeps the grapple through a wall. All three are via-point vectors
/// inside the position limits; CMA-ES refines from the best.
fn initial_guess(
    model: &Model,
    checker: &CollisionChecker,
    space: &ViaPointSpace,
    settings: &VpstoSettings,
    hanging: &HangingOffset,
) -> Vec<f64> {
    let nv = space.n_knots - 2;
    let (lo, hi) = (&model.limits.position_lower, &model.limits.position_upper);
    let mk = |f: &dyn Fn(usize, f64) -> f64| -> Vec<Vec<f64>> {
        (1..=nv)
            .map(|i| {
                let s = i as f64 / (space.n_knots - 1) as f64;
                (0..space.dof)
                    .map(|j| {
                        let (a, b) = (space.start[j], space.goal[j]);
                        let k = ACTUATED[j];
                        (a + (b - a) * f(j, s)).clamp(lo[k], hi[k])
                    })
                    .collect()
            })
            .collect()
    };
    let straight = mk(&|_, s| s);
    let staggered = mk(&|j, s| if j == 0 { ((s - 0.3) / 0.7).clamp(0.0, 1.0) } else { (s / 0.6).min(1.0) });
    let mut lift = mk(&|j, s| if j == 0 { ((s - 0.2) / 0.6).clamp(0.0, 1.0) } else { s });
    for (i, v) in lift.iter_mut().enumerate() {
        let s = (i + 1) as f64 / (space.n_knots - 1) as f64;
        let bump = 0.35 * (std::f64::consts::PI * s).sin();
        v[1] = (v[1] + bump).clamp(lo[1], hi[1]);
    }
    let mut c = checker.clone();
    let mut d = Data::new(model);
    let mut best = (f64::INFINITY, Vec::new());
    for via in [straight, staggered, lift] {
        let x = space.whiten(&via);
        let ro = space.rollout(&x);
        let cost = crane_cost(model, settings, hanging, &ro, 0, &mut c, &mut d);
        if cost < best.0 {
            best = (cost, x);
        }
    }
    best.1
}
