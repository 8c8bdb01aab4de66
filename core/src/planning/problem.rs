//! The planning problem every planner solves: a validated scenario, a start and a goal
//! (actuated joints, grapple hanging at rest) and the goal's gripper point.

use crate::collision::CollisionChecker;
use crate::kinematics::ik::{IkError, solve_gripper_position};
use crate::model::{ActuatedVector, Data, Model};
use crate::planners::goals::{GoalError, check_goal};
use crate::scene::{Scenario, ScenarioError};
use nalgebra::Vector3;

/// A fully specified, validated planning problem.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    pub scenario: Scenario,
    /// Start and goal, actuated joints `[q1 q2 q3 q4 q7]` (rad, q4 in m); the grapple
    /// hangs at rest in both.
    pub start_qa: ActuatedVector,
    pub goal_qa: ActuatedVector,
    /// Gripper point of the goal, world frame, m.
    pub goal_gripper: Vector3<f64>,
}

/// Why a problem is not one a planner can be given.
#[derive(Debug, thiserror::Error)]
pub enum ProblemError {
    #[error("invalid scenario: {0}")]
    Scenario(#[from] ScenarioError),
    #[error("invalid start: {0}")]
    Start(#[source] GoalError),
    #[error("invalid goal: {0}")]
    Goal(#[source] GoalError),
    #[error("goal position not reachable: {0}")]
    Unreachable(#[from] IkError),
    #[error("{what} is not finite: {values:?}")]
    NotFinite { what: &'static str, values: Vec<f64> },
}

impl Problem {
    /// Validate `scenario`, the start (`None`: the scenario's, else the crane's parked
    /// pose) and `goal_qa` (within the joint limits and [`crate::planners::goals::GOAL_CLEARANCE`]
    /// clear of every obstacle with the grapple hanging), and compute the goal's gripper point.
    pub fn new(
        model: &Model,
        scenario: Scenario,
        start_qa: Option<ActuatedVector>,
        goal_qa: ActuatedVector,
    ) -> Result<Problem, ProblemError> {
        scenario.validate(model)?;
        let mut checker = CollisionChecker::new(model, &scenario.scene());
        Problem::with_checker(model, scenario, start_qa, goal_qa, &mut checker)
    }

    /// [`Problem::new`] for a caller that keeps a `checker` of the scenario's scene and has
    /// validated the scenario (the workbench, per edit).
    pub fn with_checker(
        model: &Model,
        scenario: Scenario,
        start_qa: Option<ActuatedVector>,
        goal_qa: ActuatedVector,
        checker: &mut CollisionChecker,
    ) -> Result<Problem, ProblemError> {
        let start_qa = start_qa.unwrap_or_else(|| scenario.start_qa_or_default(model));
        finite("start", start_qa.as_slice())?;
        finite("goal", goal_qa.as_slice())?;
        let mut data = Data::new(model);
        let goal_gripper = check_goal(model, checker, &mut data, &goal_qa).map_err(ProblemError::Goal)?;
        check_goal(model, checker, &mut data, &start_qa).map_err(ProblemError::Start)?;
        Ok(Problem { scenario, start_qa, goal_qa, goal_gripper })
    }

    /// [`Problem::new`] with the goal given as a gripper position (world frame, m) and
    /// rotator angle `q7` (rad), solved by inverse kinematics seeded at the start.
    pub fn from_gripper_goal(
        model: &Model,
        scenario: Scenario,
        start_qa: Option<ActuatedVector>,
        goal_xyz: Vector3<f64>,
        q7: f64,
    ) -> Result<Problem, ProblemError> {
        finite("goal position", goal_xyz.as_slice())?;
        let start = start_qa.unwrap_or_else(|| scenario.start_qa_or_default(model));
        let goal_qa = solve_gripper_position(model, &goal_xyz, q7, Some(&start))?.qa;
        Problem::new(model, scenario, Some(start), goal_qa)
    }
}

fn finite(what: &'static str, values: &[f64]) -> Result<(), ProblemError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ProblemError::NotFinite { what, values: values.to_vec() })
    }
}
