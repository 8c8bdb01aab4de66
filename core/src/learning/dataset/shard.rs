//! One shard's contents in memory ([`ShardData`], filled [`Record`] by record) and its
//! `safetensors` bytes: writing with the metadata under one key, and parsing with every
//! tensor's name, dtype and shape checked.

use super::ScenarioKind;
use crate::learning::features::{Policy, swapped_trees};
use crate::learning::tensor_file::{self, TensorEntry};
use crate::model::{ActuatedVector, NA};
use crate::scene::TREE_COUNT;
use safetensors::tensor::Dtype;
use std::collections::{BTreeMap, HashMap};

/// The rows and per-problem records of one shard.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShardData {
    pub inputs: Vec<f32>,
    pub targets: Vec<f32>,
    pub input_dim: usize,
    pub target_dim: usize,
    pub row_problem: Vec<i64>,
    pub problem: Vec<i64>,
    pub goal: Vec<f64>,
    pub obstacles: Vec<f64>,
    pub obstacle_dim: usize,
    pub duration: Vec<f64>,
    pub steps: Vec<i64>,
    pub failed: Vec<i64>,
}

/// One expert run's contribution to a shard.
#[derive(Clone, Debug, PartialEq)]
pub enum Record {
    /// Training rows (inputs, targets), and the expert trajectory's duration and samples.
    Ok {
        rows: Vec<(Vec<f32>, Vec<f32>)>,
        goal: ActuatedVector,
        obstacles: Vec<f64>,
        duration: f64,
        steps: usize,
    },
    /// The expert failed (or no goal was found); the reason for the log.
    Failed { reason: String },
}

impl ShardData {
    pub fn new(policy: Policy, scenario: ScenarioKind) -> Self {
        let p = scenario.obstacle_parameters();
        ShardData {
            input_dim: policy.inputs(p),
            target_dim: policy.outputs(),
            obstacle_dim: p,
            ..Default::default()
        }
    }

    /// Append problem `k`'s record. For trees every row is added a second time with the
    /// trees swapped (the obstacle parameters are the last 4 inputs).
    pub fn push(&mut self, k: usize, record: &Record) {
        match record {
            Record::Failed { .. } => self.failed.push(k as i64),
            Record::Ok { rows, goal, obstacles, duration, steps } => {
                let orders: Vec<Vec<f64>> = if obstacles.len() == 2 * TREE_COUNT {
                    vec![obstacles.clone(), swapped_trees(obstacles)]
                } else {
                    vec![obstacles.clone()]
                };
                for order in &orders {
                    for (input, target) in rows {
                        let base = input.len() - obstacles.len();
                        self.inputs.extend_from_slice(&input[..base]);
                        self.inputs.extend(order.iter().map(|&v| v as f32));
                        self.targets.extend_from_slice(target);
                        self.row_problem.push(k as i64);
                    }
                }
                self.problem.push(k as i64);
                self.goal.extend(goal.iter());
                self.obstacles.extend(obstacles);
                self.duration.push(*duration);
                self.steps.push(*steps as i64);
            }
        }
    }

    pub fn rows(&self) -> usize {
        self.row_problem.len()
    }

    /// Serialise with `metadata` into safetensors bytes. The metadata is stored as one
    /// JSON object under the key [`METADATA_KEY`]: safetensors writes its metadata map in
    /// hash order, so several keys would make the bytes differ from run to run.
    pub fn to_bytes(&self, metadata: &BTreeMap<String, String>) -> Result<Vec<u8>, String> {
        let (rows, n) = (self.rows(), self.problem.len());
        let tensors = [
            TensorEntry::f32("inputs", &[rows, self.input_dim], &self.inputs),
            TensorEntry::f32("targets", &[rows, self.target_dim], &self.targets),
            TensorEntry::i64("row_problem", &[rows], &self.row_problem),
            TensorEntry::i64("problem", &[n], &self.problem),
            TensorEntry::f64("goal", &[n, NA], &self.goal),
            TensorEntry::f64("obstacles", &[n, self.obstacle_dim], &self.obstacles),
            TensorEntry::f64("duration", &[n], &self.duration),
            TensorEntry::i64("steps", &[n], &self.steps),
            TensorEntry::i64("failed", &[self.failed.len()], &self.failed),
        ];
        let packed = serde_json::to_string(metadata).map_err(|e| e.to_string())?;
        Ok(tensor_file::write(&tensors, &BTreeMap::from([(METADATA_KEY.to_string(), packed)])))
    }

    /// Parse a shard's bytes (all tensors checked for name, dtype and shape).
    pub fn from_bytes(bytes: &[u8]) -> Result<(ShardData, BTreeMap<String, String>), String> {
        let (_, meta) = safetensors::SafeTensors::read_metadata(bytes).map_err(|e| e.to_string())?;
        let metadata = unpack_metadata(meta.metadata().as_ref())?;
        let st = safetensors::SafeTensors::deserialize(bytes).map_err(|e| e.to_string())?;
        let get = |name: &str, dtype: Dtype, rank: usize| -> Result<(Vec<usize>, Vec<u8>), String> {
            let t = st.tensor(name).map_err(|_| format!("missing tensor {name}"))?;
            if t.dtype() != dtype || t.shape().len() != rank {
                return Err(format!(
                    "tensor {name} is {:?} {:?}, expected {dtype:?} of rank {rank}",
                    t.dtype(),
                    t.shape()
                ));
            }
            Ok((t.shape().to_vec(), t.data().to_vec()))
        };
        let (f32s, f64s, i64s) = (tensor_file::f32_values, tensor_file::f64_values, tensor_file::i64_values);
        let (si, inputs) = get("inputs", Dtype::F32, 2)?;
        let (st_, targets) = get("targets", Dtype::F32, 2)?;
        let (_, row_problem) = get("row_problem", Dtype::I64, 1)?;
        let (_, problem) = get("problem", Dtype::I64, 1)?;
        let (_, goal) = get("goal", Dtype::F64, 2)?;
        let (so, obstacles) = get("obstacles", Dtype::F64, 2)?;
        let (_, duration) = get("duration", Dtype::F64, 1)?;
        let (_, steps) = get("steps", Dtype::I64, 1)?;
        let (_, failed) = get("failed", Dtype::I64, 1)?;
        let data = ShardData {
            inputs: f32s(&inputs),
            targets: f32s(&targets),
            input_dim: si[1],
            target_dim: st_[1],
            row_problem: i64s(&row_problem),
            problem: i64s(&problem),
            goal: f64s(&goal),
            obstacles: f64s(&obstacles),
            obstacle_dim: so[1],
            duration: f64s(&duration),
            steps: i64s(&steps),
            failed: i64s(&failed),
        };
        let (rows, n) = (data.rows(), data.problem.len());
        if si[0] != rows
            || st_[0] != rows
            || data.goal.len() != n * NA
            || data.duration.len() != n
            || data.steps.len() != n
        {
            return Err("tensor lengths disagree (rows or problem counts)".into());
        }
        if data.inputs.iter().chain(&data.targets).any(|v| !v.is_finite()) {
            return Err("non-finite value in inputs or targets".into());
        }
        Ok((data, metadata))
    }
}

/// The one safetensors metadata key of our files; its value is a JSON object of strings.
pub const METADATA_KEY: &str = "craneplan";

/// Our metadata from a safetensors metadata map ([`METADATA_KEY`]).
pub fn unpack_metadata(meta: Option<&HashMap<String, String>>) -> Result<BTreeMap<String, String>, String> {
    let text =
        meta.and_then(|m| m.get(METADATA_KEY)).ok_or_else(|| format!("no {METADATA_KEY:?} metadata"))?;
    serde_json::from_str(text).map_err(|e| format!("metadata: {e}"))
}

/// File name of shard `i` in a data-set directory.
pub fn shard_file_name(i: usize) -> String {
    format!("shard-{i:05}.safetensors")
}
