//! Backward pass of the AL-iLQR: second-order expansion of each stage's augmented
//! Lagrangian (Gauss–Newton constraint Hessians) and the Riccati recursion for the gains.
//!
//! The recursion exploits the structure of the step (4.10): every row of `A` and `B` but
//! the four rows of `q5, q6, q̇5, q̇6` (the non-actuated accelerations, [`DENSE`]) is the
//! double integrator — `A` has `1` on the diagonal and `Ts` at `(i, 7 + i)`, `B` has
//! `½Ts²` at `(a_k, k)` and `Ts` at `(7 + a_k, k)` for the actuated joint `a_k`. Products
//! with `A`, `B` from the right are column operations on the left factor
//! ([`right_mul_a`], [`right_mul_b`]): 4 dense rows instead of 14, and all of
//! `Aᵀ V A`, `Bᵀ V A`, `Bᵀ V B` are formed from `M = V A`, `N = V B` (`V` symmetric).
//! The stage expansion keeps the blocks `H_xx`, `H_ux`, `H_uu` apart (the state rows
//! only touch `x`, the control rows only `u`) and skips rows that contribute nothing.

use super::{AlIlqr, Gain};
use crate::dynamics::{NX, State};
use crate::model::{ACTUATED, ActuatedVector, NA, NON_ACTUATED, NQ};
use crate::planners::ilqr::{ControlMatrix, StateMatrix};
use nalgebra::SMatrix;

/// Rows of `A`, `B` that are not the double integrator: `q5, q6, q̇5, q̇6`.
pub(crate) const DENSE: [usize; 4] =
    [NON_ACTUATED[0], NON_ACTUATED[1], NQ + NON_ACTUATED[0], NQ + NON_ACTUATED[1]];

const fn is_dense(i: usize) -> bool {
    let j = i % NQ;
    j == NON_ACTUATED[0] || j == NON_ACTUATED[1]
}

/// `P A` for `A` with the structure of [`linearize`](crate::planners::ilqr::linearize):
/// rows outside [`DENSE`] are `e_j` (+ `A[j, 7 + j] e_{7+j}` for a position row).
pub(crate) fn right_mul_a<const R: usize>(p: &SMatrix<f64, R, NX>, a: &StateMatrix) -> SMatrix<f64, R, NX> {
    let mut out = SMatrix::<f64, R, NX>::zeros();
    for c in 0..NX {
        let mut col = out.column_mut(c);
        if !is_dense(c) {
            col.copy_from(&p.column(c));
        }
        if c >= NQ && !is_dense(c - NQ) {
            col.axpy(a[(c - NQ, c)], &p.column(c - NQ), 1.0);
        }
        for &d in &DENSE {
            col.axpy(a[(d, c)], &p.column(d), 1.0);
        }
    }
    out
}

/// `P B` for `B` with the structure of [`linearize`](crate::planners::ilqr::linearize):
/// outside [`DENSE`], column k has entries only at `a_k` and `7 + a_k`.
pub(crate) fn right_mul_b<const R: usize>(p: &SMatrix<f64, R, NX>, b: &ControlMatrix) -> SMatrix<f64, R, NA> {
    let mut out = SMatrix::<f64, R, NA>::zeros();
    for (k, &i) in ACTUATED.iter().enumerate() {
        let mut col = out.column_mut(k);
        col.copy_from(&(p.column(i) * b[(i, k)]));
        col.axpy(b[(NQ + i, k)], &p.column(NQ + i), 1.0);
        for &d in &DENSE {
            col.axpy(b[(d, k)], &p.column(d), 1.0);
        }
    }
    out
}

/// Does `(A, B)` have the structure [`right_mul_a`] and [`right_mul_b`] rely on?
pub(crate) fn has_step_structure(a: &StateMatrix, b: &ControlMatrix) -> bool {
    for j in (0..NX).filter(|&j| !is_dense(j)) {
        for c in 0..NX {
            let allowed = c == j || (j < NQ && c == j + NQ);
            if !allowed && a[(j, c)] != 0.0 || c == j && a[(j, c)] != 1.0 {
                return false;
            }
        }
        for (k, &i) in ACTUATED.iter().enumerate() {
            if j != i && j != NQ + i && b[(j, k)] != 0.0 {
                return false;
            }
        }
    }
    true
}

/// Gradient and Gauss–Newton Hessian blocks of one stage's AL cost.
struct Expansion {
    gx: State,
    gu: ActuatedVector,
    hxx: StateMatrix,
    hux: SMatrix<f64, NA, NX>,
    huu: SMatrix<f64, NA, NA>,
}

impl AlIlqr<'_> {
    /// Gradient and Gauss–Newton Hessian of stage k's AL cost with respect to z = [x; u].
    fn stage_expansion(&self, k: usize, e: &mut Expansion) {
        let n = self.settings.horizon;
        let dx = self.xs[k] - self.goal;
        let wx = if k == n { &self.weights.terminal } else { &self.weights.state };
        e.gx = wx.component_mul(&dx);
        e.hxx = StateMatrix::from_diagonal(wx);
        e.hux.fill(0.0);
        if k < n {
            e.gu = self.weights.control.component_mul(&self.us[k]);
            e.huu = SMatrix::from_diagonal(&self.weights.control);
        } else {
            e.gu.fill(0.0);
            e.huu.fill(0.0);
        }
        let (lam, mu) = (&self.lambda[k], &self.mu[k]);
        for (i, r) in self.rows[k].iter().enumerate() {
            let c = r.value;
            let active = c > 0.0 || lam[i] > 0.0;
            if !active {
                // λ = 0 and I_μ = 0: no gradient, no Hessian.
                continue;
            }
            let im = mu[i];
            let w = lam[i] + im * c;
            for (p, cp) in r.entries() {
                if p < NX {
                    e.gx[p] += w * cp;
                } else {
                    e.gu[p - NX] += w * cp;
                }
                if im > 0.0 {
                    for (q, cq) in r.entries() {
                        let v = im * cp * cq;
                        match (p < NX, q < NX) {
                            (true, true) => e.hxx[(p, q)] += v,
                            (false, false) => e.huu[(p - NX, q - NX)] += v,
                            (false, true) => e.hux[(p - NX, q)] += v,
                            (true, false) => {} // the transpose of the case above
                        }
                    }
                }
            }
        }
    }

    /// Backward pass; on success fills gains and returns the expected decrease terms.
    pub(super) fn backward(&mut self) -> Option<(f64, f64)> {
        let n = self.settings.horizon;
        self.gains.resize(n, Gain::zeros());
        self.ff.resize(n, ActuatedVector::zeros());
        let mut e = Expansion {
            gx: State::zeros(),
            gu: ActuatedVector::zeros(),
            hxx: StateMatrix::zeros(),
            hux: SMatrix::zeros(),
            huu: SMatrix::zeros(),
        };
        self.stage_expansion(n, &mut e);
        let mut vx: State = e.gx;
        let mut vxx: StateMatrix = e.hxx;
        let (mut dv1, mut dv2) = (0.0, 0.0);
        for k in (0..n).rev() {
            self.stage_expansion(k, &mut e);
            let (a, b) = (&self.a[k], &self.b[k]);
            debug_assert!(has_step_structure(a, b), "A, B of stage {k} lack the step's structure");
            // M = V A, N = V B; V is symmetric, so Mᵀ = Aᵀ V.
            let m = right_mul_a(&vxx, a);
            let mt = m.transpose();
            let nn = right_mul_b(&vxx, b);
            let vt = vx.transpose();
            let qx = e.gx + right_mul_a(&vt, a).transpose();
            let qu = e.gu + right_mul_b(&vt, b).transpose();
            let qxx = e.hxx + right_mul_a(&mt, a).transpose();
            let quu = e.huu + right_mul_b(&nn.transpose(), b);
            let qux = e.hux + right_mul_b(&mt, b).transpose();
            let quu_reg = quu + SMatrix::<f64, NA, NA>::identity() * self.rho;
            let chol = quu_reg.cholesky()?;
            let kk = -chol.solve(&qux);
            let d = -chol.solve(&qu);
            let quu_d = quu * d;
            dv1 += d.dot(&qu);
            dv2 += 0.5 * d.dot(&quu_d);
            vx = qx + kk.tr_mul(&quu_d) + kk.tr_mul(&qu) + qux.tr_mul(&d);
            // V = sym(Q_xx + Kᵀ Q_uu K + Kᵀ Q_ux + Q_uxᵀ K), upper triangle mirrored.
            let t = quu * kk + qux;
            for j in 0..NX {
                for i in 0..=j {
                    let mut s = 0.5 * (qxx[(i, j)] + qxx[(j, i)]);
                    for r in 0..NA {
                        s += 0.5 * (kk[(r, i)] * t[(r, j)] + kk[(r, j)] * t[(r, i)])
                            + 0.5 * (qux[(r, i)] * kk[(r, j)] + qux[(r, j)] * kk[(r, i)]);
                    }
                    vxx[(i, j)] = s;
                    vxx[(j, i)] = s;
                }
            }
            self.gains[k] = kk;
            self.ff[k] = d;
        }
        Some((dv1, dv2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::join_state;
    use crate::model::{JointVector, Model};
    use crate::planners::ilqr::{LinearizeScratch, linearize};

    #[test]
    fn structured_products_equal_dense_ones() {
        let model = Model::default_crane();
        let mut s = LinearizeScratch::new(&model);
        let l = &model.limits;
        for t in 0..5 {
            let f = |i: usize| ((i * 7 + t * 13) % 11) as f64 / 11.0;
            let mut q = JointVector::from_fn(|i, _| {
                l.position_lower[i] + f(i) * (l.position_upper[i] - l.position_lower[i])
            });
            q[4] += crate::model::Limits::q5_hanging(q[1], q[2]);
            let qd = JointVector::from_fn(|i, _| (f(i + 3) - 0.5) * l.velocity[i]);
            let u = ActuatedVector::from_fn(|i, _| (f(i + 5) - 0.5) * l.acceleration[i]);
            let (_, a, b) = linearize(&model, &mut s, &join_state(&q, &qd), &u);
            assert!(has_step_structure(&a, &b));
            let p = StateMatrix::from_fn(|i, j| ((i * 3 + j * 5 + t) % 17) as f64 - 8.0);
            let scale = 1.0 + p.amax();
            assert!((right_mul_a(&p, &a) - p * a).amax() < 1e-12 * scale);
            assert!((right_mul_b(&p, &b) - p * b).amax() < 1e-12 * scale);
            let v = p.row(3).into_owned();
            assert!((right_mul_a(&v, &a) - v * a).amax() < 1e-12 * scale);
        }
    }
}
