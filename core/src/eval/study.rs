//! The evaluation study of thesis §4.2: every problem of a test set re-planned with the
//! network through [`crate::planning::plan`], measured densely against its expert
//! ([`evaluate_test_set`]), and the expert itself re-run to time it ([`rerun_expert`]).
//! `craneplan eval` and `craneplan sweep` both call these; [`super::report::Report`]
//! holds the result.

use super::per_problem::{TrajectoryMetrics, measure};
use super::stats::{mean, median};
use super::test_set::{TestProblem, TestSet};
use crate::collision::CollisionChecker;
use crate::generate::{expert_planner, expert_succeeded};
use crate::learning::dataset::Expert;
use crate::learning::network::Network;
use crate::learning::policy::Horizon;
use crate::model::Model;
use crate::planners::ilqr::GoalTolerance;
use crate::planners::{RunControl, StopKind, Trajectory};
use crate::planning::{NetworkChoice, PlanError, Planner, PlannerSettings, Problem, ProblemError, plan};
use crate::trajectory::HangingOffset;
use serde::{Deserialize, Serialize};

/// Sampling interval of the expert trajectories rebuilt for the figures, s.
const EXPERT_PLOT_DT: f64 = 0.02;

/// Why a test problem could not be planned.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error("test problem {index}: {source}")]
    Problem { index: usize, source: ProblemError },
    #[error("test problem {index}: {source}")]
    Network { index: usize, source: PlanError },
    #[error("expert on test problem {index}: {source}")]
    Expert { index: usize, source: PlanError },
}

/// One evaluated problem with both trajectories: what the figures draw and what a review
/// recording holds.
#[derive(Clone, Debug)]
pub struct EvaluatedProblem {
    pub problem: TestProblem,
    /// The network's trajectory (controls included for a control net).
    pub net: Trajectory,
    /// The expert's, rebuilt from the test set (`f32` storage, sampled every 20 ms for a
    /// spline).
    pub expert: Trajectory,
    pub metrics: TrajectoryMetrics,
}

/// The network planner that imitates the expert of a data set.
pub fn network_planner(expert: Expert) -> Planner {
    match expert {
        Expert::Vpsto => Planner::VpstoNet,
        Expert::Ilqr => Planner::OcNet,
    }
}

/// The planning problem of a test problem: its scene, its start and its goal.
pub fn planning_problem(model: &Model, p: &TestProblem) -> Result<Problem, StudyError> {
    Problem::new(model, p.scenario.clone(), Some(p.start_qa), p.goal_qa)
        .map_err(|source| StudyError::Problem { index: p.index, source })
}

/// Plan every problem of `set` with `net` (named `source` in reports) and measure it.
///
/// A control net runs for the expert's step count (the thesis' evaluation) or, with
/// `until_goal = Some(cap)`, until the MPC's goal tolerance or `cap` steps (the
/// robustness study). Problems run in parallel with the `parallel` feature; `progress`
/// is called once per finished problem. The result is in problem order, and every value
/// but the compute times is the same on every run.
pub fn evaluate_test_set(
    model: &Model,
    set: &TestSet,
    net: &Network,
    source: &str,
    until_goal: Option<usize>,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<EvaluatedProblem>, StudyError> {
    let hanging = HangingOffset::new(model);
    let planner = network_planner(set.spec.expert);
    let one = |p: &TestProblem| -> Result<EvaluatedProblem, StudyError> {
        let horizon = match until_goal {
            Some(cap) => Horizon::UntilGoal { tolerance: GoalTolerance::default(), cap },
            None => Horizon::Steps(p.expert_steps().unwrap_or(0)),
        };
        let settings = PlannerSettings { control_horizon: Some(horizon), ..PlannerSettings::seeded(0) };
        let problem = planning_problem(model, p)?;
        let out = plan(
            model,
            planner,
            &problem,
            &settings,
            NetworkChoice::Loaded(net, source),
            &RunControl::default(),
        )
        .map_err(|source| StudyError::Network { index: p.index, source })?;
        let reached = until_goal.map(|_| out.stop.kind == StopKind::GoalReached);
        let mut checker = CollisionChecker::new(model, &p.scenario.scene());
        let metrics = measure(model, &mut checker, p, &out.trajectory, out.compute_time_s, reached);
        progress();
        Ok(EvaluatedProblem {
            problem: p.clone(),
            expert: p.expert_trajectory(model, &hanging, EXPERT_PLOT_DT),
            net: out.trajectory,
            metrics,
        })
    };
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        set.problems.par_iter().map(one).collect()
    }
    #[cfg(not(feature = "parallel"))]
    {
        set.problems.iter().map(one).collect()
    }
}

/// The expert re-run on the first problems of a test set: its compute time (the data
/// sets do not store it) and how often it succeeds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExpertRerun {
    pub runs: usize,
    pub succeeded: usize,
    /// Runs in collision with the grapple as planned, and with it swinging (the
    /// swing-aware replay; a replay that cannot run counts as a collision).
    #[serde(default)]
    pub collisions: usize,
    #[serde(default)]
    pub swing_collisions: usize,
    /// Wilson 95 % interval of `succeeded / runs`.
    pub success_wilson95: [f64; 2],
    /// iLQR-MPC step cap of the re-run, when not the default.
    pub step_cap: Option<usize>,
    pub mean_compute_s: Option<f64>,
    pub median_compute_s: Option<f64>,
}

/// Re-run the expert of `set` on its first `n` problems, one after the other (each
/// timed; VP-STO's population on all cores), with the data set's own settings and
/// `step_cap` for iLQR-MPC. A run succeeds as in data generation
/// ([`expert_succeeded`]; iLQR-MPC must also reach its goal tolerance).
pub fn rerun_expert(
    model: &Model,
    set: &TestSet,
    n: usize,
    step_cap: Option<usize>,
    progress: &(dyn Fn() + Sync),
) -> Result<ExpertRerun, StudyError> {
    let n = n.min(set.problems.len());
    let planner = expert_planner(set.spec.expert);
    let (mut times, mut succeeded, mut collisions, mut swing_collisions) = (Vec::new(), 0, 0, 0);
    for p in &set.problems[..n] {
        let mut settings = PlannerSettings::for_problem(&set.spec, p.index);
        settings.vpsto.parallel = true;
        if let Some(cap) = step_cap {
            settings.mpc.step_cap = cap;
        }
        let problem = planning_problem(model, p)?;
        let out = plan(model, planner, &problem, &settings, NetworkChoice::Shipped, &RunControl::default())
            .map_err(|source| StudyError::Expert { index: p.index, source })?;
        let mut checker = CollisionChecker::new(model, &p.scenario.scene());
        let m = out.metrics(model, &problem, &mut checker);
        let v = m.validation;
        collisions += usize::from(!v.collision_free);
        swing_collisions += usize::from(!m.swing.as_ref().is_ok_and(|s| s.report.collision_free));
        let reached = planner == Planner::Vpsto || out.stop.kind == StopKind::GoalReached;
        if reached && expert_succeeded(&v) {
            succeeded += 1;
        }
        times.push(out.compute_time_s);
        progress();
    }
    Ok(ExpertRerun {
        runs: n,
        succeeded,
        collisions,
        swing_collisions,
        success_wilson95: super::stats::wilson_interval(succeeded, n, super::stats::Z95),
        step_cap,
        mean_compute_s: mean(&times),
        median_compute_s: median(&times),
    })
}

/// Up to `n` example problems for figures and recordings: collision-free ones first (as
/// the thesis shows), preferring different obstacle parameters (wall heights, layouts).
pub fn example_problems(evaluated: &[EvaluatedProblem], n: usize) -> Vec<&EvaluatedProblem> {
    let mut picked: Vec<&EvaluatedProblem> = Vec::new();
    for pass in 0..3 {
        for e in evaluated {
            if picked.len() >= n {
                return picked;
            }
            let free = !e.metrics.collision.collided;
            let new_obstacles = picked.iter().all(|p| p.problem.obstacles != e.problem.obstacles);
            let take = match pass {
                0 => free && new_obstacles,
                1 => free,
                _ => true,
            };
            if take && !picked.iter().any(|p| p.problem.index == e.problem.index) {
                picked.push(e);
            }
        }
    }
    picked
}
