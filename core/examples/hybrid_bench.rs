//! Hybrid planners against their cold experts, and swing-aware VP-STO against plain
//! VP-STO, on the same goals in the same run.
//!
//! `cargo run --release -p craneplan --example hybrid_bench -- <none|wall|trees> <count> [seed] [vpsto|ilqr|both|LIST]`
//!
//! LIST: planners separated by commas (`vpsto,vpsto-hybrid`; `vpsto-swing` is swing-aware
//! VP-STO). The environment variable `HYBRIDS` may hold a JSON list of
//! [`craneplan::planning::HybridSettings`] (missing fields: defaults): every hybrid of the
//! list then runs once per entry, named `<hybrid>#<i>`, all against the same cold runs;
//! `HYBRID_NETWORK` may name a network file to use instead of the shipped one.
//!
//! Problem `k` is problem `k` of a data-set spec with the given seed (trees: a new layout
//! every 10 goals). Per planner: median compute time, median duration, dense and
//! swing-aware collisions; per hybrid: median ratios to the cold expert on the same goal,
//! and how often it fell back. One CSV line per plan on stderr.

mod common;

use common::TuningProblems;
use craneplan::collision::CollisionChecker;
use craneplan::eval::stats::median;
use craneplan::model::Model;
use craneplan::planners::RunControl;
use craneplan::planning::{HybridSettings, NetworkChoice, PlanDetails, Planner, PlannerSettings, plan};

#[derive(Default)]
struct Tally {
    compute: Vec<f64>,
    duration: Vec<f64>,
    dense: usize,
    swing: usize,
    runs: usize,
    fallbacks: usize,
    generations: Vec<f64>,
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let TuningProblems { kind, count, seed, spec } = TuningProblems::from_args(&args, 30, 424_242);
    let which = args.get(4).map_or("both", String::as_str);
    let model = Model::default_crane();
    let mut base: Vec<&str> = Vec::new();
    match which {
        "vpsto" => base.extend(["vpsto", "vpsto-swing", "vpsto-hybrid"]),
        "ilqr" => base.extend(["ilqr", "oc-hybrid"]),
        "both" => base.extend(["vpsto", "vpsto-swing", "vpsto-hybrid", "ilqr", "oc-hybrid"]),
        list => base.extend(list.split(',')),
    }
    let configs: Vec<HybridSettings> = match std::env::var("HYBRIDS") {
        Ok(json) => serde_json::from_str(&json).expect("HYBRIDS: a JSON list of hybrid settings"),
        Err(_) => vec![HybridSettings::default()],
    };
    let mut planners: Vec<String> = Vec::new();
    for p in base {
        if p.ends_with("-hybrid") && configs.len() > 1 {
            planners.extend((0..configs.len()).map(|i| format!("{p}#{i}")));
        } else {
            planners.push(p.to_string());
        }
    }
    let mut tallies: Vec<Tally> = planners.iter().map(|_| Tally::default()).collect();
    let mut ratios: Vec<(Vec<f64>, Vec<f64>)> = planners.iter().map(|_| (Vec::new(), Vec::new())).collect();
    let none = RunControl::default();
    // `HYBRID_NETWORK=<file>`: that network instead of the shipped one (loaded once).
    let loaded = std::env::var("HYBRID_NETWORK").ok().map(|path| {
        let net =
            craneplan::learning::network::Network::load(std::path::Path::new(&path)).expect("HYBRID_NETWORK");
        (net, path)
    });
    let network =
        || loaded.as_ref().map_or(NetworkChoice::Shipped, |(net, path)| NetworkChoice::Loaded(net, path));
    eprintln!("k,planner,compute_s,duration_s,dense_free,swing_free,source,generations");
    for k in 0..count {
        let Some(sampled) = spec.problem(&model, k) else { continue };
        let Ok(problem) = craneplan::planning::Problem::new(&model, sampled.scenario, None, sampled.goal)
        else {
            continue;
        };
        let mut checker = CollisionChecker::new(&model, &problem.scenario.scene());
        let mut row: Vec<Option<(f64, f64)>> = vec![None; planners.len()];
        for (i, name) in planners.iter().enumerate() {
            let mut settings = PlannerSettings::seeded(spec.expert_seed(k));
            let (kind_name, config) =
                name.split_once('#').map_or((name.as_str(), 0), |(n, i)| (n, i.parse().unwrap()));
            settings.hybrid = configs[config];
            let planner = match kind_name {
                "vpsto-swing" => {
                    settings.vpsto.swing_aware = true;
                    Planner::Vpsto
                }
                n => n.parse().unwrap(),
            };
            let o = match plan(&model, planner, &problem, &settings, network(), &none) {
                Ok(o) => o,
                Err(e) => {
                    eprintln!("{k},{name},error,{e}");
                    continue;
                }
            };
            let m = o.metrics(&model, &problem, &mut checker);
            let dense_free = m.validation.collision_free;
            let swing_free = m.swing.as_ref().is_ok_and(|s| s.report.collision_free);
            let (source, gens) = match &o.details {
                PlanDetails::VpstoHybrid { stage, generations, .. } => {
                    (stage.name().to_string(), *generations)
                }
                PlanDetails::OcHybrid { stage, iterations, .. } => (stage.name().to_string(), *iterations),
                PlanDetails::Vpsto { iterations, .. } | PlanDetails::Ilqr { iterations, .. } => {
                    (String::new(), *iterations)
                }
                _ => (String::new(), 0),
            };
            let t = &mut tallies[i];
            t.runs += 1;
            t.compute.push(o.compute_time_s);
            t.duration.push(o.trajectory.duration());
            t.dense += usize::from(!dense_free);
            t.swing += usize::from(!swing_free);
            t.fallbacks += usize::from(source == "fallback");
            t.generations.push(gens as f64);
            row[i] = Some((o.compute_time_s, o.trajectory.duration()));
            eprintln!(
                "{k},{name},{:.4},{:.3},{dense_free},{swing_free},{source},{gens}",
                o.compute_time_s,
                o.trajectory.duration()
            );
        }
        // Ratios to the cold expert of the same goal.
        for (i, name) in planners.iter().enumerate() {
            let base = if name.starts_with("vpsto") { "vpsto" } else { "ilqr" };
            if name == base {
                continue;
            }
            let Some(j) = planners.iter().position(|p| p == base) else { continue };
            if let (Some(a), Some(b)) = (row[i], row[j]) {
                ratios[i].0.push(a.0 / b.0);
                ratios[i].1.push(a.1 / b.1);
            }
        }
    }
    println!("scenario {} / {count} goals / seed {seed}", kind.name());
    println!(
        "| planner | runs | median compute s | median duration s | compute / cold (median) | duration / cold (median) | dense collisions | swing-aware collisions | fallbacks | median generations/iterations |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (i, name) in planners.iter().enumerate() {
        let t = &tallies[i];
        let f = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.3}"));
        println!(
            "| {name} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            t.runs,
            f(median(&t.compute)),
            f(median(&t.duration)),
            f(median(&ratios[i].0)),
            f(median(&ratios[i].1)),
            t.dense,
            t.swing,
            t.fallbacks,
            f(median(&t.generations)),
        );
    }
}
