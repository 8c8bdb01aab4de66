//! Cross-check of D(q), g(q), the bias and RNEA against Pinocchio (an independent
//! implementation loading the same URDF): `tests/pinocchio/crosscheck.py`.
//!
//! The Python interpreter is `$CRANEPLAN_PYTHON`, else `<workspace>/.venv/bin/python`.
//! If it or Pinocchio is missing the test fails (it never passes silently).

use craneplan::Data;
use craneplan::dynamics::{bias, crba, gravity, rnea};
use craneplan::model::{JointVector, Model, NQ};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

const SAMPLES: usize = 200;
const TOLERANCE: f64 = 1e-8;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("core/ has a parent").to_path_buf()
}

fn python() -> PathBuf {
    std::env::var_os("CRANEPLAN_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join(".venv").join("bin").join("python"))
}

const HOW_TO: &str = "create the venv from the workspace root with\n  \
    python3 -m venv .venv && .venv/bin/pip install -r tests/requirements.txt\n\
    (or point CRANEPLAN_PYTHON at an interpreter that has `pin` and `numpy`)";

/// Per-sample norm-wise relative error `‖a − b‖ / ‖b‖`.
fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let diff: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt();
    let norm: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    diff / norm.max(1e-300)
}

fn numbers(v: &Value, what: &str) -> Vec<f64> {
    let flat: Vec<&Value> = match v.as_array() {
        Some(rows) if rows.first().is_some_and(Value::is_array) => {
            rows.iter().flat_map(|r| r.as_array().into_iter().flatten()).collect()
        }
        Some(items) => items.iter().collect(),
        None => panic!("{what}: expected an array, got {v}"),
    };
    flat.iter().map(|x| x.as_f64().unwrap_or_else(|| panic!("{what}: not a number: {x}"))).collect()
}

#[test]
fn dynamics_match_pinocchio_for_200_random_states() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let l = &model.limits;
    let mut samples = Vec::new();
    let mut ours = Vec::new();
    for _ in 0..SAMPLES {
        let mut q = JointVector::from_fn(|i, _| rng.random_range(l.position_lower[i]..l.position_upper[i]));
        q[4] = rng.random_range(-PI..PI);
        let qd = JointVector::from_fn(|i, _| rng.random_range(-2.0..2.0) * l.velocity[i]);
        let qdd = JointVector::from_fn(|_, _| rng.random_range(-3.0..3.0));
        let d = crba(&model, &mut data, &q);
        let g = gravity(&model, &mut data, &q);
        let h = bias(&model, &mut data, &q, &qd);
        let tau = rnea(&model, &mut data, &q, &qd, &qdd);
        let row_major: Vec<f64> =
            (0..NQ).flat_map(|r| (0..NQ).map(move |c| (r, c))).map(|rc| d[rc]).collect();
        samples.push(json!({ "q": q.as_slice(), "qd": qd.as_slice(), "qdd": qdd.as_slice() }));
        ours.push(json!({ "D": row_major, "g": g.as_slice(), "bias": h.as_slice(), "tau": tau.as_slice() }));
    }
    let assets = workspace().join("assets").join("crane");
    let job = json!({
        "urdf": assets.join("crane.urdf"),
        "params": assets.join("crane.toml"),
        "samples": samples,
        "craneplan": ours,
    });

    let dir = std::env::temp_dir().join(format!(
        "craneplan-pinocchio-{}-{}",
        std::process::id(),
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0)
    ));
    std::fs::create_dir_all(&dir).expect("create temp dir");
    let (input, output) = (dir.join("input.json"), dir.join("output.json"));
    std::fs::write(&input, serde_json::to_vec(&job).expect("serialise job")).expect("write input json");

    let py = python();
    let script = workspace().join("tests").join("pinocchio").join("crosscheck.py");
    let run = Command::new(&py).arg(&script).arg(&input).arg(&output).output().unwrap_or_else(|e| {
        panic!("cannot run the Pinocchio cross-check interpreter {}: {e}\n{HOW_TO}", py.display())
    });
    assert!(
        run.status.success(),
        "{} {} failed ({}):\n{}\n{HOW_TO}",
        py.display(),
        script.display(),
        run.status,
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(&output).expect("read crosscheck output");
    let _ = std::fs::remove_dir_all(&dir);
    let reference: Value = serde_json::from_str(&text).expect("crosscheck output is JSON");
    let refs = reference["samples"].as_array().expect("samples array");
    assert_eq!(refs.len(), SAMPLES);
    println!(
        "Pinocchio {} (numpy {}), tree joints {}, native mimic model: {}",
        reference["pinocchio_version"],
        reference["numpy_version"],
        reference["tree_joints"],
        reference["native_mimic"]
    );

    let mut worst = std::collections::BTreeMap::<String, f64>::new();
    for (k, (mine, theirs)) in ours.iter().zip(refs).enumerate() {
        let mut compare = |label: &str, key: &str, theirs: &Value| {
            let e = rel_err(&numbers(&mine[key], key), &numbers(&theirs[key], key));
            let w = worst.entry(label.to_string()).or_insert(0.0);
            *w = w.max(e);
            assert!(
                e <= TOLERANCE,
                "{label} differs from Pinocchio at sample {k} (q = {}): relative error {e:e}",
                samples[k]["q"]
            );
        };
        for key in ["D", "g", "bias", "tau"] {
            compare(key, key, theirs);
        }
        // Pinocchio's own mimic-joint model, where available: a second reference.
        if let Some(native) = theirs.get("mimic_model") {
            for key in ["D", "g", "tau"] {
                compare(&format!("{key} (native mimic)"), key, native);
            }
        }
    }
    for (label, e) in &worst {
        println!("max relative error vs Pinocchio, {label}: {e:.2e}");
    }
}
