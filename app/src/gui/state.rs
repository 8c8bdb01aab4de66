//! The workbench's one state struct. All computation is core's (IK, goal check, scenario
//! validation, planners); this file keeps the results and says what is invalid and why.

use super::jobs::{Job, PlanRequest};
use super::playback::Timeline;
pub use super::result::{PlanResult, Planner, crane_color, egui_color, format_seconds, planner_color};
use crate::render::scene::gripper_path;
use crate::render::{Camera, Path, SceneSpec, ViewPreset};
use craneplan::Model;
use craneplan::collision::CollisionChecker;
use craneplan::kinematics::ik::solve_gripper_position;
use craneplan::kinematics::{forward_kinematics, gripper_position, hanging_configuration};
use craneplan::learning::features::Policy;
use craneplan::learning::network::Network;
use craneplan::learning::policy::{ControlPolicy, ViaPointPolicy};
use craneplan::model::{ActuatedVector, Data};
use craneplan::planners::RunControl;
use craneplan::planning::{
    Metrics, NetworkChoice, PlannerSettings, Problem, ProblemError, network_for, plan,
};
use craneplan::scene::{
    Obstacles, Scenario, TREE_AREA_X, TREE_AREA_Y, WALL_HEIGHT_RANGE, WALL_TRAINING_HEIGHTS,
};
use nalgebra::Vector3;
use std::sync::Arc;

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

/// A network the user loaded from a file, for one policy.
#[derive(Clone, Debug)]
pub struct LoadedNetwork {
    pub network: Network,
    /// The file it came from.
    pub name: String,
}

/// What a pointer drag in the 3D view is moving.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Drag {
    Camera,
    WallTop,
    Tree(usize),
    GoalHeight,
}

/// The paths typed in the Files section.
#[derive(Clone, Debug)]
pub struct FilePaths {
    pub scenario: String,
    /// Export base name: `BASE-PLANNER.json` / `.csv`.
    pub export: String,
    pub network: String,
    pub screenshot: String,
    /// A trajectory file to show (from `craneplan plan --out`, or an export).
    pub trajectory: String,
    /// Last outcome, shown under the buttons (error in red).
    pub message: Option<(String, bool)>,
}

impl Default for FilePaths {
    fn default() -> Self {
        FilePaths {
            scenario: "scenario.toml".into(),
            export: "trajectory".into(),
            network: "model.safetensors".into(),
            screenshot: "workbench.png".into(),
            trajectory: "trajectory-vpsto.json".into(),
            message: None,
        }
    }
}

#[derive(Debug)]
pub struct State {
    pub model: Arc<Model>,
    /// The scenario being edited: its name (the built-in or file it came from), its start
    /// (always set) and its obstacles. The goal lives in [`State::goal`]; edit the
    /// obstacles through the setters, which keep the checker and the problem current.
    scenario: Scenario,
    /// Collision checker of the scenario's scene, rebuilt once per obstacle edit and
    /// shared by the goal check, the network runs and the validations.
    checker: CollisionChecker,
    /// The planning problem of the scenario and goal, when both are valid.
    problem: Option<Problem>,
    pub goal: Goal,
    /// Why the obstacles are invalid (e.g. a tree on the truck), with the tree concerned.
    pub scene_problem: Option<(String, Option<usize>)>,
    pub camera: Camera,
    pub show_collision: bool,
    /// Play the plans with the grapple swinging (the swing-aware replay) instead of as
    /// planned; changes only VP-STO's and the via-point net's, the others are dynamic.
    pub simulate_swing: bool,
    /// At most one result per planner.
    pub results: Vec<PlanResult>,
    /// Bumped whenever the planning problem (obstacles, goal) changes; results planned
    /// for an older revision are stale.
    pub problem_revision: u64,
    /// Re-run the networks on every change of goal or obstacles (they take microseconds).
    pub live_networks: bool,
    /// Settings of the planners run on the worker (experts, hybrids).
    pub settings: PlannerSettings,
    /// Networks loaded from files (via-point, control); otherwise the shipped ones.
    pub loaded: [Option<LoadedNetwork>; 2],
    /// Why a network planner has no result now (no network for this scenario, a shape
    /// mismatch, ...), per network planner (via-point, control).
    pub network_problem: [Option<String>; 2],
    pub timeline: Timeline,
    /// Paths typed in the Files section.
    pub files: FilePaths,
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
        let scenario = Scenario {
            name: String::new(),
            start_qa: Some(model.start_qa.into()),
            goal_qa: None,
            obstacles: Obstacles::None,
        };
        let checker = CollisionChecker::new(&model, &scenario.scene());
        let mut s = State {
            model,
            scenario,
            checker,
            problem: None,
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
            simulate_swing: false,
            results: Vec::new(),
            problem_revision: 0,
            live_networks: true,
            settings: PlannerSettings::seeded(1),
            loaded: [None, None],
            network_problem: [None, None],
            timeline: Timeline::default(),
            files: Default::default(),
            job: None,
            drag: None,
            view_rect: None,
            status: "ready".into(),
            revision: 0,
        };
        s.load_builtin("wall");
        s
    }

    /// The scenario as it is now (start set, goal not: see [`State::goal`]).
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    pub fn obstacles(&self) -> &Obstacles {
        &self.scenario.obstacles
    }

    /// Start, actuated joints `[q1 q2 q3 q4 q7]`.
    pub fn start_qa(&self) -> ActuatedVector {
        self.scenario.start_qa_or_default(&self.model)
    }

    pub fn load_builtin(&mut self, name: &str) {
        match Scenario::builtin(name) {
            Ok(sc) => {
                self.status = format!("scenario '{name}' loaded");
                self.adopt(sc);
            }
            Err(e) => {
                self.status = e.to_string();
                self.obstacles_changed();
            }
        }
        // A gripper-position goal not solved yet (the shipped defaults): solve it now, so
        // that the workbench opens with its ghost crane and the planners enabled.
        if self.goal.qa.is_none() && self.goal.problem.is_none() && self.goal.input == GoalInput::Position {
            let target = self.goal.target;
            self.set_goal_target(target);
        }
    }

    /// Take a loaded scenario's name, start and obstacles (and its goal, if it has one).
    fn adopt(&mut self, sc: Scenario) {
        let goal = sc.goal_qa;
        self.scenario =
            Scenario { start_qa: Some(sc.start_qa_or_default(&self.model).into()), goal_qa: None, ..sc };
        self.obstacles_changed();
        if let Some(g) = goal {
            self.set_goal_joints(ActuatedVector::from(g));
        }
    }

    /// Re-validate the obstacles and rebuild the checker after an edit, then the goal;
    /// old plans no longer apply.
    fn obstacles_changed(&mut self) {
        self.scene_problem = self.scenario.validate(&self.model).err().map(|e| {
            let tree = e
                .field()
                .and_then(|f| f.strip_prefix("obstacles.positions["))
                .and_then(|f| f.strip_suffix(']'))
                .and_then(|i| i.parse().ok());
            (e.to_string(), tree)
        });
        self.checker = CollisionChecker::new(&self.model, &self.scenario.scene());
        self.check_goal();
    }

    pub fn set_wall_height(&mut self, h: f64) {
        let [lo, hi] = WALL_HEIGHT_RANGE;
        self.scenario.obstacles = Obstacles::Wall { height: h.clamp(lo, hi) };
        self.obstacles_changed();
    }

    /// Move tree `i` to `(x, y)`, kept inside the tree area.
    pub fn set_tree(&mut self, i: usize, xy: [f64; 2]) {
        if let Obstacles::Trees { positions } = &mut self.scenario.obstacles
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
        match solve_gripper_position(&self.model, &target, self.goal.q7, Some(&self.start_qa())) {
            Ok(sol) => {
                self.goal.qa = Some(sol.qa);
                self.check_goal();
            }
            Err(e) => {
                self.goal.qa = None;
                self.goal.reached = None;
                self.goal.problem = Some(format!("unreachable: {e}"));
                self.problem = None;
                self.problem_changed();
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

    /// Limits and collisions of the goal and start (core's problem check with the cached
    /// checker); the problem changed, so the networks re-run.
    fn check_goal(&mut self) {
        self.problem = None;
        if let Some(qa) = self.goal.qa {
            let m = &self.model;
            let mut data = Data::new(m);
            forward_kinematics(m, &mut data, &hanging_configuration(m, &qa));
            self.goal.reached = Some(gripper_position(m, &data));
            let start = self.start_qa();
            match Problem::with_checker(m, self.scenario.clone(), Some(start), qa, &mut self.checker) {
                Ok(p) => {
                    self.goal.problem = None;
                    self.problem = Some(p).filter(|_| self.scene_problem.is_none());
                }
                Err(ProblemError::Goal(e)) => self.goal.problem = Some(e.to_string()),
                Err(e) => self.goal.problem = Some(e.to_string()),
            }
        }
        self.problem_changed();
    }

    /// Goal or obstacles changed: older results become stale, the networks follow.
    fn problem_changed(&mut self) {
        self.revision += 1;
        self.problem_revision += 1;
        if self.live_networks {
            self.run_networks();
        }
    }

    /// The current problem, if the goal and the scene are valid.
    pub fn problem(&self) -> Option<&Problem> {
        self.problem.as_ref()
    }

    pub fn is_stale(&self, r: &PlanResult) -> bool {
        r.problem_revision != self.problem_revision
    }

    pub fn result(&self, planner: Planner) -> Option<&PlanResult> {
        self.results.iter().find(|r| r.planner == planner)
    }

    /// Keep `r` as its planner's result (replacing an older one), in planner order.
    pub fn store_result(&mut self, r: PlanResult) {
        self.results.retain(|o| o.planner != r.planner);
        self.results.push(r);
        self.results.sort_by_key(|r| r.planner as usize);
        self.revision += 1;
    }

    /// The network `policy` uses in the current scenario: a loaded file, else the shipped
    /// one for the obstacle kind.
    pub fn network(&self, policy: Policy) -> Result<(Network, String), String> {
        let slot = policy_slot(policy);
        let kind = self.scenario.obstacles.kind_name();
        let choice = match &self.loaded[slot] {
            Some(l) => NetworkChoice::Loaded(&l.network, &l.name),
            None if craneplan::learning::shipped::shipped(policy, kind).is_none() => {
                return Err(format!(
                    "no {} net shipped for the {kind} scenario yet: load one in Files",
                    policy.name()
                ));
            }
            None => NetworkChoice::Shipped,
        };
        network_for(policy, &self.scenario.obstacles, choice).map_err(|e| e.to_string())
    }

    /// Re-run both network planners on the current problem, in this frame (via-point net
    /// ≈ 10 µs, control net ≈ 1–2 ms per rollout); metrics follow later ([`Self::update_metrics`]).
    pub fn run_networks(&mut self) {
        for planner in [Planner::VpstoNet, Planner::OcNet] {
            self.run_network(planner);
        }
    }

    /// Run one network planner now; a missing network or a failure is kept as a message.
    pub fn run_network(&mut self, planner: Planner) {
        let Some(policy) = planner.policy() else { return };
        let slot = policy_slot(policy);
        let (net, name) = match self.network(policy) {
            Ok(n) => n,
            Err(e) => {
                self.network_problem[slot] = Some(e);
                return;
            }
        };
        self.network_problem[slot] = None;
        let Some(problem) = self.problem.clone() else { return };
        let choice = NetworkChoice::Loaded(&net, &name);
        match plan(
            &self.model,
            planner,
            &problem,
            &PlannerSettings::seeded(1),
            choice,
            &RunControl::default(),
        ) {
            Ok(outcome) if !outcome.trajectory.is_empty() => {
                self.network_problem[slot] = None;
                let path = gripper_path(&self.model, &outcome.trajectory.q);
                let r = PlanResult {
                    planner,
                    problem,
                    outcome,
                    metrics: None,
                    path,
                    problem_revision: self.problem_revision,
                    network: Some(name),
                };
                self.store_result(r);
            }
            Ok(_) => self.network_problem[slot] = Some("the network gave an empty trajectory".into()),
            Err(e) => self.network_problem[slot] = Some(e.to_string()),
        }
    }

    /// Validate the results that have no metrics yet (call when no drag is going on).
    pub fn update_metrics(&mut self) {
        let m = self.model.clone();
        for r in self.results.iter_mut().filter(|r| r.metrics.is_none()) {
            r.metrics = Some(if r.problem_revision == self.problem_revision {
                r.outcome.metrics(&m, &r.problem, &mut self.checker)
            } else {
                // Planned for an older scene: validated against its own.
                r.outcome.metrics(&m, &r.problem, &mut CollisionChecker::new(&m, &r.problem.scenario.scene()))
            });
        }
    }

    /// The metrics of `r` (computed now if the result has none yet).
    pub fn metrics_of(&self, r: &PlanResult) -> Metrics {
        r.metrics.clone().unwrap_or_else(|| {
            r.outcome.metrics(
                &self.model,
                &r.problem,
                &mut CollisionChecker::new(&self.model, &r.problem.scenario.scene()),
            )
        })
    }

    /// Load a network file for `policy`; it must fit the current scenario (input count)
    /// and the policy (outputs). The error names what does not fit.
    pub fn load_network(&mut self, policy: Policy, path: &std::path::Path) -> Result<String, String> {
        let net = Network::load(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let obstacles = self.scenario.obstacle_parameters().len();
        let fits = match policy {
            Policy::ViaPoint => ViaPointPolicy::new(&self.model, net.clone(), obstacles).map(|_| ()),
            Policy::Control => ControlPolicy::new(net.clone(), obstacles).map(|_| ()),
        };
        fits.map_err(|e| format!("{}: {e}", path.display()))?;
        let a = net.architecture();
        let text = format!(
            "{} net {} ({} inputs, {}x{}, {} outputs)",
            policy.name(),
            path.display(),
            a.inputs,
            a.layers,
            a.width,
            a.outputs
        );
        self.loaded[policy_slot(policy)] =
            Some(LoadedNetwork { network: net, name: path.display().to_string() });
        self.problem_changed();
        Ok(text)
    }

    /// Use the shipped network for `policy` again.
    pub fn unload_network(&mut self, policy: Policy) {
        self.loaded[policy_slot(policy)] = None;
        self.problem_changed();
    }

    /// Open a scenario file (obstacles, start, optional goal), validated by core.
    pub fn open_scenario(&mut self, path: &std::path::Path) -> Result<(), String> {
        let sc = Scenario::from_file(path).map_err(|e| format!("{}: {e}", path.display()))?;
        sc.validate(&self.model).map_err(|e| format!("{}: {e}", path.display()))?;
        self.adopt(sc);
        self.status = format!("opened {}", path.display());
        Ok(())
    }

    /// Show a trajectory file planned elsewhere (`craneplan plan --out`, an export): its
    /// scenario and goal become the current ones and it is its planner's result.
    pub fn open_trajectory(&mut self, path: &std::path::Path) -> Result<String, String> {
        let file = craneplan::planning::TrajectoryFile::load(path).map_err(|e| e.to_string())?;
        file.scenario.validate(&self.model).map_err(|e| format!("{}: its scenario: {e}", path.display()))?;
        self.adopt(Scenario { goal_qa: Some(file.goal_qa), ..file.scenario.clone() });
        let problem = file.problem();
        let outcome = file.outcome();
        let network = match &file.settings {
            craneplan::planning::PlanDetails::ViaPointNet { network, .. }
            | craneplan::planning::PlanDetails::ControlNet { network, .. } => Some(network.model.clone()),
            _ => None,
        };
        let r = PlanResult {
            planner: file.planner,
            path: gripper_path(&self.model, &outcome.trajectory.q),
            problem,
            outcome,
            metrics: Some(file.metrics()),
            problem_revision: self.problem_revision,
            network,
        };
        let text = format!("{}: {} from {}", file.planner.label(), r.summary(), path.display());
        self.store_result(r);
        self.timeline.restart();
        self.status = text.clone();
        Ok(text)
    }

    /// Save the current scenario with the goal (as joints) to a TOML file.
    pub fn save_scenario(&mut self, path: &std::path::Path) -> Result<(), String> {
        let mut sc = self.scenario.clone();
        sc.goal_qa = self.goal.qa.filter(|_| self.goal.problem.is_none()).map(Into::into);
        let text = sc.to_toml_string().map_err(|e| e.to_string())?;
        craneplan::io::write_atomic(path, text.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?;
        self.status = format!("saved {}", path.display());
        Ok(())
    }

    pub fn goal_valid(&self) -> bool {
        self.goal.qa.is_some() && self.goal.problem.is_none() && self.scene_problem.is_none()
    }

    /// Start a planner on a worker thread (replacing a running one).
    pub fn start_plan(&mut self, planner: Planner, repaint: impl Fn() + Send + 'static) {
        let Some(problem) = self.problem.clone() else {
            self.status = "no valid goal to plan to".into();
            return;
        };
        let request = PlanRequest {
            model: self.model.clone(),
            problem,
            planner,
            problem_revision: self.problem_revision,
            settings: self.settings.clone(),
        };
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
                self.status = format!("{}: {}", planner.label(), result.summary());
                self.store_result(result);
                self.timeline.restart();
            }
            Err(e) => self.status = format!("{} failed: {e}", planner.label()),
        }
        self.revision += 1;
    }

    /// The trajectory the view plays for `r`: as planned, or with the grapple swinging
    /// ([`State::simulate_swing`], once the result is validated).
    pub fn shown_trajectory<'a>(&self, r: &'a PlanResult) -> &'a craneplan::planners::Trajectory {
        let swinging = r.metrics.as_ref().and_then(|m| m.swing.as_ref().ok()).map(|s| &s.trajectory);
        match swinging {
            Some(t) if self.simulate_swing => t,
            _ => &r.outcome.trajectory,
        }
    }

    /// Longest trajectory shown, s (the timeline's end).
    pub fn playback_end(&self) -> f64 {
        self.results.iter().map(|r| r.outcome.trajectory.duration()).fold(0.0, f64::max)
    }

    /// What the 3D view shows now: with results, each planner's crane at the timeline's
    /// time in its colour (the start crane hidden), with its gripper path.
    pub fn scene_spec(&self) -> SceneSpec {
        let m = &self.model;
        let t = self.timeline.time;
        SceneSpec {
            obstacles: self.scenario.obstacles.clone(),
            q: hanging_configuration(m, &self.start_qa()),
            show_crane: self.results.is_empty(),
            cranes: self
                .results
                .iter()
                .map(|r| (self.shown_trajectory(r).sample(t).0, crane_color(r.planner)))
                .collect(),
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

    /// Write the 3D view as it is now (same camera) to a PNG, offscreen.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn screenshot(&mut self, path: &std::path::Path, size: [u32; 2]) -> Result<(), String> {
        use crate::render::offscreen::{Offscreen, encode_png};
        let mesh = crate::render::scene::build(&self.model, &self.scene_spec());
        let mut gpu = Offscreen::new().map_err(|e| e.to_string())?;
        let frame = gpu.render(&mesh, &self.camera, size[0], size[1]).map_err(|e| e.to_string())?;
        let png = encode_png(&frame).map_err(|e| e.to_string())?;
        craneplan::io::write_atomic(path, &png).map_err(|e| format!("{}: {e}", path.display()))?;
        self.status = format!("saved {}", path.display());
        Ok(())
    }

    /// Training wall heights for quick buttons.
    pub fn wall_presets() -> &'static [f64] {
        &WALL_TRAINING_HEIGHTS
    }
}

/// Index of a policy in the per-network arrays (via-point 0, control 1).
pub fn policy_slot(policy: Policy) -> usize {
    match policy {
        Policy::ViaPoint => 0,
        Policy::Control => 1,
    }
}
