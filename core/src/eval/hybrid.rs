//! A hybrid planner against its cold expert on the problems of a test set
//! ([`compare_hybrid`]): every problem planned with the hybrid and with the cold expert,
//! one after the other in the same run (so that their compute times compare), each
//! measured densely and with the swinging grapple; where the hybrid's results came from.

use super::per_problem::measure;
use super::stats::{Z95, median, wilson_interval};
use super::study::{EvaluatedProblem, StudyError, planning_problem};
use super::test_set::TestSet;
use crate::collision::CollisionChecker;
use crate::learning::network::Network;
use crate::model::Model;
use crate::planners::{RunControl, StopKind};
use crate::planning::{HybridStage, NetworkChoice, PlanDetails, Planner, PlannerSettings, plan};
use crate::trajectory::HangingOffset;
use serde::{Deserialize, Serialize};

/// One planner's tally over the compared problems.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannerTally {
    pub planner: Planner,
    /// Collisions with the grapple as planned (dense validation), with the rate's Wilson
    /// 95 % interval.
    pub collisions: usize,
    pub collision_wilson95: [f64; 2],
    /// Collisions with the grapple swinging (swing-aware replay: motion and settling; a
    /// replay that cannot run counts as one).
    pub swing_collisions: usize,
    pub swing_collision_wilson95: [f64; 2],
    /// Runs that reached the goal tolerance (iLQR-MPC and its hybrid; all for VP-STO).
    pub reached: usize,
    pub reached_wilson95: [f64; 2],
    pub median_compute_s: Option<f64>,
    pub median_duration_s: Option<f64>,
}

/// How often one stage of the hybrid produced its result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageCount {
    pub stage: HybridStage,
    pub count: usize,
    pub wilson95: [f64; 2],
    /// Median CMA-ES generations (VP-STO hybrid) or iLQR iterations (iLQR hybrid) of the
    /// refinement over the runs of this stage.
    pub median_refinement_iterations: Option<f64>,
}

/// A hybrid against its cold expert on the same problems in the same run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HybridComparison {
    pub runs: usize,
    pub hybrid: PlannerTally,
    pub cold: PlannerTally,
    /// Median hybrid compute time over the cold expert's (ratio of the medians), and the
    /// median of the per-problem ratios.
    pub compute_ratio_of_medians: Option<f64>,
    pub median_compute_ratio: Option<f64>,
    /// The same for the durations.
    pub duration_ratio_of_medians: Option<f64>,
    pub median_duration_ratio: Option<f64>,
    /// Runs whose result passed the hybrid's own validation (`validated`), with the rate's
    /// interval: never more than the dense and swing-aware checks above find free.
    pub validated: usize,
    pub validated_wilson95: [f64; 2],
    /// Where the hybrid's results came from, every stage listed.
    pub stages: Vec<StageCount>,
    /// Median refinement iterations (generations or iLQR iterations) over all runs.
    pub median_refinement_iterations: Option<f64>,
}

struct Run {
    compute: f64,
    duration: f64,
    dense_free: bool,
    swing_free: bool,
    reached: bool,
}

fn tally(planner: Planner, runs: &[Run]) -> PlannerTally {
    let n = runs.len();
    let count = |f: &dyn Fn(&Run) -> bool| runs.iter().filter(|r| f(r)).count();
    let (c, s, r) = (count(&|r| !r.dense_free), count(&|r| !r.swing_free), count(&|r| r.reached));
    let compute: Vec<f64> = runs.iter().map(|r| r.compute).collect();
    let duration: Vec<f64> = runs.iter().map(|r| r.duration).collect();
    PlannerTally {
        planner,
        collisions: c,
        collision_wilson95: wilson_interval(c, n, Z95),
        swing_collisions: s,
        swing_collision_wilson95: wilson_interval(s, n, Z95),
        reached: r,
        reached_wilson95: wilson_interval(r, n, Z95),
        median_compute_s: median(&compute),
        median_duration_s: median(&duration),
    }
}

/// The cold expert of a hybrid.
pub fn cold_expert(hybrid: Planner) -> Option<Planner> {
    match hybrid {
        Planner::VpstoHybrid => Some(Planner::Vpsto),
        Planner::OcHybrid => Some(Planner::Ilqr),
        _ => None,
    }
}

/// Plan every problem of `set` with the hybrid `planner` (network `net`, named `source`)
/// and with its cold expert, one after the other, both with the data set's settings for
/// the problem ([`PlannerSettings::for_problem`], VP-STO's population on all cores);
/// measure the hybrid's trajectory against the test set's expert as the network study
/// does ([`measure`]) and compare the two runs. `progress` is called once per problem.
pub fn compare_hybrid(
    model: &Model,
    set: &TestSet,
    planner: Planner,
    net: &Network,
    source: &str,
    progress: &(dyn Fn() + Sync),
) -> Result<(Vec<EvaluatedProblem>, HybridComparison), StudyError> {
    let cold_planner = cold_expert(planner).expect("a hybrid planner");
    let hanging = HangingOffset::new(model);
    let none = RunControl::default();
    let (mut evaluated, mut hybrid_runs, mut cold_runs) = (Vec::new(), Vec::new(), Vec::new());
    let (mut ratios_c, mut ratios_d, mut validated) = (Vec::new(), Vec::new(), 0);
    let mut stage_of: Vec<(HybridStage, f64)> = Vec::new();
    for p in &set.problems {
        let mut settings = PlannerSettings::for_problem(&set.spec, p.index);
        settings.vpsto.parallel = true;
        let problem = planning_problem(model, p)?;
        let mut checker = CollisionChecker::new(model, &p.scenario.scene());
        let mut one = |planner: Planner| -> Result<_, StudyError> {
            let out = plan(model, planner, &problem, &settings, NetworkChoice::Loaded(net, source), &none)
                .map_err(|source| StudyError::Network { index: p.index, source })?;
            let m = out.metrics(model, &problem, &mut checker);
            let run = Run {
                compute: out.compute_time_s,
                duration: out.trajectory.duration(),
                dense_free: m.validation.collision_free,
                swing_free: m.swing.as_ref().is_ok_and(|s| s.report.collision_free),
                reached: matches!(planner, Planner::Vpsto | Planner::VpstoHybrid)
                    || out.stop.kind == StopKind::GoalReached,
            };
            Ok((out, run))
        };
        let (h, hr) = one(planner)?;
        let (_, cr) = one(cold_planner)?;
        let (stage, ok, iterations) = match &h.details {
            PlanDetails::VpstoHybrid { stage, validated, generations, .. } => {
                (*stage, *validated, *generations)
            }
            PlanDetails::OcHybrid { stage, validated, iterations, .. } => (*stage, *validated, *iterations),
            d => unreachable!("a hybrid's details: {d:?}"),
        };
        validated += usize::from(ok);
        stage_of.push((stage, iterations as f64));
        if cr.compute > 0.0 {
            ratios_c.push(hr.compute / cr.compute);
        }
        if cr.duration > 0.0 {
            ratios_d.push(hr.duration / cr.duration);
        }
        let reached = (planner == Planner::OcHybrid).then_some(hr.reached);
        let metrics = measure(model, &mut checker, p, &h.trajectory, h.compute_time_s, reached);
        evaluated.push(EvaluatedProblem {
            problem: p.clone(),
            expert: p.expert_trajectory(model, &hanging, 0.02),
            net: h.trajectory,
            metrics,
        });
        hybrid_runs.push(hr);
        cold_runs.push(cr);
        progress();
    }
    let n = hybrid_runs.len();
    let (hybrid, cold) = (tally(planner, &hybrid_runs), tally(cold_planner, &cold_runs));
    let ratio = |a: Option<f64>, b: Option<f64>| a.zip(b).filter(|(_, b)| *b > 0.0).map(|(a, b)| a / b);
    let stages = HybridStage::ALL
        .iter()
        .map(|&stage| {
            let its: Vec<f64> = stage_of.iter().filter(|s| s.0 == stage).map(|s| s.1).collect();
            StageCount {
                stage,
                count: its.len(),
                wilson95: wilson_interval(its.len(), n, Z95),
                median_refinement_iterations: median(&its),
            }
        })
        .collect();
    let all_its: Vec<f64> = stage_of.iter().map(|s| s.1).collect();
    let comparison = HybridComparison {
        runs: n,
        compute_ratio_of_medians: ratio(hybrid.median_compute_s, cold.median_compute_s),
        median_compute_ratio: median(&ratios_c),
        duration_ratio_of_medians: ratio(hybrid.median_duration_s, cold.median_duration_s),
        median_duration_ratio: median(&ratios_d),
        validated,
        validated_wilson95: wilson_interval(validated, n, Z95),
        stages,
        median_refinement_iterations: median(&all_its),
        hybrid,
        cold,
    };
    Ok((evaluated, comparison))
}
