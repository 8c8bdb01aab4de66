//! Where the hybrid planners' time goes: each phase of their work timed on its own, on
//! the problems `hybrid_bench` draws.
//!
//! `cargo run --release -p craneplan --example hybrid_phases -- <none|wall|trees> <count> [seed]`
//!
//! Per problem: the via-point net's call, the sampled guess, its dense validation, its
//! swing replay split into the swinging motion, its validation and the settling tail (with
//! the simulated settling time), the cold VP-STO run (generations, time per generation);
//! the control net's rollout (reached?), its validation and replay, the warm and cold
//! MPC (first-solve iterations, steps). Medians at the end.

mod common;

use common::TuningProblems;
use craneplan::collision::CollisionChecker;
use craneplan::dynamics::state_at_rest;
use craneplan::eval::stats::median;
use craneplan::kinematics::hanging_configuration;
use craneplan::learning::dataset::ScenarioKind;
use craneplan::learning::features::Policy;
use craneplan::learning::policy::{ControlPolicy, ViaPointPolicy};
use craneplan::model::Model;
use craneplan::planners::RunControl;
use craneplan::planners::ilqr::mpc::{plan_mpc_warm, plan_mpc_with};
use craneplan::planners::swing::SwingReplay;
use craneplan::planners::validation::{collision_free_dense, validate};
use craneplan::planners::vpsto;
use craneplan::planning::{NetworkChoice, PlannerSettings, Problem, network_for};
use craneplan::trajectory::{HangingOffset, crane_trajectory};
use std::collections::BTreeMap;
use web_time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let TuningProblems { kind, count, seed, spec } = TuningProblems::from_args(&args, 20, 1001);
    let model = Model::default_crane();
    let none = RunControl::default();
    let hanging = HangingOffset::new(&model);
    let mut cols: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    let mut push = |k: &'static str, v: f64| cols.entry(k).or_default().push(v);
    for k in 0..count {
        let Some(sampled) = spec.problem(&model, k) else { continue };
        let Ok(problem) = Problem::new(&model, sampled.scenario, None, sampled.goal) else { continue };
        let settings = PlannerSettings::seeded(spec.expert_seed(k));
        let obstacles = problem.scenario.obstacle_parameters();
        let mut checker = CollisionChecker::new(&model, &problem.scenario.scene());
        let (start, goal) = (&problem.start_qa, &problem.goal_qa);

        let t = Instant::now();
        let (net, _) = network_for(Policy::ViaPoint, &problem.scenario.obstacles, NetworkChoice::Shipped)
            .expect("shipped via-point net");
        push("vp_net_load_s", t.elapsed().as_secs_f64());
        let mut policy = ViaPointPolicy::new(&model, net, obstacles.len()).unwrap();
        let t = Instant::now();
        let (spline, _via, dur) = policy.via_points(start, goal, &obstacles).unwrap();
        push("vp_net_s", t.elapsed().as_secs_f64());
        let t = Instant::now();
        let traj = crane_trajectory(&spline, dur, settings.vpsto.dt, &hanging);
        push("vp_sample_s", t.elapsed().as_secs_f64());
        let t = Instant::now();
        let v = validate(&model, &mut checker, &traj, goal);
        push("vp_validate_s", t.elapsed().as_secs_f64());
        push("vp_guess_dense_free", f64::from(u8::from(v.collision_free)));
        let mut replay = SwingReplay::new(&model);
        let t = Instant::now();
        let swung = replay.swing(&model, &traj).unwrap();
        let swing_s = t.elapsed().as_secs_f64();
        push("vp_swing_motion_s", swing_s);
        let t = Instant::now();
        let _ = validate(&model, &mut checker, &swung, goal);
        let swing_val_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let r = replay.replay(&model, &mut checker, &traj, goal).unwrap();
        let replay_s = t.elapsed().as_secs_f64();
        push("vp_replay_total_s", replay_s);
        push("vp_replay_tail_s", replay_s - swing_s - swing_val_s);
        push("vp_tail_len_s", r.settling.duration());
        push("vp_guess_swing_free", f64::from(u8::from(r.report.collision_free)));
        push("vp_guess_T", dur);
        let t = Instant::now();
        let _ = collision_free_dense(&model, &mut checker, &traj);
        push("vp_verdict_dense_s", t.elapsed().as_secs_f64());
        let t = Instant::now();
        let _ = collision_free_dense(&model, &mut checker, &swung);
        push("vp_verdict_swing_motion_s", t.elapsed().as_secs_f64());
        let t = Instant::now();
        let _ = replay.collision_free(&model, &mut checker, &traj);
        push("vp_verdict_swing_total_s", t.elapsed().as_secs_f64());

        let mut cold = settings.vpsto.clone();
        cold.swing_aware = false;
        let t = Instant::now();
        let c = vpsto::plan_with(&model, &checker, start, goal, &cold, &none);
        let cold_s = t.elapsed().as_secs_f64();
        push("vpsto_cold_s", cold_s);
        push("vpsto_cold_gens", c.iterations as f64);
        push("vpsto_cold_s_per_gen", cold_s / c.iterations.max(1) as f64);
        push("vpsto_cold_T", c.duration);
        push("vp_guess_T_over_cold", dur / c.duration);

        if kind == ScenarioKind::Trees {
            continue;
        }
        let (net, _) = network_for(Policy::Control, &problem.scenario.obstacles, NetworkChoice::Shipped)
            .expect("shipped control net");
        let mut cp = ControlPolicy::new(net, obstacles.len()).unwrap();
        let x0 = state_at_rest(&hanging_configuration(&model, start));
        let t = Instant::now();
        let ro = cp.rollout(&model, &x0, goal, &obstacles, settings.horizon()).unwrap();
        push("oc_rollout_s", t.elapsed().as_secs_f64());
        push("oc_rollout_reached", f64::from(u8::from(ro.reached)));
        push("oc_rollout_T", ro.trajectory.duration());
        let t = Instant::now();
        let v = validate(&model, &mut checker, &ro.trajectory, goal);
        push("oc_validate_s", t.elapsed().as_secs_f64());
        let t = Instant::now();
        let r = replay.replay(&model, &mut checker, &ro.trajectory, goal).unwrap();
        push("oc_replay_s", t.elapsed().as_secs_f64());
        push("oc_rollout_free", f64::from(u8::from(v.collision_free && r.report.collision_free)));
        let scene = problem.scenario.scene();
        let guess = ro.trajectory.u.clone().unwrap_or_default();
        let t = Instant::now();
        let w = plan_mpc_warm(&model, &scene, &x0, goal, &settings.mpc, &guess, &none);
        push("oc_warm_mpc_s", t.elapsed().as_secs_f64());
        push("oc_warm_first_iters", w.initial_solve.iterations as f64);
        push("oc_warm_iters", w.iterations as f64);
        let t = Instant::now();
        let c = plan_mpc_with(&model, &scene, &x0, goal, &settings.mpc, &none);
        push("oc_cold_mpc_s", t.elapsed().as_secs_f64());
        push("oc_cold_first_iters", c.initial_solve.iterations as f64);
        push("oc_cold_iters", c.iterations as f64);
        push("oc_cold_T", c.trajectory.duration());
        push("oc_rollout_T_over_cold", ro.trajectory.duration() / c.trajectory.duration());
        push("oc_cold_success", f64::from(u8::from(c.success)));
    }
    println!("scenario {} / {count} goals / seed {seed}: medians (mean for 0/1 columns)", kind.name());
    for (k, v) in &cols {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        println!("{k:28} median {:>10.5}  mean {:>10.5}  n {}", median(v).unwrap_or(f64::NAN), mean, v.len());
    }
}
