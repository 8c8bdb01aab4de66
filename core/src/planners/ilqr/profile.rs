//! Where an AL-iLQR solve spends its time: wall seconds per phase, summed over the calls of
//! one solver (its initial solves, re-solves and MPC shifts), and counters.

/// Time per phase of [`super::AlIlqr`], summed since the solver was made.
///
/// `linearize_s`, `backward_s`, `forward_s` and `shift_s` are wall times of disjoint
/// phases; the linearisation runs on all cores, so its work is also given as CPU time
/// summed over the threads, split into the dynamics Jacobians and the constraint rows
/// with gradients.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IlqrProfile {
    /// iLQR iterations (backward pass and line search), accepted or not.
    pub iterations: usize,
    /// Full-horizon linearisations (one per accepted iterate and per initialisation).
    pub linearizations: usize,
    /// Stages whose dynamics were linearised (all linearisations and shifts).
    pub stages_linearized: usize,
    /// Wall time of the full-horizon linearisations, s.
    pub linearize_s: f64,
    /// CPU time of the dynamics Jacobians inside them, summed over threads, s.
    pub dynamics_cpu_s: f64,
    /// CPU time of the constraint rows with gradients inside them, summed over threads, s.
    pub constraints_cpu_s: f64,
    /// Backward passes (stage expansions, Riccati recursion, retries with a larger ρ), s.
    pub backward_s: f64,
    /// Line searches: candidate rollouts with their constraint values and AL costs, s.
    pub forward_s: f64,
    /// Candidate rollouts of the line searches.
    pub forward_rollouts: usize,
    /// Stages those rollouts computed (a rollout stops early once its candidate is
    /// provably rejected).
    pub forward_stages: usize,
    /// Receding-horizon shifts (rollout or reuse, relinearisation of the new stages), s.
    pub shift_s: f64,
}

impl IlqrProfile {
    /// Sum of the phase wall times, s.
    pub fn total_s(&self) -> f64 {
        self.linearize_s + self.backward_s + self.forward_s + self.shift_s
    }

    /// Mean wall time of one iLQR iteration (backward pass, line search and the
    /// linearisation of the accepted iterate; the linearisations of the initialisations
    /// are counted in too), s; NaN without iterations.
    pub fn per_iteration_s(&self) -> f64 {
        (self.linearize_s + self.backward_s + self.forward_s) / self.iterations as f64
    }
}
