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

use super::features::{Policy, swapped_trees};
use super::tensor_file::{self, TensorEntry};
use crate::io::write_atomic;
use crate::model::{ActuatedVector, Model, NA};
use crate::planners::goals::GoalSampler;
use crate::scene::{Scenario, TREE_AREA_X, TREE_AREA_Y, TREE_COUNT, WALL_TRAINING_HEIGHTS};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safetensors::tensor::Dtype;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Version tag of the data-set layout (spec, shards, manifest).
pub const DATASET_FORMAT: &str = "craneplan.dataset/1";

/// The expert that produces a data set's trajectories.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Expert {
    Vpsto,
    Ilqr,
}

impl Expert {
    pub fn name(self) -> &'static str {
        match self {
            Expert::Vpsto => "vpsto",
            Expert::Ilqr => "ilqr",
        }
    }

    pub fn from_name(name: &str) -> Option<Expert> {
        match name {
            "vpsto" => Some(Expert::Vpsto),
            "ilqr" => Some(Expert::Ilqr),
            _ => None,
        }
    }

    /// The learned policy that imitates this expert.
    pub fn policy(self) -> Policy {
        match self {
            Expert::Vpsto => Policy::ViaPoint,
            Expert::Ilqr => Policy::Control,
        }
    }
}

/// Obstacle family of a data set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ScenarioKind {
    /// Truck only.
    None,
    /// The wall at its six training heights, in turn.
    Wall,
    /// Random two-tree layouts, `per_layout` goals each.
    Trees,
}

impl ScenarioKind {
    pub fn name(self) -> &'static str {
        match self {
            ScenarioKind::None => "none",
            ScenarioKind::Wall => "wall",
            ScenarioKind::Trees => "trees",
        }
    }

    pub fn from_name(name: &str) -> Option<ScenarioKind> {
        match name {
            "none" => Some(ScenarioKind::None),
            "wall" => Some(ScenarioKind::Wall),
            "trees" => Some(ScenarioKind::Trees),
            _ => None,
        }
    }

    /// Number of obstacle parameters (network context).
    pub fn obstacle_parameters(self) -> usize {
        match self {
            ScenarioKind::None => 0,
            ScenarioKind::Wall => 1,
            ScenarioKind::Trees => 2 * TREE_COUNT,
        }
    }
}

/// What a data set is. Problem `k` depends only on `(seed, k)` (and the layout of
/// `k / per_layout` for trees), never on the sharding, so any split of the work gives
/// the same data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetSpec {
    pub format: String,
    pub scenario: ScenarioKind,
    pub expert: Expert,
    /// Problems (expert runs attempted); failures are counted and left out.
    pub count: usize,
    pub seed: u64,
    /// Problems per shard (the unit of work and of resumption).
    pub shard_size: usize,
    /// Trees: goals per tree layout (thesis: 1000 for training, 150 for testing).
    pub per_layout: usize,
    /// VP-STO's clearance to obstacles in its cost, m (`VpstoSettings::clearance`). Part
    /// of what a data set is, so that a restart with another value is refused. Written
    /// only when it differs from the default, so older data sets keep their spec.
    #[serde(default = "default_vpsto_clearance", skip_serializing_if = "is_default_vpsto_clearance")]
    pub vpsto_clearance: f64,
    /// iLQR's clearance to the truck's boxes, m (`ConstraintSettings::truck_margin`; the
    /// other obstacles keep the default margin, since goals lie 5 cm from them). Written
    /// only when it differs from the default, like `vpsto_clearance`.
    #[serde(
        default = "default_ilqr_truck_clearance",
        skip_serializing_if = "is_default_ilqr_truck_clearance"
    )]
    pub ilqr_truck_clearance: f64,
}

fn default_ilqr_truck_clearance() -> f64 {
    crate::planners::ilqr::ConstraintSettings::default().truck_margin
}

fn is_default_ilqr_truck_clearance(c: &f64) -> bool {
    *c == default_ilqr_truck_clearance()
}

fn default_vpsto_clearance() -> f64 {
    crate::planners::vpsto::VpstoSettings::default().clearance
}

fn is_default_vpsto_clearance(c: &f64) -> bool {
    *c == default_vpsto_clearance()
}

/// Why a data set could not be generated, read or trusted.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {detail}")]
    Invalid { path: PathBuf, detail: String },
    #[error(
        "{dir} already holds a different data set ({existing}); this run asks for {requested} — use another directory"
    )]
    SpecMismatch { dir: PathBuf, existing: String, requested: String },
    #[error("invalid data-set request: {0}")]
    Request(String),
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> DatasetError + '_ {
    move |source| DatasetError::Io { path: path.to_path_buf(), source }
}

/// One problem of a data set: its scenario (obstacles) and goal.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    pub index: usize,
    pub scenario: Scenario,
    pub goal: ActuatedVector,
}

/// SplitMix64 finaliser: well-mixed independent seeds from `(seed, stream, index)`.
fn mix(seed: u64, stream: u64, index: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

const GOAL_STREAM: u64 = 1;
const LAYOUT_STREAM: u64 = 2;
const EXPERT_STREAM: u64 = 3;

impl DatasetSpec {
    pub fn new(scenario: ScenarioKind, expert: Expert, count: usize, seed: u64) -> Self {
        DatasetSpec {
            format: DATASET_FORMAT.into(),
            scenario,
            expert,
            count,
            seed,
            shard_size: 250,
            per_layout: 1000,
            vpsto_clearance: default_vpsto_clearance(),
            ilqr_truck_clearance: default_ilqr_truck_clearance(),
        }
    }

    /// The expert's clearance asked of this data set: VP-STO's to every obstacle, iLQR's
    /// to the truck (m).
    pub fn clearance(&self) -> f64 {
        match self.expert {
            Expert::Vpsto => self.vpsto_clearance,
            Expert::Ilqr => self.ilqr_truck_clearance,
        }
    }

    /// Ask the expert for `clearance` m (see [`Self::clearance`]).
    pub fn set_clearance(&mut self, clearance: f64) {
        match self.expert {
            Expert::Vpsto => self.vpsto_clearance = clearance,
            Expert::Ilqr => self.ilqr_truck_clearance = clearance,
        }
    }

    /// Reject requests that cannot make a data set.
    pub fn check(&self) -> Result<(), DatasetError> {
        if self.format != DATASET_FORMAT {
            return Err(DatasetError::Request(format!("format {:?} is not {DATASET_FORMAT:?}", self.format)));
        }
        if self.count == 0 {
            return Err(DatasetError::Request("count must be at least 1".into()));
        }
        if self.shard_size == 0 {
            return Err(DatasetError::Request("shard size must be at least 1".into()));
        }
        if self.scenario == ScenarioKind::Trees && self.per_layout == 0 {
            return Err(DatasetError::Request("goals per tree layout must be at least 1".into()));
        }
        if !(0.0..=0.5).contains(&self.vpsto_clearance) {
            return Err(DatasetError::Request(format!(
                "VP-STO clearance must be in [0, 0.5] m, got {}",
                self.vpsto_clearance
            )));
        }
        if !(0.0..=0.5).contains(&self.ilqr_truck_clearance) {
            return Err(DatasetError::Request(format!(
                "iLQR truck clearance must be in [0, 0.5] m, got {}",
                self.ilqr_truck_clearance
            )));
        }
        if self.expert != Expert::Vpsto && !is_default_vpsto_clearance(&self.vpsto_clearance) {
            return Err(DatasetError::Request("VP-STO's clearance applies to the vpsto expert only".into()));
        }
        if self.expert != Expert::Ilqr && !is_default_ilqr_truck_clearance(&self.ilqr_truck_clearance) {
            return Err(DatasetError::Request("the truck clearance applies to the ilqr expert only".into()));
        }
        Ok(())
    }

    pub fn num_shards(&self) -> usize {
        self.count.div_ceil(self.shard_size)
    }

    /// Problem indices of shard `shard`.
    pub fn shard_problems(&self, shard: usize) -> Range<usize> {
        let start = shard * self.shard_size;
        start..(start + self.shard_size).min(self.count)
    }

    /// The seed of the expert's own randomness for problem `k` (VP-STO's CMA-ES).
    pub fn expert_seed(&self, k: usize) -> u64 {
        mix(self.seed, EXPERT_STREAM, k as u64)
    }

    /// The scenario of problem `k` (wall height in turn over the six training heights;
    /// tree layout `k / per_layout`).
    pub fn scenario_of(&self, model: &Model, k: usize) -> Scenario {
        match self.scenario {
            ScenarioKind::None => Scenario::none(),
            ScenarioKind::Wall => Scenario::wall(WALL_TRAINING_HEIGHTS[k % WALL_TRAINING_HEIGHTS.len()]),
            ScenarioKind::Trees => Scenario::trees(tree_layout(
                model,
                mix(self.seed, LAYOUT_STREAM, (k / self.per_layout) as u64),
            )),
        }
    }

    /// Problem `k`: its scenario and a goal sampled uniformly (with rejection) from the
    /// valid goals of that scene; `None` when no valid goal was found.
    pub fn problem(&self, model: &Model, k: usize) -> Option<Problem> {
        let scenario = self.scenario_of(model, k);
        let mut sampler = GoalSampler::new(model, &scenario.scene(), mix(self.seed, GOAL_STREAM, k as u64));
        let goal = sampler.sample().ok()?;
        Some(Problem { index: k, scenario, goal })
    }

    /// One line naming what distinguishes data sets (for messages).
    pub fn summary(&self) -> String {
        format!(
            "{} / {} / {} problems / seed {} / shard size {}{}",
            self.scenario.name(),
            self.expert.name(),
            self.count,
            self.seed,
            self.shard_size,
            if self.scenario == ScenarioKind::Trees {
                format!(" / {} per layout", self.per_layout)
            } else {
                String::new()
            } + &if is_default_vpsto_clearance(&self.vpsto_clearance)
                && is_default_ilqr_truck_clearance(&self.ilqr_truck_clearance)
            {
                String::new()
            } else if self.expert == Expert::Ilqr {
                format!(" / truck clearance {} m", self.ilqr_truck_clearance)
            } else {
                format!(" / clearance {} m", self.vpsto_clearance)
            }
        )
    }
}

/// A valid two-tree layout (uniform in the tree area, rejected while it overlaps the truck
/// or the trees overlap each other), seeded.
pub fn tree_layout(model: &Model, seed: u64) -> [[f64; 2]; TREE_COUNT] {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    loop {
        let p: [[f64; 2]; TREE_COUNT] = std::array::from_fn(|_| {
            [
                rng.random_range(TREE_AREA_X[0]..=TREE_AREA_X[1]),
                rng.random_range(TREE_AREA_Y[0]..=TREE_AREA_Y[1]),
            ]
        });
        if Scenario::trees(p).validate(model).is_ok() {
            return p;
        }
    }
}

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

/// Paths of a data-set directory.
#[derive(Clone, Debug)]
pub struct DatasetDir {
    pub dir: PathBuf,
}

impl DatasetDir {
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        DatasetDir { dir: dir.into() }
    }

    pub fn spec_path(&self) -> PathBuf {
        self.dir.join("spec.json")
    }

    pub fn manifest_path(&self) -> PathBuf {
        self.dir.join("manifest.json")
    }

    pub fn shard_path(&self, i: usize) -> PathBuf {
        self.dir.join(shard_file_name(i))
    }

    /// Create the directory and record `spec`, or check that it matches the spec already
    /// recorded there (a restart, or another shard worker of the same job).
    pub fn prepare(&self, spec: &DatasetSpec) -> Result<(), DatasetError> {
        spec.check()?;
        std::fs::create_dir_all(&self.dir).map_err(io_err(&self.dir))?;
        let path = self.spec_path();
        match std::fs::read_to_string(&path) {
            Ok(text) => {
                let existing: DatasetSpec = serde_json::from_str(&text)
                    .map_err(|e| DatasetError::Invalid { path: path.clone(), detail: e.to_string() })?;
                if &existing != spec {
                    return Err(DatasetError::SpecMismatch {
                        dir: self.dir.clone(),
                        existing: existing.summary(),
                        requested: spec.summary(),
                    });
                }
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let text = serde_json::to_string_pretty(spec).expect("spec serialises");
                write_atomic(&path, text.as_bytes()).map_err(io_err(&path))
            }
            Err(e) => Err(DatasetError::Io { path, source: e }),
        }
    }

    /// The recorded spec.
    pub fn spec(&self) -> Result<DatasetSpec, DatasetError> {
        let path = self.spec_path();
        let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
        serde_json::from_str(&text).map_err(|e| DatasetError::Invalid { path, detail: e.to_string() })
    }

    /// Read and check shard `i` against `spec`: `Ok(None)` when it does not exist yet.
    pub fn read_shard(&self, spec: &DatasetSpec, i: usize) -> Result<Option<ShardData>, DatasetError> {
        let path = self.shard_path(i);
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(DatasetError::Io { path, source: e }),
        };
        let invalid = |detail: String| DatasetError::Invalid { path: path.clone(), detail };
        let (data, meta) = ShardData::from_bytes(&bytes).map_err(invalid)?;
        let want = shard_metadata(spec, i);
        for key in ["format", "spec", "shard"] {
            if meta.get(key) != want.get(key) {
                return Err(invalid(format!(
                    "metadata {key} is {:?}, expected {:?}",
                    meta.get(key),
                    want.get(key)
                )));
            }
        }
        let range = spec.shard_problems(i);
        let mut seen: Vec<i64> = data.problem.iter().chain(&data.failed).copied().collect();
        seen.sort_unstable();
        if seen != range.clone().map(|k| k as i64).collect::<Vec<_>>() {
            return Err(invalid(format!("does not account for exactly the problems {range:?}")));
        }
        Ok(Some(data))
    }

    /// Write shard `i` atomically (temporary file, fsync, rename).
    pub fn write_shard(
        &self,
        spec: &DatasetSpec,
        i: usize,
        data: &ShardData,
        extra: &[(&str, String)],
    ) -> Result<(), DatasetError> {
        let mut meta = shard_metadata(spec, i);
        meta.insert("rows".into(), data.rows().to_string());
        meta.insert("succeeded".into(), data.problem.len().to_string());
        meta.insert("failed".into(), data.failed.len().to_string());
        for (k, v) in extra {
            meta.insert(k.to_string(), v.clone());
        }
        let path = self.shard_path(i);
        let bytes =
            data.to_bytes(&meta).map_err(|detail| DatasetError::Invalid { path: path.clone(), detail })?;
        write_atomic(&path, &bytes).map_err(io_err(&path))
    }
}

/// The metadata every shard of `spec` carries (checked when it is read back).
fn shard_metadata(spec: &DatasetSpec, i: usize) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("format".into(), DATASET_FORMAT.into());
    m.insert("spec".into(), serde_json::to_string(spec).expect("spec serialises"));
    m.insert("shard".into(), format!("{i}/{}", spec.num_shards()));
    m.insert("policy".into(), spec.expert.policy().name().into());
    m.insert("code_version".into(), crate::VERSION.into());
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("craneplan-dataset-{name}-{}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        dir
    }

    /// A spec.json written before the clearance existed reads as the default clearance,
    /// and a default-clearance spec is written without it (old data sets keep matching).
    #[test]
    fn clearance_defaults_for_older_specs() {
        let spec = DatasetSpec::new(ScenarioKind::None, Expert::Vpsto, 10, 1);
        let text = serde_json::to_string(&spec).unwrap();
        assert!(!text.contains("clearance"), "{text}");
        let old = r#"{"format":"craneplan.dataset/1","scenario":"none","expert":"vpsto","count":10,"seed":1,"shard_size":250,"per_layout":1000}"#;
        let read: DatasetSpec = serde_json::from_str(old).unwrap();
        assert_eq!(read, spec);
        let wide = DatasetSpec { vpsto_clearance: 0.1, ..spec };
        assert!(serde_json::to_string(&wide).unwrap().contains("\"vpsto_clearance\":0.1"));
    }

    /// A restart with another clearance is refused, naming both; the directory is untouched.
    #[test]
    fn restart_with_another_clearance_is_refused() {
        let dir = temp_dir("clearance");
        let ds = DatasetDir::new(&dir);
        let spec = DatasetSpec {
            vpsto_clearance: 0.1,
            ..DatasetSpec::new(ScenarioKind::None, Expert::Vpsto, 10, 1)
        };
        ds.prepare(&spec).unwrap();
        ds.prepare(&spec).unwrap();
        let before = std::fs::read(ds.spec_path()).unwrap();
        let other = DatasetSpec { vpsto_clearance: 0.01, ..spec.clone() };
        let err = ds.prepare(&other).unwrap_err().to_string();
        assert!(err.contains("clearance 0.1 m") && err.contains("already holds"), "{err}");
        assert_eq!(std::fs::read(ds.spec_path()).unwrap(), before);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn clearance_is_checked() {
        let base = DatasetSpec::new(ScenarioKind::None, Expert::Vpsto, 10, 1);
        for bad in [-0.1, 0.6, f64::NAN] {
            let err = DatasetSpec { vpsto_clearance: bad, ..base.clone() }.check().unwrap_err().to_string();
            assert!(err.contains("clearance"), "{bad}: {err}");
        }
        let ilqr =
            DatasetSpec { vpsto_clearance: 0.1, ..DatasetSpec::new(ScenarioKind::None, Expert::Ilqr, 10, 1) };
        assert!(ilqr.check().unwrap_err().to_string().contains("vpsto expert only"));
    }

    /// The iLQR truck clearance: checked, refused for VP-STO, written only when set, and
    /// `set_clearance` routes a clearance to the spec's own expert.
    #[test]
    fn truck_clearance_belongs_to_ilqr() {
        let mut ilqr = DatasetSpec::new(ScenarioKind::Wall, Expert::Ilqr, 10, 1);
        assert!(!serde_json::to_string(&ilqr).unwrap().contains("clearance"));
        ilqr.set_clearance(0.15);
        assert_eq!((ilqr.ilqr_truck_clearance, ilqr.vpsto_clearance, ilqr.clearance()), (0.15, 0.01, 0.15));
        ilqr.check().unwrap();
        assert!(serde_json::to_string(&ilqr).unwrap().contains("\"ilqr_truck_clearance\":0.15"));
        assert!(ilqr.summary().contains("truck clearance 0.15 m"), "{}", ilqr.summary());
        for bad in [-0.1, 0.6, f64::NAN] {
            let err =
                DatasetSpec { ilqr_truck_clearance: bad, ..ilqr.clone() }.check().unwrap_err().to_string();
            assert!(err.contains("truck clearance"), "{bad}: {err}");
        }
        let vpsto = DatasetSpec {
            ilqr_truck_clearance: 0.15,
            ..DatasetSpec::new(ScenarioKind::None, Expert::Vpsto, 10, 1)
        };
        assert!(vpsto.check().unwrap_err().to_string().contains("ilqr expert only"));
        let mut v = DatasetSpec::new(ScenarioKind::None, Expert::Vpsto, 10, 1);
        v.set_clearance(0.15);
        assert_eq!((v.vpsto_clearance, v.ilqr_truck_clearance), (0.15, 0.04));
    }
}
