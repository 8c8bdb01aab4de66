//! Robot description: the kinematic tree loaded from URDF plus the planning parameters.
//!
//! [`Model`] is immutable once loaded; per-query scratch lives in
//! [`Data`] so that hot loops allocate nothing.

mod data;
mod params;
mod urdf;

pub use data::Data;
pub use params::{CollisionBodyFile, LimitsFile, ParamsFile};

use crate::spatial::{Inertia, Se3};
use nalgebra::{SVector, Vector3};
use std::path::Path;

/// Number of joint coordinates (q1..q7).
pub const NQ: usize = 7;
/// Number of actuated joints (q1, q2, q3, q4, q7).
pub const NA: usize = 5;
/// Number of DH frames K0..K12.
pub const N_DH_FRAMES: usize = 13;
/// Natural indices of the actuated joints q1, q2, q3, q4, q7.
pub const ACTUATED: [usize; NA] = [0, 1, 2, 3, 6];
/// Natural indices of the non-actuated joints q5, q6.
pub const NON_ACTUATED: [usize; 2] = [4, 5];
/// Names of the joint positions in natural order (messages, plots, recordings).
pub const Q_NAMES: [&str; NQ] = ["q1", "q2", "q3", "q4", "q5", "q6", "q7"];
/// Names of the joint speeds in natural order.
pub const QD_NAMES: [&str; NQ] = ["qd1", "qd2", "qd3", "qd4", "qd5", "qd6", "qd7"];
/// Names of the actuated joint positions `[q1 q2 q3 q4 q7]`.
pub const QA_NAMES: [&str; NA] = ["q1", "q2", "q3", "q4", "q7"];
/// Names of the controls (actuated joint accelerations) `[u1 u2 u3 u4 u7]`.
pub const U_NAMES: [&str; NA] = ["u1", "u2", "u3", "u4", "u7"];

/// Joint positions in natural order (rad, m for q4).
pub type JointVector<T = f64> = SVector<T, NQ>;
/// Actuated joint values `[q1 q2 q3 q4 q7]`.
pub type ActuatedVector<T = f64> = SVector<T, NA>;

/// Kind of a moving joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Prismatic,
}

/// A moving body of the kinematic tree, with the joint that connects it to its parent.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// URDF link name of the body (the link right after the moving joint).
    pub name: String,
    /// URDF joint name.
    pub joint_name: String,
    /// Parent body, `None` for a body whose parent is fixed to the world.
    pub parent: Option<usize>,
    /// Placement of the joint frame in the parent body frame (or world), fixed links folded in.
    pub joint_placement: Se3,
    pub kind: JointKind,
    /// Unit joint axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Natural coordinate (0..7) that drives the joint.
    pub coord: usize,
    /// Joint value = `multiplier * q[coord]` (URDF mimic; 1 otherwise).
    pub multiplier: f64,
    /// Inertia of the body and every link fixed to it, in the body frame.
    pub inertia: Inertia,
}

/// A named frame (every URDF link), fixed to a body or to the world.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub name: String,
    pub body: Option<usize>,
    /// Placement in the body frame (or world), metres.
    pub placement: Se3,
    /// Inertia of this link alone, in the link frame (zero if it has none).
    pub inertia: Inertia,
}

/// Position, velocity and acceleration limits used for planning (control-safe values).
#[derive(Clone, Debug, PartialEq)]
pub struct Limits {
    /// Lower position limits, natural order. For q5 relative to its hanging value if
    /// [`Limits::q5_relative_to_hanging`].
    pub position_lower: JointVector,
    pub position_upper: JointVector,
    pub q5_relative_to_hanging: bool,
    /// Symmetric velocity limits, natural order.
    pub velocity: JointVector,
    /// Symmetric acceleration limits of q1, q2, q3, q4, q7 (the control input).
    pub acceleration: ActuatedVector,
}

impl Limits {
    /// Plumb hanging value of q5 for the given boom angles: `pi/2 - q2 - q3`.
    pub fn q5_hanging(q2: f64, q3: f64) -> f64 {
        std::f64::consts::FRAC_PI_2 - q2 - q3
    }

    /// Actuated joints `[q1 q2 q3 q4 q7]` drawn uniformly inside their position limits
    /// (seeded by the caller's generator, so reproducible).
    pub fn sample_actuated(&self, rng: &mut impl rand::Rng) -> ActuatedVector {
        ActuatedVector::from_fn(|i, _| {
            let k = ACTUATED[i];
            rng.random_range(self.position_lower[k]..self.position_upper[k])
        })
    }

    /// Absolute position bounds for configuration `q` (resolves q5's relative limit).
    pub fn position_bounds(&self, q: &JointVector) -> (JointVector, JointVector) {
        let (mut lo, mut hi) = (self.position_lower, self.position_upper);
        if self.q5_relative_to_hanging {
            let h = Self::q5_hanging(q[1], q[2]);
            lo[4] += h;
            hi[4] += h;
        }
        (lo, hi)
    }
}

/// A crane collision body, resolved against the model's frames.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionBody {
    pub name: String,
    /// Index into [`Model::frames`].
    pub frame: usize,
    pub shape: CollisionShape,
    /// Only relevant when a log is held (left out of default queries).
    pub only_with_log: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub enum CollisionShape {
    /// Box with centre and half extents in the frame, metres.
    Box { center: Vector3<f64>, half_extents: Vector3<f64> },
    /// Cylinder from `from` to `to + q4 * to_per_q4` in the frame, radius in metres.
    Cylinder { from: Vector3<f64>, to: Vector3<f64>, to_per_q4: Vector3<f64>, radius: f64 },
}

/// Errors while loading the robot description.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("cannot read {path}")]
    Io { path: String, source: std::io::Error },
    #[error("invalid URDF: {0}")]
    Urdf(String),
    #[error("invalid crane parameters: {0}")]
    Params(String),
}

/// The crane: kinematic tree, inertias, limits and planning parameters. Immutable.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: String,
    /// Moving bodies in topological order (a parent comes before its children).
    pub bodies: Vec<Body>,
    /// Every URDF link as a frame.
    pub frames: Vec<Frame>,
    /// Indices into `frames` of the DH frames K0..K12.
    pub dh_frames: [usize; N_DH_FRAMES],
    /// Gravity acceleration in the world, m/s² (`[0, 0, -g]`).
    pub gravity: Vector3<f64>,
    /// Sampling time Ts of (4.10), seconds.
    pub sampling_time: f64,
    /// Viscous friction per joint, natural order.
    pub viscous_friction: JointVector,
    pub limits: Limits,
    /// Actuated part of the start configuration `[q1 q2 q3 q4 q7]`; the full one, grapple
    /// hanging, is [`kinematics::start_configuration`](crate::kinematics::start_configuration).
    pub start_qa: ActuatedVector,
    pub collision_bodies: Vec<CollisionBody>,
}

/// The shipped crane description, embedded so that it also works without a file system (web).
pub const DEFAULT_URDF: &str = include_str!("../../../assets/crane/crane.urdf");
pub const DEFAULT_PARAMS: &str = include_str!("../../../assets/crane/crane.toml");

impl Model {
    /// The shipped crane (`assets/crane/`).
    pub fn default_crane() -> Model {
        Self::from_strings(DEFAULT_URDF, DEFAULT_PARAMS)
            .expect("the shipped crane description is valid (tested)")
    }

    /// Load `crane.toml`; its `urdf` entry is resolved relative to the TOML's folder.
    pub fn from_params_file(path: &Path) -> Result<Model, ModelError> {
        let read = |p: &Path| {
            std::fs::read_to_string(p)
                .map_err(|source| ModelError::Io { path: p.display().to_string(), source })
        };
        let params_text = read(path)?;
        let params: ParamsFile = toml::from_str(&params_text)
            .map_err(|e| ModelError::Params(format!("{}: {e}", path.display())))?;
        let urdf_path = path.parent().unwrap_or(Path::new(".")).join(&params.urdf);
        let urdf_text = read(&urdf_path)?;
        Self::build(&urdf_text, params)
    }

    /// Build from URDF text and `crane.toml` text.
    pub fn from_strings(urdf: &str, params_toml: &str) -> Result<Model, ModelError> {
        let params: ParamsFile =
            toml::from_str(params_toml).map_err(|e| ModelError::Params(e.to_string()))?;
        Self::build(urdf, params)
    }

    fn build(urdf_text: &str, params: ParamsFile) -> Result<Model, ModelError> {
        let robot = urdf_rs::read_from_string(urdf_text).map_err(|e| ModelError::Urdf(e.to_string()))?;
        urdf::build_model(&robot, &params)
    }

    /// Index of a frame (URDF link) by name.
    pub fn frame_id(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name == name)
    }

    /// Indices of the moving bodies that are moved by `coord` (the body driven by it and
    /// all its descendants).
    pub fn bodies_moved_by(&self, coord: usize) -> Vec<usize> {
        let mut moved = vec![false; self.bodies.len()];
        for (i, b) in self.bodies.iter().enumerate() {
            moved[i] = b.coord == coord || b.parent.is_some_and(|p| moved[p]);
        }
        (0..self.bodies.len()).filter(|&i| moved[i]).collect()
    }
}

/// Split a configuration into its actuated part `[q1 q2 q3 q4 q7]`.
pub fn actuated_part<T: nalgebra::Scalar + Copy>(q: &JointVector<T>) -> ActuatedVector<T> {
    ActuatedVector::from_fn(|i, _| q[ACTUATED[i]])
}

/// Assemble a configuration from actuated values and q5, q6.
pub fn assemble<T: nalgebra::Scalar + Copy>(qa: &ActuatedVector<T>, q5: T, q6: T) -> JointVector<T> {
    JointVector::from_column_slice(&[qa[0], qa[1], qa[2], qa[3], q5, q6, qa[4]])
}
