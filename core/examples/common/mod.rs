//! What the tuning examples share: the problems they run on.

use craneplan::learning::dataset::{DatasetSpec, Expert, ScenarioKind};

/// The tuning problems named on an example's command line, `<none|wall|trees> [count]
/// [seed]` (arguments 1–3): problem `k` is problem `k` of a VP-STO data-set spec with that
/// seed, with a new tree layout every 10 goals. Choices made with them use seeds other than
/// the test sets' (3001).
pub struct TuningProblems {
    pub kind: ScenarioKind,
    pub count: usize,
    pub seed: u64,
    pub spec: DatasetSpec,
}

impl TuningProblems {
    /// Panics with the argument's name where an argument does not parse (a tool for
    /// engineers, run by hand).
    pub fn from_args(args: &[String], default_count: usize, default_seed: u64) -> Self {
        let kind =
            ScenarioKind::from_name(args.get(1).map_or("none", String::as_str)).expect("none|wall|trees");
        let count: usize = args.get(2).map_or(default_count, |s| s.parse().expect("count"));
        let seed: u64 = args.get(3).map_or(default_seed, |s| s.parse().expect("seed"));
        let mut spec = DatasetSpec::new(kind, Expert::Vpsto, count, seed);
        spec.per_layout = 10;
        Self { kind, count, seed, spec }
    }
}
