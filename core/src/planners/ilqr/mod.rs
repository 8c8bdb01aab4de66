//! Augmented-Lagrangian iLQR (thesis §2.2, eq. 2.6) on the crane's discrete dynamics
//! (4.10) with (4.9), with the inequality constraints (4.11)–(4.14), run as MPC.
//!
//! * [`linearize`]: exact Jacobians `A = ∂x⁺/∂x`, `B = ∂x⁺/∂u` of [`crate::dynamics::step`]
//!   (one tangent pass of the Newton–Euler recursion for the state, the mass matrix for
//!   the controls).
//! * [`constraints`]: collision, state and control limits as rows `c ≤ 0` with sparse
//!   gradients.
//! * [`al_ilqr`]: the solver (ALTRO-style dual/penalty updates).
//! * [`guess`]: the lift–swing–lower initial control guess (over the stake walls).
//! * [`mpc`]: the receding-horizon driver that produces the expert trajectory.
//! * [`profile`]: where a solve's time goes (linearisation, backward, forward, shift).

pub mod al_ilqr;
pub mod constraints;
pub mod guess;
pub mod mpc;
pub mod profile;
pub use mpc::{
    GoalCheck, GoalDistance, GoalTolerance, MpcReport, MpcSettings, plan_mpc, plan_mpc_from, plan_mpc_warm,
    plan_mpc_with,
};

pub use al_ilqr::{AlIlqr, CostWeights, IlqrSettings, SolveReport};
pub use constraints::{ConstraintRow, ConstraintSettings, Constraints};
pub use profile::IlqrProfile;

use crate::dynamics::{
    NX, State, StateTangents, integrate, non_actuated_jacobian_after_fk, non_actuated_rows_after_fk,
    split_state,
};
use crate::kinematics::forward_kinematics;
use crate::model::{ACTUATED, ActuatedVector, Data, JointVector, Model, NA, NON_ACTUATED, NQ};
use nalgebra::SMatrix;

/// `∂x⁺/∂x`, 14 × 14.
pub type StateMatrix = SMatrix<f64, NX, NX>;
/// `∂x⁺/∂u`, 14 × 5.
pub type ControlMatrix = SMatrix<f64, NX, NA>;

/// Reusable scratch of [`linearize`].
#[derive(Debug)]
pub struct LinearizeScratch {
    data: Data,
    tangents: StateTangents,
}

impl LinearizeScratch {
    pub fn new(model: &Model) -> Self {
        LinearizeScratch { data: Data::new(model), tangents: StateTangents::new(model) }
    }
}

/// One step of the dynamics (4.10) and its exact Jacobians at `(x, u)`: `(x⁺, A, B)`.
///
/// The step is `q⁺ = q + q̇ Ts + ½ q̈ Ts²`, `q̇⁺ = q̇ + q̈ Ts` with `q̈_a = u`, so only the two
/// rows of `q̈_na` (4.9) need derivatives:
/// * with respect to the state, by forward-mode differentiation of the Newton–Euler
///   recursion on `f64`, all 13 directions in one pass on one set of placements
///   ([`non_actuated_jacobian_after_fk`]; the dynamics do not depend on q1 because the
///   slewing axis is vertical, parallel to gravity — the finite-difference test checks
///   that column too);
/// * with respect to `u`, analytically: (4.9) is affine in `u`, `∂q̈_na/∂u = −D_na⁻¹ D_na,a`
///   with the blocks of the mass matrix (CRBA).
pub fn linearize(
    model: &Model,
    scratch: &mut LinearizeScratch,
    x: &State,
    u: &ActuatedVector,
) -> (State, StateMatrix, ControlMatrix) {
    let (q, qd) = split_state(x);
    // ∂q̈_na/∂x (column 0, q1, stays zero) in one tangent pass on one set of placements.
    forward_kinematics(model, &mut scratch.data, &q);
    let (na, dna) =
        non_actuated_jacobian_after_fk(model, &mut scratch.data, &mut scratch.tangents, &q, &qd, u);
    // Rows q5, q6 of the mass matrix (the same bits as the full CRBA's).
    let m = non_actuated_rows_after_fk(model, &mut scratch.data);

    let ts = model.sampling_time;
    let half = 0.5 * ts * ts;
    let mut a = StateMatrix::identity();
    for i in 0..NQ {
        a[(i, NQ + i)] = ts;
    }
    let mut b = ControlMatrix::zeros();
    let mut qdd = JointVector::zeros();
    for (k, &i) in ACTUATED.iter().enumerate() {
        qdd[i] = u[k];
        b[(i, k)] = half;
        b[(NQ + i, k)] = ts;
    }
    // D_na⁻¹ (2×2, positive definite principal block) times D_na,a.
    let [i5, i6] = NON_ACTUATED;
    let d_na = nalgebra::Matrix2::new(m[(0, i5)], m[(0, i6)], m[(1, i5)], m[(1, i6)]);
    let d_na_a = SMatrix::<f64, 2, NA>::from_fn(|r, k| m[(r, ACTUATED[k])]);
    let d_na_inv = d_na.try_inverse().expect("D_na is positive definite");
    let du = -(d_na_inv * d_na_a);
    for (r, &i) in NON_ACTUATED.iter().enumerate() {
        qdd[i] = na[r];
        for j in 1..NX {
            a[(i, j)] += half * dna[(r, j)];
            a[(NQ + i, j)] += ts * dna[(r, j)];
        }
        for k in 0..NA {
            b[(i, k)] = half * du[(r, k)];
            b[(NQ + i, k)] = ts * du[(r, k)];
        }
    }
    (integrate(model, &q, &qd, &qdd), a, b)
}
