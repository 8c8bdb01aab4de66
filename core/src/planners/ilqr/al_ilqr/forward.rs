//! One AL-iLQR iteration: backward pass with regularisation, backtracking line search over
//! candidate rollouts (with the tunnelling guard), relinearisation of an accepted iterate.

use super::{AlIlqr, Step};
use crate::dynamics::{State, step};
use crate::model::ActuatedVector;
use web_time::Instant;

impl AlIlqr<'_> {
    /// One iLQR iteration: backward pass (raising ρ until Q_uu + ρI is positive definite),
    /// backtracking forward pass, and on acceptance relinearisation — unless `good_enough`
    /// holds for the accepted iterate (its states, its largest constraint value): then
    /// [`Step::GoodEnough`], the linearisation left out of date (remade by whoever needs
    /// it next, see [`AlIlqr::ensure_linearized`]).
    pub(super) fn iterate(&mut self, good_enough: &mut dyn FnMut(&[State], f64) -> bool) -> Step {
        let s = self.settings;
        self.profile.iterations += 1;
        let t0 = Instant::now();
        let backward = loop {
            match self.backward() {
                Some(dv) => break Some(dv),
                None => {
                    self.rho *= s.regularization_factor;
                    if self.rho > s.regularization_max {
                        self.rho = s.regularization_max;
                        break None;
                    }
                }
            }
        };
        self.profile.backward_s += t0.elapsed().as_secs_f64();
        let Some((dv1, dv2)) = backward else { return Step::Failed };
        let t0 = Instant::now();
        let old = self.al_cost_current();
        self.lower_bounds();
        // A candidate whose cost provably exceeds `old` is rejected whatever its exact
        // value; the slack covers the rounding of the partial sums, so the decisions are
        // those of complete rollouts.
        let bound = old + 1e-9 * (old.abs() + self.lower_rest[0].abs());
        self.profile.forward_s += t0.elapsed().as_secs_f64();
        let mut alpha = 1.0;
        for _ in 0..s.line_search_steps {
            let expected = -(alpha * dv1 + alpha * alpha * dv2);
            let t0 = Instant::now();
            let new = self.forward(alpha, bound);
            self.profile.forward_s += t0.elapsed().as_secs_f64();
            self.profile.forward_rollouts += 1;
            if new.is_finite() && new < old && (old - new) >= s.armijo * expected.max(0.0) {
                std::mem::swap(&mut self.xs, &mut self.cand_x);
                std::mem::swap(&mut self.us, &mut self.cand_u);
                let max_step = self.ff.iter().fold(0.0f64, |m, d| m.max(d.amax())) * alpha;
                if good_enough(&self.xs, self.cand_violation) {
                    self.stale = true;
                    self.unlinearized_violation = Some(self.cand_violation);
                    return Step::GoodEnough { violation: self.cand_violation };
                }
                self.linearize_all();
                let new = self.al_cost_current();
                self.rho = (self.rho / s.regularization_factor).max(s.regularization_min);
                return Step::Accepted { old, new, max_step };
            }
            alpha *= 0.5;
        }
        self.rho *= s.regularization_factor;
        if self.rho > s.regularization_max {
            self.rho = s.regularization_max;
            return Step::Failed;
        }
        Step::Rejected
    }

    /// `lower_rest[k]`, a lower bound of stages k..=N's AL cost for any trajectory: stage
    /// costs are ≥ 0, a row's term `λ c + ½ I_μ c²` is ≥ 0 where λ = 0 and ≥ −λ²/(2μ)
    /// where λ > 0.
    fn lower_bounds(&mut self) {
        let n = self.settings.horizon;
        self.lower_rest.clear();
        self.lower_rest.resize(n + 2, 0.0);
        for k in (0..=n).rev() {
            let stage: f64 = self.lambda[k]
                .iter()
                .zip(&self.mu[k])
                .filter(|(l, _)| **l > 0.0)
                .map(|(l, m)| -l * l / (2.0 * m))
                .sum();
            self.lower_rest[k] = self.lower_rest[k + 1] + stage;
        }
    }

    /// Roll out `u = ū + α d + K (x − x̄)` into the candidate buffers (and its largest
    /// constraint value max(c, 0) into `cand_violation`); returns its AL cost, or ∞ once the stages so far plus [`Self::lower_bounds`] of the rest exceed `bound`
    /// (the candidate cannot be accepted then: its cost would be above `bound`).
    fn forward(&mut self, alpha: f64, bound: f64) -> f64 {
        let n = self.settings.horizon;
        self.cand_x.resize(n + 1, State::zeros());
        self.cand_u.resize(n, ActuatedVector::zeros());
        self.cand_x[0] = self.xs[0];
        let mut total = 0.0;
        self.cand_violation = 0.0;
        let mut values = std::mem::take(&mut self.scratch_values);
        let nc = self.constraints.num_collision();
        for k in 0..=n {
            self.profile.forward_stages += 1;
            let x = self.cand_x[k];
            if k < n {
                let u = self.us[k] + self.ff[k] * alpha + self.gains[k] * (x - self.xs[k]);
                self.cand_u[k] = u;
                self.cand_x[k + 1] = step(self.model, &mut self.data, &x, &u);
            }
            let u = self.cand_u.get(k).copied().unwrap_or_else(ActuatedVector::zeros);
            // For k < N the step just ran the kinematics of x_k on `self.data`.
            let fk = (k < n).then_some(&self.data);
            self.constraints.stage_values(self.model, fk, k, n, &x, &u, &self.lambda[k], &mut values);
            if k > 0 {
                // Tunnelling guard: a step that pushes a body deep into an obstacle it
                // was not already inside is rejected (the penetration normal of a thin
                // obstacle would then point through it, not back out).
                let guard = self.settings.max_penetration_increase;
                for (&new, old) in values[..nc].iter().zip(&self.rows[k][..nc]) {
                    if new > guard && new > old.value.max(0.0) + guard {
                        total = f64::INFINITY;
                    }
                }
            }
            self.cand_violation = values.iter().fold(self.cand_violation, |m, &c| m.max(c));
            total += self.stage_cost(k, &x, &u) + self.al_terms_of(k, values.iter().copied());
            if !total.is_finite() || total + self.lower_rest[k + 1] > bound {
                total = f64::INFINITY;
                break;
            }
        }
        self.scratch_values = values;
        total
    }
}
