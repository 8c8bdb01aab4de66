//! A batched far-pair filter for many configurations: [`LaneFilter`] runs the kinematics
//! of [`LANES`] configurations at once (SIMD lanes, a polynomial sine) down to the crane
//! bodies' bounding boxes and marks, per configuration, the crane bodies that have a pair
//! closer than a threshold plus [`MARGIN`] by their bounding boxes' gap. The unmarked
//! bodies are certified far: their exact bounding-box gaps are at least the threshold, so
//! the exact query ([`CollisionChecker::clearance_below`]) skips every pair of theirs, and
//! [`CollisionChecker::clearance_below_bodies`] of the marked bodies alone returns the same
//! value, bit for bit.
//!
//! Why the filter's own rounding does not matter: its placements are the kinematics'
//! formulas (the same constants; products in another order, joint placements that are
//! signed permutations up to 1e-15 applied as such) with a sine and cosine within 1e-15 of
//! libm's ([`sin_cos_lanes`], a test holds them to it), so its boxes differ from the exact
//! ones by ~1e-14 m for a crane of ~15 m (a test holds them within 1e-12 m) — six orders
//! of magnitude below [`MARGIN`] (1e-6 m). A configuration the filter cannot bound (a
//! coordinate beyond ±[`MAX_ANGLE`], a non-finite value) has every body marked.

// Index loops over the lanes are what vectorises here (iterator adaptors stayed out of
// line in the dispatched kernel), and `!(a > b)` is meant: a NaN counts as near.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

use super::bound::MARGIN;
use super::{CollisionChecker, LocalShape};
use crate::model::{Data, JointKind, JointVector, Model, NQ};

/// Configurations per SIMD batch.
pub const LANES: usize = 4;

/// Largest |joint value| the filter's sine reduces accurately, rad (or m); beyond it the
/// configuration's bodies are all marked.
pub const MAX_ANGLE: f64 = 1e5;

/// Most crane bodies the filter tracks (a bit each); a checker with more gets a disabled
/// filter (every body marked).
const MAX_BODIES: usize = 64;

/// Obstacle boxes closer than this (m) to a cluster's box join the cluster.
const CLUSTER_GAP: f64 = 0.5;

/// One value per lane.
pub(crate) type L = [f64; LANES];

/// A rigid transform in lanes: rotation column-major (`r[3 * col + row]`), translation.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Pose {
    r: [L; 9],
    t: [L; 3],
}

impl Pose {
    const ZERO: Pose = Pose { r: [[0.0; LANES]; 9], t: [[0.0; LANES]; 3] };
}

/// A constant rotation (column-major) as the filter applies it.
#[derive(Clone, Copy, Debug)]
enum ConstRot {
    /// Column `j` of the product is `sign[j]` times column `from[j]` of the pose (the
    /// matrix is a signed permutation up to 1e-15).
    Permutation {
        from: [usize; 3],
        sign: [f64; 3],
    },
    General([f64; 9]),
}

impl ConstRot {
    fn new(rot: &[f64; 9]) -> Self {
        let mut from = [0; 3];
        let mut sign = [0.0; 3];
        for col in 0..3 {
            let c = &rot[3 * col..3 * col + 3];
            let Some(k) = (0..3).find(|&k| (c[k].abs() - 1.0).abs() < 1e-15) else {
                return ConstRot::General(*rot);
            };
            if (0..3).any(|i| i != k && c[i].abs() > 1e-15) {
                return ConstRot::General(*rot);
            }
            from[col] = k;
            sign[col] = c[k].signum();
        }
        ConstRot::Permutation { from, sign }
    }
}

/// A constant translation: its non-zero components.
#[derive(Clone, Debug)]
struct ConstTrans(Vec<(usize, f64)>);

impl ConstTrans {
    fn new(t: &[f64; 3]) -> Self {
        ConstTrans((0..3).filter(|&k| t[k] != 0.0).map(|k| (k, t[k])).collect())
    }
}

/// One model body of the chain, as the filter needs it.
#[derive(Clone, Debug)]
struct ChainBody {
    parent: Option<usize>,
    coord: usize,
    multiplier: f64,
    revolute: bool,
    /// Joint placement in the parent.
    rot: ConstRot,
    trans: ConstTrans,
    /// The same as plain arrays (a body without a parent).
    rot_full: [f64; 9],
    trans_full: [f64; 3],
}

/// Obstacle boxes near each other and their union box: a configuration far from the union
/// is far from each.
#[derive(Clone, Debug)]
struct Cluster {
    lo: [f64; 3],
    hi: [f64; 3],
    members: Vec<([f64; 3], [f64; 3])>,
}

/// One crane body: its model body, its shape in that body's frame (frame placement folded
/// in) and the bounding boxes of the obstacles it is paired with, clustered.
#[derive(Clone, Debug)]
struct FilterBody {
    body: Option<usize>,
    shape: FilterShape,
    clusters: Vec<Cluster>,
}

#[derive(Clone, Debug)]
enum FilterShape {
    /// Centre and the frame rotation (column-major) in the body frame; half extents.
    Box { center: [f64; 3], rot: [f64; 9], half: [f64; 3] },
    /// Axis start and end (at q4 = 0) in the body frame and the end's motion per metre of
    /// q4 there; the shape-frame start, end and growth (for the length); radius.
    Cylinder { from: [f64; 3], to: [f64; 3], growth: [f64; 3], local: [[f64; 3]; 3], radius: f64 },
}

/// The batched far-pair filter of one checker (see the module docs). Read-only; one per
/// search, shared by its workers.
#[derive(Clone, Debug)]
pub struct LaneFilter {
    chain: Vec<ChainBody>,
    bodies: Vec<FilterBody>,
    /// Model bodies whose poses the crane bodies need (a prefix of the chain).
    needed: usize,
    /// `false` when the model or checker is outside what the filter handles (a joint axis
    /// other than z, too many bodies): every body is marked.
    enabled: bool,
}

impl CollisionChecker {
    /// The [`LaneFilter`] of this checker's bodies and obstacles.
    pub fn lane_filter(&self, model: &Model) -> LaneFilter {
        let along_z = |b: &crate::model::Body| b.axis.x == 0.0 && b.axis.y == 0.0 && b.axis.z == 1.0;
        let chain: Vec<ChainBody> = model
            .bodies
            .iter()
            .map(|b| {
                let rot_full: [f64; 9] = std::array::from_fn(|i| b.joint_placement.rot[i]);
                let trans_full: [f64; 3] = std::array::from_fn(|i| b.joint_placement.trans[i]);
                ChainBody {
                    parent: b.parent,
                    coord: b.coord,
                    multiplier: b.multiplier,
                    revolute: b.kind == JointKind::Revolute,
                    rot: ConstRot::new(&rot_full),
                    trans: ConstTrans::new(&trans_full),
                    rot_full,
                    trans_full,
                }
            })
            .collect();
        let enabled = self.bodies.len() <= MAX_BODIES
            && model.bodies.iter().all(along_z)
            && model.bodies.iter().enumerate().all(|(i, b)| b.parent.is_none_or(|p| p < i));
        let bodies: Vec<FilterBody> = self
            .bodies
            .iter()
            .enumerate()
            .map(|(b, body)| {
                let f = &model.frames[body.frame].placement;
                let in_body = |p: &nalgebra::Vector3<f64>| -> [f64; 3] {
                    let v = f.rot * p + f.trans;
                    [v.x, v.y, v.z]
                };
                let shape = match body.local {
                    LocalShape::Box { center, half_extents } => FilterShape::Box {
                        center: in_body(&center),
                        rot: std::array::from_fn(|i| f.rot[i]),
                        half: [half_extents.x, half_extents.y, half_extents.z],
                    },
                    LocalShape::Cylinder { from, to, to_per_q4, radius } => {
                        let g = f.rot * to_per_q4;
                        FilterShape::Cylinder {
                            from: in_body(&from),
                            to: in_body(&to),
                            growth: [g.x, g.y, g.z],
                            local: [from, to, to_per_q4].map(|v| [v.x, v.y, v.z]),
                            radius,
                        }
                    }
                };
                let boxes = self.pairs.iter().filter(|&&(pb, _)| pb == b).map(|&(_, o)| {
                    let g = &self.obstacle_geom[o];
                    ([g.aabb_min.x, g.aabb_min.y, g.aabb_min.z], [g.aabb_max.x, g.aabb_max.y, g.aabb_max.z])
                });
                FilterBody { body: body.body, shape, clusters: clusters(boxes) }
            })
            .collect();
        let needed = bodies.iter().filter_map(|b| b.body).max().map_or(0, |b| b + 1);
        LaneFilter { chain, bodies, needed, enabled }
    }

    /// [`Self::clearance_below`] of `q` over the pairs of the crane bodies in `bodies` (a
    /// bit per body) only. Where every pair of the other bodies has a bounding-box gap of
    /// at least `threshold` (as [`LaneFilter::near_bodies`] certifies), this is
    /// [`Self::clearance_below`] itself, bit for bit: that query skips those pairs. The
    /// kinematics run only down to the last model body the marked bodies need; `data` is
    /// left with partial kinematics.
    pub fn clearance_below_bodies(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &JointVector,
        threshold: f64,
        bodies: u64,
    ) -> Option<f64> {
        if bodies == 0 {
            return None;
        }
        if self.bodies.len() > MAX_BODIES {
            return self.clearance_below(model, data, q, threshold);
        }
        let marked = |b: usize| bodies & (1 << b) != 0;
        let last = (0..self.bodies.len()).filter(|&b| marked(b)).filter_map(|b| self.bodies[b].body).max();
        super::bound::kinematics_prefix(model, data, q, last);
        for b in 0..self.bodies.len() {
            if marked(b) {
                self.update_body(model, data, q, b);
            }
        }
        let mut min: Option<f64> = None;
        for i in 0..self.pairs.len() {
            let (b, o) = self.pairs[i];
            if !marked(b) || self.aabb_gap_at_update(b, o) >= threshold || self.pair_far(b, o, threshold) {
                continue;
            }
            let d = self.pair_at_update(b, o).distance;
            if d < threshold && min.is_none_or(|m| d < m) {
                min = Some(d);
            }
        }
        min
    }
}

impl CollisionChecker {
    /// Is the pair of crane body `b` and obstacle `o` certified farther apart than
    /// `threshold + MARGIN` by a cheap lower bound? Two cylinders: their axes' distance less
    /// both radii (each cylinder lies in the capsule of its axis), else a separating plane;
    /// a cylinder and a box: a separating plane. A plane normal to `n` separates by
    /// `min_X n·x − max_Y n·y` (support values, exact for these shapes up to rounding),
    /// with `n` from the closest points of the axis and the box (or the other axis). Then
    /// the exact query's answer for the pair — accurate far below [`MARGIN`] — is at least
    /// `threshold`: [`Self::clearance_below_bodies`] skips it with the same result.
    #[inline]
    fn pair_far(&self, b: usize, o: usize, threshold: f64) -> bool {
        use super::convex::{Convex, box_slab, closest_on_segment, cylinder_slab, point_into_box};
        use nalgebra::{Point3, Vector3};
        let (s, g) = (&self.states[b], &self.obstacle_geom[o]);
        let reach = threshold + MARGIN;
        let separates = |n: Vector3<f64>,
                         crane: &dyn Fn(&Vector3<f64>) -> (f64, f64),
                         obstacle: &dyn Fn(&Vector3<f64>) -> (f64, f64)| {
            separated(n, reach, crane, obstacle)
        };
        let (a1, b1) = (Point3::from(s.seg_from), Point3::from(s.seg_to));
        match (&s.shape, &g.shape, &g.axis) {
            (Convex::Cylinder(c), Convex::Cylinder(_), Some((a2, b2, r2))) => {
                let (gap, dir) = super::convex::segment_gap(&a1, &b1, a2, b2);
                if gap - c.radius - r2 >= reach {
                    return true;
                }
                // The capsules come closer than the cylinders where a closest point lies on
                // a cap: try the planes normal to the axes' closest-point direction and to
                // the obstacle's axis.
                if gap <= c.radius.max(*r2) {
                    return false;
                }
                let axis2 = b2 - a2;
                let towards = (a1.coords + b1.coords) * 0.5 - (a2.coords + b2.coords) * 0.5;
                let n2 = if axis2.dot(&towards) >= 0.0 { axis2 } else { -axis2 };
                let crane = |n: &Vector3<f64>| cylinder_slab(&a1, &b1, c.radius, n);
                let obstacle = |n: &Vector3<f64>| cylinder_slab(a2, b2, *r2, n);
                separates(dir, &crane, &obstacle) || separates(n2, &crane, &obstacle)
            }
            (Convex::Cylinder(c), Convex::Cuboid(bx), _) => {
                let (centre, rot, half) = (g.iso.translation.vector, &g.rot, &bx.half_extents);
                let p = closest_on_segment(&a1, &b1, &centre);
                let q = point_into_box(&p, &centre, rot, half);
                let p = closest_on_segment(&a1, &b1, &q);
                let crane = |n: &Vector3<f64>| cylinder_slab(&a1, &b1, c.radius, n);
                let obstacle = |n: &Vector3<f64>| box_slab(&centre, rot, half, n);
                separates(p - q, &crane, &obstacle)
            }
            (Convex::Cuboid(bx), Convex::Cylinder(_), Some((a2, b2, r2))) => {
                let (centre, rot, half) = (s.iso.translation.vector, &s.frame_rot, &bx.half_extents);
                let p = closest_on_segment(a2, b2, &centre);
                let q = point_into_box(&p, &centre, rot, half);
                let p = closest_on_segment(a2, b2, &q);
                let crane = |n: &Vector3<f64>| box_slab(&centre, rot, half, n);
                let obstacle = |n: &Vector3<f64>| cylinder_slab(a2, b2, *r2, n);
                separates(q - p, &crane, &obstacle)
            }
            _ => false,
        }
    }
}

/// Does the plane normal to `n` (from the obstacle towards the crane body) separate the
/// crane body's slab `crane(n)` from the obstacle's `obstacle(n)` by at least `reach`?
#[inline(always)]
fn separated(
    n: nalgebra::Vector3<f64>,
    reach: f64,
    crane: &dyn Fn(&nalgebra::Vector3<f64>) -> (f64, f64),
    obstacle: &dyn Fn(&nalgebra::Vector3<f64>) -> (f64, f64),
) -> bool {
    n.try_normalize(1e-12).is_some_and(|n| crane(&n).0 - obstacle(&n).1 >= reach)
}

/// Obstacle boxes grouped greedily: a box joins the first cluster whose union box is
/// within [`CLUSTER_GAP`] of it; unbounded boxes (a half-space) stay alone.
fn clusters(boxes: impl Iterator<Item = ([f64; 3], [f64; 3])>) -> Vec<Cluster> {
    let mut out: Vec<Cluster> = Vec::new();
    for (lo, hi) in boxes {
        let finite = lo.iter().chain(&hi).all(|v| v.is_finite());
        let near =
            |c: &Cluster| (0..3).all(|k| lo[k] <= c.hi[k] + CLUSTER_GAP && c.lo[k] <= hi[k] + CLUSTER_GAP);
        match out.iter_mut().find(|c| finite && c.lo.iter().chain(&c.hi).all(|v| v.is_finite()) && near(c)) {
            Some(c) => {
                for k in 0..3 {
                    c.lo[k] = c.lo[k].min(lo[k]);
                    c.hi[k] = c.hi[k].max(hi[k]);
                }
                c.members.push((lo, hi));
            }
            None => out.push(Cluster { lo, hi, members: vec![(lo, hi)] }),
        }
    }
    out
}

impl LaneFilter {
    /// The crane bodies the filter tracks.
    pub fn n_bodies(&self) -> usize {
        self.bodies.len()
    }

    /// The mark of a configuration with every body marked.
    #[inline]
    pub fn all(&self) -> u64 {
        if self.bodies.len() >= 64 { u64::MAX } else { (1u64 << self.bodies.len()) - 1 }
    }

    /// Does the filter run? (Otherwise it marks every body.)
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Scratch poses for [`Self::block`].
    pub(crate) fn scratch(&self) -> Vec<Pose> {
        vec![Pose::ZERO; self.needed]
    }

    /// For each configuration of `qs`, the crane bodies (a bit each) that may have a pair
    /// closer than `threshold + MARGIN`, into `marks` (same length): the others are
    /// certified to have every pair's bounding-box gap at least `threshold`.
    pub fn near_bodies(&self, qs: &[JointVector], threshold: f64, marks: &mut [u64]) {
        assert_eq!(qs.len(), marks.len(), "one mark per configuration");
        if !self.enabled {
            marks.fill(self.all());
            return;
        }
        struct Op<'a> {
            filter: &'a LaneFilter,
            qs: &'a [JointVector],
            threshold: f64,
            marks: &'a mut [u64],
        }
        impl pulp::WithSimd for Op<'_> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: pulp::Simd>(self, _: S) {
                let Op { filter, qs, threshold, marks } = self;
                let mut world = filter.scratch();
                for (qs, marks) in qs.chunks(LANES).zip(marks.chunks_mut(LANES)) {
                    let mut q = [[0.0; LANES]; NQ];
                    for m in 0..LANES {
                        // A short last block repeats its last configuration.
                        let c = &qs[m.min(qs.len() - 1)];
                        for (j, q) in q.iter_mut().enumerate() {
                            q[m] = c[j];
                        }
                    }
                    let out = filter.block(&q, threshold, &mut world);
                    marks.copy_from_slice(&out[..marks.len()]);
                }
            }
        }
        pulp::Arch::new().dispatch(Op { filter: self, qs, threshold, marks });
    }

    /// [`Self::near_bodies`] of one block of [`LANES`] configurations (joint-major), with
    /// scratch poses from [`Self::scratch`]. For callers inside a SIMD dispatch of their own;
    /// requires [`Self::enabled`]. (Plain loops throughout: `array::from_fn` and iterator
    /// adaptors were not inlined into the dispatched function.)
    #[inline(always)]
    pub(crate) fn block(&self, q: &[L; NQ], threshold: f64, world: &mut [Pose]) -> [u64; LANES] {
        // 1 for a lane the filter cannot bound (a coordinate beyond MAX_ANGLE or NaN).
        let mut invalid = [0u64; LANES];
        for q in q {
            for m in 0..LANES {
                invalid[m] |= u64::from(!(q[m].abs() <= MAX_ANGLE));
            }
        }
        self.chain_poses(q, world);
        let reach = threshold + MARGIN;
        let far2 = reach * reach;
        let mut marks = [0u64; LANES];
        let mut lo = [[0.0; LANES]; 3];
        let mut hi = [[0.0; LANES]; 3];
        for (bi, body) in self.bodies.iter().enumerate() {
            match body.body {
                Some(i) => body_box(&world[i], &body.shape, &q[super::Q4], &mut lo, &mut hi),
                None => body_box(&IDENTITY, &body.shape, &q[super::Q4], &mut lo, &mut hi),
            }
            // 1 for a lane with a near pair (or a NaN gap), else 0.
            let mut near = [0u64; LANES];
            'clusters: for cluster in &body.clusters {
                if cluster.members.len() > 1 {
                    let g2 = gap2(&lo, &hi, &cluster.lo, &cluster.hi);
                    let mut any = 0u64;
                    for m in 0..LANES {
                        any |= u64::from(!(g2[m] > far2));
                    }
                    if any == 0 {
                        continue;
                    }
                }
                for (omin, omax) in &cluster.members {
                    let g2 = gap2(&lo, &hi, omin, omax);
                    for m in 0..LANES {
                        near[m] |= u64::from(!(g2[m] > far2));
                    }
                    // Every lane near: no other obstacle can change the body's marks.
                    let mut every = 1u64;
                    for n in near {
                        every &= n;
                    }
                    if every != 0 {
                        break 'clusters;
                    }
                }
            }
            for m in 0..LANES {
                marks[m] |= (near[m] | invalid[m]) << bi;
            }
        }
        marks
    }

    /// World poses of the first `world.len()` model bodies (a body's parent comes before
    /// it): the joint placement composed onto the parent's pose, then the joint's rotation
    /// or translation along z (`local_placement`'s fast path).
    #[inline(always)]
    fn chain_poses(&self, q: &[L; NQ], world: &mut [Pose]) {
        for i in 0..world.len() {
            let b = &self.chain[i];
            let mut x = [0.0; LANES];
            for m in 0..LANES {
                x[m] = q[b.coord][m] * b.multiplier;
            }
            let (done, rest) = world.split_at_mut(i);
            let pose = &mut rest[0];
            match b.parent {
                Some(p) => compose_const(&done[p], &b.rot, &b.trans, pose),
                None => {
                    for k in 0..9 {
                        pose.r[k] = [b.rot_full[k]; LANES];
                    }
                    for k in 0..3 {
                        pose.t[k] = [b.trans_full[k]; LANES];
                    }
                }
            }
            if b.revolute {
                let (s, c) = sin_cos_lanes(&x);
                for row in 0..3 {
                    for m in 0..LANES {
                        let (c0, c1) = (pose.r[row][m], pose.r[3 + row][m]);
                        pose.r[row][m] = c0 * c[m] + c1 * s[m];
                        pose.r[3 + row][m] = c1 * c[m] - c0 * s[m];
                    }
                }
            } else {
                for row in 0..3 {
                    for m in 0..LANES {
                        pose.t[row][m] += pose.r[6 + row][m] * x[m];
                    }
                }
            }
        }
    }
}

/// The identity pose (crane bodies fixed to the world).
const IDENTITY: Pose = Pose {
    r: [
        [1.0; LANES],
        [0.0; LANES],
        [0.0; LANES],
        [0.0; LANES],
        [1.0; LANES],
        [0.0; LANES],
        [0.0; LANES],
        [0.0; LANES],
        [1.0; LANES],
    ],
    t: [[0.0; LANES]; 3],
};

/// The larger of `a` and `b` (one `maxpd`; the filter's values are finite or ±∞, never
/// NaN, where it is used).
#[inline(always)]
fn fmax(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// The smaller of `a` and `b` (see [`fmax`]).
#[inline(always)]
fn fmin(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// Squared gap between lane boxes `lo..hi` and a constant box.
#[inline(always)]
fn gap2(lo: &[L; 3], hi: &[L; 3], omin: &[f64; 3], omax: &[f64; 3]) -> L {
    let mut g2 = [0.0; LANES];
    for k in 0..3 {
        for m in 0..LANES {
            let g = fmax(fmax(omin[k] - hi[k][m], lo[k][m] - omax[k]), 0.0);
            g2[m] += g * g;
        }
    }
    g2
}

/// `out = w ∘ (rot, trans)` for a constant transform.
#[inline(always)]
fn compose_const(w: &Pose, rot: &ConstRot, trans: &ConstTrans, out: &mut Pose) {
    match rot {
        ConstRot::Permutation { from, sign } => {
            for col in 0..3 {
                let sg = sign[col];
                for row in 0..3 {
                    let src: L = w.r[3 * from[col] + row];
                    let mut v = [0.0; LANES];
                    for m in 0..LANES {
                        v[m] = src[m] * sg;
                    }
                    out.r[3 * col + row] = v;
                }
            }
        }
        ConstRot::General(rot) => {
            for col in 0..3 {
                for row in 0..3 {
                    for m in 0..LANES {
                        out.r[3 * col + row][m] = w.r[row][m] * rot[3 * col]
                            + w.r[3 + row][m] * rot[3 * col + 1]
                            + w.r[6 + row][m] * rot[3 * col + 2];
                    }
                }
            }
        }
    }
    out.t = w.t;
    for &(k, v) in &trans.0 {
        for row in 0..3 {
            for m in 0..LANES {
                out.t[row][m] += w.r[3 * k + row][m] * v;
            }
        }
    }
}

/// `out = w.r · p (+ w.t)` for a constant point `p`.
#[inline(always)]
fn apply(w: &Pose, p: &[f64; 3], translate: bool, out: &mut [L; 3]) {
    for row in 0..3 {
        for m in 0..LANES {
            let v = w.r[row][m] * p[0] + w.r[3 + row][m] * p[1] + w.r[6 + row][m] * p[2];
            out[row][m] = if translate { v + w.t[row][m] } else { v };
        }
    }
}

/// World bounding box (`lo`, `hi` per axis) of a crane body with body pose `w` (the
/// formulas of `CollisionChecker::update_body`).
#[inline(always)]
fn body_box(w: &Pose, shape: &FilterShape, q4: &L, lo: &mut [L; 3], hi: &mut [L; 3]) {
    match shape {
        FilterShape::Box { center, rot, half } => {
            let mut c = [[0.0; LANES]; 3];
            apply(w, center, true, &mut c);
            for row in 0..3 {
                for m in 0..LANES {
                    let mut e = 0.0;
                    for col in 0..3 {
                        let r = w.r[row][m] * rot[3 * col]
                            + w.r[3 + row][m] * rot[3 * col + 1]
                            + w.r[6 + row][m] * rot[3 * col + 2];
                        e += r.abs() * half[col];
                    }
                    lo[row][m] = c[row][m] - e;
                    hi[row][m] = c[row][m] + e;
                }
            }
        }
        FilterShape::Cylinder { from, to, growth, local, radius } => {
            let mut a = [[0.0; LANES]; 3];
            let mut b = [[0.0; LANES]; 3];
            let mut g = [[0.0; LANES]; 3];
            apply(w, from, true, &mut a);
            apply(w, to, true, &mut b);
            apply(w, growth, false, &mut g);
            let [lf, lt, lg] = local;
            let mut len2 = [0.0; LANES];
            for k in 0..3 {
                for m in 0..LANES {
                    b[k][m] += g[k][m] * q4[m];
                    let d = lt[k] + lg[k] * q4[m] - lf[k];
                    len2[m] += d * d;
                }
            }
            let mut inv_len = [0.0; LANES];
            for m in 0..LANES {
                inv_len[m] = 1.0 / fmax(len2[m].sqrt(), 1e-9);
            }
            for k in 0..3 {
                for m in 0..LANES {
                    let axis = (b[k][m] - a[k][m]) * inv_len[m];
                    let e = radius * fmax(1.0 - axis * axis, 0.0).sqrt();
                    lo[k][m] = fmin(a[k][m], b[k][m]) - e;
                    hi[k][m] = fmax(a[k][m], b[k][m]) + e;
                }
            }
        }
    }
}

/// Sine and cosine of each lane, within ~2e-16 of the true values for |x| ≤ [`MAX_ANGLE`]
/// (fdlibm's kernels on |r| ≤ π/4 after a two-constant Cody–Waite reduction), branch-free
/// so that it vectorises. Not libm's bits.
#[inline(always)]
#[allow(clippy::excessive_precision)] // fdlibm's coefficients as published
pub(crate) fn sin_cos_lanes(x: &L) -> (L, L) {
    const SHIFTER: f64 = 6755399441055744.0; // 1.5 · 2^52
    const PIO2_1: f64 = 1.570_796_326_734_125_6; // first 33 bits of π/2
    const PIO2_1T: f64 = 6.077_100_506_506_192e-11; // π/2 − PIO2_1
    const S1: f64 = -1.666_666_666_666_663_2e-1;
    const S2: f64 = 8.333_333_333_322_49e-3;
    const S3: f64 = -1.984_126_982_985_795e-4;
    const S4: f64 = 2.755_731_370_707_006_8e-6;
    const S5: f64 = -2.505_076_025_340_686_3e-8;
    const S6: f64 = 1.589_690_995_211_55e-10;
    const C1: f64 = 4.166_666_666_666_660_2e-2;
    const C2: f64 = -1.388_888_888_887_411e-3;
    const C3: f64 = 2.480_158_728_947_673e-5;
    const C4: f64 = -2.755_731_435_139_066_3e-7;
    const C5: f64 = 2.087_572_321_298_175e-9;
    const C6: f64 = -1.135_964_755_778_819_5e-11;
    let mut s = [0.0; LANES];
    let mut c = [0.0; LANES];
    for m in 0..LANES {
        let t = x[m] * std::f64::consts::FRAC_2_PI + SHIFTER;
        let quadrant = t.to_bits();
        let n = t - SHIFTER;
        let r = (x[m] - n * PIO2_1) - n * PIO2_1T;
        let z = r * r;
        let ks = r + z * r * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
        let cr = z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
        let hz = 0.5 * z;
        let w = 1.0 - hz;
        let kc = w + (((1.0 - w) - hz) + cr);
        let swap = quadrant & 1 != 0;
        let (s0, c0) = if swap { (kc, ks) } else { (ks, kc) };
        s[m] = f64::from_bits(s0.to_bits() ^ ((quadrant & 2) << 62));
        c[m] = f64::from_bits(c0.to_bits() ^ (((quadrant + 1) & 2) << 62));
    }
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ActuatedVector;
    use crate::scene::Scenario;
    use crate::trajectory::HangingOffset;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The lanes' sine and cosine stay within 1e-15 of libm's over the filter's range
    /// (dense near zero, where the joints live, and out to ±MAX_ANGLE).
    #[test]
    fn lane_sine_is_close_to_libm() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut worst: f64 = 0.0;
        for k in 0..400_000 {
            let scale = [4.0, 20.0, 1e3, MAX_ANGLE][k % 4];
            let x: L = std::array::from_fn(|_| rng.random_range(-scale..scale));
            let (s, c) = sin_cos_lanes(&x);
            for m in 0..LANES {
                worst = worst.max((s[m] - x[m].sin()).abs()).max((c[m] - x[m].cos()).abs());
            }
        }
        for x in [
            0.0,
            -0.0,
            1e-300,
            std::f64::consts::FRAC_PI_4,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::PI,
        ] {
            let (s, c) = sin_cos_lanes(&[x; LANES]);
            worst = worst.max((s[0] - x.sin()).abs()).max((c[0] - x.cos()).abs());
        }
        assert!(worst < 1e-15, "largest difference from libm {worst:e}");
    }

    /// Configurations along straight actuated paths between random configurations (from
    /// the scenario's start every third path), grapple hanging.
    fn paths(model: &Model, scenario: &Scenario, n_paths: usize, steps: usize) -> Vec<JointVector> {
        let hanging = HangingOffset::new(model);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let start = scenario.start_qa_or_default(model);
        let mut qs = Vec::new();
        for p in 0..n_paths {
            let a = if p % 3 == 0 { start } else { model.limits.sample_actuated(&mut rng) };
            let b: ActuatedVector = model.limits.sample_actuated(&mut rng);
            for k in 0..steps {
                let s = k as f64 / (steps - 1) as f64;
                qs.push(hanging.configuration(&(a + (b - a) * s)));
            }
        }
        qs
    }

    /// Bodies the filter leaves unmarked have every bounding-box gap at least the threshold
    /// in the exact placements, and the exact query over the marked bodies alone is the full
    /// query, bit for bit; the filter marks few bodies beyond those with a near pair.
    #[test]
    fn unmarked_bodies_are_far_and_the_marked_query_is_exact() {
        let model = Model::default_crane();
        for name in ["none", "wall", "trees"] {
            let scenario = Scenario::builtin(name).unwrap();
            let mut checker = CollisionChecker::new(&model, &scenario.scene());
            let filter = checker.lane_filter(&model);
            assert!(filter.enabled());
            let mut exact = checker.clone();
            let (mut data, mut data_exact) = (Data::new(&model), Data::new(&model));
            // 37 phases: a short last block.
            let qs = paths(&model, &scenario, 200, 37);
            for threshold in [0.01, 0.3] {
                let mut marks = vec![0; qs.len()];
                filter.near_bodies(&qs, threshold, &mut marks);
                let (mut certified, mut hits, mut marked, mut near) = (0, 0, 0, 0);
                for (q, &mark) in qs.iter().zip(&marks) {
                    let theirs = exact.clearance_below(&model, &mut data_exact, q, threshold);
                    let ours = checker.clearance_below_bodies(&model, &mut data, q, threshold, mark);
                    assert_eq!(ours.map(f64::to_bits), theirs.map(f64::to_bits), "{name} {q:?}");
                    hits += usize::from(theirs.is_some());
                    for b in 0..filter.n_bodies() {
                        let gaps = exact
                            .pairs()
                            .iter()
                            .filter(|p| p.0 == b)
                            .map(|&(b, o)| exact.aabb_gap_at_update(b, o));
                        let min_gap = gaps.fold(f64::INFINITY, f64::min);
                        if mark & (1 << b) == 0 {
                            certified += 1;
                            assert!(min_gap >= threshold + 0.5 * MARGIN, "{name} {q:?}");
                        } else {
                            marked += 1;
                            near += usize::from(min_gap < threshold + 2.0 * MARGIN);
                        }
                    }
                }
                assert!(hits > 50, "{name}: the paths reach the obstacles ({hits})");
                assert!(certified > qs.len(), "{name}: the filter certifies bodies ({certified})");
                assert_eq!(marked, near, "{name}: only bodies with a near pair are marked");
            }
        }
    }

    /// Pairs that the capsule and separating-plane bounds certify far are far by the exact
    /// query, and the bounds certify many of the pairs (a cylinder and a cylinder or box)
    /// whose bounding boxes are near.
    #[test]
    fn pair_bounds_are_lower_bounds() {
        let model = Model::default_crane();
        for name in ["wall", "trees"] {
            let scenario = Scenario::builtin(name).unwrap();
            let mut checker = CollisionChecker::new(&model, &scenario.scene());
            let mut data = Data::new(&model);
            let (mut tried, mut certified) = (0, 0);
            for q in paths(&model, &scenario, 300, 40) {
                checker.update(&model, &mut data, &q);
                for threshold in [0.01, 0.3] {
                    for &(b, o) in checker.pairs().to_vec().iter() {
                        if checker.aabb_gap_at_update(b, o) >= threshold {
                            continue;
                        }
                        tried += 1;
                        if checker.pair_far(b, o, threshold) {
                            certified += 1;
                            let d = checker.pair_at_update(b, o).distance;
                            assert!(d >= threshold + 0.5 * MARGIN, "{name} {q:?}: {d} < {threshold}");
                        }
                    }
                }
            }
            assert!(tried > 1000 && certified * 5 > tried, "{name}: certified {certified} of {tried}");
        }
    }

    /// The filter's bounding boxes are within 1e-12 m of the exact ones.
    #[test]
    fn lane_boxes_are_the_exact_boxes() {
        let model = Model::default_crane();
        let scenario = Scenario::builtin("trees").unwrap();
        let mut exact = CollisionChecker::new(&model, &scenario.scene());
        let filter = exact.lane_filter(&model);
        let mut data = Data::new(&model);
        let mut world = vec![Pose::ZERO; filter.chain.len()];
        let mut worst: f64 = 0.0;
        for chunk in paths(&model, &scenario, 100, 40).chunks_exact(LANES) {
            let mut q = [[0.0; LANES]; NQ];
            for (m, c) in chunk.iter().enumerate() {
                for j in 0..NQ {
                    q[j][m] = c[j];
                }
            }
            filter.chain_poses(&q, &mut world);
            for (m, c) in chunk.iter().enumerate() {
                exact.update(&model, &mut data, c);
                for (b, fb) in filter.bodies.iter().enumerate() {
                    let (mut lo, mut hi) = ([[0.0; LANES]; 3], [[0.0; LANES]; 3]);
                    body_box(&world[fb.body.unwrap()], &fb.shape, &q[super::super::Q4], &mut lo, &mut hi);
                    let (elo, ehi) = exact.body_aabb(b);
                    for k in 0..3 {
                        worst = worst.max((lo[k][m] - elo[k]).abs()).max((hi[k][m] - ehi[k]).abs());
                    }
                }
            }
        }
        assert!(worst < 1e-12, "largest box difference {worst:e} m");
    }
}
