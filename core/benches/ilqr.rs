//! AL-iLQR MPC on sampled goals (GoalSampler, seed 7): success rate, wall time per full
//! trajectory, final gripper error, limit ratios from the dense validation, per scenario.
//! Run: `cargo bench -p craneplan --bench ilqr` (env `ILQR_GOALS`, default 20; `ILQR_RESOLVE` iterations per re-solve,
//! default 1; `ILQR_EVERY` re-solve period in steps, default 1; `ILQR_ALWAYS_RESOLVE` set:
//! re-solve at every step even once the plan reaches the goal;
//! `ILQR_SCENES` = comma list of `none`, `wall`, `wall-behind` (wall scene, only goals
//! in the wall's shadow: behind it and below its top); default `none,wall`).

use craneplan::collision::CollisionChecker;
use craneplan::model::Model;
use craneplan::planners::goals::GoalSampler;
use craneplan::planners::ilqr::{MpcSettings, plan_mpc};
use craneplan::planners::validation::validate;
use craneplan::scene::{Obstacles, Scene};

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

fn main() {
    let goals: usize = std::env::var("ILQR_GOALS").ok().and_then(|s| s.parse().ok()).unwrap_or(20);
    let scenes = std::env::var("ILQR_SCENES").unwrap_or_else(|_| "none,wall".into());
    let model = Model::default_crane();
    let mut settings = MpcSettings::default();
    if let Some(n) = std::env::var("ILQR_RESOLVE").ok().and_then(|s| s.parse().ok()) {
        settings.resolve_iterations = n;
    }
    if let Some(n) = std::env::var("ILQR_EVERY").ok().and_then(|s| s.parse().ok()) {
        settings.resolve_every = n;
    }
    println!(
        "settings: resolve_iterations {} resolve_every {}",
        settings.resolve_iterations, settings.resolve_every
    );
    if std::env::var("ILQR_ALWAYS_RESOLVE").is_ok() {
        settings.stop_resolving_at_goal = false;
    }
    if std::env::var("ILQR_DUAL").is_ok() {
        settings.resolve_dual_update = true;
    }
    for name in scenes.split(',') {
        let obstacles = match name {
            "wall" | "wall-behind" => Obstacles::Wall { height: 1.5 },
            _ => Obstacles::None,
        };
        let scene = Scene::new(&obstacles);
        let mut sampler = GoalSampler::new(&model, &scene, 7);
        let mut checker = CollisionChecker::new(&model, &scene);
        let (mut ok, mut free, mut within) = (0, 0, 0);
        let (mut times, mut errors, mut steps) = (Vec::new(), Vec::new(), Vec::new());
        let (mut worst_v, mut worst_a, mut worst_p, mut worst_clear) =
            (0.0f64, 0.0f64, 0.0f64, f64::INFINITY);
        for i in 0..goals {
            let goal = loop {
                let g = sampler.sample().expect("goal");
                if name != "wall-behind" {
                    break g;
                }
                // Only goals in the wall's shadow: gripper behind it (y > 3.5 m, x within
                // the wall's length) and below its top.
                let mut data = craneplan::model::Data::new(&model);
                craneplan::kinematics::forward_kinematics(
                    &model,
                    &mut data,
                    &craneplan::kinematics::hanging_configuration(&model, &g),
                );
                let p = craneplan::kinematics::gripper_position(&model, &data);
                if p.y > 3.5 && p.x > 0.0 && p.x < 5.5 && p.z < 1.5 {
                    break g;
                }
            };
            let r = plan_mpc(&model, &scene, &goal, &settings);
            let v = validate(&model, &mut checker, &r.trajectory, &goal);
            let limits_ok = v.max_velocity_ratio <= 1.0
                && v.max_acceleration_ratio <= 1.0 + 1e-12
                && v.max_position_violation == 0.0;
            println!(
                "{name} {i:2}: {} lift {} steps {:3} iters {:4} init {}({}) {:.3} s gripper {:.4} m energy {:.1e} v {:.3} a {:.3} p {:.1e} clear {:.3} free {}",
                if r.success { "ok  " } else { "FAIL" },
                r.used_lift_guess,
                r.steps,
                r.iterations,
                r.initial_solve.stop.kind.key(),
                r.initial_solve.iterations,
                r.compute_time_s,
                r.gripper_error,
                r.energy,
                v.max_velocity_ratio,
                v.max_acceleration_ratio,
                v.max_position_violation,
                v.min_clearance,
                v.collision_free
            );
            if !r.success {
                println!(
                    "   goal {:.3?} final q {:.3?}",
                    goal.as_slice(),
                    r.trajectory.q.last().unwrap().as_slice()
                );
            }
            ok += r.success as usize;
            free += v.collision_free as usize;
            within += limits_ok as usize;
            times.push(r.compute_time_s);
            errors.push(r.gripper_error);
            steps.push(r.steps as f64);
            worst_v = worst_v.max(v.max_velocity_ratio);
            worst_a = worst_a.max(v.max_acceleration_ratio);
            worst_p = worst_p.max(v.max_position_violation);
            worst_clear = worst_clear.min(v.min_clearance);
        }
        println!(
            "SUMMARY {name}: success {ok}/{goals}, collision-free {free}/{goals}, limits respected {within}/{goals}, \
             median time {:.3} s, median gripper error {:.4} m, median steps {}, worst v ratio {:.3}, a ratio {:.3}, \
             position violation {:.1e}, min clearance {:.3} m",
            median(&mut times),
            median(&mut errors),
            median(&mut steps),
            worst_v,
            worst_a,
            worst_p,
            worst_clear
        );
    }
}
