//! The workbench's one state struct. All computation is core's (IK, goal check, scenario
//! validation, planners); this file keeps the results and says what is invalid and why.

use super::jobs::{Job, PlanRequest};
use crate::planning::Problem;
use crate::render::scene::PATH_COLORS;
use crate::render::{Camera, Path, SceneSpec, ViewPreset};
use craneplan::Model;
use craneplan::collision::CollisionChecker;
use craneplan::kinematics::ik::solve_gripper_position;
use craneplan::kinematics::{forward_kinematics, gripper_position, hanging_configuration};
use craneplan::model::{ActuatedVector, Data};
use craneplan::planners::goals::check_goal;
use craneplan::scene::{
    Obstacles, Scenario, TREE_AREA_X, TREE_AREA_Y, WALL_HEIGHT_RANGE, WALL_TRAINING_HEIGHTS,
};
use nalgebra::Vector3;
use std::sync::Arc;

/// The planners the workbench offers (one enum for CLI and GUI).
pub use crate::planning::PlannerKind as Planner;

/// Colour of a planner's gripper path in the 3D view.
pub fn planner_color(planner: Planner) -> [f32; 3] {
    PATH_COLORS[planner as usize % PATH_COLORS.len()]
}

/// How the goal was given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GoalInput {
    /// Gripper position (ground click + height), solved by IK.
    Position,
    /// Joint values set directly.
    Joints,
}

/// The goal: what the user asked for and what core made of it.
#[derive(Clone, Debug, PartialEq)]
pub struct Goal {
    pub input: GoalInput,
    /// Requested gripper point, world, m.
    pub target: Vector3<f64>,
    /// Rotator angle used by IK, rad.
    pub q7: f64,
    /// Actuated joints [q1 q2 q3 q4 q7] (IK result or the sliders).
    pub qa: Option<ActuatedVector>,
    /// Gripper point reached by `qa`, world, m.
    pub reached: Option<Vector3<f64>>,
    /// Why this is not a valid goal (unreachable, in collision, …); `None` when valid.
    pub problem: Option<String>,
}

/// A finished plan, drawn as a gripper path.
#[derive(Clone, Debug)]
pub struct PlanResult {
    pub planner: Planner,
    pub path: Vec<Vector3<f64>>,
    pub summary: String,
}

/// What a pointer drag in the 3D view is moving.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Drag {
    Camera,
    WallTop,
    Tree(usize),
    GoalHeight,
}

#[derive(Debug)]
pub struct State {
    pub model: Arc<Model>,
    /// Built-in scenario the obstacles came from (`none`, `wall`, `trees`).
    pub scenario: String,
    pub obstacles: Obstacles,
    pub start_qa: ActuatedVector,
    pub goal: Goal,
    /// Why the obstacles are invalid (e.g. a tree on the truck), with the tree concerned.
    pub scene_problem: Option<(String, Option<usize>)>,
    pub camera: Camera,
    pub show_collision: bool,
    pub results: Vec<PlanResult>,
    pub job: Option<Job>,
    pub drag: Option<Drag>,
    /// Where the 3D view was drawn last frame, egui points.
    pub view_rect: Option<egui::Rect>,
    /// Last message for the status bar.
    pub status: String,
    /// Bumped on every change that alters the 3D scene.
    pub revision: u64,
}

impl State {
    /// The shipped defaults: the `wall` scenario and a goal beyond the wall.
    pub fn new(model: Arc<Model>) -> State {
        let start_qa = model.start_qa;
        let mut s = State {
            model,
            scenario: String::new(),
            obstacles: Obstacles::None,
            start_qa,
            goal: Goal {
                input: GoalInput::Position,
                target: Vector3::new(2.5, 5.0, 1.0),
                q7: 0.0,
                qa: None,
                reached: None,
                problem: None,
            },
            scene_problem: None,
            camera: Camera::preset(ViewPreset::Iso),
            show_collision: false,
            results: Vec::new(),
            job: None,
            drag: None,
            view_rect: None,
            status: "ready".into(),
            revision: 0,
        };
        s.load_builtin("wall");
        s
    }

    pub fn load_builtin(&mut self, name: &str) {
        match Scenario::builtin(name) {
            Ok(sc) => {
                self.scenario = name.to_string();
                self.start_qa = sc.start_qa_or_default(&self.model);
                self.obstacles = sc.obstacles;
                if let Some(g) = sc.goal_qa {
                    self.set_goal_joints(ActuatedVector::from(g));
                }
                self.status = format!("scenario '{name}' loaded");
            }
            Err(e) => self.status = e.to_string(),
        }
        self.obstacles_changed();
        // A gripper-position goal not solved yet (the shipped defaults): solve it now, so
        // that the workbench opens with its ghost crane and the planners enabled.
        if self.goal.qa.is_none() && self.goal.problem.is_none() && self.goal.input == GoalInput::Position {
            let target = self.goal.target;
            self.set_goal_target(target);
        }
    }

    pub fn scenario(&self) -> Scenario {
        Scenario {
            name: self.scenario.clone(),
            start_qa: Some(self.start_qa.into()),
            goal_qa: None,
            obstacles: self.obstacles.clone(),
        }
    }

    /// Re-validate the obstacles and the goal after an edit; old plans no longer apply.
    pub fn obstacles_changed(&mut self) {
        self.scene_problem = self.scenario().validate(&self.model).err().map(|e| {
            let tree = e
                .field()
                .and_then(|f| f.strip_prefix("obstacles.positions["))
                .and_then(|f| f.strip_suffix(']'))
                .and_then(|i| i.parse().ok());
            (e.to_string(), tree)
        });
        self.results.clear();
        self.check_goal();
    }

    pub fn set_wall_height(&mut self, h: f64) {
        let [lo, hi] = WALL_HEIGHT_RANGE;
        self.obstacles = Obstacles::Wall { height: h.clamp(lo, hi) };
        self.obstacles_changed();
    }

    /// Move tree `i` to `(x, y)`, kept inside the tree area.
    pub fn set_tree(&mut self, i: usize, xy: [f64; 2]) {
        if let Obstacles::Trees { positions } = &mut self.obstacles
            && let Some(p) = positions.get_mut(i)
        {
            *p = [xy[0].clamp(TREE_AREA_X[0], TREE_AREA_X[1]), xy[1].clamp(TREE_AREA_Y[0], TREE_AREA_Y[1])];
        }
        self.obstacles_changed();
    }

    /// Goal from a gripper position (ground click, height handle): core's IK, seeded at the
    /// start so that the answer is the reaching posture closest to it.
    pub fn set_goal_target(&mut self, target: Vector3<f64>) {
        self.goal.input = GoalInput::Position;
        self.goal.target = target;
        match solve_gripper_position(&self.model, &target, self.goal.q7, Some(&self.start_qa)) {
            Ok(sol) => {
                self.goal.qa = Some(sol.qa);
                self.check_goal();
            }
            Err(e) => {
                self.goal.qa = None;
                self.goal.reached = None;
                self.goal.problem = Some(format!("unreachable: {e}"));
                self.revision += 1;
            }
        }
    }

    /// Goal from joint values (sliders).
    pub fn set_goal_joints(&mut self, qa: ActuatedVector) {
        self.goal.input = GoalInput::Joints;
        self.goal.qa = Some(qa);
        self.goal.q7 = qa[4];
        self.check_goal();
        if let Some(p) = self.goal.reached {
            self.goal.target = p;
        }
    }

    /// Limits and collisions of the goal (core's goal check against the current scene).
    pub fn check_goal(&mut self) {
        self.revision += 1;
        let Some(qa) = self.goal.qa else { return };
        let m = &self.model;
        let mut data = Data::new(m);
        let q = hanging_configuration(m, &qa);
        forward_kinematics(m, &mut data, &q);
        self.goal.reached = Some(gripper_position(m, &data));
        let mut checker = CollisionChecker::new(m, &self.scenario().scene());
        self.goal.problem = check_goal(m, &mut checker, &mut data, &qa).err().map(|e| e.to_string());
    }

    pub fn goal_valid(&self) -> bool {
        self.goal.qa.is_some() && self.goal.problem.is_none() && self.scene_problem.is_none()
    }

    /// Start a planner on a worker thread (replacing a running one).
    pub fn start_plan(&mut self, planner: Planner, repaint: impl Fn() + Send + 'static) {
        let Some(goal_qa) = self.goal.qa.filter(|_| self.goal_valid()) else {
            self.status = "no valid goal to plan to".into();
            return;
        };
        let problem = Problem {
            scenario: self.scenario(),
            start_qa: self.start_qa,
            goal_qa,
            goal_gripper: self.goal.reached.unwrap_or(self.goal.target),
        };
        let request = PlanRequest { model: self.model.clone(), problem, planner };
        self.job = Some(Job::spawn(request, repaint));
        self.status = format!("{} running...", planner.label());
    }

    pub fn cancel_plan(&mut self) {
        if let Some(job) = self.job.take() {
            job.cancel();
            self.status = format!("{} cancelled", job.planner.label());
        }
    }

    /// Collect a finished job's result.
    pub fn poll_job(&mut self) {
        let Some(job) = &self.job else { return };
        let Some(outcome) = job.try_result() else { return };
        let planner = job.planner;
        self.job = None;
        match outcome {
            Ok(result) => {
                self.status = format!("{}: {}", planner.label(), result.summary);
                self.results.retain(|r| r.planner != planner);
                self.results.push(result);
            }
            Err(e) => self.status = format!("{} failed: {e}", planner.label()),
        }
        self.revision += 1;
    }

    /// What the 3D view shows now.
    pub fn scene_spec(&self) -> SceneSpec {
        let m = &self.model;
        SceneSpec {
            obstacles: self.obstacles.clone(),
            q: hanging_configuration(m, &self.start_qa),
            ghost_q: self.goal.qa.map(|qa| hanging_configuration(m, &qa)),
            goal: Some((self.goal.reached.unwrap_or(self.goal.target), self.goal.problem.is_none())),
            paths: self
                .results
                .iter()
                .map(|r| Path { points: r.path.clone(), color: planner_color(r.planner) })
                .collect(),
            show_collision: self.show_collision,
            show_handles: true,
            invalid_trees: self.scene_problem.as_ref().and_then(|(_, t)| *t).into_iter().collect(),
        }
    }

    /// Training wall heights for quick buttons.
    pub fn wall_presets() -> &'static [f64] {
        &WALL_TRAINING_HEIGHTS
    }
}
