//! Backward pass of the AL-iLQR: second-order expansion of each stage's augmented
//! Lagrangian (Gauss–Newton constraint Hessians) and the Riccati recursion for the gains.

use super::{AlIlqr, Gain};
use crate::dynamics::{NX, State};
use crate::model::{ActuatedVector, NA};
use crate::planners::ilqr::StateMatrix;
use nalgebra::{SMatrix, SVector};

const NZ: usize = NX + NA;
type ZVector = SVector<f64, NZ>;
type ZMatrix = SMatrix<f64, NZ, NZ>;

impl AlIlqr<'_> {
    /// Gradient and Gauss–Newton Hessian of stage k's AL cost with respect to z = [x; u].
    fn stage_expansion(&self, k: usize) -> (ZVector, ZMatrix) {
        let n = self.settings.horizon;
        let e = self.xs[k] - self.goal;
        let mut g = ZVector::zeros();
        let mut h = ZMatrix::zeros();
        let wx = if k == n { &self.weights.terminal } else { &self.weights.state };
        for i in 0..NX {
            g[i] = wx[i] * e[i];
            h[(i, i)] = wx[i];
        }
        if k < n {
            for i in 0..NA {
                g[NX + i] = self.weights.control[i] * self.us[k][i];
                h[(NX + i, NX + i)] = self.weights.control[i];
            }
        }
        let (lam, mu) = (&self.lambda[k], &self.mu[k]);
        for (i, r) in self.rows[k].iter().enumerate() {
            let c = r.value;
            let active = c > 0.0 || lam[i] > 0.0;
            let im = if active { mu[i] } else { 0.0 };
            let w = lam[i] + im * c;
            for (p, cp) in r.entries() {
                g[p] += w * cp;
                if im > 0.0 {
                    for (q, cq) in r.entries() {
                        h[(p, q)] += im * cp * cq;
                    }
                }
            }
        }
        (g, h)
    }

    /// Backward pass; on success fills gains and returns the expected decrease terms.
    pub(super) fn backward(&mut self) -> Option<(f64, f64)> {
        let n = self.settings.horizon;
        self.gains.resize(n, Gain::zeros());
        self.ff.resize(n, ActuatedVector::zeros());
        let (gn, hn) = self.stage_expansion(n);
        let mut vx: State = gn.fixed_rows::<NX>(0).into_owned();
        let mut vxx: StateMatrix = hn.fixed_view::<NX, NX>(0, 0).into_owned();
        let (mut dv1, mut dv2) = (0.0, 0.0);
        for k in (0..n).rev() {
            let (g, h) = self.stage_expansion(k);
            let (a, b) = (&self.a[k], &self.b[k]);
            let vxx_a = vxx * a;
            let vxx_b = vxx * b;
            let qx = g.fixed_rows::<NX>(0) + a.transpose() * vx;
            let qu = g.fixed_rows::<NA>(NX) + b.transpose() * vx;
            let qxx = h.fixed_view::<NX, NX>(0, 0) + a.transpose() * vxx_a;
            let quu = h.fixed_view::<NA, NA>(NX, NX) + b.transpose() * vxx_b;
            let qux = h.fixed_view::<NA, NX>(NX, 0) + b.transpose() * vxx_a;
            let quu_reg = quu + SMatrix::<f64, NA, NA>::identity() * self.rho;
            let chol = quu_reg.cholesky()?;
            let kk = -chol.solve(&qux);
            let d = -chol.solve(&qu);
            dv1 += d.dot(&qu);
            dv2 += 0.5 * d.dot(&(quu * d));
            vx = qx + kk.transpose() * (quu * d) + kk.transpose() * qu + qux.transpose() * d;
            let vxx_new = qxx + kk.transpose() * quu * kk + kk.transpose() * qux + qux.transpose() * kk;
            vxx = 0.5 * (vxx_new + vxx_new.transpose());
            self.gains[k] = kk;
            self.ff[k] = d;
        }
        Some((dv1, dv2))
    }
}
