//! Inverse-kinematics timings (one core): goal picking for a fixed set of reachable
//! targets (without and with a seed) and for unreachable ones (error path with the
//! closest point and the workspace extremes).
//! Run: `cargo bench -p craneplan --bench ik`; the median is in
//! `target/criterion/<bench>/new/estimates.json` (`median.point_estimate`, ns per solve).

use craneplan::kinematics::{self, ik};
use craneplan::model::{ACTUATED, ActuatedVector, Data, Model};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

/// Reachable targets: gripper points of random configurations inside the limits, with
/// the rotator angle that produced them.
fn reachable_targets(model: &Model, n: usize) -> Vec<(Vector3<f64>, f64)> {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut data = Data::new(model);
    let l = &model.limits;
    (0..n)
        .map(|_| {
            let qa = ActuatedVector::from_fn(|i, _| {
                rng.random_range(l.position_lower[ACTUATED[i]]..l.position_upper[ACTUATED[i]])
            });
            let q = kinematics::hanging_configuration(model, &qa);
            kinematics::forward_kinematics(model, &mut data, &q);
            (kinematics::gripper_position(model, &data), qa[4])
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let model = Model::default_crane();
    let targets = reachable_targets(&model, 64);
    let seed = model.start_qa;
    let unreachable = [
        Vector3::new(11.0, 3.0, 2.0), // beyond the maximum reach
        Vector3::new(2.0, 1.0, 12.5), // too high
        Vector3::new(0.2, 0.1, 3.5),  // too close to the column
        Vector3::new(7.5, 0.0, 9.0),  // far out and high up
    ];

    let mut i = 0;
    c.bench_function("ik_reachable_no_seed", |b| {
        b.iter(|| {
            i = (i + 1) % targets.len();
            let (t, q7) = &targets[i];
            black_box(ik::solve_gripper_position(&model, black_box(t), *q7, None))
        })
    });
    c.bench_function("ik_reachable_seed_start", |b| {
        b.iter(|| {
            i = (i + 1) % targets.len();
            let (t, q7) = &targets[i];
            black_box(ik::solve_gripper_position(&model, black_box(t), *q7, Some(&seed)))
        })
    });
    c.bench_function("ik_unreachable", |b| {
        b.iter(|| {
            i = (i + 1) % unreachable.len();
            black_box(ik::solve_gripper_position(&model, black_box(&unreachable[i]), 0.0, None))
        })
    });
    c.bench_function("ik_workspace_envelope", |b| b.iter(|| black_box(ik::workspace_envelope(&model, 0.0))));
}

criterion_group!(benches, bench);
criterion_main!(benches);
