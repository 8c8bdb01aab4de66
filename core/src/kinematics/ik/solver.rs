//! The IK solver: the plumb model of the gripper point with its equilibrium offset, the
//! outer iteration on the exact kinematics, and the inner problem (projected
//! Levenberg–Marquardt to reach the target, then descent along the self-motion towards the
//! preferred posture); see the [module docs](super) for the method.

use super::IkError;
use crate::kinematics::{forward_kinematics, gripper_jacobian, gripper_position, hanging_equilibrium};
use crate::model::{ActuatedVector, Data, JointVector, Model, assemble};
use nalgebra::{Matrix3, Matrix3x4, Matrix4, Vector3, Vector4};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Distance at which the inner (plumb) problem counts as solved, m.
const INNER_TOL: f64 = 1e-10;
/// Distance at which the outer (exact) iteration stops, m.
const OUTER_TOL: f64 = 1e-9;
/// Most outer rounds (equilibrium solves).
const MAX_OUTER: usize = 8;
/// Most Levenberg–Marquardt iterations per start (a reachable target takes about 5–20;
/// more means crawling towards a closest point that the warm-started outer rounds refine).
const MAX_LM: usize = 60;
/// Relative cost gain per step below which a start counts as settled at a closest point
/// during the multi-start search (the best one is then refined to full precision).
const SETTLED_GAIN: f64 = 1e-6;
/// The same for the extra starts tried once a solution is known.
const MAX_LM_ALTERNATIVE: usize = 25;
/// Most accepted descent steps along the self-motion.
const MAX_PREFER: usize = 60;
/// The self-motion descent stops when its step is below this, in units of the joint
/// ranges (1e-9 of a range is ~1e-9 rad or m: far below anything that matters).
const PREFER_TOL: f64 = 1e-9;
/// Most Gauss–Newton corrections back onto the self-motion manifold per trial step.
const MAX_CORRECT: usize = 8;
/// Targets farther than this from the world origin (m) are pulled in along their
/// direction for the closest-point search, to keep the arithmetic well scaled; the
/// closest point of such a target is the same for all practical purposes.
const FAR_AWAY: f64 = 1e4;
/// Within this horizontal distance of the slewing axis (m) the booms may also reach the
/// target over the top, from the opposite azimuth.
const OVER_THE_TOP: f64 = 0.3;

/// Joint values q1..q4 (rad, m for q4).
pub(super) type X = Vector4<f64>;

/// Solver state for one query: the model, one scratch `Data`, the bounds and the
/// preference metric of q1..q4.
pub(super) struct Arm<'m> {
    model: &'m Model,
    data: Data,
    q7: f64,
    pub(super) lo: X,
    pub(super) hi: X,
    /// Preference weights `1 / range_i²`.
    w: X,
    /// Offset of the equilibrium gripper point from the plumb one, in the slewing frame
    /// (world rotated by q1), m; see [`Arm::modelled`].
    offset: Vector3<f64>,
    pub(super) evaluations: usize,
    pub(super) equilibrium_solves: usize,
}

impl<'m> Arm<'m> {
    pub(super) fn new(model: &'m Model, q7: f64) -> Self {
        let l = &model.limits;
        let lo = X::new(l.position_lower[0], l.position_lower[1], l.position_lower[2], l.position_lower[3]);
        let hi = X::new(l.position_upper[0], l.position_upper[1], l.position_upper[2], l.position_upper[3]);
        // A degenerate (zero-width) range would give an infinite weight; 1e-6 keeps the
        // metric finite and still pins such a joint.
        let w = (hi - lo).map(|r| 1.0 / r.max(1e-6).powi(2));
        let offset = Vector3::zeros();
        Arm { model, data: Data::new(model), q7, lo, hi, w, offset, evaluations: 0, equilibrium_solves: 0 }
    }

    pub(super) fn actuated(&self, x: &X) -> ActuatedVector {
        ActuatedVector::new(x[0], x[1], x[2], x[3], self.q7)
    }

    pub(super) fn clamp(&self, x: &X) -> X {
        X::from_fn(|i, _| x[i].clamp(self.lo[i], self.hi[i]))
    }

    fn preference(&self, x: &X, pref: &X) -> f64 {
        0.5 * (x - pref).component_mul(&(x - pref)).dot(&self.w)
    }

    /// Plumb-model configuration: the grapple hanging straight down.
    fn plumb_configuration(&self, x: &X) -> JointVector {
        assemble(&self.actuated(x), FRAC_PI_2 - x[1] - x[2], FRAC_PI_2)
    }

    /// Gripper point of the plumb model (world, m) and its Jacobian w.r.t. q1..q4 by the
    /// chain rule through q5 = π/2 − q2 − q3 (q6 is constant, q7 moves the point not at all).
    fn plumb(&mut self, x: &X) -> (Vector3<f64>, Matrix3x4<f64>) {
        self.evaluations += 1;
        let q = self.plumb_configuration(x);
        forward_kinematics(self.model, &mut self.data, &q);
        let p = gripper_position(self.model, &self.data);
        let j7 = gripper_jacobian(self.model, &self.data);
        let c5 = j7.column(4);
        let j = Matrix3x4::from_columns(&[
            j7.column(0).into_owned(),
            j7.column(1) - c5,
            j7.column(2) - c5,
            j7.column(3).into_owned(),
        ]);
        (p, j)
    }

    /// The model the inner problem solves: plumb gripper point plus [`Arm::offset`]
    /// turned with q1 (world, m), and its Jacobian.
    ///
    /// Why this is (nearly) exact: in the plumb pose the grapple's orientation relative to
    /// gravity is the same for every boom posture up to the slew angle, so the equilibrium's
    /// deviation from plumb, and with it the offset in the slewing frame, depends on q7
    /// alone. The outer iteration does not rely on this; it only makes it converge in one
    /// round.
    pub(super) fn modelled(&mut self, x: &X) -> (Vector3<f64>, Matrix3x4<f64>) {
        let (p, mut j) = self.plumb(x);
        let offset = slew(x[0]) * self.offset;
        let mut c1 = j.column_mut(0);
        c1 += Vector3::z().cross(&offset);
        (p + offset, j)
    }

    /// Set [`Arm::offset`] from the exact gripper point `exact` at `x`.
    pub(super) fn calibrate(&mut self, x: &X, exact: &Vector3<f64>) {
        let (plumb, _) = self.plumb(x);
        self.offset = slew(-x[0]) * (exact - plumb);
    }

    /// Gripper point with the grapple at its static equilibrium, and the full configuration.
    pub(super) fn exact(&mut self, x: &X) -> (Vector3<f64>, JointVector) {
        self.equilibrium_solves += 1;
        let qa = self.actuated(x);
        let eq = hanging_equilibrium(self.model, &qa);
        let q = assemble(&qa, eq.q5, eq.q6);
        forward_kinematics(self.model, &mut self.data, &q);
        (gripper_position(self.model, &self.data), q)
    }

    /// Target used for solving, preferred posture and the ordered list of starts.
    pub(super) fn prepare(
        &self,
        target: &Vector3<f64>,
        seed: Option<&ActuatedVector>,
    ) -> (Vector3<f64>, X, Vec<X>) {
        let norm = target.norm();
        let solve_target = if norm > FAR_AWAY { target * (FAR_AWAY / norm) } else { *target };
        let azimuth = solve_target.y.atan2(solve_target.x);
        // The turn of q1 nearest the reference that lies inside the limits (the principal
        // azimuth always does: the q1 range is wider than ±π).
        let turn = |reference: f64, angle: f64| -> f64 {
            [angle - TAU, angle, angle + TAU, angle - 2.0 * TAU, angle + 2.0 * TAU]
                .into_iter()
                .filter(|c| (self.lo[0]..=self.hi[0]).contains(c))
                .fold(None, |best: Option<f64>, c| match best {
                    Some(b) if (b - reference).abs() <= (c - reference).abs() => Some(b),
                    _ => Some(c),
                })
                .unwrap_or_else(|| angle.clamp(self.lo[0], self.hi[0]))
        };
        let mid = (self.lo + self.hi) * 0.5;
        let pref = match seed {
            Some(s) => self.clamp(&X::new(s[0], s[1], s[2], s[3])),
            None => X::new(turn(0.0, azimuth), mid[1], mid[2], mid[3]),
        };
        let q1 = turn(pref[0], azimuth);
        let mut start = pref;
        start[0] = q1;
        // Fixed grid over q2, q3, q4 (fractions of their ranges), nearest to the
        // preference first; the sort is stable, so the order is deterministic.
        let mut grid: Vec<X> = Vec::with_capacity(18);
        for f2 in [0.15, 0.5, 0.85] {
            for f3 in [0.15, 0.5, 0.85] {
                for f4 in [0.2, 0.8] {
                    let at = |i: usize, f: f64| self.lo[i] + f * (self.hi[i] - self.lo[i]);
                    grid.push(X::new(q1, at(1, f2), at(2, f3), at(3, f4)));
                }
            }
        }
        grid.sort_by(|a, b| self.preference(a, &start).total_cmp(&self.preference(b, &start)));
        let mut starts = vec![start];
        starts.extend(grid);
        let primary = starts.len();
        let also_from = |q1_other: f64, starts: &mut Vec<X>| {
            let copies: Vec<X> =
                starts[..primary].iter().map(|s| X::new(q1_other, s[1], s[2], s[3])).collect();
            starts.extend(copies);
        };
        // Right at a q1 limit the lateral millimetres of the equilibrium offset may need
        // q1 a hair beyond it: then the other turn, if there is one, reaches the target.
        let other_turn = turn(q1 - q1.signum() * TAU, azimuth);
        if (q1 - self.lo[0]).min(self.hi[0] - q1) < 0.05 && other_turn != q1 {
            also_from(other_turn, &mut starts);
        }
        if solve_target.xy().norm() < OVER_THE_TOP {
            also_from(turn(q1, azimuth + PI), &mut starts);
        }
        (solve_target, pref, starts)
    }

    /// Outer iteration on the exact kinematics. Returns the joints, the exact gripper
    /// point and the full configuration (closest point if the target is out of reach).
    pub(super) fn solve(
        &mut self,
        target: &Vector3<f64>,
        pref: &X,
        starts: &[X],
    ) -> Result<(X, Vector3<f64>, JointVector), IkError> {
        // Offset at the first start (which, by the argument in [`Arm::modelled`], is the
        // offset everywhere for this rotator angle).
        let first = starts.first().copied().unwrap_or_else(|| (self.lo + self.hi) * 0.5);
        let (exact, _) = self.exact(&first);
        self.calibrate(&first, &exact);
        let mut x = self.inner(target, pref, starts);
        let (mut gripper, mut q) = self.exact(&x);
        let mut error = (gripper - target).norm();
        for _ in 1..MAX_OUTER {
            if error < OUTER_TOL {
                break;
            }
            let offset = self.offset;
            self.calibrate(&x, &gripper);
            if (self.offset - offset).norm() < 1e-12 {
                break; // the inner model is unchanged: another round would repeat it
            }
            let x_new = self.inner(target, pref, std::slice::from_ref(&x));
            let (g_new, q_new) = self.exact(&x_new);
            let e_new = (g_new - target).norm();
            // Out of reach the error settles at the closest distance; stop when it does.
            let settled = e_new >= error - 1e-12;
            if e_new <= error {
                (x, gripper, q, error) = (x_new, g_new, q_new, e_new);
            }
            if settled {
                break;
            }
        }
        if !(error.is_finite() && x.iter().all(|v| v.is_finite())) {
            return Err(IkError::Numerical { reason: "non-finite gripper position" });
        }
        Ok((x, gripper, q))
    }

    /// Inner problem on the modelled kinematics: reach `target` from the first start that
    /// can, then move along the self-motion towards `pref`. Out of reach: the closest point
    /// over all starts.
    ///
    /// A joint limit can cut the self-motion manifold into pieces, and the descent then
    /// stops at the limit although another piece comes nearer `pref`. So if the first
    /// solution holds one of q2..q4 at a limit, the remaining starts are tried as well and
    /// the solution with the lowest preference cost wins (ties: the earlier start).
    fn inner(&mut self, target: &Vector3<f64>, pref: &X, starts: &[X]) -> X {
        let mut closest: Option<(X, f64)> = None;
        let mut solved: Option<(X, f64)> = None;
        for start in starts {
            // Once a solution is known, a start only matters if it gets there quickly.
            let iterations = if solved.is_some() { MAX_LM_ALTERNATIVE } else { MAX_LM };
            // Stop a start early when it settles away from the target: comparing the
            // closest points of the starts needs no more precision; the winner is refined.
            let (x, err) = self.reach(start, target, iterations, SETTLED_GAIN);
            if err < INNER_TOL {
                let x = self.prefer(x, target, pref);
                let h = self.preference(&x, pref);
                if solved.is_none_or(|(_, best)| h < best - 1e-12) {
                    solved = Some((x, h));
                }
                if !self.at_limit(&x) {
                    break;
                }
            } else if solved.is_none() && closest.is_none_or(|(_, e)| err < e) {
                closest = Some((x, err));
            }
        }
        match (solved, closest) {
            (Some((x, _)), _) => x,
            (None, Some((x, _))) => {
                let (x, err) = self.reach(&x, target, MAX_LM, 0.0);
                if err < INNER_TOL { self.prefer(x, target, pref) } else { x }
            }
            (None, None) => starts.first().copied().unwrap_or_else(|| (self.lo + self.hi) * 0.5),
        }
    }

    /// Whether one of q2, q3, q4 sits at a position limit.
    fn at_limit(&self, x: &X) -> bool {
        (1..4).any(|i| {
            let eps = 1e-9 * (self.hi[i] - self.lo[i]);
            x[i] <= self.lo[i] + eps || x[i] >= self.hi[i] - eps
        })
    }

    /// Joints of `x` that sit at a limit with `dir` pointing outwards are held (mask 0).
    pub(super) fn free_mask(&self, x: &X, dir: &X) -> X {
        X::from_fn(|i, _| {
            let eps = 1e-12 * (self.hi[i] - self.lo[i]).max(1.0);
            let held =
                (x[i] <= self.lo[i] + eps && dir[i] < 0.0) || (x[i] >= self.hi[i] - eps && dir[i] > 0.0);
            if held { 0.0 } else { 1.0 }
        })
    }

    /// Projected Levenberg–Marquardt for `min |g(x) − target|²` inside the box, `g` the
    /// [modelled](Arm::modelled) gripper point; at most `iterations` steps, and stops when
    /// an accepted step gains less than `settled` times the remaining cost. Returns the
    /// final joints and distance.
    fn reach(&mut self, start: &X, target: &Vector3<f64>, iterations: usize, settled: f64) -> (X, f64) {
        let mut x = self.clamp(start);
        let (f, mut j) = self.modelled(&x);
        let mut e = target - f;
        let mut cost = e.norm_squared();
        // Damping in the preference metric, normalised so that λ = 1 is comparable to JᵀJ.
        let w_max = self.w.max();
        let metric = Matrix4::from_diagonal(&(self.w / w_max));
        let mut lambda = 1e-3;
        'outer: for _ in 0..iterations {
            if cost.sqrt() < INNER_TOL {
                break;
            }
            let descent = j.transpose() * e;
            let mask = self.free_mask(&x, &descent);
            let jf = j * Matrix4::from_diagonal(&mask);
            let g = descent.component_mul(&mask);
            if g.norm() <= 1e-15 * (1.0 + cost.sqrt()) {
                break; // stationary on the box: a closest point
            }
            let h = jf.transpose() * jf;
            let scale = h.diagonal().max().max(1e-12);
            loop {
                let a = h + metric * (lambda * scale);
                let Some(chol) = a.cholesky() else {
                    lambda *= 10.0;
                    if lambda > 1e12 {
                        break 'outer;
                    }
                    continue;
                };
                let step = chol.solve(&g);
                let x_new = self.clamp(&(x + step));
                let (f_new, j_new) = self.modelled(&x_new);
                let e_new = target - f_new;
                let cost_new = e_new.norm_squared();
                if cost_new < cost {
                    let moved = (x_new - x).norm();
                    let gain = cost - cost_new;
                    (x, j, e, cost) = (x_new, j_new, e_new, cost_new);
                    lambda = (lambda / 3.0).max(1e-12);
                    if moved < 1e-13 || gain <= settled.max(1e-15) * cost {
                        break 'outer; // converged (to a closest point if out of reach)
                    }
                    break;
                }
                lambda *= 4.0;
                if lambda > 1e12 {
                    break 'outer;
                }
            }
        }
        (x, cost.sqrt())
    }

    /// Tangent step of the self-motion for the free joints (`mask`), in the preference
    /// metric: the component of `v` that moves the gripper point not at all to first
    /// order, i.e. `v − W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹J v` restricted to the free joints.
    fn tangent(&self, j: &Matrix3x4<f64>, mask: &X, v: &X) -> X {
        let winv = Matrix4::from_diagonal(&self.w.map(|w| 1.0 / w).component_mul(mask));
        let jf = j * Matrix4::from_diagonal(mask);
        let vf = v.component_mul(mask);
        let a = jf * winv * jf.transpose();
        match regularised_inverse(&a) {
            Some(ainv) => vf - winv * jf.transpose() * (ainv * (jf * vf)),
            None => X::zeros(),
        }
    }

    /// Move along the self-motion manifold `g(x) = target` towards `pref`.
    ///
    /// The tangent step `d` would be exact if the manifold were flat; its curvature makes
    /// `h` along the manifold stiffer or softer than the metric, so the step is scaled by a
    /// secant estimate `c` of that stiffness (1-D quasi-Newton: superlinear instead of
    /// linear convergence).
    fn prefer(&mut self, mut x: X, target: &Vector3<f64>, pref: &X) -> X {
        let (_, mut j) = self.modelled(&x);
        let mut h = self.preference(&x, pref);
        let mut stiffness = 1.0;
        // Last accepted step if it was a clean one (nothing clamped, same active set),
        // with the tangent step before it: the secant pair.
        let mut previous: Option<(X, X, X)> = None; // (step, tangent step before, mask)
        for _ in 0..MAX_PREFER {
            let v = pref - x;
            let mut mask = X::repeat(1.0);
            let mut d = self.tangent(&j, &mask, &v);
            for _ in 0..4 {
                let m = self.free_mask(&x, &d).component_mul(&mask);
                if m == mask {
                    break;
                }
                mask = m;
                d = self.tangent(&j, &mask, &v);
            }
            // Three joints for three equations: no self-motion left (the regularised
            // projection would only return rounding noise).
            if mask.sum() < 3.5 {
                break;
            }
            let d2 = self.metric_norm2(&d);
            if d2 < PREFER_TOL * PREFER_TOL {
                break;
            }
            if let Some((s, d_before, _)) =
                previous.filter(|(s, _, m)| *m == mask && self.metric_norm2(s) > 1e-14)
            {
                // Along the curve d ≈ −c·(position) + const, so Δd ≈ −c·s.
                let c = -(d - d_before).component_mul(&self.w).dot(&s) / self.metric_norm2(&s);
                stiffness = if c.is_finite() && c > 0.0 { c.clamp(0.05, 20.0) } else { 1.0 };
            }
            let mut alpha = 1.0 / stiffness;
            let mut accepted = false;
            for _ in 0..10 {
                let unclamped = x + d * alpha;
                let trial = self.clamp(&unclamped);
                // A joint the step pushed into a limit stays there while the others
                // correct (otherwise the corrections pull it back inside and the descent
                // only creeps towards the limit).
                let free = X::from_fn(|i, _| if trial[i] == unclamped[i] { 1.0 } else { 0.0 });
                if let Some((y, jy)) = self.correct(trial, target, &free) {
                    let hy = self.preference(&y, pref);
                    // Armijo: a real decrease, not correction noise.
                    if hy <= h - 1e-4 * alpha * d2 {
                        let clean = free == X::repeat(1.0);
                        previous = clean.then_some((y - x, d, mask));
                        (x, j, h) = (y, jy, hy);
                        accepted = true;
                        break;
                    }
                }
                alpha *= 0.5;
            }
            if !accepted {
                break;
            }
        }
        x
    }

    /// Squared norm in the preference metric.
    fn metric_norm2(&self, v: &X) -> f64 {
        v.component_mul(v).dot(&self.w)
    }

    /// Minimum-norm Gauss–Newton corrections (preference metric) of the joints in `free`
    /// back onto the manifold, inside the box. `None` if it does not get there.
    fn correct(&mut self, mut y: X, target: &Vector3<f64>, free: &X) -> Option<(X, Matrix3x4<f64>)> {
        for _ in 0..MAX_CORRECT {
            let (f, j) = self.modelled(&y);
            let e = target - f;
            if e.norm() < INNER_TOL {
                return Some((y, j));
            }
            let mut mask = *free;
            let mut step = X::zeros();
            for _ in 0..4 {
                let winv = Matrix4::from_diagonal(&self.w.map(|w| 1.0 / w).component_mul(&mask));
                let jf = j * Matrix4::from_diagonal(&mask);
                let ainv = regularised_inverse(&(jf * winv * jf.transpose()))?;
                step = winv * jf.transpose() * (ainv * e);
                let m = self.free_mask(&y, &step).component_mul(&mask);
                if m == mask {
                    break;
                }
                mask = m;
            }
            y = self.clamp(&(y + step));
        }
        let (f, j) = self.modelled(&y);
        ((target - f).norm() < INNER_TOL).then_some((y, j))
    }
}

/// Rotation about the (vertical) slewing axis by `angle`, rad.
fn slew(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Inverse of a symmetric positive semi-definite 3×3 matrix, slightly regularised so that
/// a rank-deficient one (a singular arm posture, or fewer than three free joints) still
/// gives a bounded, damped answer. `None` if it is not finite.
fn regularised_inverse(a: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let mu = 1e-12 * a.trace().max(1e-300);
    (a + Matrix3::identity() * mu).cholesky().map(|c| c.inverse()).filter(|m| m.iter().all(|v| v.is_finite()))
}
