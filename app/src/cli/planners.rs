//! `plan` and `render` run planners through [`craneplan_app::planning`], the one dispatch shared
//! with the workbench.

use super::Globals;
use anyhow::Result;
use craneplan::planners::RunControl;
use craneplan_app::planning::{self, NetworkChoice, PlanOutcome, PlannerKind, Problem};
use std::path::Path;

pub fn run(
    g: &Globals,
    kind: PlannerKind,
    p: &Problem,
    seed: u64,
    model: Option<&Path>,
) -> Result<PlanOutcome> {
    let network = model.map_or(NetworkChoice::Shipped, NetworkChoice::File);
    planning::run(&g.model, kind, p, seed, network, &RunControl::default())
}
