//! Swing-aware replay: the free grapple of a planned motion, integrated with the
//! underactuated dynamics (4.9), and the dense validation of that swinging motion.
//!
//! VP-STO and via-point plans put q5, q6 at the static hanging value at every sample
//! ([`HangingOffset::configuration`]): their collision check sees a grapple that does not
//! swing. [`SwingReplay`] takes the actuated motion of a [`Trajectory`] as planned —
//! q1 q2 q3 q4 q7 at every sample exactly, constant acceleration between samples (the
//! controls `u`, as [`Trajectory::sample`] interpolates) — and integrates the passive
//! joints q5, q6 with eq. (4.9) from the start state:
//!
//! * plans without controls (`u: None`: VP-STO, via-point net) start with the grapple
//!   at rest in its static hanging equilibrium ([`hanging_equilibrium`]) and are
//!   integrated in continuous time, classic RK4 with steps of at most
//!   [`SwingSettings::max_substep_s`] (the actuated joints exact at every RK4 stage);
//! * plans with controls (`u: Some`: iLQR-MPC, control net) sampled at the model's
//!   `Ts` are already dynamic: they obey the discrete model (4.10), and the replay
//!   applies the same model ([`crate::dynamics::step`]) from their own first state, so it
//!   reproduces them. [`PassiveModel::Continuous`] integrates them in continuous time
//!   instead (what a real crane, not the planner's model, would do). The two differ:
//!   (4.10) holds `q̈_na` over `Ts = 0.1 s`, and for the free pendulum (ω ≈ 2.95 rad/s)
//!   that step multiplies the swing amplitude by about `√(1 + ½ (ω Ts)²) ≈ 1.02` per step
//!   while friction takes off only about 0.3 %: under (4.10) an undriven swing grows.
//!   The settling tail is therefore always integrated in continuous time.
//!
//! After the motion the actuated joints are held at rest at the last sample (velocities
//! zero) and the grapple is integrated on, in continuous time, until it settles (normalised energy below
//! [`SwingSettings::settle_energy`]) or for at most [`SwingSettings::settle_cap_s`]; with
//! the crane at rest the grapple energy can only fall (friction), so the first time below
//! the threshold is the settling time. Motion and settling tail are both checked densely
//! for collisions with [`super::validation::dense_clearance`] (the tail at every sample and
//! every interval's midpoint); the motion also gets the full [`validate`].
//! With the crane at rest only the grapple's subtree moves: the tail is integrated on a
//! fixed base (the other bodies' kinematics and RNEA terms computed once, bit for bit the
//! general dynamics), and the verdict [`SwingReplay::collision_free`] checks the tail's
//! later points with the grapple's crane bodies alone (the others are where they were at
//! its first point, which is checked in full), as the tail is integrated, stopping at the
//! first collision. Before integrating the tail, and again each time its energy has
//! halved, every verdict tries a certificate that no configuration the settling grapple
//! can reach with its energy touches the scene ([`super::settle_bound`]) and stops where it
//! holds; the report of [`SwingReplay::replay`] always integrates the whole tail.
//!
//! **Swing angle.** The angle from plumb of the grapple axis (DH frame 8's z-axis, which
//! points straight down at `q5 = π/2 − q2 − q3`, `q6 = π/2`) with deviations
//! `δ5 = q5 − (π/2 − q2 − q3)`, `δ6 = q6 − π/2` is exactly `acos(cos δ5 cos δ6)`: q5 and q6
//! turn about perpendicular axes that are both perpendicular to the plumb direction, so
//! the axis is the unit vector `(cos δ6 cos δ5, cos δ6 sin δ5, ±sin δ6)` of a frame
//! (plumb, q5 axis × plumb, q5 axis). [`swing_angle`] is the angle between that vector
//! and the one at the static hanging equilibrium (≤ 1° off plumb) for the same actuated
//! joints: 0 for a grapple at rest, whatever its equilibrium offset.

use super::Trajectory;
use super::settle_bound::settling_clear;
use super::validation::{
    Clearance, MIN_VALIDATION_POINTS, Validation, clearance_at, collision_free_dense, validate,
};
use crate::collision::CollisionChecker;
#[cfg(test)]
use crate::dynamics::crba;
use crate::dynamics::{
    GrappleEnergy, NonActuatedVector, State, first_non_actuated_body, grapple_energy, join_state,
    non_actuated_acceleration, non_actuated_acceleration_on_fixed_base, non_actuated_on_fixed_base_and_mass,
    split_state, step,
};
use crate::kinematics::{forward_kinematics, forward_kinematics_from, hanging_equilibrium, potential_energy};
use crate::model::{ACTUATED, ActuatedVector, Data, JointVector, Limits, Model, NON_ACTUATED, actuated_part};
use crate::trajectory::HangingOffset;
use nalgebra::{Matrix2, Vector3};
use std::f64::consts::FRAC_PI_2;

/// Which dynamics the passive joints follow in the replay.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PassiveModel {
    /// The discrete state equation (4.10) with the model's `Ts`: `q̈_na` from (4.9) at the
    /// start of each step, held over it (what iLQR and the control net plan with).
    Discrete,
    /// Continuous time, RK4 with steps of at most [`SwingSettings::max_substep_s`].
    Continuous,
}

/// Settings of [`SwingReplay`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingSettings {
    /// Passive-joint model; `None`: [`PassiveModel::Discrete`] for trajectories with
    /// controls sampled at `Ts`, else [`PassiveModel::Continuous`].
    pub model: Option<PassiveModel>,
    /// Longest RK4 step of [`PassiveModel::Continuous`], s: each sampling interval is
    /// split into the fewest equal steps no longer than this.
    pub max_substep_s: f64,
    /// Normalised grapple energy below which the grapple counts as settled.
    pub settle_energy: f64,
    /// Longest settling tail integrated after the motion, s.
    pub settle_cap_s: f64,
}

impl SwingSettings {
    /// Longest RK4 step: 20 ms, one step per sampling interval of a VP-STO plan (dt
    /// 0.02 s), where the swing agrees with 64 steps per interval to about 3e-7 rad
    /// (tests/swing.rs; the pendulum's ω ≈ 3 rad/s gives ω h ≈ 0.06).
    pub const DEFAULT_MAX_SUBSTEP_S: f64 = 0.02;
    /// Thesis-style "settled": a hundredth of the energy of a 90° deflection at rest
    /// (about 8° of pure q5 swing, `1 − cos θ = 0.01`).
    pub const DEFAULT_SETTLE_ENERGY: f64 = 0.01;
    /// The grapple is lightly damped: a small q5 swing's energy decays as `e^(−c t / I)`
    /// with `c` = 15 N m s/rad and `I` ≈ 226 kg m² about the q5 axis, `e^(−0.066 t)`, so
    /// from 1 (a 90° deflection) to 0.01 takes about 70 s.
    pub const DEFAULT_SETTLE_CAP_S: f64 = 120.0;
}

impl Default for SwingSettings {
    fn default() -> Self {
        SwingSettings {
            model: None,
            max_substep_s: Self::DEFAULT_MAX_SUBSTEP_S,
            settle_energy: Self::DEFAULT_SETTLE_ENERGY,
            settle_cap_s: Self::DEFAULT_SETTLE_CAP_S,
        }
    }
}

/// What the swinging grapple does to a plan.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct SwingReport {
    /// No crane body touches an obstacle during the swinging motion nor while the grapple
    /// settles after it (dense checks of both).
    pub collision_free: bool,
    /// Smallest signed distance over the swinging motion and the settling tail, m.
    pub min_clearance_m: f64,
    /// Largest [`swing_angle`] over the motion and the settling tail, rad.
    pub max_swing_rad: f64,
    /// Normalised grapple energy ([`grapple_energy`]) at the end of the motion.
    pub final_energy: f64,
    /// Time after the end of the motion until the normalised energy is below
    /// [`SwingSettings::settle_energy`] (0 if it already is; resolution: the sampling
    /// step); `None` if it is not within [`SwingSettings::settle_cap_s`].
    pub settle_time_s: Option<f64>,
    /// The passive-joint model used.
    pub model: PassiveModel,
    /// The full dense validation of the swinging motion (limits, goal error, collisions of
    /// the motion alone), as every planned trajectory gets.
    pub validation: Validation,
}

/// Result of [`SwingReplay::replay`].
#[derive(Clone, Debug, PartialEq)]
pub struct SwingResult {
    /// The plan with the swinging grapple: same sampling and actuated joints, q5, q6 and
    /// their rates integrated; controls as the plan's (`None` stays `None`).
    pub trajectory: Trajectory,
    /// After the motion: the crane at rest at its last sample, the grapple settling,
    /// sampled at the same step from the end of the motion (first sample = the
    /// trajectory's last, actuated velocities zero) until it settled or the cap.
    pub settling: Trajectory,
    pub report: SwingReport,
}

/// Why a trajectory cannot be replayed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SwingError {
    #[error("the trajectory is empty")]
    Empty,
    #[error("the trajectory's sampling step {0} s is not positive and finite")]
    BadStep(f64),
    #[error("the trajectory holds a non-finite value at sample {0}")]
    NonFinite(usize),
    #[error("the discrete model (4.10) needs samples every Ts = {ts} s, the trajectory has {dt} s")]
    NotAtTs { dt: f64, ts: f64 },
    #[error("the swing diverged (non-finite grapple state) at t = {0:.3} s")]
    Diverged(f64),
    /// A trajectory file recorded no replay, with the reason it gave.
    #[error("no swing-aware replay recorded: {0}")]
    Recorded(String),
}

/// Angle (rad, in [0, π]) between the grapple axis at `q` and the axis it has at the
/// static hanging equilibrium for the same actuated joints, whose offsets from plumb are
/// `eq_offset = [δq5*, δq6*]` ([`HangingOffset::offset`]); see the module docs.
pub fn swing_angle(q: &JointVector, eq_offset: [f64; 2]) -> f64 {
    let plumb5 = Limits::q5_hanging(q[1], q[2]);
    let axis = |d5: f64, d6: f64| Vector3::new(d6.cos() * d5.cos(), d6.cos() * d5.sin(), d6.sin());
    let a = axis(q[NON_ACTUATED[0]] - plumb5, q[NON_ACTUATED[1]] - FRAC_PI_2);
    let b = axis(eq_offset[0], eq_offset[1]);
    a.cross(&b).norm().atan2(a.dot(&b))
}

/// Normalised grapple energy with the actuated joints fixed: the equilibrium potential and
/// the scale of [`grapple_energy`] computed once, so each evaluation is one forward
/// kinematics pass and one mass matrix.
struct FixedCraneEnergy {
    pendulum: Vec<usize>,
    v_eq: f64,
    reference: f64,
}

impl FixedCraneEnergy {
    fn new(model: &Model, data: &mut Data, q: &JointVector, qd: &JointVector) -> (Self, GrappleEnergy) {
        let e = grapple_energy(model, data, q, qd);
        let pendulum = model.bodies_moved_by(NON_ACTUATED[0]);
        forward_kinematics(model, data, q);
        let v_now = potential_energy(model, data, &pendulum);
        (FixedCraneEnergy { pendulum, v_eq: v_now - e.potential, reference: e.reference }, e)
    }

    #[cfg(test)]
    fn normalized(&self, model: &Model, data: &mut Data, q: &JointVector, qd: &JointVector) -> f64 {
        let d = crba(model, data, q);
        let [i5, i6] = NON_ACTUATED;
        let (w5, w6) = (qd[i5], qd[i6]);
        let kinetic = 0.5 * (d[(i5, i5)] * w5 * w5 + 2.0 * d[(i5, i6)] * w5 * w6 + d[(i6, i6)] * w6 * w6);
        let potential = potential_energy(model, data, &self.pendulum) - self.v_eq;
        (kinetic + potential) / self.reference
    }

    /// [`Self::normalized`] bit for bit from the placements in `data` and the `D_na` block
    /// `d` of the same configuration (the full CRBA's entries there, same operations in
    /// the same order): with the crane at rest both come from the first RK4 stage at that
    /// state ([`non_actuated_on_fixed_base_and_mass`]).
    fn normalized_with_block(&self, model: &Model, data: &Data, d: &Matrix2<f64>, qd: &JointVector) -> f64 {
        let [i5, i6] = NON_ACTUATED;
        let (w5, w6) = (qd[i5], qd[i6]);
        let kinetic = 0.5 * (d[(0, 0)] * w5 * w5 + 2.0 * d[(0, 1)] * w5 * w6 + d[(1, 1)] * w6 * w6);
        let potential = potential_energy(model, data, &self.pendulum) - self.v_eq;
        (kinetic + potential) / self.reference
    }
}

/// Replays planned trajectories with the swinging grapple; holds the scratch (reuse it
/// for many plans).
#[derive(Debug)]
pub struct SwingReplay {
    pub settings: SwingSettings,
    data: Data,
    /// Scratch of the settling tail: the crane at rest, the placements, velocities and
    /// accelerations of the bodies before the grapple's subtree kept from the tail's first
    /// state ([`non_actuated_acceleration_on_fixed_base`]).
    tail_data: Data,
    /// Built on the first [`Self::replay`] (its swing angles; a table of equilibria).
    hanging: Option<HangingOffset>,
}

/// The actuated motion on one sampling interval: start position and velocity (all 7
/// joints; the passive entries are ignored) and the actuated acceleration.
#[derive(Clone, Copy)]
struct Interval {
    q: JointVector,
    qd: JointVector,
    u: ActuatedVector,
}

impl Interval {
    /// Actuated position and velocity at `tau` into the interval, passive joints from `y`.
    fn at(&self, tau: f64, y: &[f64; 4]) -> (JointVector, JointVector) {
        let mut q = self.q;
        let mut qd = self.qd;
        for (k, &i) in ACTUATED.iter().enumerate() {
            q[i] += self.qd[i] * tau + 0.5 * self.u[k] * tau * tau;
            qd[i] += self.u[k] * tau;
        }
        let [i5, i6] = NON_ACTUATED;
        (q[i5], q[i6], qd[i5], qd[i6]) = (y[0], y[1], y[2], y[3]);
        (q, qd)
    }
}

impl SwingReplay {
    pub fn new(model: &Model) -> Self {
        Self::with_settings(model, SwingSettings::default())
    }

    pub fn with_settings(model: &Model, settings: SwingSettings) -> Self {
        SwingReplay { settings, data: Data::new(model), tail_data: Data::new(model), hanging: None }
    }

    /// The model [`Self::replay`] uses for `traj`.
    pub fn passive_model(&self, model: &Model, traj: &Trajectory) -> PassiveModel {
        self.settings.model.unwrap_or(if traj.u.is_some() && at_ts(model, traj.dt) {
            PassiveModel::Discrete
        } else {
            PassiveModel::Continuous
        })
    }

    /// Replay `traj` with the swinging grapple, validate the swinging motion densely in
    /// the scene of `checker` (against the goal `goal_qa`) and let the grapple settle.
    pub fn replay(
        &mut self,
        model: &Model,
        checker: &mut CollisionChecker,
        traj: &Trajectory,
        goal_qa: &ActuatedVector,
    ) -> Result<SwingResult, SwingError> {
        let trajectory = self.swing(model, traj)?;
        let passive = self.passive_model(model, traj);
        let validation = validate(model, checker, &trajectory, goal_qa);
        let (settling, settle_time_s, final_energy) = self.settle(model, &trajectory)?;

        let points = (0..tail_point_count(settling.len())).map(|i| tail_point(&settling, i));
        let tail: Clearance = clearance_at(model, checker, &mut self.data, points, &mut |_, _| {});
        let hanging = self.hanging.get_or_insert_with(|| HangingOffset::new(model));
        let max_swing_rad = trajectory
            .q
            .iter()
            .chain(&settling.q)
            .map(|q| swing_angle(q, hanging.offset(q[ACTUATED[4]])))
            .fold(0.0, f64::max);
        let report = SwingReport {
            collision_free: validation.collision_free && tail.collision_free,
            min_clearance_m: validation.min_clearance.min(tail.min_clearance),
            max_swing_rad,
            final_energy,
            settle_time_s,
            model: passive,
            validation,
        };
        Ok(SwingResult { trajectory, settling, report })
    }

    /// The settling tail after the swinging motion `trajectory` (see [`SwingResult::settling`]),
    /// the settling time and the normalised grapple energy at the end of the motion.
    ///
    /// With the crane at rest only the grapple's subtree moves: the kinematics and the
    /// RNEA forward pass of the bodies before it are computed once (on `tail_data`) and
    /// kept, so every RK4 stage and energy evaluation costs the 2-DoF pendulum on a fixed
    /// base ([`non_actuated_acceleration_on_fixed_base`], [`FixedCraneEnergy::normalized_on_fixed_base`]);
    /// the same operations on the same values as the general dynamics, so the tail is that
    /// of [`Self::settle_general`] bit for bit (unit test below).
    fn settle(
        &mut self,
        model: &Model,
        trajectory: &Trajectory,
    ) -> Result<(Trajectory, Option<f64>, f64), SwingError> {
        let (settling, settle_time_s, final_energy, _) =
            self.settle_with(model, trajectory, |_, _, _| None)?;
        Ok((settling, settle_time_s, final_energy))
    }

    /// [`Self::settle`], showing `visit` every sample of the tail as it is integrated (the
    /// tail so far, its newest sample last, and the normalised energy there) and `data`, a
    /// scratch the integration leaves alone between the visits: where `visit` returns
    /// `Some(v)` the integration stops there, with `Some(v)` as the fourth value.
    fn settle_with(
        &mut self,
        model: &Model,
        trajectory: &Trajectory,
        mut visit: impl FnMut(&mut Data, &Trajectory, f64) -> Option<bool>,
    ) -> Result<(Trajectory, Option<f64>, f64, Option<bool>), SwingError> {
        let (q_end, qd_end, qd_rest) = rest_at_end(trajectory);
        let (energy, at_end) = FixedCraneEnergy::new(model, &mut self.data, &q_end, &qd_end);
        let final_energy = at_end.normalized;
        // Continuous time whatever the motion's model: (4.10) at Ts amplifies a free swing
        // (see the module docs), a crane at rest does not.
        let dt = trajectory.dt;
        let cap_steps = (self.settings.settle_cap_s / dt).ceil() as usize;
        let mut settling = Trajectory { dt, q: vec![q_end], qd: vec![qd_rest], u: None };
        let mut settle_time_s = None;
        // Prime the fixed base: one full pass at the tail's (constant) actuated state.
        let _ =
            non_actuated_acceleration(model, &mut self.tail_data, &q_end, &qd_rest, &ActuatedVector::zeros());
        let rest = Interval { q: q_end, qd: qd_rest, u: ActuatedVector::zeros() };
        let mut y = passive_state(&q_end, &qd_rest);
        // The energy at a sample shares the kinematics and `D_na` of the first RK4 stage
        // from it (same configuration and rates).
        let (mut k1, start_energy) = self.stage_and_energy(model, &energy, &rest, &y);
        if start_energy < self.settings.settle_energy {
            settle_time_s = Some(0.0);
        }
        if let Some(v) = visit(&mut self.data, &settling, start_energy) {
            return Ok((settling, settle_time_s, final_energy, Some(v)));
        }
        for k in 1..=cap_steps {
            if settle_time_s.is_some() {
                break;
            }
            y = self.rk4_on_fixed_base(model, &rest, &y, &k1, dt);
            if y.iter().any(|v| !v.is_finite()) {
                return Err(SwingError::Diverged(trajectory.duration() + k as f64 * dt));
            }
            let (q, qd) = rest.at(0.0, &y);
            settling.q.push(q);
            settling.qd.push(qd);
            let e;
            (k1, e) = self.stage_and_energy(model, &energy, &rest, &y);
            if e < self.settings.settle_energy {
                settle_time_s = Some(k as f64 * dt);
            }
            if let Some(v) = visit(&mut self.data, &settling, e) {
                return Ok((settling, settle_time_s, final_energy, Some(v)));
            }
        }
        Ok((settling, settle_time_s, final_energy, None))
    }

    /// [`Self::settle`] by the general dynamics (full kinematics and RNEA at every RK4
    /// stage, full CRBA for the energy): the reference the fast tail is held to.
    #[cfg(test)]
    fn settle_general(
        &mut self,
        model: &Model,
        trajectory: &Trajectory,
    ) -> Result<(Trajectory, Option<f64>, f64), SwingError> {
        let (q_end, qd_end, qd_rest) = rest_at_end(trajectory);
        let (energy, at_end) = FixedCraneEnergy::new(model, &mut self.data, &q_end, &qd_end);
        let final_energy = at_end.normalized;
        // Continuous time whatever the motion's model: (4.10) at Ts amplifies a free swing
        // (see the module docs), a crane at rest does not.
        let dt = trajectory.dt;
        let cap_steps = (self.settings.settle_cap_s / dt).ceil() as usize;
        let (mut tail_q, mut tail_qd) = (vec![q_end], vec![qd_rest]);
        let mut settle_time_s = None;
        let start_energy = energy.normalized(model, &mut self.data, &q_end, &qd_rest);
        if start_energy < self.settings.settle_energy {
            settle_time_s = Some(0.0);
        }
        let rest = Interval { q: q_end, qd: qd_rest, u: ActuatedVector::zeros() };
        let mut y = passive_state(&q_end, &qd_rest);
        for k in 1..=cap_steps {
            if settle_time_s.is_some() {
                break;
            }
            y = self.rk4(model, &rest, &y, dt);
            if y.iter().any(|v| !v.is_finite()) {
                return Err(SwingError::Diverged(trajectory.duration() + k as f64 * dt));
            }
            let (q, qd) = rest.at(0.0, &y);
            tail_q.push(q);
            tail_qd.push(qd);
            if energy.normalized(model, &mut self.data, &q, &qd) < self.settings.settle_energy {
                settle_time_s = Some(k as f64 * dt);
            }
        }
        let settling = Trajectory { dt, q: tail_q, qd: tail_qd, u: None };
        Ok((settling, settle_time_s, final_energy))
    }

    /// Does [`Self::replay`] find `traj` collision-free (`replay(..).report.collision_free`,
    /// an error counting as a collision)? The same swinging motion, settling tail and
    /// checked points, with the boolean collision query instead of signed distances,
    /// stopping at the first collision and skipping the settling when the motion collides.
    pub fn collision_free(
        &mut self,
        model: &Model,
        checker: &mut CollisionChecker,
        traj: &Trajectory,
    ) -> bool {
        let Ok(trajectory) = self.swing(model, traj) else { return false };
        if !collision_free_dense(model, checker, &trajectory) {
            return false;
        }
        self.settling_verdict(model, checker, &trajectory)
    }

    /// The settling tail's verdict after the swinging motion `trajectory`: its first point
    /// (every crane body), then the certificate that no configuration the settling grapple
    /// can reach touches the scene ([`settling_clear`]); only where that cannot be shown,
    /// the tail is integrated and checked as it comes ([`Self::tail_verdict`]). `true` on the
    /// certificate means the exact settling is clear for good (by at least 1 mm); the
    /// integrated tail, far closer to it than that millimetre, then passes its own check
    /// too (unit test `settling_certificate_is_sound`, `tests/swing.rs`), so the verdict is
    /// the replay's.
    fn settling_verdict(
        &mut self,
        model: &Model,
        checker: &mut CollisionChecker,
        trajectory: &Trajectory,
    ) -> bool {
        let (q_end, _, qd_rest) = rest_at_end(trajectory);
        if !checker.collision_free(model, &mut self.data, &q_end) {
            return false;
        }
        let grapple = grapple_bodies(model, checker);
        if settling_clear(model, checker, &mut self.data, &q_end, &qd_rest, &grapple) {
            return true;
        }
        self.tail_verdict(model, checker, trajectory, &grapple, true)
    }

    /// The verdict of the settling tail after `trajectory` at its later points
    /// ([`tail_point`]; the first one, the motion's last configuration, is checked in full
    /// by the caller), checked as the tail is integrated and stopping at the first
    /// collision: the actuated joints are the same bits at every point (velocities and
    /// accelerations zero), so the bodies before the grapple's subtree
    /// ([`first_non_actuated_body`]: their ancestors hold no passive joint) are where they
    /// were at the first point, each of their pairs gives the same answer as there, and
    /// only the crane bodies `grapple` fixed to the grapple's subtree are checked, on the
    /// kinematics of that subtree alone. With `certify`, the certificate
    /// ([`settling_clear`]) is tried again each time the energy has halved since its last
    /// try, and the integration stops where it holds.
    fn tail_verdict(
        &mut self,
        model: &Model,
        checker: &mut CollisionChecker,
        trajectory: &Trajectory,
        grapple: &[usize],
        certify: bool,
    ) -> bool {
        let first = first_non_actuated_body(model).unwrap_or(0);
        let mut last_try = f64::INFINITY;
        let visit = |data: &mut Data, settling: &Trajectory, energy: f64| {
            let k = settling.len() - 1;
            if k == 0 {
                // The bodies before the grapple's subtree, for every later point.
                forward_kinematics(model, data, &settling.q[0]);
                last_try = energy;
                return None;
            }
            for i in [2 * k - 1, 2 * k] {
                let q = tail_point(settling, i).0;
                forward_kinematics_from(model, data, &q, first);
                if !checker.collision_free_bodies_after_fk(model, data, &q, grapple) {
                    return Some(false);
                }
            }
            if certify && energy <= 0.5 * last_try {
                last_try = energy;
                let (q, qd) = (settling.q[k], settling.qd[k]);
                if settling_clear(model, checker, data, &q, &qd, grapple) {
                    return Some(true);
                }
            }
            None
        };
        match self.settle_with(model, trajectory, visit) {
            Ok((_, _, _, stopped)) => stopped.unwrap_or(true),
            Err(_) => false,
        }
    }

    /// The dense verdict of `traj` as planned and the swing-aware one, together:
    /// `(collision_free_dense(traj), collision_free_dense(traj) && self.collision_free(traj))`.
    /// The two dense checks look at the same times (the swinging trajectory has the plan's
    /// sampling), and at each time the swinging configuration has the plan's actuated
    /// joints, bit for bit ([`Trajectory::sample`] interpolates each joint on its own): the
    /// bodies before the grapple's subtree are where they are in the plan, their pairs give
    /// the answer they gave there (the plan's verdict checks every pair anyway), and only
    /// the grapple's crane bodies are checked on the swinging configuration. The settling
    /// tail as in [`Self::collision_free`].
    ///
    /// The work runs on two cores as a pipeline ([`crate::par::join`]): one integrates the
    /// swing interval by interval and then decides the settling tail; the other checks the
    /// plan, then the swinging motion's points as soon as the samples around them are
    /// integrated (the same points, configurations and queries as the serial checks, so
    /// the same verdicts). Either side's collision stops the other at its next step.
    /// Without a second core the integration runs first and the checks after it.
    pub fn verdicts(
        &mut self,
        model: &Model,
        checker: &mut CollisionChecker,
        traj: &Trajectory,
    ) -> (bool, bool) {
        use std::sync::OnceLock;
        use std::sync::atomic::{AtomicBool, Ordering};
        if traj.is_empty() {
            return (collision_free_dense(model, checker, traj), false);
        }
        // The passive state at each sample as the integration sets it; `done` once it has
        // stopped (finished, failed or told to stop), `stop` where the checks need no more.
        let states: Vec<OnceLock<[f64; 4]>> = (0..traj.len()).map(|_| OnceLock::new()).collect();
        let (done, stop) = (AtomicBool::new(false), AtomicBool::new(false));
        let mut check_checker = checker.clone();
        // The integration is the first closure: without a free core it runs to its end
        // before the checks start, so they never wait for it.
        let (tail, (planned, motion)) = crate::par::join(
            || {
                let swung = self.swing_with(model, traj, |k, y| {
                    let _ = states[k].set(*y);
                    !stop.load(Ordering::Relaxed)
                });
                done.store(true, Ordering::Release);
                match swung {
                    Ok(swung) if !stop.load(Ordering::Relaxed) => {
                        Some(self.settling_verdict(model, checker, &swung))
                    }
                    _ => None,
                }
            },
            || {
                let planned = collision_free_dense(model, &mut check_checker, traj);
                if !planned {
                    stop.store(true, Ordering::Relaxed);
                    return (false, false);
                }
                // Sample `k`'s passive state, waiting for the integration; `None` where it
                // stopped before reaching `k`.
                let state = |k: usize| loop {
                    if let Some(y) = states[k].get() {
                        return Some(*y);
                    }
                    if done.load(Ordering::Acquire) {
                        return states[k].get().copied();
                    }
                    std::hint::spin_loop();
                };
                let mut swung = traj.clone();
                let mut known = 0;
                let motion =
                    grapple_points_collision_free(model, &mut check_checker, &mut swung, |swung, last| {
                        while known <= last {
                            let Some(y) = state(known) else { return false };
                            set_passive(&mut swung.q[known], &mut swung.qd[known], &y);
                            known += 1;
                        }
                        true
                    });
                if !motion {
                    stop.store(true, Ordering::Relaxed);
                }
                (true, motion)
            },
        );
        (planned, planned && motion && tail == Some(true))
    }

    /// The settling part of [`Self::collision_free`] alone, for a `traj` that the replay
    /// reproduces: a trajectory with controls sampled at `Ts` whose passive joints already
    /// follow the discrete model (4.10) from its first state ([`crate::dynamics::step`]
    /// with its own controls: a control-net rollout, an MPC plan, a rollout with a solved
    /// tail). For those, [`Self::swing`] returns `traj` itself (`tests/hybrid.rs`), so
    /// `collision_free_dense(traj) && settling_collision_free(traj)` is the verdict of
    /// [`Self::collision_free`] without replaying the motion. `false` for any other
    /// trajectory (no controls, not at `Ts`, or a fixed [`PassiveModel::Continuous`]),
    /// where the motion must be replayed.
    pub fn settling_collision_free(
        &mut self,
        model: &Model,
        checker: &mut CollisionChecker,
        traj: &Trajectory,
    ) -> bool {
        if check_input(traj).is_err() || self.passive_model(model, traj) != PassiveModel::Discrete {
            return false;
        }
        self.settling_verdict(model, checker, traj)
    }

    /// The swinging trajectory alone (no validation, no settling): `traj` with q5, q6 and
    /// their rates integrated as [`Self::replay`] does.
    pub fn swing(&mut self, model: &Model, traj: &Trajectory) -> Result<Trajectory, SwingError> {
        self.swing_with(model, traj, |_, _| true)
    }

    /// [`Self::swing`], showing `on_sample(k, y)` the passive state `y` (q5, q6 and their
    /// rates) of each sample `k` as it is integrated; where it returns `false` the
    /// integration stops there, and the result has the passive joints set up to `k` only.
    fn swing_with(
        &mut self,
        model: &Model,
        traj: &Trajectory,
        mut on_sample: impl FnMut(usize, &[f64; 4]) -> bool,
    ) -> Result<Trajectory, SwingError> {
        let (passive, mut out, mut y) = self.swing_start(model, traj)?;
        if !on_sample(0, &y) {
            return Ok(out);
        }
        for k in 0..traj.len() - 1 {
            y = self.swing_interval(model, traj, passive, k, &y)?;
            set_passive(&mut out.q[k + 1], &mut out.qd[k + 1], &y);
            if !on_sample(k + 1, &y) {
                break;
            }
        }
        Ok(out)
    }

    /// The start of [`Self::swing`]: the passive model, `traj` with the first sample's
    /// passive state set, and that state.
    fn swing_start(
        &mut self,
        model: &Model,
        traj: &Trajectory,
    ) -> Result<(PassiveModel, Trajectory, [f64; 4]), SwingError> {
        check_input(traj)?;
        let passive = self.passive_model(model, traj);
        if passive == PassiveModel::Discrete && !at_ts(model, traj.dt) {
            return Err(SwingError::NotAtTs { dt: traj.dt, ts: model.sampling_time });
        }
        let mut out = traj.clone();
        let y = match traj.u {
            Some(_) => passive_state(&traj.q[0], &traj.qd[0]),
            None => {
                let eq = hanging_equilibrium(model, &actuated_part(&traj.q[0]));
                [eq.q5, eq.q6, 0.0, 0.0]
            }
        };
        set_passive(&mut out.q[0], &mut out.qd[0], &y);
        Ok((passive, out, y))
    }

    /// One interval of [`Self::swing`]: the passive state at sample `k + 1` from `y` at `k`.
    fn swing_interval(
        &mut self,
        model: &Model,
        traj: &Trajectory,
        passive: PassiveModel,
        k: usize,
        y: &[f64; 4],
    ) -> Result<[f64; 4], SwingError> {
        let u = match &traj.u {
            Some(u) => u[k],
            None => {
                let a = traj.acceleration(k);
                ActuatedVector::from_fn(|i, _| a[ACTUATED[i]])
            }
        };
        let iv = Interval { q: traj.q[k], qd: traj.qd[k], u };
        let y = match passive {
            PassiveModel::Discrete => {
                let (q, qd) = iv.at(0.0, y);
                passive_state_of(&step(model, &mut self.data, &join_state(&q, &qd), &u))
            }
            PassiveModel::Continuous => self.rk4(model, &iv, y, traj.dt),
        };
        if y.iter().any(|v| !v.is_finite()) {
            return Err(SwingError::Diverged((k + 1) as f64 * traj.dt));
        }
        Ok(y)
    }

    /// RK4 steps per interval of `dt` s.
    pub fn substeps(&self, dt: f64) -> usize {
        let h = self.settings.max_substep_s;
        if h.is_finite() && h > 0.0 { ((dt / h) * (1.0 - 1e-12)).ceil().max(1.0) as usize } else { 1 }
    }

    /// RK4 over one interval of length `dt` in [`Self::substeps`] steps.
    ///
    /// A stage at the same `τ` as the one before it (RK4's second and third stages) has the
    /// same actuated position, rate and control, bit for bit (they depend on `τ` alone):
    /// the bodies before the grapple's subtree are kept from that stage
    /// ([`non_actuated_acceleration_on_fixed_base`], bit for bit the full dynamics), and only
    /// the subtree is computed.
    fn rk4(&mut self, model: &Model, iv: &Interval, y0: &[f64; 4], dt: f64) -> [f64; 4] {
        let n = self.substeps(dt);
        let data = &mut self.data;
        let mut last_tau: Option<f64> = None;
        rk4_steps(n, y0, dt, None, |tau: f64, y: &[f64; 4]| -> [f64; 4] {
            let (q, qd) = iv.at(tau, y);
            let a: NonActuatedVector = if last_tau.is_some_and(|t| t.to_bits() == tau.to_bits()) {
                non_actuated_acceleration_on_fixed_base(model, data, &q, &qd, &iv.u)
            } else {
                non_actuated_acceleration(model, data, &q, &qd, &iv.u)
            };
            last_tau = Some(tau);
            [y[2], y[3], a[0], a[1]]
        })
    }

    /// [`Self::rk4`] with the full dynamics at every stage: the reference it is held to.
    #[cfg(test)]
    fn rk4_general(&mut self, model: &Model, iv: &Interval, y0: &[f64; 4], dt: f64) -> [f64; 4] {
        let n = self.substeps(dt);
        let data = &mut self.data;
        rk4_steps(n, y0, dt, None, |tau: f64, y: &[f64; 4]| -> [f64; 4] {
            let (q, qd) = iv.at(tau, y);
            let a: NonActuatedVector = non_actuated_acceleration(model, data, &q, &qd, &iv.u);
            [y[2], y[3], a[0], a[1]]
        })
    }

    /// [`Self::rk4`] for the crane at rest (`iv` with zero actuated velocity and
    /// acceleration) on the fixed base primed in `tail_data` ([`Self::settle`]), with the
    /// first stage `k1` at `y0` given ([`Self::stage_and_energy`]): the same stages, bit
    /// for bit.
    fn rk4_on_fixed_base(
        &mut self,
        model: &Model,
        iv: &Interval,
        y0: &[f64; 4],
        k1: &[f64; 4],
        dt: f64,
    ) -> [f64; 4] {
        let n = self.substeps(dt);
        let data = &mut self.tail_data;
        rk4_steps(n, y0, dt, Some(k1), |tau: f64, y: &[f64; 4]| -> [f64; 4] {
            let (q, qd) = iv.at(tau, y);
            let a: NonActuatedVector = non_actuated_acceleration_on_fixed_base(model, data, &q, &qd, &iv.u);
            [y[2], y[3], a[0], a[1]]
        })
    }

    /// The RK4 right-hand side at `y` (crane at rest, fixed base) and the normalised
    /// energy there, from one pass over the grapple's subtree.
    fn stage_and_energy(
        &mut self,
        model: &Model,
        energy: &FixedCraneEnergy,
        iv: &Interval,
        y: &[f64; 4],
    ) -> ([f64; 4], f64) {
        let (q, qd) = iv.at(0.0, y);
        let (a, d) = non_actuated_on_fixed_base_and_mass(model, &mut self.tail_data, &q, &qd, &iv.u);
        ([y[2], y[3], a[0], a[1]], energy.normalized_with_block(model, &self.tail_data, &d, &qd))
    }
}

/// Classic RK4 over `dt` in `n` equal steps of `y' = f(τ, y)`, `τ` from the interval's
/// start; `first_k1`: `f(0, y0)` if already known.
fn rk4_steps(
    n: usize,
    y0: &[f64; 4],
    dt: f64,
    first_k1: Option<&[f64; 4]>,
    mut f: impl FnMut(f64, &[f64; 4]) -> [f64; 4],
) -> [f64; 4] {
    let h = dt / n as f64;
    let mut y = *y0;
    let add = |y: &[f64; 4], k: &[f64; 4], s: f64| std::array::from_fn::<f64, 4, _>(|i| y[i] + s * k[i]);
    for s in 0..n {
        let tau = s as f64 * h;
        let k1 = match first_k1 {
            Some(k1) if s == 0 => *k1,
            _ => f(tau, &y),
        };
        let k2 = f(tau + 0.5 * h, &add(&y, &k1, 0.5 * h));
        let k3 = f(tau + 0.5 * h, &add(&y, &k2, 0.5 * h));
        let k4 = f(tau + h, &add(&y, &k3, h));
        y = std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    y
}

/// The settling tail's start: the last sample's configuration and rates, and those rates
/// with the actuated joints at rest (the crane stopped at its last sample).
fn rest_at_end(trajectory: &Trajectory) -> (JointVector, JointVector, JointVector) {
    let (q_end, qd_end) =
        (*trajectory.q.last().expect("not empty"), *trajectory.qd.last().expect("not empty"));
    let mut qd_rest = qd_end;
    for &i in &ACTUATED {
        qd_rest[i] = 0.0;
    }
    (q_end, qd_end, qd_rest)
}

/// Number of points checked on a settling tail of `len` samples ([`tail_point`]).
fn tail_point_count(len: usize) -> usize {
    (2 * len).saturating_sub(1)
}

/// Point `i` of those checked on a settling tail, in time order: every sample and the
/// midpoint of every interval (the crane is at rest, only the grapple moves: a few
/// centimetres per sample at most); positions and rates as [`Trajectory::sample`]
/// interpolates them.
fn tail_point(settling: &Trajectory, i: usize) -> (JointVector, JointVector) {
    if i.is_multiple_of(2) {
        (settling.q[i / 2], settling.qd[i / 2])
    } else {
        settling.sample_in(i / 2, 0.5 * settling.dt)
    }
}

/// The crane bodies of `checker` fixed to the grapple's subtree (the model bodies from
/// the first passive joint's on): the only ones that move while the crane is at rest.
fn grapple_bodies(model: &Model, checker: &CollisionChecker) -> Vec<usize> {
    let first = first_non_actuated_body(model).unwrap_or(0);
    checker.crane_bodies_on(&(first..model.bodies.len()).collect::<Vec<_>>())
}

/// The grapple's part of `collision_free_dense(swung)`: the pairs of the crane bodies on
/// the grapple's subtree, at the same points. For a swinging trajectory whose plan passed
/// its own dense check (same actuated joints at every point), this is the swinging
/// motion's dense verdict: the other bodies' pairs are the plan's. `swung` may still be
/// being integrated: `fill(swung, k)` sets its passive joints at least up to sample `k`
/// before a point needs them (`false`: they never will be, which counts as a collision).
fn grapple_points_collision_free(
    model: &Model,
    checker: &mut CollisionChecker,
    swung: &mut Trajectory,
    mut fill: impl FnMut(&mut Trajectory, usize) -> bool,
) -> bool {
    let grapple = grapple_bodies(model, checker);
    let mut data = Data::new(model);
    let n = MIN_VALIDATION_POINTS.max(swung.len());
    let duration = swung.duration();
    let last = swung.len() - 1;
    (0..n).all(|i| {
        let t = if n > 1 { duration * i as f64 / (n - 1) as f64 } else { 0.0 };
        // `Trajectory::sample` reads samples `k` and `k + 1` around `t`.
        let k = ((t / swung.dt).clamp(0.0, last as f64).floor() as usize + 1).min(last);
        if !fill(swung, k) {
            return false;
        }
        let q = swung.sample(t).0;
        forward_kinematics(model, &mut data, &q);
        checker.collision_free_bodies_after_fk(model, &data, &q, &grapple)
    })
}

fn at_ts(model: &Model, dt: f64) -> bool {
    (dt - model.sampling_time).abs() <= 1e-9 * model.sampling_time
}

fn check_input(traj: &Trajectory) -> Result<(), SwingError> {
    if traj.is_empty() || traj.qd.len() != traj.len() {
        return Err(SwingError::Empty);
    }
    if !(traj.dt.is_finite() && traj.dt > 0.0) {
        return Err(SwingError::BadStep(traj.dt));
    }
    if let Some(k) =
        (0..traj.len()).find(|&k| traj.q[k].iter().chain(traj.qd[k].iter()).any(|v| !v.is_finite()))
    {
        return Err(SwingError::NonFinite(k));
    }
    if let Some(u) = &traj.u
        && (u.len() + 1 != traj.len() || u.iter().any(|u| u.iter().any(|v| !v.is_finite())))
    {
        return Err(SwingError::NonFinite(
            u.iter().position(|u| u.iter().any(|v| !v.is_finite())).unwrap_or(0),
        ));
    }
    Ok(())
}

/// `[q5, q6, q̇5, q̇6]`.
fn passive_state(q: &JointVector, qd: &JointVector) -> [f64; 4] {
    let [i5, i6] = NON_ACTUATED;
    [q[i5], q[i6], qd[i5], qd[i6]]
}

fn passive_state_of(x: &State) -> [f64; 4] {
    let (q, qd) = split_state(x);
    passive_state(&q, &qd)
}

fn set_passive(q: &mut JointVector, qd: &mut JointVector, y: &[f64; 4]) {
    let [i5, i6] = NON_ACTUATED;
    (q[i5], q[i6], qd[i5], qd[i6]) = (y[0], y[1], y[2], y[3]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::assemble;
    use crate::scene::Scenario;
    use rand::{Rng, SeedableRng};
    use std::f64::consts::PI;

    /// The swing's RK4 that keeps the bodies before the grapple's subtree between stages
    /// at the same `τ` is the full dynamics at every stage, bit for bit: random intervals
    /// (actuated rates and controls, the grapple deflected and swinging), 1 to 5 RK4 steps
    /// per interval.
    #[test]
    fn swing_rk4_is_the_general_rk4_bit_for_bit() {
        let model = Model::default_crane();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        let mut replay = SwingReplay::new(&model);
        for k in 0..200 {
            let qa = model.limits.sample_actuated(&mut rng);
            let eq = hanging_equilibrium(&model, &qa);
            let q = assemble(&qa, eq.q5 + rng.random_range(-0.6..0.6), eq.q6 + rng.random_range(-0.4..0.4));
            let mut qd = JointVector::zeros();
            for &i in &ACTUATED {
                qd[i] = rng.random_range(-0.3..0.3);
            }
            let u =
                ActuatedVector::from_fn(|i, _| rng.random_range(-1.0..1.0) * model.limits.acceleration[i]);
            let y = [
                q[NON_ACTUATED[0]],
                q[NON_ACTUATED[1]],
                rng.random_range(-0.8..0.8),
                rng.random_range(-0.5..0.5),
            ];
            let iv = Interval { q, qd, u };
            let dt = [0.02, 0.02, 0.05, 0.1][k % 4];
            let fast = replay.rk4(&model, &iv, &y, dt);
            let general = replay.rk4_general(&model, &iv, &y, dt);
            assert_eq!(fast.map(f64::to_bits), general.map(f64::to_bits), "interval {k}, dt {dt}");
        }
    }

    /// One-sample trajectories: random actuated configurations (some with actuated
    /// velocities, which the tail zeroes), the grapple deflected and swinging.
    fn deflected_states(model: &Model, n: usize, seed: u64) -> Vec<Trajectory> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|k| {
                let qa = model.limits.sample_actuated(&mut rng);
                let eq = hanging_equilibrium(model, &qa);
                let d5 = rng.random_range(-0.6..0.6);
                let d6 = rng.random_range(-0.4..0.4);
                let q = assemble(&qa, eq.q5 + d5, eq.q6 + d6);
                let mut qd = JointVector::zeros();
                qd[NON_ACTUATED[0]] = rng.random_range(-0.8..0.8);
                qd[NON_ACTUATED[1]] = rng.random_range(-0.5..0.5);
                if k % 2 == 1 {
                    for &i in &ACTUATED {
                        qd[i] = rng.random_range(-0.2..0.2);
                    }
                }
                // Every third at Ts = 0.1 s (an MPC plan's tail: 5 RK4 steps per sample).
                let dt = if k % 3 == 2 { model.sampling_time } else { SwingSettings::DEFAULT_MAX_SUBSTEP_S };
                Trajectory { dt, q: vec![q], qd: vec![qd], u: None }
            })
            .collect()
    }

    /// The settling tail on the fixed base (kinematics and RNEA forward pass of the
    /// crane's bodies kept, the grapple's subtree only per stage) is the general one bit
    /// for bit: 10 s tails that never settle (threshold 0) and tails to the default
    /// threshold, from deflected swinging states.
    #[test]
    fn fixed_base_tail_is_the_general_tail_bit_for_bit() {
        let model = Model::default_crane();
        for settings in [
            SwingSettings { settle_energy: 0.0, settle_cap_s: 10.0, ..Default::default() },
            SwingSettings { settle_cap_s: 30.0, ..Default::default() },
        ] {
            let mut fast = SwingReplay::with_settings(&model, settings);
            let mut general = SwingReplay::with_settings(&model, settings);
            for traj in deflected_states(&model, 12, 7) {
                let a = fast.settle(&model, &traj).unwrap();
                let b = general.settle_general(&model, &traj).unwrap();
                assert_eq!(a, b, "fast tail = general tail");
                if settings.settle_energy == 0.0 {
                    assert_eq!(a.0.duration().round(), 10.0, "a 10 s tail");
                    let swing = a.0.q.iter().map(|q| (q[NON_ACTUATED[0]] - traj.q[0][NON_ACTUATED[0]]).abs());
                    assert!(swing.fold(0.0, f64::max) > 0.1, "the grapple swings");
                }
            }
        }
    }

    /// The tail's collision verdict (full check at the first point, the grapple's crane
    /// bodies alone at the later points as they are integrated) is the check of every
    /// tail point with every body, on tails near the wall, the truck and the ground; both
    /// verdicts occur. So it is with the certificate retried as the energy falls.
    #[test]
    fn tail_verdict_is_the_full_check() {
        let model = Model::default_crane();
        let settings = SwingSettings { settle_cap_s: 6.0, ..Default::default() };
        let (mut free, mut colliding) = (0, 0);
        for (k, scenario) in
            [Scenario::wall(2.0), Scenario::none(), Scenario::wall(3.0)].into_iter().enumerate()
        {
            let mut checker = CollisionChecker::new(&model, &scenario.scene());
            let grapple = grapple_bodies(&model, &checker);
            let mut replay = SwingReplay::with_settings(&model, settings);
            let mut data = Data::new(&model);
            for traj in deflected_states(&model, 40, 100 + k as u64) {
                let (settling, _, _) = replay.settle(&model, &traj).unwrap();
                let full = (0..tail_point_count(settling.len()))
                    .all(|i| checker.collision_free(&model, &mut data, &tail_point(&settling, i).0));
                let first = checker.collision_free(&model, &mut data, &settling.q[0]);
                for certify in [false, true] {
                    let fast = first && replay.tail_verdict(&model, &mut checker, &traj, &grapple, certify);
                    assert_eq!(fast, full, "certify {certify}");
                }
                free += usize::from(full);
                colliding += usize::from(!full);
            }
        }
        assert!(free > 5 && colliding > 5, "{free} free, {colliding} colliding");
    }

    /// The settling certificate is sound and useful: where it holds, the integrated tail
    /// (20 s, not stopped at settling) keeps at least its margin to the scene, and so does
    /// every configuration sampled at random (over the whole turn of q5, q6) whose
    /// potential is within the state's kinetic energy of its own; it holds on many of the
    /// deflected swinging states near the wall, the truck and the ground and fails on some.
    #[test]
    fn settling_certificate_is_sound() {
        use crate::kinematics::potential_energy;
        use crate::planners::settle_bound::{CLEAR_MARGIN_M, settling_clear};
        let model = Model::default_crane();
        let settings = SwingSettings { settle_energy: 0.0, settle_cap_s: 20.0, ..Default::default() };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let pendulum = model.bodies_moved_by(NON_ACTUATED[0]);
        let (mut certified, mut refused, mut sampled) = (0, 0, 0);
        for (k, scenario) in
            [Scenario::wall(2.0), Scenario::none(), Scenario::wall(3.0)].into_iter().enumerate()
        {
            let mut checker = CollisionChecker::new(&model, &scenario.scene());
            let grapple = grapple_bodies(&model, &checker);
            let mut replay = SwingReplay::with_settings(&model, settings);
            let mut data = Data::new(&model);
            for traj in deflected_states(&model, 40, 200 + k as u64) {
                let (q, _, qd) = rest_at_end(&traj);
                if !checker.collision_free(&model, &mut data, &q)
                    || !settling_clear(&model, &mut checker, &mut data, &q, &qd, &grapple)
                {
                    refused += 1;
                    continue;
                }
                certified += 1;
                // The grapple bodies' smallest signed distance at a configuration.
                let grapple_min = |checker: &mut CollisionChecker, data: &mut Data, q: &JointVector| {
                    checker
                        .signed_distances(&model, data, q)
                        .iter()
                        .filter(|p| grapple.contains(&p.body))
                        .map(|p| p.distance)
                        .fold(f64::INFINITY, f64::min)
                };
                let (settling, _, _) = replay.settle(&model, &traj).unwrap();
                for q1 in &settling.q {
                    let min = grapple_min(&mut checker, &mut data, q1);
                    assert!(min >= CLEAR_MARGIN_M, "tail clearance {min} m");
                }
                // The energy's sublevel set, sampled.
                let d = crba(&model, &mut data, &q);
                let [i5, i6] = NON_ACTUATED;
                let (w5, w6) = (qd[i5], qd[i6]);
                let kinetic =
                    0.5 * (d[(i5, i5)] * w5 * w5 + 2.0 * d[(i5, i6)] * w5 * w6 + d[(i6, i6)] * w6 * w6);
                forward_kinematics(&model, &mut data, &q);
                let v_now = potential_energy(&model, &data, &pendulum);
                for _ in 0..300 {
                    let mut q1 = q;
                    q1[i5] += rng.random_range(-PI..PI);
                    q1[i6] += rng.random_range(-PI..PI);
                    forward_kinematics(&model, &mut data, &q1);
                    if potential_energy(&model, &data, &pendulum) - v_now > kinetic {
                        continue;
                    }
                    sampled += 1;
                    let min = grapple_min(&mut checker, &mut data, &q1);
                    assert!(min >= CLEAR_MARGIN_M, "{min} m at a reachable {q1:?}");
                }
            }
        }
        assert!(certified > 20 && refused > 5 && sampled > 200, "{certified} / {refused} / {sampled}");
    }

    #[test]
    fn swing_angle_is_the_great_circle_distance() {
        // Pure q5 deviation from the equilibrium gives that deviation.
        let qa = ActuatedVector::new(0.0, 0.3, -0.2, 1.0, 0.0);
        let plumb = Limits::q5_hanging(qa[1], qa[2]);
        let q = assemble(&qa, plumb + 0.3, FRAC_PI_2);
        assert!((swing_angle(&q, [0.0, 0.0]) - 0.3).abs() < 1e-12);
        let q = assemble(&qa, plumb, FRAC_PI_2 - 0.2);
        assert!((swing_angle(&q, [0.0, 0.0]) - 0.2).abs() < 1e-12);
        let q = assemble(&qa, plumb + 0.1, FRAC_PI_2 + 0.05);
        assert!(swing_angle(&q, [0.1, 0.05]) < 1e-12);
        let q = assemble(&qa, plumb + PI / 2.0, FRAC_PI_2);
        assert!((swing_angle(&q, [-PI / 2.0, 0.0]) - PI).abs() < 1e-12);
    }
}
