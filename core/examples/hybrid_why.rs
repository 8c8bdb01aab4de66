//! Why the VP-STO hybrid's shortened candidate fails its validation (the repair's cause):
//! per problem of `hybrid_bench`'s draw, the shortening search alone (no repair, dense
//! check only), then the swing-aware replay of what it returned, split into the swinging
//! motion and the settling tail.
//!
//! `cargo run --release -p craneplan --example hybrid_why -- <none|wall|trees> <count> [seed]`

mod common;

use common::TuningProblems;
use craneplan::collision::CollisionChecker;
use craneplan::learning::features::Policy;
use craneplan::learning::policy::ViaPointPolicy;
use craneplan::model::Model;
use craneplan::planners::RunControl;
use craneplan::planners::swing::SwingReplay;
use craneplan::planners::validation::collision_free_dense;
use craneplan::planners::vpsto::{self, RefineStage};
use craneplan::planning::{HybridSettings, NetworkChoice, PlannerSettings, Problem, network_for};
use std::collections::BTreeMap;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let TuningProblems { kind, count, seed, spec } = TuningProblems::from_args(&args, 100, 424_242);
    let model = Model::default_crane();
    let none = RunControl::default();
    let mut tally: BTreeMap<String, usize> = BTreeMap::new();
    for k in 0..count {
        let Some(sampled) = spec.problem(&model, k) else { continue };
        let Ok(problem) = Problem::new(&model, sampled.scenario, None, sampled.goal) else { continue };
        let settings = PlannerSettings::seeded(spec.expert_seed(k));
        let obstacles = problem.scenario.obstacle_parameters();
        let checker = CollisionChecker::new(&model, &problem.scenario.scene());
        let (net, _) = network_for(Policy::ViaPoint, &problem.scenario.obstacles, NetworkChoice::Shipped)
            .expect("shipped via-point net");
        let mut policy = ViaPointPolicy::new(&model, net, obstacles.len()).unwrap();
        let (_, via, _) = policy.via_points(&problem.start_qa, &problem.goal_qa, &obstacles).unwrap();
        let mut opts = HybridSettings::default().refine;
        opts.repair_generations = 0;
        opts.swing_aware = false;
        let r = vpsto::refine_from_with(
            &model,
            &checker,
            policy.hanging(),
            &problem.start_qa,
            &problem.goal_qa,
            &via,
            &settings.vpsto,
            &opts,
            &none,
        );
        let mut c = checker.clone();
        let mut replay = SwingReplay::new(&model);
        let why = if r.stage != RefineStage::Shortened {
            format!("{:?} (dense {})", r.stage, r.collision_free)
        } else {
            let swung = replay.swing(&model, &r.trajectory).unwrap();
            if !collision_free_dense(&model, &mut c, &swung) {
                "shortened: swinging motion collides".into()
            } else if !replay.collision_free(&model, &mut c, &r.trajectory) {
                "shortened: settling tail collides".into()
            } else {
                "shortened: passes".into()
            }
        };
        *tally.entry(why).or_default() += 1;
    }
    println!("{} {count} seed {seed}: {tally:?}", kind.name());
}
