//! The crane cost of a candidate ([`crane_cost`], [`crane_cost_memo`]: duration plus limit
//! and clearance penalties at the K phases, grapple hanging; [`swing_cost`] for the
//! swing-aware refinement) and the dense checks around it ([`colliding_phases`],
//! [`is_penalty_free`]).

use super::{Rollouts, ViaPointSpace, VpstoSettings};
use crate::collision::{ClearanceMemo, CollisionChecker, LANES, LaneFilter};
use crate::dynamics::grapple_energy;
use crate::model::{ACTUATED, ActuatedVector, Data, JointVector, Limits, Model, NA, NQ};
use crate::planners::swing::SwingReplay;
use crate::trajectory::{HangingOffset, Spline, crane_trajectory};
use std::f64::consts::FRAC_PI_2;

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

/// Scratch of [`crane_costs_filtered`] (one per worker): a checker and kinematics for the
/// exact queries.
#[derive(Clone, Debug)]
pub(super) struct CostScratch {
    pub(super) checker: CollisionChecker,
    pub(super) data: Data,
}

impl CostScratch {
    pub(super) fn new(model: &Model, checker: &CollisionChecker) -> Self {
        CostScratch { checker: checker.clone(), data: Data::new(model) }
    }
}

/// [`crane_cost`] of every candidate of `ro` into `out`, with the batched far-pair filter:
/// the K configurations of a candidate go through [`LaneFilter`] in blocks of [`LANES`]
/// (SIMD lanes, straight from the rollout's positions), and only the phases with a body
/// the filter cannot certify far are queried exactly, over those bodies
/// ([`CollisionChecker::clearance_below_bodies`], on the exact configuration). The same
/// costs, bit for bit: the exact query skips the certified bodies' pairs too, the penalties
/// are summed in the same order, and a zero limit term (skipped) adds nothing.
#[allow(clippy::needless_range_loop)] // lane loops
pub(super) fn crane_costs_filtered(
    model: &Model,
    settings: &VpstoSettings,
    hanging: &HangingOffset,
    filter: &LaneFilter,
    ro: &Rollouts,
    out: &mut [f64],
    scratch: &mut CostScratch,
) {
    struct Op<'a> {
        model: &'a Model,
        settings: &'a VpstoSettings,
        hanging: &'a HangingOffset,
        filter: &'a LaneFilter,
        ro: &'a Rollouts,
        out: &'a mut [f64],
        scratch: &'a mut CostScratch,
    }
    impl pulp::WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _: S) {
            let Op { model, settings, hanging, filter, ro, out, scratch } = self;
            let limits = &model.limits;
            let v_max: [f64; NA] = std::array::from_fn(|j| limits.velocity[ACTUATED[j]]);
            let a_max: [f64; NA] = std::array::from_fn(|j| limits.acceleration[j]);
            // The actuated joints' bounds do not depend on q (only q5's does).
            let (lo, hi) = limits.position_bounds(&JointVector::zeros());
            let k_pts = ro.n_phases();
            let mut world = filter.scratch();
            let all = filter.all();
            for (cand, v) in out.iter_mut().enumerate() {
                let t = ro.duration(cand, &v_max, &a_max);
                let mut penalty = 0.0;
                for k0 in (0..k_pts).step_by(LANES) {
                    let mut q = [[0.0; LANES]; NQ];
                    for m in 0..LANES {
                        // A short last block repeats its last phase.
                        let k = (k0 + m).min(k_pts - 1);
                        for (j, &i) in ACTUATED.iter().enumerate() {
                            q[i][m] = ro.position(cand, k, j);
                        }
                        let o = hanging.offset_close(q[6][m]);
                        q[4][m] = Limits::q5_hanging(q[1][m], q[2][m]) + o[0];
                        q[5][m] = FRAC_PI_2 + o[1];
                    }
                    let marks = if filter.enabled() {
                        filter.block(&q, settings.clearance, &mut world)
                    } else {
                        [all; LANES]
                    };
                    // Is any phase of the block outside a position limit? (Mostly not: then
                    // the per-phase limit terms below are all zero and skipped.)
                    let mut outside = false;
                    for &i in &ACTUATED {
                        for m in 0..LANES {
                            outside |= !(q[i][m] >= lo[i] && q[i][m] <= hi[i]);
                        }
                    }
                    for m in 0..LANES.min(k_pts - k0) {
                        if outside {
                            for &i in &ACTUATED {
                                // The division only for a violation (the same quotient).
                                let raw = (lo[i] - q[i][m]).max(q[i][m] - hi[i]).max(0.0);
                                if raw != 0.0 {
                                    penalty += settings.limit_penalty * (raw / (hi[i] - lo[i]));
                                }
                            }
                        }
                        if marks[m] != 0 {
                            let qa = ActuatedVector::from_fn(|j, _| q[ACTUATED[j]][m]);
                            let qe = hanging.configuration(&qa);
                            let CostScratch { checker, data } = scratch;
                            if let Some(d) =
                                checker.clearance_below_bodies(model, data, &qe, settings.clearance, marks[m])
                            {
                                penalty += settings.collision_penalty
                                    + settings.depth_penalty * (settings.clearance - d);
                            }
                        }
                    }
                }
                *v = t + penalty / k_pts as f64 * 10.0;
            }
        }
    }
    assert_eq!(out.len(), ro.n_candidates(), "one cost per candidate");
    if ro.n_phases() == 0 {
        for (cand, v) in out.iter_mut().enumerate() {
            *v = crane_cost(model, settings, hanging, ro, cand, &mut scratch.checker, &mut scratch.data);
        }
        return;
    }
    pulp::Arch::new().dispatch(Op { model, settings, hanging, filter, ro, out, scratch });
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
