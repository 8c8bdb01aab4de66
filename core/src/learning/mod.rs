//! Learned planners: the MLPs that imitate the expert planners (thesis §3), their file
//! format, fast inference, and (feature `train`) their training with candle.
//!
//! - [`mlp`]: architecture and the plain `f32` forward pass used for inference;
//! - [`normalize`]: input/output standardisation stored with the weights;
//! - [`network`]: a trained network in one `safetensors` file, loaded with exact checks;
//! - [`samples`]: training samples in memory and read from shards;
//! - [`train`]: mini-batch training, checkpoints and resumption (feature `train`);
//! - [`tensor_file`]: deterministic `safetensors` writing.

pub mod mlp;
pub mod network;
pub mod normalize;
pub mod samples;
pub mod tensor_file;
#[cfg(feature = "train")]
pub mod train;

pub use mlp::{Architecture, Workspace};
pub use network::{Network, NetworkError, TrainingInfo};
pub use normalize::Standardizer;
pub use samples::{DataError, Samples, ShardSet};
#[cfg(feature = "train")]
pub use train::{Checkpoint, EpochStats, Optimizer, TrainConfig, TrainError, TrainMonitor, Trained, train};
