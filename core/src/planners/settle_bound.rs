//! A certificate that a settling grapple stays clear of the scene for good.
//!
//! With the crane at rest the grapple is a damped 2-DoF pendulum (q5, q6): no actuated
//! joint moves, friction is viscous with non-negative coefficients, so its energy
//! `T + V` can only fall. Every configuration it reaches later has `V(q5, q6) ≤ V(now) +
//! T(now)`. [`settling_clear`] covers the torus of (q5, q6) with cells, drops those where
//! the potential exceeds that budget everywhere, and certifies every other cell clear of
//! the scene by the motion bound of [`CollisionChecker::bodies_clear_around`] (the
//! grapple's bodies moved from the cell's centre to anywhere in it); cells that are
//! neither are split. Where every cell is dropped or certified, no configuration of the
//! rest of the settling, however long, touches an obstacle.
//!
//! The potential with the actuated joints fixed is a trigonometric polynomial of degree 1
//! in each of q5 and q6 (each body's centre of mass is linear in the entries of the two
//! joint rotations): `V = Σ c_kl f_k(q5) f_l(q6)`, `f = (1, cos, sin)`, fitted exactly
//! from 9 kinematics evaluations ([`PendulumPotential`]); its gradient bounds give each
//! cell's lower bound.
//!
//! The certificate is about the exact dynamics. The settling tail that
//! [`super::swing::SwingReplay`] integrates is RK4 with 20 ms steps (ωh ≈ 0.06; over a
//! plan's motion 3e-7 rad from 64 steps per interval, tests/swing.rs), so its error over a
//! tail stays orders of magnitude below the 3e-4 rad that would move a grapple point 3 m from
//! the pivot by the clearance margin [`CLEAR_MARGIN_M`] (1 mm); the energy budget carries a
//! 1 % slack.

use crate::collision::CollisionChecker;
use crate::dynamics::{first_non_actuated_body, non_actuated_block_after_fk};
use crate::kinematics::{forward_kinematics, forward_kinematics_from, potential_energy};
use crate::model::{Data, JointVector, Model, NON_ACTUATED};
use std::f64::consts::{FRAC_PI_2, PI};

/// Clearance every certified configuration keeps beyond the motion bound, m.
pub const CLEAR_MARGIN_M: f64 = 1e-3;
/// Relative slack on the energy budget.
const ENERGY_SLACK: f64 = 0.01;
/// Cells per axis of the first grid over the full turn of q5 and of q6.
const FIRST_GRID: usize = 16;
/// Smallest cell half-width split further, rad; a cell below it that is neither dropped
/// nor certified fails the certificate.
const MIN_HALF_WIDTH: f64 = 2e-3;
/// Most collision queries one certificate may run (it fails beyond).
const MAX_QUERIES: usize = 256;

/// The grapple's potential over (q5, q6) with the actuated joints fixed, relative to a
/// reference value: `Σ c_kl f_k(q5) f_l(q6)` with `f = (1, cos, sin)`.
#[derive(Clone, Debug, PartialEq)]
pub struct PendulumPotential {
    c: [[f64; 3]; 3],
    /// Bounds of `|∂V/∂q5|` and `|∂V/∂q6|` over the whole torus.
    lip: [f64; 2],
}

impl PendulumPotential {
    /// The potential of the bodies `pendulum` (those moved by q5) at the actuated joints
    /// of `q`, less `v0`, fitted from the kinematics at q5, q6 ∈ {0, π/2, π}. Leaves `data`
    /// with the kinematics of the last of those configurations.
    pub fn new(model: &Model, data: &mut Data, q: &JointVector, pendulum: &[usize], v0: f64) -> Self {
        let [i5, i6] = NON_ACTUATED;
        let angles = [0.0, FRAC_PI_2, PI];
        let mut v = [[0.0; 3]; 3];
        for (i, &a) in angles.iter().enumerate() {
            for (j, &b) in angles.iter().enumerate() {
                let mut qq = *q;
                (qq[i5], qq[i6]) = (a, b);
                forward_kinematics(model, data, &qq);
                v[i][j] = potential_energy(model, data, pendulum) - v0;
            }
        }
        // g(0) = c0 + c1, g(π/2) = c0 + c2, g(π) = c0 − c1.
        let solve = |g: [f64; 3]| {
            let c0 = 0.5 * (g[0] + g[2]);
            [c0, 0.5 * (g[0] - g[2]), g[1] - c0]
        };
        let rows = v.map(solve);
        let mut c = [[0.0; 3]; 3];
        for l in 0..3 {
            let col = solve([rows[0][l], rows[1][l], rows[2][l]]);
            for k in 0..3 {
                c[k][l] = col[k];
            }
        }
        let lip =
            [(0..3).map(|l| c[1][l].hypot(c[2][l])).sum(), (0..3).map(|k| c[k][1].hypot(c[k][2])).sum()];
        PendulumPotential { c, lip }
    }

    /// The potential at (q5, q6), less the reference.
    pub fn value(&self, q5: f64, q6: f64) -> f64 {
        let (s5, c5) = q5.sin_cos();
        let (s6, c6) = q6.sin_cos();
        let (f5, f6) = ([1.0, c5, s5], [1.0, c6, s6]);
        self.c.iter().zip(f5).map(|(row, a)| a * row.iter().zip(f6).map(|(c, b)| c * b).sum::<f64>()).sum()
    }

    /// A lower bound of the potential over the cell of half-width `h` around (q5, q6).
    fn lower_bound(&self, q5: f64, q6: f64, h: f64) -> f64 {
        let v = self.value(q5, q6);
        v - (self.lip[0] + self.lip[1]) * h - 1e-12 * (v.abs() + self.lip[0] + self.lip[1])
    }
}

/// Is every configuration a grapple settling from `(q, qd)` can reach, with the crane at
/// rest at `q`'s actuated joints, at least [`CLEAR_MARGIN_M`] (plus the motion bound) from
/// every obstacle, for the crane bodies `grapple` (those on the grapple's subtree)? `qd`'s
/// actuated entries must be zero. `false` where it cannot tell (the certificate's query
/// budget spent, a cell too small to split, a body without a motion bound, friction that
/// is not dissipative); `data` is scratch.
pub fn settling_clear(
    model: &Model,
    checker: &mut CollisionChecker,
    data: &mut Data,
    q: &JointVector,
    qd: &JointVector,
    grapple: &[usize],
) -> bool {
    let [i5, i6] = NON_ACTUATED;
    // Dissipative friction only (a NaN coefficient is not).
    if !NON_ACTUATED.iter().all(|&i| model.viscous_friction[i] >= 0.0) {
        return false;
    }
    let Some(first) = first_non_actuated_body(model) else { return false };
    let pendulum = model.bodies_moved_by(i5);
    forward_kinematics(model, data, q);
    let d = non_actuated_block_after_fk(model, data);
    let w = nalgebra::Vector2::new(qd[i5], qd[i6]);
    let kinetic = 0.5 * w.dot(&(d * w));
    let v_now = potential_energy(model, data, &pendulum);
    if !(kinetic.is_finite() && v_now.is_finite()) {
        return false;
    }
    // Relative to now: every later configuration has V − V(now) ≤ T(now).
    let pot = PendulumPotential::new(model, data, q, &pendulum, v_now);
    let budget = kinetic * (1.0 + ENERGY_SLACK) + 1e-9 * (1.0 + v_now.abs());
    forward_kinematics(model, data, q);

    let h0 = PI / FIRST_GRID as f64;
    let mut cells: Vec<(f64, f64, f64)> = Vec::with_capacity(4 * FIRST_GRID * FIRST_GRID);
    for i in 0..FIRST_GRID {
        for j in 0..FIRST_GRID {
            let a = q[i5] - PI + h0 * (2 * i + 1) as f64;
            let b = q[i6] - PI + h0 * (2 * j + 1) as f64;
            cells.push((a, b, h0));
        }
    }
    let mut queries = 0;
    let mut qc = *q;
    while let Some((a, b, h)) = cells.pop() {
        if pot.lower_bound(a, b, h) > budget {
            continue;
        }
        queries += 1;
        if queries > MAX_QUERIES {
            return false;
        }
        (qc[i5], qc[i6]) = (a, b);
        forward_kinematics_from(model, data, &qc, first);
        let mut half = JointVector::zeros();
        (half[i5], half[i6]) = (h, h);
        if checker.bodies_clear_around(model, data, &qc, &half, grapple, CLEAR_MARGIN_M) {
            continue;
        }
        // A reachable centre that is not clear itself: no split can certify it.
        if h < MIN_HALF_WIDTH
            || (pot.value(a, b) <= budget
                && !checker.bodies_clear_around(
                    model,
                    data,
                    &qc,
                    &JointVector::zeros(),
                    grapple,
                    CLEAR_MARGIN_M,
                ))
        {
            return false;
        }
        let g = 0.5 * h;
        for (da, db) in [(-g, -g), (-g, g), (g, -g), (g, g)] {
            cells.push((a + da, b + db, g));
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::hanging_equilibrium;
    use crate::model::assemble;
    use rand::{Rng, SeedableRng};

    /// The fitted polynomial is the potential from forward kinematics, anywhere on the torus.
    #[test]
    fn the_potential_is_a_degree_one_trigonometric_polynomial() {
        let model = Model::default_crane();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut data = Data::new(&model);
        let pendulum = model.bodies_moved_by(NON_ACTUATED[0]);
        for _ in 0..20 {
            let qa = model.limits.sample_actuated(&mut rng);
            let q = assemble(&qa, 0.0, 0.0);
            let pot = PendulumPotential::new(&model, &mut data, &q, &pendulum, 0.0);
            for _ in 0..20 {
                let (a, b) = (rng.random_range(-PI..PI), rng.random_range(-PI..PI));
                forward_kinematics(&model, &mut data, &assemble(&qa, a, b));
                let exact = potential_energy(&model, &data, &pendulum);
                assert!((pot.value(a, b) - exact).abs() <= 1e-9 * exact.abs().max(1.0), "{a} {b}");
                // The gradient bounds hold (finite differences).
                let e = 1e-6;
                let g5 = (pot.value(a + e, b) - pot.value(a - e, b)) / (2.0 * e);
                let g6 = (pot.value(a, b + e) - pot.value(a, b - e)) / (2.0 * e);
                assert!(g5.abs() <= pot.lip[0] * (1.0 + 1e-6) && g6.abs() <= pot.lip[1] * (1.0 + 1e-6));
            }
            // Its minimum is the hanging equilibrium's.
            let eq = hanging_equilibrium(&model, &qa);
            let v_eq = pot.value(eq.q5, eq.q6);
            for _ in 0..50 {
                let (a, b) = (rng.random_range(-PI..PI), rng.random_range(-PI..PI));
                assert!(pot.value(a, b) >= v_eq - 1e-9 * v_eq.abs().max(1.0));
            }
        }
    }
}
