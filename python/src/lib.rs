//! `craneplan._core`: the craneplan core (crate `craneplan`) for Python.
//!
//! Arrays cross the boundary as NumPy `float64` arrays in natural joint order `q1..q7`
//! (SI units); the Python package `craneplan` re-exports everything defined here and its
//! type stubs (`craneplan/_core.pyi`) document every shape.

mod convert;
mod crane;
mod errors;
mod plan;
mod scenario;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("CORE_VERSION", craneplan::VERSION)?;
    m.add_class::<crane::Crane>()?;
    m.add_class::<scenario::Scenario>()?;
    m.add_class::<plan::Trajectory>()?;
    m.add_function(wrap_pyfunction!(plan::plan, m)?)?;
    m.add_function(wrap_pyfunction!(plan::planners, m)?)?;
    m.add_function(wrap_pyfunction!(plan::shipped_network, m)?)?;
    m.add("CraneplanError", py.get_type::<errors::CraneplanError>())?;
    m.add("ModelError", py.get_type::<errors::ModelError>())?;
    m.add("ScenarioError", py.get_type::<errors::ScenarioError>())?;
    m.add("IkError", py.get_type::<errors::IkError>())?;
    m.add("PlanError", py.get_type::<errors::PlanError>())?;
    Ok(())
}
