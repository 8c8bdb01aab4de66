//! `craneplan generate` end to end: a data set survives SIGKILL at random moments (after
//! the restarts it is byte-identical to an uninterrupted run: nothing lost, nothing
//! duplicated, every shard loads), its shards read back with the standard Python
//! `safetensors` + numpy, and bad requests fail cleanly.

use craneplan::learning::dataset::{DatasetDir, ShardData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_craneplan"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("craneplan-gen-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

/// iLQR data for the no-obstacle scenario: the fastest expert, 6 shards of 2 problems.
fn args(out: &Path) -> Vec<String> {
    [
        "generate",
        "--scenario",
        "none",
        "--expert",
        "ilqr",
        "--count",
        "12",
        "--shard-size",
        "2",
        "--seed",
        "5",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain(["--out".to_string(), out.display().to_string()])
    .collect()
}

fn run_to_end(out: &Path) {
    let o = bin().args(args(out)).output().expect("binary runs");
    assert!(o.status.success(), "generate failed: {}", String::from_utf8_lossy(&o.stderr));
}

fn shard_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "safetensors"))
        .filter(|p| !p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect();
    v.sort();
    v
}

#[test]
fn survives_sigkill_and_resumes_to_identical_data() {
    let clean = temp_dir("clean");
    let t0 = Instant::now();
    run_to_end(&clean);
    // Kill moments scale with the uninterrupted run's length (which depends on the build
    // profile and the machine's load): between 5 % and 80 % of it, from process start.
    let whole = t0.elapsed().as_secs_f64();

    let killed = temp_dir("killed");
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut kills = 0;
    let t0 = Instant::now();
    // Kill at random moments until a run gets through (or 6 kills), then finish.
    while kills < 6 {
        let mut child = bin().args(args(&killed)).spawn().expect("spawn");
        let wait = Duration::from_secs_f64(whole * rng.random_range(0.05..0.8));
        std::thread::sleep(wait);
        if child.try_wait().unwrap().is_some() {
            break;
        }
        child.kill().expect("SIGKILL"); // SIGKILL on Unix
        child.wait().unwrap();
        kills += 1;
    }
    run_to_end(&killed);
    assert!(kills > 0, "the job finished before any kill ({:?}); make it longer", t0.elapsed());

    let ds = DatasetDir::new(&killed);
    let spec = ds.spec().unwrap();
    let mut problems: Vec<i64> = Vec::new();
    for i in 0..spec.num_shards() {
        let shard = ds.read_shard(&spec, i).unwrap().expect("every shard present");
        problems.extend(&shard.problem);
        problems.extend(&shard.failed);
    }
    problems.sort_unstable();
    assert_eq!(problems, (0..12).collect::<Vec<i64>>(), "each problem exactly once");
    let a = shard_files(&clean);
    let b = shard_files(&killed);
    assert_eq!(a.len(), 6);
    assert_eq!(
        a.iter().map(|p| p.file_name()).collect::<Vec<_>>(),
        b.iter().map(|p| p.file_name()).collect::<Vec<_>>()
    );
    for (x, y) in a.iter().zip(&b) {
        assert!(
            std::fs::read(x).unwrap() == std::fs::read(y).unwrap(),
            "{} differs after kills",
            y.display()
        );
    }
    let leftovers: Vec<_> = std::fs::read_dir(&killed)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(killed.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["complete"], true);
    assert_eq!(manifest["succeeded"].as_u64().unwrap() + manifest["failed"].as_u64().unwrap(), 12);

    // A restart into a complete data set does nothing.
    let o = bin().args(args(&killed)).arg("--json").output().unwrap();
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(report["generated"], 0);
    assert_eq!(report["skipped"], 6);

    // The shards are standard safetensors: numpy sees the same rows as our reader.
    let python = std::env::var_os("CRANEPLAN_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python"));
    let script = r#"
import sys, json
from safetensors.numpy import load_file
t = load_file(sys.argv[1])
print(json.dumps({k: [list(v.shape), str(v.dtype), float(v.astype("float64").sum())] for k, v in t.items()}))
"#;
    let out = Command::new(&python).arg("-c").arg(script).arg(&b[0]).output().unwrap_or_else(|e| {
        panic!("{}: {e} — run .ci/run once (it creates .venv from tests/requirements.txt)", python.display())
    });
    assert!(out.status.success(), "python: {}", String::from_utf8_lossy(&out.stderr));
    let py: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let (ours, _) = ShardData::from_bytes(&std::fs::read(&b[0]).unwrap()).unwrap();
    assert_eq!(py["inputs"][0], serde_json::json!([ours.rows(), ours.input_dim]));
    assert_eq!(py["inputs"][1], "float32");
    assert_eq!(py["targets"][0], serde_json::json!([ours.rows(), 5]));
    let sum: f64 = ours.inputs.iter().map(|&v| v as f64).sum();
    assert!((py["inputs"][2].as_f64().unwrap() - sum).abs() <= 1e-9 * sum.abs().max(1.0));
    assert_eq!(py["goal"][1], "float64");

    std::fs::remove_dir_all(&clean).ok();
    std::fs::remove_dir_all(&killed).ok();
}

#[test]
fn bad_requests_fail_cleanly_and_touch_nothing() {
    let dir = temp_dir("bad");
    let base = ["generate", "--scenario", "none", "--out"];
    let run = |extra: &[&str]| {
        let mut c = bin();
        c.args(base).arg(&dir).args(extra);
        c.output().unwrap()
    };
    for (extra, needle) in [
        (&["--expert", "vpsto", "--count", "0"][..], "count"),
        (&["--expert", "vpsto", "--count", "2", "--shard", "3/2"][..], "--shard"),
        (&["--expert", "vpsto", "--count", "2", "--shard-size", "0"][..], "shard size"),
        (&["--count", "2", "--expert", "rrt"][..], "--expert"),
    ] {
        let o = run(extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{extra:?}: {err}");
        assert!(err.contains(needle) && err.trim_end().lines().count() == 1, "{extra:?}: {err}");
    }
    // A directory holding another data set is refused, and its files stay as they were.
    std::fs::create_dir_all(&dir).unwrap();
    let o = run(&["--expert", "vpsto", "--count", "1", "--shard-size", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before = std::fs::read(dir.join("shard-00000.safetensors")).unwrap();
    let o = run(&["--expert", "vpsto", "--count", "2", "--shard-size", "1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("different data set"), "{err}");
    assert_eq!(std::fs::read(dir.join("shard-00000.safetensors")).unwrap(), before);
    std::fs::remove_dir_all(&dir).ok();
}
