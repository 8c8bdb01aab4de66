//! The hybrid planners alone (no metrics, no cold expert) on the problems `hybrid_bench`
//! draws, for a profiler: `hybrid_profile <none|wall|trees> <count> [seed] [planner] [repeats]`.
//! Prints the median compute time.

use craneplan::eval::stats::median;
use craneplan::learning::dataset::{DatasetSpec, Expert, ScenarioKind};
use craneplan::model::Model;
use craneplan::planners::RunControl;
use craneplan::planning::{NetworkChoice, Planner, PlannerSettings, Problem, plan};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kind = ScenarioKind::from_name(args.get(1).map_or("none", String::as_str)).expect("none|wall|trees");
    let count: usize = args.get(2).map_or(30, |s| s.parse().expect("count"));
    let seed: u64 = args.get(3).map_or(424_242, |s| s.parse().expect("seed"));
    let planner: Planner = args.get(4).map_or("vpsto-hybrid", String::as_str).parse().expect("planner");
    let repeats: usize = args.get(5).map_or(1, |s| s.parse().expect("repeats"));
    let model = Model::default_crane();
    let mut spec = DatasetSpec::new(kind, Expert::Vpsto, count, seed);
    spec.per_layout = 10;
    let none = RunControl::default();
    let mut times = Vec::new();
    for _ in 0..repeats {
        for k in 0..count {
            let Some(sampled) = spec.problem(&model, k) else { continue };
            let Ok(problem) = Problem::new(&model, sampled.scenario, None, sampled.goal) else { continue };
            let settings = PlannerSettings::seeded(spec.expert_seed(k));
            if let Ok(o) = plan(&model, planner, &problem, &settings, NetworkChoice::Shipped, &none) {
                times.push(o.compute_time_s);
            }
        }
    }
    println!(
        "{} {} median compute {:.5} s over {}",
        kind.name(),
        planner.label(),
        median(&times).unwrap_or(f64::NAN),
        times.len()
    );
}
