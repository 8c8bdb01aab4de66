//! The two matrix products of VP-STO's generation loop that nalgebra's `gemm` does with
//! more work than they need, computed here with **the same bits** as that `gemm`:
//!
//! * [`lower_times`]: `σ · A Z` in CMA-ES `ask`, where `A` is a Cholesky factor (lower
//!   triangular): about 60 % of the multiply-adds;
//! * [`add_product`]: the knot quantities `C + Xᵀ W` of the rollout, an inner dimension of
//!   N − 2 = 8: without `matrixmultiply`'s packing of both operands and its buffer
//!   allocation on every call, which cost more than the 8 multiply-adds per entry; and
//!   CMA-ES's rank-μ term `C + Y_w Yᵀ` (n × λ by λ × n), without the packing.
//!
//! Why bit-identical matters: every seeded plan, data set and trained net depends on these
//! products, and the docs' figures are reproducible from their commands. For the sizes
//! where nalgebra hands the product to `matrixmultiply` (every dimension > 5), that crate
//! accumulates every entry from zero over ascending `k`, one multiply-add per `k` (fused
//! where [`gemm_fuses`]), and then writes `α·ab` (β = 0) or `ab + c` (α = β = 1) with one
//! rounding, whatever the tiling. The kernels below do exactly that; for other sizes (and
//! inner dimensions above `matrixmultiply`'s 256-long blocks) they call `gemm` itself.
//! Tests hold both to `gemm` bit for bit over shapes with and without partial blocks.

use nalgebra::{DMatrixView, DMatrixViewMut};

/// Whether `matrixmultiply` fuses its multiply-adds on this CPU: its AVX-512, AVX2+FMA and
/// NEON kernels do, its AVX and portable kernels do not.
pub(crate) fn gemm_fuses() -> bool {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        std::is_x86_feature_detected!("avx512f")
            || (std::is_x86_feature_detected!("fma") && std::is_x86_feature_detected!("avx2"))
    }
    #[cfg(target_arch = "aarch64")]
    {
        std::arch::is_aarch64_feature_detected!("neon")
    }
    #[cfg(not(any(target_arch = "x86", target_arch = "x86_64", target_arch = "aarch64")))]
    {
        false
    }
}

/// Whether nalgebra's `gemm` of an `m × k` by `k × n` product goes to `matrixmultiply` in
/// one block of `k` (its threshold: every dimension above 5; `matrixmultiply`'s f64 `kc`
/// is 256).
fn via_matrixmultiply(m: usize, k: usize, n: usize) -> bool {
    m > 5 && k > 5 && n > 5 && k <= 256
}

/// nalgebra's `out = α·A B + β·out` on column-major slices: `a` is (A, rows, inner), `b`
/// is (B, columns).
fn gemm(alpha: f64, a: (&[f64], usize, usize), b: (&[f64], usize), beta: f64, out: &mut [f64]) {
    let ((a, m, k), (b, n)) = (a, b);
    DMatrixViewMut::from_slice(out, m, n).gemm(
        alpha,
        &DMatrixView::from_slice(a, m, k),
        &DMatrixView::from_slice(b, k, n),
        beta,
    );
}

#[inline(always)]
fn madd<const FUSED: bool>(a: f64, b: f64, acc: f64) -> f64 {
    if FUSED { a.mul_add(b, acc) } else { acc + a * b }
}

/// `out = alpha · L Z` for a lower-triangular `L` (n × n, column-major, exact zeros above
/// the diagonal) and `Z` (n × m, column-major): `out.gemm(alpha, L, Z, 0.0)`'s bits.
///
/// Each block of 8 rows stops the sum at the block's last row: the terms it leaves out are
/// `0 · z`, which leave a sum that started at +0 unchanged (it is never −0).
pub(crate) fn lower_times(n: usize, l: &[f64], z: &[f64], alpha: f64, out: &mut [f64]) {
    assert!(n > 0 && l.len() == n * n && z.len().is_multiple_of(n) && out.len() == z.len());
    let m = z.len() / n;
    if !via_matrixmultiply(n, n, m) {
        return gemm(alpha, (l, n, n), (z, m), 0.0, out);
    }
    struct Op<'a, const FUSED: bool> {
        n: usize,
        l: &'a [f64],
        z: &'a [f64],
        alpha: f64,
        out: &'a mut [f64],
    }
    /// Rows `i0..i0 + R` of the `C` columns from `j0`, partial sums in registers.
    #[inline(always)]
    fn block<const R: usize, const C: usize, const FUSED: bool>(
        op: &mut Op<'_, FUSED>,
        i0: usize,
        j0: usize,
    ) {
        let n = op.n;
        let z: [&[f64]; C] = std::array::from_fn(|c| &op.z[(j0 + c) * n..(j0 + c + 1) * n]);
        let mut acc = [[0.0f64; R]; C];
        // `k` picks a column of L and an entry of each of the C columns of Z at once.
        #[allow(clippy::needless_range_loop)]
        for k in 0..(i0 + R).min(n) {
            let lk: &[f64; R] = op.l[k * n + i0..k * n + i0 + R].try_into().expect("block");
            let zk: [f64; C] = std::array::from_fn(|c| z[c][k]);
            for c in 0..C {
                for r in 0..R {
                    acc[c][r] = madd::<FUSED>(lk[r], zk[c], acc[c][r]);
                }
            }
        }
        for (c, acc) in acc.iter().enumerate() {
            let o = &mut op.out[(j0 + c) * n + i0..(j0 + c) * n + i0 + R];
            for r in 0..R {
                o[r] = op.alpha * acc[r];
            }
        }
    }
    impl<const FUSED: bool> pulp::WithSimd for Op<'_, FUSED> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(mut self, _: S) {
            const R: usize = 8;
            const C: usize = 4;
            let (n, m) = (self.n, self.z.len() / self.n);
            let mut i0 = 0;
            while i0 < n {
                let rows = (n - i0).min(R);
                let mut j0 = 0;
                while j0 < m {
                    let cols = (m - j0).min(C);
                    if rows == R && cols == C {
                        block::<R, C, FUSED>(&mut self, i0, j0);
                    } else if rows == R {
                        for j in j0..j0 + cols {
                            block::<R, 1, FUSED>(&mut self, i0, j);
                        }
                    } else {
                        for i in i0..i0 + rows {
                            for j in j0..j0 + cols {
                                block::<1, 1, FUSED>(&mut self, i, j);
                            }
                        }
                    }
                    j0 += cols;
                }
                i0 += rows;
            }
        }
    }
    let arch = pulp::Arch::new();
    if gemm_fuses() {
        arch.dispatch(Op::<true> { n, l, z, alpha, out })
    } else {
        arch.dispatch(Op::<false> { n, l, z, alpha, out })
    }
}

/// `out += X W` for `X` (rows × k), `W` (k × cols) and `out` (rows × cols), all
/// column-major: `out.gemm(1.0, X, W, 1.0)`'s bits.
pub(crate) fn add_product(rows: usize, k: usize, x: &[f64], w: &[f64], out: &mut [f64]) {
    assert_eq!(x.len(), rows * k, "X is rows × k");
    let cols = w.len().checked_div(k).unwrap_or_else(|| out.len() / rows.max(1));
    assert!(w.len() == k * cols && out.len() == rows * cols, "W is k × cols, out rows × cols");
    if rows == 0 || cols == 0 || k == 0 {
        return; // `gemm` with β = 1 leaves `out` as it is
    }
    if !via_matrixmultiply(rows, k, cols) {
        return gemm(1.0, (x, rows, k), (w, cols), 1.0, out);
    }
    struct Op<'a, const FUSED: bool> {
        rows: usize,
        k: usize,
        x: &'a [f64],
        w: &'a [f64],
        out: &'a mut [f64],
    }
    /// Rows `r0..r0 + R` of output column `j`: the k products accumulate in registers
    /// (R/4 independent chains with AVX2, so that the multiply-adds' latency overlaps),
    /// then one addition onto `out` for the rows from `from` on (a last block that overlaps
    /// the previous one adds only its new rows; a select over all R rows, since a loop
    /// with a run-time start would keep `acc` in memory).
    #[inline(always)]
    fn block<const R: usize, const FUSED: bool>(op: &mut Op<'_, FUSED>, r0: usize, from: usize, j: usize) {
        let (rows, k) = (op.rows, op.k);
        let wq = &op.w[j * k..(j + 1) * k];
        let mut acc = [0.0f64; R];
        for (l, &wl) in wq.iter().enumerate() {
            let xl: &[f64; R] = op.x[l * rows + r0..l * rows + r0 + R].try_into().expect("block");
            for r in 0..R {
                acc[r] = madd::<FUSED>(xl[r], wl, acc[r]);
            }
        }
        let skip = from - r0;
        let o: &mut [f64; R] = (&mut op.out[j * rows + r0..j * rows + r0 + R]).try_into().expect("block");
        for r in 0..R {
            o[r] = if r >= skip { o[r] + acc[r] } else { o[r] };
        }
    }
    impl<const FUSED: bool> pulp::WithSimd for Op<'_, FUSED> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(mut self, _: S) {
            // Per output column, blocks of 40 or 32 rows, then of 8, the last one overlapping;
            // with fewer than 8 rows, entry by entry.
            const R: usize = 8;
            let (rows, k) = (self.rows, self.k);
            let cols = self.out.len() / rows;
            for j in 0..cols {
                if rows < R {
                    for r in 0..rows {
                        let mut acc = 0.0;
                        for l in 0..k {
                            acc = madd::<FUSED>(self.x[l * rows + r], self.w[j * k + l], acc);
                        }
                        self.out[j * rows + r] += acc;
                    }
                    continue;
                }
                let mut r0 = 0;
                while r0 + 5 * R <= rows {
                    block::<{ 5 * R }, FUSED>(&mut self, r0, r0, j);
                    r0 += 5 * R;
                }
                while r0 + 4 * R <= rows {
                    block::<{ 4 * R }, FUSED>(&mut self, r0, r0, j);
                    r0 += 4 * R;
                }
                while r0 + R <= rows {
                    block::<R, FUSED>(&mut self, r0, r0, j);
                    r0 += R;
                }
                if r0 < rows {
                    block::<R, FUSED>(&mut self, rows - R, r0, j);
                }
            }
        }
    }
    let arch = pulp::Arch::new();
    if gemm_fuses() {
        arch.dispatch(Op::<true> { rows, k, x, w, out })
    } else {
        arch.dispatch(Op::<false> { rows, k, x, w, out })
    }
}

#[cfg(test)]
mod tests {
    use super::{add_product, gemm, lower_times};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::StandardNormal;

    fn normals(rng: &mut ChaCha8Rng, n: usize, scale: f64) -> Vec<f64> {
        (0..n).map(|_| rng.sample::<f64, _>(StandardNormal) * scale).collect()
    }

    fn same_bits(ours: &[f64], theirs: &[f64], what: &str) {
        for (k, (a, b)) in ours.iter().zip(theirs).enumerate() {
            assert_eq!(a.to_bits(), b.to_bits(), "{what}: entry {k}: {a} vs {b}");
        }
    }

    /// `σ L Z` with L lower triangular: nalgebra's `gemm` bits (the full product `ask` could use),
    /// for sizes with and without partial row blocks and candidate groups, sizes nalgebra
    /// keeps to itself, and the plain sum of the non-zero terms to rounding.
    #[test]
    fn lower_times_is_gemm_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for (n, m) in [(40, 50), (40, 7), (13, 6), (8, 6), (8, 4), (1, 3), (41, 1), (6, 6), (5, 50)] {
            let mut l = vec![0.0; n * n];
            for j in 0..n {
                for i in j..n {
                    l[j * n + i] = rng.sample::<f64, _>(StandardNormal) * 0.3;
                }
            }
            let z = normals(&mut rng, n * m, 1.0);
            let alpha = 0.37;
            let mut ours = vec![f64::NAN; n * m];
            lower_times(n, &l, &z, alpha, &mut ours);
            let mut theirs = vec![f64::NAN; n * m];
            gemm(alpha, (&l, n, n), (&z, m), 0.0, &mut theirs);
            same_bits(&ours, &theirs, &format!("lower_times n={n} m={m}"));
            for (e, a) in ours.iter().enumerate() {
                let (i, j) = (e % n, e / n);
                let plain: f64 = (0..=i).map(|k| l[k * n + i] * z[j * n + k]).sum::<f64>() * alpha;
                assert!((a - plain).abs() <= 1e-12 * (1.0 + plain.abs()), "n={n} m={m} ({i}, {j})");
            }
        }
    }

    /// `C + X W`: nalgebra's `gemm` bits over the rollout's shapes (D·λ × 8 by 8 × 10) and
    /// others with partial row blocks or below nalgebra's threshold, and the plain sum to
    /// rounding.
    #[test]
    fn add_product_is_gemm_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for (rows, k, cols) in [
            (250, 8, 10),
            (250, 8, 6),
            (40, 50, 40),
            (41, 25, 40),
            (80, 8, 3),
            (13, 7, 9),
            (6, 6, 6),
            (250, 3, 10),
            (4, 8, 10),
            (9, 300, 7),
        ] {
            let x = normals(&mut rng, rows * k, 1.0);
            let w = normals(&mut rng, k * cols, 0.5);
            let c = normals(&mut rng, rows * cols, 2.0);
            let mut ours = c.clone();
            add_product(rows, k, &x, &w, &mut ours);
            let mut theirs = c.clone();
            gemm(1.0, (&x, rows, k), (&w, cols), 1.0, &mut theirs);
            same_bits(&ours, &theirs, &format!("add_product {rows}x{k}x{cols}"));
            for (e, a) in ours.iter().enumerate() {
                let (i, j) = (e % rows, e / rows);
                let plain = c[e] + (0..k).map(|l| x[l * rows + i] * w[j * k + l]).sum::<f64>();
                assert!((a - plain).abs() <= 1e-12 * (1.0 + plain.abs()), "{rows}x{k}x{cols} ({i}, {j})");
            }
        }
    }
}
