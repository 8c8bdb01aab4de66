//! Forward kinematics of the DH frames (eq. 4.2–4.3), point Jacobians, the grapple's
//! static hanging equilibrium (and with it the start configuration) and inverse kinematics
//! for goal picking.
//!
//! All positions are in the world frame (origin on the ground below the slewing axis,
//! z up, x towards the cab), metres.

mod equilibrium;
pub mod ik;

pub use equilibrium::{hanging_configuration, hanging_equilibrium, potential_energy, start_configuration};

use crate::model::{Body, Data, JointKind, JointVector, Model, N_DH_FRAMES, NQ};
use crate::spatial::{Real, Se3, real};
use nalgebra::{SMatrix, Vector3};

/// Jacobian of a world-frame point w.r.t. the 7 joint coordinates (natural order).
pub type PointJacobian = SMatrix<f64, 3, NQ>;

/// Motion of one joint for joint value `x` (rad or m).
#[inline]
pub(crate) fn joint_motion<T: Real>(body: &Body, x: T) -> Se3<T> {
    match body.kind {
        JointKind::Revolute => Se3::rotation(&body.axis, x),
        JointKind::Prismatic => Se3::translation(&body.axis, x),
    }
}

/// Joint value of `body` for configuration `q` (applies a mimic multiplier).
#[inline]
pub(crate) fn joint_value<T: Real>(body: &Body, q: &JointVector<T>) -> T {
    if body.multiplier == 1.0 { q[body.coord] } else { q[body.coord] * real(body.multiplier) }
}

/// Placement of `body` in its parent for joint value `x`: the fixed joint placement
/// followed by the joint motion. Axis-z joints (all of the crane's, by DH convention)
/// take a fast path that touches only the affected columns.
#[inline]
pub(crate) fn local_placement<T: Real>(body: &Body, x: T) -> Se3<T> {
    let mut m = body.joint_placement.lift::<T>();
    let along_z = body.axis.x == 0.0 && body.axis.y == 0.0 && body.axis.z == 1.0;
    match (body.kind, along_z) {
        (JointKind::Revolute, true) => {
            let (s, c) = x.sin_cos();
            let c0 = m.rot.column(0).into_owned();
            let c1 = m.rot.column(1).into_owned();
            m.rot.set_column(0, &(c0 * c + c1 * s));
            m.rot.set_column(1, &(c1 * c - c0 * s));
        }
        (JointKind::Prismatic, true) => {
            let c2 = m.rot.column(2).into_owned();
            m.trans += c2 * x;
        }
        _ => m = m.compose(&joint_motion(body, x)),
    }
    m
}

/// Placements of all bodies for configuration `q`, stored in `data`.
pub fn forward_kinematics<T: Real>(model: &Model, data: &mut Data<T>, q: &JointVector<T>) {
    for (i, body) in model.bodies.iter().enumerate() {
        let local = local_placement(body, joint_value(body, q));
        data.parent_m_body[i] = local;
        data.world_m_body[i] = match body.parent {
            Some(p) => data.world_m_body[p].compose(&local),
            None => local,
        };
    }
}

/// [`forward_kinematics`] of the bodies `first..` only: the placements of the bodies
/// before `first` in `data` are kept and must be those of `q` (an earlier pass at a `q`
/// with the same values of their joints). Bodies are in topological order, so the result
/// is that of the full pass, bit for bit. For a crane at rest whose grapple swings.
pub fn forward_kinematics_from<T: Real>(model: &Model, data: &mut Data<T>, q: &JointVector<T>, first: usize) {
    for (i, body) in model.bodies.iter().enumerate().skip(first) {
        let local = local_placement(body, joint_value(body, q));
        data.parent_m_body[i] = local;
        data.world_m_body[i] = match body.parent {
            Some(p) => data.world_m_body[p].compose(&local),
            None => local,
        };
    }
}

/// World placement of frame `frame` after [`forward_kinematics`].
#[inline]
pub fn frame_placement<T: Real>(model: &Model, data: &Data<T>, frame: usize) -> Se3<T> {
    let f = &model.frames[frame];
    match f.body {
        Some(b) => data.world_m_body[b].compose(&f.placement.lift()),
        None => f.placement.lift(),
    }
}

/// World placements of the DH frames K0..K12 for configuration `q`.
pub fn dh_frames<T: Real>(model: &Model, data: &mut Data<T>, q: &JointVector<T>) -> [Se3<T>; N_DH_FRAMES] {
    forward_kinematics(model, data, q);
    std::array::from_fn(|k| frame_placement(model, data, model.dh_frames[k]))
}

/// The gripper point (origin of DH frame 8, the grapple centre under the rotator) in the
/// world, metres, after [`forward_kinematics`].
pub fn gripper_position<T: Real>(model: &Model, data: &Data<T>) -> Vector3<T> {
    frame_placement(model, data, model.dh_frames[8]).trans
}

/// Gripper points (world, m) along a sequence of configurations.
pub fn gripper_path(model: &Model, qs: &[JointVector]) -> Vec<Vector3<f64>> {
    let mut data = Data::new(model);
    qs.iter()
        .map(|q| {
            forward_kinematics(model, &mut data, q);
            gripper_position(model, &data)
        })
        .collect()
}

/// Jacobian `d p / d q` of a point `p` (world, metres) rigidly attached to `body` (or to the
/// world for `None`), after [`forward_kinematics`]. Columns in natural joint order.
pub fn point_jacobian(
    model: &Model,
    data: &Data,
    body: Option<usize>,
    point: &Vector3<f64>,
) -> PointJacobian {
    let mut jac = PointJacobian::zeros();
    let mut cursor = body;
    while let Some(b) = cursor {
        let bd = &model.bodies[b];
        let placement = &data.world_m_body[b];
        let axis = placement.rot * bd.axis;
        let column = match bd.kind {
            JointKind::Revolute => axis.cross(&(point - placement.trans)),
            JointKind::Prismatic => axis,
        };
        let mut col = jac.column_mut(bd.coord);
        col += column * bd.multiplier;
        cursor = bd.parent;
    }
    jac
}

/// Jacobian of the gripper point w.r.t. q (world frame), after [`forward_kinematics`].
pub fn gripper_jacobian(model: &Model, data: &Data) -> PointJacobian {
    let frame = model.dh_frames[8];
    let p = gripper_position(model, data);
    point_jacobian(model, data, model.frames[frame].body, &p)
}
