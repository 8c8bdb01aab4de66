//! CMA-ES with full covariance and active (negative-weight) covariance update, after
//! Hansen, "The CMA Evolution Strategy: A Tutorial" (2016/2023), default parameters of its
//! Table 1 / eq. (53) for the active variant.
//!
//! Hand-written (rather than a crates.io crate) for three reasons: the active update with
//! negative weights, bit-exact determinism from a `rand_chacha` seed, and speed at the
//! problem size VP-STO needs (n = 40, λ = 50, ~1000 generations in tens of milliseconds).
//! For the latter the sampling factor is the lower Cholesky factor `A` of `C`
//! (`C = A Aᵀ`, `y = A z`) instead of the symmetric root `B D` of an eigendecomposition:
//! a Cholesky factorisation (n³/3) every generation is far cheaper than an eigen solve,
//! and `A⁻¹ y = z` is known exactly for every sample, which is what the step-size path
//! `p_σ` and the rescaling of the negative weights (`n / ‖A⁻¹ y‖²`) need. Under random
//! selection `z` is standard normal in any orthonormal frame, so the cumulation is
//! unbiased (as in the Cholesky-CMA-ES variants).

#![allow(clippy::needless_range_loop)] // index loops over several parallel arrays

use super::normal::Normals;
use super::products::{add_product, lower_times};
use crate::planners::{StopKind, StopReason};
use nalgebra::{DMatrix, DMatrixViewMut, DVectorView};

/// Options; `None` sizes take the tutorial defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct CmaesOptions {
    /// Population size λ (default `4 + ⌊3 ln n⌋`).
    pub popsize: Option<usize>,
    /// Initial step size σ₀.
    pub sigma0: f64,
    /// Generation cap.
    pub max_iterations: usize,
    /// Stop when the best values of the last `10 + ⌈30 n/λ⌉` generations and all values of
    /// the current one lie within this range.
    pub tol_fun: f64,
    /// Stop when `σ · max(|p_c,i|, sqrt(C_ii)) < tol_x` for every coordinate.
    pub tol_x: f64,
    /// Stop when the best-ever value improved by less than this over the last
    /// `10 + ⌈30 n/λ⌉` generations (pycma's `tolfunhist` on the best-so-far); `None` = off.
    pub tol_fun_hist: Option<f64>,
    /// Active CMA (negative weights for the worse half).
    pub active: bool,
    pub seed: u64,
}

impl Default for CmaesOptions {
    fn default() -> Self {
        CmaesOptions {
            popsize: None,
            sigma0: 0.5,
            max_iterations: 1000,
            tol_fun: 1e-11,
            tol_x: 1e-11,
            tol_fun_hist: None,
            active: true,
            seed: 1,
        }
    }
}

/// Result of [`Cmaes::minimize`].
#[derive(Clone, Debug, PartialEq)]
pub struct CmaesResult {
    /// Best point ever evaluated and its value.
    pub x_best: Vec<f64>,
    pub f_best: f64,
    /// Final distribution mean.
    pub mean: Vec<f64>,
    pub iterations: usize,
    pub evaluations: usize,
    pub stop: StopReason,
}

/// State of one CMA-ES run (ask/tell interface).
#[derive(Clone, Debug)]
pub struct Cmaes {
    n: usize,
    lambda: usize,
    mu: usize,
    /// λ recombination weights, sorted best first (negative tail when active).
    weights: Vec<f64>,
    mueff: f64,
    cc: f64,
    cs: f64,
    c1: f64,
    cmu: f64,
    damps: f64,
    chi_n: f64,
    mean: Vec<f64>,
    sigma: f64,
    /// Covariance, n × n row-major (symmetric).
    c: Vec<f64>,
    /// Lower Cholesky factor `A` of `c` (`C = A Aᵀ`).
    a_mat: DMatrix<f64>,
    pc: Vec<f64>,
    ps: Vec<f64>,
    /// Standard normal deviates from a `ChaCha8Rng` seeded with `options.seed`.
    rng: Normals,
    /// Standard-normal samples, λ × n (row per candidate).
    z: Vec<f64>,
    /// Candidates, λ × n (row per candidate).
    x: Vec<f64>,
    generation: usize,
    evaluations: usize,
    best_history: Vec<f64>,
    best_ever_history: Vec<f64>,
    last_values: Vec<f64>,
    x_best: Vec<f64>,
    f_best: f64,
    options: CmaesOptions,
    scratch: Scratch,
}

/// Buffers of [`Cmaes::tell`], kept between generations so that a generation allocates
/// nothing.
#[derive(Clone, Debug)]
struct Scratch {
    order: Vec<usize>,
    yw: Vec<f64>,
    zw: Vec<f64>,
    wk: Vec<(f64, usize)>,
    /// Selected steps `y` (n × m) and the same scaled by their weights.
    ys: DMatrix<f64>,
    ysw: DMatrix<f64>,
    /// `ys` transposed (m × n).
    yst: DMatrix<f64>,
    prev_c: Vec<f64>,
}

/// Lower Cholesky factor of the symmetric positive-definite `c` (n × n; symmetric, so
/// either storage order) into `l`, column-major with a zero upper triangle; false if not
/// positive definite.
///
/// Left-looking by columns: column `j` starts as `c`'s and has every finished column `k < j`
/// subtracted, scaled by `L[j][k]`, in ascending `k` — for each entry the same products in
/// the same order as the textbook row-by-row loop `s -= L[i][k] L[j][k]`, so the factor is
/// bit-identical to it, but blocks of rows are accumulated in registers down contiguous
/// columns and vectorise (dispatched by `pulp` to the CPU's widest level; no fused
/// multiply-adds).
fn cholesky(n: usize, c: &[f64], l: &mut [f64]) -> bool {
    struct Op<'a> {
        n: usize,
        c: &'a [f64],
        l: &'a mut [f64],
    }
    impl pulp::WithSimd for Op<'_> {
        type Output = bool;
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _: S) -> bool {
            // Rows of column j in blocks of B whose partial sums stay in registers while
            // the finished columns k < j are run through in ascending k, two blocks at a
            // time where they fit (independent chains: the subtractions' latency overlaps);
            // the last block ends at row n, overlapping the one before it and writing only
            // its new rows (the same expressions give the same bits). Below B rows, entry
            // by entry.
            const B: usize = 8;
            let Op { n, c, l } = self;
            #[inline(always)]
            fn rows<const R: usize>(n: usize, j: usize, i0: usize, c: &[f64], done: &[f64]) -> [f64; R] {
                let mut acc: [f64; R] = c[j * n + i0..j * n + i0 + R].try_into().expect("block");
                for k in 0..j {
                    let lk = &done[k * n..(k + 1) * n];
                    let ljk = lk[j];
                    let li: &[f64; R] = lk[i0..i0 + R].try_into().expect("block");
                    for m in 0..R {
                        acc[m] -= li[m] * ljk;
                    }
                }
                acc
            }
            for j in 0..n {
                let (done, rest) = l.split_at_mut(j * n);
                let col = &mut rest[..n];
                col[..j].iter_mut().for_each(|v| *v = 0.0);
                let mut i0 = j;
                if n >= B {
                    while i0 + 2 * B <= n {
                        col[i0..i0 + 2 * B].copy_from_slice(&rows::<{ 2 * B }>(n, j, i0, c, done));
                        i0 += 2 * B;
                    }
                    if i0 + B <= n {
                        col[i0..i0 + B].copy_from_slice(&rows::<B>(n, j, i0, c, done));
                        i0 += B;
                    }
                    if i0 < n {
                        let acc = rows::<B>(n, j, n - B, c, done);
                        let skip = B - (n - i0);
                        let dst: &mut [f64; B] = (&mut col[n - B..]).try_into().expect("block");
                        for m in 0..B {
                            dst[m] = if m >= skip { acc[m] } else { dst[m] };
                        }
                        i0 = n;
                    }
                }
                for i in i0..n {
                    let mut v = c[j * n + i];
                    for k in 0..j {
                        v -= done[k * n + i] * done[k * n + j];
                    }
                    col[i] = v;
                }
                let d = col[j];
                if d <= 0.0 || !d.is_finite() {
                    return false;
                }
                let ljj = d.sqrt();
                col[j] = ljj;
                for v in &mut col[j + 1..] {
                    *v /= ljj;
                }
            }
            true
        }
    }
    pulp::Arch::new().dispatch(Op { n, c, l })
}

impl Cmaes {
    pub fn new(x0: &[f64], options: CmaesOptions) -> Self {
        let n = x0.len();
        assert!(n >= 1, "CMA-ES needs at least one dimension");
        let nf = n as f64;
        let lambda = options.popsize.unwrap_or(4 + (3.0 * nf.ln()).floor() as usize).max(2);
        let mu = lambda / 2;
        let raw: Vec<f64> =
            (1..=lambda).map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln()).collect();
        let pos_sum: f64 = raw.iter().filter(|w| **w > 0.0).sum();
        let pos_sq: f64 = raw.iter().filter(|w| **w > 0.0).map(|w| w * w).sum();
        let mueff = pos_sum * pos_sum / pos_sq;
        let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
        let cs = (mueff + 2.0) / (nf + mueff + 5.0);
        let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
        let cmu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
        let damps = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let neg_sum: f64 = raw.iter().filter(|w| **w < 0.0).map(|w| -w).sum();
        let neg_sq: f64 = raw.iter().filter(|w| **w < 0.0).map(|w| w * w).sum();
        let weights = raw
            .iter()
            .map(|&w| {
                if w >= 0.0 {
                    w / pos_sum
                } else if options.active && neg_sum > 0.0 {
                    let mueff_neg = neg_sum * neg_sum / neg_sq;
                    let alpha_mu = 1.0 + c1 / cmu;
                    let alpha_mueff = 1.0 + 2.0 * mueff_neg / (mueff + 2.0);
                    let alpha_posdef = (1.0 - c1 - cmu) / (nf * cmu);
                    w * alpha_mu.min(alpha_mueff).min(alpha_posdef) / neg_sum
                } else {
                    0.0
                }
            })
            .collect();
        let mut c = vec![0.0; n * n];
        for i in 0..n {
            c[i * n + i] = 1.0;
        }
        let a_mat = DMatrix::identity(n, n);
        Cmaes {
            n,
            lambda,
            mu,
            weights,
            mueff,
            cc,
            cs,
            c1,
            cmu,
            damps,
            chi_n: nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf)),
            mean: x0.to_vec(),
            sigma: options.sigma0,
            c,
            a_mat,
            pc: vec![0.0; n],
            ps: vec![0.0; n],
            rng: Normals::seed_from_u64(options.seed),
            z: vec![0.0; lambda * n],
            x: vec![0.0; lambda * n],
            generation: 0,
            evaluations: 0,
            best_history: Vec::new(),
            best_ever_history: Vec::new(),
            last_values: Vec::new(),
            x_best: x0.to_vec(),
            f_best: f64::INFINITY,
            options,
            scratch: Scratch {
                order: Vec::with_capacity(lambda),
                yw: vec![0.0; n],
                zw: vec![0.0; n],
                wk: Vec::with_capacity(lambda),
                ys: DMatrix::zeros(n, 0),
                ysw: DMatrix::zeros(n, 0),
                yst: DMatrix::zeros(0, n),
                prev_c: vec![0.0; n * n],
            },
        }
    }

    pub fn dim(&self) -> usize {
        self.n
    }

    pub fn popsize(&self) -> usize {
        self.lambda
    }

    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    pub fn generation(&self) -> usize {
        self.generation
    }

    pub fn best(&self) -> (&[f64], f64) {
        (&self.x_best, self.f_best)
    }

    /// Sample a new population: λ candidates, row `i` = `&x[i*n..(i+1)*n]`.
    pub fn ask(&mut self) -> &[f64] {
        let (n, lambda) = (self.n, self.lambda);
        // `rand_distr::StandardNormal`'s deviates (ziggurat), bit for bit.
        self.rng.fill(&mut self.z[..lambda * n]);
        // X − m = σ A Z, A lower triangular (column per candidate: column-major storage
        // equals the row-per-candidate layout).
        lower_times(n, self.a_mat.as_slice(), &self.z, self.sigma, &mut self.x);
        for xk in self.x.chunks_exact_mut(n) {
            for (x, &m) in xk.iter_mut().zip(&self.mean) {
                *x += m;
            }
        }
        &self.x
    }

    /// The population of the last [`Cmaes::ask`].
    pub fn population(&self) -> &[f64] {
        &self.x
    }

    /// Update the distribution from the values of the last population (same order).
    ///
    /// Compiled for the CPU's widest SIMD level (`pulp`, as the kernels): element-wise
    /// loops without fused multiply-adds, so the same bits at every level.
    pub fn tell(&mut self, values: &[f64]) {
        struct Op<'a> {
            es: &'a mut Cmaes,
            values: &'a [f64],
        }
        impl pulp::WithSimd for Op<'_> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: pulp::Simd>(self, _: S) {
                self.es.tell_body(self.values)
            }
        }
        pulp::Arch::new().dispatch(Op { es: self, values })
    }

    #[inline(always)]
    fn tell_body(&mut self, values: &[f64]) {
        let (n, lambda) = (self.n, self.lambda);
        assert_eq!(values.len(), lambda, "one value per candidate");
        self.evaluations += lambda;
        let Scratch { order, yw, zw, wk, ys, ysw, yst, prev_c } = &mut self.scratch;
        order.clear();
        order.extend(0..lambda);
        order.sort_by(|&a, &b| values[a].total_cmp(&values[b]).then(a.cmp(&b)));
        let best = order[0];
        if values[best] < self.f_best {
            self.f_best = values[best];
            self.x_best.copy_from_slice(&self.x[best * n..(best + 1) * n]);
        }
        self.best_history.push(values[best]);
        self.best_ever_history.push(self.f_best);
        self.last_values.clear();
        self.last_values.extend_from_slice(values);

        let sigma = self.sigma;
        // Weighted mean steps in y and z space (positive weights only).
        yw.iter_mut().for_each(|v| *v = 0.0);
        zw.iter_mut().for_each(|v| *v = 0.0);
        for (r, &k) in order.iter().take(self.mu).enumerate() {
            let w = self.weights[r];
            let (xk, zk) = (&self.x[k * n..(k + 1) * n], &self.z[k * n..(k + 1) * n]);
            for (((yw, zw), (&x, &z)), &m) in
                yw.iter_mut().zip(zw.iter_mut()).zip(xk.iter().zip(zk)).zip(&self.mean)
            {
                *yw += w * (x - m) / sigma;
                *zw += w * z;
            }
        }
        for i in 0..n {
            self.mean[i] += sigma * yw[i];
        }
        let csn = (self.cs * (2.0 - self.cs) * self.mueff).sqrt();
        for i in 0..n {
            self.ps[i] = (1.0 - self.cs) * self.ps[i] + csn * zw[i];
        }
        let ps_norm = self.ps.iter().map(|v| v * v).sum::<f64>().sqrt();
        let g = (self.generation + 1) as f64;
        let hsig = ps_norm / (1.0 - (1.0 - self.cs).powf(2.0 * g)).sqrt() / self.chi_n
            < 1.4 + 2.0 / (n as f64 + 1.0);
        let ccn = (self.cc * (2.0 - self.cc) * self.mueff).sqrt();
        let hs = if hsig { 1.0 } else { 0.0 };
        for i in 0..n {
            self.pc[i] = (1.0 - self.cc) * self.pc[i] + hs * ccn * yw[i];
        }
        // Covariance: decay, rank one, rank μ with (rescaled) negative weights.
        let wsum: f64 = self.weights.iter().sum();
        let decay = 1.0 + self.c1 * (1.0 - hs) * self.cc * (2.0 - self.cc) - self.c1 - self.cmu * wsum;
        wk.clear();
        for (r, &k) in order.iter().enumerate() {
            let w = self.weights[r];
            if w == 0.0 {
                continue;
            }
            let w = if w < 0.0 {
                let zn2: f64 = self.z[k * n..(k + 1) * n].iter().map(|v| v * v).sum();
                w * n as f64 / zn2.max(1e-300)
            } else {
                w
            };
            wk.push((self.cmu * w, k));
        }
        let m = wk.len();
        if ys.ncols() != m {
            *ys = DMatrix::zeros(n, m);
            *ysw = DMatrix::zeros(n, m);
            *yst = DMatrix::zeros(m, n);
        }
        for ((&(w, k), y_col), yw_col) in
            wk.iter().zip(ys.as_mut_slice().chunks_exact_mut(n)).zip(ysw.as_mut_slice().chunks_exact_mut(n))
        {
            let xk = &self.x[k * n..(k + 1) * n];
            for (((y_out, yw_out), &x), (&m, &ywi)) in
                y_col.iter_mut().zip(yw_col.iter_mut()).zip(xk).zip(self.mean.iter().zip(yw.iter()))
            {
                // The mean before this generation's update, `m_new − σ y_w`.
                let y = (x - (m - sigma * ywi)) / sigma;
                *y_out = y;
                *yw_out = w * y;
            }
        }
        ys.transpose_to(yst);
        prev_c.copy_from_slice(&self.c);
        {
            let mut cm = DMatrixViewMut::from_slice(&mut self.c, n, n);
            let pc = DVectorView::from_slice(&self.pc, n);
            cm *= decay;
            cm.ger(self.c1, &pc, &pc, 1.0);
        }
        // The rank-μ term `C += Y_w Yᵀ`: `gemm`'s bits without its operand packing.
        add_product(n, m, ysw.as_slice(), yst.as_slice(), &mut self.c);
        let mut cm = DMatrixViewMut::from_slice(&mut self.c, n, n);
        // Exact symmetry.
        for i in 0..n {
            for j in 0..i {
                let v = 0.5 * (cm[(i, j)] + cm[(j, i)]);
                cm[(i, j)] = v;
                cm[(j, i)] = v;
            }
        }
        self.sigma *= ((self.cs / self.damps) * (ps_norm / self.chi_n - 1.0)).min(1.0).exp();
        if !cholesky(n, &self.c, self.a_mat.as_mut_slice()) {
            // Lost positive definiteness (rare with the rescaled negative weights): drop
            // this generation's covariance update.
            self.c.copy_from_slice(&self.scratch.prev_c);
            let ok = cholesky(n, &self.c, self.a_mat.as_mut_slice());
            debug_assert!(ok);
        }
        self.generation += 1;
    }

    /// A stop rule that applies now, if any.
    pub fn stop(&self) -> Option<StopReason> {
        let n = self.n;
        if self.generation >= self.options.max_iterations {
            return Some(StopReason {
                kind: StopKind::IterationCap,
                detail: format!("reached the cap of {} generations", self.options.max_iterations),
            });
        }
        let hist = 10 + (30.0 * n as f64 / self.lambda as f64).ceil() as usize;
        if self.best_history.len() >= hist {
            let recent = &self.best_history[self.best_history.len() - hist..];
            let lo = recent.iter().chain(&self.last_values).copied().fold(f64::INFINITY, f64::min);
            let hi = recent.iter().chain(&self.last_values).copied().fold(f64::NEG_INFINITY, f64::max);
            if hi - lo < self.options.tol_fun {
                return Some(StopReason {
                    kind: StopKind::TolFun,
                    detail: format!(
                        "function values of the last {hist} generations within {:.1e} after {} generations",
                        self.options.tol_fun, self.generation
                    ),
                });
            }
        }
        if let Some(tol) = self.options.tol_fun_hist
            && self.best_ever_history.len() > hist
        {
            let h = &self.best_ever_history;
            let gain = h[h.len() - 1 - hist] - h[h.len() - 1];
            if gain < tol {
                return Some(StopReason {
                    kind: StopKind::TolFunHist,
                    detail: format!(
                        "best value improved by {gain:.1e} < {tol:.1e} over the last {hist} generations (after {})",
                        self.generation
                    ),
                });
            }
        }
        if self.generation > 0
            && (0..n)
                .all(|i| self.sigma * self.pc[i].abs().max(self.c[i * n + i].sqrt()) < self.options.tol_x)
        {
            return Some(StopReason {
                kind: StopKind::TolX,
                detail: format!(
                    "search steps below {:.1e} after {} generations",
                    self.options.tol_x, self.generation
                ),
            });
        }
        None
    }

    /// Run until a stop rule applies. `f` gets the population (λ × n, row per candidate)
    /// and writes one value per candidate.
    pub fn minimize(mut self, mut f: impl FnMut(&[f64], &mut [f64])) -> CmaesResult {
        let mut values = vec![0.0; self.lambda];
        let stop = loop {
            if let Some(s) = self.stop() {
                break s;
            }
            self.ask();
            f(&self.x, &mut values);
            self.tell(&values);
        };
        CmaesResult {
            x_best: self.x_best,
            f_best: self.f_best,
            mean: self.mean,
            iterations: self.generation,
            evaluations: self.evaluations,
            stop,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::cholesky;
    use nalgebra::DMatrix;

    /// The column-oriented, SIMD-dispatched factor is the textbook row-by-row loop's bit
    /// for bit, and a Cholesky factor (nalgebra's, to rounding).
    #[test]
    fn cholesky_is_the_textbook_loop_bit_for_bit() {
        // Sizes with and without partial row blocks, and below one block.
        for n in [40, 41, 17, 16, 9, 8, 5, 1] {
            cholesky_case(n);
        }
    }

    fn cholesky_case(n: usize) {
        let b = DMatrix::from_fn(n, n, |i, j| ((i * 31 + j * 17) % 23) as f64 / 7.0 - 1.5);
        let c = &b * b.transpose() + DMatrix::identity(n, n) * 0.5;
        let mut l = vec![f64::NAN; n * n];
        assert!(cholesky(n, c.as_slice(), &mut l));
        // Textbook: L[i][j] = (c_ij − Σ_{k<j} L[i][k] L[j][k]) / L[j][j], row by row.
        let mut t = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..=i {
                let mut s = c[(i, j)];
                for k in 0..j {
                    s -= t[i * n + k] * t[j * n + k];
                }
                t[i * n + j] = if i == j { s.sqrt() } else { s / t[j * n + j] };
            }
        }
        let reference = c.clone().cholesky().expect("SPD").l();
        for i in 0..n {
            for j in 0..n {
                let ours = l[j * n + i];
                assert_eq!(ours.to_bits(), t[i * n + j].to_bits(), "L[{i}][{j}]");
                assert!((ours - reference[(i, j)]).abs() < 1e-12, "L[{i}][{j}] vs nalgebra");
            }
        }
        let mut not_pd = c.clone();
        not_pd[(n - 1, n - 1)] = -1.0;
        assert!(!cholesky(n, not_pd.as_slice(), &mut l));
    }
}
