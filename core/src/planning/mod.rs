//! Planning as the product offers it: one [`Problem`], one choice of [`Planner`] (the two
//! experts, the two networks and the two hybrids), typed [`PlannerSettings`], one [`plan`] call returning a
//! [`PlanOutcome`], and the [`TrajectoryFile`] it is written as.
//!
//! This layer sits above `planners` (the experts) and `learning` (the networks it runs),
//! and below data generation and evaluation, which plan through it.

pub mod file;
pub mod hybrid;
pub mod planner;
pub mod problem;
pub mod run;

pub use file::{FileValidation, SwingSamples, TRAJECTORY_FORMAT, TrajectoryFile, TrajectoryFileError};
pub use hybrid::{HybridSettings, HybridSource, HybridStage};
pub use planner::Planner;
pub use problem::{Problem, ProblemError};
pub use run::{
    Metrics, NetworkChoice, NetworkSummary, PlanDetails, PlanError, PlanOutcome, PlannerSettings,
    network_for, plan,
};
