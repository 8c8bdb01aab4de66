//! Behavioural-cloning training of an MLP with candle (CPU): MSE on standardised
//! targets, mini-batches, Adam or SGD, a seeded 90/10 train/validation split, per-epoch
//! losses, a checkpoint after every epoch and exact resumption from it.
//!
//! Determinism: every random draw comes from ChaCha8 streams of the one seed (stream 0:
//! initial weights, 1: the split, 2: the per-epoch shuffles), and the optimiser runs on
//! plain `f32` arrays in a fixed order, so the same seed and data give the same weights
//! bit for bit on the same machine — also when the run is interrupted and resumed.

mod checkpoint;
mod config;
mod fit;
mod graph;
mod split;

pub use checkpoint::Checkpoint;
pub use config::{EpochStats, Optimizer, TrainConfig, TrainError};
pub use fit::{Silent, TrainMonitor, Trained, train};
pub use graph::CandleNetwork;
pub use split::split_rows;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub(super) const STREAM_INIT: u64 = 0;
pub(super) const STREAM_SPLIT: u64 = 1;
pub(super) const STREAM_SHUFFLE: u64 = 2;

/// The ChaCha8 stream `stream` of `seed`.
pub(super) fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}
