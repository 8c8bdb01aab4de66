//! The underactuated crane: friction, the free grapple's accelerations (4.9) and the
//! discrete state equation (4.10).

use super::crba::non_actuated_block_after_fk;
use super::first_non_actuated_body;
use super::rnea::rnea_after_fk_split;
use crate::kinematics::{forward_kinematics, forward_kinematics_from};
use crate::model::{ACTUATED, ActuatedVector, Data, JointVector, Model, NON_ACTUATED, NQ};
use crate::spatial::{Real, real};
use nalgebra::{Matrix2, SVector};

/// Number of non-actuated joints (q5, q6).
pub const NNA: usize = NON_ACTUATED.len();
/// Dimension of the state `x = [q; q̇]`.
pub const NX: usize = 2 * NQ;

/// Values of the non-actuated joints `[q5, q6]` (or their rates).
pub type NonActuatedVector<T = f64> = SVector<T, NNA>;

/// State `x = [q1..q7, q̇1..q̇7]` (rad, m for q4; rad/s, m/s), natural order as in Table 4.3
/// of the thesis (not the `[q_a; q_na; …]` order of (4.7)).
pub type State<T = f64> = SVector<T, NX>;

/// Split a state into positions and velocities.
#[inline]
pub fn split_state<T: Real>(x: &State<T>) -> (JointVector<T>, JointVector<T>) {
    (x.fixed_rows::<NQ>(0).into_owned(), x.fixed_rows::<NQ>(NQ).into_owned())
}

/// Join positions and velocities into a state.
#[inline]
pub fn join_state<T: Real>(q: &JointVector<T>, qd: &JointVector<T>) -> State<T> {
    let mut x = State::<T>::zeros();
    x.fixed_rows_mut::<NQ>(0).copy_from(q);
    x.fixed_rows_mut::<NQ>(NQ).copy_from(qd);
    x
}

/// The state at rest in configuration `q` (`q̇ = 0`).
#[inline]
pub fn state_at_rest<T: Real>(q: &JointVector<T>) -> State<T> {
    join_state(q, &JointVector::zeros())
}

/// Viscous friction `F q̇ = diag(μ_v) q̇` (N m, N for q4) with `μ_v = model.viscous_friction`
/// (N m s/rad, N s/m); `qd` in rad/s (m/s), natural order.
#[inline]
pub fn friction<T: Real>(model: &Model, qd: &JointVector<T>) -> JointVector<T> {
    JointVector::from_fn(|i, _| qd[i] * real(model.viscous_friction[i]))
}

/// Accelerations of the free joints `[q̈5, q̈6]` (rad/s²) by eq. (4.9):
///
/// `q̈_na = −D_na⁻¹ (D_naa u + (C_na + F_na) q̇ + g_na)`,
///
/// for the actuated accelerations `u = q̈_a = [q̈1 q̈2 q̈3 q̈4 q̈7]` (rad/s², m/s² for q4),
/// `q` in rad (m), `qd` in rad/s (m/s). The bracket is one RNEA pass with `q̈_na = 0`, plus
/// friction; `D_na` comes from the CRBA restricted to the grapple's subtree. Allocates nothing.
pub fn non_actuated_acceleration<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    q: &JointVector<T>,
    qd: &JointVector<T>,
    u: &ActuatedVector<T>,
) -> NonActuatedVector<T> {
    forward_kinematics(model, data, q);
    non_actuated_after_fk(model, data, qd, u)
}

/// [`non_actuated_acceleration`] on placements already in `data`: `forward_kinematics`
/// of the same `q` must have run on `data` (for several velocities or controls at one
/// configuration, e.g. derivatives with respect to `q̇` only).
pub fn non_actuated_after_fk<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    qd: &JointVector<T>,
    u: &ActuatedVector<T>,
) -> NonActuatedVector<T> {
    non_actuated_after_fk_split(model, data, qd, u, 0).0
}

/// [`non_actuated_acceleration`] for a configuration whose actuated joints, their rates
/// and `u` are those of an earlier [`non_actuated_acceleration`] on `data` (only q5, q6
/// and their rates differ: a crane at rest, or held on a fixed actuated motion at one
/// instant, with its grapple swinging): the placements, velocities and accelerations of
/// the bodies before the grapple's subtree (the first body moved by q5 or q6 and all
/// after it) are kept from that call, the rest is computed as there. Bit for bit
/// [`non_actuated_acceleration`];
/// the 2-DoF pendulum on a fixed base, at the cost of the grapple's bodies only.
pub fn non_actuated_acceleration_on_fixed_base<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    q: &JointVector<T>,
    qd: &JointVector<T>,
    u: &ActuatedVector<T>,
) -> NonActuatedVector<T> {
    non_actuated_on_fixed_base_and_mass(model, data, q, qd, u).0
}

/// [`non_actuated_acceleration_on_fixed_base`] and the block `D_na` of the mass matrix
/// it solved with (rows and columns q5, q6; bit for bit those of [`crba`](super::crba)),
/// the placements of `q` left in `data`: the grapple's energy at the same state for free.
pub fn non_actuated_on_fixed_base_and_mass<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    q: &JointVector<T>,
    qd: &JointVector<T>,
    u: &ActuatedVector<T>,
) -> (NonActuatedVector<T>, Matrix2<T>) {
    let first = first_non_actuated_body(model).unwrap_or(0);
    forward_kinematics_from(model, data, q, first);
    non_actuated_after_fk_split(model, data, qd, u, first)
}

/// [`non_actuated_after_fk`] with the RNEA's forward pass from body `forward_from` on.
fn non_actuated_after_fk_split<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    qd: &JointVector<T>,
    u: &ActuatedVector<T>,
    forward_from: usize,
) -> (NonActuatedVector<T>, Matrix2<T>) {
    let qdd = with_actuated(u, &NonActuatedVector::zeros());
    // Only the grapple's subtree loads q5 and q6: net forces of the other bodies are not needed.
    let first = first_non_actuated_body(model).unwrap_or(0);
    let tau = rnea_after_fk_split(model, data, Some(qd), Some(&qdd), true, forward_from.min(first), first);
    let d = non_actuated_block_after_fk(model, data);
    let [i5, i6] = NON_ACTUATED;
    let r0 = tau[i5] + qd[i5] * real(model.viscous_friction[i5]);
    let r1 = tau[i6] + qd[i6] * real(model.viscous_friction[i6]);
    // Closed-form 2×2 solve: D_na is a principal block of a positive definite matrix, so
    // its determinant is positive.
    let (a, b, c, e) = (d[(0, 0)], d[(0, 1)], d[(1, 0)], d[(1, 1)]);
    let det = a * e - b * c;
    (NonActuatedVector::new(-(e * r0 - b * r1) / det, -(a * r1 - c * r0) / det), d)
}

/// Full joint acceleration `q̈` (natural order; rad/s², m/s²) with `q̈_a = u` and `q̈_na` from
/// (4.9) — the continuous-time right-hand side, for fine integration (tests, simulation).
pub fn continuous_acceleration<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    q: &JointVector<T>,
    qd: &JointVector<T>,
    u: &ActuatedVector<T>,
) -> JointVector<T> {
    let na = non_actuated_acceleration(model, data, q, qd, u);
    with_actuated(u, &na)
}

/// One step of the discrete state equation (4.10) with `Ts = model.sampling_time` (s):
/// `u` and `q̈_na` (taken at the start of the step) are held constant over the step, so
/// `q⁺ = q + q̇ Ts + ½ q̈ Ts²`, `q̇⁺ = q̇ + q̈ Ts` for all seven joints.
///
/// `x = [q; q̇]` as [`State`], `u = q̈_a = [q̈1 q̈2 q̈3 q̈4 q̈7]` (rad/s², m/s²). Generic over the
/// scalar so that dual numbers give its exact Jacobians. Allocates nothing.
pub fn step<T: Real>(model: &Model, data: &mut Data<T>, x: &State<T>, u: &ActuatedVector<T>) -> State<T> {
    let (q, qd) = split_state(x);
    let qdd = continuous_acceleration(model, data, &q, &qd, u);
    integrate(model, &q, &qd, &qdd)
}

/// The integration rule of [`step`]: `q⁺ = q + q̇ Ts + ½ q̈ Ts²`, `q̇⁺ = q̇ + q̈ Ts` with the
/// acceleration `qdd` (rad/s², m/s²) held over `Ts = model.sampling_time`.
#[inline]
pub fn integrate<T: Real>(
    model: &Model,
    q: &JointVector<T>,
    qd: &JointVector<T>,
    qdd: &JointVector<T>,
) -> State<T> {
    let ts = real::<T>(model.sampling_time);
    let half_ts2 = ts * ts * real(0.5);
    join_state(&(q + qd * ts + qdd * half_ts2), &(qd + qdd * ts))
}

/// `q̈` from the actuated part `u` and the non-actuated part `na`.
#[inline]
fn with_actuated<T: Real>(u: &ActuatedVector<T>, na: &NonActuatedVector<T>) -> JointVector<T> {
    let mut qdd = JointVector::<T>::zeros();
    for (k, &i) in ACTUATED.iter().enumerate() {
        qdd[i] = u[k];
    }
    for (k, &i) in NON_ACTUATED.iter().enumerate() {
        qdd[i] = na[k];
    }
    qdd
}
