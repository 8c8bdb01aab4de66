//! `plan`: run any planner on a [`Problem`] with typed [`PlannerSettings`], the one
//! dispatch behind data generation, evaluation, the CLI, the workbench, the recorders and
//! the Python package.

use super::hybrid::{self, HybridSettings, HybridSource, HybridStage};
use super::{Planner, Problem};
use crate::collision::CollisionChecker;
use crate::dynamics::state_at_rest;
use crate::kinematics::hanging_configuration;
use crate::learning::dataset::DatasetSpec;
use crate::learning::features::Policy;
use crate::learning::network::{Network, NetworkError};
use crate::learning::policy::{ControlPolicy, Horizon, PolicyError, RolloutEnd, ViaPointPolicy};
use crate::learning::shipped::shipped;
use crate::model::{ActuatedVector, Model};
use crate::planners::ilqr::GoalTolerance;
use crate::planners::ilqr::mpc::{MpcSettings, plan_mpc_with};
use crate::planners::swing::{SwingError, SwingReplay, SwingResult};
use crate::planners::validation::{Validation, validate};
use crate::planners::vpsto::{self, VpstoSettings};
use crate::planners::{RunControl, StopKind, StopReason, Trajectory};
use crate::scene::Obstacles;
use std::path::{Path, PathBuf};

/// Settings of every planner (defaults: the thesis' Tables 4.2 and 4.3). Serialised into
/// data sets and trajectory files; missing fields take their defaults, unknown ones are
/// ignored (readers of a newer writer's file).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(default)]
pub struct PlannerSettings {
    /// VP-STO, also the seed of its randomness (`vpsto.seed`).
    pub vpsto: VpstoSettings,
    /// iLQR-MPC; its step cap also caps the control net's rollout.
    pub mpc: MpcSettings,
    /// Control net: how its rollout ends. `None`: at the MPC's goal tolerance, at most
    /// `mpc.step_cap` steps.
    pub control_horizon: Option<Horizon>,
    /// The hybrids (a network's guess refined by its expert).
    pub hybrid: HybridSettings,
}

impl PlannerSettings {
    /// The defaults with VP-STO seeded by `seed`.
    pub fn seeded(seed: u64) -> Self {
        let mut s = PlannerSettings::default();
        s.vpsto.seed = seed;
        s
    }

    /// The settings a data set's expert runs with: the spec's clearances, the data set's
    /// seed, and VP-STO's population evaluated sequentially (data generation runs the
    /// problems in parallel instead; the result is the same either way). Problem `k`
    /// runs with [`PlannerSettings::for_problem`].
    pub fn for_dataset(spec: &DatasetSpec) -> Self {
        let mut s = PlannerSettings::seeded(spec.seed);
        s.vpsto.clearance = spec.vpsto_clearance;
        s.vpsto.parallel = false;
        s.mpc.ilqr.constraints.truck_margin = spec.ilqr_truck_clearance;
        s
    }

    /// [`PlannerSettings::for_dataset`] for problem `k`: VP-STO seeded with the
    /// problem's own seed.
    pub fn for_problem(spec: &DatasetSpec, k: usize) -> Self {
        let mut s = PlannerSettings::for_dataset(spec);
        s.vpsto.seed = spec.expert_seed(k);
        s
    }

    /// The control net's horizon in effect.
    pub fn horizon(&self) -> Horizon {
        self.control_horizon
            .unwrap_or(Horizon::UntilGoal { tolerance: GoalTolerance::default(), cap: self.mpc.step_cap })
    }
}

/// Which network a network planner uses.
#[derive(Clone, Copy, Debug)]
pub enum NetworkChoice<'a> {
    /// The one shipped for the scenario's obstacle kind ([`crate::learning::shipped`]).
    Shipped,
    /// A network file (from `craneplan train`).
    File(&'a Path),
    /// One already loaded, with a name for reports.
    Loaded(&'a Network, &'a str),
}

/// What a network planner ran with, for reports and the trajectory file.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct NetworkSummary {
    /// `shipped:<file>`, a path, or the name given with [`NetworkChoice::Loaded`].
    pub model: String,
    pub policy: String,
    pub inputs: usize,
    pub outputs: usize,
    pub layers: usize,
    pub width: usize,
    pub epochs: usize,
    pub val_loss: f64,
    pub train_samples: usize,
}

impl NetworkSummary {
    pub fn of(net: &Network, model: &str) -> Self {
        let a = net.architecture();
        NetworkSummary {
            model: model.to_string(),
            policy: net.policy.clone(),
            inputs: a.inputs,
            outputs: a.outputs,
            layers: a.layers,
            width: a.width,
            epochs: net.training.epochs,
            val_loss: net.training.val_loss,
            train_samples: net.training.train_samples,
        }
    }
}

/// The planner-specific part of a result: its settings and the facts of the run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PlanDetails {
    Vpsto {
        settings: VpstoSettings,
        /// CMA-ES generations over all searches and refinements.
        iterations: usize,
        /// Duration T of the spline before sampling, s.
        duration: f64,
        /// Cost of the returned candidate (its duration T when penalty-free), s.
        cost: f64,
    },
    Ilqr {
        settings: MpcSettings,
        /// Goal reached within the tolerance before the step cap.
        success: bool,
        steps: usize,
        /// Final gripper distance from the goal's, m.
        gripper_error: f64,
        /// Final normalised grapple energy.
        energy: f64,
        /// iLQR iterations over all solves.
        iterations: usize,
    },
    ViaPointNet {
        network: NetworkSummary,
        /// Duration T of the time-scaled spline before sampling, s.
        duration: f64,
        /// The goal (and obstacles) lie in the region the network was trained on; `None`
        /// when its file does not record that region. A plan outside it is still returned.
        in_training_domain: Option<bool>,
    },
    ControlNet {
        network: NetworkSummary,
        horizon: Horizon,
        /// The rollout met the goal tolerance.
        reached: bool,
        in_training_domain: Option<bool>,
        /// Steps whose control the network asked beyond the limits (clamped), and the
        /// largest |u| / u_max it asked for.
        clamped_steps: usize,
        max_control_ratio: f64,
    },
    VpstoHybrid {
        settings: VpstoSettings,
        hybrid: HybridSettings,
        network: NetworkSummary,
        in_training_domain: Option<bool>,
        source: HybridSource,
        /// Which step produced the result (guess, shortened, repaired, fallback).
        stage: HybridStage,
        /// The returned plan passed the validation (dense, and swing-aware when asked);
        /// false only when the refinement and the fallback both failed (the better of the
        /// two is returned).
        validated: bool,
        /// CMA-ES generations of the refinement, shortening and repair (0: the net's guess
        /// was validated as it was).
        generations: usize,
        /// CMA-ES generations of the shortening search alone.
        shorten_generations: usize,
        /// Candidates the refinement validated (dense and swing-aware).
        validations: usize,
        /// CMA-ES generations of the cold fallback, when it ran.
        fallback_iterations: Option<usize>,
        /// Duration T of the returned spline, s.
        duration: f64,
        cost: f64,
    },
    OcHybrid {
        settings: MpcSettings,
        hybrid: HybridSettings,
        network: NetworkSummary,
        in_training_domain: Option<bool>,
        source: HybridSource,
        /// [`HybridStage::Guess`]: the rollout itself; `Repaired`: the warm-started MPC.
        stage: HybridStage,
        /// As [`PlanDetails::VpstoHybrid`]'s; the goal must also be reached.
        validated: bool,
        /// iLQR iterations of the warm-started MPC run (0 where the rollout passed).
        iterations: usize,
        /// iLQR iterations of the cold fallback, when it ran.
        fallback_iterations: Option<usize>,
        /// Steps of the rollout the first solve started from.
        guess_steps: usize,
        success: bool,
        steps: usize,
        gripper_error: f64,
        energy: f64,
    },
}

/// What a planner hands back.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanOutcome {
    pub planner: Planner,
    pub details: PlanDetails,
    pub trajectory: Trajectory,
    /// The via-points `[q1 q2 q3 q4 q7]` of via-point planners (VP-STO, via-point net).
    pub via_points: Option<Vec<ActuatedVector>>,
    /// The dense validation, where the planner computed it as part of its run (VP-STO
    /// validates to decide its restarts); [`PlanOutcome::validation`] computes it otherwise.
    pub validated: Option<Validation>,
    /// Wall-clock compute time, s.
    pub compute_time_s: f64,
    pub stop: StopReason,
}

impl PlanOutcome {
    /// The dense validation of the trajectory against `problem` (computed with `checker`,
    /// built for `problem`'s scene, unless the planner already did).
    pub fn validation(&self, model: &Model, problem: &Problem, checker: &mut CollisionChecker) -> Validation {
        self.validated.unwrap_or_else(|| validate(model, checker, &self.trajectory, &problem.goal_qa))
    }

    /// [`PlanOutcome::validation`], the energy left in the grapple and the swing-aware
    /// replay ([`crate::planners::swing`]): the actuated motion as planned, the grapple
    /// swinging under (4.9), validated densely with the settling after the motion.
    pub fn metrics(&self, model: &Model, problem: &Problem, checker: &mut CollisionChecker) -> Metrics {
        Metrics {
            validation: self.validation(model, problem, checker),
            final_energy: self.trajectory.final_energy(model),
            swing: SwingReplay::new(model).replay(model, checker, &self.trajectory, &problem.goal_qa),
        }
    }

    /// Did the network planner's problem lie in its training region (`None` for experts
    /// and networks that do not record one)?
    pub fn in_training_domain(&self) -> Option<bool> {
        match &self.details {
            PlanDetails::ViaPointNet { in_training_domain, .. }
            | PlanDetails::ControlNet { in_training_domain, .. }
            | PlanDetails::VpstoHybrid { in_training_domain, .. }
            | PlanDetails::OcHybrid { in_training_domain, .. } => *in_training_domain,
            _ => None,
        }
    }
}

/// How good a trajectory is: the dense validation with the grapple as planned, the
/// normalised energy left in the grapple at its last sample (0 = at rest, 1 = at rest 90°
/// off equilibrium), and the same trajectory with the grapple swinging as it would.
#[derive(Clone, Debug, PartialEq)]
pub struct Metrics {
    pub validation: Validation,
    pub final_energy: f64,
    pub swing: Result<SwingResult, SwingError>,
}

impl Metrics {
    /// Collision-free with the grapple as planned and (when the replay ran) swinging.
    pub fn collision_free(&self) -> bool {
        self.validation.collision_free && self.swing.as_ref().is_ok_and(|s| s.report.collision_free)
    }
}

/// Why a planner could not run.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error(
        "no shipped {policy} net for the {kind} scenario: give a network file (train one with `craneplan train`)"
    )]
    NoShippedNetwork { policy: &'static str, kind: &'static str },
    #[error("shipped network {name}: {source}")]
    ShippedNetwork { name: &'static str, source: NetworkError },
    #[error("loading network {path}: {source}")]
    NetworkFile { path: PathBuf, source: NetworkError },
    #[error("{planner}: {source}")]
    Policy { planner: &'static str, source: PolicyError },
}

/// The network for `policy` in a scene with these obstacles, and a name for it.
pub fn network_for(
    policy: Policy,
    obstacles: &Obstacles,
    choice: NetworkChoice,
) -> Result<(Network, String), PlanError> {
    match choice {
        NetworkChoice::Loaded(net, name) => Ok((net.clone(), name.to_string())),
        NetworkChoice::File(path) => {
            let net = Network::load(path)
                .map_err(|source| PlanError::NetworkFile { path: path.to_path_buf(), source })?;
            Ok((net, path.display().to_string()))
        }
        NetworkChoice::Shipped => {
            let kind = obstacles.kind_name();
            let (name, bytes) =
                shipped(policy, kind).ok_or(PlanError::NoShippedNetwork { policy: policy.name(), kind })?;
            Ok((parsed_shipped(name, bytes)?, format!("shipped:{name}")))
        }
    }
}

/// The shipped network `name` parsed from its embedded `bytes`, once per process: parsing
/// and checking a file (≈ 0.2 ms) would otherwise be part of every plan's compute time,
/// which a net that stays loaded does not pay. A copy of the parsed network.
fn parsed_shipped(name: &'static str, bytes: &'static [u8]) -> Result<Network, PlanError> {
    use std::sync::{Mutex, OnceLock};
    static PARSED: OnceLock<Mutex<Vec<(&'static str, Network)>>> = OnceLock::new();
    let parsed = PARSED.get_or_init(Mutex::default);
    let mut parsed = parsed.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, net)) = parsed.iter().find(|(n, _)| *n == name) {
        return Ok(net.clone());
    }
    let net = Network::from_bytes(bytes).map_err(|source| PlanError::ShippedNetwork { name, source })?;
    parsed.push((name, net.clone()));
    Ok(net)
}

/// Run `planner` on `problem`. `control` lets a caller cancel the experts and watch their
/// progress (the networks finish in microseconds to milliseconds); `network` is used only
/// by the network planners.
pub fn plan(
    model: &Model,
    planner: Planner,
    problem: &Problem,
    settings: &PlannerSettings,
    network: NetworkChoice,
    control: &RunControl,
) -> Result<PlanOutcome, PlanError> {
    let (start_qa, goal_qa) = (&problem.start_qa, &problem.goal_qa);
    Ok(match planner {
        Planner::Vpsto => {
            let checker = CollisionChecker::new(model, &problem.scenario.scene());
            let s = &settings.vpsto;
            let r = vpsto::plan_with(model, &checker, start_qa, goal_qa, s, control);
            PlanOutcome {
                planner,
                details: PlanDetails::Vpsto {
                    settings: s.clone(),
                    iterations: r.iterations,
                    duration: r.duration,
                    cost: r.cost,
                },
                trajectory: r.trajectory,
                via_points: Some(r.via_points),
                validated: Some(r.validation),
                compute_time_s: r.compute_time_s,
                stop: r.stop,
            }
        }
        Planner::Ilqr => {
            let x0 = state_at_rest(&hanging_configuration(model, start_qa));
            let s = &settings.mpc;
            let r = plan_mpc_with(model, &problem.scenario.scene(), &x0, goal_qa, s, control);
            PlanOutcome {
                planner,
                details: PlanDetails::Ilqr {
                    settings: *s,
                    success: r.success,
                    steps: r.steps,
                    gripper_error: r.gripper_error,
                    energy: r.energy,
                    iterations: r.iterations,
                },
                trajectory: r.trajectory,
                via_points: None,
                validated: None,
                compute_time_s: r.compute_time_s,
                stop: r.stop,
            }
        }
        Planner::VpstoNet => {
            let policy_error = |source| PlanError::Policy { planner: planner.label(), source };
            let obstacles = problem.scenario.obstacle_parameters();
            let (mut policy, network, in_training_domain) = via_point_net(model, planner, problem, network)?;
            let r = policy.plan(start_qa, goal_qa, &obstacles, settings.vpsto.dt).map_err(policy_error)?;
            PlanOutcome {
                planner,
                details: PlanDetails::ViaPointNet { network, duration: r.duration, in_training_domain },
                trajectory: r.trajectory,
                via_points: Some(r.via_points),
                validated: None,
                compute_time_s: r.plan_time_s,
                stop: StopReason::new(StopKind::Network, format!("one call; T = {:.3} s", r.duration)),
            }
        }
        Planner::OcNet => {
            let policy_error = |source| PlanError::Policy { planner: planner.label(), source };
            let obstacles = problem.scenario.obstacle_parameters();
            let (mut policy, network, in_training_domain) = control_net(planner, problem, network)?;
            let x0 = state_at_rest(&hanging_configuration(model, start_qa));
            let horizon = settings.horizon();
            let r = policy.rollout(model, &x0, goal_qa, &obstacles, horizon).map_err(policy_error)?;
            let steps = r.trajectory.u.as_ref().map_or(0, Vec::len);
            let kind = match r.end {
                RolloutEnd::Reached => StopKind::GoalReached,
                RolloutEnd::StepCount => StopKind::StepCount,
                RolloutEnd::StepCap => StopKind::StepCap,
                RolloutEnd::NonFinite { .. } => StopKind::NonFiniteControl,
                RolloutEnd::LeftLimits { .. } => StopKind::LeftLimits,
            };
            let stop = StopReason::new(kind, r.end.describe(steps));
            PlanOutcome {
                planner,
                details: PlanDetails::ControlNet {
                    network,
                    horizon,
                    reached: r.reached,
                    in_training_domain,
                    clamped_steps: r.clamped_steps,
                    max_control_ratio: r.max_control_ratio,
                },
                trajectory: r.trajectory,
                via_points: None,
                validated: None,
                compute_time_s: r.compute_time_s,
                stop,
            }
        }
        Planner::VpstoHybrid => hybrid::vpsto_hybrid(model, problem, settings, network, control)?,
        Planner::OcHybrid => hybrid::oc_hybrid(model, problem, settings, network, control)?,
    })
}

/// The via-point policy of `network` for `problem`, its summary for reports and whether
/// the problem lies in its training region.
pub(super) fn via_point_net(
    model: &Model,
    planner: Planner,
    problem: &Problem,
    network: NetworkChoice,
) -> Result<(ViaPointPolicy, NetworkSummary, Option<bool>), PlanError> {
    let (net, source) = network_for(Policy::ViaPoint, &problem.scenario.obstacles, network)?;
    let (summary, inside) = (NetworkSummary::of(&net, &source), in_domain(&net, problem));
    let obstacles = problem.scenario.obstacle_parameters().len();
    let policy = ViaPointPolicy::new(model, net, obstacles)
        .map_err(|source| PlanError::Policy { planner: planner.label(), source })?;
    Ok((policy, summary, inside))
}

/// [`via_point_net`] for the control policy.
pub(super) fn control_net(
    planner: Planner,
    problem: &Problem,
    network: NetworkChoice,
) -> Result<(ControlPolicy, NetworkSummary, Option<bool>), PlanError> {
    let (net, source) = network_for(Policy::Control, &problem.scenario.obstacles, network)?;
    let (summary, inside) = (NetworkSummary::of(&net, &source), in_domain(&net, problem));
    let obstacles = problem.scenario.obstacle_parameters().len();
    let policy = ControlPolicy::new(net, obstacles)
        .map_err(|source| PlanError::Policy { planner: planner.label(), source })?;
    Ok((policy, summary, inside))
}

/// Is `problem` inside the region `net` was trained on (`None`: not recorded)?
fn in_domain(net: &Network, problem: &Problem) -> Option<bool> {
    net.domain.as_ref().map(|d| d.contains(&problem.goal_gripper, &problem.scenario))
}
