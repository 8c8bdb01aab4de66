//! Overlap volume of two convex bodies (tree collisions, thesis Fig. 4.37).
//!
//! parry has no volume-of-intersection query, so this is written by hand: a deterministic
//! adaptive octree over the bounding box of body A (in A's frame), clipped to the bounding
//! box of B. Each cell is classified rigorously:
//!
//! * **inside** A ∩ B when all 8 corners lie in A and in B — both are convex, so the whole
//!   cell does;
//! * **outside** when the cell centre is farther than the cell's half diagonal from A or
//!   from B (exact point distances from parry) — the cell's circumscribed ball misses it;
//! * otherwise the cell is split (its axes longer than half its longest one are halved,
//!   so cells stay near-cubic), down to `max_depth`, where it is a **boundary** cell.
//!
//! With `V_in` the volume of inside cells and `V_b` that of boundary cells, the true
//! overlap lies in `[V_in, V_in + V_b]` (rigorous up to floating-point rounding of the
//! point tests). The estimate adds to `V_in` the boundary cells whose centre lies in A ∩ B
//! (midpoint rule), so `|estimate − true| ≤ V_b` — reported as
//! [`OverlapVolume::error_bound`]. The bound shrinks about 2× per extra depth level (it is
//! the boundary surface times the leaf cell size).

use super::convex::Convex;
use nalgebra::{Isometry3, Point3, Vector3};

/// Default octree depth of the overlap-volume estimate: leaf cells are at most 1/64 of the
/// clipped bounding box's longest side (about 1.4 cm for the grapple).
pub const DEFAULT_OVERLAP_DEPTH: u32 = 6;

/// An overlap-volume estimate with rigorous bounds, m³: `lower ≤ true ≤ upper` and
/// `lower ≤ estimate ≤ upper`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverlapVolume {
    /// Midpoint-rule estimate, m³.
    pub estimate: f64,
    /// Volume of the cells proven inside both bodies, m³.
    pub lower: f64,
    /// `lower` plus the volume of the undecided boundary cells, m³.
    pub upper: f64,
}

impl OverlapVolume {
    pub const ZERO: OverlapVolume = OverlapVolume { estimate: 0.0, lower: 0.0, upper: 0.0 };

    /// Bound on `|estimate − true volume|`, m³ (the undecided volume `upper − lower`).
    pub fn error_bound(&self) -> f64 {
        self.upper - self.lower
    }
}

/// Local bounding box `(min, max)` of a bounded shape; `None` for a half-space.
fn local_aabb(s: &Convex) -> Option<(Vector3<f64>, Vector3<f64>)> {
    match s {
        Convex::Cuboid(c) => Some((-c.half_extents, c.half_extents)),
        Convex::Cylinder(c) => {
            let e = Vector3::new(c.radius, c.half_height, c.radius);
            Some((-e, e))
        }
        Convex::HalfSpace(_) => None,
    }
}

struct Octree<'a> {
    a: &'a Convex,
    b: &'a Convex,
    /// Maps A-local coordinates into B-local coordinates.
    b_from_a: Isometry3<f64>,
    max_depth: u32,
    inside: f64,
    boundary: f64,
    boundary_mid_inside: f64,
}

impl Octree<'_> {
    fn cell(&mut self, lo: Vector3<f64>, hi: Vector3<f64>, depth: u32) {
        let half = (hi - lo) * 0.5;
        let centre = Point3::from(lo + half);
        let rho = half.norm();
        let vol = 8.0 * half.x * half.y * half.z;
        if self.a.distance_to(&centre) > rho || self.b.distance_to(&(self.b_from_a * centre)) > rho {
            return;
        }
        let all_in = (0..8).all(|k| {
            let p = Point3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            );
            self.a.contains(&p) && self.b.contains(&(self.b_from_a * p))
        });
        if all_in {
            self.inside += vol;
            return;
        }
        if depth >= self.max_depth {
            self.boundary += vol;
            if self.a.contains(&centre) && self.b.contains(&(self.b_from_a * centre)) {
                self.boundary_mid_inside += vol;
            }
            return;
        }
        // Halve the axes longer than half the longest one, so that cells stay close to
        // cubes (aspect ratio ≤ 2) even when the root box is elongated.
        let mid = lo + half;
        let longest = half.max();
        let split = half.map(|e| e > 0.5 * longest);
        for k in 0..8usize {
            if (0..3).any(|axis| !split[axis] && k & (1 << axis) != 0) {
                continue;
            }
            let mut clo = lo;
            let mut chi = hi;
            for axis in 0..3 {
                if split[axis] {
                    if k & (1 << axis) == 0 {
                        chi[axis] = mid[axis];
                    } else {
                        clo[axis] = mid[axis];
                    }
                }
            }
            self.cell(clo, chi, depth + 1);
        }
    }
}

/// Overlap volume of bounded convex body `a` (pose `pose_a`) with convex body `b`
/// (`pose_b`, may be a half-space). Zero when `a` is a half-space (unbounded volumes are
/// not estimated).
pub(crate) fn overlap_volume(
    pose_a: &Isometry3<f64>,
    a: &Convex,
    pose_b: &Isometry3<f64>,
    b: &Convex,
    max_depth: u32,
) -> OverlapVolume {
    let Some((mut lo, mut hi)) = local_aabb(a) else {
        return OverlapVolume::ZERO;
    };
    let b_from_a = pose_b.inv_mul(pose_a);
    // Clip the root cell to B's bounding box seen from A, so that a small overlap is
    // resolved with the full depth instead of a fraction of A's box.
    if let Some((blo, bhi)) = local_aabb(b) {
        let a_from_b = b_from_a.inverse();
        let c = a_from_b * Point3::from((blo + bhi) * 0.5);
        let e = a_from_b.rotation.to_rotation_matrix().matrix().abs() * ((bhi - blo) * 0.5);
        lo = lo.sup(&(c.coords - e));
        hi = hi.inf(&(c.coords + e));
        if (0..3).any(|i| lo[i] >= hi[i]) {
            return OverlapVolume::ZERO;
        }
    }
    let mut tree = Octree { a, b, b_from_a, max_depth, inside: 0.0, boundary: 0.0, boundary_mid_inside: 0.0 };
    tree.cell(lo, hi, 0);
    OverlapVolume {
        estimate: tree.inside + tree.boundary_mid_inside,
        lower: tree.inside,
        upper: tree.inside + tree.boundary,
    }
}
