//! MLP training and inference (`craneplan::learning`): fitting, the plain inference path
//! against candle, the network file and every way loading it can fail, determinism and
//! resumption from checkpoints.

use craneplan::learning::train::{CandleNetwork, Silent};
use craneplan::learning::{
    Architecture, Checkpoint, DataError, EpochStats, Network, NetworkError, Optimizer, Samples, Split,
    Standardizer, TrainConfig, TrainError, TrainMonitor, TrainingInfo, split_rows, tensor_file, train,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `y = [sin(x1) + x2², x1 − x2]` on `x ∈ [−2, 2]²`.
fn analytic(n: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for _ in 0..n {
        let (a, b) = (rng.random_range(-2.0f32..2.0), rng.random_range(-2.0f32..2.0));
        x.extend([a, b]);
        y.extend([a.sin() + b * b, a - b]);
    }
    (x, y)
}

fn info() -> TrainingInfo {
    TrainingInfo {
        epochs: 1,
        seed: 0,
        optimizer: "adam".into(),
        learning_rate: 1e-3,
        batch_size: 100,
        train_samples: 9,
        val_samples: 1,
        train_loss: 0.5,
        val_loss: 0.25,
        train_seconds: 1.5,
        split: "trajectories".into(),
    }
}

/// A network with random weights at the scale of PyTorch's initialisation and
/// non-trivial standardisation.
fn random_network(arch: Architecture, seed: u64) -> Network {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut w, mut b) = (Vec::new(), Vec::new());
    for [o, i] in arch.weight_shapes() {
        let s = 1.0 / (i as f32).sqrt();
        w.push((0..o * i).map(|_| rng.random_range(-s..s)).collect());
        b.push((0..o).map(|_| rng.random_range(-s..s)).collect());
    }
    let mut norm = |n: usize| {
        let mean = (0..n).map(|_| rng.random_range(-3.0f32..3.0)).collect();
        let std = (0..n).map(|_| rng.random_range(0.1f32..4.0)).collect();
        Standardizer::new(mean, std).unwrap()
    };
    let (ni, no) = (norm(arch.inputs), norm(arch.outputs));
    Network::from_parts(arch, w, b, ni, no, "via-point".into(), info()).unwrap()
}

fn arch(inputs: usize, outputs: usize, layers: usize, width: usize) -> Architecture {
    Architecture { inputs, outputs, layers, width }
}

/// The network's bytes with the one field that differs between identical runs zeroed.
fn bytes_without_time(n: &Network) -> Vec<u8> {
    let mut n = n.clone();
    n.training.train_seconds = 0.0;
    n.to_bytes()
}

#[test]
fn mlp_fits_an_analytic_function() {
    let (x, y) = analytic(3000, 1);
    let data = Samples::new(&x, &y, 2, 2).unwrap();
    let mut cfg = TrainConfig::new("test", 2, 64, 40);
    cfg.learning_rate = 3e-3;
    let t = train(data, &cfg, None, &mut Silent).unwrap();
    let last = t.history.last().unwrap();
    assert_eq!(t.history.len(), 40);
    assert!(last.val_loss < 2e-3, "validation MSE (standardised) {}", last.val_loss);
    assert!(t.history[0].train_loss > 10.0 * last.train_loss, "the loss falls: {:?}", t.history);
    // In the data's own units on fresh points.
    let (xt, yt) = analytic(500, 99);
    let mut out = vec![0.0; yt.len()];
    let net = &t.network;
    net.predict_batch(&xt, &mut out, &mut net.workspace());
    let mse: f32 = out.iter().zip(&yt).map(|(a, b)| (a - b) * (a - b)).sum::<f32>() / yt.len() as f32;
    assert!(mse < 5e-3, "test MSE {mse}");
    assert_eq!(net.training.train_samples, 2700);
    assert_eq!(net.training.val_samples, 300);
    assert_eq!(net.training.epochs, 40);
    assert_eq!(net.policy, "test");
}

#[test]
fn plain_inference_equals_candle_forward() {
    for (k, a) in [arch(10, 40, 1, 128), arch(26, 5, 3, 512), arch(12, 40, 5, 128), arch(3, 1, 2, 7)]
        .into_iter()
        .enumerate()
    {
        let net = random_network(a, k as u64);
        let reference = CandleNetwork::new(&net).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(100 + k as u64);
        let x: Vec<f32> = (0..50 * a.inputs).map(|_| rng.random_range(-5.0..5.0)).collect();
        let want = reference.predict(&x).unwrap();
        let mut ws = net.workspace();
        let mut got = vec![0.0; want.len()];
        net.predict_batch(&x, &mut got, &mut ws);
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!((g - w).abs() <= 1e-5 * (1.0 + w.abs()), "{a}: output {i}: plain {g}, candle {w}");
        }
        // Single samples agree with the batch, and the f64 entry point with the f32 one.
        let mut one = vec![0.0; a.outputs];
        net.predict(&x[..a.inputs], &mut one, &mut ws);
        assert_eq!(one, got[..a.outputs]);
        let x64: Vec<f64> = x[..a.inputs].iter().map(|&v| f64::from(v)).collect();
        let mut y64 = vec![0.0; a.outputs];
        net.predict_f64(&x64, &mut y64, &mut ws);
        for (a, b) in y64.iter().zip(&one) {
            assert!((a - f64::from(*b)).abs() <= 1e-5 * (1.0 + a.abs()));
        }
    }
}

#[test]
fn network_file_round_trip_is_exact_and_standard() {
    let net = random_network(arch(10, 40, 2, 32), 5);
    let bytes = net.to_bytes();
    let back = Network::from_bytes(&bytes).unwrap();
    assert_eq!(back, net);
    assert_eq!(back.to_bytes(), bytes, "same network, same bytes");
    // A standard safetensors file: the reference reader sees tensors and metadata.
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    assert_eq!(st.tensor("layers.2.weight").unwrap().shape(), [40, 32]);
    assert_eq!(st.tensor("norm.input_std").unwrap().shape(), [10]);
    let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let meta = meta.metadata().clone().unwrap();
    assert_eq!(meta["policy"], "via-point");
    assert_eq!(meta["layers"], "2");
    assert_eq!(meta["width"], "32");
    assert_eq!(meta["val_loss"], "0.25");
    assert_eq!(meta["train_seconds"], "1.5");
    // What a policy checks after loading.
    assert!(back.expect("via-point", 10, 40).is_ok());
    assert!(back.expect("control", 10, 40).unwrap_err().to_string().contains("'via-point' network"));
    let e = back.expect("via-point", 11, 40).unwrap_err().to_string();
    assert!(e.contains("10 inputs") && e.contains("11 → 40"), "{e}");
    // Through a file.
    let dir = std::env::temp_dir().join(format!("craneplan-learning-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("net.safetensors");
    std::fs::write(&p, &bytes).unwrap();
    assert_eq!(Network::load(&p).unwrap(), net);
    let e = Network::load(&dir.join("missing.safetensors")).unwrap_err();
    assert!(e.to_string().contains("missing.safetensors"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Rewrite a network file: `edit` may change, drop (None) or keep each tensor; `meta`
/// edits the metadata.
fn rewrite(
    bytes: &[u8],
    edit: impl Fn(&str, tensor_file::TensorEntry) -> Option<tensor_file::TensorEntry>,
    meta: impl Fn(&mut std::collections::BTreeMap<String, String>),
) -> Vec<u8> {
    let st = safetensors::SafeTensors::deserialize(bytes).unwrap();
    let mut tensors = Vec::new();
    for (name, view) in st.tensors() {
        let t = tensor_file::TensorEntry::f32(&name, view.shape(), &tensor_file::f32_values(view.data()));
        if let Some(t) = edit(&name, t) {
            tensors.push(t);
        }
    }
    let (_, m) = safetensors::SafeTensors::read_metadata(bytes).unwrap();
    let mut m: std::collections::BTreeMap<String, String> =
        m.metadata().clone().unwrap().into_iter().collect();
    meta(&mut m);
    tensor_file::write(&tensors, &m)
}

fn load_error(bytes: &[u8]) -> String {
    let e = Network::from_bytes(bytes).unwrap_err();
    e.to_string()
}

#[test]
fn loading_says_exactly_what_does_not_fit() {
    let good = random_network(arch(8, 4, 3, 128), 3).to_bytes();
    let keep = |_: &str, t| Some(t);
    let same = |_: &mut std::collections::BTreeMap<String, String>| {};

    // Truncated anywhere: in the length prefix, the header, the data.
    for cut in [3, 20, good.len() / 2, good.len() - 1] {
        let e = Network::from_bytes(&good[..cut]).unwrap_err();
        assert!(matches!(e, NetworkError::Truncated(_)), "cut at {cut}: {e}");
        assert!(e.to_string().contains("truncated"), "{e}");
    }
    assert!(load_error(b"this is no safetensors file at all").contains("safetensors"));

    // Wrong shape, named as the architecture sees it.
    let bad = rewrite(
        &good,
        |n, t| {
            if n == "layers.2.weight" {
                Some(tensor_file::TensorEntry::f32(n, &[128, 64], &vec![0.0; 128 * 64]))
            } else {
                Some(t)
            }
        },
        same,
    );
    assert_eq!(load_error(&bad), "layer 2 weight has shape [128, 64], architecture says [128, 128]");
    // Architecture in the metadata disagrees with the tensors.
    let bad = rewrite(&good, keep, |m| {
        m.insert("width".into(), "64".into());
    });
    assert_eq!(load_error(&bad), "layer 0 weight has shape [128, 8], architecture says [64, 8]");

    // Missing tensor, extra tensor, NaN, zero std, wrong dtype.
    let bad = rewrite(&good, |n, t| (n != "norm.input_mean").then_some(t), same);
    assert_eq!(load_error(&bad), "missing tensor norm.input_mean");
    let bad = rewrite(&good, |n, t| (n != "layers.3.bias").then_some(t), same);
    assert_eq!(load_error(&bad), "missing tensor layers.3.bias");
    let mut extra = rewrite(&good, keep, same);
    extra = rewrite(
        &extra,
        |n, t| {
            if n == "layers.3.bias" {
                Some(tensor_file::TensorEntry::f32("layers.4.bias", &[4], &[0.0; 4]))
            } else {
                Some(t)
            }
        },
        same,
    );
    assert!(load_error(&extra).contains("layers.4.bias"), "{}", load_error(&extra));
    let bad = rewrite(
        &good,
        |n, mut t| {
            if n == "layers.1.weight" {
                t.bytes[4 * 17..4 * 18].copy_from_slice(&f32::NAN.to_le_bytes());
            }
            Some(t)
        },
        same,
    );
    let e = load_error(&bad);
    assert!(e.contains("layers.1.weight") && e.contains("NaN") && e.contains("index 17"), "{e}");
    let bad = rewrite(
        &good,
        |n, mut t| {
            if n == "norm.output_std" {
                t.bytes[4..8].copy_from_slice(&0.0f32.to_le_bytes());
            }
            Some(t)
        },
        same,
    );
    let e = load_error(&bad);
    assert!(e.contains("output normalisation") && e.contains("std[1] = 0"), "{e}");
    let bad = rewrite(
        &good,
        |n, t| {
            if n == "norm.output_mean" {
                Some(tensor_file::TensorEntry::f64(n, &[4], &[0.0; 4]))
            } else {
                Some(t)
            }
        },
        same,
    );
    assert_eq!(load_error(&bad), "tensor norm.output_mean has dtype F64, expected F32");

    // Metadata: missing, unparsable, other formats and versions.
    let bad = rewrite(&good, keep, |m| {
        m.remove("layers");
    });
    assert_eq!(load_error(&bad), "missing metadata 'layers'");
    let bad = rewrite(&good, keep, |m| {
        m.insert("layers".into(), "three".into());
    });
    assert_eq!(load_error(&bad), "metadata 'layers' = 'three' is not a whole number");
    let bad = rewrite(&good, keep, |m| {
        m.insert("layers".into(), "0".into());
    });
    assert!(load_error(&bad).contains("layers must be at least 1"), "{}", load_error(&bad));
    let bad = rewrite(&good, keep, |m| {
        m.insert("format".into(), "pytorch".into());
    });
    assert!(load_error(&bad).contains("not a craneplan network file"));
    let bad = rewrite(&good, keep, |m| {
        m.insert("format_version".into(), "2".into());
    });
    assert!(load_error(&bad).contains("version 2"));
    let no_meta = rewrite(&good, keep, |m| m.clear());
    assert_eq!(load_error(&no_meta), "missing metadata 'format'");
    // And the untouched file still loads.
    assert!(Network::from_bytes(&rewrite(&good, keep, same)).is_ok());
}

#[test]
fn samples_are_checked_naming_row_and_column() {
    let x = [0.0, 1.0, 2.0, f32::NAN, 4.0, 5.0];
    let e = Samples::new(&x, &[0.0, 1.0, 2.0], 2, 1).unwrap_err();
    assert!(matches!(e, DataError::NonFinite { what: "inputs", row: 1, col: 1, .. }), "{e}");
    assert!(Samples::new(&x[..5], &[0.0, 1.0], 2, 1).is_err());
    assert!(Samples::new(&[0.0; 4], &[0.0; 3], 2, 1).unwrap_err().to_string().contains("2 input rows but 3"));
}

#[test]
fn constant_columns_get_unit_std() {
    let data = [1.0, 5.0, 2.0, 5.0, 3.0, 5.0];
    let s = Standardizer::fit(&data, 2, &[0, 1, 2]);
    assert_eq!(s.mean(), [2.0, 5.0]);
    assert!((s.std()[0] - (2.0f32 / 3.0).sqrt()).abs() < 1e-6);
    assert_eq!(s.std()[1], 1.0);
}

fn small_config(epochs: usize) -> TrainConfig {
    let mut c = TrainConfig::new("control", 2, 16, epochs);
    c.seed = 7;
    c
}

#[test]
fn training_is_deterministic_for_a_seed() {
    let (x, y) = analytic(450, 2);
    let data = Samples::new(&x, &y, 2, 2).unwrap();
    for opt in [Optimizer::Adam, Optimizer::Sgd] {
        let mut cfg = small_config(3);
        cfg.optimizer = opt;
        let a = train(data, &cfg, None, &mut Silent).unwrap();
        let b = train(data, &cfg, None, &mut Silent).unwrap();
        assert_eq!(bytes_without_time(&a.network), bytes_without_time(&b.network), "{opt:?}");
        let losses = |t: &craneplan::learning::Trained| {
            t.history.iter().map(|s| (s.train_loss.to_bits(), s.val_loss.to_bits())).collect::<Vec<_>>()
        };
        assert_eq!(losses(&a), losses(&b));
        cfg.seed = 8;
        let c = train(data, &cfg, None, &mut Silent).unwrap();
        assert_ne!(
            bytes_without_time(&a.network),
            bytes_without_time(&c.network),
            "another seed, other weights"
        );
    }
}

/// Keeps the latest checkpoint's bytes; stops after `stop_after` epochs if set.
struct Keeper {
    bytes: Option<Vec<u8>>,
    stop_after: Option<usize>,
    epochs_seen: Vec<EpochStats>,
    batches: u64,
}

impl TrainMonitor for Keeper {
    fn batch_done(&mut self, done: u64, total: u64) {
        assert!(done <= total);
        self.batches = done;
    }
    fn epoch_done(&mut self, stats: &EpochStats, checkpoint: &Checkpoint) -> Result<(), String> {
        self.epochs_seen.push(*stats);
        assert_eq!(checkpoint.epoch(), stats.epoch);
        self.bytes = Some(checkpoint.to_bytes());
        match self.stop_after {
            Some(e) if stats.epoch >= e => Err("killed".into()),
            _ => Ok(()),
        }
    }
}

#[test]
fn resuming_from_a_checkpoint_equals_an_uninterrupted_run() {
    let (x, y) = analytic(450, 3);
    let data = Samples::new(&x, &y, 2, 2).unwrap();
    for opt in [Optimizer::Adam, Optimizer::Sgd] {
        let mut cfg = small_config(5);
        cfg.optimizer = opt;
        let full = train(data, &cfg, None, &mut Silent).unwrap();

        let mut k = Keeper { bytes: None, stop_after: Some(2), epochs_seen: vec![], batches: 0 };
        let e = train(data, &cfg, None, &mut k).unwrap_err();
        assert!(matches!(e, TrainError::Stopped { epoch: 2, .. }), "{e}");
        assert_eq!(k.batches, 2 * 5, "405 training samples: 5 batches per epoch");
        let ckpt = Checkpoint::from_bytes(&k.bytes.unwrap()).unwrap();
        assert_eq!(ckpt.epoch(), 2);
        assert_eq!(Checkpoint::from_bytes(&ckpt.to_bytes()).unwrap(), ckpt, "checkpoint round trip");

        let mut k2 = Keeper { bytes: None, stop_after: None, epochs_seen: vec![], batches: 0 };
        let resumed = train(data, &cfg, Some(&ckpt), &mut k2).unwrap();
        assert_eq!(k2.epochs_seen.iter().map(|s| s.epoch).collect::<Vec<_>>(), [3, 4, 5]);
        assert_eq!(k2.batches, 3 * 5);
        assert_eq!(bytes_without_time(&resumed.network), bytes_without_time(&full.network), "{opt:?}");
        assert_eq!(resumed.history.len(), 5);
        for (a, b) in resumed.history.iter().zip(&full.history) {
            assert_eq!((a.epoch, a.train_loss, a.val_loss), (b.epoch, b.train_loss, b.val_loss));
        }

        // The checkpoint refuses other settings or data.
        let mut other = cfg.clone();
        other.learning_rate = 1e-2;
        let e = train(data, &other, Some(&ckpt), &mut Silent).unwrap_err();
        assert!(e.to_string().contains("learning rate"), "{e}");
        let mut other = cfg.clone();
        other.width = 8;
        assert!(
            train(data, &other, Some(&ckpt), &mut Silent).unwrap_err().to_string().contains("architecture")
        );
        let (x2, y2) = analytic(450, 4);
        let e = train(Samples::new(&x2, &y2, 2, 2).unwrap(), &cfg, Some(&ckpt), &mut Silent).unwrap_err();
        assert!(e.to_string().contains("other data"), "{e}");
    }
}

#[test]
fn bad_training_requests_fail_clearly() {
    let (x, y) = analytic(50, 5);
    let data = Samples::new(&x, &y, 2, 2).unwrap();
    let e = train(data, &TrainConfig::new("p", 1, 8, 0), None, &mut Silent).unwrap_err();
    assert!(e.to_string().contains("epochs"), "{e}");
    let e = train(data, &TrainConfig::new("p", 0, 8, 1), None, &mut Silent).unwrap_err();
    assert!(e.to_string().contains("layers"), "{e}");
    let few = Samples::new(&x[..8], &y[..8], 2, 2).unwrap();
    let e = train(few, &TrainConfig::new("p", 1, 8, 1), None, &mut Silent).unwrap_err();
    assert!(e.to_string().contains("4 samples cannot be split"), "{e}");
    let mut cfg = TrainConfig::new("p", 1, 8, 2);
    cfg.learning_rate = 1e9;
    cfg.optimizer = Optimizer::Sgd;
    let e = train(data, &cfg, None, &mut Silent).unwrap_err();
    assert!(matches!(e, TrainError::Diverged { .. }), "{e}");
}

/// A split by groups (trajectories) holds out whole groups: no group on both sides, every
/// row on exactly one, 10 % of the groups for validation; the row split of the same data
/// does mix groups (the leak the group split removes).
#[test]
fn group_split_keeps_every_group_on_one_side() {
    let (x, y) = analytic(600, 11);
    // 40 trajectories of uneven length (5-25 rows), ids not contiguous.
    let mut groups = Vec::new();
    let mut g = 0u64;
    while groups.len() < 600 {
        let len = 5 + (g as usize * 7) % 21;
        groups.extend(std::iter::repeat_n(1000 + 3 * g, len.min(600 - groups.len())));
        g += 1;
    }
    let n_groups = g as usize;
    let data = Samples::new(&x, &y, 2, 2).unwrap().with_groups(&groups).unwrap();
    let mut cfg = small_config(1);
    cfg.split = Split::Trajectories;
    let (val, train_rows) = split_rows(data, &cfg).unwrap();
    let mut seen = vec![0u8; 600];
    for &r in val.iter().chain(&train_rows) {
        seen[r] += 1;
    }
    assert!(seen.iter().all(|&c| c == 1), "every row on exactly one side");
    let val_groups: std::collections::BTreeSet<u64> = val.iter().map(|&r| groups[r]).collect();
    let train_groups: std::collections::BTreeSet<u64> = train_rows.iter().map(|&r| groups[r]).collect();
    assert!(val_groups.is_disjoint(&train_groups), "a group on both sides");
    assert_eq!(val_groups.len(), (n_groups as f64 * 0.1).round() as usize);
    for g in &val_groups {
        assert_eq!(
            val.iter().filter(|&&r| groups[r] == *g).count(),
            groups.iter().filter(|v| *v == g).count()
        );
    }
    cfg.split = Split::Rows;
    let (val_r, train_r) = split_rows(data, &cfg).unwrap();
    let vg: std::collections::BTreeSet<u64> = val_r.iter().map(|&r| groups[r]).collect();
    assert!(
        vg.iter().any(|g| train_r.iter().any(|&r| groups[r] == *g)),
        "the row split puts rows of one trajectory on both sides"
    );
    // Without group indices a group split is refused, with a reason.
    cfg.split = Split::Layouts;
    let plain = Samples::new(&x, &y, 2, 2).unwrap();
    let e = split_rows(plain, &cfg).unwrap_err();
    assert!(e.to_string().contains("layouts"), "{e}");
    assert!(Samples::new(&x, &y, 2, 2).unwrap().with_groups(&groups[..10]).is_err());
}

/// One row per group (a via-point data set: one row per trajectory) gives the row split's
/// rows in the same order, so the two trainings are the same bit for bit; the network
/// records its split, and a checkpoint refuses to resume under another.
#[test]
fn group_split_with_one_row_per_group_is_the_row_split() {
    let (x, y) = analytic(300, 12);
    let groups: Vec<u64> = (0..300u64).map(|r| 5 * r + 2).collect();
    let data = Samples::new(&x, &y, 2, 2).unwrap();
    let grouped = data.with_groups(&groups).unwrap();
    let rows_cfg = small_config(2);
    let mut traj_cfg = small_config(2);
    traj_cfg.split = Split::Trajectories;
    assert_eq!(split_rows(data, &rows_cfg).unwrap(), split_rows(grouped, &traj_cfg).unwrap());
    let a = train(data, &rows_cfg, None, &mut Silent).unwrap();
    let mut k = Keeper { bytes: None, stop_after: None, epochs_seen: vec![], batches: 0 };
    let b = train(grouped, &traj_cfg, None, &mut k).unwrap();
    assert_eq!(a.network.mlp().dense(), b.network.mlp().dense(), "same weights");
    assert_eq!(a.network.training.split, "rows");
    assert_eq!(b.network.training.split, "trajectories");
    let loaded = Network::from_bytes(&b.network.to_bytes()).unwrap();
    assert_eq!(loaded.training.split, "trajectories", "the split survives the file");
    let ckpt = Checkpoint::from_bytes(&k.bytes.unwrap()).unwrap();
    let mut more = rows_cfg.clone();
    more.epochs = 3;
    let e = train(grouped, &more, Some(&ckpt), &mut Silent).unwrap_err();
    assert!(e.to_string().contains("split"), "{e}");
}

/// A network file from before the split was recorded reads as split by rows; an unknown
/// split is named.
#[test]
fn network_files_without_a_split_read_as_rows() {
    let good = random_network(arch(4, 2, 1, 8), 5).to_bytes();
    let keep = |_: &str, t| Some(t);
    let old = rewrite(&good, keep, |m| {
        m.remove("split");
    });
    assert_eq!(Network::from_bytes(&old).unwrap().training.split, "rows");
    let bad = rewrite(&good, keep, |m| {
        m.insert("split".into(), "goals".into());
    });
    let e = load_error(&bad);
    assert!(e.contains("split") && e.contains("goals"), "{e}");
}
