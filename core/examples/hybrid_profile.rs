//! The hybrid planners alone (no metrics, no cold expert) on the problems `hybrid_bench`
//! draws, for a profiler: `hybrid_profile <none|wall|trees> <count> [seed] [planner] [repeats]`.
//! Prints the median compute time. `HYBRID_SKIP=k1,k2,…` leaves those problems out (e.g.
//! the fallbacks, whose seconds would otherwise fill a profile of the common path).

mod common;

use common::TuningProblems;
use craneplan::eval::stats::median;
use craneplan::model::Model;
use craneplan::planners::RunControl;
use craneplan::planning::{NetworkChoice, Planner, PlannerSettings, Problem, plan};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let TuningProblems { kind, count, seed, spec } = TuningProblems::from_args(&args, 30, 424_242);
    let planner: Planner = args.get(4).map_or("vpsto-hybrid", String::as_str).parse().expect("planner");
    let repeats: usize = args.get(5).map_or(1, |s| s.parse().expect("repeats"));
    let model = Model::default_crane();
    let none = RunControl::default();
    let skip: Vec<usize> = std::env::var("HYBRID_SKIP")
        .map(|s| s.split(',').map(|k| k.trim().parse().expect("HYBRID_SKIP: problem numbers")).collect())
        .unwrap_or_default();
    let mut times = Vec::new();
    for _ in 0..repeats {
        for k in (0..count).filter(|k| !skip.contains(k)) {
            let Some(sampled) = spec.problem(&model, k) else { continue };
            let Ok(problem) = Problem::new(&model, sampled.scenario, None, sampled.goal) else { continue };
            let settings = PlannerSettings::seeded(spec.expert_seed(k));
            if let Ok(o) = plan(&model, planner, &problem, &settings, NetworkChoice::Shipped, &none) {
                times.push(o.compute_time_s);
            }
        }
    }
    println!(
        "{} seed {seed} {} median compute {:.5} s over {}",
        kind.name(),
        planner.label(),
        median(&times).unwrap_or(f64::NAN),
        times.len()
    );
}
