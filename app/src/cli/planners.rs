//! `plan` and `render` run planners through core's one dispatch
//! ([`craneplan::planning::plan`]), shared with the workbench, the recorders and data
//! generation.

use super::Globals;
use anyhow::Result;
use craneplan::planners::RunControl;
use craneplan::planning::{NetworkChoice, PlanError, PlanOutcome, Planner, PlannerSettings, Problem, plan};
use std::path::Path;

/// Run `planner` on `p` with the default settings, VP-STO seeded by `seed`, and the given
/// network file (else the shipped net).
pub fn run(
    g: &Globals,
    planner: Planner,
    p: &Problem,
    seed: u64,
    model: Option<&Path>,
) -> Result<PlanOutcome> {
    run_with(g, planner, p, &PlannerSettings::seeded(seed), model)
}

/// [`run`] with the given settings.
pub fn run_with(
    g: &Globals,
    planner: Planner,
    p: &Problem,
    settings: &PlannerSettings,
    model: Option<&Path>,
) -> Result<PlanOutcome> {
    let network = model.map_or(NetworkChoice::Shipped, NetworkChoice::File);
    plan(&g.model, planner, p, settings, network, &RunControl::default()).map_err(|e| match e {
        PlanError::NoShippedNetwork { .. } => anyhow::anyhow!("{e}: pass --model FILE"),
        e => e.into(),
    })
}
