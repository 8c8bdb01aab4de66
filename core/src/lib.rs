//! craneplan core: a hydraulic timber crane on a truck — its model, kinematics, dynamics,
//! scene and collision queries — the foundation of the expert planners (VP-STO, iLQR/MPC)
//! and the learned planners built on them.
//!
//! Units are SI throughout (m, rad, s, kg); positions are in the world frame unless a
//! doc comment says otherwise. Joint vectors are in natural order `q1..q7`.

pub mod collision;
pub mod dynamics;
pub mod eval;
pub mod generate;
pub mod io;
pub mod kinematics;
pub mod learning;
pub mod model;
pub mod par;
pub mod planners;
pub mod planning;
pub mod scene;
pub mod spatial;
pub mod trajectory;

pub use model::{Data, Model};

/// Code version recorded in data sets and models: the crate version plus the git
/// revision when built from a checkout (`build.rs`).
pub const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "+", env!("CRANEPLAN_GIT_REV"));
