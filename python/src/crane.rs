//! `craneplan.Crane`: the crane model with its kinematics and dynamics.

use crate::convert::{ArrayIn1, ArrayIn2, array1, matrix, rows, stack, vector};
use crate::errors;
use craneplan::dynamics::{self, State};
use craneplan::kinematics::{self, ik};
use craneplan::model::{ActuatedVector, Data, JointVector, Model, N_DH_FRAMES, NA, NQ};
use nalgebra::Vector3;
use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

/// The shipped crane, built once per process.
pub fn shipped() -> Arc<Model> {
    static SHIPPED: OnceLock<Arc<Model>> = OnceLock::new();
    SHIPPED.get_or_init(|| Arc::new(Model::default_crane())).clone()
}

const Q: &str = "q1..q7: rad, q4 in m";
const QD: &str = "q̇1..q̇7: rad/s, q̇4 in m/s";
const QA: &str = "q1, q2, q3, q4, q7: rad, q4 in m";
const U: &str = "accelerations of q1, q2, q3, q4, q7: rad/s², m/s² for q4";
const X: &str = "q1..q7 then q̇1..q̇7";
const XYZ: &str = "x, y, z in the world frame, m";

/// The crane: kinematic tree, inertias, limits. `Crane()` is the shipped crane,
/// `Crane(path)` loads a `crane.toml` (its `urdf` entry relative to the file).
#[pyclass(module = "craneplan")]
pub struct Crane {
    pub model: Arc<Model>,
    data: Data,
}

impl Crane {
    pub fn from_model(model: Arc<Model>) -> Crane {
        let data = Data::new(&model);
        Crane { model, data }
    }
}

/// Full configuration `q` from 7 values, or from 5 actuated values with the grapple at its
/// hanging equilibrium.
pub fn configuration(model: &Model, q: &ArrayIn1<'_>, name: &str) -> PyResult<JointVector> {
    if q.as_array().len() == NA {
        let qa: ActuatedVector = vector(q, name, QA)?;
        Ok(kinematics::hanging_configuration(model, &qa))
    } else {
        vector(q, name, "7 joint positions q1..q7, or 5 actuated ones q1, q2, q3, q4, q7")
    }
}

#[pymethods]
impl Crane {
    #[new]
    #[pyo3(signature = (path = None))]
    fn new(path: Option<PathBuf>) -> PyResult<Crane> {
        let model = match path {
            None => shipped(),
            Some(p) => Arc::new(Model::from_params_file(&p).map_err(|e| errors::model_error(&e))?),
        };
        Ok(Crane::from_model(model))
    }

    fn __repr__(&self) -> String {
        format!("Crane('{}')", self.model.name)
    }

    /// Name of the robot in its URDF.
    #[getter]
    fn name(&self) -> &str {
        &self.model.name
    }

    /// Sampling time Ts of the discrete dynamics (4.10), s.
    #[getter]
    fn sampling_time(&self) -> f64 {
        self.model.sampling_time
    }

    /// The fixed start configuration's actuated joints, shape (5,).
    #[getter]
    fn start_qa<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.model.start_qa.as_slice())
    }

    /// Control-safe limits: `position_lower`, `position_upper`, `velocity` (7,),
    /// `acceleration` (5,), `q5_relative_to_hanging` (bool: q5's position limits are
    /// offsets from its plumb value pi/2 - q2 - q3).
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let l = &self.model.limits;
        let d = PyDict::new(py);
        d.set_item("position_lower", array1(py, l.position_lower.as_slice()))?;
        d.set_item("position_upper", array1(py, l.position_upper.as_slice()))?;
        d.set_item("velocity", array1(py, l.velocity.as_slice()))?;
        d.set_item("acceleration", array1(py, l.acceleration.as_slice()))?;
        d.set_item("q5_relative_to_hanging", l.q5_relative_to_hanging)?;
        Ok(d)
    }

    /// Gripper point (origin of DH frame 8) in the world, m, shape (3,), for `q` (7,).
    fn fk<'py>(&mut self, py: Python<'py>, q: ArrayIn1<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q: JointVector = vector(&q, "q", Q)?;
        kinematics::forward_kinematics(&self.model, &mut self.data, &q);
        Ok(array1(py, kinematics::gripper_position(&self.model, &self.data).as_slice()))
    }

    /// Gripper points for many configurations: `Q` (n, 7) -> (n, 3), m.
    fn fk_many<'py>(&mut self, py: Python<'py>, q: ArrayIn2<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let view = q.as_array();
        if view.ncols() != NQ {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "Q must have shape (n, 7) ({Q} per row), got ({}, {})",
                view.nrows(),
                view.ncols()
            )));
        }
        let mut out = Vec::with_capacity(view.nrows() * 3);
        for row in view.rows() {
            let q = JointVector::from_iterator(row.iter().copied());
            kinematics::forward_kinematics(&self.model, &mut self.data, &q);
            out.extend_from_slice(kinematics::gripper_position(&self.model, &self.data).as_slice());
        }
        let out = numpy::ndarray::Array2::from_shape_vec((view.nrows(), 3), out).expect("n rows of 3");
        Ok(out.into_pyarray(py))
    }

    /// Seconds per call of the Rust work behind `fk` (forward kinematics and the gripper
    /// point, no Python in between), the best of `repeats` timed loops of `n` calls: the
    /// baseline of the per-call overhead figure in README.md.
    #[pyo3(signature = (q, n = 100_000, repeats = 5))]
    fn _time_fk(&mut self, py: Python<'_>, q: ArrayIn1<'_>, n: usize, repeats: usize) -> PyResult<f64> {
        let q: JointVector = vector(&q, "q", Q)?;
        let (model, data) = (&self.model, &mut self.data);
        Ok(py.detach(|| {
            (0..repeats.max(1))
                .map(|_| {
                    let t0 = std::time::Instant::now();
                    for _ in 0..n {
                        let q = std::hint::black_box(q);
                        kinematics::forward_kinematics(model, data, &q);
                        std::hint::black_box(kinematics::gripper_position(model, data));
                    }
                    t0.elapsed().as_secs_f64() / n.max(1) as f64
                })
                .fold(f64::INFINITY, f64::min)
        }))
    }

    /// World placements of the DH frames K0..K12 as homogeneous transforms, shape (13, 4, 4).
    fn dh_frames<'py>(&mut self, py: Python<'py>, q: ArrayIn1<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let q: JointVector = vector(&q, "q", Q)?;
        let frames = kinematics::dh_frames(&self.model, &mut self.data, &q);
        let out = Array3::from_shape_fn((N_DH_FRAMES, 4, 4), |(k, i, j)| {
            let f = &frames[k];
            match (i, j) {
                (3, 3) => 1.0,
                (3, _) => 0.0,
                (_, 3) => f.trans[i],
                _ => f.rot[(i, j)],
            }
        });
        Ok(out.into_pyarray(py))
    }

    /// Jacobian d(gripper point)/dq in the world frame, shape (3, 7) (m/rad, m/m for q4).
    fn gripper_jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayIn1<'py>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q: JointVector = vector(&q, "q", Q)?;
        kinematics::forward_kinematics(&self.model, &mut self.data, &q);
        Ok(matrix(py, &kinematics::gripper_jacobian(&self.model, &self.data)))
    }

    /// Joint-space mass matrix D(q) of (4.4) by CRBA, shape (7, 7) (kg m², kg m, kg).
    fn mass_matrix<'py>(&mut self, py: Python<'py>, q: ArrayIn1<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q: JointVector = vector(&q, "q", Q)?;
        Ok(matrix(py, &dynamics::crba(&self.model, &mut self.data, &q)))
    }

    /// Bias forces C(q, q̇) q̇ + g(q) of (4.4) by RNEA, without friction, shape (7,) (N m, N for q4).
    fn bias<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayIn1<'py>,
        qd: ArrayIn1<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q: JointVector = vector(&q, "q", Q)?;
        let qd: JointVector = vector(&qd, "qd", QD)?;
        Ok(array1(py, dynamics::bias(&self.model, &mut self.data, &q, &qd).as_slice()))
    }

    /// Gravity forces g(q), shape (7,) (N m, N for q4).
    fn gravity<'py>(&mut self, py: Python<'py>, q: ArrayIn1<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q: JointVector = vector(&q, "q", Q)?;
        Ok(array1(py, dynamics::gravity(&self.model, &mut self.data, &q).as_slice()))
    }

    /// One step of the discrete dynamics (4.10): state `x` (14,) = [q, q̇], control `u` (5,)
    /// = accelerations of q1, q2, q3, q4, q7, held for Ts; returns the next state (14,).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        x: ArrayIn1<'py>,
        u: ArrayIn1<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x: State = vector(&x, "x", X)?;
        let u: ActuatedVector = vector(&u, "u", U)?;
        Ok(array1(py, dynamics::step(&self.model, &mut self.data, &x, &u).as_slice()))
    }

    /// Steps of (4.10) from `x0` (14,) under the controls `U` (n, 5): states (n + 1, 14),
    /// the first being `x0`.
    fn rollout<'py>(
        &mut self,
        py: Python<'py>,
        x0: ArrayIn1<'py>,
        u: ArrayIn2<'py>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut x: State = vector(&x0, "x0", X)?;
        let controls: Vec<ActuatedVector> = rows(&u, "U", U)?;
        let mut states = Vec::with_capacity(controls.len() + 1);
        states.push(x);
        for u in &controls {
            x = dynamics::step(&self.model, &mut self.data, &x, u);
            states.push(x);
        }
        Ok(stack(py, &states))
    }

    /// Full configuration (7,) for the actuated joints `qa` (5,) with the grapple (q5, q6)
    /// at its static hanging equilibrium (gravity torques of q5 and q6 vanish).
    fn equilibrium<'py>(&self, py: Python<'py>, qa: ArrayIn1<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let qa: ActuatedVector = vector(&qa, "qa", QA)?;
        Ok(array1(py, kinematics::hanging_configuration(&self.model, &qa).as_slice()))
    }

    /// Actuated joints `qa` (5,) that put the gripper point at `xyz` (3,) with the rotator at
    /// `q7` and the grapple hanging; `seed` (5,) prefers the nearest such posture. Collisions
    /// are not checked. Raises IkError (with the closest reachable point) if out of reach.
    #[pyo3(signature = (xyz, q7 = 0.0, seed = None))]
    fn ik<'py>(
        &self,
        py: Python<'py>,
        xyz: ArrayIn1<'py>,
        q7: f64,
        seed: Option<ArrayIn1<'py>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let target: Vector3<f64> = vector(&xyz, "xyz", XYZ)?;
        let seed: Option<ActuatedVector> = seed.map(|s| vector(&s, "seed", QA)).transpose()?;
        let solution = ik::solve_gripper_position(&self.model, &target, q7, seed.as_ref())
            .map_err(|e| errors::ik_error(&e))?;
        Ok(array1(py, solution.qa.as_slice()))
    }
}
