//! Collision query timings (one core): the boolean check of the planners' hot loop and the
//! full signed-distance set of the iLQR, over fixed sets of random collision-free
//! configurations (seeded, grapple hanging plumb). Each iteration runs one configuration;
//! criterion's reported time is per configuration (FK included).
//!
//! `CARGO_TARGET_DIR=/work/target-scene cargo bench -p craneplan --bench collision`

use craneplan::collision::CollisionChecker;
use craneplan::model::{ACTUATED, Data, JointVector, Limits, Model};
use craneplan::scene::Scenario;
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

criterion_group!(benches, bench);
criterion_main!(benches);
