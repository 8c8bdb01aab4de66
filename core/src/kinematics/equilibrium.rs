//! Static hanging equilibrium of the free grapple (q5, q6) for given actuated joints, and
//! the crane's start configuration with the grapple hanging.
//!
//! The equilibrium is where the gravity torques of q5 and q6 vanish, i.e. the minimum of
//! the potential energy of the bodies they move. It is found by Newton's method on that
//! potential, with exact first and second derivatives from second-order dual numbers along three directions; it does
//! not use the dynamics code, so it is also an independent check of `g(q)` there.

use super::forward_kinematics;
use crate::model::{ActuatedVector, Data, JointVector, Model, assemble};
use crate::spatial::{Real, real};
use num_dual::Dual2_64;
use std::f64::consts::FRAC_PI_2;

/// Potential energy (J, relative to the ground) of the bodies `bodies`, after
/// [`forward_kinematics`].
pub fn potential_energy<T: Real>(model: &Model, data: &Data<T>, bodies: &[usize]) -> T {
    let g = model.gravity.map(real::<T>);
    bodies.iter().fold(T::zero(), |acc, &b| {
        let inertia = &model.bodies[b].inertia;
        let com = data.world_m_body[b].transform_point(&inertia.com.map(real));
        acc - g.dot(&com) * real(inertia.mass)
    })
}

/// Result of [`hanging_equilibrium`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Equilibrium {
    pub q5: f64,
    pub q6: f64,
    /// Newton iterations used.
    pub iterations: usize,
    /// Norm of the remaining gravity torque `[dV/dq5, dV/dq6]`, N m.
    pub residual: f64,
}

/// Static hanging equilibrium (q5, q6) of the grapple for actuated joints `qa`
/// (`[q1 q2 q3 q4 q7]`), starting from the plumb pose `q5 = pi/2 - q2 - q3, q6 = pi/2`.
pub fn hanging_equilibrium(model: &Model, qa: &ActuatedVector) -> Equilibrium {
    let pendulum = model.bodies_moved_by(4);
    let mut data = Data::<Dual2_64>::new(model);
    let mut x = [FRAC_PI_2 - qa[1] - qa[2], FRAC_PI_2];
    // First and second derivative of the pendulum potential along direction `dir`.
    let mut along = |x: [f64; 2], dir: [f64; 2]| -> (f64, f64) {
        let v = |i: usize| Dual2_64::new(x[i], dir[i], 0.0);
        let q: JointVector<Dual2_64> = assemble(&qa.map(Dual2_64::from), v(0), v(1));
        forward_kinematics(model, &mut data, &q);
        let e = potential_energy(model, &data, &pendulum);
        (e.v1, e.v2)
    };
    let mut iterations = 0;
    let mut residual = f64::INFINITY;
    for it in 0..50 {
        let (g0, h00) = along(x, [1.0, 0.0]);
        let (g1, h11) = along(x, [0.0, 1.0]);
        let (_, hdiag) = along(x, [1.0, 1.0]);
        let h01 = 0.5 * (hdiag - h00 - h11);
        residual = g0.hypot(g1);
        iterations = it;
        let det = h00 * h11 - h01 * h01;
        let (dx0, dx1) = if h00 > 0.0 && det > 0.0 {
            ((h11 * g0 - h01 * g1) / det, (h00 * g1 - h01 * g0) / det)
        } else {
            // Not convex here: a small gradient step towards lower potential.
            (g0 * 1e-3, g1 * 1e-3)
        };
        if dx0.hypot(dx1) < 1e-14 || residual < 1e-11 {
            break;
        }
        x[0] -= dx0;
        x[1] -= dx1;
    }
    Equilibrium { q5: x[0], q6: x[1], iterations, residual }
}

/// Full configuration with q5, q6 at their static hanging equilibrium.
pub fn hanging_configuration(model: &Model, qa: &ActuatedVector) -> JointVector {
    let eq = hanging_equilibrium(model, qa);
    assemble(qa, eq.q5, eq.q6)
}

/// The crane's start configuration: the actuated part [`Model::start_qa`] from the
/// parameters, q5, q6 at their static hanging equilibrium.
pub fn start_configuration(model: &Model) -> JointVector {
    hanging_configuration(model, &model.start_qa)
}
