//! What a data set is: its expert and obstacle family, the [`DatasetSpec`] (count, seed,
//! sharding, the experts' clearances) with its checks, and its problems (scenario and
//! goal of problem `k`, seeded from `(seed, k)` alone).

use crate::learning::features::Policy;
use crate::model::{ActuatedVector, Model};
use crate::planners::goals::GoalSampler;
use crate::scene::{Scenario, TREE_AREA_X, TREE_AREA_Y, TREE_COUNT, WALL_TRAINING_HEIGHTS};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::path::PathBuf;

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

/// One problem of a data set as sampled: its scenario (obstacles) and goal (checked
/// into a planning problem by [`crate::planning::Problem::new`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SampledProblem {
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
    pub fn problem(&self, model: &Model, k: usize) -> Option<SampledProblem> {
        let scenario = self.scenario_of(model, k);
        let mut sampler = GoalSampler::new(model, &scenario.scene(), mix(self.seed, GOAL_STREAM, k as u64));
        let goal = sampler.sample().ok()?;
        Some(SampledProblem { index: k, scenario, goal })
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

#[cfg(test)]
mod tests {
    use super::*;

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
