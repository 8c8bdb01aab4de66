//! Pair queries between two posed convex shapes, dispatched statically onto parry3d's
//! GJK / EPA / SAT / half-space routines (no `dyn Shape`, no allocation once the EPA
//! buffers have grown).

use crate::scene::ObstacleShape;
use nalgebra::{Isometry3, Matrix3, Point3, Unit, Vector3};
use parry3d_f64::query::PointQuery;
use parry3d_f64::query::details::closest_points_segment_segment_with_locations_nD;
use parry3d_f64::query::details::{
    contact_halfspace_support_map, intersection_test_cuboid_cuboid, intersection_test_halfspace_support_map,
    intersection_test_support_map_halfspace, intersection_test_support_map_support_map_with_params,
};
use parry3d_f64::query::epa::EPA;
use parry3d_f64::query::gjk::{self, CSOPoint, GJKResult, VoronoiSimplex};
use parry3d_f64::shape::{Cuboid, Cylinder, HalfSpace, Segment, SegmentPointLocation, SupportMap};

/// A parry shape of one of the three kinds the scene and the crane use.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Convex {
    Cuboid(Cuboid),
    /// Axis along local y (parry's convention).
    Cylinder(Cylinder),
    HalfSpace(HalfSpace),
}

impl Convex {
    pub(crate) fn from_shape(shape: &ObstacleShape) -> Convex {
        match *shape {
            ObstacleShape::Box { half_extents } => Convex::Cuboid(Cuboid::new(half_extents)),
            ObstacleShape::Cylinder { radius, half_height } => {
                Convex::Cylinder(Cylinder::new(half_height, radius))
            }
            ObstacleShape::HalfSpace { normal } => {
                // A zero normal is a programming error of the scene, not user input: fall
                // back to +z rather than panic.
                Convex::HalfSpace(HalfSpace::new(Unit::try_new(normal, 1e-12).unwrap_or(Vector3::z_axis())))
            }
        }
    }

    pub(crate) fn to_shape(self) -> ObstacleShape {
        match self {
            Convex::Cuboid(c) => ObstacleShape::Box { half_extents: c.half_extents },
            Convex::Cylinder(c) => ObstacleShape::Cylinder { radius: c.radius, half_height: c.half_height },
            Convex::HalfSpace(h) => ObstacleShape::HalfSpace { normal: h.normal.into_inner() },
        }
    }

    /// Is the local point inside (or on) the shape?
    #[inline]
    pub(crate) fn contains(&self, p: &Point3<f64>) -> bool {
        match self {
            Convex::Cuboid(s) => s.contains_local_point(p),
            Convex::Cylinder(s) => s.contains_local_point(p),
            Convex::HalfSpace(s) => s.contains_local_point(p),
        }
    }

    /// Euclidean distance of a local point to the solid shape (0 inside), metres.
    #[inline]
    pub(crate) fn distance_to(&self, p: &Point3<f64>) -> f64 {
        match self {
            Convex::Cuboid(s) => s.distance_to_local_point(p, true),
            Convex::Cylinder(s) => s.distance_to_local_point(p, true),
            Convex::HalfSpace(s) => s.distance_to_local_point(p, true),
        }
    }
}

/// Expand `$body` once per support-mapped variant of `$shape`, binding it to `$g`.
macro_rules! with_support_map {
    ($shape:expr, $g:ident => $body:expr, halfspace $h:ident => $other:expr) => {
        match $shape {
            Convex::Cuboid($g) => $body,
            Convex::Cylinder($g) => $body,
            Convex::HalfSpace($h) => $other,
        }
    };
}

/// Result of a pair query, everything in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RawContact {
    /// Signed distance, metres (negative: penetration depth).
    pub distance: f64,
    /// Witness point on shape 1.
    pub point1: Vector3<f64>,
    /// Witness point on shape 2.
    pub point2: Vector3<f64>,
    /// Unit normal pointing from shape 1 towards shape 2 (parry's `normal1`).
    pub normal1: Vector3<f64>,
}

/// Scratch of the GJK/EPA queries (parry's `EPA` keeps its polytope buffers between calls).
pub(crate) struct Scratch {
    pub simplex: VoronoiSimplex,
    pub epa: EPA,
}

// parry's EPA is neither Clone nor Debug; its content is scratch, so a clone starts fresh.
impl Clone for Scratch {
    fn clone(&self) -> Self {
        Scratch::new()
    }
}

impl std::fmt::Debug for Scratch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Scratch { .. }")
    }
}

impl Scratch {
    pub(crate) fn new() -> Self {
        Scratch { simplex: VoronoiSimplex::new(), epa: EPA::new() }
    }
}

/// Exact boolean intersection test (touching counts as intersecting).
#[inline]
pub(crate) fn intersects(
    pos1: &Isometry3<f64>,
    s1: &Convex,
    pos2: &Isometry3<f64>,
    s2: &Convex,
    simplex: &mut VoronoiSimplex,
) -> bool {
    let pos12 = pos1.inv_mul(pos2);
    match (s1, s2) {
        // SAT: exact and cheaper than GJK for the most common pair (grapple vs truck box).
        (Convex::Cuboid(c1), Convex::Cuboid(c2)) => intersection_test_cuboid_cuboid(&pos12, c1, c2),
        // Not used by the crane (its bodies are bounded); conservative.
        (Convex::HalfSpace(_), Convex::HalfSpace(_)) => true,
        (_, Convex::HalfSpace(h2)) => with_support_map!(s1,
            g1 => intersection_test_support_map_halfspace(&pos12, g1, h2),
            halfspace _h => true),
        (Convex::HalfSpace(h1), _) => with_support_map!(s2,
            g2 => intersection_test_halfspace_support_map(&pos12, h1, g2),
            halfspace _h => true),
        _ => with_support_map!(s1,
            g1 => with_support_map!(s2,
                g2 => gjk_intersects(&pos12, g1, g2, simplex),
                halfspace _h => true),
            halfspace _h => true),
    }
}

#[inline]
fn gjk_intersects<G1: SupportMap, G2: SupportMap>(
    pos12: &Isometry3<f64>,
    g1: &G1,
    g2: &G2,
    simplex: &mut VoronoiSimplex,
) -> bool {
    intersection_test_support_map_support_map_with_params(pos12, g1, g2, simplex, None).0
}

/// Signed distance, witness points and normal of two shapes (GJK when apart, EPA when
/// penetrating, the exact support-point formula against a half-space, exact or certified
/// refinements for cylinders). `None` when parry gives up (EPA failure on a degenerate,
/// exactly touching simplex) or for two half-spaces.
pub(crate) fn contact(
    pos1: &Isometry3<f64>,
    s1: &Convex,
    pos2: &Isometry3<f64>,
    s2: &Convex,
    scratch: &mut Scratch,
) -> Option<RawContact> {
    let pos12 = pos1.inv_mul(pos2);
    let c = match (s1, s2) {
        (Convex::HalfSpace(_), Convex::HalfSpace(_)) => return None,
        (_, Convex::HalfSpace(h2)) => {
            // Not parry's `contact_support_map_halfspace`: in 0.25 it forwards `pos12`
            // un-inverted to `contact_halfspace_support_map` (which wants the pose of the
            // support map in the half-space's frame), so its result is wrong for any
            // non-trivial relative pose. Call the half-space-first routine with the
            // inverse pose and flip the result ourselves.
            let pos21 = pos12.inverse();
            with_support_map!(s1,
                g1 => contact_halfspace_support_map(&pos21, h2, g1, f64::MAX),
                halfspace _h => None)?
            .flipped()
        }
        (Convex::HalfSpace(h1), _) => with_support_map!(s2,
            g2 => contact_halfspace_support_map(&pos12, h1, g2, f64::MAX),
            halfspace _h => None)?,
        _ => return contact_support_maps(pos1, s1, pos2, s2, &pos12, scratch),
    };
    // parry's contacts hold each point in its own shape's frame.
    Some(RawContact {
        distance: c.dist,
        point1: (pos1 * c.point1).coords,
        point2: (pos2 * c.point2).coords,
        normal1: pos1 * c.normal1.into_inner(),
    })
}

/// [`contact`] of two bounded shapes.
fn contact_support_maps(
    pos1: &Isometry3<f64>,
    s1: &Convex,
    pos2: &Isometry3<f64>,
    s2: &Convex,
    pos12: &Isometry3<f64>,
    scratch: &mut Scratch,
) -> Option<RawContact> {
    let curved = matches!(s1, Convex::Cylinder(_)) || matches!(s2, Convex::Cylinder(_));
    if curved {
        match cylinder_axis_contact(pos1, s1, pos2, s2, scratch) {
            AxisResult::Exact(c) => return Some(c),
            AxisResult::Start(p2) => {
                if let Some(c) = alternate(pos1, s1, pos2, s2, p2, ALTERNATE_STEPS).certified {
                    return Some(c);
                }
            }
            AxisResult::Fallback => {}
        }
    }
    let (p1, p2, n1) = with_support_map!(s1,
        g1 => with_support_map!(s2,
            g2 => gjk_epa(pos12, g1, g2, scratch),
            halfspace _h => None),
        halfspace _h => None)?;
    let raw = RawContact {
        distance: (p2 - p1).dot(&n1),
        point1: (pos1 * p1).coords,
        point2: (pos1 * p2).coords,
        normal1: pos1 * n1.into_inner(),
    };
    if curved && raw.distance > 0.0 {
        // GJK stops at a relative tolerance of √(10 ε) ≈ 5e-8 on the distance, which on a
        // curved cylinder leaves the witness points off by up to ~1e-3 m: refine them
        // (best effort; never farther apart than GJK's pair).
        let refined = alternate(pos1, s1, pos2, s2, raw.point2, POLISH_STEPS);
        return Some(refined.best.filter(|c| c.distance <= raw.distance + 1e-12).unwrap_or(raw));
    }
    Some(raw)
}

/// Relative margin from a segment end below which a closest point counts as an end point.
const INTERIOR_EPS: f64 = 1e-9;
/// Most steps of the certified alternating projections from the axis query's start point.
const ALTERNATE_STEPS: usize = 32;
/// Most steps when refining a GJK answer.
const POLISH_STEPS: usize = 32;

/// Outcome of [`cylinder_axis_contact`].
enum AxisResult {
    /// Closest points on the cylinder's side: the exact answer.
    Exact(RawContact),
    /// The closest point on the axis is an end point: this world point of shape 2 (on its
    /// surface or inside it) is a good start for [`alternate`].
    Start(Vector3<f64>),
    /// The axis reaches (or nearly reaches) the other shape, possibly a penetration: use
    /// GJK/EPA.
    Fallback,
}

/// Reduce the cylinder(s) of a pair to the axis segment (a capsule of the same radius
/// contains a cylinder). When the closest point on the axis is interior to the segment and
/// the segment is farther than the radius, the capsule's witness `s + r n` lies on the
/// cylinder's side (`n ⊥ axis` by optimality), so the capsule distance `|s − b| − r` is the
/// cylinder distance itself — exact. Segment vs box is a polytope GJK (finite, exact
/// witness points); segment vs segment is parry's closed form.
fn cylinder_axis_contact(
    pos1: &Isometry3<f64>,
    s1: &Convex,
    pos2: &Isometry3<f64>,
    s2: &Convex,
    scratch: &mut Scratch,
) -> AxisResult {
    match (s1, s2) {
        (Convex::Cylinder(c1), Convex::Cylinder(c2)) => {
            let (a1, b1) = axis_world(pos1, c1);
            let (a2, b2) = axis_world(pos2, c2);
            let (l1, l2) = closest_points_segment_segment_with_locations_nD((&a1, &b1), (&a2, &b2));
            let (t1, t2) = (location(&l1), location(&l2));
            let (q1, q2) = (a1 + (b1 - a1) * t1, a2 + (b2 - a2) * t2);
            let d = q2 - q1;
            let dist = d.norm();
            if dist <= c1.radius.max(c2.radius) {
                return AxisResult::Fallback;
            }
            if !(is_interior(t1) && is_interior(t2)) || dist <= c1.radius + c2.radius {
                return AxisResult::Start(q2.coords);
            }
            match (perpendicular_unit(&d, &(b1 - a1)), perpendicular_unit(&d, &(b2 - a2))) {
                (Some(n1), Some(n2)) => AxisResult::Exact(RawContact {
                    distance: dist - c1.radius - c2.radius,
                    point1: q1.coords + n1 * c1.radius,
                    point2: q2.coords - n2 * c2.radius,
                    normal1: n1,
                }),
                _ => AxisResult::Start(q2.coords),
            }
        }
        (Convex::Cylinder(c1), Convex::Cuboid(b2)) => cylinder_box_axis(pos1, c1, pos2, b2, scratch),
        (Convex::Cuboid(b1), Convex::Cylinder(c2)) => match cylinder_box_axis(pos2, c2, pos1, b1, scratch) {
            AxisResult::Exact(c) => AxisResult::Exact(RawContact {
                distance: c.distance,
                point1: c.point2,
                point2: c.point1,
                normal1: -c.normal1,
            }),
            AxisResult::Start(_) => AxisResult::Start(axis_point_towards(pos2, c2, pos1)),
            AxisResult::Fallback => AxisResult::Fallback,
        },
        _ => AxisResult::Fallback,
    }
}

/// [`cylinder_axis_contact`] for a cylinder and a box; the result's shape 1 is the
/// cylinder, the start point lies on the box.
fn cylinder_box_axis(
    pos_c: &Isometry3<f64>,
    cyl: &Cylinder,
    pos_b: &Isometry3<f64>,
    cuboid: &Cuboid,
    scratch: &mut Scratch,
) -> AxisResult {
    let hh = cyl.half_height;
    let seg = Segment::new(Point3::new(0.0, -hh, 0.0), Point3::new(0.0, hh, 0.0));
    let pos12 = pos_c.inv_mul(pos_b);
    let dir = Unit::try_new(pos12.translation.vector, parry3d_f64::math::DEFAULT_EPSILON)
        .unwrap_or(Vector3::x_axis());
    scratch.simplex.reset(CSOPoint::from_shapes(&pos12, &seg, cuboid, &dir));
    let GJKResult::ClosestPoints(ps, pb, _) =
        gjk::closest_points(&pos12, &seg, cuboid, f64::MAX, true, &mut scratch.simplex)
    else {
        return AxisResult::Fallback; // the axis touches the box
    };
    let d = pb - ps;
    let dist = d.norm();
    let box_point = (pos_c * pb).coords;
    if dist <= 1e-9 {
        return AxisResult::Fallback;
    }
    let t = (ps.y + hh) / (2.0 * hh);
    if !is_interior(t) || dist <= cyl.radius {
        return AxisResult::Start(box_point);
    }
    match perpendicular_unit(&d, &Vector3::y()) {
        Some(n) => AxisResult::Exact(RawContact {
            distance: dist - cyl.radius,
            point1: (pos_c * Point3::from(ps.coords + n * cyl.radius)).coords,
            point2: box_point,
            normal1: pos_c * n,
        }),
        None => AxisResult::Start(box_point),
    }
}

/// The end of a cylinder's axis nearer to `other`'s origin (a start point inside the
/// cylinder), world frame.
fn axis_point_towards(pos: &Isometry3<f64>, c: &Cylinder, other: &Isometry3<f64>) -> Vector3<f64> {
    let (a, b) = axis_world(pos, c);
    let o = Point3::from(other.translation.vector);
    if (a - o).norm_squared() <= (b - o).norm_squared() { a.coords } else { b.coords }
}

/// Distance between two segments (parry's closed form, as [`cylinder_axis_contact`] uses)
/// and the vector between their closest points (from segment 2 to segment 1): a capsule of
/// radius `r` around a cylinder's axis contains the cylinder, so this distance less both
/// radii bounds the two cylinders' distance from below.
#[inline]
pub(crate) fn segment_gap(
    a1: &Point3<f64>,
    b1: &Point3<f64>,
    a2: &Point3<f64>,
    b2: &Point3<f64>,
) -> (f64, Vector3<f64>) {
    let (l1, l2) = closest_points_segment_segment_with_locations_nD((a1, b1), (a2, b2));
    let (t1, t2) = (location(&l1), location(&l2));
    let (q1, q2) = (a1 + (b1 - a1) * t1, a2 + (b2 - a2) * t2);
    let d = q1 - q2;
    (d.norm(), d)
}

/// `(min, max)` of `n · x` over a cylinder with axis `a`–`b` and radius `r` (`n` a unit
/// vector): the ends' projections widened by the rim's `r · sin∠(n, axis)`.
#[inline]
pub(crate) fn cylinder_slab(a: &Point3<f64>, b: &Point3<f64>, r: f64, n: &Vector3<f64>) -> (f64, f64) {
    let (pa, pb) = (n.dot(&a.coords), n.dot(&b.coords));
    let axis = b - a;
    let len2 = axis.norm_squared();
    let cos2 = if len2 > 0.0 { (n.dot(&axis).powi(2) / len2).min(1.0) } else { 0.0 };
    let rim = r * (1.0 - cos2).sqrt();
    (pa.min(pb) - rim, pa.max(pb) + rim)
}

/// `(min, max)` of `n · x` over a box with centre `c`, axes the columns of `rot` and half
/// extents `half` (`n` a unit vector).
#[inline]
pub(crate) fn box_slab(
    c: &Vector3<f64>,
    rot: &Matrix3<f64>,
    half: &Vector3<f64>,
    n: &Vector3<f64>,
) -> (f64, f64) {
    let m = n.dot(c);
    let e = (0..3).map(|i| half[i] * rot.column(i).dot(n).abs()).sum::<f64>();
    (m - e, m + e)
}

/// The point of segment `a`–`b` closest to `p`.
#[inline]
pub(crate) fn closest_on_segment(a: &Point3<f64>, b: &Point3<f64>, p: &Vector3<f64>) -> Vector3<f64> {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 { ((p - a.coords).dot(&ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    a.coords + ab * t
}

/// The point of a box (centre `c`, axes the columns of `rot`, half extents `half`) closest
/// to `p`.
#[inline]
pub(crate) fn point_into_box(
    p: &Vector3<f64>,
    c: &Vector3<f64>,
    rot: &Matrix3<f64>,
    half: &Vector3<f64>,
) -> Vector3<f64> {
    let local = rot.transpose() * (p - c);
    let clamped = Vector3::from_fn(|i, _| local[i].clamp(-half[i], half[i]));
    c + rot * clamped
}

/// A cylinder's world axis end points and radius (`None` for another shape).
pub(crate) fn cylinder_axis(pos: &Isometry3<f64>, s: &Convex) -> Option<(Point3<f64>, Point3<f64>, f64)> {
    match s {
        Convex::Cylinder(c) => {
            let (a, b) = axis_world(pos, c);
            Some((a, b, c.radius))
        }
        _ => None,
    }
}

/// World end points of a cylinder's axis.
fn axis_world(pos: &Isometry3<f64>, c: &Cylinder) -> (Point3<f64>, Point3<f64>) {
    (pos * Point3::new(0.0, -c.half_height, 0.0), pos * Point3::new(0.0, c.half_height, 0.0))
}

/// Barycentric parameter in [0, 1] of a segment point (0 = start).
fn location(loc: &SegmentPointLocation) -> f64 {
    match *loc {
        SegmentPointLocation::OnVertex(i) => f64::from(i),
        SegmentPointLocation::OnEdge([_, t]) => t,
    }
}

fn is_interior(t: f64) -> bool {
    (INTERIOR_EPS..=1.0 - INTERIOR_EPS).contains(&t)
}

/// `d` without its component along `axis`, normalised (removes rounding from the
/// optimality condition `d ⊥ axis`).
fn perpendicular_unit(d: &Vector3<f64>, axis: &Vector3<f64>) -> Option<Vector3<f64>> {
    let u = axis.try_normalize(1e-12)?;
    (d - u * d.dot(&u)).try_normalize(1e-12)
}

/// Result of [`alternate`].
struct Alternation {
    /// The closest pair, certified by a separating plane within the tolerance.
    certified: Option<RawContact>,
    /// The best pair found (certified or not).
    best: Option<RawContact>,
}

/// Closest points of two separated convex shapes by alternating exact point projections
/// (von Neumann; Cheney & Goldstein 1959: the fixed points are the closest pairs),
/// starting from a point `start2` on or in shape 2, world frame.
///
/// Each step is certified by duality: for the unit `n` from `p2` to `p1`, the supporting
/// planes give the lower bound `min_A n·a − max_B n·b ≤ distance ≤ |p1 − p2|`; the pair is
/// accepted when the two differ by less than `1e-14 + 1e-13 · distance` m. A vertex or
/// edge facing a rim or a side converges in a few steps; the error contracts by about
/// `r / (r + d)` per step against a flat face (cylinder radius r, distance d).
fn alternate(
    pos1: &Isometry3<f64>,
    s1: &Convex,
    pos2: &Isometry3<f64>,
    s2: &Convex,
    start2: Vector3<f64>,
    steps: usize,
) -> Alternation {
    let mut out = Alternation { certified: None, best: None };
    let mut p2 = start2;
    for _ in 0..steps {
        let p1 = project(pos1, s1, &p2);
        p2 = project(pos2, s2, &p1);
        let d = p1 - p2;
        let gap = d.norm();
        let Some(n) = Unit::try_new(d, 1e-12) else {
            return out; // touching: leave it to GJK/EPA
        };
        let lower = support_value(pos1, s1, &-n) + support_value(pos2, s2, &n);
        let contact = RawContact { distance: gap, point1: p1, point2: p2, normal1: -n.into_inner() };
        if out.best.is_none_or(|b| gap < b.distance) {
            out.best = Some(contact);
        }
        // `lower` is `-(h_A(-n) + h_B(n))` written with support values.
        if gap + lower <= 1e-14 + 1e-13 * gap {
            out.certified = Some(contact);
            return out;
        }
    }
    out
}

/// Support value `max_{x ∈ shape} dir · x` of a posed shape, world frame (∞ for a
/// half-space unless `dir` is its normal).
#[inline]
fn support_value(pos: &Isometry3<f64>, s: &Convex, dir: &Unit<Vector3<f64>>) -> f64 {
    let p = with_support_map!(s, g => g.support_point_toward(pos, dir), halfspace h => {
        let aligned = ((pos * h.normal).into_inner() - dir.into_inner()).norm() < 1e-12;
        return if aligned { dir.dot(&pos.translation.vector) } else { f64::INFINITY };
    });
    dir.dot(&p.coords)
}

/// Closest point of the solid shape (pose `pos`) to a world point, world frame.
#[inline]
fn project(pos: &Isometry3<f64>, s: &Convex, p: &Vector3<f64>) -> Vector3<f64> {
    let local = pos.inverse_transform_point(&Point3::from(*p));
    let proj = match s {
        Convex::Cuboid(c) => c.project_local_point(&local, true).point,
        Convex::Cylinder(c) => c.project_local_point(&local, true).point,
        Convex::HalfSpace(h) => h.project_local_point(&local, true).point,
    };
    (pos * proj).coords
}

/// Witness points on shapes 1 and 2 and the normal from 1 to 2, all in frame 1.
type LocalWitness = (Point3<f64>, Point3<f64>, Unit<Vector3<f64>>);

/// parry's `contact_support_map_support_map_with_params` with our reusable EPA and an
/// unbounded prediction distance. Points in frame 1.
fn gjk_epa<G1: SupportMap, G2: SupportMap>(
    pos12: &Isometry3<f64>,
    g1: &G1,
    g2: &G2,
    scratch: &mut Scratch,
) -> Option<LocalWitness> {
    let dir = Unit::try_new(pos12.translation.vector, parry3d_f64::math::DEFAULT_EPSILON)
        .unwrap_or(Vector3::x_axis());
    scratch.simplex.reset(CSOPoint::from_shapes(pos12, g1, g2, &dir));
    match gjk::closest_points(pos12, g1, g2, f64::MAX, true, &mut scratch.simplex) {
        GJKResult::ClosestPoints(p1, p2, n) => Some((p1, p2, n)),
        GJKResult::Intersection => scratch.epa.closest_points(pos12, g1, g2, &scratch.simplex),
        GJKResult::NoIntersection(_) | GJKResult::Proximity(_) => None,
    }
}
