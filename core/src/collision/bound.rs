//! Clearance certified from a nearby configuration: the planners' cost queries many
//! configurations along a path, most of them far from every obstacle, and a configuration
//! whose bodies cannot have come closer than the query's threshold need not be queried.
//!
//! [`BodyMotion`] bounds how far any point of a crane body can move between two
//! configurations: along the straight joint-space path from `q` to `q'` a point `p` of body
//! `b` moves with speed `|Σ_j ω_j × (p − o_j) q̇_j + Σ_j a_j q̇_j| ≤ Σ_j r_bj |q̇_j|`, where
//! `r_bj` bounds the distance of the body's points from joint `j`'s axis (the sum of the
//! link offsets from that joint down to the body plus the shape's extent) and is 1 for a
//! prismatic joint; a jib whose cylinder grows with q4 adds `|∂end/∂q4|` (its points at
//! share `s` along the axis move by `s·∂end/∂q4`). So every point of the body at `q'` lies
//! within `M_b = Σ_j k_bj |q'_j − q_j|` of the body at `q`, and every pair distance at `q'`
//! is at least its distance at `q` minus `M_b`.
//!
//! [`ClearanceMemo`] keeps a reference configuration with a lower bound of each body's
//! distance to the scene (bounding-box gaps, exact distances where the query made them);
//! [`CollisionChecker::clearance_below_memo`] and [`CollisionChecker::collision_free_memo`]
//! answer from it when the bound decides the query, and otherwise run the exact query
//! (which becomes the new reference). The answers are those of
//! [`CollisionChecker::clearance_below`] and [`CollisionChecker::collision_free`], bit for
//! bit: a certified configuration is one where every pair is farther than the threshold
//! plus [`MARGIN`], and the exact query returns `None` / `true` there.

use super::{CollisionChecker, CraneBody, LocalShape};
use crate::kinematics::{joint_value, local_placement};
use crate::model::{Data, JointKind, JointVector, Model, NQ};

/// Slack the certificate keeps beyond the threshold, m: the bounding boxes' and parry's
/// rounding (distances of a few metres to ~1e-12 m) stay far below it.
pub const MARGIN: f64 = 1e-6;

/// How far a prismatic coordinate may leave its position limits (either way) and still be
/// bounded, m: the reach of the joints above it grows with the extension.
const EXTENSION_SLACK: f64 = 0.5;

/// Most crane bodies a memo tracks (a bit each); checkers with more query exactly.
const MAX_BODIES: usize = 64;

/// Longest joint chain above a crane body that [`BodyMotion`] bounds.
const MAX_CHAIN: usize = 8;

/// One joint above a crane body, nearest first.
#[derive(Clone, Debug)]
struct ChainJoint {
    /// Model body the joint moves (its frame's origin lies on the joint's axis).
    model_body: usize,
    coord: usize,
    /// `|multiplier|`: joint speed per coordinate speed.
    m: f64,
    /// Axis in the body's frame; `None` for a prismatic joint.
    axis: Option<nalgebra::Vector3<f64>>,
    /// Largest distance of the crane body's points from the axis over all configurations
    /// within the bounded range, m (sum of the link offsets down to the body and the
    /// shape's extent).
    reach: f64,
}

/// Motion bound of one crane body: every point of the body moves by at most
/// [`Self::distance`] between two configurations while every prismatic coordinate `j` stays
/// within `|q_j| ≤ reach[j]` at both ends (the reaches of the joints above it assume so).
/// `None` from [`Self::new`] when the body cannot be bounded (a growing cylinder whose
/// growth is not along its axis, or a longer chain than [`MAX_CHAIN`]).
#[derive(Clone, Debug)]
pub(super) struct BodyMotion {
    chain: Vec<ChainJoint>,
    /// `|∂end/∂q4|` of a growing cylinder (0 otherwise): its points move by at most this per
    /// metre of q4 relative to the body's frame.
    growth: f64,
    reach: [f64; NQ],
    /// The coordinates with a finite reach (the prismatic ones).
    bounded: Vec<usize>,
}

impl BodyMotion {
    pub(super) fn new(model: &Model, body: &CraneBody) -> Option<Self> {
        let lim = &model.limits;
        let reach: [f64; NQ] = std::array::from_fn(|c| {
            let prismatic = model.bodies.iter().any(|b| b.coord == c && b.kind == JointKind::Prismatic);
            if prismatic {
                lim.position_lower[c].abs().max(lim.position_upper[c].abs()) + EXTENSION_SLACK
            } else {
                f64::INFINITY
            }
        });
        let q4 = super::Q4;
        let mut growth = 0.0;
        // The shape's extent in its body's frame.
        let frame = &model.frames[body.frame];
        let extent = frame.placement.trans.norm()
            + match body.local {
                LocalShape::Box { center, half_extents } => center.norm() + half_extents.norm(),
                LocalShape::Cylinder { from, to, to_per_q4, radius } => {
                    if to_per_q4.norm() > 0.0 {
                        let axis = to - from;
                        if axis.cross(&to_per_q4).norm() > 1e-12 * axis.norm() * to_per_q4.norm()
                            || axis.dot(&to_per_q4) < 0.0
                            || !reach[q4].is_finite()
                        {
                            return None;
                        }
                        growth = to_per_q4.norm();
                    }
                    from.norm().max(to.norm() + to_per_q4.norm() * reach[q4]) + radius
                }
            };
        // Up the chain: the reach from each joint's axis grows by each link passed.
        let mut reach_here = extent;
        let mut chain = Vec::new();
        let mut cursor = frame.body;
        while let Some(i) = cursor {
            let b = &model.bodies[i];
            let m = b.multiplier.abs();
            let revolute = b.kind == JointKind::Revolute;
            chain.push(ChainJoint {
                model_body: i,
                coord: b.coord,
                m,
                axis: revolute.then_some(b.axis),
                reach: reach_here,
            });
            reach_here += b.joint_placement.trans.norm();
            if !revolute {
                reach_here += m * reach[b.coord];
            }
            cursor = b.parent;
        }
        let bounded = (0..NQ).filter(|&j| reach[j].is_finite()).collect();
        (chain.len() <= MAX_CHAIN).then_some(BodyMotion { chain, growth, reach, bounded })
    }

    /// Distances of the body's points from each chain joint's axis at the reference whose
    /// kinematics `data` holds, given a sphere around the body (centre, radius), m; each
    /// at most the joint's global reach.
    fn axis_distances(&self, data: &Data, center: &nalgebra::Vector3<f64>, radius: f64) -> [f64; MAX_CHAIN] {
        let mut r = [f64::INFINITY; MAX_CHAIN];
        for (r, j) in r.iter_mut().zip(&self.chain) {
            *r = match j.axis {
                Some(axis) => {
                    let w = &data.world_m_body[j.model_body];
                    let d = (center - w.trans).cross(&(w.rot * axis)).norm() + radius;
                    // Rounding of the kinematics and of the sphere: far below the allowance.
                    (d * (1.0 + 1e-9) + 1e-9).min(j.reach)
                }
                None => j.reach,
            };
        }
        r
    }

    /// The bound [`Self::within`] compares, in full: how far any point of the body can
    /// move from `q0` to `q1` (straight in joint space), `+inf` where a prismatic
    /// coordinate leaves the bounded range.
    #[inline]
    fn distance_from(&self, r0: &[f64; MAX_CHAIN], q0: &JointVector, q1: &JointVector) -> f64 {
        for j in 0..NQ {
            if q0[j].abs() > self.reach[j] || q1[j].abs() > self.reach[j] {
                return f64::INFINITY;
            }
        }
        let mut below = self.growth * (q1[super::Q4] - q0[super::Q4]).abs();
        for (j, &r) in self.chain.iter().zip(r0) {
            let dq = j.m * (q1[j.coord] - q0[j.coord]).abs();
            below += if j.axis.is_some() { dq * j.reach.min(r + below) } else { dq };
        }
        below
    }

    /// Is the distance any point of the body can move from `q0` to `q1` (straight in joint
    /// space) at most `budget`? (Summing stops once it is above.) The distance is bounded
    /// given each chain joint's axis distance at `q0` (`r0`, [`Self::axis_distances`]; the
    /// global reaches where unknown), and unbounded (no) where a prismatic coordinate leaves the
    /// bounded range. Along the path a point's distance from joint `j`'s axis changes by no
    /// more than the motion the joints below `j` give it, so joint `j` moves the point by at
    /// most `|Δq_j|·min(reach_j, r0_j + motion below j)`.
    #[inline]
    fn within(&self, r0: &[f64; MAX_CHAIN], q0: &JointVector, q1: &JointVector, budget: f64) -> bool {
        for &j in &self.bounded {
            if q0[j].abs() > self.reach[j] || q1[j].abs() > self.reach[j] {
                return false;
            }
        }
        let mut below = self.growth * (q1[super::Q4] - q0[super::Q4]).abs();
        for (j, &r) in self.chain.iter().zip(r0) {
            let dq = j.m * (q1[j.coord] - q0[j.coord]).abs();
            below += if j.axis.is_some() { dq * j.reach.min(r + below) } else { dq };
            if below > budget {
                return false;
            }
        }
        true
    }

    /// The bound with the global reaches (for the tests).
    #[cfg(test)]
    fn distance(&self, q0: &JointVector, q1: &JointVector) -> f64 {
        self.distance_from(&[f64::INFINITY; MAX_CHAIN], q0, q1)
    }
}

/// A crane body's reference for [`ClearanceMemo`].
#[derive(Clone, Copy, Debug)]
struct Reference {
    q: JointVector,
    /// Lower bound of the body's distance to every obstacle at `q`, m.
    lower: f64,
    /// The body's distances from its chain joints' axes at `q`.
    axis_distances: [f64; MAX_CHAIN],
}

/// Per crane body, a reference configuration and a lower bound of the body's distance to
/// the scene there, for [`CollisionChecker::clearance_below_memo`] /
/// [`CollisionChecker::collision_free_memo`]; counts of the body queries it answered
/// (`certified`) and of those it ran exactly (`exact`).
#[derive(Clone, Debug, Default)]
pub struct ClearanceMemo {
    refs: Vec<Option<Reference>>,
    pub certified: usize,
    pub exact: usize,
}

impl ClearanceMemo {
    pub fn new() -> Self {
        Self::default()
    }

    /// Forget the references (the counts stay).
    pub fn clear(&mut self) {
        self.refs.clear();
    }

    /// Does body `b`'s reference show it farther than `threshold + MARGIN` from the scene at
    /// `q`?
    #[inline]
    fn certifies(&self, motion: &Option<BodyMotion>, b: usize, q: &JointVector, threshold: f64) -> bool {
        let Some(Some(r)) = self.refs.get(b) else { return false };
        // +inf: the body has no pair with the scene.
        if r.lower == f64::INFINITY {
            return true;
        }
        // A body that cannot be bounded never certifies.
        let budget = r.lower - (threshold + MARGIN);
        budget >= 0.0 && motion.as_ref().is_some_and(|m| m.within(&r.axis_distances, &r.q, q, budget))
    }
}

/// Which crane bodies a memo query must run exactly (a bit per body) and the last model
/// body whose kinematics they need.
struct Needed {
    bodies: u64,
    last_model_body: Option<usize>,
}

impl CollisionChecker {
    /// [`Self::clearance_below`] of `q`, answered from `memo` for each crane body that its
    /// reference configuration certifies to be at least `threshold` from every obstacle;
    /// the other bodies are queried exactly (the kinematics only as far down the chain as
    /// they need), `q` becoming their reference. The same value as
    /// [`Self::clearance_below`], bit for bit. `data` is left with partial kinematics.
    pub fn clearance_below_memo(
        &mut self,
        memo: &mut ClearanceMemo,
        model: &Model,
        data: &mut Data,
        q: &JointVector,
        threshold: f64,
    ) -> Option<f64> {
        if self.bodies.len() > MAX_BODIES {
            return self.clearance_below(model, data, q, threshold);
        }
        let need = self.needed(memo, model, data, q, threshold)?;
        let mut min: Option<f64> = None;
        let mut lower = [f64::INFINITY; MAX_BODIES];
        let mut lower2 = [f64::INFINITY; MAX_BODIES];
        let far2 = threshold * threshold * (1.0 + 1e-12);
        for i in 0..self.pairs.len() {
            let (b, o) = self.pairs[i];
            if need.bodies & (1 << b) == 0 {
                continue;
            }
            // Most pairs are far apart: their squared gap decides without a square root
            // (beyond `threshold²` by more than the rounding, the gap is ≥ `threshold`).
            let gap2 = self.aabb_gap_squared_at_update(b, o);
            if gap2 > far2 {
                lower2[b] = lower2[b].min(gap2);
                continue;
            }
            let gap = gap2.sqrt();
            let mut low = gap;
            if gap < threshold {
                let d = self.pair_at_update(b, o).distance;
                // parry's distances come from points on the shapes (never below the true
                // distance); the allowance covers rounding.
                low = low.max(d - MARGIN * (1.0 + d.abs()));
                if d < threshold && min.is_none_or(|m| d < m) {
                    min = Some(d);
                }
            }
            lower[b] = lower[b].min(low);
        }
        for (l, l2) in lower.iter_mut().zip(lower2).take(self.bodies.len()) {
            *l = l.min(l2.sqrt());
        }
        self.remember(memo, data, &need, q, threshold, &lower);
        min
    }

    /// [`Self::collision_free`] of `q`, answered from `memo` for each crane body whose
    /// reference configuration certifies a positive distance to every obstacle; the other
    /// bodies are tested exactly (`q` becoming their reference, with bounding-box gaps as
    /// the bounds). The same answer as [`Self::collision_free`].
    pub fn collision_free_memo(
        &mut self,
        memo: &mut ClearanceMemo,
        model: &Model,
        data: &mut Data,
        q: &JointVector,
    ) -> bool {
        if self.bodies.len() > MAX_BODIES {
            return self.collision_free(model, data, q);
        }
        let Some(need) = self.needed(memo, model, data, q, 0.0) else { return true };
        let mut lower = [f64::INFINITY; MAX_BODIES];
        for &(b, o) in &self.pairs {
            if need.bodies & (1 << b) != 0 {
                lower[b] = lower[b].min(self.aabb_gap_at_update(b, o));
            }
        }
        self.remember(memo, data, &need, q, 0.0, &lower);
        for i in 0..self.pairs.len() {
            let (b, o) = self.pairs[i];
            if need.bodies & (1 << b) == 0 {
                continue;
            }
            self.ensure_iso(b);
            let (state, obs) = (&self.states[b], &self.obstacle_geom[o]);
            if !super::aabb_overlap(&state.aabb_min, &state.aabb_max, &obs.aabb_min, &obs.aabb_max) {
                continue;
            }
            if super::convex::intersects(
                &state.iso,
                &state.shape,
                &obs.iso,
                &obs.shape,
                &mut self.scratch.simplex,
            ) {
                return false;
            }
        }
        true
    }

    /// The bodies `memo` does not certify at `q`, with their kinematics and placements
    /// updated; `None` when it certifies them all.
    fn needed(
        &mut self,
        memo: &mut ClearanceMemo,
        model: &Model,
        data: &mut Data,
        q: &JointVector,
        threshold: f64,
    ) -> Option<Needed> {
        let mut need = Needed { bodies: 0, last_model_body: None };
        for b in 0..self.bodies.len() {
            if memo.certifies(&self.motion[b], b, q, threshold) {
                memo.certified += 1;
                continue;
            }
            memo.exact += 1;
            need.bodies |= 1 << b;
            // A body fixed to the world needs no kinematics.
            if let Some(i) = self.bodies[b].body {
                need.last_model_body = need.last_model_body.max(Some(i));
            }
        }
        if need.bodies == 0 {
            return None;
        }
        kinematics_prefix(model, data, q, need.last_model_body);
        for b in 0..self.bodies.len() {
            if need.bodies & (1 << b) != 0 {
                self.update_body(model, data, q, b);
            }
        }
        Some(need)
    }

    /// Make `q` the reference of the bodies queried exactly, with their lower bounds and
    /// (from the kinematics in `data`) their axis distances where they can certify
    /// `threshold`.
    fn remember(
        &self,
        memo: &mut ClearanceMemo,
        data: &Data,
        need: &Needed,
        q: &JointVector,
        threshold: f64,
        lower: &[f64; MAX_BODIES],
    ) {
        memo.refs.resize(self.bodies.len(), None);
        for (b, r) in memo.refs.iter_mut().enumerate() {
            if need.bodies & (1 << b) != 0 {
                let s = &self.states[b];
                let center = (s.aabb_min + s.aabb_max) * 0.5;
                let radius = (s.aabb_max - s.aabb_min).norm() * 0.5;
                // A reference that cannot certify this threshold (a body within it of an
                // obstacle) needs no axis distances.
                let axis_distances = match &self.motion[b] {
                    Some(m) if lower[b] >= threshold + MARGIN => m.axis_distances(data, &center, radius),
                    _ => [f64::INFINITY; MAX_CHAIN],
                };
                *r = Some(Reference { q: *q, lower: lower[b], axis_distances });
            }
        }
    }
}

impl CollisionChecker {
    /// Is each crane body of `bodies` farther than `margin` from every obstacle at every
    /// configuration `q'` with `|q'_j − q_j| ≤ half_width[j]`? `data` holds the kinematics
    /// of `q` for those bodies. Each body's motion from `q` to any such `q'` is at most
    /// [`BodyMotion`]'s bound for the box's corner (the bound grows with every `|Δq_j|`),
    /// and a pair is clear where its bounding-box gap, else its exact distance (less the
    /// rounding allowance), exceeds that bound plus `margin`. `false` for a body without a
    /// bound. Leaves those bodies' states at `q` (a later `*_at_update` query needs a full
    /// update first).
    pub fn bodies_clear_around(
        &mut self,
        model: &Model,
        data: &Data,
        q: &JointVector,
        half_width: &JointVector,
        bodies: &[usize],
        margin: f64,
    ) -> bool {
        let corner = q + half_width.abs();
        for &b in bodies {
            self.update_body(model, data, q, b);
            let Some(motion) = &self.motion[b] else { return false };
            let s = &self.states[b];
            let center = (s.aabb_min + s.aabb_max) * 0.5;
            let radius = (s.aabb_max - s.aabb_min).norm() * 0.5;
            let reach = motion.distance_from(&motion.axis_distances(data, &center, radius), q, &corner);
            let need = reach + margin + MARGIN;
            if !need.is_finite() {
                return false;
            }
            for i in 0..self.pairs.len() {
                let (pb, o) = self.pairs[i];
                if pb != b || self.aabb_gap_squared_at_update(b, o) > need * need * (1.0 + 1e-12) {
                    continue;
                }
                let d = self.pair_at_update(b, o).distance;
                if d - MARGIN * (1.0 + d.abs()) <= need {
                    return false;
                }
            }
        }
        true
    }
}

/// [`forward_kinematics`](crate::kinematics::forward_kinematics) of the model bodies up to
/// index `last` (a body's parents come before it), the same placements.
pub(super) fn kinematics_prefix(model: &Model, data: &mut Data, q: &JointVector, last: Option<usize>) {
    let Some(last) = last else { return };
    for (i, body) in model.bodies.iter().enumerate().take(last + 1) {
        let local = local_placement(body, joint_value(body, q));
        data.parent_m_body[i] = local;
        data.world_m_body[i] = match body.parent {
            Some(p) => data.world_m_body[p].compose(&local),
            None => local,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::CollisionChecker;
    use crate::model::{ActuatedVector, Data, Model};
    use crate::scene::Scenario;
    use crate::trajectory::HangingOffset;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Configurations along straight actuated paths between random configurations (start
    /// and goal regions included), grapple hanging: they cross obstacles, graze them and
    /// pass far from them.
    fn paths(
        model: &Model,
        scenario: &Scenario,
        seed: u64,
        n_paths: usize,
        steps: usize,
    ) -> Vec<JointVector> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let hanging = HangingOffset::new(model);
        let start = scenario.start_qa_or_default(model);
        let mut out = Vec::new();
        for p in 0..n_paths {
            let a = if p % 3 == 0 { start } else { model.limits.sample_actuated(&mut rng) };
            let b: ActuatedVector = model.limits.sample_actuated(&mut rng);
            for k in 0..steps {
                let s = k as f64 / (steps - 1) as f64;
                out.push(hanging.configuration(&(a + (b - a) * s)));
            }
        }
        out
    }

    /// `bodies_clear_around` is a certificate for its whole box: where it holds, every
    /// configuration sampled in the box keeps more than the margin between those bodies and
    /// the scene (exact signed distances); it holds and fails on the paths.
    #[test]
    fn bodies_clear_around_covers_its_box() {
        let model = Model::default_crane();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let margin = 0.01;
        for name in ["none", "wall", "trees"] {
            let scenario = Scenario::builtin(name).unwrap();
            let mut checker = CollisionChecker::new(&model, &scenario.scene());
            let bodies: Vec<usize> = (0..checker.crane_bodies().len()).collect();
            let mut data = Data::new(&model);
            let (mut clear, mut not) = (0, 0);
            for q in paths(&model, &scenario, 13, 20, 30) {
                let half = JointVector::from_fn(|j, _| {
                    let w = if crate::model::NON_ACTUATED.contains(&j) { 0.3 } else { 0.03 };
                    rng.random_range(0.0..w)
                });
                crate::kinematics::forward_kinematics(&model, &mut data, &q);
                if !checker.bodies_clear_around(&model, &data, &q, &half, &bodies, margin) {
                    not += 1;
                    continue;
                }
                clear += 1;
                for _ in 0..20 {
                    let q1 = JointVector::from_fn(|j, _| q[j] + half[j] * rng.random_range(-1.0..=1.0));
                    let min = checker
                        .signed_distances(&model, &mut data, &q1)
                        .iter()
                        .map(|p| p.distance)
                        .fold(f64::INFINITY, f64::min);
                    assert!(min > margin, "{name}: {min} m at {q1:?}, certified around {q:?} ± {half:?}");
                }
            }
            assert!(clear > 50 && not > 20, "{name}: {clear} certified, {not} not");
        }
    }

    /// The memo's answers are the exact queries' answers, bit for bit, over paths through
    /// the three scenarios (contact, near contact and far), for the planner's clearance and
    /// a larger one; and it does answer a good share itself (else the test shows nothing).
    #[test]
    fn memo_answers_as_the_exact_queries() {
        let model = Model::default_crane();
        for name in ["none", "wall", "trees"] {
            let scenario = Scenario::builtin(name).unwrap();
            let mut checker = CollisionChecker::new(&model, &scenario.scene());
            let mut exact = checker.clone();
            let (mut data, mut data_exact) = (Data::new(&model), Data::new(&model));
            let qs = paths(&model, &scenario, 11, 60, 120);
            for threshold in [0.01, 0.3] {
                let mut memo = ClearanceMemo::new();
                let (mut hits, mut colliding) = (0, 0);
                for q in &qs {
                    let ours = checker.clearance_below_memo(&mut memo, &model, &mut data, q, threshold);
                    let theirs = exact.clearance_below(&model, &mut data_exact, q, threshold);
                    assert_eq!(ours.map(f64::to_bits), theirs.map(f64::to_bits), "{name} {q:?}");
                    hits += usize::from(theirs.is_some());
                    colliding += usize::from(theirs.is_some_and(|d| d <= 0.0));
                }
                assert!(
                    hits > 100 && colliding > 10,
                    "{name}: the paths reach the obstacles ({hits}, {colliding})"
                );
                assert!(
                    memo.certified > memo.exact / 2,
                    "{name}: {} certified, {} exact",
                    memo.certified,
                    memo.exact
                );
            }
            let mut memo = ClearanceMemo::new();
            for q in &qs {
                let ours = checker.collision_free_memo(&mut memo, &model, &mut data, q);
                assert_eq!(ours, exact.collision_free(&model, &mut data_exact, q), "{name} {q:?}");
            }
            assert!(
                memo.certified > memo.exact / 2,
                "{name}: {} certified, {} exact",
                memo.certified,
                memo.exact
            );
        }
    }

    /// The motion bound holds for the bodies' own points: corners of the boxes and axis end
    /// points of the cylinders (from the kinematics) move by at most `M_b` between random
    /// pairs of configurations, near and far apart, and the bound is not slack by orders
    /// of magnitude.
    #[test]
    fn motion_bound_covers_the_bodies_points() {
        let model = Model::default_crane();
        let scenario = Scenario::builtin("none").unwrap();
        let mut checker = CollisionChecker::new(&model, &scenario.scene());
        let mut data = Data::new(&model);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let hanging = HangingOffset::new(&model);
        let points = |c: &mut CollisionChecker,
                      data: &mut Data,
                      q: &JointVector|
         -> Vec<Vec<nalgebra::Vector3<f64>>> {
            c.update(&model, data, q);
            (0..c.crane_bodies().len())
                .map(|b| {
                    let s = &c.states[b];
                    match s.shape {
                        super::super::Convex::Cuboid(cub) => (0..8)
                            .map(|k| {
                                let e = cub.half_extents;
                                let v = nalgebra::Vector3::new(
                                    if k & 1 == 0 { e.x } else { -e.x },
                                    if k & 2 == 0 { e.y } else { -e.y },
                                    if k & 4 == 0 { e.z } else { -e.z },
                                );
                                (s.iso * nalgebra::Point3::from(v)).coords
                            })
                            .collect(),
                        _ => vec![s.seg_from, s.seg_to],
                    }
                })
                .collect()
        };
        let mut tightest: f64 = 0.0;
        for k in 0..2000 {
            let a: ActuatedVector = model.limits.sample_actuated(&mut rng);
            let b: ActuatedVector = if k % 2 == 0 {
                a + ActuatedVector::from_fn(|_, _| rng.random_range(-0.05..0.05))
            } else {
                model.limits.sample_actuated(&mut rng)
            };
            let (qa, qb) = (hanging.configuration(&a), hanging.configuration(&b));
            let pa = points(&mut checker, &mut data, &qa);
            let r0: Vec<[f64; MAX_CHAIN]> = (0..pa.len())
                .map(|b| {
                    let s = &checker.states[b];
                    let (c, r) = ((s.aabb_min + s.aabb_max) * 0.5, (s.aabb_max - s.aabb_min).norm() * 0.5);
                    checker.motion[b].as_ref().unwrap().axis_distances(&data, &c, r)
                })
                .collect();
            let pb = points(&mut checker, &mut data, &qb);
            for (body, (pa, pb)) in pa.iter().zip(&pb).enumerate() {
                let motion = checker.motion[body].as_ref().expect("the shipped crane is bounded");
                let (global, m) = (motion.distance(&qa, &qb), motion.distance_from(&r0[body], &qa, &qb));
                assert!(m <= global, "the reference's axis distances only tighten the bound");
                for (x, y) in pa.iter().zip(pb) {
                    let moved = (y - x).norm();
                    assert!(moved <= m * (1.0 + 1e-12), "body {body}: a point moved {moved} > bound {m}");
                    tightest = tightest.max(moved / m);
                }
            }
        }
        assert!(tightest > 0.2, "the bound is within 5x of the largest motion ({tightest})");
    }
}
