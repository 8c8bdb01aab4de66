//! Expert planners (VP-STO, augmented-Lagrangian iLQR as MPC) and what they share: the
//! planning problem, the sampled trajectory they return, goal sampling and the dense
//! validation every returned trajectory goes through.

pub mod goals;
pub mod ilqr;
pub mod settle_bound;
pub mod swing;
pub mod validation;
pub mod vpsto;

pub use crate::trajectory::Trajectory;
use std::sync::atomic::{AtomicBool, Ordering};

/// Hooks into a running planner: a cancel flag it polls (once per CMA-ES generation and
/// per MPC step) and a progress callback (an estimated fraction in [0, 1]). The default
/// has neither.
#[derive(Clone, Copy, Default)]
pub struct RunControl<'a> {
    pub cancel: Option<&'a AtomicBool>,
    pub progress: Option<&'a (dyn Fn(f64) + Sync)>,
}

impl std::fmt::Debug for RunControl<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunControl").field("cancelled", &self.cancelled()).finish_non_exhaustive()
    }
}

impl RunControl<'_> {
    /// Has the caller asked the planner to stop?
    pub fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }

    pub fn report(&self, fraction: f64) {
        if let Some(p) = self.progress {
            p(fraction.clamp(0.0, 1.0));
        }
    }

    /// The stop reason of a cancelled run.
    pub fn cancelled_reason(detail: String) -> StopReason {
        StopReason::new(StopKind::Cancelled, detail)
    }
}

/// Why a planner stopped: what kind of stop, and one line for people.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct StopReason {
    pub kind: StopKind,
    /// One line for people, e.g. "within tolerance after 212 steps".
    pub detail: String,
}

impl StopReason {
    pub fn new(kind: StopKind, detail: impl Into<String>) -> Self {
        StopReason { kind, detail: detail.into() }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({})", self.kind.key(), self.detail)
    }
}

/// Every way a planner run can end. The serialised names (`key`) are the trajectory
/// file's `stop_reason` values (docs/TRAJECTORY_FORMAT.md).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
pub enum StopKind {
    /// Converged by the planner's own criterion (VP-STO: cost stalled with a
    /// collision-free best; iLQR: constraints and cost within tolerance).
    #[serde(rename = "converged")]
    Converged,
    /// The generation (CMA-ES) or iteration (iLQR) cap was reached.
    #[serde(rename = "iteration_cap")]
    IterationCap,
    /// CMA-ES: function values of recent generations within `tol_fun`.
    #[serde(rename = "tolfun")]
    TolFun,
    /// CMA-ES: the best value stopped improving over the history window.
    #[serde(rename = "tolfunhist")]
    TolFunHist,
    /// CMA-ES: search steps below `tol_x`.
    #[serde(rename = "tolx")]
    TolX,
    /// iLQR: the cap on outer (dual) iterations was reached.
    #[serde(rename = "outer_cap")]
    OuterCap,
    /// iLQR: no step decreased the cost.
    #[serde(rename = "stalled")]
    Stalled,
    /// MPC or control net: the goal tolerance holds.
    #[serde(rename = "goal_reached")]
    GoalReached,
    /// MPC or control net: the step cap was reached without reaching the goal.
    #[serde(rename = "step_cap")]
    StepCap,
    /// Control net: stopped after a given number of steps (the thesis' evaluation).
    #[serde(rename = "step_count")]
    StepCount,
    /// A network's one-shot plan (via-point net).
    #[serde(rename = "network")]
    Network,
    /// Control net: it gave a non-finite control; the trajectory ends before it.
    #[serde(rename = "non_finite_control")]
    NonFiniteControl,
    /// Control net: the state left the region a crane can be in; the trajectory ends at
    /// the last state inside it.
    #[serde(rename = "left_limits")]
    LeftLimits,
    /// The caller cancelled the run; the best result so far is returned.
    #[serde(rename = "cancelled")]
    Cancelled,
}

impl StopKind {
    pub const ALL: [StopKind; 14] = [
        StopKind::Converged,
        StopKind::IterationCap,
        StopKind::TolFun,
        StopKind::TolFunHist,
        StopKind::TolX,
        StopKind::OuterCap,
        StopKind::Stalled,
        StopKind::GoalReached,
        StopKind::StepCap,
        StopKind::StepCount,
        StopKind::Network,
        StopKind::NonFiniteControl,
        StopKind::LeftLimits,
        StopKind::Cancelled,
    ];

    /// Machine-readable name, as serialised.
    pub fn key(self) -> &'static str {
        match self {
            StopKind::Converged => "converged",
            StopKind::IterationCap => "iteration_cap",
            StopKind::TolFun => "tolfun",
            StopKind::TolFunHist => "tolfunhist",
            StopKind::TolX => "tolx",
            StopKind::OuterCap => "outer_cap",
            StopKind::Stalled => "stalled",
            StopKind::GoalReached => "goal_reached",
            StopKind::StepCap => "step_cap",
            StopKind::StepCount => "step_count",
            StopKind::Network => "network",
            StopKind::NonFiniteControl => "non_finite_control",
            StopKind::LeftLimits => "left_limits",
            StopKind::Cancelled => "cancelled",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::StopKind;

    #[test]
    fn stop_kind_keys_are_their_serialised_names() {
        for k in StopKind::ALL {
            assert_eq!(serde_json::to_string(&k).unwrap(), format!("\"{}\"", k.key()));
            let back: StopKind = serde_json::from_str(&format!("\"{}\"", k.key())).unwrap();
            assert_eq!(back, k);
        }
    }
}
