//! The crane parameters that URDF cannot hold (`assets/crane/crane.toml`).

use serde::Deserialize;

/// Parsed `crane.toml`. Joint arrays are in natural order q1..q7.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamsFile {
    pub urdf: String,
    pub sampling_time: f64,
    pub gravity: f64,
    pub joints: [String; 7],
    pub actuated: [bool; 7],
    pub viscous_friction: [f64; 7],
    pub start_qa: [f64; 5],
    pub limits: LimitsFile,
    pub collision: std::collections::BTreeMap<String, CollisionBodyFile>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsFile {
    pub position_lower: [f64; 7],
    pub position_upper: [f64; 7],
    pub q5_relative_to_hanging: bool,
    pub velocity: [f64; 7],
    pub acceleration: [f64; 5],
}

/// One collision body of the crane, in a named DH frame.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum CollisionBodyFile {
    Box {
        frame: String,
        center: [f64; 3],
        half_extents: [f64; 3],
        #[serde(default)]
        only_with_log: bool,
    },
    Cylinder {
        frame: String,
        from: [f64; 3],
        to: [f64; 3],
        #[serde(default)]
        to_per_q4: [f64; 3],
        radius: f64,
        #[serde(default)]
        only_with_log: bool,
    },
}
