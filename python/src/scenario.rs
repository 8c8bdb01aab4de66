//! `craneplan.Scenario`: obstacles beside the truck, optional start and goal, and
//! collision queries against them.

use crate::convert::{ArrayIn1, array1, json_to_py};
use crate::crane::{Crane, configuration, shipped};
use crate::errors;
use craneplan::collision::{CollisionChecker, PairDistance};
use craneplan::model::{Data, Model};
use craneplan::scene::{self, BUILTIN_SCENARIOS, Obstacles};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;
use std::sync::Arc;

/// A collision checker for one crane and this scenario's scene.
struct Checker {
    model: Arc<Model>,
    checker: CollisionChecker,
    data: Data,
}

/// A planning scenario (thesis §4.2): the truck plus `none`, a `wall` of some height or
/// two `trees`, optionally with a start and goal of the actuated joints. Every
/// constructor validates the fields against the shipped crane (ScenarioError names the
/// field and its range).
#[pyclass(module = "craneplan")]
pub struct Scenario {
    pub scenario: scene::Scenario,
    checker: Option<Checker>,
}

impl Scenario {
    pub fn validated(scenario: scene::Scenario, model: &Model) -> PyResult<Scenario> {
        scenario.validate(model).map_err(|e| errors::scenario_error(&e))?;
        Ok(Scenario { scenario, checker: None })
    }

    /// A scenario as recorded in a file, not re-validated.
    pub fn unchecked(scenario: scene::Scenario) -> Scenario {
        Scenario { scenario, checker: None }
    }

    /// The model to use: `crane`'s, or the shipped one; the scenario is re-validated
    /// against a crane other than the shipped one (its limits may differ).
    pub fn model_for(&self, crane: Option<&Crane>) -> PyResult<Arc<Model>> {
        match crane {
            None => Ok(shipped()),
            Some(c) => {
                if !Arc::ptr_eq(&c.model, &shipped()) {
                    self.scenario.validate(&c.model).map_err(|e| errors::scenario_error(&e))?;
                }
                Ok(c.model.clone())
            }
        }
    }

    fn checker(&mut self, crane: Option<&Crane>) -> PyResult<&mut Checker> {
        let model = self.model_for(crane)?;
        let stale = self.checker.as_ref().is_none_or(|c| !Arc::ptr_eq(&c.model, &model));
        if stale {
            let checker = CollisionChecker::new(&model, &self.scenario.scene());
            let data = Data::new(&model);
            self.checker = Some(Checker { model, checker, data });
        }
        Ok(self.checker.as_mut().expect("set above"))
    }
}

#[pymethods]
impl Scenario {
    /// Read and validate a scenario file (TOML, format of `assets/scenarios/*.toml`).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Scenario> {
        let s = scene::Scenario::from_file(&path).map_err(|e| errors::scenario_error(&e))?;
        Scenario::validated(s, &shipped())
    }

    /// A shipped scenario by name: `none`, `wall` or `trees`.
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Scenario> {
        let s = scene::Scenario::builtin(name).map_err(|e| errors::scenario_error(&e))?;
        Scenario::validated(s, &shipped())
    }

    /// Truck only, the crane's start, no goal.
    #[staticmethod]
    fn none() -> PyResult<Scenario> {
        Scenario::validated(scene::Scenario::none(), &shipped())
    }

    /// A wall of height `height` (m, 0.3 to 3.5) beside the truck.
    #[staticmethod]
    fn wall(height: f64) -> PyResult<Scenario> {
        Scenario::validated(scene::Scenario::wall(height), &shipped())
    }

    /// Two trees at ground positions `p1`, `p2` = (x, y) in the world frame, m.
    #[staticmethod]
    fn trees(p1: [f64; 2], p2: [f64; 2]) -> PyResult<Scenario> {
        Scenario::validated(scene::Scenario::trees([p1, p2]), &shipped())
    }

    /// Parse and validate scenario TOML text.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Scenario> {
        let s = scene::Scenario::from_toml_str(text).map_err(|e| errors::scenario_error(&e))?;
        Scenario::validated(s, &shipped())
    }

    /// The names `builtin` accepts.
    #[staticmethod]
    fn builtin_names() -> Vec<&'static str> {
        BUILTIN_SCENARIOS.to_vec()
    }

    /// The scenario as TOML text (parses back to an equal scenario).
    fn to_toml(&self) -> PyResult<String> {
        self.scenario.to_toml_string().map_err(|e| errors::scenario_error(&e))
    }

    /// Write the scenario as a TOML file.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        let text = self.to_toml()?;
        std::fs::write(&path, text).map_err(|e| {
            errors::ScenarioError::new_err(format!("cannot write scenario file {}: {e}", path.display()))
        })
    }

    fn __repr__(&self) -> String {
        let what = match &self.scenario.obstacles {
            Obstacles::None => "truck only".to_string(),
            Obstacles::Wall { height } => format!("wall {height} m"),
            Obstacles::Trees { positions } => format!("trees at {positions:?}"),
        };
        format!("Scenario('{}': {what})", self.scenario.name)
    }

    fn __eq__(&self, other: &Scenario) -> bool {
        self.scenario == other.scenario
    }

    #[getter]
    fn name(&self) -> &str {
        &self.scenario.name
    }

    /// `"none"`, `"wall"` or `"trees"`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.scenario.obstacles.kind_name()
    }

    /// The obstacles as in the TOML file: `{"kind": "wall", "height": 1.5}` etc.
    #[getter]
    fn obstacles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = serde_json::to_value(&self.scenario.obstacles)
            .map_err(|e| errors::ScenarioError::new_err(e.to_string()))?;
        json_to_py(py, &v)
    }

    /// The obstacle parameters the networks take: [] (none), [h] (wall),
    /// [x1, y1, x2, y2] (trees), m.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.scenario.obstacle_parameters())
    }

    /// Start of the actuated joints (5,), or None for the crane's fixed start.
    #[getter]
    fn start_qa<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.scenario.start_qa.map(|v| array1(py, &v))
    }

    /// Goal of the actuated joints (5,), or None.
    #[getter]
    fn goal_qa<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.scenario.goal_qa.map(|v| array1(py, &v))
    }

    /// Signed distances of every crane-body/obstacle pair at `q` (7 values, or 5 actuated
    /// ones with the grapple hanging): a dict with the keys of `craneplan check --json`:
    /// `collision` (bool), `depth` (deepest penetration, m, 0 if free), `min_distance` (m),
    /// `q` (7,) and `pairs`, a list of dicts `body`, `obstacle`, `distance` (m, negative =
    /// penetration), `point_on_body`, `point_on_obstacle` (3,), `normal` (3,, from the
    /// obstacle towards the body).
    #[pyo3(signature = (q, crane = None))]
    fn check<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayIn1<'py>,
        crane: Option<PyRef<'py, Crane>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let name = self.scenario.name.clone();
        let c = self.checker(crane.as_deref())?;
        let q = configuration(&c.model, &q, "q")?;
        let pairs = c.checker.signed_distances(&c.model, &mut c.data, &q);
        let free = c.checker.collision_free(&c.model, &mut c.data, &q);
        let (depth, _) = c.checker.penetration_depth(&c.model, &mut c.data, &q);
        let rows = PyList::empty(py);
        let row = |p: &PairDistance| -> PyResult<Bound<'py, PyDict>> {
            let d = PyDict::new(py);
            d.set_item("body", &c.checker.crane_bodies()[p.body].name)?;
            d.set_item("obstacle", &c.checker.obstacles()[p.obstacle].name)?;
            d.set_item("distance", p.distance)?;
            d.set_item("point_on_body", array1(py, p.point_on_body.as_slice()))?;
            d.set_item("point_on_obstacle", array1(py, p.point_on_obstacle.as_slice()))?;
            d.set_item("normal", array1(py, p.normal.as_slice()))?;
            Ok(d)
        };
        for p in &pairs {
            rows.append(row(p)?)?;
        }
        let min = pairs.iter().map(|p| p.distance).fold(f64::INFINITY, f64::min);
        let out = PyDict::new(py);
        out.set_item("scenario", name)?;
        out.set_item("q", array1(py, q.as_slice()))?;
        out.set_item("collision", !free)?;
        out.set_item("depth", depth)?;
        out.set_item("min_distance", if pairs.is_empty() { None } else { Some(min) })?;
        out.set_item("pairs", rows)?;
        Ok(out)
    }

    /// Signed distances only, one per pair in the order of `check`'s `pairs`, shape (n,), m.
    #[pyo3(signature = (q, crane = None))]
    fn distances<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayIn1<'py>,
        crane: Option<PyRef<'py, Crane>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let c = self.checker(crane.as_deref())?;
        let q = configuration(&c.model, &q, "q")?;
        let pairs = c.checker.signed_distances(&c.model, &mut c.data, &q);
        let d: Vec<f64> = pairs.iter().map(|p| p.distance).collect();
        Ok(array1(py, &d))
    }

    /// True if no crane body touches an obstacle at `q` (7 or 5 values, as in `check`).
    #[pyo3(signature = (q, crane = None))]
    fn collision_free<'py>(&mut self, q: ArrayIn1<'py>, crane: Option<PyRef<'py, Crane>>) -> PyResult<bool> {
        let c = self.checker(crane.as_deref())?;
        let q = configuration(&c.model, &q, "q")?;
        Ok(c.checker.collision_free(&c.model, &mut c.data, &q))
    }
}
