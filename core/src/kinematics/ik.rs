//! Inverse kinematics for goal picking: actuated joints `qa = [q1 q2 q3 q4 q7]` that put
//! the gripper point (origin of DH frame 8) at a target with the grapple hanging at its
//! static equilibrium.
//!
//! Frames and units: the target is in the world frame (origin on the ground below the
//! slewing axis, z up, x towards the cab), metres; joint values in rad (q4 in m per
//! telescope stage).
//!
//! # Problem
//!
//! Three equations (the gripper position), four joints q1..q4 (q7 is given: it turns
//! the grapple about its own vertical axis and moves the gripper point only through the
//! tiny q7-dependence of the equilibrium). The one-dimensional self-motion is resolved by
//! a preference, a weighted distance in joint space,
//! `h(x) = ½ Σ ((x_i − x_pref,i) / range_i)²` over q1..q4 (`range_i` = width of the
//! control-safe position interval), minimised over all joint values inside the limits
//! that reach the target:
//! - without a seed, `x_pref` is the middle of the position limits of q2, q3, q4 (a
//!   posture as far from the limits as the target allows, which leaves the planners room
//!   in every direction); q1 is on the turn in `(−π, π]` (it equals the target's azimuth
//!   up to the millimetre-size sideways offset of the equilibrium);
//! - with a seed (typically the current or the start configuration), `x_pref` is the seed
//!   (clamped into the limits; its q7 is ignored), so the answer is the reaching
//!   configuration closest to it; q1 takes the turn `azimuth + 2kπ` inside the limits that
//!   is closest to the seed's q1 (q1's range ±3.71 rad is wider than a full turn).
//!
//! # Algorithm
//!
//! *Model.* The solver iterates on a cheap model of the gripper point: the **plumb**
//! kinematics (q5 = π/2 − q2 − q3, q6 = π/2, the grapple hanging straight down, whose
//! gripper point depends on q1..q4 only; Jacobian by the chain rule, dq5/dq2 = dq5/dq3 =
//! −1) plus an offset `δ` of the true equilibrium gripper point from the plumb one
//! (≤ ~2 cm: the equilibrium is within 1° of plumb). `δ` is measured with
//! [`hanging_equilibrium`] and kept in the slewing frame, turning with q1: in the plumb
//! pose the grapple's orientation relative to gravity is the same for every boom posture
//! up to the slew angle, so the equilibrium's deviation, and with it `δ` in the slewing
//! frame, depends on q7 alone (checked numerically: identical to 1e-12 rad for random
//! postures).
//!
//! *Outer loop, on the exact kinematics.* Measure `δ` at the first start (one equilibrium
//! solve), solve the model, evaluate the true gripper point at the result (a second
//! solve), re-measure `δ` there and repeat while the true error exceeds 1e-9 m and `δ`
//! changed. Thanks to the argument above one round normally suffices (final error
//! ~1e-10 m); where it did not hold exactly this is Newton's method with the plumb
//! Jacobian on the exact residual, contracting by about `|∂δ/∂x| / |J| ≈ 1e-3` per round.
//!
//! *Inner problem, on the model:*
//! 1. **reach** — projected Levenberg–Marquardt on `|g(x) − p|²` inside the position box
//!    (joints at a limit with the gradient pointing out are held; damping in the
//!    preference metric, so near a solution a step is the minimum-norm correction).
//!    Deterministic starts: the preferred posture first (q1 on its turn), then a fixed
//!    3 × 3 × 2 grid over q2, q3, q4 ordered by their distance to it; plus the same
//!    postures on the other q1 turn when q1 is within 0.05 rad of a limit, and from the
//!    opposite azimuth (reaching over the top) when the target is within 0.3 m of the
//!    slewing axis. The first start that reaches the target wins; if none does, the
//!    start that came closest is refined and gives the closest point.
//! 2. **prefer** — descent of `h` along the self-motion manifold: the step is the
//!    projection of `x_pref − x` onto the manifold's tangent (preference metric, joints at
//!    a limit that the step pushes out are held), scaled by a secant estimate of the
//!    manifold's curvature, then minimum-norm Gauss–Newton corrections back onto it;
//!    accepted on sufficient decrease of `h` (Armijo), backtracking otherwise.
//! 3. A joint limit can cut the manifold into pieces and stop the descent at the limit
//!    although another piece comes nearer `x_pref`; so when the answer holds q2, q3 or q4
//!    at a limit, the remaining starts are tried too and the lowest `h` wins.
//!
//! *Unreachable targets* are explained from the closest point and the workspace extremes
//! (maximum reach, highest and lowest gripper point; see [`workspace_envelope`]), each
//! found by projected Newton from the best point of a coarse grid, computed only when it
//! can decide the classification.
//!
//! The solution is deterministic (no randomness, no hidden state, no threads): the same
//! input gives a bit-identical output. Cost: about 0.1 ms for a reachable target (two
//! equilibrium solves and a few dozen forward kinematics), under 1 ms for an unreachable
//! one (all starts are tried for the closest point); see `benches/ik.rs`.
//!
//! # What it does not check
//!
//! Collisions (with the truck, obstacles, the ground) are not considered: the caller must
//! check the returned configuration with the scene module before using it as a goal.

use super::{forward_kinematics, gripper_jacobian, gripper_position, hanging_equilibrium};
use crate::model::{ActuatedVector, Data, JointVector, Model, assemble};
use nalgebra::{Matrix3, Matrix3x4, Matrix4, Vector3, Vector4};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Default accepted distance between the reached gripper point and the target, metres.
pub const DEFAULT_TOLERANCE: f64 = 1e-3;

/// Settings of [`solve_gripper_position_with`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkOptions {
    /// Largest accepted distance between the reached gripper point and the target,
    /// metres (> 0). The solver always converges as far as it can (≈ 1e-9 m for a
    /// reachable target); this only decides success for targets at the edge of the
    /// workspace.
    pub tolerance: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self { tolerance: DEFAULT_TOLERANCE }
    }
}

/// A configuration that puts the gripper point at the target.
#[derive(Clone, Debug, PartialEq)]
pub struct IkSolution {
    /// Actuated joints `[q1 q2 q3 q4 q7]` (rad, m for q4), inside the control-safe
    /// position limits of [`Model::limits`].
    pub qa: ActuatedVector,
    /// Full configuration `q1..q7` with q5, q6 at the static hanging equilibrium.
    pub q: JointVector,
    /// Gripper point reached with `q` (world frame, m).
    pub gripper: Vector3<f64>,
    /// Distance between [`IkSolution::gripper`] and the target, m.
    pub error: f64,
    /// Forward-kinematics evaluations of the plumb model used (cost indicator).
    pub evaluations: usize,
    /// Static-equilibrium solves used (cost indicator; one each outer round).
    pub equilibrium_solves: usize,
}

/// The reachable gripper point nearest to an unreachable target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closest {
    /// Gripper point (world frame, m), grapple at its static equilibrium.
    pub position: Vector3<f64>,
    /// Distance from the target, m.
    pub distance: f64,
    /// Actuated joints `[q1 q2 q3 q4 q7]` that reach [`Closest::position`], inside the
    /// limits.
    pub qa: ActuatedVector,
}

/// Why no configuration reaches the target. Every "unreachable" variant carries the
/// [`Closest`] reachable gripper point so that a GUI can show it (or snap to it).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IkError {
    /// An input is NaN or infinite; `input` names it (`"target x"`, `"q7"`, `"seed q2"`, …).
    #[error("{input} is {value}, not a finite number")]
    NonFinite { input: &'static str, value: f64 },
    /// [`IkOptions::tolerance`] is not a positive number.
    #[error("IK tolerance must be a positive number of metres, got {value}")]
    InvalidTolerance { value: f64 },
    /// The rotator angle is outside its position limits.
    #[error("rotator angle q7 = {q7:.4} rad is outside its limits [{lower:.4}, {upper:.4}] rad")]
    Q7OutOfRange { q7: f64, lower: f64, upper: f64 },
    /// The target is farther from the slewing axis than any gripper position.
    #[error(
        "target is {radius:.3} m from the slewing axis, beyond the crane's maximum reach of \
         {max_reach:.3} m; closest reachable gripper position is ({:.3}, {:.3}, {:.3}), {:.3} m away",
        .closest.position.x, .closest.position.y, .closest.position.z, .closest.distance
    )]
    BeyondReach { radius: f64, max_reach: f64, closest: Closest },
    /// The target is above every gripper position.
    #[error(
        "target height {height:.3} m is above the highest reachable gripper height of \
         {max_height:.3} m; closest reachable gripper position is ({:.3}, {:.3}, {:.3}), {:.3} m away",
        .closest.position.x, .closest.position.y, .closest.position.z, .closest.distance
    )]
    TooHigh { height: f64, max_height: f64, closest: Closest },
    /// The target is below every gripper position.
    #[error(
        "target height {height:.3} m is below the lowest reachable gripper height of \
         {min_height:.3} m; closest reachable gripper position is ({:.3}, {:.3}, {:.3}), {:.3} m away",
        .closest.position.x, .closest.position.y, .closest.position.z, .closest.distance
    )]
    TooLow { height: f64, min_height: f64, closest: Closest },
    /// The target is nearer the slewing axis than the gripper can come there (the booms
    /// cannot fold back that far); `closest_radius` is the closest point's distance from
    /// the axis.
    #[error(
        "target is {radius:.3} m from the slewing axis, too close to the slewing column (the booms \
         cannot fold back that far); closest reachable gripper position is ({:.3}, {:.3}, {:.3}), \
         {closest_radius:.3} m from the axis and {:.3} m away",
        .closest.position.x, .closest.position.y, .closest.position.z, .closest.distance
    )]
    TooCloseToColumn { radius: f64, closest_radius: f64, closest: Closest },
    /// Out of reach for another reason (e.g. far out *and* high up).
    #[error(
        "target ({:.3}, {:.3}, {:.3}) is out of reach: closest reachable gripper position is \
         ({:.3}, {:.3}, {:.3}), {:.3} m away",
        .target.x, .target.y, .target.z,
        .closest.position.x, .closest.position.y, .closest.position.z, .closest.distance
    )]
    Unreachable { target: Vector3<f64>, closest: Closest },
    /// The numerics broke down (non-finite kinematics); should not happen for a valid model.
    #[error("inverse kinematics failed numerically: {reason}")]
    Numerical { reason: &'static str },
}

impl IkError {
    /// The closest reachable gripper point, for the "unreachable" variants.
    pub fn closest(&self) -> Option<&Closest> {
        match self {
            IkError::BeyondReach { closest, .. }
            | IkError::TooHigh { closest, .. }
            | IkError::TooLow { closest, .. }
            | IkError::TooCloseToColumn { closest, .. }
            | IkError::Unreachable { closest, .. } => Some(closest),
            _ => None,
        }
    }
}

/// Extent of the gripper workspace (grapple at its static equilibrium) over the
/// control-safe position limits, for a given rotator angle. Rotationally symmetric about
/// the slewing axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Envelope {
    /// Largest horizontal distance of the gripper point from the slewing axis, m.
    pub max_reach: f64,
    /// Highest gripper point above the ground, m.
    pub max_height: f64,
    /// Lowest gripper point, m (negative: below the ground the truck stands on).
    pub min_height: f64,
}

/// Actuated joints that put the gripper point at `target` (world frame, m) with the
/// rotator at `q7` (rad) and the grapple hanging at its static equilibrium, within
/// [`DEFAULT_TOLERANCE`].
///
/// `seed`: `None` prefers a mid-range posture, `Some(qa)` the reaching configuration
/// closest to `qa` (its q7 is ignored); see the [module docs](self). Collisions are not
/// checked: the caller must.
pub fn solve_gripper_position(
    model: &Model,
    target: &Vector3<f64>,
    q7: f64,
    seed: Option<&ActuatedVector>,
) -> Result<IkSolution, IkError> {
    solve_gripper_position_with(model, target, q7, seed, &IkOptions::default())
}

/// [`solve_gripper_position`] with explicit [`IkOptions`].
pub fn solve_gripper_position_with(
    model: &Model,
    target: &Vector3<f64>,
    q7: f64,
    seed: Option<&ActuatedVector>,
    options: &IkOptions,
) -> Result<IkSolution, IkError> {
    validate(model, target, q7, seed, options)?;
    let mut arm = Arm::new(model, q7);
    let (solve_target, pref, starts) = arm.prepare(target, seed);
    let (x, gripper, q) = arm.solve(&solve_target, &pref, &starts)?;
    let error = (gripper - target).norm();
    if error <= options.tolerance {
        let qa = arm.actuated(&x);
        return Ok(IkSolution {
            qa,
            q,
            gripper,
            error,
            evaluations: arm.evaluations,
            equilibrium_solves: arm.equilibrium_solves,
        });
    }
    let closest = Closest { position: gripper, distance: error, qa: arm.actuated(&x) };
    Err(arm.explain(target, closest))
}

/// Extent of the gripper workspace for rotator angle `q7` (rad); see [`Envelope`].
pub fn workspace_envelope(model: &Model, q7: f64) -> Envelope {
    let mut arm = Arm::new(model, q7);
    let mid = (arm.lo + arm.hi) * 0.5;
    let (exact, _) = arm.exact(&mid);
    arm.calibrate(&mid, &exact);
    arm.envelope()
}

fn validate(
    model: &Model,
    target: &Vector3<f64>,
    q7: f64,
    seed: Option<&ActuatedVector>,
    options: &IkOptions,
) -> Result<(), IkError> {
    for (input, value) in [("target x", target.x), ("target y", target.y), ("target z", target.z), ("q7", q7)]
    {
        if !value.is_finite() {
            return Err(IkError::NonFinite { input, value });
        }
    }
    if let Some(seed) = seed {
        const NAMES: [&str; 5] = ["seed q1", "seed q2", "seed q3", "seed q4", "seed q7"];
        for (input, &value) in NAMES.iter().zip(seed.iter()) {
            if !value.is_finite() {
                return Err(IkError::NonFinite { input, value });
            }
        }
    }
    if !(options.tolerance > 0.0 && options.tolerance.is_finite()) {
        return Err(IkError::InvalidTolerance { value: options.tolerance });
    }
    let (lower, upper) = (model.limits.position_lower[6], model.limits.position_upper[6]);
    if !(lower..=upper).contains(&q7) {
        return Err(IkError::Q7OutOfRange { q7, lower, upper });
    }
    Ok(())
}

/// Distance at which the inner (plumb) problem counts as solved, m.
const INNER_TOL: f64 = 1e-10;
/// Distance at which the outer (exact) iteration stops, m.
const OUTER_TOL: f64 = 1e-9;
/// Most outer rounds (equilibrium solves).
const MAX_OUTER: usize = 8;
/// Most Levenberg–Marquardt iterations per start (a reachable target takes about 5–20;
/// more means crawling towards a closest point that the warm-started outer rounds refine).
const MAX_LM: usize = 60;
/// Relative cost gain per step below which a start counts as settled at a closest point
/// during the multi-start search (the best one is then refined to full precision).
const SETTLED_GAIN: f64 = 1e-6;
/// The same for the extra starts tried once a solution is known.
const MAX_LM_ALTERNATIVE: usize = 25;
/// Most accepted descent steps along the self-motion.
const MAX_PREFER: usize = 60;
/// The self-motion descent stops when its step is below this, in units of the joint
/// ranges (1e-9 of a range is ~1e-9 rad or m: far below anything that matters).
const PREFER_TOL: f64 = 1e-9;
/// Most Gauss–Newton corrections back onto the self-motion manifold per trial step.
const MAX_CORRECT: usize = 8;
/// Targets farther than this from the world origin (m) are pulled in along their
/// direction for the closest-point search, to keep the arithmetic well scaled; the
/// closest point of such a target is the same for all practical purposes.
const FAR_AWAY: f64 = 1e4;
/// Within this horizontal distance of the slewing axis (m) the booms may also reach the
/// target over the top, from the opposite azimuth.
const OVER_THE_TOP: f64 = 0.3;

/// Joint values q1..q4 (rad, m for q4).
type X = Vector4<f64>;

/// Solver state for one query: the model, one scratch `Data`, the bounds and the
/// preference metric of q1..q4.
struct Arm<'m> {
    model: &'m Model,
    data: Data,
    q7: f64,
    lo: X,
    hi: X,
    /// Preference weights `1 / range_i²`.
    w: X,
    /// Offset of the equilibrium gripper point from the plumb one, in the slewing frame
    /// (world rotated by q1), m; see [`Arm::modelled`].
    offset: Vector3<f64>,
    evaluations: usize,
    equilibrium_solves: usize,
}

impl<'m> Arm<'m> {
    fn new(model: &'m Model, q7: f64) -> Self {
        let l = &model.limits;
        let lo = X::new(l.position_lower[0], l.position_lower[1], l.position_lower[2], l.position_lower[3]);
        let hi = X::new(l.position_upper[0], l.position_upper[1], l.position_upper[2], l.position_upper[3]);
        // A degenerate (zero-width) range would give an infinite weight; 1e-6 keeps the
        // metric finite and still pins such a joint.
        let w = (hi - lo).map(|r| 1.0 / r.max(1e-6).powi(2));
        let offset = Vector3::zeros();
        Arm { model, data: Data::new(model), q7, lo, hi, w, offset, evaluations: 0, equilibrium_solves: 0 }
    }

    fn actuated(&self, x: &X) -> ActuatedVector {
        ActuatedVector::new(x[0], x[1], x[2], x[3], self.q7)
    }

    fn clamp(&self, x: &X) -> X {
        X::from_fn(|i, _| x[i].clamp(self.lo[i], self.hi[i]))
    }

    fn preference(&self, x: &X, pref: &X) -> f64 {
        0.5 * (x - pref).component_mul(&(x - pref)).dot(&self.w)
    }

    /// Plumb-model configuration: the grapple hanging straight down.
    fn plumb_configuration(&self, x: &X) -> JointVector {
        assemble(&self.actuated(x), FRAC_PI_2 - x[1] - x[2], FRAC_PI_2)
    }

    /// Gripper point of the plumb model (world, m) and its Jacobian w.r.t. q1..q4 by the
    /// chain rule through q5 = π/2 − q2 − q3 (q6 is constant, q7 moves the point not at all).
    fn plumb(&mut self, x: &X) -> (Vector3<f64>, Matrix3x4<f64>) {
        self.evaluations += 1;
        let q = self.plumb_configuration(x);
        forward_kinematics(self.model, &mut self.data, &q);
        let p = gripper_position(self.model, &self.data);
        let j7 = gripper_jacobian(self.model, &self.data);
        let c5 = j7.column(4);
        let j = Matrix3x4::from_columns(&[
            j7.column(0).into_owned(),
            j7.column(1) - c5,
            j7.column(2) - c5,
            j7.column(3).into_owned(),
        ]);
        (p, j)
    }

    /// The model the inner problem solves: plumb gripper point plus [`Arm::offset`]
    /// turned with q1 (world, m), and its Jacobian.
    ///
    /// Why this is (nearly) exact: in the plumb pose the grapple's orientation relative to
    /// gravity is the same for every boom posture up to the slew angle, so the equilibrium's
    /// deviation from plumb, and with it the offset in the slewing frame, depends on q7
    /// alone. The outer iteration does not rely on this; it only makes it converge in one
    /// round.
    fn modelled(&mut self, x: &X) -> (Vector3<f64>, Matrix3x4<f64>) {
        let (p, mut j) = self.plumb(x);
        let offset = slew(x[0]) * self.offset;
        let mut c1 = j.column_mut(0);
        c1 += Vector3::z().cross(&offset);
        (p + offset, j)
    }

    /// Set [`Arm::offset`] from the exact gripper point `exact` at `x`.
    fn calibrate(&mut self, x: &X, exact: &Vector3<f64>) {
        let (plumb, _) = self.plumb(x);
        self.offset = slew(-x[0]) * (exact - plumb);
    }

    /// Gripper point with the grapple at its static equilibrium, and the full configuration.
    fn exact(&mut self, x: &X) -> (Vector3<f64>, JointVector) {
        self.equilibrium_solves += 1;
        let qa = self.actuated(x);
        let eq = hanging_equilibrium(self.model, &qa);
        let q = assemble(&qa, eq.q5, eq.q6);
        forward_kinematics(self.model, &mut self.data, &q);
        (gripper_position(self.model, &self.data), q)
    }

    /// Target used for solving, preferred posture and the ordered list of starts.
    fn prepare(&self, target: &Vector3<f64>, seed: Option<&ActuatedVector>) -> (Vector3<f64>, X, Vec<X>) {
        let norm = target.norm();
        let solve_target = if norm > FAR_AWAY { target * (FAR_AWAY / norm) } else { *target };
        let azimuth = solve_target.y.atan2(solve_target.x);
        // The turn of q1 nearest the reference that lies inside the limits (the principal
        // azimuth always does: the q1 range is wider than ±π).
        let turn = |reference: f64, angle: f64| -> f64 {
            [angle - TAU, angle, angle + TAU, angle - 2.0 * TAU, angle + 2.0 * TAU]
                .into_iter()
                .filter(|c| (self.lo[0]..=self.hi[0]).contains(c))
                .fold(None, |best: Option<f64>, c| match best {
                    Some(b) if (b - reference).abs() <= (c - reference).abs() => Some(b),
                    _ => Some(c),
                })
                .unwrap_or_else(|| angle.clamp(self.lo[0], self.hi[0]))
        };
        let mid = (self.lo + self.hi) * 0.5;
        let pref = match seed {
            Some(s) => self.clamp(&X::new(s[0], s[1], s[2], s[3])),
            None => X::new(turn(0.0, azimuth), mid[1], mid[2], mid[3]),
        };
        let q1 = turn(pref[0], azimuth);
        let mut start = pref;
        start[0] = q1;
        // Fixed grid over q2, q3, q4 (fractions of their ranges), nearest to the
        // preference first; the sort is stable, so the order is deterministic.
        let mut grid: Vec<X> = Vec::with_capacity(18);
        for f2 in [0.15, 0.5, 0.85] {
            for f3 in [0.15, 0.5, 0.85] {
                for f4 in [0.2, 0.8] {
                    let at = |i: usize, f: f64| self.lo[i] + f * (self.hi[i] - self.lo[i]);
                    grid.push(X::new(q1, at(1, f2), at(2, f3), at(3, f4)));
                }
            }
        }
        grid.sort_by(|a, b| self.preference(a, &start).total_cmp(&self.preference(b, &start)));
        let mut starts = vec![start];
        starts.extend(grid);
        let primary = starts.len();
        let also_from = |q1_other: f64, starts: &mut Vec<X>| {
            let copies: Vec<X> =
                starts[..primary].iter().map(|s| X::new(q1_other, s[1], s[2], s[3])).collect();
            starts.extend(copies);
        };
        // Right at a q1 limit the lateral millimetres of the equilibrium offset may need
        // q1 a hair beyond it: then the other turn, if there is one, reaches the target.
        let other_turn = turn(q1 - q1.signum() * TAU, azimuth);
        if (q1 - self.lo[0]).min(self.hi[0] - q1) < 0.05 && other_turn != q1 {
            also_from(other_turn, &mut starts);
        }
        if solve_target.xy().norm() < OVER_THE_TOP {
            also_from(turn(q1, azimuth + PI), &mut starts);
        }
        (solve_target, pref, starts)
    }

    /// Outer iteration on the exact kinematics. Returns the joints, the exact gripper
    /// point and the full configuration (closest point if the target is out of reach).
    fn solve(
        &mut self,
        target: &Vector3<f64>,
        pref: &X,
        starts: &[X],
    ) -> Result<(X, Vector3<f64>, JointVector), IkError> {
        // Offset at the first start (which, by the argument in [`Arm::modelled`], is the
        // offset everywhere for this rotator angle).
        let first = starts.first().copied().unwrap_or_else(|| (self.lo + self.hi) * 0.5);
        let (exact, _) = self.exact(&first);
        self.calibrate(&first, &exact);
        let mut x = self.inner(target, pref, starts);
        let (mut gripper, mut q) = self.exact(&x);
        let mut error = (gripper - target).norm();
        for _ in 1..MAX_OUTER {
            if error < OUTER_TOL {
                break;
            }
            let offset = self.offset;
            self.calibrate(&x, &gripper);
            if (self.offset - offset).norm() < 1e-12 {
                break; // the inner model is unchanged: another round would repeat it
            }
            let x_new = self.inner(target, pref, std::slice::from_ref(&x));
            let (g_new, q_new) = self.exact(&x_new);
            let e_new = (g_new - target).norm();
            // Out of reach the error settles at the closest distance; stop when it does.
            let settled = e_new >= error - 1e-12;
            if e_new <= error {
                (x, gripper, q, error) = (x_new, g_new, q_new, e_new);
            }
            if settled {
                break;
            }
        }
        if !(error.is_finite() && x.iter().all(|v| v.is_finite())) {
            return Err(IkError::Numerical { reason: "non-finite gripper position" });
        }
        Ok((x, gripper, q))
    }

    /// Inner problem on the modelled kinematics: reach `target` from the first start that
    /// can, then move along the self-motion towards `pref`. Out of reach: the closest point
    /// over all starts.
    ///
    /// A joint limit can cut the self-motion manifold into pieces, and the descent then
    /// stops at the limit although another piece comes nearer `pref`. So if the first
    /// solution holds one of q2..q4 at a limit, the remaining starts are tried as well and
    /// the solution with the lowest preference cost wins (ties: the earlier start).
    fn inner(&mut self, target: &Vector3<f64>, pref: &X, starts: &[X]) -> X {
        let mut closest: Option<(X, f64)> = None;
        let mut solved: Option<(X, f64)> = None;
        for start in starts {
            // Once a solution is known, a start only matters if it gets there quickly.
            let iterations = if solved.is_some() { MAX_LM_ALTERNATIVE } else { MAX_LM };
            // Stop a start early when it settles away from the target: comparing the
            // closest points of the starts needs no more precision; the winner is refined.
            let (x, err) = self.reach(start, target, iterations, SETTLED_GAIN);
            if err < INNER_TOL {
                let x = self.prefer(x, target, pref);
                let h = self.preference(&x, pref);
                if solved.is_none_or(|(_, best)| h < best - 1e-12) {
                    solved = Some((x, h));
                }
                if !self.at_limit(&x) {
                    break;
                }
            } else if solved.is_none() && closest.is_none_or(|(_, e)| err < e) {
                closest = Some((x, err));
            }
        }
        match (solved, closest) {
            (Some((x, _)), _) => x,
            (None, Some((x, _))) => {
                let (x, err) = self.reach(&x, target, MAX_LM, 0.0);
                if err < INNER_TOL { self.prefer(x, target, pref) } else { x }
            }
            (None, None) => starts.first().copied().unwrap_or_else(|| (self.lo + self.hi) * 0.5),
        }
    }

    /// Whether one of q2, q3, q4 sits at a position limit.
    fn at_limit(&self, x: &X) -> bool {
        (1..4).any(|i| {
            let eps = 1e-9 * (self.hi[i] - self.lo[i]);
            x[i] <= self.lo[i] + eps || x[i] >= self.hi[i] - eps
        })
    }

    /// Joints of `x` that sit at a limit with `dir` pointing outwards are held (mask 0).
    fn free_mask(&self, x: &X, dir: &X) -> X {
        X::from_fn(|i, _| {
            let eps = 1e-12 * (self.hi[i] - self.lo[i]).max(1.0);
            let held =
                (x[i] <= self.lo[i] + eps && dir[i] < 0.0) || (x[i] >= self.hi[i] - eps && dir[i] > 0.0);
            if held { 0.0 } else { 1.0 }
        })
    }

    /// Projected Levenberg–Marquardt for `min |g(x) − target|²` inside the box, `g` the
    /// [modelled](Arm::modelled) gripper point; at most `iterations` steps, and stops when
    /// an accepted step gains less than `settled` times the remaining cost. Returns the
    /// final joints and distance.
    fn reach(&mut self, start: &X, target: &Vector3<f64>, iterations: usize, settled: f64) -> (X, f64) {
        let mut x = self.clamp(start);
        let (f, mut j) = self.modelled(&x);
        let mut e = target - f;
        let mut cost = e.norm_squared();
        // Damping in the preference metric, normalised so that λ = 1 is comparable to JᵀJ.
        let w_max = self.w.max();
        let metric = Matrix4::from_diagonal(&(self.w / w_max));
        let mut lambda = 1e-3;
        'outer: for _ in 0..iterations {
            if cost.sqrt() < INNER_TOL {
                break;
            }
            let descent = j.transpose() * e;
            let mask = self.free_mask(&x, &descent);
            let jf = j * Matrix4::from_diagonal(&mask);
            let g = descent.component_mul(&mask);
            if g.norm() <= 1e-15 * (1.0 + cost.sqrt()) {
                break; // stationary on the box: a closest point
            }
            let h = jf.transpose() * jf;
            let scale = h.diagonal().max().max(1e-12);
            loop {
                let a = h + metric * (lambda * scale);
                let Some(chol) = a.cholesky() else {
                    lambda *= 10.0;
                    if lambda > 1e12 {
                        break 'outer;
                    }
                    continue;
                };
                let step = chol.solve(&g);
                let x_new = self.clamp(&(x + step));
                let (f_new, j_new) = self.modelled(&x_new);
                let e_new = target - f_new;
                let cost_new = e_new.norm_squared();
                if cost_new < cost {
                    let moved = (x_new - x).norm();
                    let gain = cost - cost_new;
                    (x, j, e, cost) = (x_new, j_new, e_new, cost_new);
                    lambda = (lambda / 3.0).max(1e-12);
                    if moved < 1e-13 || gain <= settled.max(1e-15) * cost {
                        break 'outer; // converged (to a closest point if out of reach)
                    }
                    break;
                }
                lambda *= 4.0;
                if lambda > 1e12 {
                    break 'outer;
                }
            }
        }
        (x, cost.sqrt())
    }

    /// Tangent step of the self-motion for the free joints (`mask`), in the preference
    /// metric: the component of `v` that moves the gripper point not at all to first
    /// order, i.e. `v − W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹J v` restricted to the free joints.
    fn tangent(&self, j: &Matrix3x4<f64>, mask: &X, v: &X) -> X {
        let winv = Matrix4::from_diagonal(&self.w.map(|w| 1.0 / w).component_mul(mask));
        let jf = j * Matrix4::from_diagonal(mask);
        let vf = v.component_mul(mask);
        let a = jf * winv * jf.transpose();
        match regularised_inverse(&a) {
            Some(ainv) => vf - winv * jf.transpose() * (ainv * (jf * vf)),
            None => X::zeros(),
        }
    }

    /// Move along the self-motion manifold `g(x) = target` towards `pref`.
    ///
    /// The tangent step `d` would be exact if the manifold were flat; its curvature makes
    /// `h` along the manifold stiffer or softer than the metric, so the step is scaled by a
    /// secant estimate `c` of that stiffness (1-D quasi-Newton: superlinear instead of
    /// linear convergence).
    fn prefer(&mut self, mut x: X, target: &Vector3<f64>, pref: &X) -> X {
        let (_, mut j) = self.modelled(&x);
        let mut h = self.preference(&x, pref);
        let mut stiffness = 1.0;
        // Last accepted step if it was a clean one (nothing clamped, same active set),
        // with the tangent step before it: the secant pair.
        let mut previous: Option<(X, X, X)> = None; // (step, tangent step before, mask)
        for _ in 0..MAX_PREFER {
            let v = pref - x;
            let mut mask = X::repeat(1.0);
            let mut d = self.tangent(&j, &mask, &v);
            for _ in 0..4 {
                let m = self.free_mask(&x, &d).component_mul(&mask);
                if m == mask {
                    break;
                }
                mask = m;
                d = self.tangent(&j, &mask, &v);
            }
            // Three joints for three equations: no self-motion left (the regularised
            // projection would only return rounding noise).
            if mask.sum() < 3.5 {
                break;
            }
            let d2 = self.metric_norm2(&d);
            if d2 < PREFER_TOL * PREFER_TOL {
                break;
            }
            if let Some((s, d_before, _)) =
                previous.filter(|(s, _, m)| *m == mask && self.metric_norm2(s) > 1e-14)
            {
                // Along the curve d ≈ −c·(position) + const, so Δd ≈ −c·s.
                let c = -(d - d_before).component_mul(&self.w).dot(&s) / self.metric_norm2(&s);
                stiffness = if c.is_finite() && c > 0.0 { c.clamp(0.05, 20.0) } else { 1.0 };
            }
            let mut alpha = 1.0 / stiffness;
            let mut accepted = false;
            for _ in 0..10 {
                let unclamped = x + d * alpha;
                let trial = self.clamp(&unclamped);
                // A joint the step pushed into a limit stays there while the others
                // correct (otherwise the corrections pull it back inside and the descent
                // only creeps towards the limit).
                let free = X::from_fn(|i, _| if trial[i] == unclamped[i] { 1.0 } else { 0.0 });
                if let Some((y, jy)) = self.correct(trial, target, &free) {
                    let hy = self.preference(&y, pref);
                    // Armijo: a real decrease, not correction noise.
                    if hy <= h - 1e-4 * alpha * d2 {
                        let clean = free == X::repeat(1.0);
                        previous = clean.then_some((y - x, d, mask));
                        (x, j, h) = (y, jy, hy);
                        accepted = true;
                        break;
                    }
                }
                alpha *= 0.5;
            }
            if !accepted {
                break;
            }
        }
        x
    }

    /// Squared norm in the preference metric.
    fn metric_norm2(&self, v: &X) -> f64 {
        v.component_mul(v).dot(&self.w)
    }

    /// Minimum-norm Gauss–Newton corrections (preference metric) of the joints in `free`
    /// back onto the manifold, inside the box. `None` if it does not get there.
    fn correct(&mut self, mut y: X, target: &Vector3<f64>, free: &X) -> Option<(X, Matrix3x4<f64>)> {
        for _ in 0..MAX_CORRECT {
            let (f, j) = self.modelled(&y);
            let e = target - f;
            if e.norm() < INNER_TOL {
                return Some((y, j));
            }
            let mut mask = *free;
            let mut step = X::zeros();
            for _ in 0..4 {
                let winv = Matrix4::from_diagonal(&self.w.map(|w| 1.0 / w).component_mul(&mask));
                let jf = j * Matrix4::from_diagonal(&mask);
                let ainv = regularised_inverse(&(jf * winv * jf.transpose()))?;
                step = winv * jf.transpose() * (ainv * e);
                let m = self.free_mask(&y, &step).component_mul(&mask);
                if m == mask {
                    break;
                }
                mask = m;
            }
            y = self.clamp(&(y + step));
        }
        let (f, j) = self.modelled(&y);
        ((target - f).norm() < INNER_TOL).then_some((y, j))
    }

    /// Classify why `target` is out of reach. Only the workspace extremes that can decide
    /// it are computed: e.g. the maximum reach matters only if the target is farther out
    /// than the closest point (which is reachable).
    fn explain(&mut self, target: &Vector3<f64>, closest: Closest) -> IkError {
        let radius = target.xy().norm();
        let closest_radius = closest.position.xy().norm();
        if radius > closest_radius {
            let max_reach = self.extreme(Extreme::Reach);
            if radius > max_reach {
                return IkError::BeyondReach { radius, max_reach, closest };
            }
        }
        if target.z > closest.position.z {
            let max_height = self.extreme(Extreme::Highest);
            if target.z > max_height {
                return IkError::TooHigh { height: target.z, max_height, closest };
            }
        } else {
            let min_height = self.extreme(Extreme::Lowest);
            if target.z < min_height {
                return IkError::TooLow { height: target.z, min_height, closest };
            }
        }
        // The nearest reachable point lies mostly straight out from the axis (its radial
        // offset is most of the distance): the booms cannot fold back that close to the
        // column there.
        if closest_radius - radius > 0.7 * closest.distance {
            return IkError::TooCloseToColumn { radius, closest_radius, closest };
        }
        IkError::Unreachable { target: *target, closest }
    }

    /// All three workspace extremes.
    fn envelope(&mut self) -> Envelope {
        Envelope {
            max_reach: self.extreme(Extreme::Reach),
            max_height: self.extreme(Extreme::Highest),
            min_height: self.extreme(Extreme::Lowest),
        }
    }

    /// One workspace extreme of the modelled gripper point (exact up to the outer
    /// iteration's tolerance, see [`Arm::modelled`]): with q1 = 0 the radius is x to
    /// within the square of the millimetre-size lateral offset, so `x`, `z` or `−z` is
    /// maximised over q2..q4 in the box, by projected Newton from the best point of a
    /// coarse grid. Returns the radius (m) or the height (m).
    fn extreme(&mut self, which: Extreme) -> f64 {
        let c = match which {
            Extreme::Reach => Vector3::x(),
            Extreme::Highest => Vector3::z(),
            Extreme::Lowest => -Vector3::z(),
        };
        let at = |lo: f64, hi: f64, k: usize, n: usize| lo + (hi - lo) * k as f64 / (n - 1) as f64;
        let mut best = (X::zeros(), f64::NEG_INFINITY);
        for i2 in 0..5 {
            for i3 in 0..5 {
                for i4 in 0..3 {
                    let x = X::new(
                        0.0,
                        at(self.lo[1], self.hi[1], i2, 5),
                        at(self.lo[2], self.hi[2], i3, 5),
                        at(self.lo[3], self.hi[3], i4, 3),
                    );
                    let value = c.dot(&self.modelled(&x).0);
                    if value > best.1 {
                        best = (x, value);
                    }
                }
            }
        }
        let x = self.maximise(&c, best.0);
        let p = self.modelled(&x).0;
        match which {
            Extreme::Reach => p.xy().norm(),
            Extreme::Highest | Extreme::Lowest => p.z,
        }
    }

    /// Projected Newton ascent of `c · g(x)` over q2..q4 inside the box (q1 held): the
    /// gradient is `Jᵀc`, the Hessian central differences of it; joints at a limit with the
    /// gradient pointing out are held; a gradient step where the Hessian is not negative
    /// definite; Armijo backtracking.
    fn maximise(&mut self, c: &Vector3<f64>, mut x: X) -> X {
        let (p, j) = self.modelled(&x);
        let mut value = c.dot(&p);
        let mut grad = j.transpose() * c;
        grad[0] = 0.0;
        for _ in 0..40 {
            let mask = self.free_mask(&x, &grad).component_mul(&X::new(0.0, 1.0, 1.0, 1.0));
            let g = grad.component_mul(&mask);
            if g.norm() < 1e-12 {
                break;
            }
            // Negative Hessian on the free joints (identity on the held ones).
            let mut neg_h = Matrix4::identity();
            const STEP: f64 = 1e-5;
            for k in (1..4).filter(|&k| mask[k] > 0.0) {
                let mut column = X::zeros();
                for sign in [1.0, -1.0] {
                    let mut y = x;
                    y[k] += sign * STEP;
                    let (_, jy) = self.modelled(&y);
                    column += (jy.transpose() * c) * (-sign / (2.0 * STEP));
                }
                for i in (1..4).filter(|&i| mask[i] > 0.0) {
                    neg_h[(i, k)] = column[i];
                }
            }
            let neg_h = (neg_h + neg_h.transpose()) * 0.5;
            let direction = neg_h.cholesky().map_or(g, |chol| chol.solve(&g));
            let mut t = 1.0;
            let mut moved = false;
            for _ in 0..30 {
                let y = self.clamp(&(x + direction * t));
                let (py, jy) = self.modelled(&y);
                let vy = c.dot(&py);
                if vy > value + 1e-4 * g.dot(&(y - x)) && vy > value {
                    let step = (y - x).norm();
                    (x, value, grad) = (y, vy, jy.transpose() * c);
                    grad[0] = 0.0;
                    moved = step > 1e-13;
                    break;
                }
                t *= 0.5;
            }
            if !moved {
                break;
            }
        }
        x
    }
}

/// Which workspace extreme [`Arm::extreme`] computes.
#[derive(Clone, Copy, Debug)]
enum Extreme {
    Reach,
    Highest,
    Lowest,
}

/// Rotation about the (vertical) slewing axis by `angle`, rad.
fn slew(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Inverse of a symmetric positive semi-definite 3×3 matrix, slightly regularised so that
/// a rank-deficient one (a singular arm posture, or fewer than three free joints) still
/// gives a bounded, damped answer. `None` if it is not finite.
fn regularised_inverse(a: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let mu = 1e-12 * a.trace().max(1e-300);
    (a + Matrix3::identity() * mu).cholesky().map(|c| c.inverse()).filter(|m| m.iter().all(|v| v.is_finite()))
}
