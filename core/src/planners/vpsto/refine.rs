//! The via-point search started from a given guess (a network's via-points):
//! [`refine_from`], the refinement the `vpsto-hybrid` planner runs.

use super::ViaPointSpace;
use super::crane::{
    SearchExtras, VpstoResult, VpstoSettings, check_plan, colliding_phases, crane_cost, crane_space, search,
};
use crate::collision::CollisionChecker;
use crate::model::{ActuatedVector, Data, Model};
use crate::planners::validation::Validation;
use crate::planners::{RunControl, StopKind, StopReason, Trajectory};
use crate::trajectory::{HangingOffset, crane_trajectory};

/// The via-point search started from given via-points (a network's guess): CMA-ES with
/// mean `via` (the N − 2 free via-points `[q1 q2 q3 q4 q7]`), step size `sigma` (whitened
/// coordinates) and at most `generations` generations, over the K phases plus those where
/// the guess collides between them. The guess itself is checked first; the search stops at
/// the first penalty-free best candidate that passes the dense validation (and, with
/// `swing_aware`, the swing-aware replay). The result carries the true validation of what
/// it returns (the guess or the best candidate found): a caller falls back when it fails.
#[allow(clippy::too_many_arguments)]
pub fn refine_from(
    model: &Model,
    checker: &CollisionChecker,
    start: &ActuatedVector,
    goal: &ActuatedVector,
    via: &[ActuatedVector],
    settings: &VpstoSettings,
    sigma: f64,
    generations: usize,
    swing_aware: bool,
    control: &RunControl,
) -> VpstoResult {
    let t0 = web_time::Instant::now();
    let hanging = HangingOffset::new(model);
    let space = crane_space(model, start, goal, settings);
    let rows: Vec<Vec<f64>> = via.iter().map(|v| v.iter().copied().collect()).collect();
    let x0 = space.whiten(&rows);
    let trajectory_of = |x: &[f64]| {
        let spline = space.spline(x);
        let t = spline.exact_min_duration(&space.v_max, &space.a_max);
        (crane_trajectory(&spline, t, settings.dt, &hanging), t)
    };
    // The last candidate that passed, with its trajectory and checks (not checked twice).
    type Passed = (Vec<f64>, Trajectory, f64, Validation, Option<bool>);
    let passed: std::cell::RefCell<Option<Passed>> = std::cell::RefCell::new(None);
    let passes = |x: &[f64]| {
        let (traj, t) = trajectory_of(x);
        let (v, sw) = check_plan(model, checker, &traj, goal, swing_aware);
        let ok = v.collision_free && sw != Some(false);
        if ok {
            *passed.borrow_mut() = Some((x.to_vec(), traj, t, v, sw));
        }
        ok
    };
    let (x, iterations, stop) = if passes(&x0) {
        (x0, 0, StopReason::new(StopKind::Converged, "the guess passed the validation"))
    } else {
        let mut phases = space.basis.phases.clone();
        phases.extend(colliding_phases(model, checker, &space.spline(&x0), &hanging, 1000));
        phases.sort_by(f64::total_cmp);
        phases.dedup();
        let refined = ViaPointSpace::with_phases(
            start.as_slice(),
            goal.as_slice(),
            &space.v_max,
            &space.a_max,
            settings.n_knots,
            &phases,
            settings.eval_points,
        );
        let progress = |it: usize| control.report(it as f64 / generations.max(1) as f64);
        let search_control = RunControl { cancel: control.cancel, progress: None };
        let extras = SearchExtras { swing_cost: false, accept: Some(&passes) };
        let (x, _, it, stop) = search(
            model,
            checker,
            &refined,
            &x0,
            settings,
            &hanging,
            sigma,
            generations,
            settings.seed,
            &search_control,
            &progress,
            extras,
        );
        (x, it, stop)
    };
    let (trajectory, duration, validation, swing_collision_free) = match passed.into_inner() {
        Some((px, traj, t, v, sw)) if px == x => (traj, t, v, sw),
        _ => {
            let (traj, t) = trajectory_of(&x);
            let (v, sw) = check_plan(model, checker, &traj, goal, swing_aware);
            (traj, t, v, sw)
        }
    };
    let mut d = Data::new(model);
    let ro = space.rollout(&x);
    let cost = crane_cost(model, settings, &hanging, &ro, 0, &mut checker.clone(), &mut d);
    VpstoResult {
        via_points: space.via_points(&x).iter().map(|v| ActuatedVector::from_column_slice(v)).collect(),
        trajectory,
        duration,
        cost,
        iterations,
        stop,
        compute_time_s: t0.elapsed().as_secs_f64(),
        validation,
        swing_collision_free,
    }
}
