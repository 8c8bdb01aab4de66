//! Collision query timings (one core): the boolean check of the planners' hot loop and the
//! full signed-distance set of the iLQR, over fixed sets of random collision-free
//! configurations (seeded, grapple hanging plumb). Each iteration runs one configuration;
//! criterion's reported time is per configuration (FK included). `clearance_paths/*`: the
//! VP-STO cost's clearance query (10 mm) over 5000 configurations on 50 straight paths of
//! 100 phases, exact at every configuration (`exact`) and through a
//! [`ClearanceMemo`](craneplan::collision::ClearanceMemo) (`memo`, the same answers); one
//! iteration is all 5000.
//!
//! `CARGO_TARGET_DIR=/work/target-scene cargo bench -p craneplan --bench collision`

use craneplan::collision::{ClearanceMemo, CollisionChecker};
use craneplan::model::{ACTUATED, ActuatedVector, Data, JointVector, Limits, Model};
use craneplan::scene::Scenario;
use craneplan::trajectory::HangingOffset;
use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::FRAC_PI_2;
use std::hint::black_box;

const N_CONFIGS: usize = 256;

/// `N_CONFIGS` random collision-free configurations inside the joint limits, grapple
/// hanging plumb.
fn free_configurations(model: &Model, checker: &mut CollisionChecker, seed: u64) -> Vec<JointVector> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = Data::new(model);
    let l = &model.limits;
    let mut out = Vec::with_capacity(N_CONFIGS);
    while out.len() < N_CONFIGS {
        let mut q = JointVector::zeros();
        for i in ACTUATED {
            q[i] = rng.random_range(l.position_lower[i]..l.position_upper[i]);
        }
        q[4] = Limits::q5_hanging(q[1], q[2]);
        q[5] = FRAC_PI_2;
        if checker.collision_free(model, &mut data, &q) {
            out.push(q);
        }
    }
    out
}

fn bench(c: &mut Criterion) {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut pairs = Vec::new();
    let mut gradients = Vec::new();
    for (name, scenario) in [
        ("wall_h3.0", Scenario::wall(3.0)),
        ("trees", Scenario::builtin("trees").expect("shipped scenario parses")),
    ] {
        let mut checker = CollisionChecker::new(&model, &scenario.scene());
        let configs = free_configurations(&model, &mut checker, 7);
        let mut i = 0;
        c.bench_function(&format!("collision_free/{name}"), |b| {
            b.iter(|| {
                i = (i + 1) % configs.len();
                black_box(checker.collision_free(&model, &mut data, black_box(&configs[i])))
            })
        });
        c.bench_function(&format!("signed_distances/{name}"), |b| {
            b.iter(|| {
                i = (i + 1) % configs.len();
                checker.signed_distances_into(&model, &mut data, black_box(&configs[i]), &mut pairs);
                black_box(pairs.len())
            })
        });
        c.bench_function(&format!("signed_distances_with_gradients/{name}"), |b| {
            b.iter(|| {
                i = (i + 1) % configs.len();
                checker.signed_distances_with_gradients(
                    &model,
                    &mut data,
                    black_box(&configs[i]),
                    &mut pairs,
                    &mut gradients,
                );
                black_box(gradients.len())
            })
        });
    }
}

/// 50 straight actuated paths of 100 phases between random configurations (every third
/// from the scenario's start), grapple hanging.
fn paths(model: &Model, scenario: &Scenario) -> Vec<JointVector> {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let hanging = HangingOffset::new(model);
    let start = scenario.start_qa_or_default(model);
    let mut out = Vec::with_capacity(5000);
    for p in 0..50 {
        let a = if p % 3 == 0 { start } else { model.limits.sample_actuated(&mut rng) };
        let b: ActuatedVector = model.limits.sample_actuated(&mut rng);
        out.extend((0..100).map(|k| hanging.configuration(&(a + (b - a) * (k as f64 / 99.0)))));
    }
    out
}

fn bench_paths(c: &mut Criterion) {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    for name in ["none", "wall", "trees"] {
        let scenario = Scenario::builtin(name).expect("shipped scenario parses");
        let mut checker = CollisionChecker::new(&model, &scenario.scene());
        let qs = paths(&model, &scenario);
        c.bench_function(&format!("clearance_paths/exact/{name}"), |b| {
            b.iter(|| {
                qs.iter().filter(|q| checker.clearance_below(&model, &mut data, q, 0.01).is_some()).count()
            })
        });
        c.bench_function(&format!("clearance_paths/memo/{name}"), |b| {
            b.iter(|| {
                let mut memo = ClearanceMemo::new();
                qs.iter()
                    .filter(|q| checker.clearance_below_memo(&mut memo, &model, &mut data, q, 0.01).is_some())
                    .count()
            })
        });
    }
}

criterion_group!(benches, bench, bench_paths);
criterion_main!(benches);
