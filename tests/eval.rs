//! `craneplan eval` end to end: the shipped networks on small test sets generated here
//! (`craneplan generate` into a temporary folder), with the report's numbers checked
//! against independent recomputations — `craneplan plan` with the same net for the
//! via-point net, a rollout and forward kinematics through the library for the control
//! net, the test set's shards read with the `safetensors` crate directly — and the
//! errors a user can run into.

use craneplan::Model;
use craneplan::dynamics::state_at_rest;
use craneplan::kinematics::{forward_kinematics, gripper_position, hanging_configuration};
use craneplan::learning::network::Network;
use craneplan::learning::policy::{ControlPolicy, Horizon};
use craneplan::model::{ActuatedVector, Data};
use serde_json::Value;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn craneplan(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_craneplan")).args(args).output().expect("the binary runs")
}

fn ok(args: &[&str]) -> String {
    let o = craneplan(args);
    assert!(o.status.success(), "{args:?} failed: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn fails_with(args: &[&str], needle: &str) {
    let o = craneplan(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} should fail");
    assert_eq!(err.trim_end().lines().count(), 1, "one line on stderr: {err}");
    assert!(err.contains(needle), "stderr {err:?} should mention {needle:?}");
    assert!(!err.contains("panicked") && !err.contains("internal error"), "{err}");
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("craneplan-eval-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

/// Small test sets, generated once per test run: 4 VP-STO and 3 iLQR-MPC problems
/// without obstacles (the scenario of the shipped nets of both policies).
fn test_set(expert: &'static str) -> &'static Path {
    static VPSTO: OnceLock<PathBuf> = OnceLock::new();
    static ILQR: OnceLock<PathBuf> = OnceLock::new();
    let (cell, count) = if expert == "vpsto" { (&VPSTO, "4") } else { (&ILQR, "3") };
    cell.get_or_init(|| {
        let dir = temp(&format!("set-{expert}"));
        let d = dir.display().to_string();
        ok(&[
            "generate",
            "--scenario",
            "none",
            "--expert",
            expert,
            "--count",
            count,
            "--seed",
            "21",
            "--out",
            &d,
        ]);
        dir
    })
}

/// `(header → column, rows)` of a CSV without quoting.
fn read_csv(path: &Path) -> (HashMap<String, usize>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').enumerate().map(|(i, h)| (h.to_string(), i)).collect();
    (header, lines.map(|l| l.split(',').map(String::from).collect()).collect())
}

/// Per problem of a shard, read with the safetensors crate (not craneplan's reader):
/// `(problem index, goal q1 q2 q3 q4 q7, expert duration s, expert samples)`.
fn shard_problems(dir: &Path) -> Vec<(i64, [f64; 5], f64, i64)> {
    let bytes = std::fs::read(dir.join("shard-00000.safetensors")).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let f64s = |n: &str| -> Vec<f64> {
        st.tensor(n)
            .unwrap()
            .data()
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    };
    let i64s = |n: &str| -> Vec<i64> {
        st.tensor(n)
            .unwrap()
            .data()
            .chunks_exact(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    };
    let (problem, goal, duration, steps) = (i64s("problem"), f64s("goal"), f64s("duration"), i64s("steps"));
    (0..problem.len())
        .map(|j| (problem[j], std::array::from_fn(|i| goal[5 * j + i]), duration[j], steps[j]))
        .collect()
}

fn png_size(path: &Path) -> (u32, u32) {
    let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (img.width(), img.height())
}

#[test]
fn shipped_via_point_net_report_agrees_with_plan_and_the_shards() {
    let set = test_set("vpsto");
    let report = temp("report-vp");
    let (s, r) = (set.display().to_string(), report.display().to_string());
    let summary: Value =
        serde_json::from_str(&ok(&["eval", "--test", &s, "--report", &r, "--json"])).unwrap();
    for f in ["report.md", "metrics.csv", "summary.json"] {
        assert!(report.join(f).is_file(), "{f} written");
    }
    for f in ["duration.png", "collision_depth.png", "joints.png", "paths.png"] {
        let (w, h) = png_size(&report.join(f));
        assert!(w >= 800 && h >= 100, "{f}: {w}×{h}");
    }
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(
        md.contains("collision rate") && md.contains("![") && md.contains("not stored in the data set"),
        "{md}"
    );

    let (col, rows) = read_csv(&report.join("metrics.csv"));
    let problems = shard_problems(set);
    assert_eq!(rows.len(), problems.len(), "one CSV row per test problem");
    let mut collided = 0;
    for (row, (k, goal, expert_duration, _)) in rows.iter().zip(&problems) {
        assert_eq!(row[col["problem"]], k.to_string());
        // The same net on the same goal through `craneplan plan`, validated by the planners'
        // own dense check.
        let goal = goal.map(|v| format!("{v:.17}")).join(",");
        let out = temp(&format!("plan-{k}"));
        std::fs::create_dir_all(&out).unwrap();
        let file = out.join("net.json");
        ok(&[
            "plan",
            "--planner",
            "vpsto-net",
            "--scenario",
            "none",
            "--goal",
            &goal,
            "--out",
            &file.display().to_string(),
        ]);
        let plan: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
        let free = plan["validation"]["collision_free"].as_bool().unwrap();
        assert_eq!(row[col["collided"]], (!free).to_string(), "problem {k}");
        collided += usize::from(!free);
        let ratio: f64 = row[col["relative_duration"]].parse().unwrap();
        let expected = plan["duration"].as_f64().unwrap() / expert_duration;
        assert!((ratio - expected).abs() < 1e-9 * expected, "problem {k}: {ratio} vs {expected}");
        let expert: f64 = row[col["expert_duration_s"]].parse().unwrap();
        assert_eq!(expert, *expert_duration);
        // A via-point net's spline ends at the goal (the grapple from the tabulated hanging
        // offset, ≤ 2e-3 rad from the exact equilibrium the goal is measured with).
        let gripper: f64 = row[col["gripper_error_m"]].parse().unwrap();
        assert!(gripper < 2e-3, "problem {k}: {gripper}");
        std::fs::remove_dir_all(&out).ok();
    }
    let s = &summary["summary"];
    assert_eq!(s["trajectories"].as_u64().unwrap() as usize, rows.len());
    assert_eq!(s["collisions"].as_u64().unwrap() as usize, collided);
    let rate = s["collision_rate"].as_f64().unwrap();
    assert!((rate - collided as f64 / rows.len() as f64).abs() < 1e-12);
    assert!(md.contains(&format!("**{:.1} %**", 100.0 * rate)), "the rate in report.md");
    std::fs::remove_dir_all(&report).ok();
}

#[test]
fn shipped_control_net_goal_errors_match_an_independent_rollout() {
    let set = test_set("ilqr");
    let report = temp("report-oc");
    let (s, r) = (set.display().to_string(), report.display().to_string());
    ok(&["eval", "--test", &s, "--report", &r]);
    for f in [
        "limits.png",
        "goal_error.png",
        "energy.png",
        "joint_errors.png",
        "joint_velocity_errors.png",
        "joints.png",
        "paths.png",
    ] {
        let (w, h) = png_size(&report.join(f));
        assert!(w >= 800 && h >= 100, "{f}: {w}×{h}");
    }
    let (col, rows) = read_csv(&report.join("metrics.csv"));
    let problems = shard_problems(set);
    assert_eq!(rows.len(), problems.len());

    // The shipped control net rolled out for the expert's step count through the library,
    // the end measured with forward kinematics (no craneplan::eval code involved).
    let model = Model::default_crane();
    let net = Network::load(&repo().join("assets/models/control-none.safetensors")).unwrap();
    let mut policy = ControlPolicy::new(net, 0).unwrap();
    let mut data = Data::new(&model);
    for (row, (k, goal, _, samples)) in rows.iter().zip(&problems) {
        let goal_qa = ActuatedVector::from(*goal);
        let x0 = state_at_rest(&craneplan::kinematics::start_configuration(&model));
        let steps = *samples as usize - 1;
        let r = policy.rollout(&model, &x0, &goal_qa, &[], Horizon::Steps(steps)).unwrap();
        assert_eq!(row[col["net_steps"]], steps.to_string(), "problem {k}");
        forward_kinematics(&model, &mut data, r.trajectory.q.last().unwrap());
        let end = gripper_position(&model, &data);
        forward_kinematics(&model, &mut data, &hanging_configuration(&model, &goal_qa));
        let expected = (end - gripper_position(&model, &data)).norm();
        let got: f64 = row[col["gripper_error_m"]].parse().unwrap();
        assert!((got - expected).abs() < 1e-9, "problem {k}: gripper error {got} vs {expected}");
        // Velocity violation: the largest |q̇| over the samples relative to its limit.
        let v = r
            .trajectory
            .qd
            .iter()
            .flat_map(|qd| (0..7).map(move |j| (qd[j].abs() / model.limits.velocity[j] - 1.0).max(0.0)))
            .fold(0.0, f64::max);
        let got: f64 = row[col["velocity_violation"]].parse().unwrap();
        assert!((got - v).abs() < 1e-9, "problem {k}: velocity violation {got} vs {v}");
    }
    std::fs::remove_dir_all(&report).ok();
}

#[test]
fn bad_inputs_fail_with_one_line() {
    let set = test_set("vpsto");
    let s = set.display().to_string();
    let report = temp("report-bad");
    let r = report.display().to_string();
    let control = repo().join("assets/models/control-none.safetensors").display().to_string();
    fails_with(&["eval", "--test", &s, "--report", &r, "--model", &control], "needs a via-point net");
    let wall = repo().join("assets/models/via-point-wall.safetensors").display().to_string();
    fails_with(&["eval", "--test", &s, "--report", &r, "--model", &wall], "another scenario");
    fails_with(&["eval", "--test", "/nonexistent/test-set", "--report", &r], "does not exist");
    fails_with(
        &["eval", "--test", &s, "--report", &r, "--model", "/nonexistent/net.safetensors"],
        "no such file",
    );
    fails_with(&["eval", "--test", &s, "--report", &r, "--limit", "0"], "--limit");
    // A truncated shard is named.
    let broken = temp("truncated");
    std::fs::create_dir_all(&broken).unwrap();
    for f in ["spec.json", "manifest.json", "shard-00000.safetensors"] {
        std::fs::copy(set.join(f), broken.join(f)).unwrap();
    }
    let shard = broken.join("shard-00000.safetensors");
    let len = std::fs::metadata(&shard).unwrap().len();
    std::fs::OpenOptions::new().write(true).open(&shard).unwrap().set_len(len / 2).unwrap();
    fails_with(&["eval", "--test", &broken.display().to_string(), "--report", &r], "shard-00000.safetensors");
    std::fs::remove_dir_all(&broken).ok();
    std::fs::remove_dir_all(&report).ok();
}

/// `metrics.csv` without the wall-time column, which differs between any two runs.
fn metrics_without_timing(path: &Path) -> Vec<Vec<String>> {
    let (col, rows) = read_csv(path);
    let t = col["net_compute_s"];
    rows.into_iter()
        .map(|mut r| {
            r.remove(t);
            r
        })
        .collect()
}

#[test]
fn sweep_cells_are_what_eval_gives_and_resume() {
    let set = test_set("ilqr");
    let out = temp("sweep");
    let (s, o) = (set.display().to_string(), out.display().to_string());
    // Three problems: the validation split must take rows (10 % of 3 trajectories is none).
    let sweep = [
        "sweep", "--data", &s, "--test", &s, "--out", &o, "--layers", "1", "--widths", "8", "--epochs", "1",
        "--limit", "2", "--split", "rows",
    ];
    let doc: Value = serde_json::from_str(&ok(&[&sweep[..], &["--json"]].concat())).unwrap();
    let cell = out.join("cells/1x8-adam-all");
    let model = out.join("cells/1x8-adam-all.safetensors");
    for f in ["summary.json", "metrics.csv", "report.md", "joints.png"] {
        assert!(cell.join(f).is_file(), "{f} written for the cell");
    }

    // The cell's report is what `craneplan eval` gives for its net.
    let report = temp("sweep-eval");
    let (m, r) = (model.display().to_string(), report.display().to_string());
    let direct: Value = serde_json::from_str(&ok(&[
        "eval",
        "--model",
        &m,
        "--test",
        &s,
        "--report",
        &r,
        "--limit",
        "2",
        "--examples",
        "3",
        "--json",
    ]))
    .unwrap();
    assert_eq!(
        metrics_without_timing(&cell.join("metrics.csv")),
        metrics_without_timing(&report.join("metrics.csv"))
    );
    let cell_summary: Value =
        serde_json::from_slice(&std::fs::read(cell.join("summary.json")).unwrap()).unwrap();
    for key in
        ["trajectories", "collisions", "collision_rate", "collision_rate_wilson95", "median_gripper_error_m"]
    {
        assert_eq!(cell_summary["summary"][key], direct["summary"][key], "{key}");
        assert_eq!(doc["cells"][0]["summary"][key], direct["summary"][key], "sweep.json {key}");
    }
    let rate = direct["summary"]["collision_rate"].as_f64().unwrap();
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(md.contains(&format!("| 8 neurons | {:.1} % |", 100.0 * rate)), "{md}");

    // A second run finds the cell done: nothing is retrained or re-evaluated, and the
    // tables are the same.
    let t_model = std::fs::metadata(&model).unwrap().modified().unwrap();
    let t_summary = std::fs::metadata(cell.join("summary.json")).unwrap().modified().unwrap();
    ok(&sweep);
    assert_eq!(std::fs::metadata(&model).unwrap().modified().unwrap(), t_model, "retrained");
    assert_eq!(
        std::fs::metadata(cell.join("summary.json")).unwrap().modified().unwrap(),
        t_summary,
        "re-evaluated"
    );
    assert_eq!(std::fs::read_to_string(out.join("sweep.md")).unwrap(), md);

    // A summary that is not a report is named, not silently re-used.
    std::fs::write(cell.join("summary.json"), "{\"summary\": {}}").unwrap();
    let o = craneplan(&sweep);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("summary.json") && !err.contains("panicked"), "{err}");
    std::fs::remove_dir_all(&out).ok();
    std::fs::remove_dir_all(&report).ok();
}

/// `eval --planner <hybrid>`: the hybrid and its cold expert on every problem; the report's
/// comparison agrees with its own rows (the hybrid's trajectories in `metrics.csv`), its
/// stage counts add up, it never validates more plans than the dense check finds free,
/// and a hybrid of the other expert is refused.
#[test]
fn hybrid_eval_compares_with_the_cold_expert() {
    for (expert, planner, n) in [("vpsto", "vpsto-hybrid", 4), ("ilqr", "oc-hybrid", 3)] {
        let set = test_set(expert);
        let report = temp(&format!("report-{planner}"));
        let (s, r) = (set.display().to_string(), report.display().to_string());
        let summary: Value = serde_json::from_str(&ok(&[
            "eval",
            "--test",
            &s,
            "--report",
            &r,
            "--planner",
            planner,
            "--json",
        ]))
        .unwrap();
        let h = &summary["hybrid"];
        assert_eq!(h["runs"], n, "{planner}: {h}");
        assert_eq!(h["hybrid"]["planner"], planner);
        assert_eq!(h["cold"]["planner"], expert);
        let stages: i64 = h["stages"].as_array().unwrap().iter().map(|s| s["count"].as_i64().unwrap()).sum();
        assert_eq!(stages, n as i64, "every run has one source");
        let (header, rows) = read_csv(&report.join("metrics.csv"));
        let collided = rows.iter().filter(|r| r[header["collided"]] == "true").count() as i64;
        assert_eq!(h["hybrid"]["collisions"].as_i64().unwrap(), collided, "the rows are the hybrid's");
        assert!(h["validated"].as_i64().unwrap() <= n as i64 - collided);
        for k in ["compute_ratio_of_medians", "duration_ratio_of_medians"] {
            let ratio = h[k].as_f64().unwrap();
            assert!(ratio > 0.0 && ratio.is_finite(), "{k} = {ratio}");
        }
        let hc = h["hybrid"]["median_compute_s"].as_f64().unwrap();
        let cc = h["cold"]["median_compute_s"].as_f64().unwrap();
        assert!((h["compute_ratio_of_medians"].as_f64().unwrap() - hc / cc).abs() < 1e-9);
        let [lo, hi] = [0, 1].map(|i| h["hybrid"]["collision_wilson95"][i].as_f64().unwrap());
        assert!(lo <= collided as f64 / n as f64 && collided as f64 / n as f64 <= hi);
        let md = std::fs::read_to_string(report.join("report.md")).unwrap();
        assert!(md.contains(&format!("## {planner} against cold {expert}")), "{md}");
    }
    let (s, r) = (test_set("vpsto").display().to_string(), temp("report-wrong-hybrid").display().to_string());
    fails_with(&["eval", "--test", &s, "--report", &r, "--planner", "oc-hybrid"], "was made by vpsto");
    fails_with(&["eval", "--test", &s, "--report", &r, "--planner", "vpsto"], "not a hybrid");
}
