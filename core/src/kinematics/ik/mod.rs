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
//! [`hanging_equilibrium`](super::hanging_equilibrium) and kept in the slewing frame,
//! turning with q1: in the plumb pose the grapple's orientation relative to gravity is the
//! same for every boom posture up to the slew angle, so the equilibrium's deviation, and
//! with it `δ` in the slewing frame, depends on q7 alone (checked numerically: identical to
//! 1e-12 rad for random postures).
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

mod solver;
mod workspace;

use crate::model::{ActuatedVector, JointVector, Model};
use nalgebra::Vector3;
use solver::Arm;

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
