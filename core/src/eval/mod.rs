//! Evaluation of the learned planners against their experts (thesis §4.2, SPEC §6): the
//! metrics as functions of trajectories, a test set's problems with their expert
//! solutions, and the study behind `craneplan eval` and `craneplan sweep`.
//!
//! - [`stats`]: quantiles, medians, the thesis' box-plot statistics, Wilson intervals;
//! - [`metrics`]: collision rate, relative duration, limit violations normalised as in
//!   §4.2.1, goal errors (gripper, per joint, remaining grapple energy);
//! - [`collisions`]: dense collision check with penetration depth and overlap volume;
//! - [`test_set`]: reading a test set (`craneplan generate` shards) and rebuilding the
//!   expert trajectories;
//! - [`per_problem`]: all metrics of one problem's network trajectory, and their CSV;
//! - [`summary`]: the summary over a test set (medians, rates with intervals);
//! - [`study`]: a test set re-planned with a network and measured; the expert re-run;
//! - [`hybrid`]: a hybrid planner against its cold expert on the same problems;
//! - [`report`]: the study's result as one value, rendered as Markdown, CSV and JSON.

pub mod collisions;
pub mod hybrid;
pub mod metrics;
pub mod per_problem;
pub mod report;
pub mod stats;
pub mod study;
pub mod summary;
pub mod test_set;

pub use collisions::{CollisionSummary, collision_summary};
pub use hybrid::{HybridComparison, PlannerTally, StageCount, cold_expert, compare_hybrid};
pub use metrics::{
    GoalErrors, LimitViolations, collision_rate, goal_errors, limit_violations, relative_duration,
};
pub use per_problem::{TrajectoryMetrics, measure, to_csv};
pub use report::{Figure, NetworkFacts, RecordingFacts, Report};
pub use stats::{BoxStats, Z95, mean, median, quantile, wilson_interval};
pub use study::{
    EvaluatedProblem, ExpertRerun, StudyError, evaluate_test_set, example_problems, network_planner,
    planning_problem, rerun_expert,
};
pub use summary::{Exceeded, Summary};
pub use test_set::{ExpertRecord, TestProblem, TestSet, TestSetError};
