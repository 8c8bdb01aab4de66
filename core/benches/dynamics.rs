//! Dynamics timings (one core): CRBA, bias (RNEA), both together, the (4.10) step, and
//! the step's full Jacobian by dual numbers.
//! Run: `cargo bench -p craneplan --bench dynamics`

use craneplan::dynamics::{self, State, join_state};
use craneplan::model::{ActuatedVector, Data, JointVector, Model, NQ};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Const, U1};
use num_dual::{Dual64, DualSVec64};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

/// Random states inside the limits, and random controls.
fn inputs(model: &Model, n: usize) -> Vec<(JointVector, JointVector, ActuatedVector)> {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let l = &model.limits;
    (0..n)
        .map(|_| {
            let q = JointVector::from_fn(|i, _| rng.random_range(l.position_lower[i]..l.position_upper[i]));
            let qd = JointVector::from_fn(|i, _| rng.random_range(-1.0..1.0) * l.velocity[i]);
            let u = ActuatedVector::from_fn(|i, _| rng.random_range(-1.0..1.0) * l.acceleration[i]);
            (q, qd, u)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut dual = Data::<Dual64>::new(&model);
    let xs = inputs(&model, 64);
    let mut i = 0;
    let mut next = || {
        i = (i + 1) % xs.len();
        xs[i]
    };
    c.bench_function("crba", |b| {
        b.iter(|| black_box(dynamics::crba(&model, &mut data, &black_box(next().0))))
    });
    c.bench_function("bias", |b| {
        b.iter(|| {
            let (q, qd, _) = black_box(next());
            black_box(dynamics::bias(&model, &mut data, &q, &qd))
        })
    });
    c.bench_function("rnea", |b| {
        b.iter(|| {
            let (q, qd, _) = black_box(next());
            black_box(dynamics::rnea(&model, &mut data, &q, &qd, &qd))
        })
    });
    c.bench_function("crba_plus_bias", |b| {
        b.iter(|| {
            let (q, qd, _) = black_box(next());
            black_box((dynamics::crba(&model, &mut data, &q), dynamics::bias(&model, &mut data, &q, &qd)))
        })
    });
    c.bench_function("mass_matrix_and_bias", |b| {
        b.iter(|| {
            let (q, qd, _) = black_box(next());
            black_box(dynamics::mass_matrix_and_bias(&model, &mut data, &q, &qd))
        })
    });
    c.bench_function("step", |b| {
        b.iter(|| {
            let (q, qd, u) = black_box(next());
            black_box(dynamics::step(&model, &mut data, &join_state(&q, &qd), &u))
        })
    });
    // What the iLQR needs per time step: d x⁺ / d [x, u], one dual pass per input (14 + 5).
    c.bench_function("step_jacobian_dual64", |b| {
        b.iter(|| {
            let (q, qd, u) = black_box(next());
            let x = join_state(&q, &qd);
            let mut jac = nalgebra::SMatrix::<f64, { 2 * NQ }, { 2 * NQ + 5 }>::zeros();
            for k in 0..(2 * NQ + 5) {
                let seed = |j: usize| if j == k { 1.0 } else { 0.0 };
                let xd = State::from_fn(|j, _| Dual64::new(x[j], seed(j)));
                let ud = ActuatedVector::from_fn(|j, _| Dual64::new(u[j], seed(2 * NQ + j)));
                let out = dynamics::step(&model, &mut dual, &xd, &ud);
                jac.set_column(k, &out.map(|v| v.eps));
            }
            black_box(jac)
        })
    });
    // The same Jacobian in one pass with a 19-wide dual vector.
    let mut dual_vec = Data::<DualSVec64<{ 2 * NQ + 5 }>>::new(&model);
    c.bench_function("step_jacobian_dualvec19", |b| {
        b.iter(|| {
            let (q, qd, u) = black_box(next());
            let x = join_state(&q, &qd);
            let xd = State::from_fn(|j, _| DualSVec64::from_re(x[j]).derivative(j));
            let ud = ActuatedVector::from_fn(|j, _| DualSVec64::from_re(u[j]).derivative(2 * NQ + j));
            let out = dynamics::step(&model, &mut dual_vec, &xd, &ud);
            let mut jac = nalgebra::SMatrix::<f64, { 2 * NQ }, { 2 * NQ + 5 }>::zeros();
            for (r, v) in out.iter().enumerate() {
                jac.set_row(r, &v.eps.unwrap_generic(Const::<{ 2 * NQ + 5 }>, U1).transpose());
            }
            black_box(jac)
        })
    });
    // What the iLQR uses: the structured Jacobian (13 Dual64 passes of (4.9) + CRBA).
    let mut scratch = craneplan::planners::ilqr::LinearizeScratch::new(&model);
    c.bench_function("ilqr_linearize", |b| {
        b.iter(|| {
            let (q, qd, u) = black_box(next());
            black_box(craneplan::planners::ilqr::linearize(&model, &mut scratch, &join_state(&q, &qd), &u))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
