//! `craneplan.plan` and `craneplan.Trajectory`: any planner on one problem, the result
//! as NumPy arrays, and the trajectory file the CLI writes.

use crate::convert::{ArrayIn1, array1, json_to_py};
use crate::crane::Crane;
use crate::errors::{self, message};
use crate::scenario::Scenario;
use craneplan::collision::CollisionChecker;
use craneplan::model::ActuatedVector;
use craneplan::planners::RunControl;
use craneplan::planning::{
    self, NetworkChoice, Planner, PlannerSettings, Problem, ProblemError, TrajectoryFile,
};
use nalgebra::Vector3;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

fn problem_error(e: &ProblemError) -> PyErr {
    match e {
        ProblemError::Unreachable(_) => errors::IkError::new_err(message(e)),
        ProblemError::Scenario(_) => errors::ScenarioError::new_err(message(e)),
        _ => errors::PlanError::new_err(message(e)),
    }
}

/// `base` with every key of `over` replaced, recursing into objects (a partial settings
/// dict changes only the fields it names). A key that `base` lacks is an error naming
/// its path and the keys there are.
fn merge(base: &mut serde_json::Value, over: serde_json::Value, path: &str) -> Result<(), String> {
    match (base, over) {
        (serde_json::Value::Object(b), serde_json::Value::Object(o)) => {
            for (k, v) in o {
                let at = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v, &at)?,
                    None => {
                        let known: Vec<&str> = b.keys().map(String::as_str).collect();
                        return Err(format!("unknown field `{at}`, expected one of {}", known.join(", ")));
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
    Ok(())
}

/// The default settings with `overrides` (JSON text of a Python dict) merged in; unknown
/// fields are refused by the settings' own deserialiser.
fn settings_from(overrides: Option<String>, seed: Option<u64>) -> PyResult<PlannerSettings> {
    let mut settings = PlannerSettings::default();
    if let Some(text) = overrides {
        let over: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| PyValueError::new_err(format!("settings: {e}")))?;
        let mut value = serde_json::to_value(&settings).expect("settings serialise");
        merge(&mut value, over, "")
            .map_err(|e| errors::PlanError::new_err(format!("invalid planner settings: {e}")))?;
        settings = serde_json::from_value(value)
            .map_err(|e| errors::PlanError::new_err(format!("invalid planner settings: {e}")))?;
    }
    if let Some(seed) = seed {
        settings.vpsto.seed = seed;
    }
    Ok(settings)
}

/// The JSON text of a Python object (through the standard `json` module).
fn json_text(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<String> {
    py.import("json")?.call_method1("dumps", (obj,))?.extract()
}

/// Plan a motion for `scenario` from its start (or `start`, actuated joints (5,)) to
/// `goal`: a gripper position (3,) in the world, m (solved by IK with the rotator at
/// `q7`), or actuated joints (5,). `planner`: `vpsto`, `ilqr`, `vpsto-net`, `oc-net`.
/// `seed`: VP-STO's seed (default: `settings`' or 1, as the CLI). `settings`: a dict of
/// planner settings overriding the defaults (keys of a trajectory file's settings, e.g.
/// `{"vpsto": {"population": 30}}`). `network`: a network file for the network
/// planners (default: the one shipped for the scenario). The GIL is released while the
/// planner runs; Ctrl-C cancels it.
#[pyfunction]
#[pyo3(signature = (scenario, goal, planner = "vpsto", seed = None, *, q7 = 0.0, start = None, settings = None, network = None, crane = None))]
#[allow(clippy::too_many_arguments)]
pub fn plan(
    py: Python<'_>,
    scenario: &Scenario,
    goal: ArrayIn1<'_>,
    planner: &str,
    seed: Option<u64>,
    q7: f64,
    start: Option<ArrayIn1<'_>>,
    settings: Option<Bound<'_, PyAny>>,
    network: Option<PathBuf>,
    crane: Option<PyRef<'_, Crane>>,
) -> PyResult<Trajectory> {
    let model = scenario.model_for(crane.as_deref())?;
    let kind = Planner::from_name(planner).ok_or_else(|| {
        PyValueError::new_err(format!("unknown planner '{planner}': one of {}", Planner::NAMES.join(", ")))
    })?;
    let start: Option<ActuatedVector> =
        start.map(|s| crate::convert::vector(&s, "start", "q1, q2, q3, q4, q7")).transpose()?;
    let goal_len = goal.as_array().len();
    let problem = match goal_len {
        3 => {
            let xyz: Vector3<f64> = crate::convert::vector(&goal, "goal", "x, y, z")?;
            Problem::from_gripper_goal(&model, scenario.scenario.clone(), start, xyz, q7)
        }
        5 => {
            let qa: ActuatedVector = crate::convert::vector(&goal, "goal", "q1, q2, q3, q4, q7")?;
            Problem::new(&model, scenario.scenario.clone(), start, qa)
        }
        n => {
            return Err(PyValueError::new_err(format!(
                "goal must be a gripper position (x, y, z) or actuated joints (q1, q2, q3, q4, q7), got {n} values"
            )));
        }
    }
    .map_err(|e| problem_error(&e))?;
    let overrides = settings.map(|s| json_text(py, &s)).transpose()?;
    let settings = settings_from(overrides, seed)?;
    let network = network.as_deref().map_or(NetworkChoice::Shipped, NetworkChoice::File);

    let cancel = AtomicBool::new(false);
    let result = py.detach(|| {
        std::thread::scope(|scope| {
            let (done, finished) = mpsc::channel();
            let (model, problem, settings, cancel) = (&*model, &problem, &settings, &cancel);
            scope.spawn(move || {
                let run = || {
                    let control = RunControl { cancel: Some(cancel), progress: None };
                    let outcome = planning::plan(model, kind, problem, settings, network, &control)?;
                    let mut checker = CollisionChecker::new(model, &problem.scenario.scene());
                    let metrics = outcome.metrics(model, problem, &mut checker);
                    Ok::<_, planning::PlanError>(TrajectoryFile::new(problem, &outcome, &metrics))
                };
                let _ = done.send(run());
            });
            // Python signals (Ctrl-C) are checked while the planner runs; one cancels it.
            let mut interrupted = None;
            let file = loop {
                match finished.recv_timeout(Duration::from_millis(20)) {
                    Ok(file) => break file,
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        if interrupted.is_none()
                            && let Err(e) = Python::attach(|py| py.check_signals())
                        {
                            cancel.store(true, Ordering::Relaxed);
                            interrupted = Some(e);
                        }
                    }
                    Err(mpsc::RecvTimeoutError::Disconnected) => {
                        return Err(errors::PlanError::new_err("the planner panicked"));
                    }
                }
            };
            match interrupted {
                Some(e) => Err(e),
                None => file.map_err(|e| errors::PlanError::new_err(message(&e))),
            }
        })
    })?;
    Trajectory::new(py, result)
}

/// A planned, validated trajectory (the `craneplan.trajectory` file of `craneplan plan
/// --out`). Arrays are read-only float64: `t` (n,), `q`, `qd` (n, 7), `u` (n - 1, 5) or
/// None, `via_points` (k, 5) or None.
#[pyclass(module = "craneplan", frozen)]
pub struct Trajectory {
    file: TrajectoryFile,
    t: Py<PyArray1<f64>>,
    q: Py<PyArray2<f64>>,
    qd: Py<PyArray2<f64>>,
    u: Option<Py<PyArray2<f64>>>,
    via_points: Option<Py<PyArray2<f64>>>,
}

fn readonly<'py, T>(a: Bound<'py, T>) -> PyResult<Py<T>> {
    a.as_any().call_method1("setflags", (false,))?;
    Ok(a.unbind())
}

fn table<const N: usize>(py: Python<'_>, rows: &[[f64; N]]) -> PyResult<Py<PyArray2<f64>>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let a = Array2::from_shape_vec((rows.len(), N), flat).expect("rows of N values");
    readonly(a.into_pyarray(py))
}

impl Trajectory {
    fn new(py: Python<'_>, file: TrajectoryFile) -> PyResult<Trajectory> {
        Ok(Trajectory {
            t: readonly(array1(py, &file.t))?,
            q: table(py, &file.q)?,
            qd: table(py, &file.qd)?,
            u: file.u.as_deref().map(|u| table(py, u)).transpose()?,
            via_points: file.via_points.as_deref().map(|v| table(py, v)).transpose()?,
            file,
        })
    }

    fn field<'py>(&self, py: Python<'py>, value: impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
        let v = serde_json::to_value(value).map_err(|e| errors::PlanError::new_err(e.to_string()))?;
        json_to_py(py, &v)
    }
}

#[pymethods]
impl Trajectory {
    /// Read a trajectory file (as written by `craneplan plan --out` or `Trajectory.save`).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Trajectory> {
        let file = TrajectoryFile::load(&path).map_err(|e| errors::PlanError::new_err(message(&e)))?;
        Trajectory::new(py, file)
    }

    /// Write the trajectory file (JSON, replaced atomically).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.file.save(&path).map_err(|e| errors::PlanError::new_err(message(&e)))
    }

    /// The trajectory file as JSON text.
    fn to_json(&self) -> String {
        self.file.to_json()
    }

    fn __len__(&self) -> usize {
        self.file.q.len()
    }

    fn __repr__(&self) -> String {
        let v = &self.file.validation.planned;
        format!(
            "Trajectory({}: {} samples, {:.2} s, {}, goal error {:.3} m)",
            self.file.planner.name(),
            self.file.q.len(),
            self.file.duration,
            if v.collision_free { "collision-free" } else { "IN COLLISION" },
            v.goal_error
        )
    }

    /// `vpsto`, `ilqr`, `vpsto-net` or `oc-net`.
    #[getter]
    fn planner(&self) -> &'static str {
        self.file.planner.name()
    }

    #[getter]
    fn t(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.t.clone_ref(py)
    }

    #[getter]
    fn q(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.q.clone_ref(py)
    }

    #[getter]
    fn qd(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.qd.clone_ref(py)
    }

    #[getter]
    fn u(&self, py: Python<'_>) -> Option<Py<PyArray2<f64>>> {
        self.u.as_ref().map(|u| u.clone_ref(py))
    }

    #[getter]
    fn via_points(&self, py: Python<'_>) -> Option<Py<PyArray2<f64>>> {
        self.via_points.as_ref().map(|v| v.clone_ref(py))
    }

    /// Sampling step, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.file.dt
    }

    /// Duration, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.file.duration
    }

    /// Planner wall time, s.
    #[getter]
    fn compute_time_s(&self) -> f64 {
        self.file.compute_time_s
    }

    #[getter]
    fn stop_reason<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, self.file.stop_reason)
    }

    #[getter]
    fn stop_detail(&self) -> &str {
        &self.file.stop_detail
    }

    /// Normalised energy left in the grapple at the last sample.
    #[getter]
    fn final_energy(&self) -> f64 {
        self.file.final_energy
    }

    /// The dense validation: `points`, `collision_free`, `min_clearance` (m),
    /// `max_position_violation`, `max_velocity_ratio`, `max_acceleration_ratio`,
    /// `goal_error` (m), and `swing`: the swing-aware replay's `collision_free`,
    /// `min_clearance_m`, `max_swing_rad`, `final_energy`, `settle_time_s`.
    #[getter]
    fn validation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, &self.file.validation)
    }

    /// The planner's settings and the facts of its run, as in the file.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, &self.file.settings)
    }

    /// The scenario it was planned in.
    #[getter]
    fn scenario(&self) -> Scenario {
        Scenario::unchecked(self.file.scenario.clone())
    }

    #[getter]
    fn start_qa<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.file.start_qa)
    }

    #[getter]
    fn goal_qa<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.file.goal_qa)
    }

    /// Gripper point of the goal, world frame, m.
    #[getter]
    fn goal_gripper<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.file.goal_gripper)
    }
}

/// The names `plan` accepts.
#[pyfunction]
pub fn planners() -> Vec<&'static str> {
    Planner::NAMES.to_vec()
}

/// The safetensors bytes of the network shipped for `policy` (`via-point`, `control`)
/// in scenario `kind` (`none`, `wall`, `trees`), and its file name; raises PlanError if
/// none is shipped.
#[pyfunction]
pub fn shipped_network<'py>(
    py: Python<'py>,
    policy: &str,
    kind: &str,
) -> PyResult<(String, Bound<'py, PyBytes>)> {
    let p = craneplan::learning::features::Policy::from_name(policy)
        .ok_or_else(|| PyValueError::new_err(format!("unknown policy '{policy}': via-point or control")))?;
    let (name, bytes) = craneplan::learning::shipped::shipped(p, kind).ok_or_else(|| {
        errors::PlanError::new_err(format!("no shipped {policy} net for the {kind} scenario"))
    })?;
    Ok((name.to_string(), PyBytes::new(py, bytes)))
}
