//! Training checkpoints: the state after a whole epoch (weights, Adam moments, step,
//! shuffle-stream position, loss history, data fingerprint) as `safetensors` bytes, and the
//! checks that a run may resume from one.

use super::{EpochStats, Optimizer, TrainConfig, TrainError};
use crate::learning::mlp::Architecture;
use crate::learning::network::{Network, NetworkError, SafetensorsFile};
use crate::learning::tensor_file::{self, TensorEntry};

/// Training state after a whole epoch: enough to continue exactly where it stopped.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// Weights after the epoch; `training` describes the run so far.
    pub(super) network: Network,
    /// Adam's first and second moments per parameter tensor (weight, bias per layer);
    /// empty for SGD.
    pub(super) moments: Vec<(Vec<f32>, Vec<f32>)>,
    /// Optimiser steps taken.
    pub(super) step: u64,
    /// Word position of the shuffle stream.
    pub(super) rng_word_pos: u128,
    /// [`Samples::fingerprint`](crate::learning::Samples::fingerprint) of the data trained on.
    pub(super) data_fingerprint: u64,
    pub(super) samples: usize,
    pub(super) history: Vec<EpochStats>,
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
pub(super) fn param_name(k: usize) -> String {
    format!("layers.{}.{}", k / 2, if k.is_multiple_of(2) { "weight" } else { "bias" })
}

fn param_lens(arch: &Architecture) -> Vec<usize> {
    arch.weight_shapes().iter().flat_map(|&[o, i]| [o * i, o]).collect()
}

pub(super) fn check_resumable(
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
