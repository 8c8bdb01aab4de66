//! One entry point for running any planner on one problem — the two experts (thesis
//! settings, Tables 4.2 / 4.3) and the two networks (a given or the shipped one) — used by
//! `craneplan plan`, `render`, the workbench's background jobs and the recorders, so that
//! every front end runs exactly the same thing.

use anyhow::{Context, Result};
use craneplan::Model;
use craneplan::collision::CollisionChecker;
use craneplan::dynamics::state_at_rest;
use craneplan::kinematics::hanging_configuration;
use craneplan::learning::features::Policy;
use craneplan::learning::network::Network;
use craneplan::learning::policy::{ControlPolicy, Horizon, ViaPointPolicy};
use craneplan::model::ActuatedVector;
use craneplan::planners::ilqr::GoalTolerance;
use craneplan::planners::ilqr::mpc::{MpcSettings, plan_mpc_with};
use craneplan::planners::vpsto::{self, VpstoSettings};
use craneplan::planners::{RunControl, StopReason, Trajectory};
use craneplan::scene::{Obstacles, Scenario};
use nalgebra::Vector3;
use serde_json::{Value, json};
use std::path::Path;

/// Every planner craneplan has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum PlannerKind {
    /// Stochastic via-point optimisation with CMA-ES.
    Vpsto,
    /// Augmented-Lagrangian iLQR run as MPC.
    Ilqr,
    /// The via-point network (imitates VP-STO): one call, spline, time scaling.
    VpstoNet,
    /// The control network (imitates iLQR-MPC): one call per step with the dynamics.
    OcNet,
}

impl PlannerKind {
    pub const ALL: [PlannerKind; 4] =
        [PlannerKind::Vpsto, PlannerKind::Ilqr, PlannerKind::VpstoNet, PlannerKind::OcNet];
    pub const EXPERTS: [PlannerKind; 2] = [PlannerKind::Vpsto, PlannerKind::Ilqr];

    /// Machine name (CLI value, JSON `planner` key).
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Vpsto => "vpsto",
            PlannerKind::Ilqr => "ilqr",
            PlannerKind::VpstoNet => "vpsto-net",
            PlannerKind::OcNet => "oc-net",
        }
    }

    /// Human name.
    pub fn label(self) -> &'static str {
        match self {
            PlannerKind::Vpsto => "VP-STO",
            PlannerKind::Ilqr => "iLQR-MPC",
            PlannerKind::VpstoNet => "via-point net",
            PlannerKind::OcNet => "control net",
        }
    }

    /// The network policy this planner runs, if it is a network.
    pub fn policy(self) -> Option<Policy> {
        match self {
            PlannerKind::Vpsto | PlannerKind::Ilqr => None,
            PlannerKind::VpstoNet => Some(Policy::ViaPoint),
            PlannerKind::OcNet => Some(Policy::Control),
        }
    }
}

/// A fully specified, validated planning problem.
#[derive(Clone, Debug)]
pub struct Problem {
    pub scenario: Scenario,
    /// Start and goal, actuated joints [q1 q2 q3 q4 q7] (grapple hanging at rest).
    pub start_qa: ActuatedVector,
    pub goal_qa: ActuatedVector,
    /// Gripper point of the goal, world, m.
    pub goal_gripper: Vector3<f64>,
}

/// What a planner hands back.
#[derive(Clone, Debug)]
pub struct PlanOutcome {
    /// Settings and run facts for the trajectory JSON's `settings`.
    pub settings: Value,
    pub trajectory: Trajectory,
    pub compute_time_s: f64,
    pub stop: StopReason,
}

/// Which network a network planner uses.
#[derive(Clone, Copy, Debug)]
pub enum NetworkChoice<'a> {
    /// The one shipped for the scenario's obstacle kind (assets/models/).
    Shipped,
    /// A trained file.
    File(&'a Path),
    /// One already loaded (the workbench keeps its networks), with a name for reports.
    Loaded(&'a Network, &'a str),
}

/// Departures from the planners' defaults that the evaluation needs (thesis §4.2): the
/// control net stopped after the expert's step count, step caps of the robustness study.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunOptions {
    /// Control net: how the rollout ends (default: at the MPC's goal tolerance, at most
    /// the MPC's step cap).
    pub control_horizon: Option<Horizon>,
    /// iLQR-MPC: most control steps (default [`MpcSettings::default`]'s 150).
    pub mpc_step_cap: Option<usize>,
}

/// Run `kind` on problem `p`. `seed` drives the experts' randomness; `control` lets a caller cancel the experts and
/// watch their progress (the networks finish in microseconds).
pub fn run(
    m: &Model,
    kind: PlannerKind,
    p: &Problem,
    seed: u64,
    network: NetworkChoice,
    control: &RunControl,
) -> Result<PlanOutcome> {
    run_with(m, kind, p, seed, network, control, &RunOptions::default())
}

/// [`run`] with [`RunOptions`].
pub fn run_with(
    m: &Model,
    kind: PlannerKind,
    p: &Problem,
    seed: u64,
    network: NetworkChoice,
    control: &RunControl,
    options: &RunOptions,
) -> Result<PlanOutcome> {
    let (scenario, start_qa, goal_qa) = (&p.scenario, &p.start_qa, &p.goal_qa);
    let scene = scenario.scene();
    let x0 = state_at_rest(&hanging_configuration(m, start_qa));
    Ok(match kind {
        PlannerKind::Vpsto => {
            let s = VpstoSettings { seed, ..VpstoSettings::default() };
            let checker = CollisionChecker::new(m, &scene);
            let r = vpsto::plan_with(m, &checker, start_qa, goal_qa, &s, control);
            PlanOutcome {
                settings: json!({
                    "dof": s.dof, "n_via_points": s.n_knots, "population": s.population,
                    "eval_points": s.eval_points, "max_iterations": s.max_iterations,
                    "sigma0": s.sigma0, "seed": s.seed, "iterations": r.iterations, "cost": r.cost,
                }),
                trajectory: r.trajectory,
                compute_time_s: r.compute_time_s,
                stop: r.stop,
            }
        }
        PlannerKind::Ilqr => {
            let mut s = MpcSettings::default();
            if let Some(cap) = options.mpc_step_cap {
                s.step_cap = cap;
            }
            let r = plan_mpc_with(m, &scene, &x0, goal_qa, &s, control);
            PlanOutcome {
                settings: json!({
                    "horizon": s.ilqr.horizon, "dt": m.sampling_time, "step_cap": s.step_cap,
                    "resolve_iterations": s.resolve_iterations, "max_iterations": s.ilqr.max_iterations,
                    "weights": "thesis Table 4.3", "success": r.success, "steps": r.steps,
                    "gripper_error": r.gripper_error, "energy": r.energy, "iterations": r.iterations,
                }),
                trajectory: r.trajectory,
                compute_time_s: r.compute_time_s,
                stop: r.stop,
            }
        }
        PlannerKind::VpstoNet => {
            let obstacles = scenario.obstacle_parameters();
            let (net, source) = network_for(Policy::ViaPoint, &scenario.obstacles, network)?;
            let settings = net_json(&net, &source);
            let mut policy = ViaPointPolicy::new(m, net, obstacles.len()).context("via-point net")?;
            let r = policy.plan(start_qa, goal_qa, &obstacles, 0.02).context("via-point net")?;
            PlanOutcome {
                settings,
                trajectory: r.trajectory,
                compute_time_s: r.plan_time_s,
                stop: StopReason { key: "network", detail: format!("one call; T = {:.3} s", r.duration) },
            }
        }
        PlannerKind::OcNet => {
            let obstacles = scenario.obstacle_parameters();
            let (net, source) = network_for(Policy::Control, &scenario.obstacles, network)?;
            let settings = net_json(&net, &source);
            let mut policy = ControlPolicy::new(net, obstacles.len()).context("control net")?;
            let cap = MpcSettings::default().step_cap;
            let horizon = options
                .control_horizon
                .unwrap_or(Horizon::UntilGoal { tolerance: GoalTolerance::default(), cap });
            let r = policy.rollout(m, &x0, goal_qa, &obstacles, horizon).context("control net")?;
            let steps = r.trajectory.u.as_ref().map_or(0, Vec::len);
            let stop = if matches!(horizon, Horizon::Steps(_)) {
                StopReason { key: "step_count", detail: format!("stopped after the given {steps} steps") }
            } else if r.reached {
                StopReason { key: "goal_reached", detail: format!("within tolerance after {steps} steps") }
            } else {
                StopReason { key: "step_cap", detail: format!("{steps} steps without reaching the goal") }
            };
            PlanOutcome { settings, trajectory: r.trajectory, compute_time_s: r.compute_time_s, stop }
        }
    })
}

/// The network for `policy` in a scene with these obstacles, and a name for it.
pub fn network_for(
    policy: Policy,
    obstacles: &Obstacles,
    choice: NetworkChoice,
) -> Result<(Network, String)> {
    match choice {
        NetworkChoice::Loaded(net, name) => Ok((net.clone(), name.to_string())),
        NetworkChoice::File(path) => {
            let net = Network::load(path).with_context(|| format!("loading network {}", path.display()))?;
            Ok((net, path.display().to_string()))
        }
        NetworkChoice::Shipped => {
            let kind = obstacles.kind_name();
            let (name, bytes) = crate::models::shipped(policy, kind).with_context(|| {
                format!(
                    "no shipped {} net for the {kind} scenario yet: pass --model FILE (train one with `craneplan train`)",
                    policy.name()
                )
            })?;
            let net = Network::from_bytes(bytes).with_context(|| format!("shipped network {name}"))?;
            Ok((net, format!("shipped:{name}")))
        }
    }
}

fn net_json(net: &Network, source: &str) -> Value {
    let a = net.architecture();
    json!({
        "model": source, "policy": net.policy, "inputs": a.inputs, "outputs": a.outputs,
        "layers": a.layers, "width": a.width, "epochs": net.training.epochs,
        "val_loss": net.training.val_loss, "train_samples": net.training.train_samples,
    })
}
