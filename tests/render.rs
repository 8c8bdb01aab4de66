//! Reference images of the shipped scenarios, drawn by `craneplan render` (the headless
//! path of the workbench's renderer), compared with a tolerance.
//!
//! On a mismatch `tests/snapshots/NAME.new.png` and `NAME.diff.png` are written next to
//! the reference. After an intended change of the picture, update the references with
//! `UPDATE_SNAPSHOTS=1 cargo test -p craneplan-app --test render` and look at them.
//!
//! Needs a GPU adapter; on CI Mesa's software Vulkan (`mesa-vulkan-drivers`, installed by
//! `.ci/run`).

use std::path::{Path, PathBuf};
use std::process::Command;

fn snapshots() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/snapshots")
}

/// Tolerance of a 3D render: per-pixel colour distance as egui's UI snapshots, plus a
/// small share of differing pixels for rasteriser differences along edges (0.5 %).
pub fn render_options(width: u32, height: u32) -> egui_kittest::SnapshotOptions {
    egui_kittest::SnapshotOptions::new()
        .output_path(snapshots())
        .threshold(0.6)
        .max_failed_pixels((width * height) as usize / 200)
}

fn render(name: &str, args: &[&str]) {
    let (w, h) = (960, 540);
    let dir = std::env::temp_dir().join(format!("craneplan-render-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join(format!("{name}.png"));
    let size = format!("{w}x{h}");
    let run = Command::new(env!("CARGO_BIN_EXE_craneplan"))
        .args(["render", "--size", &size, "--out", out.to_str().unwrap()])
        .args(args)
        .output()
        .expect("run craneplan");
    assert!(
        run.status.success(),
        "craneplan render failed: {}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    let image = image::open(&out).expect("a PNG").to_rgba8();
    assert_eq!((image.width(), image.height()), (w, h));
    egui_kittest::image_snapshot_options(&image, name, &render_options(w, h));
    std::fs::remove_file(&out).ok();
}

#[test]
fn scenario_none_with_goal() {
    render("render_none", &["--scenario", "none", "--goal-xyz", "5.5,4.5,1.0"]);
}

#[test]
fn scenario_wall() {
    render("render_wall", &["--scenario", "wall", "--goal-xyz", "2.5,5.5,0.8"]);
}

#[test]
fn scenario_trees_top_view() {
    render("render_trees", &["--scenario", "trees", "--view", "top", "--goal-xyz", "5.5,4.0,1.0"]);
}

#[test]
fn scenario_wall_side_view_with_collision_bodies() {
    render("render_wall_side_collision", &["--scenario", "wall", "--view", "side", "--collision"]);
}

#[test]
fn bad_size_is_one_clear_line() {
    let run = Command::new(env!("CARGO_BIN_EXE_craneplan"))
        .args(["render", "--size", "12x9000", "--out", "x.png"])
        .output()
        .unwrap();
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--size"), "{err}");
}
