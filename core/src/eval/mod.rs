//! Evaluation of the learned planners against their experts (thesis §4.2, SPEC §6): the
//! metrics as functions of trajectories, a test set's problems with their expert
//! solutions, and the per-trajectory record and summary behind `craneplan eval`.
//!
//! - [`stats`]: quantiles, medians, the thesis' box-plot statistics;
//! - [`metrics`]: collision rate, relative duration, limit violations normalised as in
//!   §4.2.1, goal errors (gripper, per joint, remaining grapple energy);
//! - [`collisions`]: dense collision check with penetration depth and overlap volume;
//! - [`test_set`]: reading a test set (`craneplan generate` shards) and rebuilding the
//!   expert trajectories;
//! - [`record`]: one trajectory's metrics, CSV, and the summary of a test set.

pub mod collisions;
pub mod metrics;
pub mod record;
pub mod stats;
pub mod test_set;

pub use collisions::{CollisionSummary, collision_summary};
pub use metrics::{
    GoalErrors, LimitViolations, collision_rate, goal_errors, limit_violations, relative_duration,
};
pub use record::{Summary, TrajectoryMetrics, evaluate, to_csv};
pub use stats::{BoxStats, mean, median, quantile};
pub use test_set::{ExpertRecord, TestProblem, TestSet, TestSetError};
