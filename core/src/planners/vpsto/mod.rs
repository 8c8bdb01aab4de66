//! VP-STO (thesis §2.1; Jankowski et al., ICRA 2023): CMA-ES over the free via-points of a
//! clamped cubic spline ([`crate::trajectory`]); each candidate's duration is the closed-form
//! minimum from the velocity and acceleration limits at K phases, its cost that duration
//! plus penalties.
//!
//! The search runs in the whitened coordinates of the minimum-acceleration prior
//! ([`MinAccelerationPrior`](crate::trajectory::MinAccelerationPrior)): via-points of
//! joint `j` are `p_j = μ_j + L x_j`, so that CMA-ES starts from an isotropic distribution
//! that already prefers smooth motions (as the reference implementation does). The
//! population is rolled out with one small matrix product per knot quantity (positions,
//! phase velocities and phase accelerations at the N knots of all candidates), from which
//! the positions at the K phases and the extremes of velocity and acceleration follow
//! segment by segment.
//!
//! [`ViaPointSpace`] + [`optimize`] are generic in the number of joints (used by the
//! reference-mirror point-robot benchmark); [`plan`] is the crane planner.
//!
//! - `space`: the search space, whitening and the rollout of a population;
//! - `rollout`: [`Rollouts`], a population at the K phases (durations, violations);
//! - `optimize`: the generic search;
//! - `crane`: the crane planner ([`VpstoSettings`], [`plan`], [`plan_with`]);
//! - `cost`: the crane cost of a candidate and the dense checks around it;
//! - `refine`: the search from a given guess ([`refine_from`], the hybrid's refinement);
//! - [`cmaes`]: the optimiser; [`mirror`]: the reference's benchmark problem.

pub mod cmaes;
mod cost;
#[cfg(test)]
mod cost_tests;
mod crane;
pub mod mirror;
mod normal;
mod optimize;
mod products;
mod refine;
mod rollout;
mod space;

pub use crane::{VpstoResult, VpstoSettings, plan, plan_with};
pub use optimize::{OptimizeResult, optimize, per_candidate};
pub use refine::{RefineOptions, RefineStage, Refinement, refine_from, refine_from_with};
pub use rollout::{Rollouts, SegmentSamples};
pub use space::ViaPointSpace;
