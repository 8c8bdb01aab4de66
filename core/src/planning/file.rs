//! The trajectory file (`craneplan.trajectory/2`, JSON; docs/TRAJECTORY_FORMAT.md and
//! docs/trajectory.schema.json): one planned, validated trajectory with its problem,
//! planner and settings. `craneplan plan` and the Python package write it; `render`,
//! `record`, `publish`, the workbench's *Files* and the Python package read it back.

use super::{Metrics, PlanDetails, PlanOutcome, Planner, Problem};
use crate::model::{ActuatedVector, JointVector};
use crate::planners::validation::Validation;
use crate::planners::{StopKind, StopReason, Trajectory};
use crate::scene::Scenario;
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

/// Version tag of the trajectory file; bumped on incompatible changes.
pub const TRAJECTORY_FORMAT: &str = "craneplan.trajectory/2";

/// One trajectory file. Units SI; joint vectors in natural order (`q`, `qd`: q1..q7;
/// `start_qa`, `goal_qa`, `u`, `via_points`: q1 q2 q3 q4 q7).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrajectoryFile {
    /// [`TRAJECTORY_FORMAT`].
    pub format: String,
    pub planner: Planner,
    /// The planner's settings and the facts of its run.
    pub settings: PlanDetails,
    pub scenario: Scenario,
    pub start_qa: [f64; 5],
    pub goal_qa: [f64; 5],
    /// Gripper point of the goal, world frame, m.
    pub goal_gripper: [f64; 3],
    /// Sampling step, s.
    pub dt: f64,
    /// Sample times `k·dt`, s.
    pub t: Vec<f64>,
    pub q: Vec<[f64; 7]>,
    pub qd: Vec<[f64; 7]>,
    /// Controls (accelerations of q1 q2 q3 q4 q7), one fewer than samples; planners that
    /// output controls only (iLQR-MPC, control net).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u: Option<Vec<[f64; 5]>>,
    /// Via-points of via-point planners (VP-STO, via-point net).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub via_points: Option<Vec<[f64; 5]>>,
    /// Duration, s (time of the last sample).
    pub duration: f64,
    pub compute_time_s: f64,
    pub stop_reason: StopKind,
    pub stop_detail: String,
    /// Normalised grapple energy at the last sample.
    pub final_energy: f64,
    /// The dense validation.
    pub validation: Validation,
}

/// Why a trajectory file cannot be read or written.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryFileError {
    #[error("cannot read {path}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("{path} is not a craneplan trajectory file: {source}")]
    Parse { path: PathBuf, source: serde_json::Error },
    #[error("{path}: format is {found:?}, this version reads {TRAJECTORY_FORMAT:?}")]
    Format { path: PathBuf, found: String },
    #[error("{path}: {detail}")]
    Invalid { path: PathBuf, detail: String },
}

fn rows<const N: usize>(v: &[nalgebra::SVector<f64, N>]) -> Vec<[f64; N]> {
    v.iter().map(|x| x.data.0[0]).collect()
}

fn vectors<const N: usize>(v: &[[f64; N]]) -> Vec<nalgebra::SVector<f64, N>> {
    v.iter().map(|x| nalgebra::SVector::from(*x)).collect()
}

impl TrajectoryFile {
    /// The file of `outcome` planned for `problem`, with its `metrics`.
    pub fn new(problem: &Problem, outcome: &PlanOutcome, metrics: &Metrics) -> Self {
        let t = &outcome.trajectory;
        TrajectoryFile {
            format: TRAJECTORY_FORMAT.to_string(),
            planner: outcome.planner,
            settings: outcome.details.clone(),
            scenario: problem.scenario.clone(),
            start_qa: problem.start_qa.data.0[0],
            goal_qa: problem.goal_qa.data.0[0],
            goal_gripper: problem.goal_gripper.data.0[0],
            dt: t.dt,
            t: t.times(),
            q: rows(&t.q),
            qd: rows(&t.qd),
            u: t.u.as_deref().map(rows),
            via_points: outcome.via_points.as_deref().map(rows),
            duration: t.duration(),
            compute_time_s: outcome.compute_time_s,
            stop_reason: outcome.stop.kind,
            stop_detail: outcome.stop.detail.clone(),
            final_energy: metrics.final_energy,
            validation: metrics.validation,
        }
    }

    /// The sampled trajectory.
    pub fn trajectory(&self) -> Trajectory {
        Trajectory {
            dt: self.dt,
            q: vectors(&self.q),
            qd: vectors(&self.qd),
            u: self.u.as_deref().map(vectors),
        }
    }

    /// The problem it was planned for (as recorded; not re-validated).
    pub fn problem(&self) -> Problem {
        Problem {
            scenario: self.scenario.clone(),
            start_qa: ActuatedVector::from(self.start_qa),
            goal_qa: ActuatedVector::from(self.goal_qa),
            goal_gripper: Vector3::from(self.goal_gripper),
        }
    }

    /// The metrics as recorded.
    pub fn metrics(&self) -> Metrics {
        Metrics { validation: self.validation, final_energy: self.final_energy }
    }

    /// The outcome as a planner returned it.
    pub fn outcome(&self) -> PlanOutcome {
        PlanOutcome {
            planner: self.planner,
            details: self.settings.clone(),
            trajectory: self.trajectory(),
            via_points: self.via_points.as_deref().map(vectors),
            validated: Some(self.validation),
            compute_time_s: self.compute_time_s,
            stop: StopReason::new(self.stop_reason, self.stop_detail.clone()),
        }
    }

    /// The document as JSON text (compact).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a trajectory file serialises")
    }

    /// Write the file atomically (an existing file is replaced only by a complete one).
    pub fn save(&self, path: &Path) -> Result<(), TrajectoryFileError> {
        crate::io::write_atomic(path, self.to_json().as_bytes())
            .map_err(|source| TrajectoryFileError::Write { path: path.to_path_buf(), source })
    }

    /// Read and check a file: its format tag, consistent sample counts, finite samples.
    pub fn load(path: &Path) -> Result<Self, TrajectoryFileError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| TrajectoryFileError::Read { path: path.to_path_buf(), source })?;
        Self::from_json(&text, path)
    }

    /// Parse and check JSON text; `path` names the source in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<Self, TrajectoryFileError> {
        let path = path.to_path_buf();
        #[derive(serde::Deserialize)]
        struct Tag {
            format: Option<String>,
        }
        let tag: Tag = serde_json::from_str(text)
            .map_err(|source| TrajectoryFileError::Parse { path: path.clone(), source })?;
        match tag.format {
            Some(f) if f == TRAJECTORY_FORMAT => {}
            found => {
                return Err(TrajectoryFileError::Format {
                    path,
                    found: found.unwrap_or_else(|| "missing".into()),
                });
            }
        }
        let file: TrajectoryFile = serde_json::from_str(text)
            .map_err(|source| TrajectoryFileError::Parse { path: path.clone(), source })?;
        file.check().map_err(|detail| TrajectoryFileError::Invalid { path, detail })?;
        Ok(file)
    }

    fn check(&self) -> Result<(), String> {
        let n = self.q.len();
        if n == 0 {
            return Err("no samples".into());
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(format!("dt must be a positive number of seconds, got {}", self.dt));
        }
        if self.qd.len() != n || self.t.len() != n {
            return Err(format!("{n} samples of q but {} of qd and {} of t", self.qd.len(), self.t.len()));
        }
        if let Some(u) = &self.u
            && u.len() + 1 != n
        {
            return Err(format!("{} controls for {n} samples (need one fewer)", u.len()));
        }
        let finite = |rows: &[[f64; 7]]| rows.iter().flatten().all(|v| v.is_finite());
        if !finite(&self.q) || !finite(&self.qd) {
            return Err("q or qd holds a value that is not finite".into());
        }
        Ok(())
    }
}

/// Joint vector rows of a file as nalgebra vectors (for callers that hold only `q`).
pub fn joint_vectors(rows: &[[f64; 7]]) -> Vec<JointVector> {
    vectors(rows)
}
