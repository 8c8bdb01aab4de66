//! AL-iLQR MPC on sampled goals (GoalSampler, seed 7): success rate, wall time per full
//! trajectory, final gripper error, limit ratios from the dense validation, per scenario.
//! Run: `cargo bench -p craneplan --bench ilqr` (env `ILQR_GOALS`, default 20; `ILQR_RESOLVE` iterations per re-solve,
//! default 1; `ILQR_EVERY` re-solve period in steps, default 1; `ILQR_ALWAYS_RESOLVE` set:
//! re-solve at every step even once the plan reaches the goal;
//! `ILQR_SETTINGS` = MpcSettings as JSON (missing fields default);
//! `ILQR_SCENES` = comma list of `none`, `wall`, `wall-behind` (wall scene, only goals
//! in the wall's shadow: behind it and below its top); default `none,wall`).
//!
//! Besides the per-trajectory figures, per scenario: the latency of one MPC step (median,
//! 95th percentile and max over all steps of all goals, and the same over the steps that
//! re-solved), of the first solve, the mean time of one iLQR iteration, and the share of
//! the solver's time in linearisation / backward pass / line search (forward) / shifts,
//! with the linearisation's CPU time split into dynamics Jacobians and constraint rows.
//! `fp` is a hash of the applied trajectory's bits (exact speed changes keep it).

use craneplan::collision::CollisionChecker;
use craneplan::model::Model;
use craneplan::planners::goals::GoalSampler;
use craneplan::planners::ilqr::{IlqrProfile, MpcSettings, plan_mpc};
use craneplan::planners::validation::validate;
use craneplan::scene::{Obstacles, Scene};

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

/// FNV-1a over the bits of the applied trajectory (positions, velocities, controls).
fn fingerprint(t: &craneplan::planners::Trajectory) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    let mut eat = |x: f64| {
        h ^= x.to_bits();
        h = h.wrapping_mul(0x100000001b3);
    };
    for (q, qd) in t.q.iter().zip(&t.qd) {
        q.iter().chain(qd.iter()).for_each(|&x| eat(x));
    }
    for u in t.u.iter().flatten() {
        u.iter().for_each(|&x| eat(x));
    }
    h
}

/// The `p`-quantile (nearest rank) of `v`, sorted in place.
fn quantile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() { f64::NAN } else { v[((v.len() - 1) as f64 * p).round() as usize] }
}

/// CPU time of all threads of this process so far, s (Linux `schedstat`; NaN elsewhere):
/// a figure that other jobs on the machine disturb much less than the wall time.
fn process_cpu_s() -> f64 {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else { return f64::NAN };
    dir.flatten()
        .filter_map(|t| std::fs::read_to_string(t.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next().and_then(|v| v.parse::<f64>().ok()))
        .sum::<f64>()
        * 1e-9
}

fn add(total: &mut IlqrProfile, p: &IlqrProfile) {
    total.iterations += p.iterations;
    total.linearizations += p.linearizations;
    total.stages_linearized += p.stages_linearized;
    total.linearize_s += p.linearize_s;
    total.dynamics_cpu_s += p.dynamics_cpu_s;
    total.constraints_cpu_s += p.constraints_cpu_s;
    total.backward_s += p.backward_s;
    total.forward_s += p.forward_s;
    total.forward_rollouts += p.forward_rollouts;
    total.forward_stages += p.forward_stages;
    total.shift_s += p.shift_s;
}

fn main() {
    let goals: usize = std::env::var("ILQR_GOALS").ok().and_then(|s| s.parse().ok()).unwrap_or(20);
    let scenes = std::env::var("ILQR_SCENES").unwrap_or_else(|_| "none,wall".into());
    let model = Model::default_crane();
    // `ILQR_SETTINGS`: MPC settings as JSON (missing fields: defaults), e.g.
    // `{"ilqr":{"regularization_min":1e-4}}`, for trying settings without a rebuild.
    let mut settings: MpcSettings = std::env::var("ILQR_SETTINGS")
        .map(|j| serde_json::from_str(&j).expect("ILQR_SETTINGS: MpcSettings as JSON"))
        .unwrap_or_default();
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
        let (mut step_lat, mut resolve_lat, mut init_lat, mut per_iter) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut total = IlqrProfile::default();
        let mut cpu = Vec::new();
        let mut solver_s = 0.0;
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
            let cpu0 = process_cpu_s();
            let r = plan_mpc(&model, &scene, &goal, &settings);
            cpu.push(process_cpu_s() - cpu0);
            let p = &r.profile;
            add(&mut total, p);
            solver_s += r.compute_time_s;
            step_lat.extend_from_slice(&r.step_latency_s);
            init_lat.push(r.initial_solve_s);
            per_iter.push(p.per_iteration_s());
            // Steps that re-solved: the iterations beyond the first solve's.
            let resolves = r.iterations - r.initial_solve.iterations;
            let mut lat = r.step_latency_s.clone();
            lat.sort_by(|a, b| b.total_cmp(a));
            resolve_lat.extend_from_slice(&lat[..resolves.min(lat.len())]);
            let v = validate(&model, &mut checker, &r.trajectory, &goal);
            let limits_ok = v.max_velocity_ratio <= 1.0
                && v.max_acceleration_ratio <= 1.0 + 1e-12
                && v.max_position_violation == 0.0;
            println!(
                "{name} {i:2}: {} lift {} steps {:3} iters {:4} init {}({}) {:.3} s gripper {:.4} m energy {:.1e} v {:.3} a {:.3} p {:.1e} clear {:.3} free {} fp {:016x}",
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
                v.collision_free,
                fingerprint(&r.trajectory)
            );
            if !r.success {
                println!(
                    "   goal {:.3?} final q {:.3?}",
                    goal.as_slice(),
                    r.trajectory.q.last().unwrap().as_slice()
                );
            }
            println!(
                "   first solve {:.1} ms, {:.2} ms/iteration, step latency median {:.3} max {:.3} ms",
                1e3 * r.initial_solve_s,
                1e3 * p.per_iteration_s(),
                1e3 * quantile(&mut r.step_latency_s.clone(), 0.5),
                1e3 * r.step_latency_s.iter().fold(0.0f64, |m, &v| m.max(v))
            );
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
        let t = &total;
        let pct = |x: f64| 100.0 * x / solver_s;
        let lin_cpu = t.dynamics_cpu_s + t.constraints_cpu_s;
        println!(
            "CPU {name}: median {:.1} ms, max {:.1} ms per trajectory (all threads)",
            1e3 * quantile(&mut cpu, 0.5),
            1e3 * quantile(&mut cpu, 1.0)
        );
        println!(
            "LATENCY {name}: MPC step median {:.3} ms, p95 {:.3} ms, max {:.3} ms ({} steps); \
             re-solving steps (per goal the longest, as many as its re-solve iterations) median {:.3} ms, max {:.3} ms; first solve median {:.1} ms, max {:.1} ms; \
             iLQR iteration median {:.2} ms ({} iterations, {:.1} line-search rollouts of {:.1} stages on average and {:.2} linearisations per iteration)",
            1e3 * quantile(&mut step_lat, 0.5),
            1e3 * quantile(&mut step_lat, 0.95),
            1e3 * quantile(&mut step_lat, 1.0),
            step_lat.len(),
            1e3 * quantile(&mut resolve_lat, 0.5),
            1e3 * quantile(&mut resolve_lat, 1.0),
            1e3 * quantile(&mut init_lat, 0.5),
            1e3 * quantile(&mut init_lat, 1.0),
            1e3 * quantile(&mut per_iter, 0.5),
            t.iterations,
            t.forward_rollouts as f64 / t.iterations as f64,
            t.forward_stages as f64 / t.forward_rollouts as f64,
            t.linearizations as f64 / t.iterations as f64,
        );
        println!(
            "SHARES {name} (of the MPC's wall time): linearisation {:.1} % (CPU: dynamics {:.0} %, constraint rows {:.0} %), \
             backward {:.1} %, forward/line search {:.1} %, shift {:.1} %, rest (plant, goal checks, guess) {:.1} %; \
             per stage: dynamics Jacobians {:.1} µs, constraint rows {:.1} µs (CPU)",
            pct(t.linearize_s),
            100.0 * t.dynamics_cpu_s / lin_cpu,
            100.0 * t.constraints_cpu_s / lin_cpu,
            pct(t.backward_s),
            pct(t.forward_s),
            pct(t.shift_s),
            100.0 - pct(t.total_s()),
            1e6 * t.dynamics_cpu_s / (t.linearizations * settings.ilqr.horizon) as f64,
            1e6 * t.constraints_cpu_s / (t.linearizations * (settings.ilqr.horizon + 1)) as f64,
        );
    }
}
