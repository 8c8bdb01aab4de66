//! Recursive Newton–Euler inverse dynamics (Featherstone Table 5.1, body frames).

use super::{check_data, lift_inertia, motion_subspace, multiplier, parent_placement};
use crate::kinematics::forward_kinematics;
use crate::model::{Data, JointVector, Model};
use crate::spatial::{Motion, Real, real};

/// Inverse dynamics `τ = D(q) q̈ + C(q, q̇) q̇ + g(q)` by Recursive Newton–Euler, **without**
/// friction (add [`friction`](super::friction) for the full (4.4)).
///
/// `q` in rad (m for q4), `qd` in rad/s (m/s), `qdd` in rad/s² (m/s²), natural order;
/// returns the generalised forces in N m (N for q4). Gravity is `model.gravity` (world
/// frame, m/s²). The mimic stage's force is added to q4 (`τ₇ = Gᵀ τ₈`). Runs forward
/// kinematics into `data`; allocates nothing.
pub fn rnea<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    q: &JointVector<T>,
    qd: &JointVector<T>,
    qdd: &JointVector<T>,
) -> JointVector<T> {
    forward_kinematics(model, data, q);
    rnea_after_fk(model, data, Some(qd), Some(qdd), true)
}

/// Bias forces `C(q, q̇) q̇ + g(q)` (N m, N for q4): [`rnea`] with `q̈ = 0`, no friction.
pub fn bias<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    q: &JointVector<T>,
    qd: &JointVector<T>,
) -> JointVector<T> {
    forward_kinematics(model, data, q);
    rnea_after_fk(model, data, Some(qd), None, true)
}

/// Gravity forces `g(q) = ∂V/∂q` (N m, N for q4): [`rnea`] with `q̇ = q̈ = 0`.
pub fn gravity<T: Real>(model: &Model, data: &mut Data<T>, q: &JointVector<T>) -> JointVector<T> {
    forward_kinematics(model, data, q);
    rnea_after_fk(model, data, None, None, true)
}

/// The RNEA passes on placements already in `data` (after forward kinematics).
///
/// `None` for `qd` / `qdd` means zero (skips that work); `with_gravity = false` drops
/// `g(q)`. Uses `data.velocity`, `data.acceleration`, `data.force` as scratch.
pub(super) fn rnea_after_fk<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    qd: Option<&JointVector<T>>,
    qdd: Option<&JointVector<T>>,
    with_gravity: bool,
) -> JointVector<T> {
    rnea_after_fk_from(model, data, qd, qdd, with_gravity, 0)
}

/// [`rnea_after_fk`] for the joints of bodies `first..` only (the bodies are in
/// topological order, so a body's descendants come after it): the forward pass still
/// runs over every body, but net forces and the backward pass only over `first..`. The
/// other entries of the result are zero. `first = 0` is the full RNEA.
pub(super) fn rnea_after_fk_from<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    qd: Option<&JointVector<T>>,
    qdd: Option<&JointVector<T>>,
    with_gravity: bool,
    first: usize,
) -> JointVector<T> {
    rnea_after_fk_split(model, data, qd, qdd, with_gravity, 0, first)
}

/// [`rnea_after_fk_from`] whose forward pass also starts at body `forward_from`
/// (`≤ first`): the velocities and accelerations of the bodies before it in `data` are
/// kept and must be those of the same pass (same placements, joint rates and
/// accelerations of their joints), so the result is bit for bit that of the full pass.
pub(super) fn rnea_after_fk_split<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    qd: Option<&JointVector<T>>,
    qdd: Option<&JointVector<T>>,
    with_gravity: bool,
    forward_from: usize,
    first: usize,
) -> JointVector<T> {
    check_data(model, data);
    // Base-acceleration trick: accelerating the world by −g upwards is equivalent to
    // gravity acting on every body, and keeps the recursion free of weight terms.
    let base_acc = Motion {
        lin: if with_gravity { -model.gravity.map(real::<T>) } else { nalgebra::Vector3::zeros() },
        ang: nalgebra::Vector3::zeros(),
    };

    // Forward pass: velocities and accelerations (body frames), then the net force each
    // body needs, f = I a + v ×* I v.
    for (i, body) in model.bodies.iter().enumerate().skip(forward_from) {
        let s = motion_subspace::<T>(body);
        let m = multiplier::<T>(body);
        let x = *parent_placement(data, i);
        let (v_parent, a_parent) = match body.parent {
            Some(p) => (x.act_inv_motion(&data.velocity[p]), x.act_inv_motion(&data.acceleration[p])),
            None => (Motion::zero(), x.act_inv_motion(&base_acc)),
        };
        let v_joint = match qd {
            Some(qd) => s.scale(qd[body.coord] * m),
            None => Motion::zero(),
        };
        let v = v_parent.add(&v_joint);
        let mut a = a_parent.add(&v.cross_motion(&v_joint));
        if let Some(qdd) = qdd {
            a = a.add(&s.scale(qdd[body.coord] * m));
        }
        if i >= first {
            let inertia = lift_inertia::<T>(&body.inertia);
            let momentum = inertia.mul_motion(&v);
            data.force[i] = inertia.mul_motion(&a).add(&v.cross_force(&momentum));
        }
        data.velocity[i] = v;
        data.acceleration[i] = a;
    }

    // Backward pass: project each subtree's force on its joint, hand it to the parent.
    let mut tau = JointVector::<T>::zeros();
    for (i, body) in model.bodies.iter().enumerate().skip(first).rev() {
        let s = motion_subspace::<T>(body);
        let f = data.force[i];
        tau[body.coord] += s.dot(&f) * multiplier::<T>(body);
        if let Some(p) = body.parent.filter(|&p| p >= first) {
            let f_in_parent = parent_placement(data, i).act_force(&f);
            data.force[p] = data.force[p].add(&f_in_parent);
        }
    }
    tau
}
