//! Learned planners (thesis §3): the data sets of expert trajectories they learn from,
//! the MLPs that imitate the experts, their file format, fast inference and (feature
//! `train`) their training with candle.
//!
//! - [`features`]: network inputs and targets of the via-point and control nets;
//! - [`dataset`]: data-set specification, problems, `safetensors` shards;
//! - [`generate`]: running the experts over a data set, sharded and resumable;
//! - [`mlp`]: architecture and the plain `f32` forward pass used for inference;
//! - [`normalize`]: input/output standardisation stored with the weights;
//! - [`network`]: a trained network in one `safetensors` file, loaded with exact checks;
//! - [`policy`]: the via-point and control policies built on a network;
//! - [`samples`]: training samples in memory and read from shards;
//! - [`train`]: mini-batch training, checkpoints and resumption (feature `train`);
//! - [`tensor_file`]: deterministic `safetensors` writing.

pub mod dataset;
pub mod features;
pub mod mlp;
pub mod network;
pub mod normalize;
pub mod policy;
pub mod samples;
pub mod shipped;
pub mod tensor_file;
#[cfg(feature = "train")]
pub mod train;

pub use mlp::{Architecture, Workspace};
pub use network::{Network, NetworkError, TrainingInfo};
pub use normalize::Standardizer;
pub use samples::{DataError, Samples, ShardSet, Split};
#[cfg(feature = "train")]
pub use train::{
    Checkpoint, EpochStats, Optimizer, TrainConfig, TrainError, TrainMonitor, Trained, split_rows, train,
};
