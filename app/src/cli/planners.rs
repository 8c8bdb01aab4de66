//! `plan` and `render` run planners through core's one dispatch
//! ([`craneplan::planning::plan`]), shared with the workbench, the recorders and data
//! generation.

use super::Globals;
use anyhow::Result;
use craneplan::planners::RunControl;
use craneplan::planning::{NetworkChoice, PlanOutcome, Planner, PlannerSettings, Problem, plan};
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
    let network = model.map_or(NetworkChoice::Shipped, NetworkChoice::File);
    Ok(plan(&g.model, planner, p, &PlannerSettings::seeded(seed), network, &RunControl::default())?)
}
