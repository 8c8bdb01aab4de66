//! The result of an evaluation study as one value ([`Report`]) and its three renderings:
//! `report.md` ([`Report::to_markdown`]), `metrics.csv` ([`Report::to_csv`]) and
//! `summary.json` ([`Report::to_json`], which [`Report::from_json`] reads back). Text
//! only: writing the files and drawing the figures is the caller's.

use super::hybrid::HybridComparison;
use super::per_problem::{TrajectoryMetrics, to_csv};
use super::study::ExpertRerun;
use super::summary::Summary;
use super::test_set::TestSet;
use crate::learning::dataset::{Expert, ScenarioKind};
use crate::learning::network::Network;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::PathBuf;

/// The network evaluated, as the report describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetworkFacts {
    pub layers: usize,
    pub width: usize,
    pub epochs: usize,
    pub train_samples: usize,
    pub val_samples: usize,
    /// What the validation split held out (`rows`, `trajectories`, `layouts`).
    pub split: String,
    pub val_loss: f64,
}

/// A figure of the report: its file (next to `report.md`) and caption.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Figure {
    pub file: String,
    pub caption: String,
}

/// A review recording written with the report (`craneplan eval --rerun FILE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordingFacts {
    pub out: PathBuf,
    pub recordings: usize,
    pub runs: usize,
    pub time_points: usize,
}

/// Everything `report.md`, `metrics.csv` and `summary.json` hold about one network on one
/// test set (SI units; rates are fractions).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// The network's name (its file, or the shipped network's).
    pub model: String,
    /// The test set's folder.
    pub test: PathBuf,
    pub scenario: ScenarioKind,
    pub expert: Expert,
    /// `via-point` or `control`.
    pub policy: String,
    /// `LAYERSxWIDTH`.
    pub architecture: String,
    pub network: NetworkFacts,
    /// The test set's spec in one line ([`crate::learning::dataset::DatasetSpec::summary`]).
    pub test_set: String,
    /// Control net: rolled out until the goal tolerance, at most this many steps.
    pub until_goal: Option<usize>,
    /// The crane description used (`shipped` or its file).
    pub crane: String,
    /// craneplan version and revision that measured this.
    pub code: String,
    pub summary: Summary,
    pub expert_rerun: Option<ExpertRerun>,
    pub expert_failed_in_test_set: usize,
    /// Shards of the test set not written yet (their problems are missing).
    pub missing_shards: Vec<usize>,
    pub figures: Vec<Figure>,
    /// The review recording, if one was written.
    pub rerun: Option<RecordingFacts>,
    /// Every problem's metrics, in problem order (the rows of `metrics.csv`).
    pub problems: Vec<TrajectoryMetrics>,
    /// `eval --planner vpsto-hybrid|oc-hybrid`: the hybrid against its cold expert on the
    /// same problems in the same run (the rows above are then the hybrid's trajectories).
    #[serde(default)]
    pub hybrid: Option<HybridComparison>,
}

impl Report {
    /// The report of `net` (named `source`) on `set` with per-problem `metrics`; no
    /// figures or recording yet.
    pub fn new(
        set: &TestSet,
        net: &Network,
        source: &str,
        until_goal: Option<usize>,
        crane: &str,
        metrics: Vec<TrajectoryMetrics>,
        expert_rerun: Option<ExpertRerun>,
    ) -> Report {
        let a = net.architecture();
        let t = &net.training;
        Report {
            model: source.to_string(),
            test: set.dir.clone(),
            scenario: set.spec.scenario,
            expert: set.spec.expert,
            policy: set.spec.expert.policy().name().to_string(),
            architecture: format!("{}x{}", a.layers, a.width),
            network: NetworkFacts {
                layers: a.layers,
                width: a.width,
                epochs: t.epochs,
                train_samples: t.train_samples,
                val_samples: t.val_samples,
                split: t.split.clone(),
                val_loss: t.val_loss,
            },
            test_set: set.spec.summary(),
            until_goal,
            crane: crane.to_string(),
            code: crate::VERSION.to_string(),
            summary: Summary::of(&metrics),
            expert_rerun,
            expert_failed_in_test_set: set.expert_failed,
            missing_shards: set.missing_shards.clone(),
            figures: Vec::new(),
            rerun: None,
            problems: metrics,
            hybrid: None,
        }
    }

    /// `metrics.csv`: a header and one line per problem.
    pub fn to_csv(&self) -> String {
        to_csv(&self.problems)
    }

    /// `summary.json` (pretty-printed).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a report serialises")
    }

    /// A report from its [`Self::to_json`] text.
    pub fn from_json(text: &str) -> Result<Report, serde_json::Error> {
        serde_json::from_str(text)
    }

    /// `report.md`: the setup, the results table (rates with their Wilson 95 %
    /// intervals) and the figures.
    pub fn to_markdown(&self) -> String {
        let (n, s) = (&self.network, &self.summary);
        let mut md = String::new();
        let w = &mut md;
        let _ = writeln!(
            w,
            "# Evaluation: {} net {}×{} on `{}`\n",
            self.policy,
            n.layers,
            n.width,
            self.test.display()
        );
        let _ = writeln!(w, "| | |\n|---|---|");
        let _ = writeln!(
            w,
            "| model | `{}` ({} epochs, {} train / {} validation samples split by {}, val loss {:.4e}) |",
            self.model, n.epochs, n.train_samples, n.val_samples, n.split, n.val_loss
        );
        let _ = writeln!(
            w,
            "| test set | {} ({} problems evaluated; {} expert failures left out of the set{}) |",
            self.test_set,
            s.trajectories,
            self.expert_failed_in_test_set,
            if self.missing_shards.is_empty() {
                String::new()
            } else {
                format!("; shards {:?} not written yet", self.missing_shards)
            }
        );
        let _ = writeln!(w, "| crane | {} |", self.crane);
        let horizon = match (self.expert, self.until_goal) {
            (Expert::Vpsto, _) => "one call, spline, exact time scaling (as VP-STO)".to_string(),
            (Expert::Ilqr, None) => "stopped after the expert's step count (thesis §4.2.1)".to_string(),
            (Expert::Ilqr, Some(cap)) => format!("until the MPC goal tolerance, at most {cap} steps"),
        };
        let _ = writeln!(w, "| rollout | {horizon} |");
        let _ = writeln!(w, "| validation | dense: ≥ 1000 points per trajectory, exact collision queries |");
        let _ = writeln!(w, "| code | craneplan {} |\n", self.code);
        let _ = writeln!(w, "## Results\n\n| metric | value |\n|---|---|");
        let _ = writeln!(
            w,
            "| collision rate | **{:.1} %** ({} of {}; 95 % interval {}) |",
            100.0 * s.collision_rate,
            s.collisions,
            s.trajectories,
            interval(s.collision_rate_wilson95)
        );
        let _ = writeln!(
            w,
            "| collision rate, grapple swinging (swing-aware replay) | **{:.1} %** ({} of {}; 95 % interval {}) |",
            100.0 * s.swing_collisions as f64 / s.swing_replayed.max(1) as f64,
            s.swing_collisions,
            s.swing_replayed,
            interval(s.swing_collision_rate_wilson95)
        );
        let _ = writeln!(w, "| median largest swing | {} rad |", fmt_opt(s.median_max_swing_rad, 1.0, 3));
        if self.scenario == ScenarioKind::Wall {
            let _ = writeln!(
                w,
                "| median depth into the wall (of {} hitting it) | {} cm |",
                s.wall_depth.count,
                fmt_opt(s.wall_depth.median, 100.0, 1)
            );
        }
        if self.scenario == ScenarioKind::Trees {
            let _ = writeln!(
                w,
                "| median largest overlap volume (of {} colliding) | {} m³ |",
                s.overlap_volume.count,
                fmt_opt(s.overlap_volume.median, 1.0, 4)
            );
        }
        if self.expert == Expert::Vpsto {
            let _ = writeln!(
                w,
                "| median duration of collision-free net trajectories / expert | {} % |",
                fmt_opt(s.median_relative_duration_free, 100.0, 1)
            );
        } else {
            self.control_rows(w);
        }
        let _ = writeln!(
            w,
            "| net compute time per trajectory (mean) | {} ms |",
            fmt_opt(s.mean_net_compute_s, 1e3, 3)
        );
        if s.mean_net_step_s.is_some() {
            let _ = writeln!(
                w,
                "| net compute time per step (mean) | {} µs |",
                fmt_opt(s.mean_net_step_s, 1e6, 1)
            );
        }
        match &self.expert_rerun {
            Some(r) => {
                let _ = writeln!(
                    w,
                    "| expert compute time per trajectory (re-run of {} problems; mean / median) | {} s / {} s |",
                    r.runs,
                    fmt_opt(r.mean_compute_s, 1.0, 3),
                    fmt_opt(r.median_compute_s, 1.0, 3)
                );
                let _ = writeln!(
                    w,
                    "| expert collisions in the re-run: grapple as planned / swinging | {} / {} of {} |",
                    r.collisions, r.swing_collisions, r.runs
                );
                let cap = r.step_cap.map_or(String::new(), |c| format!(" within {c} steps"));
                let _ = writeln!(
                    w,
                    "| expert success in the re-run{cap} | {} of {} ({:.1} %; 95 % interval {}) |",
                    r.succeeded,
                    r.runs,
                    100.0 * r.succeeded as f64 / r.runs.max(1) as f64,
                    interval(r.success_wilson95)
                );
            }
            None => {
                let _ = writeln!(
                    w,
                    "| expert compute time | not stored in the data set; measure it with `--rerun-expert N` |"
                );
            }
        }
        let _ = writeln!(
            w,
            "\nNet timings are wall times inside `craneplan eval` while problems run in parallel on all cores (see docs/PERFORMANCE.md for the single-core criterion figures). Rate intervals are Wilson score intervals. Every per-trajectory value is in `metrics.csv`; the numbers above in `summary.json`.\n"
        );
        if let Some(h) = &self.hybrid {
            hybrid_section(w, h);
        }
        let _ = writeln!(w, "## Figures\n");
        for f in &self.figures {
            let _ = writeln!(w, "**{}**\n\n![{}]({})\n", f.caption, f.caption, f.file);
        }
        md
    }

    /// The control net's rows: limit violations, goal errors, energy, joint errors.
    fn control_rows(&self, w: &mut String) {
        let s = &self.summary;
        for (name, e) in [
            ("joint", &s.joint_violation),
            ("velocity", &s.velocity_violation),
            ("control", &s.control_violation),
        ] {
            let _ = writeln!(
                w,
                "| {name} limit exceeded: trajectories, median violation | {} of {} (95 % interval {}), {} % |",
                e.count,
                s.trajectories,
                interval(e.wilson95),
                fmt_opt(e.median, 100.0, 1)
            );
        }
        let _ = writeln!(
            w,
            "| median end-effector goal error | {} cm |",
            fmt_opt(s.median_gripper_error_m, 100.0, 1)
        );
        let _ = writeln!(
            w,
            "| median normalised remaining grapple energy | {} |",
            fmt_opt(s.median_energy, 1.0, 4)
        );
        // q4 (telescope) is a length: cm; the others angles: degrees.
        let scale = |j: usize| if j == 3 { 100.0 } else { 180.0 / std::f64::consts::PI };
        let joints = |v: &[Option<f64>]| -> String {
            v.iter().enumerate().map(|(j, &x)| fmt_opt(x, scale(j), 2)).collect::<Vec<_>>().join(" / ")
        };
        let _ =
            writeln!(w, "| median joint goal errors q1…q7 (°, q4 cm) | {} |", joints(&s.median_joint_error));
        let _ = writeln!(
            w,
            "| median joint end speeds q̇1…q̇7 (°/s, q4 cm/s) | {} |",
            joints(&s.median_joint_velocity_error)
        );
        if let (Some(r), Some(ci)) = (s.reached, s.reached_wilson95) {
            let _ = writeln!(
                w,
                "| rollouts reaching the goal tolerance | {r} of {} (95 % interval {}) |",
                s.trajectories,
                interval(ci)
            );
        }
    }
}

/// `v × scale` with `digits` decimals, `–` for none.
/// The hybrid-against-cold-expert table of `report.md`.
fn hybrid_section(w: &mut String, h: &HybridComparison) {
    let (a, b) = (&h.hybrid, &h.cold);
    let _ = writeln!(
        w,
        "## {} against cold {} ({} problems, same run, one after the other)\n",
        a.planner.name(),
        b.planner.name(),
        h.runs
    );
    let _ = writeln!(w, "| metric | {} | {} |\n|---|---|---|", a.planner.name(), b.planner.name());
    let rate = |c: usize, i: [f64; 2]| {
        format!(
            "{c} of {} ({:.1} %; 95 % interval {})",
            h.runs,
            100.0 * c as f64 / h.runs.max(1) as f64,
            interval(i)
        )
    };
    let _ = writeln!(
        w,
        "| collisions, grapple as planned | {} | {} |",
        rate(a.collisions, a.collision_wilson95),
        rate(b.collisions, b.collision_wilson95)
    );
    let _ = writeln!(
        w,
        "| collisions, grapple swinging | {} | {} |",
        rate(a.swing_collisions, a.swing_collision_wilson95),
        rate(b.swing_collisions, b.swing_collision_wilson95)
    );
    let _ = writeln!(
        w,
        "| goal reached | {} | {} |",
        rate(a.reached, a.reached_wilson95),
        rate(b.reached, b.reached_wilson95)
    );
    let _ = writeln!(
        w,
        "| median compute time | {} ms | {} ms |",
        fmt_opt(a.median_compute_s, 1e3, 2),
        fmt_opt(b.median_compute_s, 1e3, 2)
    );
    let _ = writeln!(
        w,
        "| median duration | {} s | {} s |",
        fmt_opt(a.median_duration_s, 1.0, 3),
        fmt_opt(b.median_duration_s, 1.0, 3)
    );
    let _ = writeln!(
        w,
        "\n| ratio hybrid / cold | ratio of the medians | median of the per-problem ratios |\n|---|---|---|"
    );
    let _ = writeln!(
        w,
        "| compute time | **{}** | {} |",
        fmt_opt(h.compute_ratio_of_medians, 1.0, 3),
        fmt_opt(h.median_compute_ratio, 1.0, 3)
    );
    let _ = writeln!(
        w,
        "| duration | **{}** | {} |",
        fmt_opt(h.duration_ratio_of_medians, 1.0, 3),
        fmt_opt(h.median_duration_ratio, 1.0, 3)
    );
    let _ = writeln!(
        w,
        "\nValidated by the hybrid itself: {}. Median refinement iterations (CMA-ES generations or iLQR iterations): {}.\n",
        rate(h.validated, h.validated_wilson95),
        fmt_opt(h.median_refinement_iterations, 1.0, 1)
    );
    let _ = writeln!(w, "| result from | runs | median refinement iterations |\n|---|---|---|");
    for s in &h.stages {
        let _ = writeln!(
            w,
            "| {} | {} | {} |",
            s.stage.name(),
            rate(s.count, s.wilson95),
            fmt_opt(s.median_refinement_iterations, 1.0, 1)
        );
    }
    let _ = writeln!(w);
}

fn fmt_opt(v: Option<f64>, scale: f64, digits: usize) -> String {
    v.map_or("–".into(), |v| format!("{:.*}", digits, v * scale))
}

/// A rate interval in percent: `12.3–45.6 %`.
fn interval([lo, hi]: [f64; 2]) -> String {
    format!("{:.1}–{:.1} %", 100.0 * lo, 100.0 * hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::collisions::CollisionSummary;
    use crate::eval::metrics::{GoalErrors, LimitViolations};
    use crate::model::JointVector;

    /// A problem's metrics: colliding or not, with a goal error or (empty trajectory) none.
    fn problem(index: usize, collided: bool, gripper: Option<f64>) -> TrajectoryMetrics {
        TrajectoryMetrics {
            problem: index,
            obstacles: vec![],
            expert_duration_s: 10.0,
            net_duration_s: 11.0,
            relative_duration: Some(1.1),
            collision: CollisionSummary {
                points: 1000,
                collided,
                first_collision_s: collided.then_some(2.5),
                depth: if collided { 0.03 } else { 0.0 },
                depth_obstacle: collided.then(|| "truck".to_string()),
                wall_depth: 0.0,
                overlap_volume: 0.0,
                overlap_error_bound: 0.0,
                overlap_obstacle: None,
            },
            limits: LimitViolations { joint: 0.0, velocity: 0.25, control: 0.0 },
            goal: gripper.map(|g| GoalErrors {
                gripper: g,
                position: JointVector::repeat(0.01),
                velocity: JointVector::zeros(),
                energy: 0.5,
            }),
            net_steps: 40,
            net_compute_s: 0.004,
            reached: Some(!collided),
            swing_collided: Some(collided),
            max_swing_rad: Some(0.1),
        }
    }

    fn report(expert: Expert, problems: Vec<TrajectoryMetrics>) -> Report {
        Report {
            model: "net.safetensors".into(),
            test: "data/test".into(),
            scenario: ScenarioKind::None,
            expert,
            policy: expert.policy().name().into(),
            architecture: "2x64".into(),
            network: NetworkFacts {
                layers: 2,
                width: 64,
                epochs: 3,
                train_samples: 900,
                val_samples: 100,
                split: "trajectories".into(),
                val_loss: 0.0123,
            },
            test_set: "none / ilqr / 4 problems / seed 1 / shard size 4".into(),
            until_goal: Some(90),
            crane: "shipped".into(),
            code: crate::VERSION.into(),
            summary: Summary::of(&problems),
            expert_rerun: None,
            expert_failed_in_test_set: 0,
            missing_shards: vec![],
            figures: vec![Figure { file: "paths.png".into(), caption: "Gripper paths".into() }],
            rerun: None,
            problems,
            hybrid: None,
        }
    }

    #[test]
    fn summary_json_reads_back_to_the_same_report() {
        let r = report(
            Expert::Ilqr,
            vec![problem(0, true, Some(0.02)), problem(1, false, None), problem(2, false, Some(0.04))],
        );
        assert_eq!(Report::from_json(&r.to_json()).unwrap(), r);
    }

    #[test]
    fn markdown_and_csv_show_the_rates_with_their_intervals() {
        // 1 of 4 colliding: Wilson 95 % [0.0456, 0.6994] (Newcombe's formula by hand:
        // centre (0.25 + z²/8)/(1 + z²/4), half z/(1 + z²/4)·√(0.25·0.75/4 + z²/64)).
        let problems = vec![
            problem(0, true, Some(0.02)),
            problem(1, false, Some(0.03)),
            problem(2, false, None),
            problem(3, false, Some(0.04)),
        ];
        let r = report(Expert::Ilqr, problems);
        let md = r.to_markdown();
        assert!(md.contains("| collision rate | **25.0 %** (1 of 4; 95 % interval 4.6–69.9 %) |"), "{md}");
        assert!(
            md.contains("| collision rate, grapple swinging (swing-aware replay) | **25.0 %** (1 of 4; 95 % interval 4.6–69.9 %) |"),
            "{md}"
        );
        // Every problem exceeds the velocity limit by 25 %: 4 of 4, interval [0.510, 1].
        assert!(md.contains("| velocity limit exceeded: trajectories, median violation | 4 of 4 (95 % interval 51.0–100.0 %), 25.0 % |"), "{md}");
        assert!(
            md.contains("| rollouts reaching the goal tolerance | 3 of 4 (95 % interval 30.1–95.4 %) |"),
            "{md}"
        );
        // Goal errors over the three problems that have them.
        assert!(md.contains("| median end-effector goal error | 3.0 cm |"), "{md}");
        assert!(md.contains("![Gripper paths](paths.png)"), "{md}");
        let csv = r.to_csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 5, "header and one line per problem");
        let header: Vec<&str> = lines[0].split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let row2: Vec<&str> = lines[3].split(',').collect();
        assert_eq!(row2.len(), header.len());
        assert_eq!(row2[col("gripper_error_m")], "", "no goal errors: empty field");
        assert_eq!(row2[col("q7_error")], "");
        let row0: Vec<&str> = lines[1].split(',').collect();
        assert_eq!((row0[col("collided")], row0[col("gripper_error_m")]), ("true", "0.02"));
    }
}
