//! Learned planners (thesis §3): the data sets of expert trajectories they learn from,
//! their inputs and targets, and (with the networks) the policies.
//!
//! * [`features`]: network inputs and targets of the via-point and control nets;
//! * [`dataset`]: data-set specification, problems, `safetensors` shards;
//! * [`generate`]: running the experts over a data set, sharded and resumable.

pub mod dataset;
pub mod features;
pub mod generate;
