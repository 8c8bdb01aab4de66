//! Expert planners (VP-STO, augmented-Lagrangian iLQR as MPC) and what they share: the
//! planning problem, the sampled trajectory they return, goal sampling and the dense
//! validation every returned trajectory goes through.

pub mod goals;
pub mod ilqr;
pub mod validation;
pub mod vpsto;

use crate::model::{ActuatedVector, JointVector};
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

/// A trajectory of all 7 joints sampled at a fixed step from `t = 0`.
///
/// Between samples the motion is taken as constant-acceleration (exactly what the
/// discrete dynamics (4.10) assume), so [`Trajectory::sample`] is exact for iLQR output
/// and accurate to O(dt²) for densely sampled splines.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// Sampling step, s.
    pub dt: f64,
    /// Joint positions per sample, natural order (rad, m).
    pub q: Vec<JointVector>,
    /// Joint velocities per sample (rad/s, m/s).
    pub qd: Vec<JointVector>,
    /// Controls u = accelerations of q1, q2, q3, q4, q7 per step (rad/s², m/s²), one fewer
    /// than samples; `None` for planners that do not output controls (VP-STO).
    pub u: Option<Vec<ActuatedVector>>,
}

impl Trajectory {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.q.len()
    }

    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }

    /// Duration, s (time of the last sample).
    pub fn duration(&self) -> f64 {
        self.len().saturating_sub(1) as f64 * self.dt
    }

    /// Sample times, s.
    pub fn times(&self) -> Vec<f64> {
        (0..self.len()).map(|k| k as f64 * self.dt).collect()
    }

    /// Position and velocity at time `t` (clamped to the trajectory), constant
    /// acceleration between samples.
    pub fn sample(&self, t: f64) -> (JointVector, JointVector) {
        assert!(!self.is_empty(), "sampling an empty trajectory");
        let last = self.len() - 1;
        let s = (t / self.dt).clamp(0.0, last as f64);
        if last == 0 || s >= last as f64 {
            return (self.q[last], self.qd[last]);
        }
        let k = s.floor() as usize;
        let tau = (s - k as f64) * self.dt;
        let a = (self.qd[k + 1] - self.qd[k]) / self.dt;
        (self.q[k] + self.qd[k] * tau + a * (0.5 * tau * tau), self.qd[k] + a * tau)
    }

    /// Normalised grapple energy at the last sample (0 = at rest, 1 = at rest 90° off
    /// equilibrium; 0 for an empty trajectory).
    pub fn final_energy(&self, model: &crate::Model) -> f64 {
        match (self.q.last(), self.qd.last()) {
            (Some(q), Some(qd)) => {
                crate::dynamics::grapple_energy(model, &mut crate::Data::new(model), q, qd).normalized
            }
            _ => 0.0,
        }
    }

    /// Acceleration on the interval starting at sample `k`.
    pub fn acceleration(&self, k: usize) -> JointVector {
        (self.qd[k + 1] - self.qd[k]) / self.dt
    }
}

/// Why a planner stopped: what kind of stop, and one line for people.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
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
    /// The caller cancelled the run; the best result so far is returned.
    #[serde(rename = "cancelled")]
    Cancelled,
}

impl StopKind {
    pub const ALL: [StopKind; 12] = [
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
