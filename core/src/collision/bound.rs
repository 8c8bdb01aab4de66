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
use crate::model::{JointKind, JointVector, Model, NQ};

/// Slack the certificate keeps beyond the threshold, m: the bounding boxes' and parry's
/// rounding (distances of a few metres to ~1e-12 m) stay far below it.
pub const MARGIN: f64 = 1e-6;

/// How far a prismatic coordinate may leave its position limits (either way) and still be
/// bounded, m: the reach of the joints above it grows with the extension.
const EXTENSION_SLACK: f64 = 0.5;

/// Motion bound of one crane body: `M_b(q, q') = Σ_j k[j] |q'_j − q_j|` while every
/// coordinate `j` stays within `|q_j| ≤ reach[j]` at both ends (infinite for revolute
/// coordinates). `None` when the body cannot be bounded (a growing cylinder whose growth is
/// not along its axis).
#[derive(Clone, Debug)]
pub(super) struct BodyMotion {
    k: [f64; NQ],
    reach: [f64; NQ],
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
        let mut k = [0.0; NQ];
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
                        {
                            return None;
                        }
                        k[q4] += to_per_q4.norm();
                    }
                    from.norm().max(to.norm() + to_per_q4.norm() * reach[q4]) + radius
                }
            };
        // Up the chain: each joint moves the body by at most its reach times the joint
        // speed; the reach grows by each link passed.
        let mut reach_here = extent;
        let mut cursor = frame.body;
        while let Some(i) = cursor {
            let b = &model.bodies[i];
            let m = b.multiplier.abs();
            match b.kind {
                JointKind::Revolute => k[b.coord] += m * reach_here,
                JointKind::Prismatic => k[b.coord] += m,
            }
            reach_here += b.joint_placement.trans.norm();
            if b.kind == JointKind::Prismatic {
                reach_here += m * reach[b.coord];
            }
            cursor = b.parent;
        }
        Some(BodyMotion { k, reach })
    }

    /// `M_b(q0, q1)`, or infinity where a coordinate leaves the bounded range.
    #[inline]
    fn distance(&self, q0: &JointVector, q1: &JointVector) -> f64 {
        let mut m = 0.0;
        for j in 0..NQ {
            if q0[j].abs() > self.reach[j] || q1[j].abs() > self.reach[j] {
                return f64::INFINITY;
            }
            m += self.k[j] * (q1[j] - q0[j]).abs();
        }
        m
    }
}

/// A reference configuration and a lower bound of each crane body's distance to the scene
/// there, for [`CollisionChecker::clearance_below_memo`] /
/// [`CollisionChecker::collision_free_memo`]; counts of the queries it answered
/// (`certified`) and of those it ran exactly (`exact`).
#[derive(Clone, Debug, Default)]
pub struct ClearanceMemo {
    q: JointVector,
    /// Per crane body: lower bound of its distance to every obstacle at `q`, m; empty
    /// while there is no reference.
    lower: Vec<f64>,
    pub certified: usize,
    pub exact: usize,
}

impl ClearanceMemo {
    pub fn new() -> Self {
        Self::default()
    }

    /// Forget the reference (the counts stay).
    pub fn clear(&mut self) {
        self.lower.clear();
    }

    /// Does the reference show every body at `q` farther than `threshold + MARGIN` from the
    /// scene?
    #[inline]
    fn certifies(&self, motion: &[Option<BodyMotion>], q: &JointVector, threshold: f64) -> bool {
        if self.lower.len() != motion.len() {
            return false;
        }
        motion.iter().zip(&self.lower).all(|(m, &lower)| {
            // A body that cannot be bounded never certifies (unless it is not in the scene's
            // reach at all: a lower bound of +inf).
            let moved = m.as_ref().map_or(f64::INFINITY, |m| m.distance(&self.q, q));
            lower == f64::INFINITY || lower - moved >= threshold + MARGIN
        })
    }
}

impl CollisionChecker {
    /// [`Self::clearance_below`] of `q`, answered from `memo` where its reference
    /// configuration certifies that every pair is at least `threshold` apart, else by the
    /// exact query (whose configuration becomes the reference). The same value as
    /// [`Self::clearance_below`], bit for bit. `data` holds the kinematics of `q` only
    /// after an exact query.
    pub fn clearance_below_memo(
        &mut self,
        memo: &mut ClearanceMemo,
        model: &Model,
        data: &mut crate::model::Data,
        q: &JointVector,
        threshold: f64,
    ) -> Option<f64> {
        if self.certified(memo, q, threshold) {
            return None;
        }
        self.update_bounds(model, data, q);
        let mut min: Option<f64> = None;
        memo.lower.clear();
        memo.lower.resize(self.bodies.len(), f64::INFINITY);
        for i in 0..self.pairs.len() {
            let (b, o) = self.pairs[i];
            let gap = self.aabb_gap_at_update(b, o);
            let mut lower = gap;
            if gap < threshold {
                let d = self.pair_at_update(b, o).distance;
                // parry's distances come from points on the shapes (never below the true
                // distance); the allowance covers the bounding boxes' rounding.
                lower = lower.max(d - MARGIN * (1.0 + d.abs()));
                if d < threshold && min.is_none_or(|m| d < m) {
                    min = Some(d);
                }
            }
            memo.lower[b] = memo.lower[b].min(lower);
        }
        memo.q = *q;
        memo.exact += 1;
        min
    }

    /// [`Self::collision_free`] of `q`, answered from `memo` where its reference
    /// configuration certifies a positive distance of every pair, else by the exact query
    /// (its configuration becoming the reference, with bounding-box gaps as the bounds).
    /// The same answer as [`Self::collision_free`].
    pub fn collision_free_memo(
        &mut self,
        memo: &mut ClearanceMemo,
        model: &Model,
        data: &mut crate::model::Data,
        q: &JointVector,
    ) -> bool {
        if self.certified(memo, q, 0.0) {
            return true;
        }
        self.update_bounds(model, data, q);
        memo.lower.clear();
        memo.lower.resize(self.bodies.len(), f64::INFINITY);
        for i in 0..self.pairs.len() {
            let (b, o) = self.pairs[i];
            memo.lower[b] = memo.lower[b].min(self.aabb_gap_at_update(b, o));
        }
        memo.q = *q;
        memo.exact += 1;
        self.collision_free_lazy()
    }

    fn certified(&self, memo: &mut ClearanceMemo, q: &JointVector, threshold: f64) -> bool {
        let ok = memo.certifies(&self.motion, q, threshold);
        memo.certified += usize::from(ok);
        ok
    }
}
