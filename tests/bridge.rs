//! End to end through zenoh and viser: the Python bridge (app/bridges/viser_bridge.py)
//! listens on a loopback endpoint, the binary publishes a scene and a trajectory, headless
//! Chromium loads the viser page; the scene must be in viser's scene tree and on screen.
//! Also the publisher → bridge latency over 1 000 state messages (figures printed; see
//! docs/PERFORMANCE.md). Needs the venv of .ci/run (eclipse-zenoh, viser) and Chromium.

use serde_json::Value;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn python() -> PathBuf {
    std::env::var_os("CRANEPLAN_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python"))
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("craneplan-bridge-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The bridge process, stopped when dropped.
struct Bridge {
    child: Child,
    status: PathBuf,
}

impl Drop for Bridge {
    fn drop(&mut self) {
        self.child.kill().ok();
        self.child.wait().ok();
    }
}

impl Bridge {
    fn start(dir: &Path, endpoint: &str, http_port: u16, extra: &[&str]) -> Bridge {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("bridges/viser_bridge.py");
        let status = dir.join("status.json");
        let child = Command::new(python())
            .arg(&script)
            .args(["--endpoint", endpoint, "--port", &http_port.to_string(), "--status"])
            .arg(&status)
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("{}: {e} — run .ci/run once (it creates .venv)", python().display()));
        let bridge = Bridge { child, status };
        bridge.wait_for(Duration::from_secs(60), |_| true);
        bridge
    }

    fn read_status(&self) -> Option<Value> {
        serde_json::from_slice(&std::fs::read(&self.status).ok()?).ok()
    }

    /// Wait until the status file satisfies `ok`; the last status.
    fn wait_for(&self, timeout: Duration, ok: impl Fn(&Value) -> bool) -> Value {
        let start = Instant::now();
        loop {
            if let Some(s) = self.read_status()
                && ok(&s)
            {
                return s;
            }
            assert!(start.elapsed() < timeout, "bridge status not reached: {:?}", self.read_status());
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

fn publish(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_craneplan"))
        .arg("--json")
        .arg("publish")
        .args(args)
        .output()
        .unwrap();
    assert!(out.status.success(), "publish {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn nodes(status: &Value) -> Vec<String> {
    status["nodes"].as_array().unwrap().iter().map(|n| n.as_str().unwrap().to_string()).collect()
}

fn chromium() -> String {
    std::env::var("CRANEPLAN_CHROMIUM").unwrap_or_else(|_| "chromium".to_string())
}

#[test]
fn published_scene_arrives_in_viser_and_on_screen() {
    let dir = scratch("e2e");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let http = free_port();
    let bridge = Bridge::start(&dir, &endpoint, http, &[]);
    let report = publish(&[
        "--scenario",
        "wall",
        "--goal-xyz",
        "2.5,5.5,0.8",
        "--planners",
        "vpsto-net,oc-net",
        "--endpoint",
        &endpoint,
        "--rate",
        "200",
    ]);
    let states = report["states_per_planner"].as_u64().unwrap();
    assert!(states > 10, "{report}");
    assert_eq!(report["planners"].as_array().unwrap().len(), 2, "{report}");
    // Every message arrives: two planners' states, not one dropped.
    let status =
        bridge.wait_for(Duration::from_secs(20), |s| s["counts"]["state"].as_u64() == Some(2 * states));
    let n = nodes(&status);
    for want in [
        "/scene/truck/cab",
        "/scene/truck/crane_pedestal",
        "/scene/wall/wall",
        "/scene/ground/ground",
        "/paths/vpsto-net",
        "/goals/vpsto-net",
        "/paths/oc-net",
        "/goals/oc-net",
        "/crane/vpsto-net/main_boom",
        "/crane/vpsto-net/jib",
        "/crane/vpsto-net/grapple",
        "/crane/vpsto-net/links",
        "/crane/oc-net/jib",
        "/crane/oc-net/links",
    ] {
        assert!(n.iter().any(|x| x == want), "{want} not in the scene tree: {n:?}");
    }
    assert_eq!(status["counts"]["scene"], 1);
    assert_eq!(status["counts"]["trajectory"], 2, "{status}");
    assert_eq!(status["counts"]["rejected"], 0, "{status}");

    // Headless Chromium renders the page; the red truck cab must be in the picture.
    let png = dir.join("viser.png");
    let out = Command::new(chromium())
        .args([
            "--headless=new",
            "--no-sandbox",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--window-size=1024,640",
            "--virtual-time-budget=8000",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", dir.join("chromium").display()))
        .arg(format!("--screenshot={}", png.display()))
        .arg(format!("http://127.0.0.1:{http}/"))
        .output()
        .unwrap_or_else(|e| panic!("{}: {e} — .ci/run installs Chromium", chromium()));
    assert!(png.exists(), "no screenshot: {}", String::from_utf8_lossy(&out.stderr));
    let img = image::open(&png).unwrap().to_rgb8();
    let reddish = img
        .pixels()
        .filter(|p| p[0] > 70 && u16::from(p[0]) > 2 * u16::from(p[1]).max(u16::from(p[2])))
        .count();
    let distinct: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(distinct.len() > 50, "blank screenshot ({} colours)", distinct.len());
    assert!(reddish > 300, "the truck cab is not on screen ({reddish} red pixels); see {}", png.display());
    let status = bridge.wait_for(Duration::from_secs(10), |_| true);
    assert!(status["max_clients"].as_u64().unwrap() >= 1, "no browser client connected: {status}");
    drop(bridge);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn latency_of_1000_state_messages_on_loopback() {
    let dir = scratch("latency");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let latency = dir.join("latency.json");
    let bridge = Bridge::start(&dir, &endpoint, free_port(), &["--latency-out", latency.to_str().unwrap()]);
    publish(&[
        "--scenario",
        "none",
        "--goal-xyz",
        "3,5,1.5",
        "--planners",
        "vpsto-net",
        "--endpoint",
        &endpoint,
        "--count",
        "1000",
        "--rate",
        "200",
    ]);
    bridge.wait_for(Duration::from_secs(20), |s| s["counts"]["state"].as_u64() == Some(1000));
    let start = Instant::now();
    while !latency.exists() {
        assert!(start.elapsed() < Duration::from_secs(10), "no latency report");
        std::thread::sleep(Duration::from_millis(100));
    }
    let r: Value = serde_json::from_slice(&std::fs::read(&latency).unwrap()).unwrap();
    assert_eq!(r["messages"], 1000);
    let (median, p99) = (r["median_ms"].as_f64().unwrap(), r["p99_ms"].as_f64().unwrap());
    assert!(0.0 < median && median <= p99, "{r}");
    println!("publisher -> bridge latency over 1000 state messages: median {median:.3} ms, p99 {p99:.3} ms");
    drop(bridge);
    std::fs::remove_dir_all(&dir).ok();
}
