//! Data sets of expert trajectories: what a data set is ([`DatasetSpec`]), the problems it
//! is made of (seeded, independent of how the work is split), and its storage as
//! `safetensors` shards.
//!
//! A data set directory holds `spec.json` (the [`DatasetSpec`]), one file per complete
//! shard `shard-00007.safetensors`, and `manifest.json` (rebuilt from the shards after
//! every run). A shard is written under a temporary name (`.shard-00007.safetensors.tmp-…`)
//! and renamed when complete, so a file with a final name is always whole; the shard
//! files are the source of truth (each carries its spec, counts and code version in the
//! safetensors metadata), the manifest is a summary of them.
//!
//! Tensors of a shard (row-major, little endian):
//! * `inputs` f32 `[rows, in]`, `targets` f32 `[rows, out]` — the training pairs of the
//!   expert's policy (VP-STO → via-point net, one row per trajectory and tree order;
//!   iLQR → control net, one row per step and tree order);
//! * `row_problem` i64 `[rows]` — the problem index of each row;
//! * `problem` i64 `[n]`, `goal` f64 `[n, 5]`, `obstacles` f64 `[n, p]`, `duration` f64
//!   `[n]` (s), `steps` i64 `[n]` (samples of the expert trajectory) — per successful
//!   problem;
//! * `failed` i64 `[f]` — problems whose expert run failed (left out of the rows).

mod dir;
mod shard;
mod spec;

pub use dir::DatasetDir;
pub use shard::{METADATA_KEY, Record, ShardData, shard_file_name, unpack_metadata};
pub use spec::{
    DATASET_FORMAT, DatasetError, DatasetSpec, Expert, SampledProblem, ScenarioKind, tree_layout,
};
