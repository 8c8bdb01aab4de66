//! The Jacobian of the free grapple's accelerations (4.9) with respect to the state, by
//! forward-mode differentiation of the Newton–Euler recursion written out on `f64`, all
//! directions in one pass (the tangents ride along the values, lane by lane):
//!
//! * velocity direction `q̇_j`: at fixed placements the recursion is bilinear in the
//!   velocities (product rule on `v × v_J` and `v ×* I v`);
//! * position direction `q_j`: only the placements `ᵖM_i = P_i J(m_i q_j)` of the bodies
//!   moved by coordinate j change, `d ᵖM_i = ᵖM_i ξ̂` with the joint twist `ξ = S_i m_i`,
//!   so a motion brought into such a body gains `−ξ × (ᵖM_i⁻¹ m)` and a force handed to
//!   its parent `ᵖM_i (ξ ×* f)` (Carpentier & Mansard 2018, in forward mode);
//! * `D_na` depends only on the placements inside the grapple's subtree: its derivative
//!   along those few coordinates comes from a dual-number pass of the CRBA block, and
//!   `∂q̈_na = −D_na⁻¹ (∂r + ∂D_na q̈_na)` with `r` the bracket of (4.9).
//!
//! The slewing coordinate q1 is left out (column 0 is zero): its axis is vertical, parallel
//! to gravity, so the dynamics do not depend on it (the finite-difference test of
//! [`crate::planners::ilqr::linearize`] checks that column too).

use super::crba::non_actuated_block_after_fk;
use super::underactuated::{NNA, NX, NonActuatedVector};
use super::{
    check_data, first_non_actuated_body, lift_inertia, motion_subspace, multiplier, parent_placement,
};
use crate::kinematics::{joint_value, local_placement};
use crate::model::{ACTUATED, ActuatedVector, Data, JointVector, Model, NON_ACTUATED, NQ};
use crate::spatial::{Force, Motion};
use nalgebra::{Matrix2, SMatrix};
use num_dual::Dual64;

/// `∂q̈_na/∂x`, 2 × 14 (rows q̈5, q̈6; columns q1..q7, q̇1..q̇7).
pub type StateJacobian = SMatrix<f64, NNA, NX>;

/// Lanes: positions q2..q7 (lanes 0..6), velocities q̇1..q̇7 (lanes 6..13); lane `l` is
/// column `l + 1` of the state Jacobian.
const LANES: usize = NX - 1;

/// A lane's direction: `(coordinate, is a position)`.
#[inline]
fn lane(l: usize) -> (usize, bool) {
    if l < NQ - 1 { (l + 1, true) } else { (l + 1 - NQ, false) }
}

/// Per-body tangents and the dual-number scratch of [`non_actuated_jacobian_after_fk`].
#[derive(Clone, Debug)]
pub struct StateTangents {
    velocity: Vec<[Motion; LANES]>,
    acceleration: Vec<[Motion; LANES]>,
    force: Vec<[Force; LANES]>,
    dual: Data<Dual64>,
    /// Coordinates that move a body inside the grapple's subtree below its root: the
    /// only position directions along which `D_na` changes.
    block_coords: Vec<usize>,
    /// Per lane, the first body its coordinate moves: the bodies before it (topological
    /// order) do not depend on that coordinate, their tangents in the lane are zero.
    lane_start: [usize; LANES],
}

impl StateTangents {
    pub fn new(model: &Model) -> Self {
        let n = model.bodies.len();
        let first = first_non_actuated_body(model).unwrap_or(0);
        let mut block_coords: Vec<usize> = model.bodies.iter().skip(first + 1).map(|b| b.coord).collect();
        block_coords.sort_unstable();
        block_coords.dedup();
        block_coords.retain(|&c| c != 0);
        let lane_start = std::array::from_fn(|l| {
            let (j, _) = lane(l);
            model.bodies.iter().position(|b| b.coord == j).unwrap_or(n)
        });
        StateTangents {
            lane_start,
            velocity: vec![[Motion::zero(); LANES]; n],
            acceleration: vec![[Motion::zero(); LANES]; n],
            force: vec![[Force::zero(); LANES]; n],
            dual: Data::new(model),
            block_coords,
        }
    }
}

/// `q̈_na` of (4.9) and `∂q̈_na/∂x` at `(q, q̇, u)`, on placements already in `data`
/// (forward kinematics of `q` must have run on it). The value is the one of
/// [`super::non_actuated_after_fk`] (the same operations in the same order). Allocates
/// nothing.
pub fn non_actuated_jacobian_after_fk(
    model: &Model,
    data: &mut Data,
    tangents: &mut StateTangents,
    q: &JointVector,
    qd: &JointVector,
    u: &ActuatedVector,
) -> (NonActuatedVector, StateJacobian) {
    check_data(model, data);
    let mut qdd = JointVector::<f64>::zeros();
    for (k, &i) in ACTUATED.iter().enumerate() {
        qdd[i] = u[k];
    }
    let first = first_non_actuated_body(model).unwrap_or(0);
    let base_acc = Motion { lin: -model.gravity, ang: nalgebra::Vector3::zeros() };
    let t = tangents;
    // Forward pass: values as in the RNEA, tangents by the product rule.
    for (i, body) in model.bodies.iter().enumerate() {
        let s = motion_subspace::<f64>(body);
        let m = multiplier::<f64>(body);
        let twist = s.scale(m);
        let x = *parent_placement(data, i);
        let (v_parent, a_parent) = match body.parent {
            Some(p) => (x.act_inv_motion(&data.velocity[p]), x.act_inv_motion(&data.acceleration[p])),
            None => (Motion::zero(), x.act_inv_motion(&base_acc)),
        };
        let v_joint = s.scale(qd[body.coord] * m);
        let v = v_parent.add(&v_joint);
        let a = a_parent.add(&v.cross_motion(&v_joint)).add(&s.scale(qdd[body.coord] * m));
        let inertia = lift_inertia::<f64>(&body.inertia);
        let momentum = inertia.mul_motion(&v);
        for l in 0..LANES {
            if i < t.lane_start[l] {
                t.velocity[i][l] = Motion::zero();
                t.acceleration[i][l] = Motion::zero();
                t.force[i][l] = Force::zero();
                continue;
            }
            let (j, position) = lane(l);
            let (mut dv, mut da) = match body.parent {
                Some(p) => (x.act_inv_motion(&t.velocity[p][l]), x.act_inv_motion(&t.acceleration[p][l])),
                None => (Motion::zero(), Motion::zero()),
            };
            let moved = body.coord == j;
            if moved && position {
                dv = dv.add(&twist.cross_motion(&v_parent).scale(-1.0));
                da = da.add(&twist.cross_motion(&a_parent).scale(-1.0));
            }
            let dv_joint = if moved && !position { twist } else { Motion::zero() };
            dv = dv.add(&dv_joint);
            da = da.add(&dv.cross_motion(&v_joint)).add(&v.cross_motion(&dv_joint));
            if i >= first {
                t.force[i][l] = inertia
                    .mul_motion(&da)
                    .add(&dv.cross_force(&momentum))
                    .add(&v.cross_force(&inertia.mul_motion(&dv)));
            }
            t.velocity[i][l] = dv;
            t.acceleration[i][l] = da;
        }
        if i >= first {
            data.force[i] = inertia.mul_motion(&a).add(&v.cross_force(&momentum));
        }
        data.velocity[i] = v;
        data.acceleration[i] = a;
    }
    // Backward pass over the grapple's subtree, values and tangents alike.
    let mut tau = JointVector::<f64>::zeros();
    let mut dtau = SMatrix::<f64, NQ, LANES>::zeros();
    for (i, body) in model.bodies.iter().enumerate().skip(first).rev() {
        let s = motion_subspace::<f64>(body);
        let m = multiplier::<f64>(body);
        let f = data.force[i];
        tau[body.coord] += s.dot(&f) * m;
        // (No lane skipping here: a subtree's force depends on the coordinates of all its
        // bodies, also of those after `lane_start`.)
        for l in 0..LANES {
            dtau[(body.coord, l)] += s.dot(&t.force[i][l]) * m;
        }
        if let Some(p) = body.parent.filter(|&p| p >= first) {
            let xp = *parent_placement(data, i);
            data.force[p] = data.force[p].add(&xp.act_force(&f));
            let twist = s.scale(m);
            for l in 0..LANES {
                let mut df = t.force[i][l];
                let (j, position) = lane(l);
                if position && body.coord == j {
                    df = df.add(&twist.cross_force(&f));
                }
                t.force[p][l] = t.force[p][l].add(&xp.act_force(&df));
            }
        }
    }
    let d = non_actuated_block_after_fk(model, data);
    let [i5, i6] = NON_ACTUATED;
    let (mu5, mu6) = (model.viscous_friction[i5], model.viscous_friction[i6]);
    let r0 = tau[i5] + qd[i5] * mu5;
    let r1 = tau[i6] + qd[i6] * mu6;
    let (a, b, c, e): (f64, f64, f64, f64) = (d[(0, 0)], d[(0, 1)], d[(1, 0)], d[(1, 1)]);
    let det = a * e - b * c;
    let na = NonActuatedVector::<f64>::new(-(e * r0 - b * r1) / det, -(a * r1 - c * r0) / det);
    let mut jac = StateJacobian::zeros();
    for l in 0..LANES {
        let (j, position) = lane(l);
        let mut dr0 = dtau[(i5, l)];
        let mut dr1 = dtau[(i6, l)];
        if !position {
            dr0 += if j == i5 { mu5 } else { 0.0 };
            dr1 += if j == i6 { mu6 } else { 0.0 };
        }
        if position && t.block_coords.contains(&j) {
            let dd = block_derivative(model, &mut t.dual, q, j);
            dr0 += dd[(0, 0)] * na[0] + dd[(0, 1)] * na[1];
            dr1 += dd[(1, 0)] * na[0] + dd[(1, 1)] * na[1];
        }
        jac[(0, l + 1)] = -(e * dr0 - b * dr1) / det;
        jac[(1, l + 1)] = -(a * dr1 - c * dr0) / det;
    }
    (na, jac)
}

/// `∂D_na/∂q_j` by one dual-number pass of the CRBA block; it reads only the parent
/// placements of the bodies below the grapple's root, so only those are computed.
fn block_derivative(model: &Model, dual: &mut Data<Dual64>, q: &JointVector, j: usize) -> Matrix2<f64> {
    let mut qj = q.map(Dual64::from);
    qj[j].eps = 1.0;
    let first = first_non_actuated_body(model).unwrap_or(0);
    for (i, body) in model.bodies.iter().enumerate().skip(first + 1) {
        dual.parent_m_body[i] = local_placement(body, joint_value(body, &qj));
    }
    non_actuated_block_after_fk(model, dual).map(|x| x.eps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{non_actuated_acceleration, non_actuated_after_fk};
    use crate::kinematics::forward_kinematics;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Against dual numbers (one `Dual64` pass of (4.9) per state direction) and the
    /// plain `f64` value, at random states.
    #[test]
    fn matches_dual_numbers() {
        let model = Model::default_crane();
        let (mut data, mut dual) = (Data::new(&model), Data::<Dual64>::new(&model));
        let mut tangents = StateTangents::new(&model);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let l = &model.limits;
        for _ in 0..20 {
            let q = JointVector::from_fn(|i, _| rng.random_range(l.position_lower[i]..l.position_upper[i]));
            let qd = JointVector::from_fn(|i, _| rng.random_range(-1.0..1.0) * l.velocity[i]);
            let u = ActuatedVector::from_fn(|i, _| rng.random_range(-1.0..1.0) * l.acceleration[i]);
            forward_kinematics(&model, &mut data, &q);
            let (na, jac) = non_actuated_jacobian_after_fk(&model, &mut data, &mut tangents, &q, &qd, &u);
            let plain = non_actuated_after_fk(&model, &mut data, &qd, &u);
            assert_eq!(na, plain, "value differs from (4.9)");
            let uv = u.map(Dual64::from);
            for col in 0..NX {
                let (mut qj, mut qdj) = (q.map(Dual64::from), qd.map(Dual64::from));
                if col < NQ {
                    qj[col].eps = 1.0;
                } else {
                    qdj[col - NQ].eps = 1.0;
                }
                let out = non_actuated_acceleration(&model, &mut dual, &qj, &qdj, &uv);
                for r in 0..NNA {
                    let (want, got) = (out[r].eps, jac[(r, col)]);
                    assert!(
                        (want - got).abs() <= 1e-9 * (1.0 + want.abs()),
                        "∂q̈_na[{r}]/∂x{col}: {got} vs {want}"
                    );
                }
            }
        }
    }
}
