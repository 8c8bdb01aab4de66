//! Unreachable targets and the workspace: why a target is out of reach (classified from
//! the closest point and the workspace extremes) and the extremes themselves (maximum
//! reach, highest and lowest gripper point), each by projected Newton on the solver's
//! model of the gripper point.

use super::solver::{Arm, X};
use super::{Closest, Envelope, IkError};
use nalgebra::{Matrix4, Vector3};

impl Arm<'_> {
    /// Classify why `target` is out of reach. Only the workspace extremes that can decide
    /// it are computed: e.g. the maximum reach matters only if the target is farther out
    /// than the closest point (which is reachable).
    pub(super) fn explain(&mut self, target: &Vector3<f64>, closest: Closest) -> IkError {
        let radius = target.xy().norm();
        let closest_radius = closest.position.xy().norm();
        if radius > closest_radius {
            let max_reach = self.extreme(Extreme::Reach);
            if radius > max_reach {
                return IkError::BeyondReach { radius, max_reach, closest };
            }
        }
        if target.z > closest.position.z {
            let max_height = self.extreme(Extreme::Highest);
            if target.z > max_height {
                return IkError::TooHigh { height: target.z, max_height, closest };
            }
        } else {
            let min_height = self.extreme(Extreme::Lowest);
            if target.z < min_height {
                return IkError::TooLow { height: target.z, min_height, closest };
            }
        }
        // The nearest reachable point lies mostly straight out from the axis (its radial
        // offset is most of the distance): the booms cannot fold back that close to the
        // column there.
        if closest_radius - radius > 0.7 * closest.distance {
            return IkError::TooCloseToColumn { radius, closest_radius, closest };
        }
        IkError::Unreachable { target: *target, closest }
    }

    /// All three workspace extremes.
    pub(super) fn envelope(&mut self) -> Envelope {
        Envelope {
            max_reach: self.extreme(Extreme::Reach),
            max_height: self.extreme(Extreme::Highest),
            min_height: self.extreme(Extreme::Lowest),
        }
    }

    /// One workspace extreme of the modelled gripper point (exact up to the outer
    /// iteration's tolerance, see [`Arm::modelled`]): with q1 = 0 the radius is x to
    /// within the square of the millimetre-size lateral offset, so `x`, `z` or `−z` is
    /// maximised over q2..q4 in the box, by projected Newton from the best point of a
    /// coarse grid. Returns the radius (m) or the height (m).
    fn extreme(&mut self, which: Extreme) -> f64 {
        let c = match which {
            Extreme::Reach => Vector3::x(),
            Extreme::Highest => Vector3::z(),
            Extreme::Lowest => -Vector3::z(),
        };
        let at = |lo: f64, hi: f64, k: usize, n: usize| lo + (hi - lo) * k as f64 / (n - 1) as f64;
        let mut best = (X::zeros(), f64::NEG_INFINITY);
        for i2 in 0..5 {
            for i3 in 0..5 {
                for i4 in 0..3 {
                    let x = X::new(
                        0.0,
                        at(self.lo[1], self.hi[1], i2, 5),
                        at(self.lo[2], self.hi[2], i3, 5),
                        at(self.lo[3], self.hi[3], i4, 3),
                    );
                    let value = c.dot(&self.modelled(&x).0);
                    if value > best.1 {
                        best = (x, value);
                    }
                }
            }
        }
        let x = self.maximise(&c, best.0);
        let p = self.modelled(&x).0;
        match which {
            Extreme::Reach => p.xy().norm(),
            Extreme::Highest | Extreme::Lowest => p.z,
        }
    }

    /// Projected Newton ascent of `c · g(x)` over q2..q4 inside the box (q1 held): the
    /// gradient is `Jᵀc`, the Hessian central differences of it; joints at a limit with the
    /// gradient pointing out are held; a gradient step where the Hessian is not negative
    /// definite; Armijo backtracking.
    fn maximise(&mut self, c: &Vector3<f64>, mut x: X) -> X {
        let (p, j) = self.modelled(&x);
        let mut value = c.dot(&p);
        let mut grad = j.transpose() * c;
        grad[0] = 0.0;
        for _ in 0..40 {
            let mask = self.free_mask(&x, &grad).component_mul(&X::new(0.0, 1.0, 1.0, 1.0));
            let g = grad.component_mul(&mask);
            if g.norm() < 1e-12 {
                break;
            }
            // Negative Hessian on the free joints (identity on the held ones).
            let mut neg_h = Matrix4::identity();
            const STEP: f64 = 1e-5;
            for k in (1..4).filter(|&k| mask[k] > 0.0) {
                let mut column = X::zeros();
                for sign in [1.0, -1.0] {
                    let mut y = x;
                    y[k] += sign * STEP;
                    let (_, jy) = self.modelled(&y);
                    column += (jy.transpose() * c) * (-sign / (2.0 * STEP));
                }
                for i in (1..4).filter(|&i| mask[i] > 0.0) {
                    neg_h[(i, k)] = column[i];
                }
            }
            let neg_h = (neg_h + neg_h.transpose()) * 0.5;
            let direction = neg_h.cholesky().map_or(g, |chol| chol.solve(&g));
            let mut t = 1.0;
            let mut moved = false;
            for _ in 0..30 {
                let y = self.clamp(&(x + direction * t));
                let (py, jy) = self.modelled(&y);
                let vy = c.dot(&py);
                if vy > value + 1e-4 * g.dot(&(y - x)) && vy > value {
                    let step = (y - x).norm();
                    (x, value, grad) = (y, vy, jy.transpose() * c);
                    grad[0] = 0.0;
                    moved = step > 1e-13;
                    break;
                }
                t *= 0.5;
            }
            if !moved {
                break;
            }
        }
        x
    }
}

/// Which workspace extreme [`Arm::extreme`] computes.
#[derive(Clone, Copy, Debug)]
enum Extreme {
    Reach,
    Highest,
    Lowest,
}
