//! A test set as the evaluation sees it: the problems of a data set (`craneplan generate`)
//! with what their expert did — VP-STO's via-points and duration, or iLQR-MPC's states and
//! controls — so that a network can be run on the same problems and compared.

use crate::dynamics::{NX, State, split_state, step};
use crate::learning::dataset::{DatasetDir, DatasetError, DatasetSpec, Expert, ScenarioKind};
use crate::learning::features::{VIA_POINTS, via_points_from_output};
use crate::model::{ActuatedVector, Data, Model, NA};
use crate::planners::Trajectory;
use crate::scene::{Scenario, TREE_COUNT};
use crate::trajectory::{HangingOffset, Spline, crane_trajectory};
use std::path::{Path, PathBuf};

/// Why a test set cannot be evaluated.
#[derive(Debug, thiserror::Error)]
pub enum TestSetError {
    #[error("test set {0} does not exist (make one with `craneplan generate`)")]
    Missing(PathBuf),
    #[error("{0} is not a data set (no spec.json): make one with `craneplan generate`")]
    NotADataSet(PathBuf),
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    #[error("test set {0} has no complete shard yet")]
    Empty(PathBuf),
    #[error("{path}: {detail}")]
    Inconsistent { path: PathBuf, detail: String },
}

/// What the expert did on one problem (as stored in the shard: `f32` values).
#[derive(Clone, Debug, PartialEq)]
pub enum ExpertRecord {
    /// VP-STO: the 8 free via-points `[q1 q2 q3 q4 q7]`.
    ViaPoints(Vec<ActuatedVector>),
    /// iLQR-MPC: the state before every applied control, and the controls.
    Controls { states: Vec<State>, controls: Vec<ActuatedVector> },
}

/// One test problem and its expert's solution.
#[derive(Clone, Debug, PartialEq)]
pub struct TestProblem {
    /// Problem index in the data set.
    pub index: usize,
    pub scenario: Scenario,
    pub start_qa: ActuatedVector,
    pub goal_qa: ActuatedVector,
    /// Obstacle parameters (network context), m.
    pub obstacles: Vec<f64>,
    /// Duration of the expert trajectory, s (exact, as the expert returned it).
    pub expert_duration_s: f64,
    /// Samples of the expert trajectory (iLQR: controls + 1).
    pub expert_samples: usize,
    pub expert: ExpertRecord,
}

impl TestProblem {
    /// Control steps of the expert (iLQR-MPC); the thesis stops the control net after
    /// this many. `None` for VP-STO.
    pub fn expert_steps(&self) -> Option<usize> {
        match &self.expert {
            ExpertRecord::Controls { controls, .. } => Some(controls.len()),
            ExpertRecord::ViaPoints(_) => None,
        }
    }

    /// The expert trajectory rebuilt from the stored record: VP-STO's spline through the
    /// via-points sampled every `dt` over its duration, grapple hanging; iLQR's states
    /// with the last one advanced by the dynamics. Values come from `f32` storage, so
    /// this is for plots, not for re-measuring the expert.
    pub fn expert_trajectory(&self, model: &Model, hanging: &HangingOffset, dt: f64) -> Trajectory {
        match &self.expert {
            ExpertRecord::ViaPoints(via) => {
                let rows: Vec<Vec<f64>> = via.iter().map(|v| v.iter().copied().collect()).collect();
                let spline = Spline::through(self.start_qa.as_slice(), &rows, self.goal_qa.as_slice());
                crane_trajectory(&spline, self.expert_duration_s, dt, hanging)
            }
            ExpertRecord::Controls { states, controls } => {
                let mut data = Data::new(model);
                let mut xs = states.clone();
                if let (Some(x), Some(u)) = (states.last(), controls.last()) {
                    xs.push(step(model, &mut data, x, u));
                }
                let (q, qd) = xs.iter().map(split_state).unzip();
                Trajectory { dt: model.sampling_time, q, qd, u: Some(controls.clone()) }
            }
        }
    }
}

/// The readable problems of a test set, in problem order.
#[derive(Clone, Debug)]
pub struct TestSet {
    pub dir: PathBuf,
    pub spec: DatasetSpec,
    pub problems: Vec<TestProblem>,
    /// Problems the expert failed on (left out of the data set).
    pub expert_failed: usize,
    /// Shards not written yet (an unfinished generation): their problems are missing.
    pub missing_shards: Vec<usize>,
}

impl TestSet {
    /// Read every complete shard of the data set in `dir` (each checked against the
    /// spec: metadata, shapes, problem coverage; a truncated or foreign file is an
    /// error naming it).
    pub fn read(model: &Model, dir: &Path) -> Result<TestSet, TestSetError> {
        if !dir.is_dir() {
            return Err(TestSetError::Missing(dir.to_path_buf()));
        }
        let ds = DatasetDir::new(dir);
        if !ds.spec_path().is_file() {
            return Err(TestSetError::NotADataSet(dir.to_path_buf()));
        }
        let spec = ds.spec()?;
        let mut set = TestSet {
            dir: dir.to_path_buf(),
            spec,
            problems: Vec::new(),
            expert_failed: 0,
            missing_shards: Vec::new(),
        };
        for i in 0..set.spec.num_shards() {
            let Some(shard) = ds.read_shard(&set.spec, i)? else {
                set.missing_shards.push(i);
                continue;
            };
            let path = ds.shard_path(i);
            let bad = |detail: String| TestSetError::Inconsistent { path: path.clone(), detail };
            set.expert_failed += shard.failed.len();
            let p = set.spec.scenario.obstacle_parameters();
            if shard.obstacle_dim != p {
                return Err(bad(format!("{} obstacle parameters, the scenario has {p}", shard.obstacle_dim)));
            }
            let mut next_row = 0usize;
            for (j, &k) in shard.problem.iter().enumerate() {
                // This problem's rows are contiguous: first in the stored obstacle order,
                // then (trees) again with the trees swapped.
                let start = shard.row_problem[next_row..]
                    .iter()
                    .position(|&r| r == k)
                    .map(|o| next_row + o)
                    .ok_or_else(|| bad(format!("problem {k} has no rows")))?;
                let count = shard.row_problem[start..].iter().take_while(|&&r| r == k).count();
                next_row = start + count;
                let orders = if set.spec.scenario == ScenarioKind::Trees { 2 } else { 1 };
                if count % orders != 0 {
                    return Err(bad(format!("problem {k} has {count} rows, not a multiple of {orders}")));
                }
                let rows = start..start + count / orders;
                let obstacles = shard.obstacles[j * p..(j + 1) * p].to_vec();
                let goal_qa = ActuatedVector::from_fn(|i, _| shard.goal[j * NA + i]);
                let scenario = scenario_of(set.spec.scenario, &obstacles);
                let start_qa = scenario.start_qa_or_default(model);
                let input = |r: usize| &shard.inputs[r * shard.input_dim..(r + 1) * shard.input_dim];
                let target = |r: usize| &shard.targets[r * shard.target_dim..(r + 1) * shard.target_dim];
                let expert = match set.spec.expert {
                    Expert::Vpsto => {
                        if rows.len() != 1 || shard.target_dim != VIA_POINTS * NA {
                            return Err(bad(format!(
                                "problem {k}: expected one via-point row of {}",
                                VIA_POINTS * NA
                            )));
                        }
                        ExpertRecord::ViaPoints(via_points_from_output(target(rows.start)))
                    }
                    Expert::Ilqr => {
                        if shard.input_dim < NX || shard.target_dim != NA {
                            return Err(bad(format!("problem {k}: rows are not control-net rows")));
                        }
                        let states =
                            rows.clone().map(|r| State::from_fn(|i, _| f64::from(input(r)[i]))).collect();
                        let controls = rows
                            .clone()
                            .map(|r| ActuatedVector::from_fn(|i, _| f64::from(target(r)[i])))
                            .collect();
                        ExpertRecord::Controls { states, controls }
                    }
                };
                set.problems.push(TestProblem {
                    index: k as usize,
                    scenario,
                    start_qa,
                    goal_qa,
                    obstacles,
                    expert_duration_s: shard.duration[j],
                    expert_samples: shard.steps[j] as usize,
                    expert,
                });
            }
        }
        if set.problems.is_empty() {
            return Err(TestSetError::Empty(dir.to_path_buf()));
        }
        set.problems.sort_by_key(|p| p.index);
        Ok(set)
    }
}

/// The scenario of a problem from its obstacle parameters.
pub fn scenario_of(kind: ScenarioKind, obstacles: &[f64]) -> Scenario {
    match kind {
        ScenarioKind::None => Scenario::none(),
        ScenarioKind::Wall => Scenario::wall(obstacles[0]),
        ScenarioKind::Trees => Scenario::trees(std::array::from_fn::<_, TREE_COUNT, _>(|i| {
            [obstacles[2 * i], obstacles[2 * i + 1]]
        })),
    }
}
