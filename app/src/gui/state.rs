//! The workbench's one state struct. All computation is core's (IK, goal check, scenario
//! validation, planners); this file keeps the results and says what is invalid and why.

use super::jobs::{Job, PlanRequest};
use super::playback::Timeline;
use crate::export::Metrics;
use crate::planning::{self, NetworkChoice, PlanOutcome, Problem};
use crate::render::scene::{PATH_COLORS, gripper_path};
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
use craneplan::planners::goals::check_goal;
use craneplan::scene::{
    Obstacles, Scenario, TREE_AREA_X, TREE_AREA_Y, WALL_HEIGHT_RANGE, WALL_TRAINING_HEIGHTS,
};
use nalgebra::Vector3;
use std::sync::Arc;

/// The planners the workbench offers (one enum for CLI and GUI).
pub use crate::planning::PlannerKind as Planner;

/// Colour of a planner's gripper path in the 3D view (linear RGB).
pub fn planner_color(planner: Planner) -> [f32; 3] {
    PATH_COLORS[planner as usize % PATH_COLORS.len()]
}

/// Colour of a planner's crane during playback (linear RGB): the experts grey, the
/// networks dark, as in the thesis' figures.
pub fn crane_color(planner: Planner) -> [f32; 3] {
    match planner {
        Planner::Vpsto => [0.42, 0.42, 0.43],
        Planner::Ilqr => [0.22, 0.22, 0.23],
        Planner::VpstoNet => [0.035, 0.035, 0.04],
        Planner::OcNet => [0.02, 0.045, 0.06],
    }
}

/// A linear-RGB colour as egui's sRGB colour.
pub fn egui_color([r, g, b]: [f32; 3]) -> egui::Color32 {
    let enc = |c: f32| (c.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8;
    egui::Color32::from_rgb(enc(r), enc(g), enc(b))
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

/// A finished plan: what was asked, what the planner gave, how good it is.
#[derive(Clone, Debug)]
pub struct PlanResult {
    pub planner: Planner,
    pub problem: Problem,
    pub outcome: PlanOutcome,
    /// Dense validation and remaining energy; `None` until computed (the networks'
    /// results get theirs when the user stops dragging: validation takes ≈ 17 ms).
    pub metrics: Option<Metrics>,
    /// Gripper points along the trajectory, world, m.
    pub path: Vec<Vector3<f64>>,
    /// [`State::problem_revision`] this was planned for; older = stale.
    pub problem_revision: u64,
    /// Name of the network used (networks only), e.g. `shipped:via-point-wall.safetensors`.
    pub network: Option<String>,
}

impl PlanResult {
    /// One line: duration, compute time, validation verdict.
    pub fn summary(&self) -> String {
        let o = &self.outcome;
        let verdict = match &self.metrics {
            Some(m) if m.validation.collision_free => {
                format!("collision-free, goal error {:.3} m", m.validation.goal_error)
            }
            Some(m) => format!("IN COLLISION (depth {:.3} m)", -m.validation.min_clearance),
            None => "validating...".into(),
        };
        format!(
            "{:.2} s motion in {}, {verdict}, stopped: {}",
            o.trajectory.duration(),
            format_seconds(o.compute_time_s),
            o.stop.key
        )
    }
}

/// A compute time for people: µs, ms or s.
pub fn format_seconds(s: f64) -> String {
    if s <= 0.0 {
        // Browsers coarsen their clock (`performance.now()`, 0.1 ms without cross-origin
        // isolation): a network plan there reads as 0.
        "< 0.1 ms".into()
    } else if s < 1e-3 {
        format!("{:.0} µs", s * 1e6)
    } else if s < 1.0 {
        format!("{:.1} ms", s * 1e3)
    } else {
        format!("{s:.2} s")
    }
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
    /// At most one result per planner.
    pub results: Vec<PlanResult>,
    /// Bumped whenever the planning problem (obstacles, goal) changes; results planned
    /// for an older revision are stale.
    pub problem_revision: u64,
    /// Re-run the networks on every change of goal or obstacles (they take microseconds).
    pub live_networks: bool,
    /// Networks loaded from files (via-point, control); otherwise the shipped ones.
    pub loaded: [Option<LoadedNetwork>; 2],
    /// Why a network planner has no result now (no network for this scenario, a shape
    /// mismatch, ...), per network planner (via-point, control).
    pub network_problem: [Option<String>; 2],
    pub timeline: Timeline,
    /// Paths typed in the Files section.
    pub files: super::panels::files::FilePaths,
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
            problem_revision: 0,
            live_networks: true,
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

    /// Limits and collisions of the goal (core's goal check against the current scene);
    /// the problem changed, so the networks re-run.
    pub fn check_goal(&mut self) {
        if let Some(qa) = self.goal.qa {
            let m = &self.model;
            let mut data = Data::new(m);
            let q = hanging_configuration(m, &qa);
            forward_kinematics(m, &mut data, &q);
            self.goal.reached = Some(gripper_position(m, &data));
            let mut checker = CollisionChecker::new(m, &self.scenario().scene());
            self.goal.problem = check_goal(m, &mut checker, &mut data, &qa).err().map(|e| e.to_string());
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
    pub fn problem(&self) -> Option<Problem> {
        let goal_qa = self.goal.qa.filter(|_| self.goal_valid())?;
        Some(Problem {
            scenario: self.scenario(),
            start_qa: self.start_qa,
            goal_qa,
            goal_gripper: self.goal.reached.unwrap_or(self.goal.target),
        })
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
        let kind = self.obstacles.kind_name();
        let choice = match &self.loaded[slot] {
            Some(l) => NetworkChoice::Loaded(&l.network, &l.name),
            None if crate::models::shipped(policy, kind).is_none() => {
                return Err(format!(
                    "no {} net shipped for the {kind} scenario yet: load one in Files",
                    policy.name()
                ));
            }
            None => NetworkChoice::Shipped,
        };
        planning::network_for(policy, &self.obstacles, choice).map_err(|e| format!("{e:#}"))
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
        let Some(problem) = self.problem() else { return };
        let choice = NetworkChoice::Loaded(&net, &name);
        match planning::run(&self.model, planner, &problem, 1, choice, &RunControl::default()) {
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
            Err(e) => self.network_problem[slot] = Some(format!("{e:#}")),
        }
    }

    /// Validate the results that have no metrics yet (call when no drag is going on).
    pub fn update_metrics(&mut self) {
        let m = self.model.clone();
        for r in self.results.iter_mut().filter(|r| r.metrics.is_none()) {
            r.metrics = Some(Metrics::of(&m, &r.problem, &r.outcome.trajectory));
        }
    }

    /// Load a network file for `policy`; it must fit the current scenario (input count)
    /// and the policy (outputs). The error names what does not fit.
    pub fn load_network(&mut self, policy: Policy, path: &std::path::Path) -> Result<String, String> {
        let net = Network::load(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let obstacles = self.scenario().obstacle_parameters().len();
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
        self.scenario = sc.name.clone();
        self.start_qa = sc.start_qa_or_default(&self.model);
        self.obstacles = sc.obstacles;
        if let Some(g) = sc.goal_qa {
            self.set_goal_joints(ActuatedVector::from(g));
        }
        self.obstacles_changed();
        self.status = format!("opened {}", path.display());
        Ok(())
    }

    /// Save the current scenario with the goal (as joints) to a TOML file.
    pub fn save_scenario(&mut self, path: &std::path::Path) -> Result<(), String> {
        let mut sc = self.scenario();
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
        let Some(problem) = self.problem() else {
            self.status = "no valid goal to plan to".into();
            return;
        };
        let request = PlanRequest {
            model: self.model.clone(),
            problem,
            planner,
            problem_revision: self.problem_revision,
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
            obstacles: self.obstacles.clone(),
            q: hanging_configuration(m, &self.start_qa),
            show_crane: self.results.is_empty(),
            cranes: self
                .results
                .iter()
                .map(|r| (r.outcome.trajectory.sample(t).0, crane_color(r.planner)))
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
