//! Forward kinematics, Jacobian and hanging equilibrium timings (one core).
//! Run: `cargo bench -p craneplan --bench kinematics`

use craneplan::kinematics;
use craneplan::model::{Data, JointVector, Model};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn configurations(model: &Model, n: usize) -> Vec<JointVector> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    (0..n)
        .map(|_| kinematics::hanging_configuration(model, &model.limits.sample_actuated(&mut rng)))
        .collect()
}

fn bench(c: &mut Criterion) {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let qs = configurations(&model, 64);
    let mut i = 0;
    c.bench_function("fk_all_dh_frames", |b| {
        b.iter(|| {
            i = (i + 1) % qs.len();
            black_box(kinematics::dh_frames(&model, &mut data, black_box(&qs[i])))
        })
    });
    c.bench_function("fk_bodies", |b| {
        b.iter(|| {
            i = (i + 1) % qs.len();
            kinematics::forward_kinematics(&model, &mut data, black_box(&qs[i]));
            black_box(&data.world_m_body);
        })
    });
    c.bench_function("gripper_jacobian", |b| {
        b.iter(|| {
            i = (i + 1) % qs.len();
            kinematics::forward_kinematics(&model, &mut data, black_box(&qs[i]));
            black_box(kinematics::gripper_jacobian(&model, &data))
        })
    });
    c.bench_function("hanging_equilibrium", |b| {
        b.iter(|| {
            i = (i + 1) % qs.len();
            black_box(kinematics::hanging_equilibrium(&model, &craneplan::model::actuated_part(&qs[i])))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
