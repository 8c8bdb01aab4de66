//! Running the expert planners for `plan` (and later the workbench): settings in, a
//! trajectory and its stop reason out.

use super::Globals;
use super::plan::{PlanOutcome, PlannerKind, Problem};
use anyhow::Result;
use craneplan::collision::CollisionChecker;
use craneplan::dynamics::state_at_rest;
use craneplan::kinematics::hanging_configuration;
use craneplan::planners::ilqr::mpc::{MpcSettings, plan_mpc_from};
use craneplan::planners::vpsto::{self, VpstoSettings};
use serde_json::json;

pub fn run(g: &Globals, kind: PlannerKind, p: &Problem, seed: u64) -> Result<PlanOutcome> {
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
    })
}
