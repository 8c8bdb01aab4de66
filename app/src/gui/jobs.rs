//! Planners off the UI thread. Core's planners take no progress callback or cancel flag,
//! so progress is the elapsed time and cancel detaches the worker: the UI stops waiting
//! at once and the thread's late result is dropped.

use super::state::{PlanResult, Planner};
use crate::render::scene::gripper_path;
use craneplan::Model;
use craneplan::collision::CollisionChecker;
use craneplan::dynamics::state_at_rest;
use craneplan::kinematics::hanging_configuration;
use craneplan::model::ActuatedVector;
use craneplan::planners::ilqr::mpc::{MpcSettings, plan_mpc_from};
use craneplan::planners::validation::validate;
use craneplan::planners::vpsto::{self, VpstoSettings};
use craneplan::scene::Scenario;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::time::{Duration, Instant};

/// Everything a planner run needs, owned (sent to the worker).
#[derive(Clone, Debug)]
pub struct PlanRequest {
    pub model: Arc<Model>,
    pub scenario: Scenario,
    pub start_qa: ActuatedVector,
    pub goal_qa: ActuatedVector,
    pub planner: Planner,
}

/// A running planner.
#[derive(Debug)]
pub struct Job {
    pub planner: Planner,
    started: Instant,
    cancelled: Arc<AtomicBool>,
    result: Receiver<Result<PlanResult, String>>,
}

impl Job {
    pub fn spawn(request: PlanRequest, repaint: impl Fn() + Send + 'static) -> Job {
        let (tx, rx) = channel();
        let cancelled = Arc::new(AtomicBool::new(false));
        let flag = cancelled.clone();
        let planner = request.planner;
        let spawned =
            std::thread::Builder::new().name(format!("planner-{}", planner.label())).spawn(move || {
                let result = run(&request);
                if !flag.load(Ordering::Relaxed) {
                    tx.send(result).ok();
                    repaint();
                }
            });
        if let Err(e) = spawned {
            eprintln!("cannot start the planner thread: {e}");
        }
        Job { planner, started: Instant::now(), cancelled, result: rx }
    }

    pub fn elapsed(&self) -> Duration {
        self.started.elapsed()
    }

    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Relaxed);
    }

    /// The result once the worker is done.
    pub fn try_result(&self) -> Option<Result<PlanResult, String>> {
        match self.result.try_recv() {
            Ok(r) => Some(r),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err("the planner thread stopped unexpectedly".into())),
        }
    }

    /// Block until the worker is done (tests).
    pub fn wait(&self, timeout: Duration) -> Option<Result<PlanResult, String>> {
        self.result.recv_timeout(timeout).ok()
    }
}

/// One planner run with default settings (thesis Tables 4.2 / 4.3), as `craneplan plan`.
pub fn run(r: &PlanRequest) -> Result<PlanResult, String> {
    let m = &*r.model;
    let scene = r.scenario.scene();
    let (trajectory, compute, stop) = match r.planner {
        Planner::Vpsto => {
            let checker = CollisionChecker::new(m, &scene);
            let res = vpsto::plan(m, &checker, &r.start_qa, &r.goal_qa, &VpstoSettings::default());
            (res.trajectory, res.compute_time_s, res.stop)
        }
        Planner::Ilqr => {
            let x0 = state_at_rest(&hanging_configuration(m, &r.start_qa));
            let res = plan_mpc_from(m, &scene, &x0, &r.goal_qa, &MpcSettings::default());
            (res.trajectory, res.compute_time_s, res.stop)
        }
    };
    if trajectory.is_empty() {
        return Err(format!("no trajectory ({}: {})", stop.key, stop.detail));
    }
    let mut checker = CollisionChecker::new(m, &scene);
    let v = validate(m, &mut checker, &trajectory, &r.goal_qa);
    let summary = format!(
        "{:.2} s motion in {:.2} s, {}, goal error {:.3} m, stopped: {}",
        trajectory.duration(),
        compute,
        if v.collision_free { "collision-free".to_string() } else { "IN COLLISION".to_string() },
        v.goal_error,
        stop.key
    );
    Ok(PlanResult { planner: r.planner, path: gripper_path(m, &trajectory.q), summary })
}
