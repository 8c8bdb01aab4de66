//! Rigid-body dynamics of the crane, eq. (4.4)–(4.10) of the thesis:
//!
//! ```text
//! D(q) q̈ + C(q, q̇) q̇ + g(q) + F q̇ = τ,        τ = [τ_a; 0]
//! ```
//!
//! with `q` in natural order `q1..q7` (rad, m for q4), `τ` in N m (N for q4). Friction
//! `F q̇ = diag(μ_v) q̇` ([`friction`]) is always kept apart from `C q̇ + g` ([`bias`]).
//!
//! # Algorithms
//!
//! * [`rnea`] — Recursive Newton–Euler (Featherstone, *Rigid Body Dynamics Algorithms*,
//!   Table 5.1) on the kinematic tree of [`Model::bodies`]. Gravity enters through the
//!   base-acceleration trick: the world is given the acceleration `−gravity`, so no body
//!   needs an explicit weight force.
//! * [`crba`] — Composite Rigid Body Algorithm (Featherstone Table 6.2) for `D(q)`.
//! * [`non_actuated_acceleration`] — eq. (4.9), the free grapple's accelerations for a
//!   prescribed actuated acceleration `u = q̈_a`; [`step`] — the discrete step (4.10).
//! * [`grapple_energy`] — the swinging grapple's energy (SPEC §1), for evaluation.
//!
//! # Conventions
//!
//! Spatial vectors are Pinocchio-style `[linear; angular]` ([`crate::spatial`]); every
//! body's velocity, acceleration and force is expressed in that body's own frame (the
//! URDF child link of its moving joint, i.e. the joint frame after the joint motion) and
//! taken at its origin. The joint motion subspace `S` is `[0; axis]` for a revolute and
//! `[axis; 0]` for a prismatic joint, `axis` in the body frame.
//!
//! **Mimic joint.** The URDF tree has 8 moving joints: the second telescope stage
//! `q4_stage2` follows q4 with a multiplier. With `G` the 8×7 map from natural
//! coordinates to tree joint values (`q_tree = G q`, a column with two ones for q4), the
//! 7-coordinate dynamics is `D₇ = Gᵀ D₈ G`, `τ₇ = Gᵀ τ₈(Gq, Gq̇, Gq̈)`. Both algorithms
//! apply `G` on the fly: a tree joint's velocity is `multiplier · q̇[coord]`, and its
//! projected force `multiplier · Sᵀ f` is added to its coordinate.
//!
//! # Scalars and allocation
//!
//! Everything is generic over [`Real`], so the same code runs on `f64` and on dual
//! numbers (`num_dual::Dual64`, …) for exact Jacobians of [`step`]. The hot-path
//! functions allocate nothing: they use the per-body scratch of [`Data`](crate::model::Data) (placements,
//! velocities, accelerations, forces, composite inertias) and return fixed-size
//! `nalgebra` values. Every function that takes `q` runs
//! [`forward_kinematics`](crate::kinematics::forward_kinematics) itself, so `data`'s
//! placements afterwards belong to that `q`.

mod crba;
mod energy;
mod rnea;
mod tangent;
mod underactuated;

pub(crate) use crba::non_actuated_block_after_fk;
pub use crba::{crba, crba_after_fk, mass_matrix_and_bias, non_actuated_rows_after_fk};
pub use energy::{GrappleEnergy, grapple_energy};
pub use rnea::{bias, gravity, rnea};
pub use tangent::{StateJacobian, StateTangents, non_actuated_jacobian_after_fk};
pub use underactuated::{
    NNA, NX, NonActuatedVector, State, continuous_acceleration, friction, integrate, join_state,
    non_actuated_acceleration, non_actuated_acceleration_on_fixed_base, non_actuated_after_fk,
    non_actuated_on_fixed_base_and_mass, split_state, state_at_rest, step,
};

use crate::model::{Body, JointKind, Model};
use crate::spatial::{Inertia, Motion, Real, Se3, real};
use nalgebra::SMatrix;

/// Mass matrix `D(q)` (7×7, natural order; kg m², kg m, kg).
pub type MassMatrix<T = f64> = SMatrix<T, { crate::model::NQ }, { crate::model::NQ }>;

/// Motion subspace `S` of a body's joint, in the body frame (unit speed of the tree joint).
#[inline]
fn motion_subspace<T: Real>(body: &Body) -> Motion<T> {
    let axis = body.axis.map(real::<T>);
    match body.kind {
        JointKind::Revolute => Motion { lin: nalgebra::Vector3::zeros(), ang: axis },
        JointKind::Prismatic => Motion { lin: axis, ang: nalgebra::Vector3::zeros() },
    }
}

/// Body inertia lifted into the scalar type (in the body frame).
#[inline]
fn lift_inertia<T: Real>(i: &Inertia) -> Inertia<T> {
    Inertia { mass: real(i.mass), com: i.com.map(real), rot_inertia: i.rot_inertia.map(real) }
}

/// The body's joint multiplier in the scalar type (1 for an ordinary joint).
#[inline]
fn multiplier<T: Real>(body: &Body) -> T {
    real(body.multiplier)
}

/// `pMi` of body `i` after forward kinematics (world placement for a root body).
#[inline]
fn parent_placement<T: Real>(data: &crate::model::Data<T>, i: usize) -> &Se3<T> {
    &data.parent_m_body[i]
}

/// Debug-time guard: `data` must have been made for `model`.
#[inline]
fn check_data<T: Real>(model: &Model, data: &crate::model::Data<T>) {
    debug_assert_eq!(
        data.parent_m_body.len(),
        model.bodies.len(),
        "Data was created for a different Model (body count differs)"
    );
}

/// Index of the first body moved by a non-actuated joint (q5, q6): the root of the
/// grapple's subtree, which (topological order) spans all later bodies that can load q5, q6.
pub(crate) fn first_non_actuated_body(model: &Model) -> Option<usize> {
    model.bodies.iter().position(|b| crate::model::NON_ACTUATED.contains(&b.coord))
}
