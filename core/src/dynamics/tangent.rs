//! The Jacobian of the free grapple's accelerations (4.9) with respect to the joint
//! velocities, by forward-mode differentiation of the Newton–Euler recursion written out
//! on `f64`: at fixed placements, velocities enter the recursion bilinearly, so the
//! tangents along the seven velocity directions follow from the values with the same
//! spatial operations (the product rule on `v × v_J`, `v ×* I v`), and `D_na` does not
//! depend on `q̇`. One pass gives all seven columns; it replaces seven dual-number passes.

use super::crba::non_actuated_block_after_fk;
use super::underactuated::{NNA, NonActuatedVector};
use super::{
    check_data, first_non_actuated_body, lift_inertia, motion_subspace, multiplier, parent_placement,
};
use crate::model::{ACTUATED, ActuatedVector, Data, JointVector, Model, NON_ACTUATED, NQ};
use crate::spatial::{Force, Motion};
use nalgebra::SMatrix;

/// `∂q̈_na/∂q̇`, 2 × 7 (rows q̈5, q̈6; columns q̇1..q̇7).
pub type VelocityJacobian = SMatrix<f64, NNA, NQ>;

/// Per-body tangents along the seven velocity directions (scratch of
/// [`non_actuated_velocity_jacobian_after_fk`]).
#[derive(Clone, Debug)]
pub struct VelocityTangents {
    velocity: Vec<[Motion; NQ]>,
    acceleration: Vec<[Motion; NQ]>,
    force: Vec<[Force; NQ]>,
}

impl VelocityTangents {
    pub fn new(model: &Model) -> Self {
        let n = model.bodies.len();
        VelocityTangents {
            velocity: vec![[Motion::zero(); NQ]; n],
            acceleration: vec![[Motion::zero(); NQ]; n],
            force: vec![[Force::zero(); NQ]; n],
        }
    }
}

/// `q̈_na` of (4.9) and `∂q̈_na/∂q̇` at `(q, q̇, u)`, on placements already in `data`
/// (forward kinematics of `q` must have run on it). The value is the one of
/// [`super::non_actuated_after_fk`] (the same operations in the same order). Allocates
/// nothing.
pub fn non_actuated_velocity_jacobian_after_fk(
    model: &Model,
    data: &mut Data,
    tangents: &mut VelocityTangents,
    qd: &JointVector,
    u: &ActuatedVector,
) -> (NonActuatedVector, VelocityJacobian) {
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
        for j in 0..NQ {
            let (dv_parent, da_parent) = match body.parent {
                Some(p) => (x.act_inv_motion(&t.velocity[p][j]), x.act_inv_motion(&t.acceleration[p][j])),
                None => (Motion::zero(), Motion::zero()),
            };
            let dv_joint = if body.coord == j { s.scale(m) } else { Motion::zero() };
            let dv = dv_parent.add(&dv_joint);
            let da = da_parent.add(&dv.cross_motion(&v_joint)).add(&v.cross_motion(&dv_joint));
            if i >= first {
                let df = inertia
                    .mul_motion(&da)
                    .add(&dv.cross_force(&momentum))
                    .add(&v.cross_force(&inertia.mul_motion(&dv)));
                t.force[i][j] = df;
            }
            t.velocity[i][j] = dv;
            t.acceleration[i][j] = da;
        }
        if i >= first {
            data.force[i] = inertia.mul_motion(&a).add(&v.cross_force(&momentum));
        }
        data.velocity[i] = v;
        data.acceleration[i] = a;
    }
    // Backward pass over the grapple's subtree, values and tangents alike.
    let mut tau = JointVector::<f64>::zeros();
    let mut dtau = SMatrix::<f64, NQ, NQ>::zeros();
    for (i, body) in model.bodies.iter().enumerate().skip(first).rev() {
        let s = motion_subspace::<f64>(body);
        let m = multiplier::<f64>(body);
        let f = data.force[i];
        tau[body.coord] += s.dot(&f) * m;
        for j in 0..NQ {
            dtau[(body.coord, j)] += s.dot(&t.force[i][j]) * m;
        }
        if let Some(p) = body.parent.filter(|&p| p >= first) {
            let xp = *parent_placement(data, i);
            data.force[p] = data.force[p].add(&xp.act_force(&f));
            for j in 0..NQ {
                t.force[p][j] = t.force[p][j].add(&xp.act_force(&t.force[i][j]));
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
    let mut jac = VelocityJacobian::zeros();
    for j in 0..NQ {
        let dr0 = dtau[(i5, j)] + if j == i5 { mu5 } else { 0.0 };
        let dr1 = dtau[(i6, j)] + if j == i6 { mu6 } else { 0.0 };
        jac[(0, j)] = -(e * dr0 - b * dr1) / det;
        jac[(1, j)] = -(a * dr1 - c * dr0) / det;
    }
    (na, jac)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::non_actuated_after_fk;
    use crate::kinematics::forward_kinematics;
    use num_dual::Dual64;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Against dual numbers (one `Dual64` pass of (4.9) per velocity direction) and the
    /// plain `f64` value, at random states.
    #[test]
    fn matches_dual_numbers() {
        let model = Model::default_crane();
        let (mut data, mut dual) = (Data::new(&model), Data::<Dual64>::new(&model));
        let mut tangents = VelocityTangents::new(&model);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let l = &model.limits;
        for _ in 0..20 {
            let q = JointVector::from_fn(|i, _| rng.random_range(l.position_lower[i]..l.position_upper[i]));
            let qd = JointVector::from_fn(|i, _| rng.random_range(-1.0..1.0) * l.velocity[i]);
            let u = ActuatedVector::from_fn(|i, _| rng.random_range(-1.0..1.0) * l.acceleration[i]);
            forward_kinematics(&model, &mut data, &q);
            let (na, jac) =
                non_actuated_velocity_jacobian_after_fk(&model, &mut data, &mut tangents, &qd, &u);
            let plain = non_actuated_after_fk(&model, &mut data, &qd, &u);
            assert_eq!(na, plain, "value differs from (4.9)");
            forward_kinematics(&model, &mut dual, &q.map(Dual64::from));
            for j in 0..NQ {
                let mut qdj = qd.map(Dual64::from);
                qdj[j].eps = 1.0;
                let out = non_actuated_after_fk(&model, &mut dual, &qdj, &u.map(Dual64::from));
                for r in 0..NNA {
                    let (want, got) = (out[r].eps, jac[(r, j)]);
                    assert!(
                        (want - got).abs() <= 1e-10 * (1.0 + want.abs()),
                        "∂q̈_na[{r}]/∂q̇{j}: {got} vs {want}"
                    );
                }
            }
        }
    }
}
