//! The via-point search started from a given guess (a network's via-points):
//! [`refine_from`], the refinement the `vpsto-hybrid` planner runs.

use super::ViaPointSpace;
use super::cost::{colliding_phases, crane_cost, is_penalty_free};
use super::crane::{SearchExtras, VpstoSettings, crane_space, search};
use crate::collision::CollisionChecker;
use crate::model::{ActuatedVector, Data, Model};
use crate::planners::swing::SwingReplay;
use crate::planners::validation::collision_free_dense;
use crate::planners::{RunControl, StopKind, StopReason, Trajectory};
use crate::trajectory::{HangingOffset, crane_trajectory};

/// How [`refine_from`] searches from its guess: the VP-STO hybrid's searches (part of
/// [`crate::planning::HybridSettings`], flattened into its JSON).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(default)]
pub struct RefineOptions {
    /// VP-STO hybrid: CMA-ES step size around the net's via-points (whitened coordinates),
    /// both searches (cold VP-STO starts with `vpsto.sigma0` = 0.5).
    pub sigma: f64,
    /// VP-STO hybrid: population of the shortening search (cold VP-STO: `vpsto.population`).
    pub population: usize,
    /// VP-STO hybrid: generation cap of the shortening search (0: validate the guess as it is).
    pub generations: usize,
    /// VP-STO hybrid: the shortening search stops when its best cost improved by less than
    /// `stall_tolerance` s over `stall_generations` generations.
    pub stall_generations: usize,
    pub stall_tolerance: f64,
    /// VP-STO hybrid: evaluation phases K of the shortening search's cost (0:
    /// `vpsto.eval_points`; the dense validation afterwards checks between them).
    pub eval_points: usize,
    /// VP-STO hybrid: clearance both searches ask for at their cost phases, m (cold VP-STO:
    /// `vpsto.clearance`, 0.01 m). With fewer phases than cold VP-STO's, a wider margin
    /// leaves fewer collisions between them for the dense validation to find.
    pub clearance: f64,
    /// VP-STO hybrid: generation cap of the repair search (stops at the first candidate
    /// that passes the validation) where neither the shortened plan nor the guess passes.
    pub repair_generations: usize,
    /// VP-STO hybrid: where the shortened candidate and its repair fail, the blends
    /// `x₀ + α (x_s − x₀)` of the guess `x₀` and the shortened candidate `x_s` (whitened
    /// coordinates, `α = (blends − i) / (blends + 1)`, nearest the shortened one first) are
    /// validated before the guess itself; the first that passes is returned.
    pub blends: usize,
    /// Validate with the swing-aware replay as well as the dense check (both hybrids; the
    /// VP-STO hybrid's fallback then runs swing-aware too).
    pub swing_aware: bool,
}

impl Default for RefineOptions {
    /// The hybrid's defaults (tuned on seed 424242: docs/DECISIONS.md "Hybrids").
    fn default() -> Self {
        RefineOptions {
            sigma: 0.3,
            population: 16,
            generations: 30,
            stall_generations: 8,
            stall_tolerance: 1e-3,
            eval_points: 40,
            clearance: 0.02,
            repair_generations: 30,
            blends: 3,
            swing_aware: true,
        }
    }
}

/// Which candidate [`refine_from`] returns.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RefineStage {
    /// The shortening search's best candidate, validated.
    Shortened,
    /// The guess itself, validated (the shortened candidate failed or was not shorter).
    Guess,
    /// The repair search's first candidate that passed the validation.
    Repaired,
    /// A blend of the guess and the shortened candidate (see [`RefineOptions::blends`]),
    /// validated: the shortened candidate and its repair failed.
    Blended,
    /// Nothing passed: the repair search's best candidate, with its failing validation.
    Failed,
}

/// Result of [`refine_from`].
#[derive(Clone, Debug, PartialEq)]
pub struct Refinement {
    /// The 8 free via-points `[q1 q2 q3 q4 q7]` of the returned plan.
    pub via_points: Vec<ActuatedVector>,
    pub trajectory: Trajectory,
    /// Duration T, s, and VP-STO's cost of the candidate (T when penalty-free).
    pub duration: f64,
    pub cost: f64,
    /// Why the refinement ended.
    pub stop: StopReason,
    /// Wall-clock time, s.
    pub compute_time_s: f64,
    /// The collision verdict of the dense validation ([`collision_free_dense`], the same
    /// as `validate(..).collision_free`) of `trajectory`.
    pub collision_free: bool,
    /// The swing-aware replay's verdict ([`SwingReplay::collision_free`]); `None` where
    /// not asked, `Some(false)` without a replay where the dense check failed.
    pub swing_collision_free: Option<bool>,
    pub stage: RefineStage,
    pub shorten_generations: usize,
    pub repair_generations: usize,
    /// Candidates validated (dense check and, when asked, the swing-aware replay).
    pub validations: usize,
}

impl Refinement {
    /// Generations of both searches.
    pub fn generations(&self) -> usize {
        self.shorten_generations + self.repair_generations
    }

    /// Passed the dense check and, where asked, the swing-aware replay.
    pub fn passed(&self) -> bool {
        self.collision_free && self.swing_collision_free != Some(false)
    }
}

/// The via-point search started from given via-points (a network's guess) `via` (the N − 2
/// free via-points `[q1 q2 q3 q4 q7]`):
///
/// 1. **shorten**: CMA-ES with mean `via`, step size `opts.sigma`, population
///    `opts.population`, on VP-STO's cost (duration plus clearance and limit penalties at
///    the K phases, the clearance `opts.clearance`), at most `opts.generations`
///    generations or until it stalls;
/// 2. the shortest penalty-free candidate of that search, if shorter than the guess, is
///    validated (dense, and swing-aware with `opts.swing_aware`), then the guess itself;
///    the first that passes is returned;
/// 3. **repair**: otherwise a CMA-ES search from the guess over the K phases plus those
///    where the guess collides between them, stopping at the first penalty-free best
///    candidate that passes the validation, at most `opts.repair_generations`.
///
/// The validation's verdicts are computed with the boolean collision query at the points
/// of the dense validation and of the swing-aware replay (the same verdicts, at a
/// fraction of the cost of their signed distances). The result carries the true verdicts
/// of what it returns: a caller falls back when they fail ([`RefineStage::Failed`]).
#[allow(clippy::too_many_arguments)]
pub fn refine_from(
    model: &Model,
    checker: &CollisionChecker,
    start: &ActuatedVector,
    goal: &ActuatedVector,
    via: &[ActuatedVector],
    settings: &VpstoSettings,
    opts: &RefineOptions,
    control: &RunControl,
) -> Refinement {
    let hanging = HangingOffset::new(model);
    refine_from_with(model, checker, &hanging, start, goal, via, settings, opts, control)
}

/// [`refine_from`] with the hanging-offset table given (`HangingOffset::new(model)` solves
/// 73 equilibria, about a millisecond: the hybrid passes its via-point policy's table,
/// the same one).
#[allow(clippy::too_many_arguments)]
pub fn refine_from_with(
    model: &Model,
    checker: &CollisionChecker,
    hanging: &HangingOffset,
    start: &ActuatedVector,
    goal: &ActuatedVector,
    via: &[ActuatedVector],
    settings: &VpstoSettings,
    opts: &RefineOptions,
    control: &RunControl,
) -> Refinement {
    let t0 = web_time::Instant::now();
    let space = crane_space(model, start, goal, settings);
    let rows: Vec<Vec<f64>> = via.iter().map(|v| v.iter().copied().collect()).collect();
    let x0 = space.whiten(&rows);
    let trajectory_of = |x: &[f64]| {
        let spline = space.spline(x);
        let t = spline.exact_min_duration(&space.v_max, &space.a_max);
        (crane_trajectory(&spline, t, settings.dt, hanging), t)
    };
    let cost_of = |s: &VpstoSettings, sp: &ViaPointSpace, x: &[f64]| {
        let ro = sp.rollout(x);
        crane_cost(model, s, hanging, &ro, 0, &mut checker.clone(), &mut Data::new(model))
    };
    // A validated candidate: whitened x, trajectory, duration, dense and swing verdicts.
    type Checked = (Vec<f64>, Trajectory, f64, bool, Option<bool>);
    let validations = std::cell::Cell::new(0usize);
    let replay = std::cell::RefCell::new(None::<SwingReplay>);
    let check = |x: &[f64]| -> (Checked, bool) {
        validations.set(validations.get() + 1);
        let (traj, t) = trajectory_of(x);
        let mut c = checker.clone();
        let (dense, sw) = if opts.swing_aware {
            // Both verdicts in one pass ([`SwingReplay::verdicts`]).
            let (dense, swing) = replay
                .borrow_mut()
                .get_or_insert_with(|| SwingReplay::new(model))
                .verdicts(model, &mut c, &traj);
            (dense, Some(swing))
        } else {
            (collision_free_dense(model, &mut c, &traj), None)
        };
        let ok = dense && sw != Some(false);
        ((x.to_vec(), traj, t, dense, sw), ok)
    };
    let budget = (opts.generations + opts.repair_generations).max(1) as f64;
    let search_control = RunControl { cancel: control.cancel, progress: None };

    // 1. Shorten.
    let mut shorten_generations = 0;
    let mut shortened = None;
    let mut search_settings = settings.clone();
    search_settings.population = opts.population.max(2);
    search_settings.stall_iterations = opts.stall_generations;
    search_settings.tol_cost = opts.stall_tolerance;
    search_settings.clearance = opts.clearance;
    if opts.generations > 0 {
        let s = &search_settings;
        // Fewer phases, the same whitened coordinates (the prior of `settings.eval_points`).
        let short_space = match opts.eval_points {
            0 => space.clone(),
            k => {
                let phases = crate::trajectory::uniform_phases(k);
                space.at_phases(&phases, settings.eval_points)
            }
        };
        let progress = |it: usize| control.report(it as f64 / budget);
        let (xb, fb, it, _) = search(
            model,
            checker,
            &short_space,
            &x0,
            s,
            hanging,
            opts.sigma,
            opts.generations,
            settings.seed,
            &search_control,
            &progress,
            SearchExtras::default(),
        );
        shorten_generations = it;
        if fb < cost_of(s, &short_space, &x0) && is_penalty_free(&short_space, &xb, model, checker, hanging) {
            shortened = Some(xb);
        }
    }

    // 2. The shortened candidate, else a repair from it, else its blends with the guess,
    //    else the guess; without a shortened candidate the guess, else a repair from it.
    let repair = |from: &[f64]| -> (Option<Checked>, Vec<f64>, usize, StopReason) {
        let mut phases = space.basis.phases.clone();
        phases.extend(colliding_phases(model, checker, &space.spline(from), hanging, 1000));
        phases.sort_by(f64::total_cmp);
        phases.dedup();
        let refined = space.at_phases(&phases, settings.eval_points);
        // The last candidate that passed (not checked twice).
        let passed: std::cell::RefCell<Option<Checked>> = std::cell::RefCell::new(None);
        let accept = |x: &[f64]| {
            let (c, ok) = check(x);
            if ok {
                *passed.borrow_mut() = Some(c);
            }
            ok
        };
        let progress = |it: usize| control.report((opts.generations + it) as f64 / budget);
        let extras = SearchExtras { swing_cost: false, accept: Some(&accept) };
        let (x, _, it, stop) = search(
            model,
            checker,
            &refined,
            from,
            &search_settings,
            hanging,
            opts.sigma,
            opts.repair_generations,
            settings.seed,
            &search_control,
            &progress,
            extras,
        );
        let passed = passed.into_inner().filter(|c| c.0 == x);
        (passed, x, it, stop)
    };
    let mut repair_generations = 0;
    let mut result: Option<(Checked, RefineStage, StopReason)> = None;
    let mut last_failed: Option<(Checked, StopReason)> = None;
    let converged = |why: String| StopReason::new(StopKind::Converged, why);
    let guess_first = shortened.is_none();
    let order: Vec<(Vec<f64>, RefineStage)> = match shortened {
        Some(xb) => {
            let n = opts.blends;
            let blend = |i: usize| {
                let a = (n - i) as f64 / (n + 1) as f64;
                let x: Vec<f64> = x0.iter().zip(&xb).map(|(g, s)| g + a * (s - g)).collect();
                (x, RefineStage::Blended)
            };
            let mut order = vec![(xb.clone(), RefineStage::Shortened)];
            order.extend((0..n).map(blend));
            order.push((x0.clone(), RefineStage::Guess));
            order
        }
        None => vec![(x0.clone(), RefineStage::Guess)],
    };
    for (i, (x, stage)) in order.into_iter().enumerate() {
        if control.cancelled() {
            break;
        }
        let (c, ok) = check(&x);
        if ok {
            let why = match stage {
                RefineStage::Shortened => {
                    format!("shortened in {shorten_generations} generations, validated")
                }
                RefineStage::Blended => {
                    "a blend of the guess and the shortened candidate passed the validation".to_string()
                }
                _ => "the guess passed the validation".to_string(),
            };
            result = Some((c, stage, converged(why)));
            break;
        }
        last_failed = Some((c, StopReason::new(StopKind::Converged, "failed the validation")));
        // Repair from the first candidate only (the shortened one, or the guess).
        if i == 0 && opts.repair_generations > 0 && !control.cancelled() {
            let (passed, xr, it, stop) = repair(&x);
            repair_generations += it;
            if let Some(c) = passed {
                result = Some((c, RefineStage::Repaired, stop));
                break;
            }
            if guess_first || xr != x {
                last_failed = Some((check(&xr).0, stop));
            }
        }
    }
    let (checked, stage, stop) = match (result, last_failed) {
        (Some(r), _) => r,
        (None, Some((c, stop))) => (c, RefineStage::Failed, stop),
        (None, None) => (check(&x0).0, RefineStage::Failed, RunControl::cancelled_reason("cancelled".into())),
    };
    let (x, trajectory, duration, collision_free, swing_collision_free) = checked;
    Refinement {
        via_points: space.via_points(&x).iter().map(|v| ActuatedVector::from_column_slice(v)).collect(),
        trajectory,
        duration,
        cost: cost_of(settings, &space, &x),
        stop,
        compute_time_s: t0.elapsed().as_secs_f64(),
        collision_free,
        swing_collision_free,
        stage,
        shorten_generations,
        repair_generations,
        validations: validations.get(),
    }
}
