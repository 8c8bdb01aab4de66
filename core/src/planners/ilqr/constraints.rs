//! The inequality constraints (4.11)–(4.14) of one stage as rows `c(x, u) ≤ 0`, each with
//! its gradient with respect to `z = [x; u]` (19 entries, stored sparsely).
//!
//! Row order of a stage: collision pairs (in [`CollisionChecker::pairs`] order; then, with
//! [`ConstraintSettings::midpoint_rows`], the same pairs at `q + q̇ Ts/2`), position
//! upper/lower per joint, velocity upper/lower per joint (the *state* rows, left out at
//! stage 0 whose state is fixed), then acceleration upper/lower per actuated joint (the
//! *control* rows, left out at the terminal stage).
//!
//! Margins (so that the small residual violations an augmented Lagrangian leaves do not
//! break the true limits): collisions use `c = margin − d` (default margin 4 cm, below the 5 cm clearance of sampled goals;
//! the truck's boxes may get a larger `truck_margin`, since no goal lies near them);
//! velocity and acceleration limits are scaled by `limit_fraction` (default 0.97);
//! position limits are pulled in by `position_margin` (default 0.005 rad / m).

use crate::collision::CollisionChecker;
use crate::dynamics::{NX, State, split_state};
use crate::model::{ActuatedVector, Data, JointVector, Limits, Model, NA, NQ};
use crate::scene::{ObstacleKind, Scene};

/// One gradient entry `(index into z, coefficient)`.
type Entry = (usize, f64);

/// Most nonzero gradient entries of one row (a midpoint collision row depends on the 7
/// positions and the 7 velocities).
pub const ROW_CAPACITY: usize = 2 * NQ;

/// One constraint `value ≤ 0` with its sparse gradient with respect to `z = [x; u]`
/// (indices `0..14` state, `14..19` control).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstraintRow {
    pub value: f64,
    pub len: usize,
    pub index: [usize; ROW_CAPACITY],
    pub coef: [f64; ROW_CAPACITY],
}

impl ConstraintRow {
    fn new(value: f64, entries: &[(usize, f64)]) -> Self {
        let mut row =
            ConstraintRow { value, len: entries.len(), index: [0; ROW_CAPACITY], coef: [0.0; ROW_CAPACITY] };
        for (k, &(i, c)) in entries.iter().enumerate() {
            row.index[k] = i;
            row.coef[k] = c;
        }
        row
    }

    /// The gradient as `(index, coefficient)` pairs.
    pub fn entries(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        (0..self.len).map(|k| (self.index[k], self.coef[k]))
    }
}

/// Where the row builders write: whole rows ([`ConstraintRow`]) or values only (`f64`).
pub trait RowSink {
    fn clear_rows(&mut self);
    fn push_row(&mut self, value: f64, entries: &[Entry]);
}

impl RowSink for Vec<ConstraintRow> {
    fn clear_rows(&mut self) {
        self.clear();
    }
    fn push_row(&mut self, value: f64, entries: &[Entry]) {
        self.push(ConstraintRow::new(value, entries));
    }
}

impl RowSink for Vec<f64> {
    fn clear_rows(&mut self) {
        self.clear();
    }
    fn push_row(&mut self, value: f64, _entries: &[Entry]) {
        self.push(value);
    }
}

/// Margins of the constraints (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(default)]
pub struct ConstraintSettings {
    /// Required clearance to every obstacle but the truck's boxes, m.
    pub collision_margin: f64,
    /// Required clearance to the truck's boxes (`ObstacleKind::Truck`), m. Goals keep only
    /// 5 cm to obstacles, but they lie beside the truck, not on it, so the start's
    /// neighbourhood (the stake walls beside the parked grapple) can be given more room
    /// than the goals' without making a goal infeasible.
    pub truck_margin: f64,
    /// Velocity and acceleration limits used = this fraction of the model's.
    pub limit_fraction: f64,
    /// Position limits are pulled in by this much (rad, m).
    pub position_margin: f64,
    /// Also constrain the clearance at the predicted half-step configuration
    /// `q + q̇ Ts/2` (a second set of collision rows), so that bodies do not clip
    /// obstacles between the samples.
    pub midpoint_rows: bool,
}

impl Default for ConstraintSettings {
    fn default() -> Self {
        ConstraintSettings {
            collision_margin: 0.04,
            truck_margin: 0.04,
            limit_fraction: 0.97,
            position_margin: 0.005,
            midpoint_rows: true,
        }
    }
}

/// Constraint evaluator for one scene (cloned per worker thread).
#[derive(Clone, Debug)]
pub struct Constraints {
    checker: CollisionChecker,
    data: Data,
    pub settings: ConstraintSettings,
    limits: Limits,
    /// Per collision pair: is its obstacle one of the truck's boxes?
    truck_pair: Vec<bool>,
}

impl Constraints {
    pub fn new(model: &Model, scene: &Scene, settings: ConstraintSettings) -> Self {
        let checker = CollisionChecker::new(model, scene);
        let truck_pair = checker
            .pairs()
            .iter()
            .map(|&(_, o)| checker.obstacles()[o].kind == ObstacleKind::Truck)
            .collect();
        Constraints { checker, data: Data::new(model), settings, limits: model.limits.clone(), truck_pair }
    }

    /// Number of collision rows (pairs, twice with midpoint rows).
    pub fn num_collision(&self) -> usize {
        self.checker.num_pairs() * if self.settings.midpoint_rows { 2 } else { 1 }
    }

    /// Number of state rows (collision + position + velocity).
    pub fn num_state(&self) -> usize {
        self.num_collision() + 4 * NQ
    }

    /// Number of control rows.
    pub const fn num_control() -> usize {
        2 * NA
    }

    /// The collision checker (for validation by the caller).
    pub fn checker_mut(&mut self) -> &mut CollisionChecker {
        &mut self.checker
    }

    /// Append the state rows at `x` to `rows`; gradients only if `jacobian` (else empty).
    ///
    /// `lambda` are the stage's multipliers in row order (empty = all zero). A collision
    /// row whose multiplier is zero and whose pair's bounding boxes are farther apart than
    /// the margin is inactive whatever the exact distance: it contributes nothing to the
    /// augmented Lagrangian or its derivatives. Such a row gets the cheap upper bound
    /// `margin − aabb_gap` (< 0) as its value and no gradient instead of a GJK query; a
    /// zero-multiplier row whose exact value is `≤ 0` (inactive too) gets no gradient.
    pub fn state_rows(
        &mut self,
        model: &Model,
        x: &State,
        jacobian: bool,
        lambda: &[f64],
        rows: &mut impl RowSink,
    ) {
        self.state_rows_with(model, None, x, jacobian, lambda, rows);
    }

    /// [`Self::state_rows`]; with `fk = Some(data)`, the placements of `x`'s configuration
    /// are taken from `data` (where `forward_kinematics` of it has run) instead of being
    /// computed again.
    fn state_rows_with(
        &mut self,
        model: &Model,
        fk: Option<&Data>,
        x: &State,
        jacobian: bool,
        lambda: &[f64],
        rows: &mut impl RowSink,
    ) {
        let (q, qd) = split_state(x);
        self.collision_rows(model, &q, None, fk, jacobian, lambda, rows);
        if self.settings.midpoint_rows {
            let half = 0.5 * model.sampling_time;
            let qm = q + qd * half;
            let np = self.checker.num_pairs();
            self.collision_rows(
                model,
                &qm,
                Some(half),
                None,
                jacobian,
                lambda.get(np..).unwrap_or(&[]),
                rows,
            );
        }
        let l = &self.limits;
        let pm = self.settings.position_margin;
        let (lo, hi) = l.position_bounds(&q);
        for j in 0..NQ {
            let (up, low) = (q[j] - (hi[j] - pm), (lo[j] + pm) - q[j]);
            if !jacobian {
                rows.push_row(up, &[]);
                rows.push_row(low, &[]);
            } else if j == 4 && l.q5_relative_to_hanging {
                // hi5 = hi5_rel + π/2 − q2 − q3: ∂(q5 − hi5)/∂q2 = ∂/∂q3 = +1.
                rows.push_row(up, &[(4, 1.0), (1, 1.0), (2, 1.0)]);
                rows.push_row(low, &[(4, -1.0), (1, -1.0), (2, -1.0)]);
            } else {
                rows.push_row(up, &[(j, 1.0)]);
                rows.push_row(low, &[(j, -1.0)]);
            }
        }
        let f = self.settings.limit_fraction;
        for j in 0..NQ {
            let v = f * l.velocity[j];
            let (gu, gl) = ([(NQ + j, 1.0)], [(NQ + j, -1.0)]);
            let (eu, el): (&[Entry], &[Entry]) = if jacobian { (&gu, &gl) } else { (&[], &[]) };
            rows.push_row(qd[j] - v, eu);
            rows.push_row(-v - qd[j], el);
        }
    }

    /// Collision rows at `q`; with `half = Some(Ts/2)`, `q` is the half-step configuration
    /// `q + q̇ Ts/2` and the gradient gains the velocity entries `∂d/∂q · Ts/2`. With
    /// `fk = Some(data)`, `data` holds the forward kinematics of `q`.
    #[allow(clippy::too_many_arguments)]
    fn collision_rows(
        &mut self,
        model: &Model,
        q: &JointVector,
        half: Option<f64>,
        fk: Option<&Data>,
        jacobian: bool,
        lambda: &[f64],
        rows: &mut impl RowSink,
    ) {
        // Isometries only for the bodies of the pairs queried below (same bits).
        let data = match fk {
            Some(data) => {
                self.checker.update_lazy_after_fk(model, data, q);
                data
            }
            None => {
                self.checker.update_lazy(model, &mut self.data, q);
                &self.data
            }
        };
        for i in 0..self.checker.num_pairs() {
            let (body, obstacle) = self.checker.pairs()[i];
            let margin =
                if self.truck_pair[i] { self.settings.truck_margin } else { self.settings.collision_margin };
            let gap = self.checker.aabb_gap_at_update(body, obstacle);
            let unweighted = lambda.get(i).is_none_or(|&l| l == 0.0);
            if gap > margin && unweighted {
                rows.push_row(margin - gap, &[]);
                continue;
            }
            let p = self.checker.pair_at_update(body, obstacle);
            // An inactive row (`c ≤ 0`, `λ = 0`) needs its exact value (the line search
            // compares it with the next iterate's) but no gradient.
            if !jacobian || (margin - p.distance <= 0.0 && unweighted) {
                rows.push_row(margin - p.distance, &[]);
                continue;
            }
            let g = self.checker.distance_gradient(model, data, &p);
            match half {
                None => {
                    let e: [Entry; NQ] = std::array::from_fn(|j| (j, -g[j]));
                    rows.push_row(margin - p.distance, &e);
                }
                Some(h) => {
                    let e: [Entry; 2 * NQ] =
                        std::array::from_fn(|j| if j < NQ { (j, -g[j]) } else { (j, -g[j - NQ] * h) });
                    rows.push_row(margin - p.distance, &e);
                }
            }
        }
    }

    /// Append the control rows at `u` to `rows`.
    pub fn control_rows(&self, u: &ActuatedVector, jacobian: bool, rows: &mut impl RowSink) {
        let f = self.settings.limit_fraction;
        for i in 0..NA {
            let a = f * self.limits.acceleration[i];
            let idx = NX + i;
            if jacobian {
                rows.push_row(u[i] - a, &[(idx, 1.0)]);
                rows.push_row(-a - u[i], &[(idx, -1.0)]);
            } else {
                rows.push_row(u[i] - a, &[]);
                rows.push_row(-a - u[i], &[]);
            }
        }
    }

    /// All rows of stage `k` of a horizon `n`: state rows unless `k = 0`, control rows
    /// unless `k = n` (`u` is ignored then). `lambda`: the stage's multipliers (see
    /// [`Self::state_rows`]; empty = all zero). Clears `rows` first.
    #[allow(clippy::too_many_arguments)]
    pub fn stage(
        &mut self,
        model: &Model,
        k: usize,
        n: usize,
        x: &State,
        u: &ActuatedVector,
        jacobian: bool,
        lambda: &[f64],
        rows: &mut Vec<ConstraintRow>,
    ) {
        self.stage_into(model, None, k, n, x, u, jacobian, lambda, rows);
    }

    /// [`Self::stage`] with `fk = Some(data)`: `data` holds the forward kinematics of `x`'s
    /// configuration (e.g. left there by the dynamics), which the collision rows then use
    /// instead of computing it again (same bits).
    #[allow(clippy::too_many_arguments)]
    pub fn stage_with_fk(
        &mut self,
        model: &Model,
        fk: Option<&Data>,
        k: usize,
        n: usize,
        x: &State,
        u: &ActuatedVector,
        jacobian: bool,
        lambda: &[f64],
        rows: &mut Vec<ConstraintRow>,
    ) {
        self.stage_into(model, fk, k, n, x, u, jacobian, lambda, rows);
    }

    /// The values of [`Self::stage`]'s rows (no gradients), bit for bit the same, without
    /// writing whole rows: what the line search needs. `fk` as in [`Self::stage_with_fk`].
    /// Clears `values` first.
    #[allow(clippy::too_many_arguments)]
    pub fn stage_values(
        &mut self,
        model: &Model,
        fk: Option<&Data>,
        k: usize,
        n: usize,
        x: &State,
        u: &ActuatedVector,
        lambda: &[f64],
        values: &mut Vec<f64>,
    ) {
        self.stage_into(model, fk, k, n, x, u, false, lambda, values);
    }

    #[allow(clippy::too_many_arguments)]
    fn stage_into(
        &mut self,
        model: &Model,
        fk: Option<&Data>,
        k: usize,
        n: usize,
        x: &State,
        u: &ActuatedVector,
        jacobian: bool,
        lambda: &[f64],
        rows: &mut impl RowSink,
    ) {
        rows.clear_rows();
        if k > 0 {
            self.state_rows_with(model, fk, x, jacobian, lambda, rows);
        }
        if k < n {
            self.control_rows(u, jacobian, rows);
        }
    }
}
