//! Collision queries between the crane and the scene (thesis §4.1.3, constraint 4.11).
//!
//! The crane's collision bodies come from [`Model::collision_bodies`]: the main boom and
//! the jib + telescope as cylinders (the jib's far end moves with q4), the grapple as a box,
//! and the slewing column as a box only when a log is held. Without a log that is
//! 3 crane bodies × 7 truck boxes = 21 pairs, plus the wall, or the two trees and the ground.
//! Self-collision is out of scope (the joint limits prevent it).
//!
//! All queries run on one reusable [`CollisionChecker`] that holds the scene's parry
//! shapes and the GJK/EPA scratch, so the planners' hot loop allocates nothing:
//!
//! * [`CollisionChecker::collision_free`] — boolean, with world-AABB early-outs before
//!   parry's exact tests (SAT for box–box, GJK otherwise, support point vs the ground);
//! * [`CollisionChecker::signed_distances`] — per pair signed distance (negative =
//!   penetration depth, from EPA), witness points and normal. parry's GJK alone leaves the
//!   witness points on a curved cylinder up to ~1e-3 m off (it stops at a relative
//!   distance tolerance of 5e-8), too coarse for gradients, so cylinder pairs that are
//!   apart are solved through the cylinder's axis segment (exact when the closest axis
//!   point is interior) or by alternating exact projections certified by a separating
//!   plane (gap ≤ 1e-13 relative), GJK/EPA being the fallback;
//! * [`CollisionChecker::clearance_below`] — the smallest distance below a threshold (the
//!   VP-STO cost's query), skipping pairs whose bounding boxes are that far apart;
//! * [`CollisionChecker::clearance_below_memo`] / [`CollisionChecker::collision_free_memo`]
//!   — the same answers for a sequence of configurations, skipping each crane body that a
//!   nearby reference configuration certifies clear through a bound of the body's motion
//!   (`bound`, [`ClearanceMemo`]);
//! * [`CollisionChecker::distance_gradient`] — `∂d/∂q` of one pair (7 joints);
//! * [`CollisionChecker::penetration_depth`] and [`CollisionChecker::overlap_volume`] for
//!   the evaluation (wall depth, tree volume).
//!
//! Frames and units: world frame of [`crate::scene`], metres; q in natural order q1..q7.

mod bound;
mod convex;
mod lanes;
mod overlap;

pub use bound::{ClearanceMemo, MARGIN as CERTIFICATE_MARGIN};
pub use lanes::{LANES, LaneFilter};
pub use overlap::{DEFAULT_OVERLAP_DEPTH, OverlapVolume};

use crate::kinematics::{forward_kinematics, frame_placement, point_jacobian};
use crate::model::{CollisionShape, Data, JointVector, Model};
use crate::scene::{Obstacle, ObstacleShape, Scene};
use convex::{Convex, Scratch};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::shape::{Cuboid, Cylinder};

/// Natural index of the telescope coordinate q4.
const Q4: usize = 3;

/// Obstacles a crane body moved by the slewing joint q1 alone (the column) is mounted on:
/// that pair is structural (a bearing, not a collision) and is not checked.
pub const MOUNT_OBSTACLES: [&str; 1] = ["crane_pedestal"];

/// Which crane collision bodies take part.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CollisionOptions {
    /// Include the bodies marked `only_with_log` (the slewing column): the grapple holds a
    /// log. Default off (thesis: 21 truck constraints without a log).
    pub with_log: bool,
}

/// One crane collision body, resolved against the model.
#[derive(Clone, Debug)]
pub struct CraneBody {
    pub name: String,
    /// Index into [`Model::collision_bodies`].
    pub model_index: usize,
    /// Index into [`Model::frames`] of the frame the shape is given in.
    pub frame: usize,
    /// Moving body the frame is fixed to (for [`point_jacobian`]).
    pub body: Option<usize>,
    local: LocalShape,
}

#[derive(Clone, Copy, Debug)]
enum LocalShape {
    Box { center: Vector3<f64>, half_extents: Vector3<f64> },
    Cylinder { from: Vector3<f64>, to: Vector3<f64>, to_per_q4: Vector3<f64>, radius: f64 },
}

/// World placement of a crane body after [`CollisionChecker::update`].
#[derive(Clone, Copy, Debug)]
struct BodyState {
    iso: Isometry3<f64>,
    shape: Convex,
    aabb_min: Vector3<f64>,
    aabb_max: Vector3<f64>,
    /// Cylinder axis end points (world), for the q4 share of a witness point.
    seg_from: Vector3<f64>,
    seg_to: Vector3<f64>,
    /// `∂(segment end)/∂q4` in the world (zero for rigid bodies).
    growth: Vector3<f64>,
    /// What `iso` is made of, kept so that it can be made only when a pair query needs it
    /// ([`CollisionChecker::update_bounds`]): the frame's rotation and, for a cylinder, its
    /// local unit axis (`iso` = centre, `quaternion(frame_rot) · y_to(axis_local)`).
    frame_rot: Matrix3<f64>,
    axis_local: Option<Vector3<f64>>,
    /// `iso` belongs to the last update.
    iso_ready: bool,
}

#[derive(Clone, Copy, Debug)]
struct ObstacleGeom {
    iso: Isometry3<f64>,
    shape: Convex,
    aabb_min: Vector3<f64>,
    aabb_max: Vector3<f64>,
    /// A cylinder's world axis end points and radius, and the rotation as a matrix (for
    /// the lower bounds of `lanes`).
    axis: Option<(nalgebra::Point3<f64>, nalgebra::Point3<f64>, f64)>,
    rot: Matrix3<f64>,
}

/// Signed distance of one (crane body, obstacle) pair, world frame, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairDistance {
    /// Index into [`CollisionChecker::crane_bodies`].
    pub body: usize,
    /// Index into [`CollisionChecker::obstacles`] (= the scene's obstacle list).
    pub obstacle: usize,
    /// Signed distance, m: positive apart, negative = penetration depth (EPA).
    pub distance: f64,
    /// Witness point on the crane body, world, m.
    pub point_on_body: Vector3<f64>,
    /// Witness point on the obstacle, world, m.
    pub point_on_obstacle: Vector3<f64>,
    /// Unit normal, world, pointing from the obstacle towards the crane body: moving the
    /// crane's witness point by `δp` changes the distance by `normal · δp`.
    pub normal: Vector3<f64>,
    /// `false` when parry could not resolve the pair (EPA failure on an exactly touching
    /// configuration); then `distance` is `0`, the points are the shape centres.
    pub resolved: bool,
}

/// Reusable collision context for one model and one scene.
#[derive(Clone, Debug)]
pub struct CollisionChecker {
    bodies: Vec<CraneBody>,
    obstacles: Vec<Obstacle>,
    obstacle_geom: Vec<ObstacleGeom>,
    /// Checked (body, obstacle) pairs, body-major.
    pairs: Vec<(usize, usize)>,
    states: Vec<BodyState>,
    scratch: Scratch,
    /// Per crane body, the bound of its motion between two configurations ([`bound`]).
    motion: Vec<Option<bound::BodyMotion>>,
}

impl CollisionChecker {
    /// Checker for the crane bodies used without a log (main boom, jib, grapple).
    pub fn new(model: &Model, scene: &Scene) -> Self {
        Self::with_options(model, scene, CollisionOptions::default())
    }

    pub fn with_options(model: &Model, scene: &Scene, options: CollisionOptions) -> Self {
        let bodies: Vec<CraneBody> = model
            .collision_bodies
            .iter()
            .enumerate()
            .filter(|(_, cb)| options.with_log || !cb.only_with_log)
            .map(|(i, cb)| CraneBody {
                name: cb.name.clone(),
                model_index: i,
                frame: cb.frame,
                body: model.frames[cb.frame].body,
                local: match cb.shape {
                    CollisionShape::Box { center, half_extents } => LocalShape::Box { center, half_extents },
                    CollisionShape::Cylinder { from, to, to_per_q4, radius } => {
                        LocalShape::Cylinder { from, to, to_per_q4, radius }
                    }
                },
            })
            .collect();
        let obstacle_geom = scene
            .obstacles
            .iter()
            .map(|o| {
                let (aabb_min, aabb_max) = o.aabb();
                let shape = Convex::from_shape(&o.shape);
                let axis = convex::cylinder_axis(&o.pose, &shape);
                let rot = o.pose.rotation.to_rotation_matrix().into_inner();
                ObstacleGeom { iso: o.pose, shape, aabb_min, aabb_max, axis, rot }
            })
            .collect();
        let pairs = (0..bodies.len())
            .flat_map(|b| (0..scene.obstacles.len()).map(move |o| (b, o)))
            .filter(|&(b, o)| {
                let on_column = bodies[b]
                    .body
                    .is_some_and(|i| model.bodies[i].parent.is_none() && model.bodies[i].coord == 0);
                !(on_column && MOUNT_OBSTACLES.contains(&scene.obstacles[o].name.as_str()))
            })
            .collect();
        let zero = Vector3::zeros();
        let states = vec![
            BodyState {
                iso: Isometry3::identity(),
                shape: Convex::Cuboid(Cuboid::new(Vector3::repeat(1.0))),
                aabb_min: zero,
                aabb_max: zero,
                seg_from: zero,
                seg_to: zero,
                growth: zero,
                frame_rot: Matrix3::identity(),
                axis_local: None,
                iso_ready: true,
            };
            bodies.len()
        ];
        let motion = bodies.iter().map(|b| bound::BodyMotion::new(model, b)).collect();
        CollisionChecker {
            motion,
            bodies,
            obstacles: scene.obstacles.clone(),
            obstacle_geom,
            pairs,
            states,
            scratch: Scratch::new(),
        }
    }

    /// The crane bodies taking part, in [`Model::collision_bodies`] order.
    pub fn crane_bodies(&self) -> &[CraneBody] {
        &self.bodies
    }

    /// The obstacles (the scene's list, same order).
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// The checked `(body, obstacle)` pairs, body-major: every crane body against every
    /// obstacle except the column against what it is mounted on ([`MOUNT_OBSTACLES`]).
    /// This is the order of [`Self::signed_distances`].
    pub fn pairs(&self) -> &[(usize, usize)] {
        &self.pairs
    }

    /// Number of checked pairs (21 for the truck alone without a log).
    pub fn num_pairs(&self) -> usize {
        self.pairs.len()
    }

    /// Forward kinematics of `q` into `data` and the world placement of every crane body.
    pub fn update(&mut self, model: &Model, data: &mut Data, q: &JointVector) {
        self.update_bounds(model, data, q);
        for b in 0..self.states.len() {
            self.ensure_iso(b);
        }
    }

    /// [`Self::update`] without making the bodies' isometries: queries that need one
    /// ([`Self::pair_at_update`]) make it on demand, with the same bits, so a caller that
    /// culls most pairs by their bounding boxes ([`Self::aabb_gap_at_update`]) skips the
    /// quaternions of the bodies it never queries.
    pub fn update_lazy(&mut self, model: &Model, data: &mut Data, q: &JointVector) {
        self.update_bounds(model, data, q);
    }

    /// [`Self::update_lazy`] on placements already in `data`: `forward_kinematics` of `q`
    /// must have run on it (e.g. inside the dynamics at the same configuration).
    pub fn update_lazy_after_fk(&mut self, model: &Model, data: &Data, q: &JointVector) {
        for b in 0..self.bodies.len() {
            self.update_body(model, data, q, b);
        }
    }

    /// [`Self::update`] without the bodies' isometries (their quaternions cost about as
    /// much as the kinematics): bounding boxes, axis segments and shapes only; a query that
    /// needs a body's isometry makes it first ([`Self::ensure_iso`]), with the same bits as
    /// [`Self::update`].
    fn update_bounds(&mut self, model: &Model, data: &mut Data, q: &JointVector) {
        forward_kinematics(model, data, q);
        for b in 0..self.bodies.len() {
            self.update_body(model, data, q, b);
        }
    }

    /// Body `b`'s part of [`Self::update_bounds`], from the kinematics in `data`.
    #[inline]
    fn update_body(&mut self, model: &Model, data: &Data, q: &JointVector, b: usize) {
        let (body, state) = (&self.bodies[b], &mut self.states[b]);
        let frame = frame_placement(model, data, body.frame);
        match body.local {
            LocalShape::Box { center, half_extents } => {
                let c = frame.transform_point(&center);
                let e = frame.rot.abs() * half_extents;
                *state = BodyState {
                    iso: Isometry3::from_parts(Translation3::from(c), UnitQuaternion::identity()),
                    shape: Convex::Cuboid(Cuboid::new(half_extents)),
                    aabb_min: c - e,
                    aabb_max: c + e,
                    seg_from: c,
                    seg_to: c,
                    growth: Vector3::zeros(),
                    frame_rot: frame.rot,
                    axis_local: None,
                    iso_ready: false,
                };
            }
            LocalShape::Cylinder { from, to, to_per_q4, radius } => {
                let end = to + to_per_q4 * q[Q4];
                let d_local = end - from;
                let len = d_local.norm().max(1e-9);
                let a = frame.transform_point(&from);
                let b = frame.transform_point(&end);
                let axis = (b - a) / len;
                let e = Vector3::from_fn(|i, _| radius * (1.0 - axis[i] * axis[i]).max(0.0).sqrt());
                *state = BodyState {
                    iso: Isometry3::from_parts(Translation3::from((a + b) * 0.5), UnitQuaternion::identity()),
                    shape: Convex::Cylinder(Cylinder::new(0.5 * len, radius)),
                    aabb_min: a.inf(&b) - e,
                    aabb_max: a.sup(&b) + e,
                    seg_from: a,
                    seg_to: b,
                    growth: frame.rot * to_per_q4,
                    frame_rot: frame.rot,
                    axis_local: Some(d_local / len),
                    iso_ready: false,
                };
            }
        }
    }

    /// Complete body `b`'s isometry after [`Self::update_bounds`].
    #[inline]
    fn ensure_iso(&mut self, b: usize) {
        if !self.states[b].iso_ready {
            self.states[b].iso = self.iso_of(b);
            self.states[b].iso_ready = true;
        }
    }

    /// Body `b`'s isometry for the placements of the last update, made if need be.
    fn iso_of(&self, b: usize) -> Isometry3<f64> {
        let s = &self.states[b];
        if s.iso_ready {
            return s.iso;
        }
        let frame_rot = quaternion(&s.frame_rot);
        let rotation = match &s.axis_local {
            None => frame_rot,
            Some(axis) => frame_rot * y_to(axis),
        };
        Isometry3::from_parts(s.iso.translation, rotation)
    }

    /// Is configuration `q` free of collisions between the crane bodies and the scene?
    /// Touching counts as a collision. Runs forward kinematics into `data`.
    pub fn collision_free(&mut self, model: &Model, data: &mut Data, q: &JointVector) -> bool {
        self.update_bounds(model, data, q);
        self.collision_free_lazy(None)
    }

    /// The crane bodies (indices into [`Self::crane_bodies`]) fixed to one of the model's
    /// bodies `moving` (e.g. [`Model::bodies_moved_by`] of q5: the swinging grapple).
    pub fn crane_bodies_on(&self, moving: &[usize]) -> Vec<usize> {
        (0..self.bodies.len()).filter(|&b| self.bodies[b].body.is_some_and(|i| moving.contains(&i))).collect()
    }

    /// [`Self::collision_free`] restricted to the pairs of the crane bodies `bodies`
    /// (indices into [`Self::crane_bodies`]), on placements already in `data`
    /// (`forward_kinematics` of `q`, or of the bodies those are fixed to): the same
    /// per-pair tests, so `false` exactly when one of those pairs collides. Only those
    /// bodies' states are updated: a later `*_at_update` query needs a full update first.
    /// For a configuration where only those bodies moved since a full check (a crane at
    /// rest whose grapple swings).
    pub fn collision_free_bodies_after_fk(
        &mut self,
        model: &Model,
        data: &Data,
        q: &JointVector,
        bodies: &[usize],
    ) -> bool {
        for &b in bodies {
            self.update_body(model, data, q, b);
        }
        self.collision_free_lazy(Some(bodies))
    }

    /// [`Self::collision_free`] for the placements of the last [`Self::update`].
    pub fn collision_free_at_update(&mut self) -> bool {
        self.collision_free_lazy(None)
    }

    /// [`Self::collision_free_at_update`] over the pairs of `bodies` (all with `None`),
    /// making the isometries a pair test needs.
    fn collision_free_lazy(&mut self, bodies: Option<&[usize]>) -> bool {
        for i in 0..self.pairs.len() {
            let (b, o) = self.pairs[i];
            if bodies.is_some_and(|bs| !bs.contains(&b)) {
                continue;
            }
            let (state, obs) = (&self.states[b], &self.obstacle_geom[o]);
            // World AABBs: tight for the axis-aligned truck boxes and the ground, so most
            // pairs end here.
            if !aabb_overlap(&state.aabb_min, &state.aabb_max, &obs.aabb_min, &obs.aabb_max) {
                continue;
            }
            self.ensure_iso(b);
            let (state, obs) = (&self.states[b], &self.obstacle_geom[o]);
            if convex::intersects(&state.iso, &state.shape, &obs.iso, &obs.shape, &mut self.scratch.simplex) {
                return false;
            }
        }
        true
    }

    /// The smallest signed distance (m, negative = penetration depth) over the pairs closer
    /// than `threshold` (m) at `q`, or `None` when every pair is at least `threshold`
    /// apart. Pairs whose bounding boxes are `threshold` apart are skipped without a
    /// distance query, so this costs little more than [`Self::collision_free`] for small
    /// thresholds. Runs forward kinematics into `data`.
    pub fn clearance_below(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &JointVector,
        threshold: f64,
    ) -> Option<f64> {
        self.update_bounds(model, data, q);
        let mut min: Option<f64> = None;
        for i in 0..self.pairs.len() {
            let (b, o) = self.pairs[i];
            if self.aabb_gap_at_update(b, o) >= threshold {
                continue;
            }
            let d = self.pair_at_update(b, o).distance;
            if d < threshold && min.is_none_or(|m| d < m) {
                min = Some(d);
            }
        }
        min
    }

    /// `bound.min(d_1).min(d_2)…` over the pairs' signed distances at `q` in [`Self::pairs`]
    /// order (as [`Self::signed_distances`] would give them), bit for bit, without the
    /// query of a pair whose bounding-box gap is at least [`CERTIFICATE_MARGIN`] and at
    /// least the running minimum plus that margin: the pair is apart and its distance at
    /// least that gap (parry's distances come from points on the shapes; rounding ~1e-12
    /// m), so above the minimum, which `min` keeps. (Overlapping boxes bound nothing: a
    /// penetration can be deeper than the minimum.) For a running minimum over many configurations (dense validation). Runs
    /// forward kinematics into `data`; the placements suit [`Self::collision_free_at_update`].
    pub fn min_signed_distance_folded(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &JointVector,
        bound: f64,
    ) -> f64 {
        self.update_bounds(model, data, q);
        let mut min = bound;
        for i in 0..self.pairs.len() {
            let (b, o) = self.pairs[i];
            let gap = self.aabb_gap_at_update(b, o);
            if gap >= CERTIFICATE_MARGIN && gap >= min + CERTIFICATE_MARGIN {
                continue;
            }
            min = min.min(self.pair_at_update(b, o).distance);
        }
        min
    }

    /// Signed distances of all checked pairs, in [`Self::pairs`] order. Runs forward
    /// kinematics into `data`, which then suits [`Self::distance_gradient`].
    pub fn signed_distances(&mut self, model: &Model, data: &mut Data, q: &JointVector) -> Vec<PairDistance> {
        let mut out = Vec::with_capacity(self.num_pairs());
        self.signed_distances_into(model, data, q, &mut out);
        out
    }

    /// [`Self::signed_distances`] into a reused buffer (cleared first).
    pub fn signed_distances_into(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &JointVector,
        out: &mut Vec<PairDistance>,
    ) {
        self.update(model, data, q);
        out.clear();
        for i in 0..self.pairs.len() {
            let (b, o) = self.pairs[i];
            out.push(self.pair_at_update(b, o));
        }
    }

    /// A lower bound of one pair's distance for the placements of the last
    /// [`Self::update`]: the gap between the body's and the obstacle's axis-aligned
    /// bounding boxes (0 when they overlap), m. Costs a few comparisons instead of a GJK
    /// query, so callers that only need distances below some threshold can skip far pairs.
    pub fn aabb_gap_at_update(&self, body: usize, obstacle: usize) -> f64 {
        // nalgebra's `norm` is the square root of `norm_squared`.
        self.aabb_gap_squared_at_update(body, obstacle).sqrt()
    }

    /// The square of [`Self::aabb_gap_at_update`].
    #[inline]
    fn aabb_gap_squared_at_update(&self, body: usize, obstacle: usize) -> f64 {
        let (s, g) = (&self.states[body], &self.obstacle_geom[obstacle]);
        let gap = Vector3::from_fn(|i, _| {
            (g.aabb_min[i] - s.aabb_max[i]).max(s.aabb_min[i] - g.aabb_max[i]).max(0.0)
        });
        gap.norm_squared()
    }

    /// Signed distance of one pair for the placements of the last [`Self::update`].
    pub fn pair_at_update(&mut self, body: usize, obstacle: usize) -> PairDistance {
        self.ensure_iso(body);
        let (s, g) = (&self.states[body], &self.obstacle_geom[obstacle]);
        match convex::contact(&s.iso, &s.shape, &g.iso, &g.shape, &mut self.scratch) {
            Some(c) => PairDistance {
                body,
                obstacle,
                distance: c.distance,
                point_on_body: c.point1,
                point_on_obstacle: c.point2,
                normal: -c.normal1,
                resolved: true,
            },
            None => {
                let (pb, po) = (s.iso.translation.vector, g.iso.translation.vector);
                PairDistance {
                    body,
                    obstacle,
                    distance: 0.0,
                    point_on_body: pb,
                    point_on_obstacle: po,
                    normal: (pb - po).try_normalize(1e-12).unwrap_or(Vector3::z()),
                    resolved: false,
                }
            }
        }
    }

    /// Gradient `∂d/∂q` (natural order, 7 joints) of a pair's signed distance, from `data`
    /// of the same `q` (as left by [`Self::signed_distances`]):
    /// `normal · J(p)` with `J` the Jacobian of the witness point `p` on the crane body.
    /// For the jib the cylinder grows with q4: a point at share `s ∈ [0, 1]` along its
    /// axis moves with `s · ∂end/∂q4`, which adds `s · normal · ∂end/∂q4` to the q4 entry
    /// (exact when `to_per_q4` is parallel to the axis, as for the shipped crane).
    ///
    /// The distance is only differentiable where the witness points are unique; at a
    /// face–face or edge-parallel contact this is one subgradient.
    pub fn distance_gradient(&self, model: &Model, data: &Data, pair: &PairDistance) -> JointVector {
        let body = &self.bodies[pair.body];
        let p = pair.point_on_body;
        let jac = point_jacobian(model, data, body.body, &p);
        let mut g: JointVector = jac.transpose() * pair.normal;
        let s = &self.states[pair.body];
        if s.growth != Vector3::zeros() {
            let seg = s.seg_to - s.seg_from;
            let share = ((p - s.seg_from).dot(&seg) / seg.norm_squared()).clamp(0.0, 1.0);
            g[Q4] += share * pair.normal.dot(&s.growth);
        }
        g
    }

    /// Signed distances and their gradients (one gradient per pair, same order).
    pub fn signed_distances_with_gradients(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &JointVector,
        pairs: &mut Vec<PairDistance>,
        gradients: &mut Vec<JointVector>,
    ) {
        self.signed_distances_into(model, data, q, pairs);
        gradients.clear();
        gradients.extend(pairs.iter().map(|p| self.distance_gradient(model, data, p)));
    }

    /// Largest penetration depth over all pairs at `q`, metres (0 when collision-free),
    /// with the deepest pair.
    pub fn penetration_depth(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &JointVector,
    ) -> (f64, Option<PairDistance>) {
        self.update(model, data, q);
        let mut deepest: Option<PairDistance> = None;
        for i in 0..self.pairs.len() {
            let (b, o) = self.pairs[i];
            let (s, g) = (&self.states[b], &self.obstacle_geom[o]);
            if !aabb_overlap(&s.aabb_min, &s.aabb_max, &g.aabb_min, &g.aabb_max) {
                continue;
            }
            let pair = self.pair_at_update(b, o);
            if pair.distance < 0.0 && deepest.is_none_or(|d| pair.distance < d.distance) {
                deepest = Some(pair);
            }
        }
        (deepest.map_or(0.0, |d| -d.distance), deepest)
    }

    /// Overlap volume of crane body `body` with obstacle `obstacle` (m³, with a rigorous
    /// error bound, see [`OverlapVolume`]) for the placements of the last
    /// [`Self::update`]. `max_depth` is the octree depth ([`DEFAULT_OVERLAP_DEPTH`]).
    pub fn overlap_volume(&self, body: usize, obstacle: usize, max_depth: u32) -> OverlapVolume {
        let (s, g) = (&self.states[body], &self.obstacle_geom[obstacle]);
        if !aabb_overlap(&s.aabb_min, &s.aabb_max, &g.aabb_min, &g.aabb_max) {
            return OverlapVolume::ZERO;
        }
        overlap::overlap_volume(&self.iso_of(body), &s.shape, &g.iso, &g.shape, max_depth)
    }

    /// Overlap volumes of all pairs that overlap at `q` (zero-volume pairs left out):
    /// `(body, obstacle, volume)`.
    pub fn overlap_volumes(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &JointVector,
        max_depth: u32,
    ) -> Vec<(usize, usize, OverlapVolume)> {
        self.update(model, data, q);
        let mut out = Vec::new();
        for &(b, o) in &self.pairs {
            let v = self.overlap_volume(b, o, max_depth);
            if v.upper > 0.0 {
                out.push((b, o, v));
            }
        }
        out
    }

    /// World shape and pose of crane body `body` after the last [`Self::update`] (for a
    /// renderer; cylinders with their axis along local y, like obstacles).
    pub fn body_world_shape(&self, body: usize) -> (ObstacleShape, Isometry3<f64>) {
        (self.states[body].shape.to_shape(), self.iso_of(body))
    }

    /// World AABB `(min, max)` of crane body `body` after the last [`Self::update`].
    pub fn body_aabb(&self, body: usize) -> (Vector3<f64>, Vector3<f64>) {
        (self.states[body].aabb_min, self.states[body].aabb_max)
    }
}

/// Signed distance between two posed shapes (world frame, metres), the query the checker
/// runs per pair; for tests and tools. Normal from `b` towards `a`. `None` for two
/// half-spaces or when EPA fails.
pub fn shape_signed_distance(
    a: &ObstacleShape,
    pose_a: &Isometry3<f64>,
    b: &ObstacleShape,
    pose_b: &Isometry3<f64>,
) -> Option<PairDistance> {
    let mut scratch = Scratch::new();
    convex::contact(pose_a, &Convex::from_shape(a), pose_b, &Convex::from_shape(b), &mut scratch).map(|c| {
        PairDistance {
            body: 0,
            obstacle: 0,
            distance: c.distance,
            point_on_body: c.point1,
            point_on_obstacle: c.point2,
            normal: -c.normal1,
            resolved: true,
        }
    })
}

/// Overlap volume of bounded shape `a` with shape `b` (world poses), see [`OverlapVolume`].
pub fn shape_overlap_volume(
    a: &ObstacleShape,
    pose_a: &Isometry3<f64>,
    b: &ObstacleShape,
    pose_b: &Isometry3<f64>,
    max_depth: u32,
) -> OverlapVolume {
    overlap::overlap_volume(pose_a, &Convex::from_shape(a), pose_b, &Convex::from_shape(b), max_depth)
}

#[inline]
fn aabb_overlap(amin: &Vector3<f64>, amax: &Vector3<f64>, bmin: &Vector3<f64>, bmax: &Vector3<f64>) -> bool {
    (0..3).all(|i| amin[i] <= bmax[i] && bmin[i] <= amax[i])
}

/// Unit quaternion of an orthonormal rotation matrix (Shepperd's method via nalgebra; the
/// kinematics produce orthonormal matrices, so no re-orthonormalisation is needed).
#[inline]
fn quaternion(rot: &Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*rot))
}

/// Rotation taking local +y (parry's cylinder axis) onto the unit vector `dir`.
#[inline]
fn y_to(dir: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::y(), dir)
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI))
}
