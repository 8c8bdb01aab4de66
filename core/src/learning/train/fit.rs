//! The training loop: standardisation fitted on the training rows, PyTorch-style
//! initialisation or a checkpoint's state, seeded mini-batch shuffles, Adam or SGD steps
//! on plain `f32` arrays, a validation loss and a checkpoint after every epoch, reported to
//! a [`TrainMonitor`].

use super::checkpoint::{check_resumable, param_name};
use super::graph::{forward, mse};
use super::{
    Checkpoint, EpochStats, Optimizer, STREAM_INIT, STREAM_SHUFFLE, TrainConfig, TrainError, rng, split_rows,
};
use crate::learning::mlp::Architecture;
use crate::learning::network::{Network, NetworkError, TrainingInfo};
use crate::learning::normalize::Standardizer;
use crate::learning::samples::Samples;
use candle_core::{Device, Tensor, Var};
use rand::{Rng, seq::SliceRandom};
use std::time::Instant;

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

/// The trained network and the loss of every epoch (also those before a resume).
#[derive(Clone, Debug)]
pub struct Trained {
    pub network: Network,
    pub history: Vec<EpochStats>,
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
