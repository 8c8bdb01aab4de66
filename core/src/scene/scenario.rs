//! Scenario files: obstacle kind and parameters, optional start and goal (TOML, serde),
//! validated field by field.

use super::{
    Scene, TREE_AREA_X, TREE_AREA_Y, TREE_COUNT, TREE_RADIUS, TRUCK_BOXES, WALL_HEIGHT_RANGE,
    footprint_distance,
};
use crate::model::{ACTUATED, ActuatedVector, Model, NA};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Names of the actuated joints, in the order of `start_qa` / `goal_qa`.
const QA_NAMES: [&str; NA] = ["q1", "q2", "q3", "q4", "q7"];
/// Units of the actuated joints (q4 is prismatic).
const QA_UNITS: [&str; NA] = ["rad", "rad", "rad", "m", "rad"];

const NONE_TOML: &str = include_str!("../../../assets/scenarios/none.toml");
const WALL_TOML: &str = include_str!("../../../assets/scenarios/wall.toml");
const TREES_TOML: &str = include_str!("../../../assets/scenarios/trees.toml");

/// Names accepted by [`Scenario::builtin`].
pub const BUILTIN_SCENARIOS: [&str; 3] = ["none", "wall", "trees"];

/// A planning scenario (thesis §4.2): which obstacles stand beside the truck, and
/// optionally the start and goal of the actuated joints `[q1 q2 q3 q4 q7]` (rad, m for q4).
///
/// File format (TOML), see `assets/scenarios/*.toml`:
/// ```toml
/// name = "wall"
/// start_qa = [0.0, 0.35, -0.55, 0.45, 0.0]   # optional, default: the crane's start
/// goal_qa = [1.4, 0.5, 0.2, 1.2, 0.0]        # optional
/// [obstacles]
/// kind = "wall"      # "none" | "wall" | "trees"
/// height = 2.0       # wall: metres, [0.3, 3.5]
/// # trees: positions = [[x1, y1], [x2, y2]]   (metres, world frame)
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Free-form name (non-empty), used in reports and file names.
    pub name: String,
    /// Start `[q1 q2 q3 q4 q7]`; `None` means the crane's fixed start configuration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_qa: Option<[f64; NA]>,
    /// Goal `[q1 q2 q3 q4 q7]`; `None` when the goals are sampled (data generation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_qa: Option<[f64; NA]>,
    /// The obstacles beside the truck (a TOML table; last so that TOML output is valid).
    pub obstacles: Obstacles,
}

/// Obstacle kind and its parameters (`kind = "none" | "wall" | "trees"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", from = "ObstaclesFile")]
pub enum Obstacles {
    /// Truck only.
    None,
    /// One wall beside the truck of height `height` (m, within [`WALL_HEIGHT_RANGE`]).
    Wall { height: f64 },
    /// Two trees at ground positions `[x, y]` (m, world), centres inside
    /// [`TREE_AREA_X`] × [`TREE_AREA_Y`], not overlapping each other nor the truck.
    Trees { positions: Vec<[f64; 2]> },
}

/// [`Obstacles`] as read from a file. serde ignores `deny_unknown_fields` for the unit
/// variant of an internally tagged enum, so `kind = "none"` would accept any other key;
/// the empty struct variant here refuses them like the other kinds.
#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
enum ObstaclesFile {
    None {},
    Wall { height: f64 },
    Trees { positions: Vec<[f64; 2]> },
}

impl From<ObstaclesFile> for Obstacles {
    fn from(o: ObstaclesFile) -> Self {
        match o {
            ObstaclesFile::None {} => Obstacles::None,
            ObstaclesFile::Wall { height } => Obstacles::Wall { height },
            ObstaclesFile::Trees { positions } => Obstacles::Trees { positions },
        }
    }
}

impl Obstacles {
    /// The obstacle family's name as in scenario files: `none`, `wall` or `trees`.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Obstacles::None => "none",
            Obstacles::Wall { .. } => "wall",
            Obstacles::Trees { .. } => "trees",
        }
    }
}

/// Why a scenario could not be read or is not valid.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("cannot read scenario file {path}")]
    Io { path: String, source: std::io::Error },
    /// TOML syntax error or a field of the wrong type / unknown key; `line` and `column`
    /// (1-based) locate it when the parser knows where.
    #[error("{}scenario TOML{}: {message}", source_prefix(.file), location(*.line, *.column))]
    Parse { file: Option<String>, line: Option<usize>, column: Option<usize>, message: String },
    /// A value outside its allowed range; `field` is the TOML path of the value
    /// (`obstacles.height`, `goal_qa[2]`, …).
    #[error("invalid scenario field `{field}`: {message}")]
    Invalid { field: String, message: String },
    #[error("no built-in scenario named '{0}' (expected one of: none, wall, trees)")]
    UnknownBuiltin(String),
}

fn source_prefix(file: &Option<String>) -> String {
    file.as_ref().map(|f| format!("{f}: ")).unwrap_or_default()
}

fn location(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!(" at line {l}, column {c}"),
        (Some(l), None) => format!(" at line {l}"),
        _ => String::new(),
    }
}

impl ScenarioError {
    /// The offending field of an [`ScenarioError::Invalid`] error.
    pub fn field(&self) -> Option<&str> {
        match self {
            ScenarioError::Invalid { field, .. } => Some(field),
            _ => None,
        }
    }

    fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        ScenarioError::Invalid { field: field.into(), message: message.into() }
    }
}

/// 1-based line and column of byte offset `at` in `text`.
fn line_column(text: &str, at: usize) -> (usize, usize) {
    let at = at.min(text.len());
    let before = text.get(..at).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

impl Scenario {
    /// Truck only, default start, no goal.
    pub fn none() -> Scenario {
        Scenario { name: "none".into(), start_qa: None, goal_qa: None, obstacles: Obstacles::None }
    }

    /// The wall scenario with wall height `height` (m), default start, no goal.
    pub fn wall(height: f64) -> Scenario {
        Scenario { name: "wall".into(), start_qa: None, goal_qa: None, obstacles: Obstacles::Wall { height } }
    }

    /// The trees scenario with trees at `positions` (m), default start, no goal.
    pub fn trees(positions: [[f64; 2]; TREE_COUNT]) -> Scenario {
        Scenario {
            name: "trees".into(),
            start_qa: None,
            goal_qa: None,
            obstacles: Obstacles::Trees { positions: positions.to_vec() },
        }
    }

    /// Parse TOML text (not validated against a model: call [`Scenario::validate`]).
    pub fn from_toml_str(text: &str) -> Result<Scenario, ScenarioError> {
        Self::parse(text, None)
    }

    fn parse(text: &str, file: Option<String>) -> Result<Scenario, ScenarioError> {
        toml::from_str(text).map_err(|e| {
            let (line, column) = match e.span() {
                Some(span) => {
                    let (l, c) = line_column(text, span.start);
                    (Some(l), Some(c))
                }
                None => (None, None),
            };
            ScenarioError::Parse { file, line, column, message: e.message().trim().to_string() }
        })
    }

    /// Read and parse a scenario file (not validated: call [`Scenario::validate`]).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Scenario, ScenarioError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| ScenarioError::Io { path: path.display().to_string(), source })?;
        Self::parse(&text, Some(path.display().to_string()))
    }

    /// A shipped scenario (`assets/scenarios/{none,wall,trees}.toml`, embedded).
    pub fn builtin(name: &str) -> Result<Scenario, ScenarioError> {
        let text = match name {
            "none" => NONE_TOML,
            "wall" => WALL_TOML,
            "trees" => TREES_TOML,
            other => return Err(ScenarioError::UnknownBuiltin(other.to_string())),
        };
        Self::parse(text, Some(format!("builtin:{name}")))
    }

    /// Serialise to TOML (parses back to an equal scenario).
    pub fn to_toml_string(&self) -> Result<String, ScenarioError> {
        toml::to_string(self).map_err(|e| ScenarioError::Parse {
            file: None,
            line: None,
            column: None,
            message: format!("cannot serialise: {e}"),
        })
    }

    /// The scene geometry of this scenario (truck plus obstacles).
    pub fn scene(&self) -> Scene {
        Scene::new(&self.obstacles)
    }

    /// Start of the actuated joints: `start_qa`, or the crane's fixed start.
    pub fn start_qa_or_default(&self, model: &Model) -> ActuatedVector {
        self.start_qa.map_or(model.start_qa, ActuatedVector::from)
    }

    /// The obstacle parameters as network context (SPEC §4): `[]` (none), `[h]` (wall),
    /// `[x1, y1, x2, y2]` (trees), metres.
    pub fn obstacle_parameters(&self) -> Vec<f64> {
        match &self.obstacles {
            Obstacles::None => Vec::new(),
            Obstacles::Wall { height } => vec![*height],
            Obstacles::Trees { positions } => positions.iter().flatten().copied().collect(),
        }
    }

    /// Check every field against its allowed range; the first violation is returned,
    /// naming the field (TOML path) and the range.
    pub fn validate(&self, model: &Model) -> Result<(), ScenarioError> {
        if self.name.trim().is_empty() {
            return Err(ScenarioError::invalid("name", "must not be empty"));
        }
        for (field, qa) in [("start_qa", &self.start_qa), ("goal_qa", &self.goal_qa)] {
            if let Some(qa) = qa {
                validate_qa(model, field, qa)?;
            }
        }
        match &self.obstacles {
            Obstacles::None => Ok(()),
            Obstacles::Wall { height } => validate_wall(*height),
            Obstacles::Trees { positions } => validate_trees(positions),
        }
    }
}

fn validate_qa(model: &Model, field: &str, qa: &[f64; NA]) -> Result<(), ScenarioError> {
    for (i, &v) in qa.iter().enumerate() {
        let (lo, hi) = (model.limits.position_lower[ACTUATED[i]], model.limits.position_upper[ACTUATED[i]]);
        let (name, unit) = (QA_NAMES[i], QA_UNITS[i]);
        if !v.is_finite() {
            return Err(ScenarioError::invalid(
                format!("{field}[{i}]"),
                format!("{name} must be a finite number in [{lo}, {hi}] {unit}, got {v}"),
            ));
        }
        if !(lo..=hi).contains(&v) {
            return Err(ScenarioError::invalid(
                format!("{field}[{i}]"),
                format!("{name} = {v} {unit} is outside the joint limits [{lo}, {hi}] {unit}"),
            ));
        }
    }
    Ok(())
}

fn validate_wall(height: f64) -> Result<(), ScenarioError> {
    let [lo, hi] = WALL_HEIGHT_RANGE;
    if !height.is_finite() || !(lo..=hi).contains(&height) {
        return Err(ScenarioError::invalid(
            "obstacles.height",
            format!("wall height must be a finite number in [{lo}, {hi}] m, got {height}"),
        ));
    }
    Ok(())
}

fn validate_trees(positions: &[[f64; 2]]) -> Result<(), ScenarioError> {
    if positions.len() != TREE_COUNT {
        return Err(ScenarioError::invalid(
            "obstacles.positions",
            format!("expected {TREE_COUNT} trees [[x1, y1], [x2, y2]], got {}", positions.len()),
        ));
    }
    let ([x0, x1], [y0, y1]) = (TREE_AREA_X, TREE_AREA_Y);
    for (i, p) in positions.iter().enumerate() {
        let field = format!("obstacles.positions[{i}]");
        if !p.iter().all(|v| v.is_finite()) {
            return Err(ScenarioError::invalid(
                field,
                format!("tree position must be finite numbers (m), got [{}, {}]", p[0], p[1]),
            ));
        }
        // Truck first: a tree standing on the truck is the clearer message of the two.
        let c = Vector2::new(p[0], p[1]);
        if let Some(b) = TRUCK_BOXES.iter().find(|b| footprint_distance(b, c) < TREE_RADIUS) {
            return Err(ScenarioError::invalid(
                field,
                format!(
                    "tree at [{}, {}] (radius {TREE_RADIUS} m) overlaps the truck's {} footprint",
                    p[0], p[1], b.name
                ),
            ));
        }
        if !(x0..=x1).contains(&p[0]) || !(y0..=y1).contains(&p[1]) {
            return Err(ScenarioError::invalid(
                field,
                format!(
                    "tree centre [{}, {}] is outside the tree area x in [{x0}, {x1}] m, y in [{y0}, {y1}] m",
                    p[0], p[1]
                ),
            ));
        }
    }
    let d = Vector2::from(positions[0]).metric_distance(&Vector2::from(positions[1]));
    if d < 2.0 * TREE_RADIUS {
        return Err(ScenarioError::invalid(
            "obstacles.positions",
            format!(
                "the trees overlap: centre distance {d:.3} m, must be at least {} m (2 x radius)",
                2.0 * TREE_RADIUS
            ),
        ));
    }
    Ok(())
}
