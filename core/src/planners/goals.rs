//! Seeded samplers of valid goals (SPEC §3): actuated configurations inside the limits whose
//! gripper — grapple hanging at its static equilibrium — lies in the work area beside the
//! truck, collision-free with a margin. Shared by tests, benchmarks and data generation.

use crate::collision::CollisionChecker;
use crate::kinematics::{forward_kinematics, gripper_position, hanging_configuration};
use crate::model::{ACTUATED, ActuatedVector, Data, Model};
use crate::scene::Scene;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Box of gripper positions goals are drawn from, world frame, metres: beside the truck on
/// its +y side (where the wall and the trees stand), above the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorkArea {
    pub x: [f64; 2],
    pub y: [f64; 2],
    pub z: [f64; 2],
}

/// The default work area: x ∈ [−2, 7], y ∈ [2, 8], z ∈ [0.3, 4] m.
pub const WORK_AREA: WorkArea = WorkArea { x: [-2.0, 7.0], y: [2.0, 8.0], z: [0.3, 4.0] };

/// Smallest clearance (m) between any crane body and any obstacle at a goal.
pub const GOAL_CLEARANCE: f64 = 0.05;

/// Goal rotator angles are drawn from [−π, π] (the limits allow ±4π; one turn suffices).
pub const GOAL_Q7_RANGE: [f64; 2] = [-std::f64::consts::PI, std::f64::consts::PI];

impl WorkArea {
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        let inside = |v: f64, r: [f64; 2]| v >= r[0] && v <= r[1];
        inside(p.x, self.x) && inside(p.y, self.y) && inside(p.z, self.z)
    }
}

/// Why a configuration is not a valid goal.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GoalError {
    #[error("goal q{joint} = {value} is outside its limits [{lower}, {upper}]")]
    OutOfLimits { joint: usize, value: f64, lower: f64, upper: f64 },
    #[error("goal gripper position ({:.2}, {:.2}, {:.2}) m is in collision: {body} {distance:.3} m from {obstacle} (clearance needed {GOAL_CLEARANCE} m)", position.x, position.y, position.z)]
    InCollision { position: Vector3<f64>, body: String, obstacle: String, distance: f64 },
    #[error("no valid goal found in {tries} tries (scene too cluttered for the work area?)")]
    NotFound { tries: usize },
}

/// Check a goal: limits, and collision-free with [`GOAL_CLEARANCE`] with the grapple hanging.
/// Returns the gripper position.
pub fn check_goal(
    model: &Model,
    checker: &mut CollisionChecker,
    data: &mut Data,
    qa: &ActuatedVector,
) -> Result<Vector3<f64>, GoalError> {
    let l = &model.limits;
    for (i, &j) in ACTUATED.iter().enumerate() {
        let (lower, upper) = (l.position_lower[j], l.position_upper[j]);
        if !(qa[i] >= lower && qa[i] <= upper) {
            return Err(GoalError::OutOfLimits { joint: j + 1, value: qa[i], lower, upper });
        }
    }
    let q = hanging_configuration(model, qa);
    forward_kinematics(model, data, &q);
    let position = gripper_position(model, data);
    let closest = checker
        .signed_distances(model, data, &q)
        .into_iter()
        .min_by(|a, b| a.distance.total_cmp(&b.distance));
    if let Some(p) = closest.filter(|p| p.distance < GOAL_CLEARANCE) {
        return Err(GoalError::InCollision {
            position,
            body: checker.crane_bodies()[p.body].name.clone(),
            obstacle: checker.obstacles()[p.obstacle].name.clone(),
            distance: p.distance,
        });
    }
    Ok(position)
}

/// Seeded sampler of valid goals for one scene: the same seed gives the same goals.
#[derive(Debug)]
pub struct GoalSampler<'m> {
    model: &'m Model,
    checker: CollisionChecker,
    data: Data,
    rng: ChaCha8Rng,
    area: WorkArea,
    /// Rejection-sampling budget per goal.
    pub max_tries: usize,
}

impl<'m> GoalSampler<'m> {
    pub fn new(model: &'m Model, scene: &Scene, seed: u64) -> Self {
        Self::with_area(model, scene, seed, WORK_AREA)
    }

    pub fn with_area(model: &'m Model, scene: &Scene, seed: u64, area: WorkArea) -> Self {
        GoalSampler {
            model,
            checker: CollisionChecker::new(model, scene),
            data: Data::new(model),
            rng: ChaCha8Rng::seed_from_u64(seed),
            area,
            max_tries: 100_000,
        }
    }

    /// Next valid goal `[q1 q2 q3 q4 q7]`: uniform over the joint limits (q7 over
    /// [`GOAL_Q7_RANGE`]), rejected unless the gripper is in the work area and the crane
    /// is collision-free with [`GOAL_CLEARANCE`].
    pub fn sample(&mut self) -> Result<ActuatedVector, GoalError> {
        for _ in 0..self.max_tries {
            let mut qa = self.model.limits.sample_actuated(&mut self.rng);
            qa[4] = self.rng.random_range(GOAL_Q7_RANGE[0]..GOAL_Q7_RANGE[1]);
            match check_goal(self.model, &mut self.checker, &mut self.data, &qa) {
                Ok(p) if self.area.contains(&p) => return Ok(qa),
                _ => continue,
            }
        }
        Err(GoalError::NotFound { tries: self.max_tries })
    }
}
