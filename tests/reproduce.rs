//! `scripts/reproduce.sh` end to end at `--size quick` for scenario none: every step runs
//! with the binary under test (data → chosen nets → eval reports → Tables 4.4/4.5 sweeps
//! → optimiser and data-amount studies → three training seeds → hybrids), writes what
//! REPRODUCTION.md says it writes, and a second run resumes instead of redoing. Bad
//! arguments fail with exit status 2.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::SystemTime;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn reproduce(args: &[&str], data: &Path) -> Output {
    Command::new("bash")
        .arg(repo().join("scripts/reproduce.sh"))
        .args(args)
        .env("CRANEPLAN", env!("CARGO_BIN_EXE_craneplan"))
        .env("DATA", data)
        .output()
        .expect("bash runs")
}

fn modified(p: &Path) -> SystemTime {
    std::fs::metadata(p).and_then(|m| m.modified()).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn quick_none_runs_every_step_and_resumes() {
    let root = std::env::temp_dir().join(format!("craneplan-reproduce-{}", std::process::id()));
    std::fs::remove_dir_all(&root).ok();
    let (data, out) = (root.join("data"), root.join("out"));
    let args = ["none", "--size", "quick", "--out", out.to_str().unwrap()];
    let o = reproduce(&args, &data);
    let log = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "reproduce.sh failed:\n{log}");

    for f in [
        "models/via-point-none.safetensors",
        "models/control-none.safetensors",
        "none-vp/report.md",
        "none-oc/report.md",
        "none-vp-tune/report.md",
        "none-oc-tune/report.md",
        "seeds/vp-seed3-test/summary.json",
        "seeds/oc-shipped-tune/summary.json",
        "seeds/seeds.md",
        "none-vpsto-hybrid/summary.json",
        "none-oc-hybrid/summary.json",
        "t44/sweep.md",
        "t45/sweep.md",
        "opt/sweep.md",
        "data/sweep.md",
    ] {
        assert!(out.join(f).is_file(), "{f} missing; log:\n{log}");
    }
    // The reports are over the quick tuning (seed 1001) and test (seed 3001) sets the
    // script generated (20 problems each), every problem the expert solved.
    for (report, set, seed) in [
        ("none-vp", "none-vpsto-test20", 3001),
        ("none-oc", "none-ilqr-test20", 3001),
        ("none-vp-tune", "none-vpsto-tune20", 1001),
        ("none-oc-tune", "none-ilqr-tune20", 1001),
    ] {
        let s: Value =
            serde_json::from_slice(&std::fs::read(out.join(report).join("summary.json")).unwrap()).unwrap();
        let m: Value =
            serde_json::from_slice(&std::fs::read(data.join(set).join("manifest.json")).unwrap()).unwrap();
        assert_eq!(m["spec"]["count"], 20, "{set}");
        assert_eq!(m["spec"]["seed"], seed, "{set}");
        assert_eq!(
            s["summary"]["trajectories"], m["succeeded"],
            "{report} evaluates every solved problem of {set}"
        );
    }
    // The seeds table has both nets on both sets.
    let table = std::fs::read_to_string(out.join("seeds/seeds.md")).unwrap();
    for row in [
        "| via-point net | tuning",
        "| via-point net | test",
        "| control net | tuning",
        "| control net | test",
    ] {
        assert!(table.contains(row), "seeds.md lacks {row:?}:\n{table}");
    }
    // The training sets carry the experts' clearances.
    let spec = |d: &str| -> Value {
        serde_json::from_slice(&std::fs::read(data.join(d).join("spec.json")).unwrap()).unwrap()
    };
    assert_eq!(spec("none-vpsto-c15-quick")["vpsto_clearance"], 0.15);
    assert_eq!(spec("none-ilqr-c25-quick")["ilqr_truck_clearance"], 0.25);

    // A second run finds everything done: nets and reports are not redone.
    let net = out.join("models/via-point-none.safetensors");
    let report = out.join("none-oc/report.md");
    let (t_net, t_report) = (modified(&net), modified(&report));
    let o = reproduce(&args, &data);
    assert!(o.status.success(), "second run failed: {}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(modified(&net), t_net, "the net was retrained");
    assert_eq!(modified(&report), t_report, "the report was rewritten");
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn bad_arguments_exit_2() {
    let data = std::env::temp_dir().join("craneplan-reproduce-unused");
    for (args, needle) in [
        (&[][..], "One command per scenario"),
        (&["moon"][..], "One command per scenario"),
        (&["none", "--size", "huge"][..], "--size must be"),
        (&["none", "--frobnicate"][..], "unknown argument"),
    ] {
        let o = reproduce(args, &data);
        let text = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {text}");
        assert!(text.contains(needle), "{args:?} should mention {needle:?}: {text}");
    }
    assert!(!data.exists(), "bad arguments wrote nothing");
}
