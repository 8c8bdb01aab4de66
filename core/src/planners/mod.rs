//! Expert planners (VP-STO, augmented-Lagrangian iLQR as MPC) and what they share: the
//! planning problem, the sampled trajectory they return, goal sampling and the dense
//! validation every returned trajectory goes through.

pub mod goals;
pub mod ilqr;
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
        StopReason { key: "cancelled", detail }
    }
}

/// Why a planner stopped (each planner says which of these applies, with detail).
#[derive(Clone, Debug, PartialEq)]
pub struct StopReason {
    /// Short machine-readable key, e.g. `"converged"`, `"iteration_cap"`, `"step_cap"`.
    pub key: &'static str,
    /// One line for people.
    pub detail: String,
}
