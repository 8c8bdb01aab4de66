//! Behavioural-cloning training of an MLP with candle (CPU): MSE on standardised
//! targets, mini-batches, Adam or SGD, a seeded 90/10 train/validation split, per-epoch
//! losses, a checkpoint after every epoch and exact resumption from it.
//!
//! Determinism: every random draw comes from ChaCha8 streams of the one seed (stream 0:
//! initial weights, 1: the split, 2: the per-epoch shuffles), and the optimiser runs on
//! plain `f32` arrays in a fixed order, so the same seed and data give the same weights
//! bit for bit on the same machine — also when the run is interrupted and resumed.

use super::mlp::Architecture;
use super::network::{Network, NetworkError, SafetensorsFile, TrainingInfo};
use super::normalize::Standardizer;
use super::samples::{Samples, Split};
use super::tensor_file::{self, TensorEntry};
use candle_core::{Device, Module, Tensor, Var};
use rand::{Rng, SeedableRng, seq::SliceRandom};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

const STREAM_INIT: u64 = 0;
const STREAM_SPLIT: u64 = 1;
const STREAM_SHUFFLE: u64 = 2;

/// Optimiser: Adam (β₁ 0.9, β₂ 0.999, ε 1e-8, as PyTorch) or plain SGD.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Optimizer {
    Adam,
    Sgd,
}

impl Optimizer {
    pub fn name(self) -> &'static str {
        match self {
            Optimizer::Adam => "adam",
            Optimizer::Sgd => "sgd",
        }
    }
}

impl std::str::FromStr for Optimizer {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "adam" => Ok(Optimizer::Adam),
            "sgd" => Ok(Optimizer::Sgd),
            _ => Err(format!("unknown optimizer '{s}' (adam or sgd)")),
        }
    }
}

/// What to train and how. [`TrainConfig::new`] gives the thesis settings.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainConfig {
    /// Stored in the network file (`via-point`, `control`).
    pub policy: String,
    /// Hidden layers.
    pub layers: usize,
    /// Units per hidden layer.
    pub width: usize,
    /// Epochs in all; a resumed run continues up to this count.
    pub epochs: usize,
    pub seed: u64,
    pub optimizer: Optimizer,
    pub learning_rate: f64,
    pub batch_size: usize,
    /// Share of samples held out for validation (of the rows, or of the groups).
    pub validation_fraction: f64,
    /// What the validation split holds out: rows, or whole groups of the samples
    /// ([`Samples::with_groups`]: trajectories, tree layouts).
    pub split: Split,
    /// Recorded in the network file: the region of the training data (`None`: unknown).
    pub domain: Option<super::domain::TrainingDomain>,
}

impl TrainConfig {
    /// Adam, learning rate 1e-3, batch 100, 10 % validation (of the rows), seed 0.
    pub fn new(policy: impl Into<String>, layers: usize, width: usize, epochs: usize) -> Self {
        TrainConfig {
            policy: policy.into(),
            layers,
            width,
            epochs,
            seed: 0,
            optimizer: Optimizer::Adam,
            learning_rate: 1e-3,
            batch_size: 100,
            validation_fraction: 0.1,
            split: Split::Rows,
            domain: None,
        }
    }
}

/// Losses of one epoch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpochStats {
    /// 1-based.
    pub epoch: usize,
    /// Epochs in the whole run.
    pub epochs: usize,
    /// Mean over the epoch's batches (weighted by batch size) of the MSE of the
    /// standardised targets, each measured before that batch's update.
    pub train_loss: f64,
    /// MSE of the standardised targets on the validation split after the epoch.
    pub val_loss: f64,
    /// Wall-clock time of the epoch, s.
    pub seconds: f64,
}

/// Receives progress; training itself prints and writes nothing.
pub trait TrainMonitor {
    /// After each batch: batches done and in all, over the epochs this call trains.
    fn batch_done(&mut self, _done: u64, _total: u64) {}
    /// After each epoch, with a checkpoint to persist. An error stops training with
    /// [`TrainError::Stopped`]; the checkpoint passed here is then the one to resume from.
    fn epoch_done(&mut self, _stats: &EpochStats, _checkpoint: &Checkpoint) -> Result<(), String> {
        Ok(())
    }
}

/// A monitor that ignores everything.
#[derive(Debug, Default)]
pub struct Silent;
impl TrainMonitor for Silent {}

/// Why training failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("{0}")]
    BadConfig(String),
    #[error("cannot resume: {0}")]
    CheckpointMismatch(String),
    #[error("training diverged in epoch {epoch}: the loss is {loss} (try a smaller --lr)")]
    Diverged { epoch: usize, loss: f64 },
    #[error("stopped after epoch {epoch}: {reason}")]
    Stopped { epoch: usize, reason: String },
    #[error("candle: {0}")]
    Candle(candle_core::Error),
    #[error(transparent)]
    Network(#[from] NetworkError),
}

impl From<candle_core::Error> for TrainError {
    fn from(e: candle_core::Error) -> Self {
        TrainError::Candle(e)
    }
}

/// The trained network and the loss of every epoch (also those before a resume).
#[derive(Clone, Debug)]
pub struct Trained {
    pub network: Network,
    pub history: Vec<EpochStats>,
}

/// Training state after a whole epoch: enough to continue exactly where it stopped.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// Weights after the epoch; `training` describes the run so far.
    network: Network,
    /// Adam's first and second moments per parameter tensor (weight, bias per layer);
    /// empty for SGD.
    moments: Vec<(Vec<f32>, Vec<f32>)>,
    /// Optimiser steps taken.
    step: u64,
    /// Word position of the shuffle stream.
    rng_word_pos: u128,
    /// [`Samples::fingerprint`] of the data trained on.
    data_fingerprint: u64,
    samples: usize,
    history: Vec<EpochStats>,
}

impl Checkpoint {
    /// Epochs completed.
    pub fn epoch(&self) -> usize {
        self.history.len()
    }

    pub fn network(&self) -> &Network {
        &self.network
    }

    pub fn history(&self) -> &[EpochStats] {
        &self.history
    }

    /// The checkpoint as `safetensors` bytes: the network's tensors and metadata plus
    /// `optimizer.{m,v}.layers.{i}.{weight,bias}`, `history.{train_loss,val_loss,seconds}`
    /// (F64) and `checkpoint.*` metadata.
    pub fn to_bytes(&self) -> Vec<u8> {
        let (mut t, mut m) = self.network.file_parts();
        for (k, (mo, ve)) in self.moments.iter().enumerate() {
            let name = param_name(k);
            t.push(TensorEntry::f32(format!("optimizer.m.{name}"), &[mo.len()], mo));
            t.push(TensorEntry::f32(format!("optimizer.v.{name}"), &[ve.len()], ve));
        }
        let e = self.history.len();
        let col = |f: fn(&EpochStats) -> f64| self.history.iter().map(f).collect::<Vec<_>>();
        t.push(TensorEntry::f64("history.train_loss", &[e], &col(|s| s.train_loss)));
        t.push(TensorEntry::f64("history.val_loss", &[e], &col(|s| s.val_loss)));
        t.push(TensorEntry::f64("history.seconds", &[e], &col(|s| s.seconds)));
        for (k, v) in [
            ("checkpoint.step", self.step.to_string()),
            ("checkpoint.rng_word_pos", self.rng_word_pos.to_string()),
            ("checkpoint.data_fingerprint", self.data_fingerprint.to_string()),
            ("checkpoint.samples", self.samples.to_string()),
        ] {
            m.insert(k.to_string(), v);
        }
        tensor_file::write(&t, &m)
    }

    /// Parse and check checkpoint bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, NetworkError> {
        let file = SafetensorsFile::parse(bytes)?;
        let network =
            Network::from_file(&file, &|n| n.starts_with("optimizer.") || n.starts_with("history."))?;
        let step: u64 = file.meta_parse("checkpoint.step", "a whole number")?;
        let rng_word_pos: u128 = file.meta_parse("checkpoint.rng_word_pos", "a whole number")?;
        let data_fingerprint: u64 = file.meta_parse("checkpoint.data_fingerprint", "a whole number")?;
        let samples: usize = file.meta_parse("checkpoint.samples", "a whole number")?;
        let epochs = network.training.epochs;
        let train = file.f64_tensor("history.train_loss", &[epochs])?;
        let val = file.f64_tensor("history.val_loss", &[epochs])?;
        let secs = file.f64_tensor("history.seconds", &[epochs])?;
        let history = (0..epochs)
            .map(|i| EpochStats {
                epoch: i + 1,
                epochs,
                train_loss: train[i],
                val_loss: val[i],
                seconds: secs[i],
            })
            .collect();
        let mut moments = Vec::new();
        if network.training.optimizer == Optimizer::Adam.name() {
            for (k, len) in param_lens(network.architecture()).into_iter().enumerate() {
                let name = param_name(k);
                let m = file.f32_tensor(&format!("optimizer.m.{name}"), &[len], "optimizer value")?;
                let v = file.f32_tensor(&format!("optimizer.v.{name}"), &[len], "optimizer value")?;
                moments.push((m, v));
            }
        }
        Ok(Checkpoint { network, moments, step, rng_word_pos, data_fingerprint, samples, history })
    }
}

/// Name of parameter tensor `k` (weights and biases alternate, input side first).
fn param_name(k: usize) -> String {
    format!("layers.{}.{}", k / 2, if k.is_multiple_of(2) { "weight" } else { "bias" })
}

fn param_lens(arch: &Architecture) -> Vec<usize> {
    arch.weight_shapes().iter().flat_map(|&[o, i]| [o * i, o]).collect()
}

fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

/// Train a network on `data` (resuming from `resume` if given) for `config.epochs` epochs
/// in all, reporting to `monitor`.
pub fn train(
    data: Samples<'_>,
    config: &TrainConfig,
    resume: Option<&Checkpoint>,
    monitor: &mut dyn TrainMonitor,
) -> Result<Trained, TrainError> {
    let arch = Architecture {
        inputs: data.n_inputs(),
        outputs: data.n_targets(),
        layers: config.layers,
        width: config.width,
    };
    arch.check().map_err(TrainError::BadConfig)?;
    if config.epochs == 0 {
        return Err(TrainError::BadConfig("epochs must be at least 1".into()));
    }
    if config.batch_size == 0 {
        return Err(TrainError::BadConfig("batch size must be at least 1".into()));
    }
    if !(config.learning_rate.is_finite() && config.learning_rate > 0.0) {
        return Err(TrainError::BadConfig(format!(
            "learning rate {} must be positive",
            config.learning_rate
        )));
    }
    let n = data.len();
    let fingerprint = data.fingerprint();

    // Split, then standardise with statistics of the training rows only.
    let (val_rows, train_rows) = split_rows(data, config)?;
    let (val_rows, train_rows) = (val_rows.as_slice(), train_rows.as_slice());
    let n_val = val_rows.len();
    let (ni, no) = (arch.inputs, arch.outputs);
    let input_norm = Standardizer::fit(data.inputs(), ni, train_rows);
    let output_norm = Standardizer::fit(data.targets(), no, train_rows);
    let gather = |rows: &[usize], src: &[f32], cols: usize, norm: &Standardizer| {
        let mut out = Vec::with_capacity(rows.len() * cols);
        for &r in rows {
            out.extend_from_slice(&src[r * cols..(r + 1) * cols]);
        }
        norm.standardize_rows(&mut out);
        out
    };
    let train_x = gather(train_rows, data.inputs(), ni, &input_norm);
    let train_y = gather(train_rows, data.targets(), no, &output_norm);
    let val_x = gather(val_rows, data.inputs(), ni, &input_norm);
    let val_y = gather(val_rows, data.targets(), no, &output_norm);
    let n_train = train_rows.len();

    // Parameters, optimiser state and the shuffle stream: fresh or from the checkpoint.
    let shapes: Vec<Vec<usize>> =
        arch.weight_shapes().iter().flat_map(|&[o, i]| [vec![o, i], vec![o]]).collect();
    let mut shuffle = rng(config.seed, STREAM_SHUFFLE);
    let (mut params, mut moments, mut step, mut history, mut seconds_before) = match resume {
        None => {
            // PyTorch's `Linear` initialisation: U(−1/√fan_in, 1/√fan_in) for weights and biases.
            let mut init = rng(config.seed, STREAM_INIT);
            let params: Vec<Vec<f32>> = shapes
                .iter()
                .enumerate()
                .map(|(k, s)| {
                    let fan_in = shapes[k - k % 2][1];
                    let bound = 1.0 / (fan_in as f32).sqrt();
                    (0..s.iter().product::<usize>())
                        .map(|_| (init.random::<f32>() * 2.0 - 1.0) * bound)
                        .collect()
                })
                .collect();
            let moments = match config.optimizer {
                Optimizer::Adam => params.iter().map(|p| (vec![0.0; p.len()], vec![0.0; p.len()])).collect(),
                Optimizer::Sgd => Vec::new(),
            };
            (params, moments, 0u64, Vec::new(), 0.0)
        }
        Some(c) => {
            check_resumable(c, config, &arch, fingerprint, n)?;
            if c.network.input_norm() != &input_norm || c.network.output_norm() != &output_norm {
                return Err(TrainError::CheckpointMismatch(
                    "its standardisation differs from this data's".into(),
                ));
            }
            shuffle.set_word_pos(c.rng_word_pos);
            let params = c
                .network
                .mlp()
                .dense()
                .iter()
                .flat_map(|d| [d.weight.clone(), d.bias.clone()])
                .collect::<Vec<_>>();
            let seconds = c.network.training.train_seconds;
            (params, c.moments.clone(), c.step, c.history.clone(), seconds)
        }
    };

    let dev = Device::Cpu;
    let vars: Vec<Var> = params
        .iter()
        .zip(&shapes)
        .map(|(p, s)| Var::from_tensor(&Tensor::from_slice(p, s.as_slice(), &dev)?))
        .collect::<candle_core::Result<_>>()?;
    let batches_per_epoch = n_train.div_ceil(config.batch_size);
    let start_epoch = history.len();
    let total = (config.epochs.saturating_sub(start_epoch) * batches_per_epoch) as u64;
    let mut done = 0u64;
    let started = Instant::now();
    let mut bx = Vec::with_capacity(config.batch_size * ni);
    let mut by = Vec::with_capacity(config.batch_size * no);
    let mut index: Vec<usize> = Vec::with_capacity(n_train);
    for epoch in start_epoch + 1..=config.epochs {
        let epoch_start = Instant::now();
        index.clear();
        index.extend(0..n_train);
        index.shuffle(&mut shuffle);
        let mut loss_sum = 0.0f64;
        for batch in index.chunks(config.batch_size) {
            bx.clear();
            by.clear();
            for &r in batch {
                bx.extend_from_slice(&train_x[r * ni..(r + 1) * ni]);
                by.extend_from_slice(&train_y[r * no..(r + 1) * no]);
            }
            let x = Tensor::from_slice(&bx, (batch.len(), ni), &dev)?;
            let y = Tensor::from_slice(&by, (batch.len(), no), &dev)?;
            let tensors: Vec<Tensor> = vars.iter().map(|v| v.as_tensor().clone()).collect();
            let loss = forward(&tensors, &x)?.sub(&y)?.sqr()?.mean_all()?;
            loss_sum += f64::from(loss.to_scalar::<f32>()?) * batch.len() as f64;
            let grads = loss.backward()?;
            step += 1;
            for (k, var) in vars.iter().enumerate() {
                let g = grads
                    .get(var)
                    .ok_or_else(|| TrainError::BadConfig(format!("no gradient for {}", param_name(k))))?
                    .flatten_all()?
                    .to_vec1::<f32>()?;
                match config.optimizer {
                    Optimizer::Adam => {
                        let (m, v) = &mut moments[k];
                        adam_update(&mut params[k], m, v, &g, config.learning_rate, step);
                    }
                    Optimizer::Sgd => {
                        let lr = config.learning_rate as f32;
                        params[k].iter_mut().zip(&g).for_each(|(p, g)| *p -= lr * g);
                    }
                }
                var.set(&Tensor::from_slice(&params[k], shapes[k].as_slice(), &dev)?)?;
            }
            done += 1;
            monitor.batch_done(done, total);
        }
        let train_loss = loss_sum / n_train as f64;
        let tensors: Vec<Tensor> = vars.iter().map(|v| v.as_tensor().detach()).collect();
        let val_loss = mse(&tensors, &val_x, &val_y, ni, no, &dev)?;
        for loss in [train_loss, val_loss] {
            if !loss.is_finite() {
                return Err(TrainError::Diverged { epoch, loss });
            }
        }
        let stats = EpochStats {
            epoch,
            epochs: config.epochs,
            train_loss,
            val_loss,
            seconds: epoch_start.elapsed().as_secs_f64(),
        };
        history.push(stats);
        for h in &mut history {
            h.epochs = config.epochs;
        }
        let info = training_info(
            config,
            epoch,
            n_train,
            n_val,
            train_loss,
            val_loss,
            seconds_before + started.elapsed().as_secs_f64(),
        );
        let network = assemble(&arch, &params, &input_norm, &output_norm, &config.policy, info)?
            .with_domain(config.domain.clone());
        let checkpoint = Checkpoint {
            network,
            moments: moments.clone(),
            step,
            rng_word_pos: shuffle.get_word_pos(),
            data_fingerprint: fingerprint,
            samples: n,
            history: history.clone(),
        };
        monitor.epoch_done(&stats, &checkpoint).map_err(|reason| TrainError::Stopped { epoch, reason })?;
    }
    seconds_before += started.elapsed().as_secs_f64();
    let last = history.last().copied().ok_or_else(|| TrainError::BadConfig("no epoch trained".into()))?;
    let info =
        training_info(config, history.len(), n_train, n_val, last.train_loss, last.val_loss, seconds_before);
    let network = assemble(&arch, &params, &input_norm, &output_norm, &config.policy, info)?
        .with_domain(config.domain.clone());
    Ok(Trained { network, history })
}

/// The validation rows and the training rows of `data` under `config`'s split.
///
/// Rows: a seeded shuffle of the rows, the first `round(fraction · n)` for validation.
/// Groups: the same shuffle of the groups (numbered in order of first appearance), the
/// first `round(fraction · groups)` for validation, each group's rows in row order. With
/// one row per group the two give the same rows in the same order (a via-point data set:
/// one row per trajectory).
pub fn split_rows(data: Samples<'_>, config: &TrainConfig) -> Result<(Vec<usize>, Vec<usize>), TrainError> {
    let n = data.len();
    let frac = config.validation_fraction;
    // How many of `units` go to validation: at least one, and not all.
    let n_val_of = |units: usize, what: &str| {
        let n_val = (units as f64 * frac).round() as usize;
        if (0.0..1.0).contains(&frac) && n_val > 0 && n_val < units {
            Ok(n_val)
        } else {
            Err(TrainError::BadConfig(format!(
                "{units} {what} cannot be split {:.0}/{:.0} into non-empty training and validation sets",
                100.0 * (1.0 - frac),
                100.0 * frac
            )))
        }
    };
    let mut split_rng = rng(config.seed, STREAM_SPLIT);
    if config.split == Split::Rows {
        let n_val = n_val_of(n, "samples")?;
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(&mut split_rng);
        let train = order.split_off(n_val);
        return Ok((order, train));
    }
    let groups = data.groups().ok_or_else(|| {
        TrainError::BadConfig(format!(
            "a split by {} needs the group of every sample (Samples::with_groups)",
            config.split.name()
        ))
    })?;
    let mut index = std::collections::HashMap::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    for (r, g) in groups.iter().enumerate() {
        let k = *index.entry(*g).or_insert_with(|| {
            members.push(Vec::new());
            members.len() - 1
        });
        members[k].push(r);
    }
    let n_groups = members.len();
    let n_val = n_val_of(n_groups, config.split.name())?;
    let mut order: Vec<usize> = (0..n_groups).collect();
    order.shuffle(&mut split_rng);
    let rows = |gs: &[usize]| gs.iter().flat_map(|&g| members[g].iter().copied()).collect::<Vec<_>>();
    Ok((rows(&order[..n_val]), rows(&order[n_val..])))
}

/// The metadata of a network trained with `config` so far.
fn training_info(
    config: &TrainConfig,
    epochs: usize,
    train_samples: usize,
    val_samples: usize,
    train_loss: f64,
    val_loss: f64,
    train_seconds: f64,
) -> TrainingInfo {
    TrainingInfo {
        epochs,
        seed: config.seed,
        optimizer: config.optimizer.name().to_string(),
        learning_rate: config.learning_rate,
        batch_size: config.batch_size,
        train_samples,
        val_samples,
        train_loss,
        val_loss,
        train_seconds,
        split: config.split.name().to_string(),
    }
}

fn check_resumable(
    c: &Checkpoint,
    config: &TrainConfig,
    arch: &Architecture,
    fingerprint: u64,
    n: usize,
) -> Result<(), TrainError> {
    let t = &c.network.training;
    let mismatch = |what: &str, was: String, now: String| {
        Err(TrainError::CheckpointMismatch(format!(
            "the checkpoint has {what} {was}, this run asks for {now}"
        )))
    };
    if c.network.architecture() != arch {
        return mismatch("architecture", c.network.architecture().to_string(), arch.to_string());
    }
    if c.network.policy != config.policy {
        return mismatch("policy", c.network.policy.clone(), config.policy.clone());
    }
    if t.optimizer != config.optimizer.name() {
        return mismatch("optimizer", t.optimizer.clone(), config.optimizer.name().into());
    }
    if t.learning_rate != config.learning_rate {
        return mismatch("learning rate", t.learning_rate.to_string(), config.learning_rate.to_string());
    }
    if t.seed != config.seed {
        return mismatch("seed", t.seed.to_string(), config.seed.to_string());
    }
    if t.batch_size != config.batch_size {
        return mismatch("batch size", t.batch_size.to_string(), config.batch_size.to_string());
    }
    if t.split != config.split.name() {
        return mismatch("validation split by", t.split.clone(), config.split.name().into());
    }
    if c.samples != n || c.data_fingerprint != fingerprint {
        return Err(TrainError::CheckpointMismatch(format!(
            "it was trained on other data ({} samples, fingerprint {:016x}; now {n}, {fingerprint:016x})",
            c.samples, c.data_fingerprint
        )));
    }
    if c.epoch() > config.epochs {
        return Err(TrainError::CheckpointMismatch(format!(
            "it has {} epochs already, more than the {} asked for",
            c.epoch(),
            config.epochs
        )));
    }
    Ok(())
}

/// One Adam step on a parameter tensor (PyTorch's update, bias corrections in f64).
fn adam_update(p: &mut [f32], m: &mut [f32], v: &mut [f32], g: &[f32], lr: f64, step: u64) {
    const B1: f32 = 0.9;
    const B2: f32 = 0.999;
    const EPS: f32 = 1e-8;
    let bc1 = 1.0 - 0.9f64.powf(step as f64);
    let bc2 = 1.0 - 0.999f64.powf(step as f64);
    let step_size = (lr / bc1) as f32;
    let bc2_sqrt = bc2.sqrt() as f32;
    for (((p, m), v), &g) in p.iter_mut().zip(m.iter_mut()).zip(v.iter_mut()).zip(g) {
        *m = B1 * *m + (1.0 - B1) * g;
        *v = B2 * *v + (1.0 - B2) * g * g;
        *p -= step_size * *m / (v.sqrt() / bc2_sqrt + EPS);
    }
}

fn assemble(
    arch: &Architecture,
    params: &[Vec<f32>],
    input_norm: &Standardizer,
    output_norm: &Standardizer,
    policy: &str,
    training: TrainingInfo,
) -> Result<Network, TrainError> {
    let weights = params.iter().step_by(2).cloned().collect();
    let biases = params.iter().skip(1).step_by(2).cloned().collect();
    let epoch = training.epochs;
    Network::from_parts(
        *arch,
        weights,
        biases,
        input_norm.clone(),
        output_norm.clone(),
        policy.to_string(),
        training,
    )
    .map_err(|e| match e {
        NetworkError::NonFinite { .. } => TrainError::Diverged { epoch, loss: f64::NAN },
        other => TrainError::Network(other),
    })
}

/// The MLP on standardised rows `x` `[b, in]`; `params` alternate weight `[out, in]` and
/// bias `[out]`.
fn forward(params: &[Tensor], x: &Tensor) -> candle_core::Result<Tensor> {
    let layers = params.len() / 2;
    let mut h = x.clone();
    for i in 0..layers {
        h = candle_nn::Linear::new(params[2 * i].clone(), Some(params[2 * i + 1].clone())).forward(&h)?;
        if i + 1 < layers {
            h = h.relu()?;
        }
    }
    Ok(h)
}

/// Mean squared error over all values of standardised rows, in chunks.
fn mse(
    params: &[Tensor],
    x: &[f32],
    y: &[f32],
    ni: usize,
    no: usize,
    dev: &Device,
) -> candle_core::Result<f64> {
    const CHUNK: usize = 4096;
    let rows = x.len() / ni;
    let mut sum = 0.0f64;
    for start in (0..rows).step_by(CHUNK) {
        let r = CHUNK.min(rows - start);
        let xt = Tensor::from_slice(&x[start * ni..(start + r) * ni], (r, ni), dev)?;
        let yt = Tensor::from_slice(&y[start * no..(start + r) * no], (r, no), dev)?;
        let se = forward(params, &xt)?.sub(&yt)?.sqr()?.sum_all()?.to_scalar::<f32>()?;
        sum += f64::from(se);
    }
    Ok(sum / (rows * no) as f64)
}

/// The same network evaluated with candle: the reference the plain inference path is
/// tested against, and the other side of the latency benchmark.
#[derive(Debug)]
pub struct CandleNetwork {
    params: Vec<Tensor>,
    in_mean: Tensor,
    in_std: Tensor,
    out_mean: Tensor,
    out_std: Tensor,
    inputs: usize,
}

impl CandleNetwork {
    pub fn new(network: &Network) -> candle_core::Result<Self> {
        let dev = Device::Cpu;
        let mut params = Vec::new();
        for d in network.mlp().dense() {
            params.push(Tensor::from_slice(&d.weight, (d.outputs, d.inputs), &dev)?);
            params.push(Tensor::from_slice(&d.bias, d.outputs, &dev)?);
        }
        let t = |v: &[f32]| Tensor::from_slice(v, v.len(), &dev);
        Ok(CandleNetwork {
            params,
            in_mean: t(network.input_norm().mean())?,
            in_std: t(network.input_norm().std())?,
            out_mean: t(network.output_norm().mean())?,
            out_std: t(network.output_norm().std())?,
            inputs: network.inputs(),
        })
    }

    /// Predict rows of `inputs` (row-major `[n, inputs]`), in the data's units.
    pub fn predict(&self, inputs: &[f32]) -> candle_core::Result<Vec<f32>> {
        let x = Tensor::from_slice(inputs, (inputs.len() / self.inputs, self.inputs), &Device::Cpu)?;
        let z = x.broadcast_sub(&self.in_mean)?.broadcast_div(&self.in_std)?;
        let y = forward(&self.params, &z)?.broadcast_mul(&self.out_std)?.broadcast_add(&self.out_mean)?;
        y.flatten_all()?.to_vec1::<f32>()
    }
}
