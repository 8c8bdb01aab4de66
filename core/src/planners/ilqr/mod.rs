//! Augmented-Lagrangian iLQR (thesis §2.2, eq. 2.6) on the crane's discrete dynamics
//! (4.10) with (4.9), with the inequality constraints (4.11)–(4.14), run as MPC.
//!
//! * [`linearize`]: exact Jacobians `A = ∂x⁺/∂x`, `B = ∂x⁺/∂u` of [`crate::dynamics::step`]
//!   by forward-mode dual numbers (19 scalar passes).
//! * [`constraints`]: collision, state and control limits as rows `c ≤ 0` with sparse
//!   gradients.
//! * [`al_ilqr`]: the solver (ALTRO-style dual/penalty updates).
//! * [`guess`]: the lift–swing–lower initial control guess (over the stake walls).
//! * [`mpc`]: the receding-horizon driver that produces the expert trajectory.

pub mod al_ilqr;
pub mod constraints;
pub mod guess;
pub mod mpc;
pub use mpc::{GoalTolerance, MpcReport, MpcSettings, plan_mpc, plan_mpc_from};

pub use al_ilqr::{AlIlqr, CostWeights, IlqrSettings, SolveReport};
pub use constraints::{ConstraintRow, ConstraintSettings, Constraints};

use crate::dynamics::{NX, State, step};
use crate::model::{ActuatedVector, Data, Model, NA};
use nalgebra::SMatrix;
use num_dual::Dual64;

/// `∂x⁺/∂x`, 14 × 14.
pub type StateMatrix = SMatrix<f64, NX, NX>;
/// `∂x⁺/∂u`, 14 × 5.
pub type ControlMatrix = SMatrix<f64, NX, NA>;

/// One step of the dynamics and its exact Jacobians at `(x, u)`: `(x⁺, A, B)`.
///
/// Forward-mode automatic differentiation: one `Dual64` pass of [`step`] per input
/// direction (14 state + 5 control). `dual` is reused scratch for the passes.
pub fn linearize(
    model: &Model,
    dual: &mut Data<Dual64>,
    x: &State,
    u: &ActuatedVector,
) -> (State, StateMatrix, ControlMatrix) {
    let mut a = StateMatrix::zeros();
    let mut b = ControlMatrix::zeros();
    let mut next = State::zeros();
    for dir in 0..NX + NA {
        let xd = State::from_fn(|i, _| Dual64::new(x[i], if i == dir { 1.0 } else { 0.0 }));
        let ud = ActuatedVector::from_fn(|i, _| Dual64::new(u[i], if NX + i == dir { 1.0 } else { 0.0 }));
        let out = step(model, dual, &xd, &ud);
        for r in 0..NX {
            if dir < NX {
                a[(r, dir)] = out[r].eps;
            } else {
                b[(r, dir - NX)] = out[r].eps;
            }
        }
        if dir == 0 {
            next = out.map(|v| v.re);
        }
    }
    (next, a, b)
}
