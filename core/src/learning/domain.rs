//! The region a network was trained on, recorded in its file so that a planner can tell
//! when a problem lies outside it.
//!
//! A data set ([`DatasetSpec`]) draws its goals with [`GoalSampler`]: the gripper (grapple
//! hanging) inside the work area [`WORK_AREA`], in the scene of the data set's scenario —
//! the truck only, the wall at each of [`WALL_TRAINING_HEIGHTS`] in turn, or two trees
//! placed uniformly in [`TREE_AREA_X`] × [`TREE_AREA_Y`]. [`TrainingDomain`] is that region:
//!
//! * goal: the gripper position inside the box `goal_area` (closed intervals);
//! * scenario: the same obstacle family; for the wall its height inside
//!   `[min, max]` of the training heights (the net saw six heights and interpolates
//!   between them); for the trees both centres inside `tree_area` (closed).
//!
//! In a network file it is the JSON object of the metadata entry `domain`
//! ([`TrainingDomain::to_json`]); files without it have no recorded domain.

use super::dataset::{DatasetSpec, METADATA_KEY, ScenarioKind, unpack_metadata};
use crate::planners::goals::{WORK_AREA, WorkArea};
use crate::scene::{Obstacles, Scenario, TREE_AREA_X, TREE_AREA_Y, WALL_TRAINING_HEIGHTS};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Metadata key of the serialised domain in a network file.
pub const DOMAIN_METADATA_KEY: &str = "domain";

/// Box of goal gripper positions, world frame, metres (closed intervals).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalArea {
    pub x: [f64; 2],
    pub y: [f64; 2],
    pub z: [f64; 2],
}

impl From<WorkArea> for GoalArea {
    fn from(a: WorkArea) -> Self {
        GoalArea { x: a.x, y: a.y, z: a.z }
    }
}

/// Where tree centres were placed, world ground plane, metres (closed intervals).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TreeArea {
    pub x: [f64; 2],
    pub y: [f64; 2],
}

/// The region of problems a network was trained on (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingDomain {
    /// Obstacle family of the training data.
    pub scenario: ScenarioKind,
    /// Goal gripper positions (grapple hanging).
    pub goal_area: GoalArea,
    /// Wall heights of the training data, m (wall only, else empty).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub wall_heights: Vec<f64>,
    /// Area of the tree centres (trees only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tree_area: Option<TreeArea>,
}

/// Why a problem lies outside a [`TrainingDomain`]: one line naming the first reason.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct OutsideDomain(pub String);

/// Why the domain of a data set could not be read.
#[derive(Debug, thiserror::Error)]
pub enum DomainError {
    #[error("{path}: {detail}")]
    Shard { path: PathBuf, detail: String },
    #[error("{first} and {other} belong to different data sets ({a} / {b})")]
    Disagree { first: PathBuf, other: PathBuf, a: String, b: String },
    #[error("network metadata 'domain': {0}")]
    BadJson(String),
}

fn inside(v: f64, r: [f64; 2]) -> bool {
    v >= r[0] && v <= r[1]
}

impl TrainingDomain {
    /// The domain of the data sets [`DatasetSpec`] makes for `scenario` (goals in
    /// [`WORK_AREA`], walls at [`WALL_TRAINING_HEIGHTS`], trees in the tree area).
    pub fn for_scenario(scenario: ScenarioKind) -> Self {
        TrainingDomain {
            scenario,
            goal_area: WORK_AREA.into(),
            wall_heights: match scenario {
                ScenarioKind::Wall => WALL_TRAINING_HEIGHTS.to_vec(),
                _ => Vec::new(),
            },
            tree_area: (scenario == ScenarioKind::Trees)
                .then_some(TreeArea { x: TREE_AREA_X, y: TREE_AREA_Y }),
        }
    }

    /// The domain of a data set.
    pub fn of_dataset(spec: &DatasetSpec) -> Self {
        Self::for_scenario(spec.scenario)
    }

    /// The domain of the data set the shard files belong to (the `spec` every
    /// `craneplan generate` shard records; only the headers are read). `None` if a shard
    /// records no spec (shards written by other tools); an error if shards disagree.
    pub fn of_shards(files: &[PathBuf]) -> Result<Option<Self>, DomainError> {
        let mut found: Option<(TrainingDomain, &PathBuf)> = None;
        for path in files {
            let Some(spec) = read_shard_spec(path)? else { return Ok(None) };
            let d = Self::of_dataset(&spec);
            match &found {
                None => found = Some((d, path)),
                Some((first, p)) if *first != d => {
                    return Err(DomainError::Disagree {
                        first: (*p).clone(),
                        other: path.clone(),
                        a: first.to_json(),
                        b: d.to_json(),
                    });
                }
                Some(_) => {}
            }
        }
        Ok(found.map(|(d, _)| d))
    }

    /// Is the problem inside the domain: the goal gripper position `goal_xyz` (world, m,
    /// grapple hanging) in the goal area and the scenario's obstacles in the trained
    /// region (closed bounds)?
    pub fn contains(&self, goal_xyz: &Vector3<f64>, scenario: &Scenario) -> bool {
        self.check(goal_xyz, scenario).is_ok()
    }

    /// [`Self::contains`] with the reason when outside.
    pub fn check(&self, goal_xyz: &Vector3<f64>, scenario: &Scenario) -> Result<(), OutsideDomain> {
        let a = &self.goal_area;
        for (axis, v, r) in [("x", goal_xyz.x, a.x), ("y", goal_xyz.y, a.y), ("z", goal_xyz.z, a.z)] {
            if !inside(v, r) {
                return Err(OutsideDomain(format!(
                    "goal {axis} = {v:.3} m is outside the trained goal area {axis} ∈ [{}, {}] m",
                    r[0], r[1]
                )));
            }
        }
        let kind = scenario.obstacles.kind_name();
        if kind != self.scenario.name() {
            return Err(OutsideDomain(format!(
                "the network was trained on the {} scenario, not {kind}",
                self.scenario.name()
            )));
        }
        match &scenario.obstacles {
            Obstacles::None => Ok(()),
            Obstacles::Wall { height } => {
                let lo = self.wall_heights.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = self.wall_heights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                if inside(*height, [lo, hi]) {
                    Ok(())
                } else {
                    Err(OutsideDomain(format!(
                        "wall height {height} m is outside the trained heights [{lo}, {hi}] m"
                    )))
                }
            }
            Obstacles::Trees { positions } => {
                let Some(t) = &self.tree_area else {
                    return Err(OutsideDomain("the domain records no tree area".into()));
                };
                for (i, p) in positions.iter().enumerate() {
                    if !(inside(p[0], t.x) && inside(p[1], t.y)) {
                        return Err(OutsideDomain(format!(
                            "tree {} at ({}, {}) m is outside the trained tree area x ∈ [{}, {}], y ∈ [{}, {}] m",
                            i + 1,
                            p[0],
                            p[1],
                            t.x[0],
                            t.x[1],
                            t.y[0],
                            t.y[1]
                        )));
                    }
                }
                Ok(())
            }
        }
    }

    /// The serialised form (one JSON object, the network file's `domain` metadata).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a domain serialises")
    }

    pub fn from_json(text: &str) -> Result<Self, DomainError> {
        let d: TrainingDomain =
            serde_json::from_str(text).map_err(|e| DomainError::BadJson(e.to_string()))?;
        let ordered = |r: [f64; 2]| r[0].is_finite() && r[1].is_finite() && r[0] <= r[1];
        let a = &d.goal_area;
        if !(ordered(a.x) && ordered(a.y) && ordered(a.z)) {
            return Err(DomainError::BadJson("goal_area bounds must be finite with min <= max".into()));
        }
        if d.tree_area.is_some_and(|t| !(ordered(t.x) && ordered(t.y))) {
            return Err(DomainError::BadJson("tree_area bounds must be finite with min <= max".into()));
        }
        if d.wall_heights.iter().any(|h| !h.is_finite()) {
            return Err(DomainError::BadJson("wall_heights must be finite".into()));
        }
        match d.scenario {
            ScenarioKind::Wall if d.wall_heights.is_empty() => {
                Err(DomainError::BadJson("a wall domain needs wall_heights".into()))
            }
            ScenarioKind::Trees if d.tree_area.is_none() => {
                Err(DomainError::BadJson("a trees domain needs tree_area".into()))
            }
            _ => Ok(d),
        }
    }
}

/// The data-set spec in a shard's header, reading only the header.
fn read_shard_spec(path: &Path) -> Result<Option<DatasetSpec>, DomainError> {
    use std::io::Read;
    let err = |detail: String| DomainError::Shard { path: path.to_path_buf(), detail };
    let mut f = std::fs::File::open(path).map_err(|e| err(e.to_string()))?;
    let mut len = [0u8; 8];
    f.read_exact(&mut len).map_err(|e| err(format!("header: {e}")))?;
    let n = u64::from_le_bytes(len);
    if n > 100_000_000 {
        return Err(err(format!("header length {n} is not plausible")));
    }
    let mut header = vec![0u8; n as usize];
    f.read_exact(&mut header).map_err(|e| err(format!("header: {e}")))?;
    let json: serde_json::Value = serde_json::from_slice(&header).map_err(|e| err(format!("header: {e}")))?;
    let meta: Option<std::collections::HashMap<String, String>> = json
        .get("__metadata__")
        .map(|m| serde_json::from_value(m.clone()))
        .transpose()
        .map_err(|e| err(format!("metadata: {e}")))?;
    if meta.as_ref().is_none_or(|m| !m.contains_key(METADATA_KEY)) {
        return Ok(None);
    }
    let packed = unpack_metadata(meta.as_ref()).map_err(err)?;
    match packed.get("spec") {
        None => Ok(None),
        Some(text) => serde_json::from_str(text).map(Some).map_err(|e| err(format!("metadata 'spec': {e}"))),
    }
}
