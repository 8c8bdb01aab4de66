//! iLQR on the augmented Lagrangian (thesis eq. 2.6), with the dual and penalty updates of
//! ALTRO (Howell, Jackson, Manchester 2019):
//!
//! * stage cost `ℓ_k = ½ e_xᵀ Q e_x + ½ uᵀ R u`, terminal `½ e_xᵀ Q_N e_x` (Table 4.3,
//!   state order `[q1..q7, q̇1..q̇7]`, `u_d = 0`, `L_xu = 0`);
//! * augmented term per row `λ c + ½ I_μ c²` where `I_μ = 0` for an inactive row
//!   (`c < 0` and `λ = 0`), else `μ`;
//! * inner loop: iLQR (Gauss–Newton constraint Hessians `μ ∇c ∇cᵀ`), control-Hessian
//!   regularisation `ρ I` increased on a failed Cholesky or a failed line search,
//!   backtracking line search with an Armijo-type acceptance on the expected decrease;
//! * outer loop: `λ ← max(0, λ + μ c)`, `μ ← min(φ μ, μ_max)`, until the largest violation
//!   is below the tolerance.

//!
//! The passes live in submodules: [`stages`] (linearisation of the horizon on all cores),
//! [`backward`] (stage expansions and the Riccati recursion), [`forward`] (line search).

mod backward;
mod forward;
mod stages;

use super::constraints::{ConstraintRow, ConstraintSettings, Constraints};
use super::profile::IlqrProfile;
use super::{ControlMatrix, StateMatrix, linearize};
use crate::dynamics::{NX, State, state_at_rest, step};
use crate::kinematics::hanging_configuration;
use crate::model::{ActuatedVector, Data, Model, NA};
use crate::planners::{StopKind, StopReason};
use crate::scene::Scene;
use nalgebra::SMatrix;
use stages::Worker;
use web_time::Instant;

type Gain = SMatrix<f64, NA, NX>;

/// Diagonal cost weights.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct CostWeights {
    /// Diagonal of `L_xx,k`.
    pub state: State,
    /// Diagonal of `L_xx,N`.
    pub terminal: State,
    /// Diagonal of `L_uu,k`.
    pub control: ActuatedVector,
}

impl CostWeights {
    /// Table 4.3 in natural state order: 0.1 on the 7 positions, 1e-5 on q̇1..q̇4 and q̇7,
    /// 1e-2 on q̇5, q̇6; terminal 10·I; R = 0.1·I.
    pub fn table_4_3() -> Self {
        let mut state = State::from_element(1e-5);
        for i in 0..7 {
            state[i] = 0.1;
        }
        state[7 + 4] = 1e-2;
        state[7 + 5] = 1e-2;
        CostWeights { state, terminal: State::from_element(10.0), control: ActuatedVector::from_element(0.1) }
    }
}

impl Default for CostWeights {
    fn default() -> Self {
        Self::table_4_3()
    }
}

/// Solver settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(default)]
pub struct IlqrSettings {
    /// Horizon N (controls), steps of `model.sampling_time`.
    pub horizon: usize,
    /// Cap on inner iLQR iterations per outer (dual) iteration.
    pub max_inner: usize,
    /// Cap on outer iterations.
    pub max_outer: usize,
    /// Cap on all iLQR iterations of one solve.
    pub max_iterations: usize,
    /// Inner loop stops when the relative AL-cost decrease is below this.
    pub cost_tolerance: f64,
    /// Converged when every constraint value is below this (m, rad, rad/s, …).
    pub constraint_tolerance: f64,
    pub penalty_initial: f64,
    /// φ of the penalty update μ ← φ μ.
    pub penalty_scale: f64,
    pub penalty_max: f64,
    /// Cap on the multipliers (ALTRO's `dual_max`).
    pub dual_max: f64,
    pub regularization_initial: f64,
    pub regularization_min: f64,
    pub regularization_max: f64,
    pub regularization_factor: f64,
    /// Backtracking steps α = 1, ½, ¼, …
    pub line_search_steps: usize,
    /// Accept a step when the actual decrease ≥ this × the expected decrease.
    pub armijo: f64,
    pub constraints: ConstraintSettings,
    /// Forward-pass guard against tunnelling through thin obstacles: reject a step in
    /// which a collision row grows by more than this beyond max(old, 0) to above it, m.
    pub max_penetration_increase: f64,
}

impl Default for IlqrSettings {
    fn default() -> Self {
        IlqrSettings {
            horizon: 80,
            max_inner: 30,
            max_outer: 12,
            max_iterations: 150,
            cost_tolerance: 1e-4,
            constraint_tolerance: 1e-3,
            penalty_initial: 100.0,
            penalty_scale: 10.0,
            penalty_max: 1e8,
            dual_max: 1e4,
            regularization_initial: 1e-6,
            regularization_min: 1e-8,
            regularization_max: 1e8,
            regularization_factor: 10.0,
            line_search_steps: 10,
            armijo: 1e-4,
            constraints: ConstraintSettings::default(),
            max_penetration_increase: 0.03,
        }
    }
}

/// What one solve did.
#[derive(Clone, Debug, PartialEq)]
pub struct SolveReport {
    /// iLQR iterations (backward + forward pass), accepted or not.
    pub iterations: usize,
    pub outer_iterations: usize,
    /// Objective (2.3) without the constraint terms at the final iterate.
    pub cost: f64,
    /// Largest constraint value max(c, 0) at the final iterate.
    pub max_violation: f64,
    /// Augmented-Lagrangian cost after each accepted iterate, one list per outer iteration
    /// (its first entry is the cost at the start of that outer iteration).
    pub inner_costs: Vec<Vec<f64>>,
    pub stop: StopReason,
}

/// Outcome of one iLQR iteration.
enum Step {
    Accepted {
        old: f64,
        new: f64,
        max_step: f64,
    },
    /// Accepted, and the caller's `good_enough` holds for the new iterate.
    GoodEnough {
        violation: f64,
    },
    Rejected,
    Failed,
}

/// The AL-iLQR solver for one model, scene and goal; keeps its trajectory, multipliers
/// and linearisation between calls (warm start).
#[derive(Debug)]
pub struct AlIlqr<'m> {
    model: &'m Model,
    pub settings: IlqrSettings,
    pub weights: CostWeights,
    constraints: Constraints,
    data: Data,
    /// Per-thread scratch of the horizon's linearisation.
    workers: Vec<std::sync::Mutex<Worker>>,
    goal: State,
    /// States x_0..x_N of the current iterate.
    pub xs: Vec<State>,
    /// Controls u_0..u_{N-1} of the current iterate.
    pub us: Vec<ActuatedVector>,
    lambda: Vec<Vec<f64>>,
    mu: Vec<Vec<f64>>,
    /// `∂x_{k+1}/∂x_k`, `∂x_{k+1}/∂u_k` for k < N (entry N unused).
    a: Vec<StateMatrix>,
    b: Vec<ControlMatrix>,
    /// Constraint rows with gradients of stages 0..=N along the iterate.
    rows: Vec<Vec<ConstraintRow>>,
    gains: Vec<Gain>,
    ff: Vec<ActuatedVector>,
    rho: f64,
    cand_x: Vec<State>,
    cand_u: Vec<ActuatedVector>,
    /// Largest constraint value max(c, 0) of the last candidate rolled out.
    cand_violation: f64,
    /// The largest constraint value of an iterate accepted without relinearisation (a
    /// [`Step::GoodEnough`]), until the next linearisation.
    unlinearized_violation: Option<f64>,
    /// The linearisation (`a`, `b`, `rows`) is out of date after [`Self::shift_deferred`].
    stale: bool,
    /// Row values of one candidate stage (line search).
    scratch_values: Vec<f64>,
    /// `lower_rest[k]`: lower bound of the AL cost of stages k..=N whatever the
    /// trajectory (line search cut-off).
    lower_rest: Vec<f64>,
    /// Time per phase since the solver was made.
    pub profile: IlqrProfile,
}

impl<'m> AlIlqr<'m> {
    /// Solver towards the goal `[q1 q2 q3 q4 q7]` at rest with q5, q6 at their hanging
    /// equilibrium (`x_d` of Table 4.3).
    pub fn new(model: &'m Model, scene: &Scene, goal_qa: &ActuatedVector, settings: IlqrSettings) -> Self {
        let goal = state_at_rest(&hanging_configuration(model, goal_qa));
        let constraints = Constraints::new(model, scene, settings.constraints);
        AlIlqr {
            model,
            settings,
            weights: CostWeights::table_4_3(),
            workers: stages::workers(model, &constraints),
            constraints,
            data: Data::new(model),
            goal,
            xs: Vec::new(),
            us: Vec::new(),
            lambda: Vec::new(),
            mu: Vec::new(),
            a: Vec::new(),
            b: Vec::new(),
            rows: Vec::new(),
            gains: Vec::new(),
            ff: Vec::new(),
            rho: settings.regularization_initial,
            cand_x: Vec::new(),
            cand_u: Vec::new(),
            cand_violation: 0.0,
            unlinearized_violation: None,
            stale: false,
            scratch_values: Vec::new(),
            lower_rest: Vec::new(),
            profile: IlqrProfile::default(),
        }
    }

    /// Desired state `x_d`.
    pub fn goal(&self) -> &State {
        &self.goal
    }

    /// Start from `x0` with the control guess `us` (length = horizon): rolls out, resets
    /// multipliers (λ = 0, μ = μ₀) and linearises.
    pub fn initialize(&mut self, x0: &State, us: Vec<ActuatedVector>) {
        let n = self.settings.horizon;
        assert_eq!(us.len(), n, "control guess must have horizon length");
        self.us = us;
        self.xs = rollout(self.model, &mut self.data, x0, &self.us);
        // Row buffers of a previous start are kept (their rows are rewritten in place); new
        // ones get the capacity of a full stage at once instead of growing row by row.
        let full = self.constraints.num_state() + Constraints::num_control();
        self.rows.resize_with(n + 1, Vec::new);
        for rows in &mut self.rows {
            rows.clear();
            rows.reserve(full);
        }
        self.lambda.clear();
        self.stale = false;
        self.linearize_all();
        self.lambda = self.rows.iter().map(|r| vec![0.0; r.len()]).collect();
        self.mu = self.rows.iter().map(|r| vec![self.settings.penalty_initial; r.len()]).collect();
        self.rho = self.settings.regularization_initial;
    }

    /// Receding-horizon shift after the first control was applied and the plant reached
    /// `x0`: controls, multipliers and the linearisation move one stage forward, the last
    /// control is set to zero. Where `x0` equals the predicted `x_1` (an exact model),
    /// the shifted trajectory is the old one and only the new last stages are linearised.
    pub fn shift(&mut self, x0: &State) {
        self.shift_with(x0, false);
    }

    /// [`Self::shift`] without relinearising: the trajectory, controls and multipliers
    /// move as there, the dynamics Jacobians and constraint rows are marked out of date and
    /// remade by the next solve (or [`Self::ensure_linearized`]). For an MPC that will not
    /// re-solve again (its plan already reaches the goal) the linearisation of the new
    /// stages would be thrown away. Until then the constraint values
    /// ([`Self::max_violation`], [`Self::worst_constraint`]) are those before the shift.
    pub fn shift_deferred(&mut self, x0: &State) {
        self.shift_with(x0, true);
    }

    /// Remake the linearisation if a [`Self::shift_deferred`] left it out of date.
    pub fn ensure_linearized(&mut self) {
        if self.stale {
            self.stale = false;
            self.linearize_all();
        }
    }

    fn shift_with(&mut self, x0: &State, defer: bool) {
        let t0 = Instant::now();
        let n = self.settings.horizon;
        self.us.rotate_left(1);
        self.us[n - 1] = ActuatedVector::zeros();
        // The plant applied u_0 unchanged (bit for bit the predicted x_1): the rollout of
        // the shifted controls is the old one from x_1 on, so only its new last state is
        // computed. Otherwise roll out and compare with the prediction.
        let same = if bits_equal(x0, &self.xs[1]) {
            self.xs.rotate_left(1);
            self.xs[n] = step(self.model, &mut self.data, &self.xs[n - 1], &self.us[n - 1]);
            true
        } else {
            let predicted: Vec<State> = self.xs[1..].to_vec();
            self.xs = rollout(self.model, &mut self.data, x0, &self.us);
            predicted[..n].iter().zip(&self.xs[..n]).all(|(p, x)| (p - x).amax() <= 1e-12)
        };
        let nc = Constraints::num_control();
        // Multipliers: stage k ← stage k+1; stage 0 keeps only the control part.
        self.lambda.rotate_left(1);
        self.mu.rotate_left(1);
        let l0 = self.lambda[0].len();
        self.lambda[0].drain(..l0 - nc);
        self.mu[0].drain(..l0 - nc);
        // New stage N-1 (old terminal, state rows only) gets control rows; new stage N
        // starts like the old terminal stage.
        // (After the rotation the old terminal stage sits at n − 1, the old stage 0 at n.)
        let [.., before, last] = &mut self.lambda[..] else { unreachable!("horizon ≥ 1") };
        last.clear();
        last.resize(before.len(), 0.0);
        before.extend(std::iter::repeat_n(0.0, nc));
        let [.., before, last] = &mut self.mu[..] else { unreachable!("horizon ≥ 1") };
        last.clear();
        last.extend_from_slice(before);
        before.extend(std::iter::repeat_n(self.settings.penalty_initial, nc));
        if defer || self.stale {
            self.stale = true;
            self.profile.shift_s += t0.elapsed().as_secs_f64();
        } else if same {
            self.a.rotate_left(1);
            self.b.rotate_left(1);
            self.rows.rotate_left(1);
            let w = self.workers[0].get_mut().unwrap_or_else(|e| e.into_inner());
            let (_, a, b) = linearize(self.model, &mut w.scratch, &self.xs[n - 1], &self.us[n - 1]);
            self.a[n - 1] = a;
            self.b[n - 1] = b;
            self.profile.stages_linearized += 1;
            for k in [0, n - 1, n] {
                self.constraints.stage(
                    self.model,
                    k,
                    n,
                    &self.xs[k],
                    self.us.get(k).unwrap_or(&ActuatedVector::zeros()),
                    true,
                    &self.lambda[k],
                    &mut self.rows[k],
                );
            }
            self.profile.shift_s += t0.elapsed().as_secs_f64();
        } else {
            self.profile.shift_s += t0.elapsed().as_secs_f64();
            self.linearize_all();
        }
        self.rho = self.settings.regularization_initial;
    }

    /// Full solve with the settings' caps.
    pub fn solve(&mut self) -> SolveReport {
        let s = self.settings;
        self.solve_with(s.max_iterations, s.max_outer)
    }

    /// Solve with at most `max_iterations` iLQR iterations and `max_outer` dual updates.
    pub fn solve_with(&mut self, max_iterations: usize, max_outer: usize) -> SolveReport {
        self.solve_until(max_iterations, max_outer, |_, _| false)
    }

    /// [`Self::solve_with`] that also stops, with [`StopKind::GoalReached`], as soon as
    /// `good_enough(states, violation)` holds for the current iterate's states `x_0..x_N`
    /// and its largest constraint value max(c, 0) — checked at the start and for every
    /// accepted step (before its relinearisation, which is then left to whoever needs it
    /// next). For a caller that needs a plan that keeps the constraints and reaches a goal
    /// region, not the optimum: the iterations that would only lower the cost further are
    /// left out.
    pub fn solve_until(
        &mut self,
        max_iterations: usize,
        max_outer: usize,
        mut good_enough: impl FnMut(&[State], f64) -> bool,
    ) -> SolveReport {
        self.ensure_linearized();
        let s = self.settings;
        let mut iterations = 0;
        let mut inner_costs = Vec::new();
        let mut outer = 0;
        let enough = |iterations: usize, outer: usize, violation: f64| StopReason {
            kind: StopKind::GoalReached,
            detail: format!(
                "good enough after {iterations} iterations, {outer} outer, max violation {violation:.2e}"
            ),
        };
        let stop = 'solve: loop {
            if outer == 0 && good_enough(&self.xs, self.max_violation()) {
                break enough(0, 0, self.max_violation());
            }
            outer += 1;
            let mut costs = vec![self.al_cost_current()];
            let mut inner_done = false;
            let mut failed = false;
            for _ in 0..s.max_inner {
                if iterations >= max_iterations {
                    break;
                }
                iterations += 1;
                match self.iterate(&mut good_enough) {
                    Step::Accepted { old, new, max_step } => {
                        costs.push(new);
                        if (old - new) <= s.cost_tolerance * new.abs().max(1e-3) || max_step < 1e-5 {
                            inner_done = true;
                            break;
                        }
                    }
                    Step::GoodEnough { violation } => {
                        inner_costs.push(costs);
                        break 'solve enough(iterations, outer, violation);
                    }
                    Step::Rejected => {}
                    Step::Failed => {
                        failed = true;
                        break;
                    }
                }
            }
            inner_costs.push(costs);
            let violation = self.max_violation();
            if violation <= s.constraint_tolerance && (inner_done || failed) {
                break StopReason {
                    kind: StopKind::Converged,
                    detail: format!(
                        "max violation {violation:.2e} after {iterations} iterations, {outer} outer"
                    ),
                };
            }
            if iterations >= max_iterations {
                break StopReason {
                    kind: StopKind::IterationCap,
                    detail: format!("{iterations} iterations, max violation {violation:.2e}"),
                };
            }
            if outer >= max_outer {
                break StopReason {
                    kind: StopKind::OuterCap,
                    detail: format!("{outer} outer iterations, max violation {violation:.2e}"),
                };
            }
            if failed && violation > s.constraint_tolerance && self.mu_max() >= s.penalty_max {
                break StopReason {
                    kind: StopKind::Stalled,
                    detail: format!("no descent at maximal penalty, max violation {violation:.2e}"),
                };
            }
            self.dual_update();
        };
        SolveReport {
            iterations,
            outer_iterations: outer,
            cost: self.objective(),
            max_violation: self.max_violation(),
            inner_costs,
            stop,
        }
    }

    /// Largest constraint value max(c, 0) of the current iterate.
    pub fn max_violation(&self) -> f64 {
        self.unlinearized_violation
            .unwrap_or_else(|| self.rows.iter().flatten().fold(0.0, |m, r| m.max(r.value)))
    }

    /// The most violated constraint of the current iterate: `(stage, row, value)` (row
    /// order as in [`super::constraints`]).
    pub fn worst_constraint(&self) -> (usize, usize, f64) {
        let mut worst = (0, 0, f64::NEG_INFINITY);
        for (k, rows) in self.rows.iter().enumerate() {
            for (i, r) in rows.iter().enumerate() {
                if r.value > worst.2 {
                    worst = (k, i, r.value);
                }
            }
        }
        worst
    }

    /// Objective (2.3) of the current iterate, without constraint terms.
    pub fn objective(&self) -> f64 {
        let n = self.settings.horizon;
        let mut j = 0.0;
        for k in 0..n {
            j += self.stage_cost(k, &self.xs[k], &self.us[k]);
        }
        j + self.stage_cost(n, &self.xs[n], &ActuatedVector::zeros())
    }

    /// Augmented-Lagrangian cost (2.6) of the current iterate.
    pub fn al_cost_current(&self) -> f64 {
        let n = self.settings.horizon;
        (0..=n)
            .map(|k| {
                let u = self.us.get(k).copied().unwrap_or_else(ActuatedVector::zeros);
                self.stage_cost(k, &self.xs[k], &u) + self.al_terms(k, &self.rows[k])
            })
            .sum()
    }

    fn stage_cost(&self, k: usize, x: &State, u: &ActuatedVector) -> f64 {
        let e = x - self.goal;
        if k == self.settings.horizon {
            0.5 * e.component_mul(&e).dot(&self.weights.terminal)
        } else {
            0.5 * e.component_mul(&e).dot(&self.weights.state)
                + 0.5 * u.component_mul(u).dot(&self.weights.control)
        }
    }

    fn al_terms(&self, k: usize, rows: &[ConstraintRow]) -> f64 {
        self.al_terms_of(k, rows.iter().map(|r| r.value))
    }

    /// [`Self::al_terms`] of the row values `values` (same arithmetic, same order).
    fn al_terms_of(&self, k: usize, values: impl Iterator<Item = f64>) -> f64 {
        let (lam, mu) = (&self.lambda[k], &self.mu[k]);
        values
            .enumerate()
            .map(|(i, c)| {
                let active = c > 0.0 || lam[i] > 0.0;
                lam[i] * c + if active { 0.5 * mu[i] * c * c } else { 0.0 }
            })
            .sum()
    }

    fn mu_max(&self) -> f64 {
        self.mu.iter().flatten().fold(0.0, |m, &v| m.max(v))
    }

    /// λ ← max(0, λ + μ c), μ ← min(φ μ, μ_max).
    pub fn dual_update(&mut self) {
        self.dual_update_with(self.settings.penalty_scale);
    }

    /// λ ← clamp(λ + μ c, 0, λ_max), μ ← min(scale · μ, μ_max) (scale 1: multipliers only).
    pub fn dual_update_with(&mut self, scale: f64) {
        self.ensure_linearized();
        let s = self.settings;
        for k in 0..self.rows.len() {
            for (i, r) in self.rows[k].iter().enumerate() {
                self.lambda[k][i] = (self.lambda[k][i] + self.mu[k][i] * r.value).clamp(0.0, s.dual_max);
                self.mu[k][i] = (self.mu[k][i] * scale).min(s.penalty_max);
            }
        }
    }
}

/// Are `a` and `b` the same bit for bit (so that everything computed from them is)?
fn bits_equal(a: &State, b: &State) -> bool {
    a.iter().zip(b.iter()).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// States of the rollout of `us` from `x0` (length `us.len() + 1`).
pub fn rollout(model: &Model, data: &mut Data, x0: &State, us: &[ActuatedVector]) -> Vec<State> {
    let mut xs = Vec::with_capacity(us.len() + 1);
    xs.push(*x0);
    for u in us {
        let x = step(model, data, xs.last().unwrap(), u);
        xs.push(x);
    }
    xs
}
