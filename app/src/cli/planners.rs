//! Running the planners for `plan` and `render`: the experts (settings in, a trajectory and
//! its stop reason out) and the networks (a trained file, or the shipped one for the
//! scenario).

use super::Globals;
use super::plan::{PlanOutcome, PlannerKind, Problem};
use anyhow::{Context, Result};
use craneplan::collision::CollisionChecker;
use craneplan::dynamics::state_at_rest;
use craneplan::kinematics::hanging_configuration;
use craneplan::learning::features::Policy;
use craneplan::learning::network::Network;
use craneplan::learning::policy::{ControlPolicy, Horizon, ViaPointPolicy};
use craneplan::planners::StopReason;
use craneplan::planners::ilqr::GoalTolerance;
use craneplan::planners::ilqr::mpc::{MpcSettings, plan_mpc_from};
use craneplan::planners::vpsto::{self, VpstoSettings};
use craneplan::scene::Obstacles;
use serde_json::json;
use std::path::Path;

pub fn run(
    g: &Globals,
    kind: PlannerKind,
    p: &Problem,
    seed: u64,
    model: Option<&Path>,
) -> Result<PlanOutcome> {
    let m = &g.model;
    let scene = p.scenario.scene();
    Ok(match kind {
        PlannerKind::Vpsto => {
            let s = VpstoSettings { seed, ..VpstoSettings::default() };
            let checker = CollisionChecker::new(m, &scene);
            let r = vpsto::plan(m, &checker, &p.start_qa, &p.goal_qa, &s);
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
            let s = MpcSettings::default();
            let x0 = state_at_rest(&hanging_configuration(m, &p.start_qa));
            let r = plan_mpc_from(m, &scene, &x0, &p.goal_qa, &s);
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
            let obstacles = p.scenario.obstacle_parameters();
            let (net, source) = network(Policy::ViaPoint, &p.scenario.obstacles, model)?;
            let info = net_json(&net, &source);
            let mut policy = ViaPointPolicy::new(m, net, obstacles.len()).context("via-point net")?;
            let r = policy.plan(&p.start_qa, &p.goal_qa, &obstacles, 0.02).context("via-point net")?;
            PlanOutcome {
                settings: info,
                trajectory: r.trajectory,
                compute_time_s: r.plan_time_s,
                stop: StopReason { key: "network", detail: format!("one call; T = {:.3} s", r.duration) },
            }
        }
        PlannerKind::OcNet => {
            let obstacles = p.scenario.obstacle_parameters();
            let (net, source) = network(Policy::Control, &p.scenario.obstacles, model)?;
            let info = net_json(&net, &source);
            let mut policy = ControlPolicy::new(net, obstacles.len()).context("control net")?;
            let x0 = state_at_rest(&hanging_configuration(m, &p.start_qa));
            let cap = MpcSettings::default().step_cap;
            let horizon = Horizon::UntilGoal { tolerance: GoalTolerance::default(), cap };
            let r = policy.rollout(m, &x0, &p.goal_qa, &obstacles, horizon).context("control net")?;
            let steps = r.trajectory.u.as_ref().map_or(0, Vec::len);
            PlanOutcome {
                settings: info,
                trajectory: r.trajectory,
                compute_time_s: r.compute_time_s,
                stop: if r.reached {
                    StopReason {
                        key: "goal_reached",
                        detail: format!("within tolerance after {steps} steps"),
                    }
                } else {
                    StopReason { key: "step_cap", detail: format!("{steps} steps without reaching the goal") }
                },
            }
        }
    })
}

/// The network for `policy` in this scenario: `model` if given, else the shipped one.
fn network(policy: Policy, obstacles: &Obstacles, model: Option<&Path>) -> Result<(Network, String)> {
    if let Some(path) = model {
        let net = Network::load(path).with_context(|| format!("loading network {}", path.display()))?;
        return Ok((net, path.display().to_string()));
    }
    let kind = match obstacles {
        Obstacles::None => "none",
        Obstacles::Wall { .. } => "wall",
        Obstacles::Trees { .. } => "trees",
    };
    let (name, bytes) = super::models::shipped(policy, kind).with_context(|| {
        format!(
            "no shipped {} net for the {kind} scenario yet: pass --model FILE (train one with `craneplan train`)",
            policy.name()
        )
    })?;
    let net = Network::from_bytes(bytes).with_context(|| format!("shipped network {name}"))?;
    Ok((net, format!("shipped:{name}")))
}

fn net_json(net: &Network, source: &str) -> serde_json::Value {
    let a = net.architecture();
    json!({
        "model": source, "policy": net.policy, "inputs": a.inputs, "outputs": a.outputs,
        "layers": a.layers, "width": a.width, "epochs": net.training.epochs,
        "val_loss": net.training.val_loss, "train_samples": net.training.train_samples,
    })
}
