//! Per-query scratch space, reused across calls so that hot loops allocate nothing.

use super::Model;
use crate::spatial::{Force, Inertia, Motion, Real, Se3};

/// Workspace for kinematics and dynamics queries on one [`Model`] (Pinocchio's `Data`).
///
/// Results of the last [`forward_kinematics`](crate::kinematics::forward_kinematics) call
/// are readable; the rest is scratch.
#[derive(Clone, Debug)]
pub struct Data<T: Real = f64> {
    /// Placement of each body in its parent body (or world), after the joint motion.
    pub parent_m_body: Vec<Se3<T>>,
    /// Placement of each body in the world.
    pub world_m_body: Vec<Se3<T>>,
    pub(crate) velocity: Vec<Motion<T>>,
    pub(crate) acceleration: Vec<Motion<T>>,
    pub(crate) force: Vec<Force<T>>,
    pub(crate) composite: Vec<Inertia<T>>,
}

impl<T: Real> Data<T> {
    pub fn new(model: &Model) -> Self {
        let n = model.bodies.len();
        Data {
            parent_m_body: vec![Se3::identity(); n],
            world_m_body: vec![Se3::identity(); n],
            velocity: vec![Motion::zero(); n],
            acceleration: vec![Motion::zero(); n],
            force: vec![Force::zero(); n],
            composite: vec![Inertia::zero(); n],
        }
    }
}
