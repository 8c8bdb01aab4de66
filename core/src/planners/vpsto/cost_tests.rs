//! The crane cost through the clearance memo (one memo over all candidates of a
//! population) and through the batched far-pair filter (as the search runs it) against the
//! cost with an exact clearance query at every phase, bit for bit, on random populations
//! in the three scenarios.

use super::cost::{CostScratch, crane_cost_memo, crane_costs_filtered};
use super::crane::crane_space;
use super::{Rollouts, VpstoSettings};
use crate::collision::{ClearanceMemo, CollisionChecker};
use crate::model::{ACTUATED, ActuatedVector, Data, Model};
use crate::planners::goals::GoalSampler;
use crate::scene::Scenario;
use crate::trajectory::HangingOffset;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// The crane cost as the thesis states it, every phase queried exactly.
fn exact_cost(
    model: &Model,
    s: &VpstoSettings,
    hanging: &HangingOffset,
    ro: &Rollouts,
    cand: usize,
    checker: &mut CollisionChecker,
) -> f64 {
    let limits = &model.limits;
    let v_max: Vec<f64> = ACTUATED.iter().map(|&i| limits.velocity[i]).collect();
    let a_max: Vec<f64> = limits.acceleration.iter().copied().collect();
    let mut data = Data::new(model);
    let mut penalty = 0.0;
    for p in ro.phases(cand) {
        let q = hanging.configuration(&ActuatedVector::from_iterator(p));
        let (lo, hi) = limits.position_bounds(&q);
        for &i in &ACTUATED {
            let over = (lo[i] - q[i]).max(q[i] - hi[i]).max(0.0) / (hi[i] - lo[i]);
            penalty += s.limit_penalty * over;
        }
        if let Some(d) = checker.clearance_below(model, &mut data, &q, s.clearance) {
            penalty += s.collision_penalty + s.depth_penalty * (s.clearance - d);
        }
    }
    ro.duration(cand, &v_max, &a_max) + penalty / ro.n_phases() as f64 * 10.0
}

#[test]
#[allow(clippy::needless_range_loop)]
fn memo_cost_is_the_exact_cost_bit_for_bit() {
    let model = Model::default_crane();
    let hanging = HangingOffset::new(&model);
    let settings = VpstoSettings::default();
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    for name in ["none", "wall", "trees"] {
        let scenario = Scenario::builtin(name).unwrap();
        let scene = scenario.scene();
        let checker = CollisionChecker::new(&model, &scene);
        let filter = checker.lane_filter(&model);
        let start = scenario.start_qa_or_default(&model);
        let mut goals = GoalSampler::new(&model, &scene, 5);
        let (mut colliding, mut free) = (0, 0);
        for k in 0..4 {
            // From the scenario's start (between the truck's stake walls: most candidates
            // collide) and between sampled goals (most are clear).
            let start = if k == 0 { start } else { goals.sample().unwrap() };
            let goal = goals.sample().unwrap();
            let space = crane_space(&model, &start, &goal, &settings);
            for sigma in [0.05, 0.3, 1.0, 2.5] {
                let pop: Vec<f64> = (0..settings.population * space.dim())
                    .map(|_| sigma * rng.sample::<f64, _>(StandardNormal))
                    .collect();
                let ro = space.rollout(&pop);
                let (mut c, mut d, mut memo) = (checker.clone(), Data::new(&model), ClearanceMemo::new());
                let mut exact = checker.clone();
                let mut scratch = CostScratch::new(&model, &checker);
                let mut filtered = vec![0.0; ro.n_candidates()];
                crane_costs_filtered(&model, &settings, &hanging, &filter, &ro, &mut filtered, &mut scratch);
                for cand in 0..ro.n_candidates() {
                    let ours =
                        crane_cost_memo(&model, &settings, &hanging, &ro, cand, &mut c, &mut d, &mut memo);
                    let theirs = exact_cost(&model, &settings, &hanging, &ro, cand, &mut exact);
                    assert_eq!(
                        ours.to_bits(),
                        theirs.to_bits(),
                        "{name} σ {sigma} candidate {cand}: {ours} vs {theirs}"
                    );
                    assert_eq!(
                        filtered[cand].to_bits(),
                        theirs.to_bits(),
                        "{name} σ {sigma} candidate {cand}: filtered {} vs {theirs}",
                        filtered[cand]
                    );
                    let t = ro.duration(cand, &space.v_max, &space.a_max);
                    // One colliding phase weighs 100·10/K = 10 s.
                    colliding += usize::from(ours - t >= 10.0);
                    free += usize::from(ours - t < 10.0);
                }
                assert!(memo.certified > 0, "{name}: the memo answered some phases itself");
            }
        }
        assert!(
            colliding > 20 && free > 20,
            "{name}: candidates with and without colliding phases ({colliding}, {free})"
        );
    }
}
