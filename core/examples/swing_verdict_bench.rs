//! Cost of the swing-aware collision verdicts per plan, on VP-STO plans of the problems
//! `hybrid_bench` draws: `SwingReplay::collision_free` and the hybrids' fused
//! `SwingReplay::verdicts` (two cores; `RAYON_NUM_THREADS=1` runs its halves in order).
//!
//! `cargo run --release -p craneplan --example swing_verdict_bench -- <none|wall|trees> <count> [seed] [reps]`
//!
//! Plans VP-STO on problem `k` (seeded as `hybrid_bench`), then times `reps` verdicts of each
//! plan; prints the median and mean verdict time, the verdicts (a bit string, to compare two
//! builds) and the replay's own verdict agreement.

mod common;

use common::TuningProblems;
use craneplan::collision::CollisionChecker;
use craneplan::eval::stats::median;
use craneplan::model::Model;
use craneplan::planners::RunControl;
use craneplan::planners::swing::SwingReplay;
use craneplan::planners::validation::collision_free_dense;
use craneplan::planning::{NetworkChoice, Planner, PlannerSettings, Problem, plan};
use web_time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let TuningProblems { kind, count, seed, spec } = TuningProblems::from_args(&args, 50, 424_242);
    let reps: usize = args.get(4).map_or(5, |s| s.parse().expect("reps"));
    let model = Model::default_crane();
    let none = RunControl::default();
    let mut replay = SwingReplay::new(&model);
    let (mut times, mut verdicts, mut agree) = (Vec::new(), String::new(), 0);
    let (mut swing_t, mut dense_t, mut tail_t) = (Vec::new(), Vec::new(), Vec::new());
    let (mut fused_t, mut fused_agree) = (Vec::new(), 0);
    for k in 0..count {
        let Some(sampled) = spec.problem(&model, k) else { continue };
        let Ok(problem) = Problem::new(&model, sampled.scenario, None, sampled.goal) else { continue };
        let settings = PlannerSettings::seeded(spec.expert_seed(k));
        let Ok(o) = plan(&model, Planner::Vpsto, &problem, &settings, NetworkChoice::Shipped, &none) else {
            continue;
        };
        let mut checker = CollisionChecker::new(&model, &problem.scenario.scene());
        let traj = &o.trajectory;
        let t = Instant::now();
        let mut v = false;
        for _ in 0..reps {
            v = std::hint::black_box(replay.collision_free(&model, &mut checker, traj));
        }
        times.push(t.elapsed().as_secs_f64() / reps as f64);
        let t = Instant::now();
        let mut fused = (false, false);
        for _ in 0..reps {
            fused = std::hint::black_box(replay.verdicts(&model, &mut checker, traj));
        }
        fused_t.push(t.elapsed().as_secs_f64() / reps as f64);
        let planned = collision_free_dense(&model, &mut checker, traj);
        fused_agree += usize::from(fused == (planned, planned && v));
        let t = Instant::now();
        let swung = replay.swing(&model, traj).unwrap();
        swing_t.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let dense_free = collision_free_dense(&model, &mut checker, &swung);
        dense_t.push(t.elapsed().as_secs_f64());
        tail_t.push(if dense_free {
            times.last().unwrap() - swing_t.last().unwrap() - dense_t.last().unwrap()
        } else {
            0.0
        });
        verdicts.push(if v { '1' } else { '0' });
        let full = replay
            .replay(&model, &mut checker, traj, &problem.goal_qa)
            .is_ok_and(|r| r.report.collision_free);
        agree += usize::from(full == v);
    }
    let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
    println!(
        "{} seed {seed}, {} plans: verdict median {:.3} ms, mean {:.3} ms; verdicts {verdicts}; replay agrees on {agree}",
        kind.name(),
        times.len(),
        1e3 * median(&times).unwrap_or(f64::NAN),
        1e3 * mean
    );
    println!(
        "  fused verdicts (plan and swing): median {:.3} ms; equal to the separate verdicts on {fused_agree}",
        1e3 * median(&fused_t).unwrap_or(f64::NAN)
    );
    let avg = |v: &[f64]| 1e3 * v.iter().sum::<f64>() / v.len().max(1) as f64;
    println!(
        "  means: swinging motion {:.3} ms, its dense check {:.3} ms, settling tail (verdict − both; 0 when the motion collides) {:.3} ms",
        avg(&swing_t),
        avg(&dense_t),
        avg(&tail_t)
    );
}
