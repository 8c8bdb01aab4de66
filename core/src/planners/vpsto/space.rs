//! The search space of VP-STO: whitened free via-points of a clamped cubic spline between
//! fixed start and goal ([`ViaPointSpace`]), the map between whitened coordinates and
//! via-points, and the rollout of a whole population into [`Rollouts`] by one small matrix
//! product per knot quantity.

use super::products;
use super::rollout::{Extremes, Rollouts, SegmentSamples};
use crate::trajectory::{MinAccelerationPrior, Spline, SplineBasis};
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
    /// A box (centre, half-extent per joint) whose phases inside every rollout counts
    /// ([`Self::counting_box`]).
    counted_box: Option<(Vec<f64>, Vec<f64>)>,
}

impl ViaPointSpace {
    pub fn new(start: &[f64], goal: &[f64], v_max: &[f64], a_max: &[f64], n_knots: usize, k: usize) -> Self {
        Self::with_phases(start, goal, v_max, a_max, n_knots, &crate::trajectory::uniform_phases(k), k)
    }

    /// The same space (boundary values, limits, knots) evaluated at other `phases`, with
    /// the prior of `k_prior` uniform phases: what the refinement rounds search over.
    pub fn at_phases(&self, phases: &[f64], k_prior: usize) -> Self {
        Self::with_phases(&self.start, &self.goal, &self.v_max, &self.a_max, self.n_knots, phases, k_prior)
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
            counted_box: None,
        }
    }

    /// The same space whose rollouts also count, per candidate, the phases at which all
    /// joints lie strictly inside the box `|q_j − center_j| < half_j`
    /// ([`Rollouts::box_counts`]: [`Rollouts::count_inside_box`]'s values, bit for bit). A
    /// population of 8 candidates or more (of at most 8 joints) is then rolled out and
    /// counted in one pass that keeps no positions ([`Rollouts::has_positions`] is false):
    /// what a cost that needs only the box test (the reference mirror's) gains from.
    pub fn counting_box(mut self, center: &[f64], half: &[f64]) -> Self {
        assert!(center.len() == self.dof && half.len() == self.dof, "one box extent per joint");
        self.counted_box = Some((center.to_vec(), half.to_vec()));
        self
    }

    /// The box of [`Self::counting_box`], if any.
    pub fn counted_box(&self) -> Option<(&[f64], &[f64])> {
        self.counted_box.as_ref().map(|(c, h)| (&c[..], &h[..]))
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
            box_counts: Vec::new(),
        };
        self.rollout_into(pop, &mut ro);
        ro
    }

    /// [`Self::rollout`] into reused buffers (no allocation once they have the size): the
    /// optimiser calls this every generation. The knot quantities are three small products
    /// `Xᵀ W` (D·λ × N each, `products::add_product`: `gemm`'s bits); the positions at the
    /// K phases follow from them segment by segment (`SegmentSamples::evaluate`).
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
        ro.box_counts.clear();
        if let Some((center, half)) = &self.counted_box
            && cands >= 8
        {
            ro.pos.clear();
            ro.box_counts.resize(cands, 0.0);
            let (q, v, a) = (ro.knot_pos.as_slice(), ro.knot_vel.as_slice(), ro.knot_acc.as_slice());
            let (seg, ext, counts) = (&self.segments, &mut ro.extremes, &mut ro.box_counts[..]);
            macro_rules! fused {
                ($($d:literal)*) => {
                    match self.dof {
                        $($d => return seg.evaluate_box::<$d>(cands, q, v, a, center, half, ext, counts),)*
                        _ => {}
                    }
                };
            }
            fused!(1 2 3 4 5 6 7 8);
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
        if let Some((center, half)) = &self.counted_box {
            ro.box_counts.resize(cands, 0.0);
            let mut counts = std::mem::take(&mut ro.box_counts);
            ro.count_inside_box(center, half, &mut counts);
            ro.box_counts = counts;
        }
    }
}
