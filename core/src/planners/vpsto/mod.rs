//! VP-STO (thesis §2.1; Jankowski et al., ICRA 2023): CMA-ES over the free via-points of a
//! clamped cubic spline ([`crate::trajectory`]); each candidate's duration is the closed-form
//! minimum from the velocity and acceleration limits at K phases, its cost that duration
//! plus penalties.
//!
//! The search runs in the whitened coordinates of the minimum-acceleration prior
//! ([`MinAccelerationPrior`]): via-points of joint `j` are `p_j = μ_j + L x_j`, so that
//! CMA-ES starts from an isotropic distribution that already prefers smooth motions (as the
//! reference implementation does). The population is rolled out with one small matrix
//! product per knot quantity (positions, phase velocities and phase accelerations at the N
//! knots of all candidates), from which the positions at the K phases and the extremes of
//! velocity and acceleration follow segment by segment.
//!
//! [`ViaPointSpace`] + [`optimize`] are generic in the number of joints (used by the
//! reference-mirror point-robot benchmark); [`plan`] is the crane planner.

pub mod cmaes;
pub mod mirror;
mod products;

use crate::collision::CollisionChecker;
use crate::model::{ACTUATED, ActuatedVector, Data, Model, NA};
use crate::planners::validation::{Validation, validate};
use crate::planners::{RunControl, StopKind, StopReason, Trajectory};
use crate::trajectory::{HangingOffset, MinAccelerationPrior, Spline, SplineBasis, crane_trajectory};
use cmaes::{Cmaes, CmaesOptions};
use nalgebra::DMatrix;

/// Search space of one VP-STO problem: `D` joints, `N` knots (start, N−2 free via-points,
/// goal), `K` evaluation phases. Candidate vectors are whitened and joint-major:
/// `x[j·(N−2) + i]` belongs to via-point `i` of joint `j`.
#[derive(Clone, Debug)]
pub struct ViaPointSpace {
    pub dof: usize,
    pub n_knots: usize,
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
    pub v_max: Vec<f64>,
    pub a_max: Vec<f64>,
    pub basis: SplineBasis,
    pub prior: MinAccelerationPrior,
    /// Whitened bases `Φ L`, transposed, of the position, phase velocity and phase
    /// acceleration at the N knots ((N−2) × N each).
    w: [DMatrix<f64>; 3],
    /// Their constant parts: boundary knots plus the prior mean (D × N, so that one knot's
    /// D values are contiguous).
    c: [DMatrix<f64>; 3],
    segments: SegmentSamples,
}

/// Which evaluation phases lie on which spline segment: what the sampled extremes of a
/// candidate's phase velocity and acceleration need (see [`Rollouts::duration`]).
#[derive(Clone, Debug)]
pub struct SegmentSamples {
    /// Knot spacing in phase, `1/(N−1)`.
    h: f64,
    /// Per segment, the first and last phase index on it (inclusive); `None` if none.
    ranges: Vec<Option<(usize, usize)>>,
    /// Phase of each evaluation point relative to the start of its segment.
    tau: Vec<f64>,
}

impl SegmentSamples {
    fn new(n_knots: usize, phases: &[f64]) -> Self {
        let segments = n_knots - 1;
        let h = 1.0 / segments as f64;
        let mut ranges: Vec<Option<(usize, usize)>> = vec![None; segments];
        let mut tau = Vec::with_capacity(phases.len());
        for (k, &s) in phases.iter().enumerate() {
            // The segment `eval_scalar` uses for this phase.
            let i = ((s.clamp(0.0, 1.0) * segments as f64).floor() as usize).min(segments - 1);
            tau.push(s - i as f64 * h);
            let r = ranges[i].get_or_insert((k, k));
            assert!(r.1 + 1 >= k, "phases must be sorted");
            r.1 = k;
        }
        SegmentSamples { h, ranges, tau }
    }

    /// Positions at the evaluation phases and the largest |q'| and |q''| over them, for
    /// every column (candidate × joint) at once. `q`, `v` and `a` hold the knot positions,
    /// phase velocities and phase accelerations knot by knot (`v[i·cols + c]`); `pos`
    /// receives the positions phase by phase (`pos[k·cols + c]`). On a segment the
    /// acceleration is linear, `q''(τ) = a_i + (a_{i+1} − a_i) τ/h`, so the spline is the
    /// cubic `q(τ) = q_i + v_i τ + a_i τ²/2 + (a_{i+1} − a_i) τ³/(6h)`: |q''| peaks at the
    /// segment's first or last phase, and q and q' are evaluated at each phase from four
    /// numbers per segment (instead of a row of the K-phase basis), vectorised over the
    /// columns.
    ///
    /// Dispatched at run time to the widest SIMD level the CPU has (`pulp`: AVX2 or
    /// AVX-512 on x86-64 where present, the baseline elsewhere). The arithmetic is element-wise, without fused multiply-adds
    /// (Rust never contracts `a * b + c`), so every level gives bit-identical results.
    fn evaluate(&self, cols: usize, q: &[f64], v: &[f64], a: &[f64], pos: &mut [f64], out: &mut Extremes) {
        /// The call as a `pulp` operation: `with_simd` is inlined into a function compiled
        /// for the detected level, and `evaluate_kernel` into it (a closure would not be).
        struct Op<'a> {
            seg: &'a SegmentSamples,
            cols: usize,
            knots: [&'a [f64]; 3],
            pos: &'a mut [f64],
            out: &'a mut Extremes,
        }
        impl pulp::WithSimd for Op<'_> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: pulp::Simd>(self, _: S) {
                let [q, v, a] = self.knots;
                self.seg.evaluate_kernel(self.cols, q, v, a, self.pos, self.out);
            }
        }
        pulp::Arch::new().dispatch(Op { seg: self, cols, knots: [q, v, a], pos, out });
    }

    /// [`Self::evaluate`]'s arithmetic, in blocks of `B` columns whose segment
    /// coefficients stay in registers while the segment's phases are run through (one store
    /// per position instead of six loads and two stores); the last `cols % B` columns one
    /// by one, with the same expressions.
    #[inline(always)]
    fn evaluate_kernel(
        &self,
        cols: usize,
        q: &[f64],
        v: &[f64],
        a: &[f64],
        pos: &mut [f64],
        out: &mut Extremes,
    ) {
        const B: usize = 8;
        let inv_h = 1.0 / self.h;
        out.vel.clear();
        out.vel.resize(cols, 0.0);
        out.acc.clear();
        out.acc.resize(cols, 0.0);
        // `max` by comparison (the values are finite): f64::max's NaN rules cost four
        // extra instructions per element here.
        let max = |m: f64, x: f64| if x > m { x } else { m };
        let blocks = cols / B * B;
        for (i, r) in self.ranges.iter().enumerate() {
            let Some((f, l)) = *r else { continue };
            let (tf, tl) = (self.tau[f], self.tau[l]);
            let taus = &self.tau[f..=l];
            let column = |c: usize, vel: &mut f64, acc: &mut f64, pos: &mut [f64]| {
                let (q0, v0, a0, a1) =
                    (q[i * cols + c], v[i * cols + c], a[i * cols + c], a[(i + 1) * cols + c]);
                let da = (a1 - a0) * inv_h;
                let (hs, j6) = (0.5 * da, da / 6.0);
                *acc = max(max(*acc, (a0 + da * tf).abs()), (a0 + da * tl).abs());
                for (n, &t) in taus.iter().enumerate() {
                    *vel = max(*vel, (v0 + t * (a0 + hs * t)).abs());
                    pos[(f + n) * cols + c] = q0 + t * (v0 + t * (0.5 * a0 + t * j6));
                }
            };
            for c0 in (0..blocks).step_by(B) {
                let seg = i * cols + c0;
                let next = (i + 1) * cols + c0;
                let q0: [f64; B] = q[seg..seg + B].try_into().expect("block");
                let v0: [f64; B] = v[seg..seg + B].try_into().expect("block");
                let a0: [f64; B] = a[seg..seg + B].try_into().expect("block");
                let a1: [f64; B] = a[next..next + B].try_into().expect("block");
                let da: [f64; B] = std::array::from_fn(|m| (a1[m] - a0[m]) * inv_h);
                let hs: [f64; B] = std::array::from_fn(|m| 0.5 * da[m]);
                let j6: [f64; B] = std::array::from_fn(|m| da[m] / 6.0);
                let acc = &mut out.acc[c0..c0 + B];
                for m in 0..B {
                    acc[m] = max(max(acc[m], (a0[m] + da[m] * tf).abs()), (a0[m] + da[m] * tl).abs());
                }
                let mut vel: [f64; B] = out.vel[c0..c0 + B].try_into().expect("block");
                for (n, &t) in taus.iter().enumerate() {
                    let p: &mut [f64; B] =
                        (&mut pos[(f + n) * cols + c0..(f + n) * cols + c0 + B]).try_into().expect("block");
                    for m in 0..B {
                        vel[m] = max(vel[m], (v0[m] + t * (a0[m] + hs[m] * t)).abs());
                        p[m] = q0[m] + t * (v0[m] + t * (0.5 * a0[m] + t * j6[m]));
                    }
                }
                out.vel[c0..c0 + B].copy_from_slice(&vel);
            }
            for c in blocks..cols {
                let (mut vel, mut acc) = (out.vel[c], out.acc[c]);
                column(c, &mut vel, &mut acc, pos);
                (out.vel[c], out.acc[c]) = (vel, acc);
            }
        }
    }

    /// Phase velocity and acceleration at every evaluation phase of one column, from its
    /// knot values `v` and `a` (N each; the slow path, for counting violations).
    fn all(&self, v: Vec<f64>, a: Vec<f64>) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.ranges.iter().enumerate().flat_map(move |(i, r)| {
            let (a0, da, vi) = (a[i], (a[i + 1] - a[i]) / self.h, v[i]);
            r.map(|(f, l)| f..=l)
                .into_iter()
                .flatten()
                .map(move |k| (vi + self.tau[k] * (a0 + 0.5 * da * self.tau[k]), a0 + da * self.tau[k]))
        })
    }
}

/// Largest |q'| and |q''| over the K phases per column.
#[derive(Clone, Debug, Default)]
struct Extremes {
    vel: Vec<f64>,
    acc: Vec<f64>,
}

/// A population rolled out (columns joint-major, `c = j·λ + k`: joint j of candidate k):
/// positions at the K phases (phase-major: one phase's values of all columns are
/// contiguous, and within them one joint's values of all candidates, so that a test over
/// the candidates runs down contiguous memory) and positions, phase velocities and phase
/// accelerations at the N knots (D·λ × N, so that one knot's values of all columns are
/// contiguous), with each column's largest |q'| and |q''| over the K phases, from which
/// [`Rollouts::duration`] follows.
#[derive(Clone, Debug)]
pub struct Rollouts {
    pub dof: usize,
    /// Number of candidates λ.
    cands: usize,
    /// Number of columns (D·λ).
    cols: usize,
    /// Positions at the K phases, `pos[k·cols + c]`.
    pos: Vec<f64>,
    /// Positions at the knots, D·λ × N.
    pub knot_pos: DMatrix<f64>,
    /// Phase velocities at the knots, D·λ × N.
    pub knot_vel: DMatrix<f64>,
    /// Phase accelerations at the knots, D·λ × N.
    pub knot_acc: DMatrix<f64>,
    segments: SegmentSamples,
    extremes: Extremes,
    /// Scratch: the population transposed, D·λ × (N−2).
    xt: DMatrix<f64>,
}

impl Rollouts {
    /// Largest |q'| and |q''| over the K phases of candidate `cand`, joint `j`.
    fn extremes(&self, cand: usize, j: usize) -> (f64, f64) {
        let c = self.column(cand, j);
        (self.extremes.vel[c], self.extremes.acc[c])
    }

    /// The column of candidate `cand`, joint `j`.
    #[inline]
    fn column(&self, cand: usize, j: usize) -> usize {
        j * self.cands + cand
    }

    /// Number of candidates λ.
    pub fn n_candidates(&self) -> usize {
        self.cands
    }

    /// Number of evaluation phases K.
    pub fn n_phases(&self) -> usize {
        self.segments.tau.len()
    }

    /// Closed-form minimal duration of candidate `cand` (see [`crate::trajectory::min_duration`]).
    pub fn duration(&self, cand: usize, v_max: &[f64], a_max: &[f64]) -> f64 {
        self.duration_and_violations(cand, v_max, a_max).0
    }

    /// [`Self::duration`] `T` and the number of limit violations at that `T` (|q̇| > v_max or
    /// |q̈| > a_max beyond rounding, over points and joints; by construction of `T` zero up
    /// to rounding — the reference's cost still counts them). The joints' largest |q'| and
    /// |q''| give `T`, and only a joint whose largest value exceeds the limit at `T` is
    /// scanned again.
    #[inline]
    pub fn duration_and_violations(&self, cand: usize, v_max: &[f64], a_max: &[f64]) -> (f64, usize) {
        const MAX_DOF: usize = 16;
        assert!(self.dof <= MAX_DOF, "at most {MAX_DOF} joints");
        let (mut vm, mut am) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
        let (mut tv, mut ta2): (f64, f64) = (0.0, 0.0);
        for j in 0..self.dof {
            (vm[j], am[j]) = self.extremes(cand, j);
            tv = tv.max(vm[j] / v_max[j]);
            ta2 = ta2.max(am[j] / a_max[j]);
        }
        let t = tv.max(ta2.sqrt());
        (t, self.count_violations(cand, t, v_max, a_max, &vm, &am))
    }

    /// Number of limit violations of candidate `cand` with duration `t` at the K phases
    /// (|q̇| > v_max or |q̈| > a_max beyond rounding), over points and joints.
    pub fn violations(&self, cand: usize, t: f64, v_max: &[f64], a_max: &[f64]) -> usize {
        let (vm, am): (Vec<f64>, Vec<f64>) = (0..self.dof).map(|j| self.extremes(cand, j)).unzip();
        self.count_violations(cand, t, v_max, a_max, &vm, &am)
    }

    /// The violation count given each joint's largest |q'| (`vm`) and |q''| (`am`): only a
    /// joint whose largest value exceeds its limit at `t` is scanned.
    fn count_violations(
        &self,
        cand: usize,
        t: f64,
        v_max: &[f64],
        a_max: &[f64],
        vm: &[f64],
        am: &[f64],
    ) -> usize {
        let mut n = 0;
        let tol = 1.0 + 1e-9;
        for j in 0..self.dof {
            let (vl, al) = (v_max[j] * t * tol, a_max[j] * t * t * tol);
            if vm[j] > vl || am[j] > al {
                let c = self.column(cand, j);
                let (v, a) = (
                    self.knot_vel.row(c).iter().copied().collect(),
                    self.knot_acc.row(c).iter().copied().collect(),
                );
                n += self
                    .segments
                    .all(v, a)
                    .map(|(qv, qa)| usize::from(qv.abs() > vl) + usize::from(qa.abs() > al))
                    .sum::<usize>();
            }
        }
        n
    }

    /// The D joint positions of candidate `cand` at phase index `k`, joint by joint.
    #[inline]
    pub fn phase(&self, cand: usize, k: usize) -> impl ExactSizeIterator<Item = f64> + Clone + '_ {
        let row = &self.pos[k * self.cols..(k + 1) * self.cols];
        row[cand.min(row.len())..].iter().step_by(self.cands.max(1)).take(self.dof).copied()
    }

    /// The D joint positions of candidate `cand` at each of the K phases, in order.
    #[inline]
    pub fn phases(
        &self,
        cand: usize,
    ) -> impl Iterator<Item = impl ExactSizeIterator<Item = f64> + Clone + '_> + '_ {
        (0..self.n_phases()).map(move |k| self.phase(cand, k))
    }

    /// Position of candidate `cand`, joint `j`, at phase index `k`.
    pub fn position(&self, cand: usize, k: usize, j: usize) -> f64 {
        self.pos[k * self.cols + self.column(cand, j)]
    }

    /// For every candidate, the number of evaluation phases at which all its joints lie
    /// strictly inside the box `|q_j − center_j| < half_j`, into `counts` (one per
    /// candidate; exact small integers). One pass down each phase's joint rows, vectorised
    /// over the candidates (dispatched by `pulp` like [`SegmentSamples::evaluate`]).
    pub fn count_inside_box(&self, center: &[f64], half: &[f64], counts: &mut [f64]) {
        struct Op<'a> {
            ro: &'a Rollouts,
            center: &'a [f64],
            half: &'a [f64],
            counts: &'a mut [f64],
        }
        impl pulp::WithSimd for Op<'_> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: pulp::Simd>(self, _: S) {
                // Blocks of B candidates whose counts stay in registers over all phases
                // and joints; the last `n % B` candidates one by one.
                const B: usize = 8;
                let Op { ro, center, half, counts } = self;
                let (n, cols) = (ro.cands, ro.cols);
                let blocks = n / B * B;
                let inside = |q: f64, c: f64, h: f64| if (q - c).abs() < h { 1.0 } else { 0.0 };
                for c0 in (0..blocks).step_by(B) {
                    let mut count = [0.0; B];
                    for row in ro.pos.chunks_exact(cols) {
                        let mut all = [1.0; B];
                        for (j, (&c, &h)) in center.iter().zip(half).enumerate() {
                            let q: &[f64; B] = row[j * n + c0..j * n + c0 + B].try_into().expect("block");
                            for m in 0..B {
                                all[m] *= inside(q[m], c, h);
                            }
                        }
                        for m in 0..B {
                            count[m] += all[m];
                        }
                    }
                    counts[c0..c0 + B].copy_from_slice(&count);
                }
                for (cand, out) in counts.iter_mut().enumerate().skip(blocks) {
                    *out = ro
                        .pos
                        .chunks_exact(cols)
                        .map(|row| {
                            center
                                .iter()
                                .zip(half)
                                .enumerate()
                                .map(|(j, (&c, &h))| inside(row[j * n + cand], c, h))
                                .product::<f64>()
                        })
                        .sum();
                }
            }
        }
        assert_eq!(counts.len(), self.cands, "one count per candidate");
        assert!(center.len() == self.dof && half.len() == self.dof, "one box extent per joint");
        if self.cols == 0 {
            return;
        }
        pulp::Arch::new().dispatch(Op { ro: self, center, half, counts });
    }
}

impl ViaPointSpace {
    pub fn new(start: &[f64], goal: &[f64], v_max: &[f64], a_max: &[f64], n_knots: usize, k: usize) -> Self {
        Self::with_phases(start, goal, v_max, a_max, n_knots, &crate::trajectory::uniform_phases(k), k)
    }

    /// As [`Self::new`] but evaluated at arbitrary sorted `phases`, with the prior (whitening) of
    /// `k_prior` uniform phases — the same whitened coordinates as `new(…, k_prior)`.
    pub fn with_phases(
        start: &[f64],
        goal: &[f64],
        v_max: &[f64],
        a_max: &[f64],
        n_knots: usize,
        phases: &[f64],
        k_prior: usize,
    ) -> Self {
        let dof = start.len();
        assert!(goal.len() == dof && v_max.len() == dof && a_max.len() == dof, "dimension mismatch");
        assert!(n_knots >= 3, "need at least one free via-point");
        let prior = MinAccelerationPrior::new(&SplineBasis::uniform(n_knots, k_prior));
        let basis = SplineBasis::new(n_knots, phases);
        let at_knots = SplineBasis::new(n_knots, &crate::trajectory::uniform_phases(n_knots));
        let nv = n_knots - 2;
        let mats = [&at_knots.pos, &at_knots.vel, &at_knots.acc];
        let w = mats.map(|m| (m.columns(1, nv) * &prior.chol).transpose());
        let c = mats.map(|m| {
            DMatrix::from_fn(m.nrows(), dof, |r, j| {
                let (q0, qt) = (start[j], goal[j]);
                let mut s = m[(r, 0)] * q0 + m[(r, n_knots - 1)] * qt;
                for i in 0..nv {
                    s += m[(r, i + 1)] * (q0 + (qt - q0) * prior.mean_shape[i]);
                }
                s
            })
            .transpose()
        });
        ViaPointSpace {
            dof,
            n_knots,
            start: start.to_vec(),
            goal: goal.to_vec(),
            v_max: v_max.to_vec(),
            a_max: a_max.to_vec(),
            basis,
            prior,
            w,
            c,
            segments: SegmentSamples::new(n_knots, phases),
        }
    }

    /// Dimension of the search space, `D·(N−2)`.
    pub fn dim(&self) -> usize {
        self.dof * (self.n_knots - 2)
    }

    fn prior_mean(&self, j: usize, i: usize) -> f64 {
        self.start[j] + (self.goal[j] - self.start[j]) * self.prior.mean_shape[i]
    }

    /// Via-points (`via[i][j]`) of whitened candidate `x`.
    pub fn via_points(&self, x: &[f64]) -> Vec<Vec<f64>> {
        let nv = self.n_knots - 2;
        let mut via = vec![vec![0.0; self.dof]; nv];
        for j in 0..self.dof {
            let xj = &x[j * nv..(j + 1) * nv];
            for (i, v) in via.iter_mut().enumerate() {
                v[j] = self.prior_mean(j, i) + (0..=i).map(|l| self.prior.chol[(i, l)] * xj[l]).sum::<f64>();
            }
        }
        via
    }

    /// Whitened coordinates of given via-points (inverse of [`Self::via_points`]).
    pub fn whiten(&self, via: &[Vec<f64>]) -> Vec<f64> {
        let nv = self.n_knots - 2;
        let mut x = vec![0.0; self.dim()];
        for j in 0..self.dof {
            for i in 0..nv {
                x[j * nv + i] =
                    (0..nv).map(|l| self.prior.chol_inv[(i, l)] * (via[l][j] - self.prior_mean(j, l))).sum();
            }
        }
        x
    }

    /// Whitened coordinates of the straight line from start to goal (via-points equally
    /// spaced on it).
    pub fn straight_line(&self) -> Vec<f64> {
        let nv = self.n_knots - 2;
        let via: Vec<Vec<f64>> = (1..=nv)
            .map(|i| {
                let s = i as f64 / (self.n_knots - 1) as f64;
                (0..self.dof).map(|j| self.start[j] + (self.goal[j] - self.start[j]) * s).collect()
            })
            .collect();
        self.whiten(&via)
    }

    /// The spline of whitened candidate `x`.
    pub fn spline(&self, x: &[f64]) -> Spline {
        Spline::through(&self.start, &self.via_points(x), &self.goal)
    }

    /// Roll out a population (λ × dim, row per candidate) at the K phases.
    pub fn rollout(&self, pop: &[f64]) -> Rollouts {
        let mut ro = Rollouts {
            dof: self.dof,
            cands: 0,
            cols: 0,
            pos: Vec::new(),
            knot_pos: DMatrix::zeros(0, 0),
            knot_vel: DMatrix::zeros(0, 0),
            knot_acc: DMatrix::zeros(0, 0),
            segments: self.segments.clone(),
            extremes: Extremes::default(),
            xt: DMatrix::zeros(0, 0),
        };
        self.rollout_into(pop, &mut ro);
        ro
    }

    /// [`Self::rollout`] into reused buffers (no allocation once they have the size): the
    /// optimiser calls this every generation. The knot quantities are three small products
    /// `Xᵀ W` (D·λ × N each, [`products::add_product`]: `gemm`'s bits); the positions at the K phases follow from them segment by
    /// segment ([`SegmentSamples::evaluate`]).
    pub fn rollout_into(&self, pop: &[f64], ro: &mut Rollouts) {
        let nv = self.n_knots - 2;
        let cols = pop.len() / nv;
        let cands = cols / self.dof;
        ro.dof = self.dof;
        ro.cands = cands;
        ro.cols = cols;
        // Xᵀ as a contiguous copy: a strided view would do without the copy, but nalgebra
        // 0.34.2's small-matrix gemm path reads past the end of strided columns (see
        // docs/DECISIONS.md).
        if ro.xt.shape() != (cols, nv) {
            ro.xt = DMatrix::zeros(cols, nv);
        }
        // Row `c·D + j` of `pop` viewed as (D·λ) × (N−2) is joint j of candidate c; its
        // column is `j·λ + c`.
        for (l, out) in ro.xt.as_mut_slice().chunks_exact_mut(cols.max(1)).enumerate() {
            for (j, out) in out.chunks_exact_mut(cands.max(1)).enumerate() {
                for (c, o) in out.iter_mut().enumerate() {
                    *o = pop[(c * self.dof + j) * nv + l];
                }
            }
        }
        let xt = &ro.xt;
        let n = self.n_knots;
        for (q, m) in [(0, &mut ro.knot_pos), (1, &mut ro.knot_vel), (2, &mut ro.knot_acc)] {
            if m.shape() != (cols, n) {
                *m = DMatrix::zeros(cols, n);
            }
            // The constant part first, then the product added onto it.
            let rows = self.c[q].as_slice().chunks_exact(self.dof);
            for (out, row) in m.as_mut_slice().chunks_exact_mut(cols.max(1)).zip(rows) {
                for (o, &v) in out.chunks_exact_mut(cands.max(1)).zip(row) {
                    o.fill(v);
                }
            }
            products::add_product(cols, nv, xt.as_slice(), self.w[q].as_slice(), m.as_mut_slice());
        }
        ro.pos.resize(self.segments.tau.len() * cols, 0.0);
        self.segments.evaluate(
            cols,
            ro.knot_pos.as_slice(),
            ro.knot_vel.as_slice(),
            ro.knot_acc.as_slice(),
            &mut ro.pos,
            &mut ro.extremes,
        );
    }
}

/// Result of [`optimize`].
#[derive(Clone, Debug)]
pub struct OptimizeResult {
    /// Best whitened candidate and its cost.
    pub x: Vec<f64>,
    pub cost: f64,
    pub iterations: usize,
    pub evaluations: usize,
    pub stop: StopReason,
}

/// A per-candidate cost `cost(rollouts, candidate) -> f64` as the batch cost
/// [`optimize`] takes.
pub fn per_candidate<F>(cost: F) -> impl Fn(&Rollouts, &mut [f64]) + Sync
where
    F: Fn(&Rollouts, usize) -> f64 + Sync,
{
    move |ro: &Rollouts, out: &mut [f64]| {
        for (i, v) in out.iter_mut().enumerate() {
            *v = cost(ro, i);
        }
    }
}

/// Minimise a cost over `space` from whitened `x0` with CMA-ES. The cost values all
/// candidates of a rollout at once, `cost(rollouts, out)` with one value per candidate
/// (`out.len()` = [`Rollouts::n_candidates`]), so that it can run over all candidates
/// together (as the reference mirror's box test does); [`per_candidate`] adapts a cost of
/// one candidate. With `parallel` (and the `parallel` feature) the candidates of a
/// generation are costed in chunks on the rayon pool; `cost` then runs concurrently and
/// must be `Sync`.
pub fn optimize<F>(
    space: &ViaPointSpace,
    x0: &[f64],
    options: CmaesOptions,
    parallel: bool,
    cost: F,
) -> OptimizeResult
where
    F: Fn(&Rollouts, &mut [f64]) + Sync,
{
    let es = Cmaes::new(x0, options);
    let mut ro = space.rollout(&[]);
    let r = es.minimize(|pop, out| eval_population(space, pop, out, parallel, &mut ro, &cost));
    // The final mean is usually closer to the optimum than the best sample (pycma's
    // `xfavorite`): one more evaluation, and the better of the two is returned.
    space.rollout_into(&r.mean, &mut ro);
    let mut mean_cost = [0.0];
    cost(&ro, &mut mean_cost);
    let mean_cost = mean_cost[0];
    let (x, f) = if mean_cost < r.f_best { (r.mean, mean_cost) } else { (r.x_best, r.f_best) };
    OptimizeResult { x, cost: f, iterations: r.iterations, evaluations: r.evaluations, stop: r.stop }
}

/// Cost of every candidate of a population (row per candidate) into `out`. The population
/// is rolled out and then costed, in one chunk on the sequential path (λ = 50, five joints:
/// ~200 KB of positions, in L2); `ro` is that path's buffer. With `parallel` rayon workers
/// take chunks of two candidates with buffers of their own.
fn eval_population<F: Fn(&Rollouts, &mut [f64]) + Sync>(
    space: &ViaPointSpace,
    pop: &[f64],
    out: &mut [f64],
    parallel: bool,
    ro: &mut Rollouts,
    cost: &F,
) {
    let dim = space.dim();
    let chunk = |ro: &mut Rollouts, first: usize, out: &mut [f64]| {
        space.rollout_into(&pop[first * dim..(first + out.len()) * dim], ro);
        cost(ro, out);
    };
    #[cfg(feature = "parallel")]
    if parallel {
        use rayon::prelude::*;
        const PAR_CHUNK: usize = 2;
        out.par_chunks_mut(PAR_CHUNK)
            .enumerate()
            .for_each_init(|| space.rollout(&[]), |ro, (c, o)| chunk(ro, c * PAR_CHUNK, o));
        return;
    }
    let _ = parallel;
    // Up to 64 candidates at once: three knot products per generation. Chunks of 8 (whose
    // positions stay in L1) measured slower, the gemm calls' overhead outweighing the cache.
    const CHUNK: usize = 64;
    for (c, o) in out.chunks_mut(CHUNK).enumerate() {
        chunk(ro, c * CHUNK, o);
    }
}

/// Settings of the crane planner (defaults: thesis Table 4.2).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct VpstoSettings {
    /// Joints D (the 5 actuated ones; fixed).
    pub dof: usize,
    /// Knots N including start and goal.
    pub n_knots: usize,
    /// Population M.
    pub population: usize,
    /// Evaluation phases K.
    pub eval_points: usize,
    /// CMA-ES generation cap.
    pub max_iterations: usize,
    /// Convergence: stop when the best cost of the last `stall_iterations` generations
    /// improved by less than `tol_cost` (s) and the best candidate is collision-free.
    pub stall_iterations: usize,
    pub tol_cost: f64,
    /// Initial CMA-ES step size in whitened coordinates.
    pub sigma0: f64,
    /// Penalty per evaluation point closer than `clearance` to an obstacle (plus
    /// `depth_penalty` per metre of `clearance − distance`, so that the search has a slope).
    pub collision_penalty: f64,
    pub depth_penalty: f64,
    /// Clearance the cost asks for at the evaluation points, m. The dense validation
    /// still counts only true contact; the margin keeps plans from grazing obstacles
    /// between the evaluation points.
    pub clearance: f64,
    /// Further searches from other seeds when the dense validation finds a collision;
    /// the first collision-free plan (else the shortest) is returned.
    pub restarts: usize,
    /// Penalty per unit of normalised position-limit violation, summed over points.
    pub limit_penalty: f64,
    /// Refinement rounds against collisions between the evaluation points, and the
    /// generation cap of each.
    pub refine_rounds: usize,
    pub refine_iterations: usize,
    /// Sampling step of the returned trajectory, s.
    pub dt: f64,
    pub seed: u64,
    /// Evaluate the population on the rayon pool (ignored without the `parallel` feature).
    pub parallel: bool,
}

impl Default for VpstoSettings {
    fn default() -> Self {
        VpstoSettings {
            dof: NA,
            n_knots: 10,
            population: 50,
            eval_points: 100,
            max_iterations: 100,
            stall_iterations: 15,
            tol_cost: 1e-3,
            sigma0: 0.5,
            collision_penalty: 100.0,
            depth_penalty: 1000.0,
            clearance: 0.01,
            restarts: 2,
            limit_penalty: 100.0,
            refine_rounds: 4,
            refine_iterations: 25,
            dt: 0.02,
            seed: 1,
            parallel: true,
        }
    }
}

/// Result of [`plan`].
#[derive(Clone, Debug)]
pub struct VpstoResult {
    /// The 8 free via-points `[q1 q2 q3 q4 q7]`.
    pub via_points: Vec<ActuatedVector>,
    pub trajectory: Trajectory,
    /// Duration T, s.
    pub duration: f64,
    /// Cost of the returned candidate (T when penalty-free).
    pub cost: f64,
    pub iterations: usize,
    pub stop: StopReason,
    /// Wall-clock compute time, s (searches and the dense validations that decide restarts).
    pub compute_time_s: f64,
    pub validation: Validation,
}

/// Cost of one crane candidate with its own scratch.
fn crane_cost(
    model: &Model,
    settings: &VpstoSettings,
    hanging: &HangingOffset,
    ro: &Rollouts,
    cand: usize,
    checker: &mut CollisionChecker,
    data: &mut Data,
) -> f64 {
    let limits = &model.limits;
    let v_max: Vec<f64> = ACTUATED.iter().map(|&i| limits.velocity[i]).collect();
    let a_max: Vec<f64> = limits.acceleration.iter().copied().collect();
    let t = ro.duration(cand, &v_max, &a_max);
    let k_pts = ro.n_phases();
    let mut penalty = 0.0;
    for p in ro.phases(cand) {
        let qa = ActuatedVector::from_iterator(p);
        let q = hanging.configuration(&qa);
        let (lo, hi) = limits.position_bounds(&q);
        for &i in &ACTUATED {
            let over = (lo[i] - q[i]).max(q[i] - hi[i]).max(0.0) / (hi[i] - lo[i]);
            penalty += settings.limit_penalty * over;
        }
        if let Some(d) = checker.clearance_below(model, data, &q, settings.clearance) {
            penalty += settings.collision_penalty + settings.depth_penalty * (settings.clearance - d);
        }
    }
    t + penalty / k_pts as f64 * 10.0
}

/// Plan a crane motion from actuated start `start` to `goal` among the obstacles of
/// `checker` (its scene), with the grapple at its hanging value; the result is densely
/// validated.
pub fn plan(
    model: &Model,
    checker: &CollisionChecker,
    start: &ActuatedVector,
    goal: &ActuatedVector,
    settings: &VpstoSettings,
) -> VpstoResult {
    plan_with(model, checker, start, goal, settings, &RunControl::default())
}

/// [`plan`] with a cancel flag (polled every generation: the best plan so far is
/// returned with `stop.kind = StopKind::Cancelled`) and progress (generations done over the
/// generation budget of one search with its refinements).
pub fn plan_with(
    model: &Model,
    checker: &CollisionChecker,
    start: &ActuatedVector,
    goal: &ActuatedVector,
    settings: &VpstoSettings,
    control: &RunControl,
) -> VpstoResult {
    let t0 = web_time::Instant::now();
    let hanging = HangingOffset::new(model);
    let limits = &model.limits;
    let v_max: Vec<f64> = ACTUATED.iter().map(|&i| limits.velocity[i]).collect();
    let a_max: Vec<f64> = limits.acceleration.iter().copied().collect();
    let space = ViaPointSpace::new(
        start.as_slice(),
        goal.as_slice(),
        &v_max,
        &a_max,
        settings.n_knots,
        settings.eval_points,
    );
    let x0 = initial_guess(model, checker, &space, settings, &hanging);
    let mut best: Option<(Attempt, Trajectory, Validation)> = None;
    let mut iterations = 0;
    let mut attempts = 0;
    for attempt in 0..=settings.restarts {
        attempts += 1;
        let seed = settings.seed.wrapping_add(1_000_003 * attempt as u64);
        let a =
            search_and_refine(model, checker, &space, &x0, start, goal, settings, &hanging, seed, control);
        iterations += a.iterations;
        let trajectory = crane_trajectory(&space.spline(&a.x), a.duration, settings.dt, &hanging);
        let validation = validate(model, &mut checker.clone(), &trajectory, goal);
        let better = match &best {
            None => true,
            Some((b, _, v)) => (validation.collision_free, -a.duration) > (v.collision_free, -b.duration),
        };
        let free = validation.collision_free;
        if better {
            best = Some((a, trajectory, validation));
        }
        if free || control.cancelled() {
            break;
        }
    }
    let (a, trajectory, validation) = best.expect("at least one attempt");
    let mut stop = a.stop;
    if attempts > 1 {
        stop.detail = format!("{}; {attempts} searches (restarts after a collision)", stop.detail);
    }
    let compute_time_s = t0.elapsed().as_secs_f64();
    VpstoResult {
        via_points: space.via_points(&a.x).iter().map(|v| ActuatedVector::from_column_slice(v)).collect(),
        trajectory,
        duration: a.duration,
        cost: a.cost,
        iterations,
        stop,
        compute_time_s,
        validation,
    }
}

/// One search with its refinement rounds.
struct Attempt {
    x: Vec<f64>,
    cost: f64,
    duration: f64,
    iterations: usize,
    stop: StopReason,
}

/// CMA-ES from `x0`, then refinement: collisions that slip between the K phases are found
/// by a dense check (1000 phases, exact collision query) and their phases (with
/// neighbours) join the evaluation set; a short search continues from the best candidate.
/// Same whitening throughout.
#[allow(clippy::too_many_arguments)]
fn search_and_refine(
    model: &Model,
    checker: &CollisionChecker,
    space: &ViaPointSpace,
    x0: &[f64],
    start: &ActuatedVector,
    goal: &ActuatedVector,
    settings: &VpstoSettings,
    hanging: &HangingOffset,
    seed: u64,
    control: &RunControl,
) -> Attempt {
    let budget = (settings.max_iterations + settings.refine_rounds * settings.refine_iterations).max(1);
    let done = std::cell::Cell::new(0usize);
    let progress = |it: usize| control.report((done.get() + it) as f64 / budget as f64);
    let search_control = RunControl { cancel: control.cancel, progress: None };
    let (mut xb, mut fb, mut iterations, mut stop) = search(
        model,
        checker,
        space,
        x0,
        settings,
        hanging,
        settings.sigma0,
        settings.max_iterations,
        seed,
        &search_control,
        &progress,
    );
    done.set(iterations);
    let mut phases = space.basis.phases.clone();
    for round in 0..settings.refine_rounds {
        if control.cancelled() {
            break;
        }
        let spline = space.spline(&xb);
        let extra = colliding_phases(model, checker, &spline, hanging, 1000);
        if extra.is_empty() {
            break;
        }
        phases.extend(extra);
        phases.sort_by(f64::total_cmp);
        phases.dedup();
        let refined = ViaPointSpace::with_phases(
            start.as_slice(),
            goal.as_slice(),
            &space.v_max,
            &space.a_max,
            settings.n_knots,
            &phases,
            settings.eval_points,
        );
        let (x, f, it, _) = search(
            model,
            checker,
            &refined,
            &xb,
            settings,
            hanging,
            settings.sigma0 * 0.2,
            settings.refine_iterations,
            seed + 1 + round as u64,
            &search_control,
            &progress,
        );
        done.set(done.get() + it);
        xb = x;
        fb = f;
        iterations += it;
        stop.detail = format!(
            "{}; refined {} time(s) against collisions between evaluation points",
            stop.detail.split("; refined").next().unwrap_or(""),
            round + 1
        );
    }
    // The search keeps the limits at the K phases (as the thesis and the reference); the
    // returned time scaling keeps them everywhere.
    let duration = space.spline(&xb).exact_min_duration(&space.v_max, &space.a_max);
    Attempt { x: xb, cost: fb, duration, iterations, stop }
}

/// Phases (of `n` uniform ones, with both neighbours) where the spline's configuration,
/// grapple hanging, collides.
fn colliding_phases(
    model: &Model,
    checker: &CollisionChecker,
    spline: &Spline,
    hanging: &HangingOffset,
    n: usize,
) -> Vec<f64> {
    let mut c = checker.clone();
    let mut d = Data::new(model);
    let mut out = Vec::new();
    for i in 0..n {
        let s = i as f64 / (n - 1) as f64;
        let (p, _, _) = spline.eval(s);
        let qa = ActuatedVector::from_iterator(p.iter().copied());
        if !c.collision_free(model, &mut d, &hanging.configuration(&qa)) {
            for k in [i.saturating_sub(1), i, (i + 1).min(n - 1)] {
                out.push(k as f64 / (n - 1) as f64);
            }
        }
    }
    out
}

/// One CMA-ES search over `space` from `x0`: (best x, its cost, generations, stop reason).
#[allow(clippy::too_many_arguments)]
fn search(
    model: &Model,
    checker: &CollisionChecker,
    space: &ViaPointSpace,
    x0: &[f64],
    settings: &VpstoSettings,
    hanging: &HangingOffset,
    sigma0: f64,
    max_iterations: usize,
    seed: u64,
    control: &RunControl,
    generation_done: &dyn Fn(usize),
) -> (Vec<f64>, f64, usize, StopReason) {
    let options = CmaesOptions {
        popsize: Some(settings.population),
        sigma0,
        max_iterations,
        tol_fun: 1e-9,
        tol_x: 1e-9,
        tol_fun_hist: None,
        active: true,
        seed,
    };
    // Scratch (checker + Data) pooled across the rayon workers: each task takes one (or
    // clones the template once) and returns it.
    let scratch = std::sync::Mutex::new(Vec::<(CollisionChecker, Data)>::new());
    let cost = |ro: &Rollouts, out: &mut [f64]| {
        let mut s = scratch.lock().unwrap().pop().unwrap_or_else(|| (checker.clone(), Data::new(model)));
        for (cand, v) in out.iter_mut().enumerate() {
            *v = crane_cost(model, settings, hanging, ro, cand, &mut s.0, &mut s.1);
        }
        scratch.lock().unwrap().push(s);
    };
    let mut es = Cmaes::new(x0, options);
    let mut ro = space.rollout(&[]);
    let mut values = vec![0.0; settings.population];
    let mut best_hist: Vec<f64> = Vec::new();
    let stop = loop {
        if let Some(s) = es.stop() {
            break s;
        }
        if control.cancelled() {
            break RunControl::cancelled_reason(format!("cancelled after {} generations", es.generation()));
        }
        generation_done(es.generation());
        let pop = es.ask().to_vec();
        eval_population(space, &pop, &mut values, settings.parallel, &mut ro, &cost);
        es.tell(&values);
        let (_, fb) = es.best();
        best_hist.push(fb);
        let n = best_hist.len();
        if n > settings.stall_iterations
            && best_hist[n - 1 - settings.stall_iterations] - fb < settings.tol_cost
            && is_penalty_free(space, es.best().0, model, checker, hanging)
        {
            break StopReason {
                kind: StopKind::Converged,
                detail: format!(
                    "best duration improved by < {:.0e} s over {} generations (after {n})",
                    settings.tol_cost, settings.stall_iterations
                ),
            };
        }
    };
    let (xb, fb) = es.best();
    (xb.to_vec(), fb, es.generation(), stop)
}

/// Initial CMA-ES mean: the cheapest of the straight line (thesis), a "boom first, slew
/// later" staggering, and a "lift, slew, lower" shape that raises the inner boom (q2) on the
/// way — the start has the grapple low over the truck bed between its stake walls, where a
/// straight line often sweeps the grapple through a wall. All three are via-point vectors
/// inside the position limits; CMA-ES refines from the best.
fn initial_guess(
    model: &Model,
    checker: &CollisionChecker,
    space: &ViaPointSpace,
    settings: &VpstoSettings,
    hanging: &HangingOffset,
) -> Vec<f64> {
    let nv = space.n_knots - 2;
    let (lo, hi) = (&model.limits.position_lower, &model.limits.position_upper);
    let mk = |f: &dyn Fn(usize, f64) -> f64| -> Vec<Vec<f64>> {
        (1..=nv)
            .map(|i| {
                let s = i as f64 / (space.n_knots - 1) as f64;
                (0..space.dof)
                    .map(|j| {
                        let (a, b) = (space.start[j], space.goal[j]);
                        let k = ACTUATED[j];
                        (a + (b - a) * f(j, s)).clamp(lo[k], hi[k])
                    })
                    .collect()
            })
            .collect()
    };
    let straight = mk(&|_, s| s);
    let staggered = mk(&|j, s| if j == 0 { ((s - 0.3) / 0.7).clamp(0.0, 1.0) } else { (s / 0.6).min(1.0) });
    let mut lift = mk(&|j, s| if j == 0 { ((s - 0.2) / 0.6).clamp(0.0, 1.0) } else { s });
    for (i, v) in lift.iter_mut().enumerate() {
        let s = (i + 1) as f64 / (space.n_knots - 1) as f64;
        let bump = 0.35 * (std::f64::consts::PI * s).sin();
        v[1] = (v[1] + bump).clamp(lo[1], hi[1]);
    }
    let mut c = checker.clone();
    let mut d = Data::new(model);
    let mut best = (f64::INFINITY, Vec::new());
    for via in [straight, staggered, lift] {
        let x = space.whiten(&via);
        let ro = space.rollout(&x);
        let cost = crane_cost(model, settings, hanging, &ro, 0, &mut c, &mut d);
        if cost < best.0 {
            best = (cost, x);
        }
    }
    best.1
}

fn is_penalty_free(
    space: &ViaPointSpace,
    x: &[f64],
    model: &Model,
    checker: &CollisionChecker,
    hanging: &HangingOffset,
) -> bool {
    let ro = space.rollout(x);
    let mut c = checker.clone();
    let mut d = Data::new(model);
    let settings = VpstoSettings::default();
    let t = ro.duration(0, &space.v_max, &space.a_max);
    (crane_cost(model, &settings, hanging, &ro, 0, &mut c, &mut d) - t).abs() < 1e-12
}
