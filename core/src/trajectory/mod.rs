//! Via-point trajectories (thesis §2.1, the VP-STO construction).
//!
//! A trajectory of `D` joints is a clamped cubic spline in the phase `s = t/T ∈ [0, 1]`
//! through `N` knots equally spaced in `s` (`s_i = i/(N−1)`): the start, `N−2` free
//! via-points and the goal, with zero phase velocity at both ends and continuous
//! acceleration at the interior knots. Everything is linear in the knot values, so the
//! position, phase velocity `q'(s)` and phase acceleration `q''(s)` at given phases are
//! fixed matrices times the knots ([`SplineBasis`]). In time, `q̇ = q'/T` and
//! `q̈ = q''/T²`, so the shortest duration that keeps symmetric velocity and acceleration
//! limits at a set of phases is, per point and joint, the closed form
//! `T ≥ |q'|/v_max`, `T ≥ sqrt(|q''|/a_max)` — take the maximum ([`min_duration`]).
//!
//! [`MinAccelerationPrior`] is the Gaussian prior over the free via-points that favours
//! small phase accelerations (the reference implementation's smoothing prior); VP-STO
//! searches in its whitened coordinates.
//!
//! For the crane, [`crane_trajectory`] samples a 5-joint spline over the actuated joints
//! `[q1 q2 q3 q4 q7]` densely into a [`Trajectory`] of all 7 joints, with the grapple at its
//! hanging value ([`HangingOffset`]).

mod sampled;

pub use sampled::Trajectory;

use crate::kinematics::hanging_equilibrium;
use crate::model::{ActuatedVector, JointVector, Limits, Model, NA, assemble};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::{FRAC_PI_2, PI};

/// Hermite basis values on one segment at local parameter `t ∈ [0, 1]`, for
/// `(p_i, h·v_i, p_{i+1}, h·v_{i+1})`: value, first and second derivative in `t`.
fn hermite(t: f64) -> ([f64; 4], [f64; 4], [f64; 4]) {
    let t2 = t * t;
    let t3 = t2 * t;
    (
        [2.0 * t3 - 3.0 * t2 + 1.0, t3 - 2.0 * t2 + t, -2.0 * t3 + 3.0 * t2, t3 - t2],
        [6.0 * t2 - 6.0 * t, 3.0 * t2 - 4.0 * t + 1.0, -6.0 * t2 + 6.0 * t, 3.0 * t2 - 2.0 * t],
        [12.0 * t - 6.0, 6.0 * t - 4.0, -12.0 * t + 6.0, 6.0 * t - 2.0],
    )
}

/// Phase velocities at the knots of the clamped spline through `knots` (equal spacing
/// `h = 1/(N−1)`, zero end velocities): the tridiagonal C² system
/// `v_{i−1} + 4 v_i + v_{i+1} = 3 (p_{i+1} − p_{i−1}) / h`, solved by the Thomas algorithm.
pub fn knot_velocities(knots: &[f64]) -> Vec<f64> {
    let n = knots.len();
    assert!(n >= 2, "a spline needs at least two knots");
    let mut v = vec![0.0; n];
    if n == 2 {
        return v;
    }
    let h = 1.0 / (n - 1) as f64;
    let m = n - 2;
    let mut c = vec![0.0; m];
    let mut d = vec![0.0; m];
    for i in 0..m {
        let rhs = 3.0 * (knots[i + 2] - knots[i]) / h;
        let (ci, di) = if i == 0 {
            (1.0 / 4.0, rhs / 4.0)
        } else {
            let denom = 4.0 - c[i - 1];
            (1.0 / denom, (rhs - d[i - 1]) / denom)
        };
        c[i] = ci;
        d[i] = di;
    }
    for i in (0..m).rev() {
        v[i + 1] = if i + 1 < m { d[i] - c[i] * v[i + 2] } else { d[i] };
    }
    v
}

/// Position, phase velocity and phase acceleration at phase `s` (clamped to [0, 1]) of the
/// clamped spline through `knots` whose knot velocities are `vel` ([`knot_velocities`]).
pub fn eval_scalar(knots: &[f64], vel: &[f64], s: f64) -> (f64, f64, f64) {
    let n = knots.len();
    let h = 1.0 / (n - 1) as f64;
    let x = s.clamp(0.0, 1.0) * (n - 1) as f64;
    let i = (x.floor() as usize).min(n - 2);
    let t = x - i as f64;
    let (b, db, ddb) = hermite(t);
    let w = [knots[i], h * vel[i], knots[i + 1], h * vel[i + 1]];
    let dot = |c: [f64; 4]| c.iter().zip(w).map(|(a, b)| a * b).sum::<f64>();
    (dot(b), dot(db) / h, dot(ddb) / (h * h))
}

/// `K` phases equally spaced over [0, 1], both ends included (`K ≥ 2`).
pub fn uniform_phases(k: usize) -> Vec<f64> {
    assert!(k >= 2, "need at least two phases");
    (0..k).map(|i| i as f64 / (k - 1) as f64).collect()
}

/// Position, phase-velocity and phase-acceleration basis of the clamped spline with
/// `n_knots` knots at given phases: `q(s_k) = Σ_i pos[(k, i)] p_i` for knot values `p_i`
/// (column 0 = start, column `N−1` = goal, the rest the free via-points), likewise
/// `q'(s_k)` with `vel` and `q''(s_k)` with `acc`. The same for every joint.
#[derive(Clone, Debug, PartialEq)]
pub struct SplineBasis {
    pub n_knots: usize,
    pub phases: Vec<f64>,
    /// K × N.
    pub pos: DMatrix<f64>,
    /// K × N, d/ds.
    pub vel: DMatrix<f64>,
    /// K × N, d²/ds².
    pub acc: DMatrix<f64>,
}

impl SplineBasis {
    pub fn new(n_knots: usize, phases: &[f64]) -> Self {
        assert!(n_knots >= 2, "a spline needs at least two knots");
        let k = phases.len();
        let (mut pos, mut vel, mut acc) =
            (DMatrix::zeros(k, n_knots), DMatrix::zeros(k, n_knots), DMatrix::zeros(k, n_knots));
        let mut unit = vec![0.0; n_knots];
        for j in 0..n_knots {
            unit.iter_mut().for_each(|u| *u = 0.0);
            unit[j] = 1.0;
            let v = knot_velocities(&unit);
            for (r, &s) in phases.iter().enumerate() {
                let (a, b, c) = eval_scalar(&unit, &v, s);
                pos[(r, j)] = a;
                vel[(r, j)] = b;
                acc[(r, j)] = c;
            }
        }
        SplineBasis { n_knots, phases: phases.to_vec(), pos, vel, acc }
    }

    /// Basis at `k` uniformly spaced phases (s = 0 and s = 1 included).
    pub fn uniform(n_knots: usize, k: usize) -> Self {
        Self::new(n_knots, &uniform_phases(k))
    }

    /// Number of phases K.
    pub fn len(&self) -> usize {
        self.phases.len()
    }

    pub fn is_empty(&self) -> bool {
        self.phases.is_empty()
    }
}

/// A clamped cubic spline of `D` joints through `N` knots (rows of `knots`, N × D).
#[derive(Clone, Debug, PartialEq)]
pub struct Spline {
    /// N × D knot values: row 0 start, row N−1 goal.
    pub knots: DMatrix<f64>,
    /// N × D phase velocities at the knots (zero in rows 0 and N−1).
    pub knot_vel: DMatrix<f64>,
}

impl Spline {
    pub fn new(knots: DMatrix<f64>) -> Self {
        let mut knot_vel = DMatrix::zeros(knots.nrows(), knots.ncols());
        for j in 0..knots.ncols() {
            knot_vel.column_mut(j).copy_from_slice(&knot_velocities(knots.column(j).as_slice()));
        }
        Spline { knots, knot_vel }
    }

    /// Spline through `start`, the via-points (`via[i][j]`: via-point i, joint j) and `goal`.
    pub fn through(start: &[f64], via: &[Vec<f64>], goal: &[f64]) -> Self {
        let d = start.len();
        let n = via.len() + 2;
        let knots = DMatrix::from_fn(n, d, |i, j| {
            if i == 0 {
                start[j]
            } else if i == n - 1 {
                goal[j]
            } else {
                via[i - 1][j]
            }
        });
        Self::new(knots)
    }

    pub fn dof(&self) -> usize {
        self.knots.ncols()
    }

    /// Joint `j`'s entry of [`Self::eval`], without its vectors.
    pub fn eval_joint(&self, j: usize, s: f64) -> (f64, f64, f64) {
        // Columns of the column-major matrices are contiguous: no copies.
        eval_scalar(self.knots.column(j).as_slice(), self.knot_vel.column(j).as_slice(), s)
    }

    /// Position, phase velocity and phase acceleration at phase `s`.
    pub fn eval(&self, s: f64) -> (DVector<f64>, DVector<f64>, DVector<f64>) {
        let d = self.dof();
        let (mut q, mut dq, mut ddq) = (DVector::zeros(d), DVector::zeros(d), DVector::zeros(d));
        for j in 0..d {
            let (a, b, c) = self.eval_joint(j, s);
            q[j] = a;
            dq[j] = b;
            ddq[j] = c;
        }
        (q, dq, ddq)
    }

    /// Shortest duration keeping `|q̇| ≤ v_max`, `|q̈| ≤ a_max` at the phases of `basis`.
    pub fn min_duration(&self, basis: &SplineBasis, v_max: &[f64], a_max: &[f64]) -> f64 {
        let dq = &basis.vel * &self.knots;
        let ddq = &basis.acc * &self.knots;
        min_duration(&dq, &ddq, v_max, a_max)
    }
}

impl Spline {
    /// Shortest duration keeping `|q̇| ≤ v_max` and `|q̈| ≤ a_max` at **every** phase, not
    /// only at sampled ones. Per segment the phase acceleration is linear and the phase
    /// velocity quadratic, so their extremes lie at the knots or where the acceleration
    /// crosses zero; evaluating those points is exact. At least the value at any set of
    /// phases ([`Self::min_duration`]).
    pub fn exact_min_duration(&self, v_max: &[f64], a_max: &[f64]) -> f64 {
        let n = self.knots.nrows();
        let (mut t_v, mut t_a2): (f64, f64) = (0.0, 0.0);
        for j in 0..self.dof() {
            let at = |s: f64| self.eval_joint(j, s);
            for i in 0..n - 1 {
                let (s0, s1) = (i as f64 / (n - 1) as f64, (i + 1) as f64 / (n - 1) as f64);
                let (_, v0, a0) = at(s0);
                // The right end through the segment's own polynomial (s1 belongs to it).
                let (_, v1, a1) = at(s1 - 1e-15 * s1.max(1.0));
                let mut vm = v0.abs().max(v1.abs());
                if a0 * a1 < 0.0 {
                    let s = s0 + (s1 - s0) * a0 / (a0 - a1);
                    vm = vm.max(at(s).1.abs());
                }
                t_v = t_v.max(vm / v_max[j]);
                t_a2 = t_a2.max(a0.abs().max(a1.abs()) / a_max[j]);
            }
        }
        t_v.max(t_a2.sqrt())
    }
}

/// Closed-form minimal duration from phase velocities `dq` and phase accelerations `ddq`
/// (K × D each, any K points): `max over points and joints of max(|q'|/v_max,
/// sqrt(|q''|/a_max))`. Zero for a motion that does not move.
pub fn min_duration(dq: &DMatrix<f64>, ddq: &DMatrix<f64>, v_max: &[f64], a_max: &[f64]) -> f64 {
    let mut t_v: f64 = 0.0;
    let mut t_a2: f64 = 0.0;
    for j in 0..dq.ncols() {
        let (iv, ia) = (1.0 / v_max[j], 1.0 / a_max[j]);
        for k in 0..dq.nrows() {
            t_v = t_v.max(dq[(k, j)].abs() * iv);
            t_a2 = t_a2.max(ddq[(k, j)].abs() * ia);
        }
    }
    t_v.max(t_a2.sqrt())
}

/// Gaussian prior over the `N−2` free via-points of one joint that minimises the mean
/// squared phase acceleration over the basis phases, given start and goal:
/// precision `P = A_pᵀ A_p / K` (`A_p` = the acceleration basis of the free knots), mean
/// `μ = −(A_pᵀA_p)⁻¹ A_pᵀ A_b [q0, qT]`. The mean is `q0 + (qT − q0)·mean_shape`
/// (a constant motion has zero acceleration). `chol` is the lower Cholesky factor `L` of
/// the covariance `P⁻¹ = L Lᵀ`: via-points `p = μ + L x` for whitened `x`.
#[derive(Clone, Debug, PartialEq)]
pub struct MinAccelerationPrior {
    /// Length N−2.
    pub mean_shape: DVector<f64>,
    /// (N−2) × (N−2), lower triangular.
    pub chol: DMatrix<f64>,
    /// Inverse of `chol`.
    pub chol_inv: DMatrix<f64>,
}

impl MinAccelerationPrior {
    pub fn new(basis: &SplineBasis) -> Self {
        let n = basis.n_knots;
        assert!(n >= 3, "the prior needs at least one free via-point");
        let kf = basis.len() as f64;
        let ap = basis.acc.columns(1, n - 2).into_owned();
        let precision = ap.transpose() * &ap / kf;
        let cov = precision.clone().try_inverse().expect("acceleration basis has full column rank");
        let cov = (&cov + cov.transpose()) * 0.5;
        let chol = cov.cholesky().expect("prior covariance is positive definite").l();
        let chol_inv = chol.clone().try_inverse().expect("Cholesky factor is invertible");
        // Goal column only: with q0 = 0, qT = 1 the mean is the shape.
        let ab = basis.acc.column(n - 1).into_owned();
        let mean_shape = -(precision.try_inverse().unwrap() * (ap.transpose() * ab / kf));
        MinAccelerationPrior { mean_shape, chol, chol_inv }
    }
}

/// Tables kept by [`HangingOffset::with_points`]: (model, points, table).
type TableCache = Vec<(Model, usize, Vec<[f64; 2]>)>;
static TABLES: std::sync::Mutex<TableCache> = std::sync::Mutex::new(Vec::new());
/// How many models' tables [`TABLES`] keeps (a process plans for one crane, tests for a few).
const TABLES_KEPT: usize = 4;

/// Offset of the static hanging equilibrium of the grapple from the plumb pose
/// `q5 = π/2 − q2 − q3`, `q6 = π/2`. It depends on the rotator angle q7 alone (see the
/// IK module docs), so it is tabulated once over q7 ∈ [−π, π] (periodic) and linearly
/// interpolated: a few hundred nanoseconds instead of a ~25 µs equilibrium solve.
#[derive(Clone, Debug, PartialEq)]
pub struct HangingOffset {
    /// (δq5, δq6) at q7 = −π + 2π i / n, i = 0..=n.
    table: Vec<[f64; 2]>,
}

impl HangingOffset {
    /// Table points over the full turn.
    pub const DEFAULT_POINTS: usize = 72;

    pub fn new(model: &Model) -> Self {
        Self::with_points(model, Self::DEFAULT_POINTS)
    }

    /// The table of `n` points (at least 2). The same model and `n` give the same table,
    /// bit for bit, so the last few tables are kept for the process ([`TABLES`]): building
    /// one solves `n + 1` equilibria (≈ 1–2 ms for the default 72, a tenth of a hybrid
    /// plan), looking one up compares the model (≈ 1 µs). The key is the whole [`Model`]
    /// (`==`), so a changed model (its pub fields are writable) never meets a stale table.
    pub fn with_points(model: &Model, n: usize) -> Self {
        let n = n.max(2);
        let tables = || TABLES.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some((_, _, t)) = tables().iter().find(|(m, k, _)| *k == n && m == model) {
            return HangingOffset { table: t.clone() };
        }
        let t = Self::build(model, n);
        let mut cache = tables();
        if cache.len() >= TABLES_KEPT {
            cache.remove(0);
        }
        cache.push((model.clone(), n, t.table.clone()));
        t
    }

    /// [`Self::with_points`] without the cache: `n + 1` equilibrium solves.
    pub fn build(model: &Model, n: usize) -> Self {
        let n = n.max(2);
        let mut qa = model.start_qa;
        let table = (0..=n)
            .map(|i| {
                qa[4] = -PI + 2.0 * PI * i as f64 / n as f64;
                let eq = hanging_equilibrium(model, &qa);
                [eq.q5 - Limits::q5_hanging(qa[1], qa[2]), eq.q6 - FRAC_PI_2]
            })
            .collect();
        HangingOffset { table }
    }

    /// (δq5, δq6) at rotator angle `q7`.
    pub fn offset(&self, q7: f64) -> [f64; 2] {
        let n = self.table.len() - 1;
        let u = (q7 + PI).rem_euclid(2.0 * PI) / (2.0 * PI) * n as f64;
        let i = (u.floor() as usize).min(n - 1);
        let f = u - i as f64;
        let (a, b) = (self.table[i], self.table[i + 1]);
        [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
    }

    /// [`Self::offset`] without `rem_euclid` (the same interpolation, the wrap computed
    /// with `floor`): within ~1e-15 of it, not its bits; for the batched far-pair filter.
    #[inline(always)]
    pub(crate) fn offset_close(&self, q7: f64) -> [f64; 2] {
        let n = self.table.len() - 1;
        let turns = (q7 + PI) * (0.5 / PI);
        let u = (turns - turns.floor()) * n as f64;
        let i = (u.max(0.0) as usize).min(n - 1);
        let f = u - i as f64;
        let (a, b) = (self.table[i], self.table[i + 1]);
        [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
    }

    /// Full configuration with the grapple hanging (plumb value plus the tabulated offset).
    pub fn configuration(&self, qa: &ActuatedVector) -> JointVector {
        let o = self.offset(qa[4]);
        assemble(qa, Limits::q5_hanging(qa[1], qa[2]) + o[0], FRAC_PI_2 + o[1])
    }
}

/// Sample a spline over the actuated joints `[q1 q2 q3 q4 q7]` with duration `duration`
/// at step ≈ `dt` (the step is shrunk so that the last sample lands on `duration`) into a
/// [`Trajectory`] of all 7 joints. q5, q6 follow the hanging value of
/// [`HangingOffset::configuration`]; their velocities are its time derivative
/// (`q̇5 = −q̇2 − q̇3`, the offset's q7-derivative neglected), `q̇6 = 0`. No controls.
pub fn crane_trajectory(spline: &Spline, duration: f64, dt: f64, hanging: &HangingOffset) -> Trajectory {
    assert_eq!(spline.dof(), NA, "crane splines have the 5 actuated joints");
    assert!(dt > 0.0, "dt must be positive");
    let steps = ((duration / dt).ceil() as usize).max(1);
    let dt = if duration > 0.0 { duration / steps as f64 } else { dt };
    let inv_t = if duration > 0.0 { 1.0 / duration } else { 0.0 };
    let mut q = Vec::with_capacity(steps + 1);
    let mut qd = Vec::with_capacity(steps + 1);
    for i in 0..=steps {
        let s = i as f64 / steps as f64;
        let (mut qa, mut va) = (ActuatedVector::zeros(), ActuatedVector::zeros());
        for j in 0..NA {
            let (p, dp, _) = spline.eval_joint(j, s);
            (qa[j], va[j]) = (p, dp * inv_t);
        }
        q.push(hanging.configuration(&qa));
        qd.push(assemble(&va, -va[1] - va[2], 0.0));
    }
    Trajectory { dt, q, qd, u: None }
}
