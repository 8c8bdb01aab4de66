//! Network timings (one sample and batches of 100): the plain `f32` inference path
//! against candle on the same weights, for the thesis' chosen nets: via-point 1×128 (no
//! obstacle: 10 inputs), 2×128 (wall: 11), 5×128 (trees: 14), 40 outputs; control 3×128
//! (no obstacle: 21 inputs), 3×512 (wall: 22), 5 outputs; and, with the argument `train`, training throughput of the 1×128
//! via-point net on 16 200 + 1 800 synthetic samples for 25 epochs (the target).
//!
//! Also the two policies end to end with the shipped networks (`policy/…`).
//!
//! Run: `cargo bench -p craneplan --bench learning` (add `-- train` for training only).

use craneplan::learning::train::{CandleNetwork, Silent};
use craneplan::learning::{Architecture, Network, Samples, TrainConfig, train};
use criterion::Criterion;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Instant;

/// Synthetic regression data: smooth functions of the inputs.
fn data(n: usize, ni: usize, no: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x: Vec<f32> = (0..n * ni).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut y = Vec::with_capacity(n * no);
    for row in x.chunks_exact(ni) {
        for j in 0..no {
            let a = row[j % ni];
            let b = row[(j * 7 + 3) % ni];
            y.push((a * (1.0 + j as f32 * 0.1)).sin() + a * b);
        }
    }
    (x, y)
}

/// A network of the given shape with weights from one short epoch of training.
fn network(arch: Architecture) -> Network {
    let (x, y) = data(200, arch.inputs, arch.outputs, 1);
    let cfg = TrainConfig::new("bench", arch.layers, arch.width, 1);
    train(Samples::new(&x, &y, arch.inputs, arch.outputs).unwrap(), &cfg, None, &mut Silent).unwrap().network
}

fn inference(c: &mut Criterion) {
    let nets = [
        ("via-point 1x128", Architecture { inputs: 10, outputs: 40, layers: 1, width: 128 }),
        ("via-point 1x512", Architecture { inputs: 10, outputs: 40, layers: 1, width: 512 }),
        ("via-point 2x128", Architecture { inputs: 11, outputs: 40, layers: 2, width: 128 }),
        ("via-point 5x128", Architecture { inputs: 14, outputs: 40, layers: 5, width: 128 }),
        ("control 3x128", Architecture { inputs: 21, outputs: 5, layers: 3, width: 128 }),
        ("control 3x512", Architecture { inputs: 22, outputs: 5, layers: 3, width: 512 }),
    ];
    for (name, arch) in nets {
        let net = network(arch);
        let candle = CandleNetwork::new(&net).unwrap();
        let (x, _) = data(100, arch.inputs, arch.outputs, 2);
        let mut ws = net.workspace();
        let mut y = vec![0.0f32; 100 * arch.outputs];
        let mut g = c.benchmark_group(name);
        g.bench_function("plain x1", |b| {
            b.iter(|| net.predict(black_box(&x[..arch.inputs]), &mut y[..arch.outputs], &mut ws))
        });
        g.bench_function("candle x1", |b| {
            b.iter(|| black_box(candle.predict(black_box(&x[..arch.inputs])).unwrap()))
        });
        g.bench_function("plain x100", |b| b.iter(|| net.predict_batch(black_box(&x), &mut y, &mut ws)));
        g.bench_function("candle x100", |b| b.iter(|| black_box(candle.predict(black_box(&x)).unwrap())));
        g.finish();
    }
}

/// What the targets time: one full via-point-net trajectory (inference, spline,
/// exact time scaling) and one control-net step (inference + the dynamics step (4.10)),
/// with the shipped networks of the `none` scenario.
fn policies(c: &mut Criterion) {
    use craneplan::dynamics::{state_at_rest, step};
    use craneplan::learning::policy::{ControlPolicy, ViaPointPolicy};
    use craneplan::model::{ActuatedVector, Data};
    let model = craneplan::Model::default_crane();
    let models = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/models/");
    let vp = Network::load(format!("{models}via-point-none.safetensors").as_ref()).unwrap();
    let oc = Network::load(format!("{models}control-none.safetensors").as_ref()).unwrap();
    let mut vp = ViaPointPolicy::new(&model, vp, 0).unwrap();
    let mut oc = ControlPolicy::new(oc, 0).unwrap();
    let start = model.start_qa;
    let goal = ActuatedVector::from([0.9, 0.2, 0.7, 2.0, 0.0]);
    let mut g = c.benchmark_group("policy");
    g.bench_function("via-point trajectory (net + spline + time scaling)", |b| {
        b.iter(|| black_box(vp.via_points(black_box(&start), &goal, &[]).unwrap().2))
    });
    let x0 = state_at_rest(&craneplan::kinematics::start_configuration(&model));
    let goal_q = craneplan::kinematics::hanging_configuration(&model, &goal);
    let mut data = Data::new(&model);
    g.bench_function("control step (net + dynamics step)", |b| {
        b.iter(|| {
            let u = oc.control(black_box(&x0), &goal_q, &[]).unwrap();
            black_box(step(&model, &mut data, &x0, &u))
        })
    });
    g.finish();
}

fn training_throughput() {
    let (ni, no, n) = (10, 40, 18_000);
    let (x, y) = data(n, ni, no, 3);
    let samples = Samples::new(&x, &y, ni, no).unwrap();
    let cfg = TrainConfig::new("via-point", 1, 128, 25);
    let t0 = Instant::now();
    let t = train(samples, &cfg, None, &mut Silent).unwrap();
    let s = t0.elapsed().as_secs_f64();
    let last = t.history.last().unwrap();
    println!(
        "train 1x128 ({ni} -> {no}), {} train + {} val samples, 25 epochs: {s:.2} s ({:.0} samples/s), \
         final train {:.3e} val {:.3e}",
        t.network.training.train_samples,
        t.network.training.val_samples,
        25.0 * t.network.training.train_samples as f64 / s,
        last.train_loss,
        last.val_loss
    );
}

fn main() {
    let train_only = std::env::args().any(|a| a == "train");
    if train_only {
        training_throughput();
        return;
    }
    let mut c = Criterion::default().configure_from_args();
    inference(&mut c);
    policies(&mut c);
    c.final_summary();
}
