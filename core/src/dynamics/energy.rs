//! Energy of the swinging grapple (SPEC §1, thesis §4.2.1), used in evaluation.

use super::crba::non_actuated_block_after_fk;
use crate::kinematics::{forward_kinematics, hanging_equilibrium, potential_energy};
use crate::model::{Data, JointVector, Model, NON_ACTUATED, actuated_part, assemble};
use std::f64::consts::FRAC_PI_2;

/// Energy of the free grapple, see [`grapple_energy`]. Joules, except `normalized`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GrappleEnergy {
    /// `½ q̇_naᵀ D_na(q) q̇_na`, J: the kinetic energy of the swing relative to the crane.
    pub kinetic: f64,
    /// Potential energy of the bodies moved by q5 minus its value at the static hanging
    /// equilibrium for the same actuated joints, J (≥ 0 near the equilibrium).
    pub potential: f64,
    /// `(kinetic + potential) / reference`: 0 at rest in equilibrium, 1 at rest deflected
    /// 90° in q5 from equilibrium.
    pub normalized: f64,
    /// The scale: potential energy of the grapple at rest deflected 90° in q5 from the
    /// equilibrium (q6 at its equilibrium value), J. Equals `m g d` of the compound pendulum.
    pub reference: f64,
}

/// Energy of the swinging grapple at state `(q, qd)` (rad, m; rad/s, m/s, natural order).
///
/// * Kinetic: `½ q̇_naᵀ D_na q̇_na` with `q̇_na = [q̇5, q̇6]` — the swing's own kinetic energy,
///   i.e. what remains if the actuated joints stop at this instant (the crane's own motion
///   is not counted as swing).
/// * Potential: of the bodies moved by q5 (the pendulum link, rotator, grapple, jaws) minus
///   its value at the static hanging equilibrium `(q5*, q6*)` for the same actuated joints.
/// * Normalisation: divided by the potential at `(q5* + π/2, q6*)` at rest. Since the
///   equilibrium puts the pendulum's centre of mass straight below the horizontal q5
///   axis, this is `m g d` (`d` its distance from the axis) and the same for −π/2; so 0 =
///   at rest in equilibrium, 1 = at rest deflected 90° in q5 either way. A swing purely
///   in q5 of amplitude `θ` has `normalized = 1 − cos θ`.
///
/// Not for the hot path: it solves the hanging equilibrium (Newton, a few µs to tens of
/// µs) and allocates a small index list.
pub fn grapple_energy(model: &Model, data: &mut Data, q: &JointVector, qd: &JointVector) -> GrappleEnergy {
    let pendulum = model.bodies_moved_by(NON_ACTUATED[0]);
    forward_kinematics(model, data, q);
    let d = non_actuated_block_after_fk(model, data);
    let v_now = potential_energy(model, data, &pendulum);
    let w = nalgebra::Vector2::new(qd[NON_ACTUATED[0]], qd[NON_ACTUATED[1]]);
    let kinetic = 0.5 * w.dot(&(d * w));

    let qa = actuated_part(q);
    let eq = hanging_equilibrium(model, &qa);
    let mut pendulum_potential = |q5: f64| {
        forward_kinematics(model, data, &assemble(&qa, q5, eq.q6));
        potential_energy(model, data, &pendulum)
    };
    let v_eq = pendulum_potential(eq.q5);
    let reference = pendulum_potential(eq.q5 + FRAC_PI_2) - v_eq;
    // Leave data's placements at the queried q, as every other function here does.
    forward_kinematics(model, data, q);

    let potential = v_now - v_eq;
    GrappleEnergy { kinetic, potential, normalized: (kinetic + potential) / reference, reference }
}
