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
    assert_eq!(v["format"], "craneplan.trajectory/1");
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
