//! The crane cost of a candidate ([`crane_cost`], [`crane_cost_memo`]: duration plus limit
//! and clearance penalties at the K phases, grapple hanging; [`swing_cost`] for the
//! swing-aware refinement) and the dense checks around it ([`colliding_phases`],
//! [`is_penalty_free`]).

use super::{Rollouts, ViaPointSpace, VpstoSettings};
use crate::collision::{ClearanceMemo, CollisionChecker};
use crate::dynamics::grapple_energy;
use crate::model::{ACTUATED, ActuatedVector, Data, Model, NA};
use crate::planners::swing::SwingReplay;
use crate::trajectory::{HangingOffset, Spline, crane_trajectory};

/// Swing-aware part of a candidate's cost: its trajectory (minimal duration, sampled at
/// `settings.dt`) replayed with the grapple swinging; the clearance penalties of
/// [`crane_cost`] at its samples (averaged the same way) plus the final swing energy.
pub(super) fn swing_cost(
    model: &Model,
    settings: &VpstoSettings,
    hanging: &HangingOffset,
    space: &ViaPointSpace,
    x: &[f64],
    checker: &mut CollisionChecker,
    data: &mut Data,
) -> f64 {
    let spline = space.spline(x);
    let t = spline.exact_min_duration(&space.v_max, &space.a_max);
    let traj = crane_trajectory(&spline, t, settings.dt, hanging);
    let Ok(swung) = SwingReplay::new(model).swing(model, &traj) else {
        return settings.collision_penalty * 10.0;
    };
    let mut penalty = 0.0;
    for q in &swung.q {
        if let Some(d) = checker.clearance_below(model, data, q, settings.clearance) {
            penalty += settings.collision_penalty + settings.depth_penalty * (settings.clearance - d);
        }
    }
    let (q, qd) = (swung.q.last().unwrap(), swung.qd.last().unwrap());
    let energy = grapple_energy(model, data, q, qd).normalized;
    penalty / swung.q.len() as f64 * 10.0 + settings.swing_energy_weight * energy
}

/// Cost of one crane candidate with its own scratch.
pub(super) fn crane_cost(
    model: &Model,
    settings: &VpstoSettings,
    hanging: &HangingOffset,
    ro: &Rollouts,
    cand: usize,
    checker: &mut CollisionChecker,
    data: &mut Data,
) -> f64 {
    crane_cost_memo(model, settings, hanging, ro, cand, checker, data, &mut ClearanceMemo::new())
}

/// [`crane_cost`] with a clearance memo: the clearance queries of phases that the memo's
/// reference configuration certifies to be clear are skipped (the same cost, bit for bit:
/// [`CollisionChecker::clearance_below_memo`]).
#[allow(clippy::too_many_arguments)]
pub(super) fn crane_cost_memo(
    model: &Model,
    settings: &VpstoSettings,
    hanging: &HangingOffset,
    ro: &Rollouts,
    cand: usize,
    checker: &mut CollisionChecker,
    data: &mut Data,
    memo: &mut ClearanceMemo,
) -> f64 {
    let limits = &model.limits;
    let v_max: [f64; NA] = std::array::from_fn(|j| limits.velocity[ACTUATED[j]]);
    let a_max: [f64; NA] = std::array::from_fn(|j| limits.acceleration[j]);
    let t = ro.duration(cand, &v_max, &a_max);
    let k_pts = ro.n_phases();
    let mut penalty = 0.0;
    for p in ro.phases(cand) {
        let qa = ActuatedVector::from_iterator(p);
        let q = hanging.configuration(&qa);
        let (lo, hi) = limits.position_bounds(&q);
        for &i in &ACTUATED {
            let over = (lo[i] - q[i]).max(q[i] - hi[i]).max(0.0) / (hi[i] - lo[i]);
            penalty += settings.limit_penalty * over;
        }
        if let Some(d) = checker.clearance_below_memo(memo, model, data, &q, settings.clearance) {
            penalty += settings.collision_penalty + settings.depth_penalty * (settings.clearance - d);
        }
    }
    t + penalty / k_pts as f64 * 10.0
}

/// Velocity and acceleration limits of the actuated joints q1 q2 q3 q4 q7.
pub(super) fn actuated_limits(model: &Model) -> (Vec<f64>, Vec<f64>) {
    let limits = &model.limits;
    (ACTUATED.iter().map(|&i| limits.velocity[i]).collect(), limits.acceleration.iter().copied().collect())
}

/// Phases (of `n` uniform ones, with both neighbours) where the spline's configuration,
/// grapple hanging, collides.
pub(super) fn colliding_phases(
    model: &Model,
    checker: &CollisionChecker,
    spline: &Spline,
    hanging: &HangingOffset,
    n: usize,
) -> Vec<f64> {
    let mut c = checker.clone();
    let mut d = Data::new(model);
    let mut memo = ClearanceMemo::new();
    let mut out = Vec::new();
    for i in 0..n {
        let s = i as f64 / (n - 1) as f64;
        let (p, _, _) = spline.eval(s);
        let qa = ActuatedVector::from_iterator(p.iter().copied());
        if !c.collision_free_memo(&mut memo, model, &mut d, &hanging.configuration(&qa)) {
            for k in [i.saturating_sub(1), i, (i + 1).min(n - 1)] {
                out.push(k as f64 / (n - 1) as f64);
            }
        }
    }
    out
}

/// [`swing_cost`] of every candidate of `pop` (row per candidate) added to `values`.
pub(super) fn add_swing_costs(
    model: &Model,
    settings: &VpstoSettings,
    hanging: &HangingOffset,
    space: &ViaPointSpace,
    checker: &CollisionChecker,
    pop: &[f64],
    values: &mut [f64],
) {
    let dim = space.dim();
    let one = |x: &[f64], v: &mut f64| {
        *v += swing_cost(model, settings, hanging, space, x, &mut checker.clone(), &mut Data::new(model));
    };
    #[cfg(feature = "parallel")]
    if settings.parallel {
        use rayon::prelude::*;
        pop.par_chunks(dim).zip(values.par_iter_mut()).for_each(|(x, v)| one(x, v));
        return;
    }
    for (x, v) in pop.chunks(dim).zip(values.iter_mut()) {
        one(x, v);
    }
}

pub(super) fn is_penalty_free(
    space: &ViaPointSpace,
    x: &[f64],
    model: &Model,
    checker: &CollisionChecker,
    hanging: &HangingOffset,
) -> bool {
    let ro = space.rollout(x);
    let mut c = checker.clone();
    let mut d = Data::new(model);
    let settings = VpstoSettings::default();
    let t = ro.duration(0, &space.v_max, &space.a_max);
    (crane_cost(model, &settings, hanging, &ro, 0, &mut c, &mut d) - t).abs() < 1e-12
}
