//! The far-pair filter's certificate for a crane cylinder (main boom, jib) against an
//! obstacle cylinder (a tree), in SIMD lanes.
//!
//! Why it exists: a tree is a vertical cylinder with a tight bounding box, but a boom's
//! bounding box is loose (a long diagonal cylinder), so the boxes of a boom and a tree are
//! within the clearance in many configurations where the two are metres apart. Each such
//! configuration then ran the exact kinematics only for [`CollisionChecker::pair_far`]'s
//! capsule bound to skip the pair (≈ 2/3 of the exactly queried phases of the trees
//! scenario ran no pair query at all). This bound is that capsule bound moved into the
//! filter: the distance between the crane cylinder's axis segment and the obstacle's whole
//! axis *line*, less both radii, bounds the pair's distance from below (each cylinder lies
//! in the capsule of its axis, and the obstacle's axis segment is part of its line).
//!
//! Why the filter stays exact: a pair certified here has a true distance of at least
//! `threshold + MARGIN`; the exact query (`clearance_below`) would answer at least the
//! threshold for it (its routines are accurate far below the margin: closed-form axis
//! distances, separating-plane certificates at 1e-13 relative, GJK at ~5e-8 relative of
//! distances of a few metres), so it counts nothing, exactly as if the pair had been
//! skipped. The lanes' axis ends are within 1e-12 m of the exact ones (the filter's
//! placements, test `lane_boxes_are_the_exact_boxes`), the bound's own rounding ~1e-14 m:
//! both far below `MARGIN` (1e-6 m), which the caller's `reach` includes.
//!
//! [`CollisionChecker::pair_far`]: super::CollisionChecker

use super::lanes::L;
use crate::collision::LANES;
use nalgebra::Point3;

/// An obstacle cylinder's axis as an infinite line: a point on it, its unit direction, the
/// cylinder's radius; for a (nearly) vertical axis also the vertical line's trace in the
/// ground plane and a radius that covers the axis's tilt.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AxisLine {
    point: [f64; 3],
    dir: [f64; 3],
    radius: f64,
    vertical: Option<Vertical>,
}

/// A vertical line `(x, y)` and a radius around it that contains the cylinder.
#[derive(Clone, Copy, Debug)]
struct Vertical {
    x: f64,
    y: f64,
    radius: f64,
}

/// Largest horizontal offset (m) of an axis end from the vertical line through the axis's
/// midpoint for the axis to count as vertical (a tree's pose rotation leaves ~1e-15 m).
const VERTICAL_TILT: f64 = 1e-9;

impl AxisLine {
    /// The line through the axis ends `a`, `b` of a cylinder of radius `radius` (`None` for a
    /// degenerate axis or non-finite values).
    pub(crate) fn new(a: &Point3<f64>, b: &Point3<f64>, radius: f64) -> Option<AxisLine> {
        let d = (b - a).try_normalize(1e-9)?;
        let ok = a.iter().chain(b.iter()).all(|v| v.is_finite()) && radius.is_finite() && radius >= 0.0;
        if !ok {
            return None;
        }
        let (x, y) = (0.5 * (a.x + b.x), 0.5 * (a.y + b.y));
        let tilt = (a.x - x).hypot(a.y - y).max((b.x - x).hypot(b.y - y));
        // The cylinder lies within `radius` of its axis segment, whose points are within
        // `tilt` of the vertical line (plus rounding of the midpoint and the hypot).
        let vertical = (tilt <= VERTICAL_TILT).then_some(Vertical { x, y, radius: radius + tilt + 1e-12 });
        Some(AxisLine { point: [a.x, a.y, a.z], dir: [d.x, d.y, d.z], radius, vertical })
    }

    /// Per lane, 1 where a box (centre `c`, world directions `axes` of its local axes, half
    /// extents `half`) is separated from this cylinder by more than `reach`, else 0 (always
    /// 0 unless the axis is vertical). The separating plane is vertical, its normal `n`
    /// the horizontal direction from the line to the box's point closest to the line's
    /// point at the box centre's height (as `pair_far` picks it): along a horizontal `n`
    /// the cylinder spans `n·P ± r|n|` whatever its height, the box `n·c ± Σ hᵢ|n·aᵢ|`.
    /// Compared unnormalised: `n·c − Σ hᵢ|n·aᵢ| − n·P − r|n| > reach |n|` (false for
    /// `n = 0` and for NaN).
    #[inline(always)]
    pub(crate) fn far_from_box(&self, c: &[L; 3], axes: &[[L; 3]; 3], half: &[f64; 3], reach: f64) -> [u64; LANES] {
        let mut out = [0u64; LANES];
        let Some(v) = self.vertical else {
            return out;
        };
        for m in 0..LANES {
            // The line's point at the centre's height, relative to the centre.
            let (dx, dy) = (v.x - c[0][m], v.y - c[1][m]);
            // The box point closest to it: local coordinates clamped to the half extents.
            let (mut qx, mut qy) = (c[0][m], c[1][m]);
            for i in 0..3 {
                let l = axes[i][0][m] * dx + axes[i][1][m] * dy;
                let l = if l > half[i] { half[i] } else if l < -half[i] { -half[i] } else { l };
                qx += axes[i][0][m] * l;
                qy += axes[i][1][m] * l;
            }
            let (nx, ny) = (qx - v.x, qy - v.y);
            let mut extent = 0.0;
            for i in 0..3 {
                extent += half[i] * (nx * axes[i][0][m] + ny * axes[i][1][m]).abs();
            }
            let norm = (nx * nx + ny * ny).sqrt();
            let gap = nx * (c[0][m] - v.x) + ny * (c[1][m] - v.y) - extent - v.radius * norm;
            out[m] = u64::from(gap > reach * norm);
        }
        out
    }

    /// Per lane, 1 where the segment `a`–`b` (lanes) is farther than `reach` plus this
    /// cylinder's radius from the line, else 0 (also for a non-finite lane). The segment
    /// and the line are projected onto the plane normal to the line (which only shortens
    /// distances: the projected segment's distance to the line's trace point is the 3D
    /// segment–line distance), then the closest point of the projected segment to the
    /// trace point is its clamped projection.
    #[inline(always)]
    pub(crate) fn far_from_segment(&self, a: &[L; 3], b: &[L; 3], reach: f64) -> [u64; LANES] {
        let (p, u) = (&self.point, &self.dir);
        let limit = reach + self.radius;
        let limit2 = limit * limit;
        let mut pa = [[0.0; LANES]; 3];
        let mut pb = [[0.0; LANES]; 3];
        let mut ua = [0.0; LANES];
        let mut ub = [0.0; LANES];
        for k in 0..3 {
            for m in 0..LANES {
                ua[m] += (a[k][m] - p[k]) * u[k];
                ub[m] += (b[k][m] - p[k]) * u[k];
            }
        }
        let mut num = [0.0; LANES];
        let mut den = [0.0; LANES];
        for k in 0..3 {
            for m in 0..LANES {
                pa[k][m] = (a[k][m] - p[k]) - u[k] * ua[m];
                pb[k][m] = (b[k][m] - p[k]) - u[k] * ub[m];
                let d = pb[k][m] - pa[k][m];
                num[m] -= pa[k][m] * d;
                den[m] += d * d;
            }
        }
        let mut out = [0u64; LANES];
        for m in 0..LANES {
            // A segment (nearly) along the line: any of its points is within rounding of
            // the closest one.
            let den = if den[m] > f64::MIN_POSITIVE { den[m] } else { f64::MIN_POSITIVE };
            let t = num[m] / den;
            let t = if t > 0.0 { if t < 1.0 { t } else { 1.0 } } else { 0.0 };
            let mut dist2 = 0.0;
            for k in 0..3 {
                let w = pa[k][m] + t * (pb[k][m] - pa[k][m]);
                dist2 += w * w;
            }
            // `>` is false for NaN: such a lane is not certified.
            out[m] = u64::from(dist2 > limit2);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Brute-force distance of a segment to a segment (dense sampling of the first, exact
    /// projection onto the second), an upper bound of the true distance within the step.
    fn seg_seg(a: Vector3<f64>, b: Vector3<f64>, c: Vector3<f64>, d: Vector3<f64>) -> f64 {
        let mut best = f64::INFINITY;
        for i in 0..=4000 {
            let x = a + (b - a) * (i as f64 / 4000.0);
            let cd = d - c;
            let t = ((x - c).dot(&cd) / cd.norm_squared()).clamp(0.0, 1.0);
            best = best.min((x - (c + cd * t)).norm());
        }
        best
    }

    /// A certified segment is farther than the limit from the axis *segment* (so from the
    /// cylinder), over random segments around a vertical and a slanted axis; and the bound
    /// certifies most segments that are clearly far.
    #[test]
    fn certified_segments_are_far_from_the_axis() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for (a2, b2) in [
            (Point3::new(2.0, 3.0, 0.0), Point3::new(2.0, 3.0, 7.0)),
            (Point3::new(-1.0, 0.5, 0.2), Point3::new(1.0, 2.5, 4.0)),
        ] {
            let line = AxisLine::new(&a2, &b2, 0.5).unwrap();
            let (mut certified, mut clearly_far) = (0, 0);
            for _ in 0..4000 {
                let mut a = [[0.0; LANES]; 3];
                let mut b = [[0.0; LANES]; 3];
                for m in 0..LANES {
                    for k in 0..3 {
                        a[k][m] = rng.random_range(-3.0..8.0);
                        b[k][m] = a[k][m] + rng.random_range(-4.0..4.0);
                    }
                }
                let reach = 0.3;
                let far = line.far_from_segment(&a, &b, reach);
                for m in 0..LANES {
                    let va = Vector3::new(a[0][m], a[1][m], a[2][m]);
                    let vb = Vector3::new(b[0][m], b[1][m], b[2][m]);
                    // The distance to the infinite line (sampled finely along a long
                    // stretch of it) is what the bound claims.
                    let (c, d) = (a2.coords + (a2 - b2) * 10.0, b2.coords + (b2 - a2) * 10.0);
                    let dist = seg_seg(va, vb, c, d);
                    if far[m] == 1 {
                        certified += 1;
                        // Sampling is within 1e-3 of the true distance from above.
                        assert!(dist > reach + 0.5 - 1e-3 * (vb - va).norm(), "{va} {vb}: {dist}");
                        let to_axis = seg_seg(va, vb, a2.coords, b2.coords);
                        assert!(to_axis + 1e-3 > dist);
                    } else if dist > reach + 0.5 + 1e-2 {
                        clearly_far += 1;
                    }
                }
            }
            assert!(certified > 1000, "certified {certified}");
            assert_eq!(clearly_far, 0, "a segment clearly far was not certified");
        }
    }

    /// A box certified far from a vertical cylinder is (by a brute-force distance to its
    /// axis less the radius), over random rotated boxes around a tree; many are certified;
    /// a slanted axis certifies nothing.
    #[test]
    fn certified_boxes_are_far_from_a_vertical_cylinder() {
        use crate::scene::ObstacleShape;
        use nalgebra::{Isometry3, Rotation3, Translation3, Unit, UnitQuaternion};
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let (a2, b2) = (Point3::new(2.0, 3.0, 0.0), Point3::new(2.0, 3.0, 7.0));
        let line = AxisLine::new(&a2, &b2, 0.5).unwrap();
        let slanted = AxisLine::new(&a2, &Point3::new(2.1, 3.0, 7.0), 0.5).unwrap();
        let half = [0.6, 0.3, 0.45];
        let reach = 0.01;
        let tree = Isometry3::from_parts(
            Translation3::new(2.0, 3.0, 3.5),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        );
        let (mut certified, mut missed) = (0, 0);
        for _ in 0..3000 {
            let mut c = [[0.0; LANES]; 3];
            let mut axes = [[[0.0; LANES]; 3]; 3];
            let mut boxes = Vec::new();
            for m in 0..LANES {
                let centre = Vector3::new(rng.random_range(0.0..4.0), rng.random_range(1.0..5.0), rng.random_range(-1.0..8.0));
                let axis = Unit::new_normalize(Vector3::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5));
                let rot = Rotation3::from_axis_angle(&axis, rng.random_range(-3.0..3.0));
                let cols = [0, 1, 2].map(|i| rot.matrix().column(i).into_owned());
                for k in 0..3 {
                    c[k][m] = centre[k];
                    for i in 0..3 {
                        axes[i][k][m] = cols[i][k];
                    }
                }
                boxes.push((centre, rot));
            }
            let far = line.far_from_box(&c, &axes, &half, reach);
            assert_eq!(slanted.far_from_box(&c, &axes, &half, reach), [0; LANES]);
            for m in 0..LANES {
                let (centre, rot) = &boxes[m];
                let d = crate::collision::shape_signed_distance(
                    &ObstacleShape::Box { half_extents: Vector3::from(half) },
                    &Isometry3::from_parts(Translation3::from(*centre), UnitQuaternion::from_rotation_matrix(rot)),
                    &ObstacleShape::Cylinder { radius: 0.5, half_height: 3.5 },
                    &tree,
                )
                .unwrap()
                .distance;
                if far[m] == 1 {
                    certified += 1;
                    assert!(d > reach - 1e-9, "{centre}: {d}");
                } else if d > reach + 0.2 && centre.z > -0.5 && centre.z < 7.5 {
                    missed += 1;
                }
            }
        }
        assert!(certified > 2000, "certified {certified}");
        // Boxes beside the tree and clearly apart are certified but for a few corner cases
        // (the direction from the line is not the best separating one).
        assert!(missed * 20 < certified, "missed {missed} of {certified}");
    }

    /// Degenerate and non-finite lanes are not certified (or certified only when far).
    #[test]
    fn degenerate_lanes() {
        let line = AxisLine::new(&Point3::new(0.0, 0.0, 0.0), &Point3::new(0.0, 0.0, 7.0), 0.5).unwrap();
        let mut a = [[0.0; LANES]; 3];
        let mut b = [[0.0; LANES]; 3];
        // lane 0: a point segment 2 m away; lane 1: NaN; lane 2: along the axis; lane 3: a
        // point segment 0.6 m away.
        a[0][0] = 2.0;
        b[0][0] = 2.0;
        a[0][1] = f64::NAN;
        b[2][2] = 3.0;
        a[1][3] = 0.6;
        b[1][3] = 0.6;
        let far = line.far_from_segment(&a, &b, 0.01);
        assert_eq!(far, [1, 0, 0, 1]);
        let far = line.far_from_segment(&a, &b, 0.2);
        assert_eq!(far, [1, 0, 0, 0]);
        assert!(AxisLine::new(&Point3::origin(), &Point3::origin(), 0.5).is_none());
    }
}
