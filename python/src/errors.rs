//! The core's errors as Python exceptions: one base class, one subclass per core error
//! kind, the message being the core's `Display` followed by its cause chain.

use pyo3::PyErr;
use pyo3::create_exception;
use pyo3::exceptions::PyException;

create_exception!(
    craneplan,
    CraneplanError,
    PyException,
    "Base class of the errors raised by craneplan's core."
);
create_exception!(craneplan, ModelError, CraneplanError, "The crane description could not be loaded.");
create_exception!(
    craneplan,
    ScenarioError,
    CraneplanError,
    "A scenario could not be read, or a field is out of range (the message names the field)."
);
create_exception!(
    craneplan,
    IkError,
    CraneplanError,
    "No configuration puts the gripper at the target (the message gives the closest reachable point)."
);
create_exception!(
    craneplan,
    PlanError,
    CraneplanError,
    "Planning failed: invalid problem, missing network, or the planner could not run."
);

/// `error: cause: cause …`, the way the command-line tool prints an error.
pub fn message(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        let line = cause.to_string();
        if !text.contains(&line) {
            text.push_str(": ");
            text.push_str(&line);
        }
        source = cause.source();
    }
    text
}

pub fn model_error(e: &craneplan::model::ModelError) -> PyErr {
    ModelError::new_err(message(e))
}

pub fn scenario_error(e: &craneplan::scene::ScenarioError) -> PyErr {
    ScenarioError::new_err(message(e))
}

pub fn ik_error(e: &craneplan::kinematics::ik::IkError) -> PyErr {
    IkError::new_err(message(e))
}
