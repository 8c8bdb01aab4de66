//! Rerun recordings written by the binary, read back with the official Python rerun-sdk
//! (installed by .ci/run from tests/requirements.txt): entity paths, time points and
//! values are checked against the trajectory JSON that `plan` writes for the same problem.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn craneplan(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_craneplan")).args(args).output().expect("the binary runs")
}

fn ok_json(args: &[&str]) -> Value {
    let out = craneplan(args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{args:?}: {e}"))
}

fn python() -> PathBuf {
    std::env::var_os("CRANEPLAN_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("craneplan-record-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The recording as the Python SDK sees it (tests/rerun/read_rrd.py).
fn read_rrd(path: &Path) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/rerun/read_rrd.py");
    let out = Command::new(python()).arg(&script).arg(path).output().unwrap_or_else(|e| {
        panic!(
            "{}: {e} — run .ci/run once (it creates .venv from tests/requirements.txt)",
            python().display()
        )
    });
    assert!(out.status.success(), "read_rrd.py: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// `rerun rrd verify` (the CLI shipped with the SDK) accepts the file.
fn verify_rrd(path: &Path) {
    let rerun = python().with_file_name("rerun");
    let out =
        Command::new(&rerun).args(["rrd", "verify"]).arg(path).output().expect("rerun CLI from the venv");
    assert!(
        out.status.success(),
        "rerun rrd verify: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn component<'a>(e: &'a Value, suffix: &str) -> &'a Vec<Value> {
    let comps = e["components"].as_object().unwrap();
    let (_, v) = comps
        .iter()
        .find(|(k, _)| k.ends_with(suffix))
        .unwrap_or_else(|| panic!("no component *{suffix} in {:?}", comps.keys().collect::<Vec<_>>()));
    v.as_array().unwrap()
}

/// The scalar of each row (each row holds one scalar).
fn scalars(e: &Value) -> Vec<f64> {
    component(e, "Scalars:scalars").iter().map(|row| row[0].as_f64().unwrap()).collect()
}

const PROBLEM: [&str; 4] = ["--scenario", "none", "--goal-xyz", "3,5,1.5"];

#[test]
fn record_holds_scene_cranes_plots_and_text_readable_by_the_rerun_sdk() {
    let dir = scratch("two");
    let rrd = dir.join("run.rrd");
    let rrd_s = rrd.to_str().unwrap();
    let mut args = vec!["--json", "record"];
    args.extend(PROBLEM);
    args.extend(["--planners", "vpsto-net,oc-net", "--out", rrd_s]);
    let report = ok_json(&args);
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2, "{report}");
    verify_rrd(&rrd);
    let file = read_rrd(&rrd);
    let entities = file["entities"].as_object().unwrap();

    // The static scene: seven truck boxes and a ground slab, no wall in `none`.
    for name in
        ["cab", "bed", "left_stake_wall", "right_stake_wall", "headboard", "outrigger_beam", "crane_pedestal"]
    {
        let e = &entities[&format!("/world/scene/truck/{name}")];
        assert!(e["static_rows"].as_u64().unwrap() >= 1, "{name}");
    }
    assert!(entities.contains_key("/world/scene/ground/ground"));
    assert!(!entities.keys().any(|k| k.starts_with("/world/scene/wall")));
    assert!(entities.contains_key("/info/scenario"));

    for (run, planner) in runs.iter().zip(["vpsto-net", "oc-net"]) {
        assert_eq!(run["name"], planner);
        let samples = run["samples"].as_u64().unwrap() as usize;
        // Independent truth: the trajectory JSON `plan` writes for the same problem (the
        // networks are deterministic).
        let json_path = dir.join(format!("{planner}.json"));
        let mut plan = vec!["plan"];
        plan.extend(PROBLEM);
        plan.extend(["--planner", planner, "--out", json_path.to_str().unwrap()]);
        let out = craneplan(&plan);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let traj: Value = serde_json::from_slice(&std::fs::read(&json_path).unwrap()).unwrap();
        let q = traj["q"].as_array().unwrap();
        assert_eq!(q.len(), samples);
        let dt = traj["dt"].as_f64().unwrap();

        // The crane as a chain of transforms, one entity per moving body.
        let chain = "column/main_boom/jib/telescope_outer/telescope_inner/pendulum/rotator/grapple";
        let mut path = format!("/world/{planner}/crane");
        for body in chain.split('/') {
            path = format!("{path}/{body}");
            let e = &entities[&path];
            assert_eq!(e["time"].as_array().unwrap().len(), samples, "{path}");
            assert_eq!(component(e, "Transform3D:translation").len(), samples, "{path}");
        }
        for shape in ["main_boom/shape_main_boom", "main_boom/jib/shape_jib"] {
            let p = format!("/world/{planner}/crane/column/{shape}");
            assert!(entities.contains_key(&p), "{p}");
        }
        // The telescope cylinder grows with q4: one length per sample.
        let jib = &entities[&format!("/world/{planner}/crane/column/main_boom/jib/shape_jib")];
        assert_eq!(component(jib, "Cylinders3D:lengths").len(), samples);
        assert!(entities.contains_key(&format!("/world/{planner}/gripper_path")));
        assert!(entities.contains_key(&format!("/world/{planner}/goal")));

        // Joint positions and velocities as scalars on the `time` timeline (ns in the file).
        for j in 0..7 {
            let e = &entities[&format!("/plots/{planner}/q/q{}", j + 1)];
            let times = e["time"].as_array().unwrap();
            assert_eq!(times.len(), samples);
            let last_ns = times.last().unwrap().as_i64().unwrap();
            assert!((last_ns as f64 - (samples - 1) as f64 * dt * 1e9).abs() < 2.0, "{last_ns}");
            let values = scalars(e);
            for k in [0, samples / 2, samples - 1] {
                let want = q[k][j].as_f64().unwrap();
                assert!(
                    (values[k] - want).abs() < 1e-12,
                    "{planner} q{} at {k}: {} vs {want}",
                    j + 1,
                    values[k]
                );
            }
        }
        let qd7 = scalars(&entities[&format!("/plots/{planner}/qd/qd7")]);
        let want = traj["qd"][samples / 2][6].as_f64().unwrap();
        assert!((qd7[samples / 2] - want).abs() < 1e-12);

        // Clearance starts at the start pose's: the start is collision-free.
        let clearance = scalars(&entities[&format!("/plots/{planner}/clearance")]);
        assert_eq!(clearance.len(), samples);
        assert!(clearance[0] > 0.0, "{}", clearance[0]);
        let min = clearance.iter().copied().fold(f64::INFINITY, f64::min);
        let validated = traj["validation"]["min_clearance"].as_f64().unwrap();
        // The dense validation samples other instants of the same motion: close, not equal.
        assert!((validated - min).abs() < 0.05, "validation {validated} vs samples {min}");
        let energy = scalars(&entities[&format!("/plots/{planner}/grapple_energy")]);
        assert!(energy[0].abs() < 1e-6, "the grapple starts at rest: {}", energy[0]);

        // Validation and settings as text.
        let text = &component(&entities[&format!("/info/{planner}/validation")], "TextDocument:text")[0];
        assert!(text.to_string().contains("collision-free"), "{text}");
        assert!(entities.contains_key(&format!("/info/{planner}/settings")));
    }
    // Controls only for the control network (VP-STO-style planners output none).
    assert!(entities.contains_key("/plots/oc-net/u/u1"));
    assert!(!entities.contains_key("/plots/vpsto-net/u/u1"));

    // The blueprint: the 3D view of `world` beside the joint plots of each run.
    let blueprints = file["blueprints"].as_array().unwrap();
    assert_eq!(blueprints.len(), 1);
    let views: Vec<(String, String)> = blueprints[0]
        .as_object()
        .unwrap()
        .values()
        .filter(|e| e["components"].get("ViewBlueprint:class_identifier").is_some())
        .map(|e| {
            let first = |c: &str| e["components"][c][0][0].as_str().unwrap_or("").to_string();
            let origin = first("ViewBlueprint:space_origin");
            (first("ViewBlueprint:class_identifier"), origin.trim_start_matches('/').to_string())
        })
        .collect();
    assert!(views.contains(&("3D".into(), "world".into())), "{views:?}");
    for planner in ["vpsto-net", "oc-net"] {
        assert!(views.contains(&("TimeSeries".into(), format!("plots/{planner}/q"))), "{views:?}");
    }
    assert!(views.contains(&("TimeSeries".into(), "plots/oc-net/u".into())), "{views:?}");
    assert!(!views.contains(&("TimeSeries".into(), "plots/vpsto-net/u".into())), "{views:?}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `eval --rerun`: one recording per example test problem, each with its own scene and the
/// expert's and the net's runs; time points as the report's durations say.
#[test]
fn eval_writes_one_recording_per_example_problem() {
    let dir = scratch("eval");
    let (set, report, rrd) = (dir.join("set"), dir.join("report"), dir.join("eval.rrd"));
    let out = craneplan(&[
        "generate",
        "--scenario",
        "none",
        "--expert",
        "vpsto",
        "--count",
        "2",
        "--seed",
        "5",
        "--out",
        set.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary = ok_json(&[
        "--json",
        "eval",
        "--test",
        set.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--examples",
        "2",
        "--rerun",
        rrd.to_str().unwrap(),
    ]);
    assert_eq!(summary["rerun"]["recordings"], 2, "{summary}");
    assert_eq!(summary["rerun"]["runs"], 4, "{summary}");
    verify_rrd(&rrd);
    let file = read_rrd(&rrd);
    let recordings = file["recordings"].as_array().unwrap();
    assert_eq!(recordings.len(), 2);
    // Durations per problem from the report's CSV (problem, expert_duration_s, net_duration_s).
    let csv = std::fs::read_to_string(report.join("metrics.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let mut names = Vec::new();
    for rec in recordings {
        let name = rec["name"].as_str().unwrap();
        names.push(name.to_string());
        let index: usize = name.strip_prefix("test problem ").unwrap().parse().unwrap();
        let row = rows.iter().find(|r| r[col("problem")].parse::<usize>().unwrap() == index).unwrap();
        let e = rec["entities"].as_object().unwrap();
        assert!(e.contains_key("/world/scene/truck/cab"));
        for (planner, duration) in [("vpsto", "expert_duration_s"), ("vpsto-net", "net_duration_s")] {
            assert!(e.contains_key(&format!("/world/{planner}/crane/column/main_boom/jib")), "{planner}");
            let d: f64 = row[col(duration)].parse().unwrap();
            let times = e[&format!("/plots/{planner}/q/q1")]["time"].as_array().unwrap();
            // 50 Hz samples over the duration (the expert's rebuilt at dt 0.02 s).
            assert!(
                (times.len() as f64 - (d / 0.02 + 1.0)).abs() <= 1.0,
                "{name} {planner}: {} points for {d} s",
                times.len()
            );
            let text = component(&e[&format!("/info/{planner}/settings")], "TextDocument:text")[0][0]
                .as_str()
                .unwrap();
            assert!(text.contains(&format!("\"test_problem\": {index}")), "{text}");
        }
    }
    names.dedup();
    assert_eq!(names.len(), 2, "distinct problems: {names:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn plan_writes_a_recording_and_batches_name_their_runs() {
    let dir = scratch("plan");
    let rrd = dir.join("plan.rrd");
    let mut args = vec!["plan"];
    args.extend(PROBLEM);
    args.extend(["--planner", "vpsto-net", "--rerun", rrd.to_str().unwrap()]);
    let out = craneplan(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let file = read_rrd(&rrd);
    let entities = file["entities"].as_object().unwrap();
    assert!(entities.contains_key("/plots/vpsto-net/q/q1"));
    assert!(!entities.keys().any(|k| k.starts_with("/plots/oc-net")));

    // A batch of sampled goals: one run per goal and planner; the shipped `trees` nets
    // have no control net, which is skipped with a note rather than failing.
    let batch = dir.join("batch.rrd");
    let report = ok_json(&[
        "--json",
        "record",
        "--scenario",
        "trees",
        "--goals",
        "3",
        "--seed",
        "7",
        "--planners",
        "vpsto-net,oc-net",
        "--out",
        batch.to_str().unwrap(),
    ]);
    let names: Vec<&str> =
        report["runs"].as_array().unwrap().iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["vpsto-net-g00", "vpsto-net-g01", "vpsto-net-g02"], "{report}");
    assert_eq!(report["skipped"][0]["planner"], "oc-net", "{report}");
    let file = read_rrd(&batch);
    let entities = file["entities"].as_object().unwrap();
    assert!(entities.contains_key("/world/scene/tree/tree1"));
    assert!(entities.contains_key("/world/scene/tree/tree2"));
    for n in &names {
        assert!(entities.contains_key(&format!("/plots/{n}/q/q1")), "{n}");
    }
    // Distinct sampled goals.
    let goals: Vec<&Value> = report["runs"].as_array().unwrap().iter().map(|r| &r["goal_qa"]).collect();
    assert!(goals[0] != goals[1] && goals[1] != goals[2]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_record_input_is_one_line_errors() {
    let dir = scratch("bad");
    let missing = dir.join("no/such/folder/x.rrd");
    let cases: Vec<Vec<String>> = vec![
        ["record", "--scenario", "none", "--goals", "0", "--out", "x.rrd"].map(String::from).to_vec(),
        ["record", "--scenario", "none", "--goal-xyz", "3,5,1.5", "--planners", "vpsto-net", "--out"]
            .map(String::from)
            .into_iter()
            .chain([missing.display().to_string()])
            .collect(),
        ["record", "--scenario", "none", "--out", "x.rrd"].map(String::from).to_vec(),
        ["record", "--scenario", "trees", "--goal-xyz", "3,5,1.5", "--planners", "oc-net", "--out", "x.rrd"]
            .map(String::from)
            .to_vec(),
    ];
    for args in &cases {
        let out = Command::new(env!("CARGO_BIN_EXE_craneplan")).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
    assert!(!missing.exists());
    assert!(!Path::new("x.rrd").exists());
    std::fs::remove_dir_all(&dir).ok();
}
