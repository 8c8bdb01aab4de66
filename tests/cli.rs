//! End-to-end tests of the `craneplan` binary: JSON shapes scripts rely on, and clear
//! errors (non-zero exit, one line on stderr, no panic) for bad input.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn craneplan(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_craneplan")).args(args).output().expect("the binary runs")
}

fn json(args: &[&str]) -> Value {
    let out = craneplan(args);
    assert!(out.status.success(), "{args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("valid JSON on stdout")
}

/// Run with bad input: must fail with exit code 1 or 2, a single `error:` line naming
/// `needle`, and no panic.
fn fails_with(args: &[&str], needle: &str) {
    let out = craneplan(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} should fail");
    assert!(matches!(out.status.code(), Some(1 | 2)), "{args:?}: exit code {:?}", out.status.code());
    assert!(stderr.contains(needle), "{args:?}: stderr does not mention '{needle}': {stderr}");
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    assert!(stderr.starts_with("error"), "{args:?}: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{args:?}: more than one line: {stderr}");
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn vec3(v: &Value) -> [f64; 3] {
    let a = v.as_array().expect("array");
    [a[0].as_f64().unwrap(), a[1].as_f64().unwrap(), a[2].as_f64().unwrap()]
}

#[test]
fn fk_json_has_13_frames_and_the_gripper_at_frame_8() {
    // Plumb hanging pose: q5 = pi/2 - q2 - q3, q6 = pi/2.
    let q =
        format!("0.3,0.5,0.2,1.0,{},{},0.7", std::f64::consts::FRAC_PI_2 - 0.7, std::f64::consts::FRAC_PI_2);
    let v = json(&["fk", "--q", &q, "--json"]);
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 13);
    for (i, f) in frames.iter().enumerate() {
        assert_eq!(f["index"].as_u64(), Some(i as u64));
        let r = f["rotation"].as_array().unwrap();
        assert_eq!(r.len(), 3);
        // Rows of a rotation matrix are orthonormal.
        let rows: Vec<[f64; 3]> = r.iter().map(vec3).collect();
        for a in 0..3 {
            for b in 0..3 {
                let dot: f64 = (0..3).map(|k| rows[a][k] * rows[b][k]).sum();
                assert!((dot - if a == b { 1.0 } else { 0.0 }).abs() < 1e-9);
            }
        }
    }
    assert_eq!(vec3(&frames[0]["position"]), [0.0, 0.0, 1.66]);
    assert_eq!(vec3(&v["gripper"]), vec3(&frames[8]["position"]));
    // Frame 8's z-axis points down at the plumb pose: third column of the rotation.
    let r8: Vec<[f64; 3]> = frames[8]["rotation"].as_array().unwrap().iter().map(vec3).collect();
    assert!((r8[2][2] + 1.0).abs() < 1e-9, "row-major rotation, z-axis = third column: {r8:?}");
    // Slewing by q1 rotates the gripper about the world z-axis.
    let g = vec3(&v["gripper"]);
    let q0 = q.replacen("0.3", "0.0", 1);
    let g0 = vec3(&json(&["fk", "--q", &q0, "--json"])["gripper"]);
    let (s, c) = 0.3f64.sin_cos();
    assert!((g[0] - (c * g0[0] - s * g0[1])).abs() < 1e-9 && (g[1] - (s * g0[0] + c * g0[1])).abs() < 1e-9);
    assert!((g[2] - g0[2]).abs() < 1e-12);
}

#[test]
fn equilibrium_json_is_near_plumb() {
    let v = json(&["equilibrium", "--qa", "0,0.4,0.3,0.5,0", "--json"]);
    let q5 = v["q5"].as_f64().unwrap();
    let q6 = v["q6"].as_f64().unwrap();
    assert!((q5 - (std::f64::consts::FRAC_PI_2 - 0.7)).abs() < 1.1f64.to_radians());
    assert!((q6 - std::f64::consts::FRAC_PI_2).abs() < 1.1f64.to_radians());
}

#[test]
fn bad_vectors_fail_with_one_clear_line() {
    fails_with(&["fk", "--q", "1,2,3"], "expected 7");
    fails_with(&["fk", "--q", "0,0,nan,0,0,0,0"], "q3");
    fails_with(&["fk", "--q", "0,0,0,abc,0,0,0"], "'abc'");
    fails_with(&["equilibrium", "--qa", "0,0,0,0,inf"], "q7");
    fails_with(&["fk"], "--q");
}

#[test]
fn bad_crane_files_are_named() {
    fails_with(
        &["--crane", "/nonexistent/crane.toml", "fk", "--q", "0,0,0,0,0,0,0"],
        "/nonexistent/crane.toml",
    );
    let dir = std::env::temp_dir().join(format!("craneplan-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let assets = repo().join("assets/crane");
    std::fs::copy(assets.join("crane.urdf"), dir.join("crane.urdf")).unwrap();
    let params = std::fs::read_to_string(assets.join("crane.toml")).unwrap();
    let broken = params.replace("sampling_time = 0.1", "sampling_time = -0.1");
    std::fs::write(dir.join("crane.toml"), broken).unwrap();
    fails_with(
        &["--crane", dir.join("crane.toml").to_str().unwrap(), "fk", "--q", "0,0,0,0,0,0,0"],
        "sampling_time",
    );
    let truncated = std::fs::read_to_string(assets.join("crane.urdf")).unwrap();
    std::fs::write(dir.join("crane.urdf"), &truncated[..truncated.len() / 2]).unwrap();
    std::fs::write(dir.join("crane.toml"), &params).unwrap();
    fails_with(&["--crane", dir.join("crane.toml").to_str().unwrap(), "fk", "--q", "0,0,0,0,0,0,0"], "URDF");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn dynamics_json_shape_and_physics() {
    let q = "0.2,0.5,0.3,0.8,0.7707963267948966,1.5707963267948966,0.4";
    let v = json(&["dynamics", "--q", q, "--qd", "0,0,0,0,0.2,-0.1,0", "--u", "0.1,0,0,0,0", "--json"]);
    let d = v["D"].as_array().unwrap();
    assert_eq!(d.len(), 7);
    let entry = |r: usize, c: usize| d[r][c].as_f64().unwrap();
    let symmetric = (0..7).all(|r| (0..7).all(|c| (entry(r, c) - entry(c, r)).abs() < 1e-9));
    assert!(symmetric, "mass matrix not symmetric: {d:?}");
    assert_eq!(v["g"].as_array().unwrap().len(), 7);
    assert_eq!(v["bias"].as_array().unwrap().len(), 7);
    assert_eq!(v["qdd_na"].as_array().unwrap().len(), 2);
    // (4.10a): q1 after one step = q1 + qd1 Ts + u1 Ts²/2 = 0.2 + 0.1 * 0.01 / 2.
    let next_q = v["next"]["q"].as_array().unwrap();
    assert!((next_q[0].as_f64().unwrap() - 0.2005).abs() < 1e-12);
    assert!((v["next"]["qd"][0].as_f64().unwrap() - 0.01).abs() < 1e-12);
    // A swinging grapple has positive energy.
    assert!(v["energy"].as_f64().unwrap() > 0.0);
    // No velocity: the bias is gravity alone.
    let rest = json(&["dynamics", "--q", q, "--json"]);
    assert_eq!(rest["g"], rest["bias"]);
}

#[test]
fn check_reports_start_free_and_grapple_in_the_bed_colliding() {
    let v = json(&["check", "--scenario", "wall", "--json"]);
    assert_eq!(v["collision"], false);
    assert_eq!(v["pairs"].as_array().unwrap().len(), 24, "3 crane bodies × (7 truck boxes + wall)");
    assert!(v["min_distance"].as_f64().unwrap() > 0.0);
    // Telescope fully out above the truck bed, boom low: the grapple goes through the bed.
    let v = json(&["check", "--scenario", "none", "--qa", "0,0,-0.9,2.2,0", "--json"]);
    assert_eq!(v["collision"], true);
    assert!(v["depth"].as_f64().unwrap() > 0.0);
    let worst = v["pairs"]
        .as_array()
        .unwrap()
        .iter()
        .min_by(|a, b| a["distance"].as_f64().unwrap().total_cmp(&b["distance"].as_f64().unwrap()));
    assert!(worst.unwrap()["distance"].as_f64().unwrap() < 0.0);
}

#[test]
fn scenario_files_are_validated_naming_the_field() {
    for name in ["none", "wall", "trees"] {
        let path = repo().join(format!("assets/scenarios/{name}.toml"));
        let v = json(&["scenario", "validate", path.to_str().unwrap(), "--json"]);
        assert_eq!(v["valid"], true);
    }
    let dir = std::env::temp_dir().join(format!("craneplan-scn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let high = write("high.toml", "name = \"w\"\n[obstacles]\nkind = \"wall\"\nheight = 9.0\n");
    fails_with(&["scenario", "validate", &high], "height");
    let typo = write("typo.toml", "name = \"w\"\n[obstacles]\nkind = \"wall\"\nhieght = 1.0\n");
    fails_with(&["scenario", "validate", &typo], "hieght");
    let nan = write("nan.toml", "name = \"w\"\n[obstacles]\nkind = \"wall\"\nheight = nan\n");
    fails_with(&["check", "--scenario", &nan], "height");
    let on_truck = write(
        "t.toml",
        "name = \"t\"\n[obstacles]\nkind = \"trees\"\npositions = [[3.0, 0.0], [2.0, 5.0]]\n",
    );
    fails_with(&["scenario", "validate", &on_truck], "positions");
    fails_with(&["scenario", "validate", "/nonexistent/s.toml"], "/nonexistent/s.toml");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn plan_writes_a_validated_trajectory_file() {
    let dir = std::env::temp_dir().join(format!("craneplan-plan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("traj.json");
    let args =
        ["plan", "--scenario", "none", "--goal", "1.2,0.4,0.3,1.2,0.5", "--planner", "vpsto", "--seed", "3"];
    let run = craneplan(&[&args[..], &["--out", out.to_str().unwrap()]].concat());
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let v: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(v["format"], "craneplan.trajectory/2");
    assert_eq!(v["planner"], "vpsto");
    let n = v["t"].as_array().unwrap().len();
    assert!(n > 10);
    assert_eq!(v["q"].as_array().unwrap().len(), n);
    assert_eq!(v["qd"][0].as_array().unwrap().len(), 7);
    assert!(v.get("u").is_none(), "VP-STO outputs no controls");
    let dt = v["dt"].as_f64().unwrap();
    assert!((v["duration"].as_f64().unwrap() - dt * (n - 1) as f64).abs() < 1e-9);
    let val = &v["validation"];
    assert_eq!(val["collision_free"], true);
    assert!(val["max_velocity_ratio"].as_f64().unwrap() <= 1.0 + 1e-6);
    assert!(val["goal_error"].as_f64().unwrap() < 0.01);
    // Starts at the start pose, ends at rest at the goal.
    let last = v["q"][n - 1].as_array().unwrap();
    assert!((last[0].as_f64().unwrap() - 1.2).abs() < 1e-6);
    let first = v["qd"][0].as_array().unwrap();
    assert!(first.iter().all(|x| x.as_f64().unwrap().abs() < 1e-9));

    // Bad requests fail clearly and leave the earlier file untouched.
    let before = std::fs::read(&out).unwrap();
    let o = out.to_str().unwrap();
    fails_with(&["plan", "--goal-xyz", "30,0,2", "--planner", "vpsto", "--out", o], "reach");
    fails_with(&["plan", "--goal", "0,0,-0.9,2.2,0", "--planner", "ilqr", "--out", o], "collision");
    fails_with(&["plan", "--goal", "0,9,0,0,0", "--planner", "ilqr", "--out", o], "q2");
    fails_with(&["plan", "--planner", "ilqr", "--out", o], "no goal");
    fails_with(
        &[
            "plan",
            "--scenario",
            "trees",
            "--wall-height",
            "1",
            "--goal",
            "1,0.4,0.3,1,0",
            "--planner",
            "vpsto",
        ],
        "--wall-height",
    );
    fails_with(&["plan", "--wall-height", "7", "--goal", "1,0.4,0.3,1,0", "--planner", "vpsto"], "height");
    assert_eq!(std::fs::read(&out).unwrap(), before);
    std::fs::remove_dir_all(&dir).ok();
}

/// A training shard as the data-set generator writes it: F32 `inputs` [n, ni] and
/// `targets` [n, nt], written with the reference `safetensors` crate.
fn write_shard(path: &Path, inputs: &[f32], targets: &[f32], ni: usize, nt: usize) {
    write_shard_with_problems(path, inputs, targets, ni, nt, None);
}

/// An empty `craneplan-NAME-PID` folder in the temporary directory and its `data` subfolder.
fn fresh_data_dir(name: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("craneplan-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let data = dir.join("data");
    std::fs::create_dir_all(&data).unwrap();
    (dir, data)
}

/// A shard with `inputs` and `targets`, and a `row_problem` tensor as `craneplan generate`
/// writes it if `problem` is given.
fn write_shard_with_problems(
    path: &Path,
    inputs: &[f32],
    targets: &[f32],
    ni: usize,
    nt: usize,
    problem: Option<&[i64]>,
) {
    use safetensors::tensor::{Dtype, TensorView};
    let bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let (xb, yb) = (bytes(inputs), bytes(targets));
    let pb: Vec<u8> = problem.unwrap_or_default().iter().flat_map(|p| p.to_le_bytes()).collect();
    let n = inputs.len() / ni;
    let mut tensors = vec![
        ("inputs", TensorView::new(Dtype::F32, vec![n, ni], &xb).unwrap()),
        ("targets", TensorView::new(Dtype::F32, vec![n, nt], &yb).unwrap()),
    ];
    if problem.is_some() {
        tensors.push(("row_problem", TensorView::new(Dtype::I64, vec![n], &pb).unwrap()));
    }
    std::fs::write(path, safetensors::serialize(tensors, None).unwrap()).unwrap();
}

/// Shards that name each row's problem are split by whole trajectories by default
/// (`--split auto`); `--split rows` gives the old row split; the model records which.
#[test]
fn train_splits_by_trajectory_where_rows_name_their_problem() {
    let (dir, data) = fresh_data_dir("train-split");
    // 20 trajectories of 30 steps in two shards: 2 trajectories (60 rows) for validation.
    let (x, y) = synthetic(600, 0);
    let problem: Vec<i64> = (0..600).map(|r| r / 30).collect();
    write_shard_with_problems(
        &data.join("shard-00000.safetensors"),
        &x[..900],
        &y[..600],
        3,
        2,
        Some(&problem[..300]),
    );
    write_shard_with_problems(
        &data.join("shard-00001.safetensors"),
        &x[900..],
        &y[600..],
        3,
        2,
        Some(&problem[300..]),
    );
    let d = data.to_str().unwrap();
    let out = dir.join("net.safetensors");
    let o = out.to_str().unwrap();
    let base =
        ["train", "--data", d, "--policy", "control", "--layers", "1", "--width", "8", "--epochs", "1"];
    let v = json(&[&base[..], &["--out", o, "--json"]].concat());
    assert_eq!(v["split"], "trajectories");
    assert_eq!(v["val_samples"], 60);
    assert_eq!(safetensors_metadata(&out)["split"], "trajectories");
    let v = json(&[&base[..], &["--out", o, "--json", "--split", "rows"]].concat());
    assert_eq!(v["split"], "rows");
    assert_eq!(v["val_samples"], 60);
    fails_with(&[&base[..], &["--out", o, "--split", "layouts"]].concat(), "trees data set");
    // A shard without the problem index among them: no trajectory split, said so.
    write_shard(&data.join("shard-00002.safetensors"), &x[..30], &y[..20], 3, 2);
    fails_with(&[&base[..], &["--out", o, "--split", "trajectories"]].concat(), "row_problem");
    let v = json(&[&base[..], &["--out", o, "--json"]].concat());
    assert_eq!(v["split"], "rows", "auto falls back to rows");
    std::fs::remove_dir_all(&dir).ok();
}

/// `n` samples of y = [sin(x0) + x1·x2, x0 − x2] on a grid-like sequence.
fn synthetic(n: usize, offset: usize) -> (Vec<f32>, Vec<f32>) {
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for i in offset..offset + n {
        let a = ((i * 37) % 101) as f32 / 50.0 - 1.0;
        let b = ((i * 61) % 103) as f32 / 51.0 - 1.0;
        let c = ((i * 17) % 107) as f32 / 53.0 - 1.0;
        x.extend([a, b, c]);
        y.extend([a.sin() + b * c, a - c]);
    }
    (x, y)
}

fn safetensors_metadata(path: &Path) -> std::collections::HashMap<String, String> {
    let bytes = std::fs::read(path).unwrap();
    let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    meta.metadata().clone().unwrap()
}

#[test]
fn train_writes_model_loss_csv_and_plot_and_resumes() {
    let (dir, data) = fresh_data_dir("train");
    let (x, y) = synthetic(300, 0);
    write_shard(&data.join("shard-000.safetensors"), &x, &y, 3, 2);
    let (x, y) = synthetic(200, 300);
    write_shard(&data.join("shard-001.safetensors"), &x, &y, 3, 2);
    // Unfinished writes are skipped.
    std::fs::write(data.join(".shard-002.safetensors"), b"partial").unwrap();
    std::fs::write(data.join("shard-002.safetensors.tmp"), b"partial").unwrap();
    let d = data.to_str().unwrap();
    let out = dir.join("net.safetensors");
    let o = out.to_str().unwrap();
    let base =
        ["train", "--data", d, "--policy", "via-point", "--layers", "2", "--width", "16", "--seed", "4"];
    let v = json(&[&base[..], &["--epochs", "4", "--out", o, "--json"]].concat());
    assert_eq!(v["shards"], 2);
    assert_eq!(v["train_samples"], 450);
    assert_eq!(v["val_samples"], 50);
    assert_eq!(v["epochs"], 4);
    let meta = safetensors_metadata(&out);
    assert_eq!(meta["policy"], "via-point");
    assert_eq!((meta["inputs"].as_str(), meta["outputs"].as_str()), ("3", "2"));
    assert_eq!((meta["layers"].as_str(), meta["width"].as_str()), ("2", "16"));
    assert_eq!(meta["seed"], "4");
    let csv = std::fs::read_to_string(dir.join("net.loss.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows[0], "epoch,train_loss,val_loss");
    assert_eq!(rows.len(), 5);
    let losses: Vec<Vec<f64>> =
        rows[1..].iter().map(|r| r.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert!(losses.iter().enumerate().all(|(i, r)| r[0] == (i + 1) as f64 && r[1] > 0.0 && r[2] > 0.0));
    assert!(losses[3][1] < losses[0][1], "the training loss falls: {csv}");
    let png = std::fs::read(dir.join("net.loss.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(dir.join("net.ckpt.safetensors").exists());
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");

    // Two epochs, then resumed to four: the same losses as the uninterrupted run.
    let out2 = dir.join("net2.safetensors");
    let o2 = out2.to_str().unwrap();
    let r = craneplan(&[&base[..], &["--epochs", "2", "--out", o2]].concat());
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(safetensors_metadata(&out2)["epochs"], "2");
    let r = craneplan(&[&base[..], &["--epochs", "4", "--out", o2, "--resume"]].concat());
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stdout).contains("after epoch 2"));
    assert_eq!(std::fs::read_to_string(dir.join("net2.loss.csv")).unwrap(), csv);
    let (m1, m2) = (safetensors_metadata(&out), safetensors_metadata(&out2));
    for key in ["epochs", "train_loss", "val_loss"] {
        assert_eq!(m1[key], m2[key], "{key}");
    }
    // Resuming with other settings is refused, naming the setting.
    fails_with(
        &[&base[..], &["--epochs", "4", "--out", o2, "--resume", "--lr", "0.01"]].concat(),
        "learning rate",
    );

    // Bad input: one line, non-zero exit, and the existing model untouched.
    let before = std::fs::read(&out).unwrap();
    let with = |data: &str, extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> =
            ["train", "--data", data, "--policy", "control", "--layers", "1", "--width", "8", "--out", o]
                .iter()
                .map(|s| s.to_string())
                .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let fails = |args: Vec<String>, needle: &str| {
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        fails_with(&refs, needle);
    };
    fails(with("/nonexistent/data", &["--epochs", "2"]), "/nonexistent/data");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    fails(with(empty.to_str().unwrap(), &["--epochs", "2"]), "no *.safetensors shards");
    fails(with(d, &["--epochs", "0"]), "--epochs");
    let mixed = dir.join("mixed");
    std::fs::create_dir_all(&mixed).unwrap();
    let (x, y) = synthetic(50, 0);
    write_shard(&mixed.join("a.safetensors"), &x, &y, 3, 2);
    write_shard(&mixed.join("b.safetensors"), &x[..100], &y[..50], 2, 1);
    fails(with(mixed.to_str().unwrap(), &["--epochs", "2"]), "inputs has 2 columns");
    let nan = dir.join("nan");
    std::fs::create_dir_all(&nan).unwrap();
    let (mut x, y) = synthetic(50, 0);
    x[3 * 7 + 1] = f32::NAN;
    write_shard(&nan.join("a.safetensors"), &x, &y, 3, 2);
    fails(with(nan.to_str().unwrap(), &["--epochs", "2"]), "inputs row 7 column 1 is NaN");
    std::fs::write(nan.join("a.safetensors"), b"not a shard").unwrap();
    fails(with(nan.to_str().unwrap(), &["--epochs", "2"]), "not a safetensors file");
    fails(with(d, &["--epochs", "2", "--optimizer", "lbfgs"]), "lbfgs");
    fails(with(d, &["--epochs", "2", "--split", "trajectories"]), "row_problem");
    let missing_out = ["train", "--data", d, "--policy", "control", "--layers", "1", "--width", "8"];
    fails_with(
        &[&missing_out[..], &["--epochs", "1", "--out", "/nonexistent/m.safetensors"]].concat(),
        "does not exist",
    );
    assert_eq!(std::fs::read(&out).unwrap(), before);
    assert_eq!(std::fs::read_to_string(dir.join("net.loss.csv")).unwrap(), csv);
    std::fs::remove_dir_all(&dir).ok();
}

/// The shipped networks plan out of the box and write the experts' JSON format; a broken
/// network file is a clear error that leaves an existing output untouched.
#[test]
fn network_planners_use_the_shipped_models_and_reject_broken_files() {
    let dir = std::env::temp_dir().join(format!("craneplan-netplan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (planner, has_u) in [("vpsto-net", false), ("oc-net", true)] {
        let out = dir.join(format!("{planner}.json"));
        let o = craneplan(&[
            "plan",
            "--scenario",
            "none",
            "--goal-xyz",
            "3,5,1.5",
            "--planner",
            planner,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{planner}: {}", String::from_utf8_lossy(&o.stderr));
        let doc: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        assert_eq!(doc["format"], "craneplan.trajectory/2");
        assert_eq!(doc["planner"], planner);
        assert!(doc["duration"].as_f64().unwrap() > 0.5, "{planner}: {}", doc["duration"]);
        assert_eq!(doc["q"][0].as_array().unwrap().len(), 7);
        assert_eq!(doc["u"].is_array(), has_u, "{planner}: controls only for the control net");
        assert!(doc["validation"]["points"].as_u64().unwrap() >= 1000);
        let key = if has_u { "control_net" } else { "via_point_net" };
        let model = doc["settings"][key]["network"]["model"].as_str().unwrap();
        assert!(model.starts_with("shipped:"), "{planner}: {model}");
        // The typed reader takes what the CLI wrote, and gives the same document back.
        let file = craneplan::planning::TrajectoryFile::load(&out).unwrap();
        assert_eq!(serde_json::to_value(&file).unwrap(), doc);
    }
    // Truncated network: one error line, the earlier output stays.
    let good = std::fs::read(repo().join("assets/models/via-point-none.safetensors")).unwrap();
    let broken = dir.join("broken.safetensors");
    std::fs::write(&broken, &good[..good.len() / 2]).unwrap();
    let out = dir.join("vpsto-net.json");
    let before = std::fs::read(&out).unwrap();
    let net_plan = |model: &str, out: Option<&str>| {
        let mut a = vec!["plan", "--scenario", "none", "--goal-xyz", "3,5,1.5", "--planner", "vpsto-net"];
        a.extend(["--model", model]);
        a.extend(out.map(|o| ["--out", o]).into_iter().flatten());
        a.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let args = net_plan(broken.to_str().unwrap(), Some(out.to_str().unwrap()));
    fails_with(&args.iter().map(String::as_str).collect::<Vec<_>>(), "broken.safetensors");
    assert_eq!(std::fs::read(&out).unwrap(), before);
    // A network of the other policy is refused with the reason.
    let other = repo().join("assets/models/control-none.safetensors");
    let args = net_plan(other.to_str().unwrap(), None);
    fails_with(&args.iter().map(String::as_str).collect::<Vec<_>>(), "policy");
    // No shipped net for a scenario: say what to do.
    fails_with(&["plan", "--scenario", "trees", "--goal-xyz", "3,5,1.5", "--planner", "oc-net"], "--model");
    std::fs::remove_dir_all(&dir).ok();
}

/// `plan --csv` writes the same samples as the JSON: one row per `t`, q then q̇ (then u).
#[test]
fn plan_writes_the_samples_as_csv() {
    let dir = std::env::temp_dir().join(format!("craneplan-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (out, csv) = (dir.join("oc.json"), dir.join("oc.csv"));
    let o = craneplan(&[
        "plan",
        "--scenario",
        "none",
        "--goal-xyz",
        "3,5,1.5",
        "--planner",
        "oc-net",
        "--out",
        out.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 1 + 7 + 7 + 5, "{header:?}");
    assert_eq!((header[1], header[8], header[15], header[19]), ("q1", "qd1", "u1", "u7"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let t = doc["t"].as_array().unwrap();
    assert_eq!(rows.len(), t.len());
    let k = rows.len() / 2;
    let num = |s: &str| s.parse::<f64>().unwrap();
    assert!((num(rows[k][0]) - t[k].as_f64().unwrap()).abs() < 1e-9);
    assert!((num(rows[k][3]) - doc["q"][k][2].as_f64().unwrap()).abs() < 1e-9, "q3 at row {k}");
    assert!((num(rows[k][10]) - doc["qd"][k][2].as_f64().unwrap()).abs() < 1e-9, "qd3 at row {k}");
    assert!((num(rows[k][15]) - doc["u"][k][0].as_f64().unwrap()).abs() < 1e-9, "u1 at row {k}");
    assert_eq!(rows.last().unwrap()[15], "", "no control after the last sample");
    assert!(doc["final_energy"].as_f64().unwrap() >= 0.0);
    std::fs::remove_dir_all(&dir).ok();
}
