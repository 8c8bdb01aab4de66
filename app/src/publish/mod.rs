//! Live publishing of scenes, trajectories and crane states on zenoh, for browser viewers
//! (the viser bridge, `app/bridges/viser_bridge.py`). Payloads are JSON documents with a
//! `format` tag, documented in docs/ZENOH_FORMAT.md:
//!
//! * `craneplan/scene` — `craneplan.scene/1`: obstacles and the ground as boxes and
//!   cylinders with world poses, the crane's shapes;
//! * `craneplan/trajectory/<planner>` — `craneplan.live-trajectory/1`: times, joints, the
//!   gripper path and the goal;
//! * `craneplan/state/<planner>` — `craneplan.state/1`: one instant of playback: time,
//!   joints, the world pose of every crane shape, the link chain and a send timestamp.
//!
//! Sessions are zenoh peers on loopback with multicast and gossip scouting off: the
//! publisher listens on (or connects to) one configurable endpoint, nothing else.

use crate::record::geometry::{LinkShape, crane_shapes, scene_shapes};
use anyhow::{Context, Result, anyhow};
use craneplan::Model;
use craneplan::kinematics::{forward_kinematics, gripper_position, hanging_configuration};
use craneplan::model::{ActuatedVector, Data, JointVector};
use craneplan::planners::Trajectory;
use craneplan::scene::Scenario;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::collections::btree_map::Entry;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use zenoh::Wait;
use zenoh::qos::CongestionControl;

/// Default endpoint: loopback TCP (zenoh's usual port).
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";
pub const SCENE_KEY: &str = "craneplan/scene";
pub const SCENE_FORMAT: &str = "craneplan.scene/1";
pub const TRAJECTORY_FORMAT: &str = "craneplan.live-trajectory/1";
pub const STATE_FORMAT: &str = "craneplan.state/1";

/// Pause between the subscribers matching and the first message. Matched is not yet
/// routed: against a freshly started bridge the first sample on each new planner key was
/// lost right after matching (seen with zenoh 1.10.2 on loopback, not after 500 ms).
pub const SETTLE: Duration = Duration::from_millis(500);

pub fn trajectory_key(planner: &str) -> String {
    format!("craneplan/trajectory/{planner}")
}

pub fn state_key(planner: &str) -> String {
    format!("craneplan/state/{planner}")
}

/// How the session reaches its peers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Listen on the endpoint (the bridge connects).
    Listen,
    /// Connect to a peer listening on the endpoint.
    Connect,
}

/// zenoh configuration: a peer on `endpoint` only, no multicast or gossip scouting.
pub fn config(endpoint: &str, role: Role) -> Result<zenoh::Config> {
    check_endpoint(endpoint)?;
    let (listen, connect) = match role {
        Role::Listen => (vec![endpoint], vec![]),
        Role::Connect => (vec![], vec![endpoint]),
    };
    let doc = json!({
        "mode": "peer",
        "listen": { "endpoints": listen },
        "connect": { "endpoints": connect },
        "scouting": { "multicast": { "enabled": false }, "gossip": { "enabled": false } },
    });
    zenoh::Config::from_json5(&doc.to_string()).map_err(|e| anyhow!("zenoh configuration: {e}"))
}

/// Accept `tcp/HOST:PORT` only (the one transport built in).
pub fn check_endpoint(endpoint: &str) -> Result<()> {
    let rest = endpoint
        .strip_prefix("tcp/")
        .with_context(|| format!("endpoint '{endpoint}': expected tcp/HOST:PORT, e.g. {DEFAULT_ENDPOINT}"))?;
    let (host, port) = rest
        .rsplit_once(':')
        .with_context(|| format!("endpoint '{endpoint}': expected tcp/HOST:PORT, e.g. {DEFAULT_ENDPOINT}"))?;
    anyhow::ensure!(!host.is_empty(), "endpoint '{endpoint}': the host is empty");
    port.parse::<u16>()
        .map_err(|_| anyhow!("endpoint '{endpoint}': port '{port}' is not a number 0–65535"))?;
    Ok(())
}

fn now_ns() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn wxyz(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// The scene document (`craneplan.scene/1`).
pub fn scene_payload(model: &Model, scenario: &Scenario) -> Value {
    let obstacles: Vec<Value> = scene_shapes(&scenario.scene())
        .iter()
        .map(|s| {
            let shape = if s.is_cylinder { "cylinder" } else { "box" };
            json!({
                "name": s.name, "kind": s.kind, "shape": shape,
                "half_extents": v3(&s.half_extents),
                "position": v3(&s.pose.translation.vector), "wxyz": wxyz(&s.pose.rotation),
            })
        })
        .collect();
    let crane: Vec<Value> = crane_shapes(model)
        .iter()
        .map(|s| {
            let shape = if s.pose(0.0).is_cylinder { "cylinder" } else { "box" };
            json!({ "name": s.name, "shape": shape,
                    "link": model.bodies[s.body].name })
        })
        .collect();
    json!({
        "format": SCENE_FORMAT,
        "scenario": serde_json::to_value(scenario).unwrap_or(Value::Null),
        "obstacles": obstacles,
        "crane_shapes": crane,
        "sent_ns": now_ns(),
    })
}

/// The trajectory document (`craneplan.live-trajectory/1`).
pub fn trajectory_payload(
    model: &Model,
    planner: &str,
    traj: &Trajectory,
    goal_qa: Option<&ActuatedVector>,
) -> Value {
    let mut data = Data::new(model);
    let gripper: Vec<[f64; 3]> = traj
        .q
        .iter()
        .map(|q| {
            forward_kinematics(model, &mut data, q);
            v3(&gripper_position(model, &data))
        })
        .collect();
    let goal = goal_qa.map(|g| {
        forward_kinematics(model, &mut data, &hanging_configuration(model, g));
        v3(&gripper_position(model, &data))
    });
    json!({
        "format": TRAJECTORY_FORMAT,
        "planner": planner,
        "dt": traj.dt,
        "duration": traj.duration(),
        "q": traj.q.iter().map(|q| q.as_slice().to_vec()).collect::<Vec<_>>(),
        "gripper_path": gripper,
        "goal": goal,
        "sent_ns": now_ns(),
    })
}

/// Computes state documents; keeps the kinematics workspace between calls.
#[derive(Debug)]
pub struct StateEncoder {
    data: Data,
    shapes: Vec<LinkShape>,
}

impl StateEncoder {
    pub fn new(model: &Model) -> Self {
        StateEncoder { data: Data::new(model), shapes: crane_shapes(model) }
    }

    /// The state document (`craneplan.state/1`) of `planner` at time `t` (s) and joints `q`.
    pub fn payload(&mut self, model: &Model, planner: &str, seq: u64, t: f64, q: &JointVector) -> Value {
        forward_kinematics(model, &mut self.data, q);
        let shapes: BTreeMap<&str, Value> = self
            .shapes
            .iter()
            .map(|s| {
                let p = s.pose(q[3]);
                let w = self.data.world_m_body[s.body].to_isometry();
                let pose = w * Isometry3::from_parts(p.center.into(), p.rotation);
                let shape = if p.is_cylinder { "cylinder" } else { "box" };
                let v = json!({ "shape": shape,
                                "position": v3(&pose.translation.vector), "wxyz": wxyz(&pose.rotation),
                                "half_extents": v3(&p.half_extents) });
                (s.name.as_str(), v)
            })
            .collect();
        let mut chain: Vec<[f64; 3]> = self.data.world_m_body.iter().map(|m| v3(&m.trans)).collect();
        chain.push(v3(&gripper_position(model, &self.data)));
        json!({
            "format": STATE_FORMAT, "planner": planner, "seq": seq, "t": t,
            "q": q.as_slice(), "shapes": shapes, "chain": chain, "sent_ns": now_ns(),
        })
    }
}

/// An open zenoh session with the scene publisher and one publisher per planner key.
pub struct Publisher {
    session: zenoh::Session,
    scene: zenoh::pubsub::Publisher<'static>,
    keys: BTreeMap<String, zenoh::pubsub::Publisher<'static>>,
    /// Whether state messages wait for a full transmit queue ([`Self::block_states`]).
    block_states: bool,
}

impl std::fmt::Debug for Publisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Publisher").field("keys", &self.keys.keys().collect::<Vec<_>>()).finish()
    }
}

impl Publisher {
    /// Open a peer session on `endpoint` and declare the scene publisher.
    pub fn open(endpoint: &str, role: Role) -> Result<Self> {
        let session = zenoh::open(config(endpoint, role)?)
            .wait()
            .map_err(|e| anyhow!("cannot open a zenoh session on {endpoint}: {e}"))?;
        let scene = session
            .declare_publisher(SCENE_KEY)
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(|e| anyhow!("zenoh publisher: {e}"))?;
        Ok(Publisher { session, scene, keys: BTreeMap::new(), block_states: false })
    }

    /// Let state messages wait when the transmit queue is full instead of being dropped
    /// (zenoh's default for a publisher). The scene and the trajectories always wait: a
    /// viewer needs every one of them. States are a stream where the newest wins, so the
    /// workbench keeps dropping them rather than stall its frame; `craneplan publish`, which
    /// sends a counted run (and measures its latency), blocks. Call before the planners'
    /// publishers are declared.
    pub fn block_states(&mut self) {
        self.block_states = true;
    }

    /// How state messages meet a full transmit queue ([`Self::block_states`]).
    fn state_congestion(&self) -> CongestionControl {
        if self.block_states { CongestionControl::Block } else { CongestionControl::Drop }
    }

    fn publisher(
        &mut self,
        key: String,
        congestion: CongestionControl,
    ) -> Result<&zenoh::pubsub::Publisher<'static>> {
        match self.keys.entry(key) {
            Entry::Occupied(e) => Ok(e.into_mut()),
            Entry::Vacant(e) => {
                let p = self
                    .session
                    .declare_publisher(e.key().clone())
                    .congestion_control(congestion)
                    .wait()
                    .map_err(|err| anyhow!("zenoh publisher {}: {err}", e.key()))?;
                Ok(e.insert(p))
            }
        }
    }

    /// Declare the trajectory and state publishers of `planner` now, so that
    /// [`Self::matching`] covers them: zenoh drops what a fresh publisher sends before it
    /// has matched a subscriber (seen: the first trajectory of each planner lost).
    pub fn declare_planner(&mut self, planner: &str) -> Result<()> {
        self.publisher(trajectory_key(planner), CongestionControl::Block)?;
        self.publisher(state_key(planner), self.state_congestion())?;
        Ok(())
    }

    /// Whether every declared publisher (scene, and each planner's) has a subscriber.
    pub fn matching(&self) -> bool {
        std::iter::once(&self.scene)
            .chain(self.keys.values())
            .all(|p| p.matching_status().wait().is_ok_and(|s| s.matching()))
    }

    /// Wait until every declared publisher has matched a subscriber, at most `timeout`;
    /// whether they did. (Messages sent before a subscriber matched are dropped.)
    pub fn wait_for_subscriber(&self, timeout: Duration) -> bool {
        let start = Instant::now();
        loop {
            if self.matching() {
                return true;
            }
            if start.elapsed() >= timeout {
                return false;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    pub fn put_scene(&self, doc: &Value) -> Result<()> {
        self.scene.put(doc.to_string()).wait().map_err(|e| anyhow!("zenoh put {SCENE_KEY}: {e}"))
    }

    pub fn put_trajectory(&mut self, planner: &str, doc: &Value) -> Result<()> {
        let key = trajectory_key(planner);
        self.publisher(key.clone(), CongestionControl::Block)?
            .put(doc.to_string())
            .wait()
            .map_err(|e| anyhow!("zenoh put {key}: {e}"))
    }

    pub fn put_state(&mut self, planner: &str, doc: &Value) -> Result<()> {
        let key = state_key(planner);
        let congestion = self.state_congestion();
        self.publisher(key.clone(), congestion)?
            .put(doc.to_string())
            .wait()
            .map_err(|e| anyhow!("zenoh put {key}: {e}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_checked() {
        assert!(check_endpoint("tcp/127.0.0.1:7447").is_ok());
        for bad in ["udp/127.0.0.1:1", "tcp/127.0.0.1", "tcp/:7447", "tcp/127.0.0.1:99999", "127.0.0.1:7447"]
        {
            assert!(check_endpoint(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn state_shapes_are_where_the_collision_checker_puts_them() {
        let m = Model::default_crane();
        let scene = craneplan::scene::Scene::new(&craneplan::scene::Obstacles::None);
        let opts = craneplan::collision::CollisionOptions { with_log: true };
        let mut checker = craneplan::collision::CollisionChecker::with_options(&m, &scene, opts);
        let mut q = craneplan::kinematics::start_configuration(&m);
        q[0] = 0.7;
        q[3] = 1.1;
        let doc = StateEncoder::new(&m).payload(&m, "vpsto", 3, 0.5, &q);
        assert_eq!(doc["format"], STATE_FORMAT);
        let mut data = Data::new(&m);
        checker.update(&m, &mut data, &q);
        for (i, b) in checker.crane_bodies().iter().enumerate() {
            let (lo, hi) = checker.body_aabb(i);
            let mid = 0.5 * (lo + hi);
            let p = &doc["shapes"][b.name.as_str()]["position"];
            let got = Vector3::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap(), p[2].as_f64().unwrap());
            assert!((got - mid).norm() < 1e-6, "{}: {got} vs {mid}", b.name);
        }
        assert_eq!(doc["chain"].as_array().unwrap().len(), m.bodies.len() + 1);
    }
}
