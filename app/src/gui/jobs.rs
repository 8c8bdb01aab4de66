//! Planners off the UI thread, with core's progress callback and cancel flag
//! ([`RunControl`]): Cancel stops the planner within one CMA-ES generation or MPC step,
//! and the UI stops waiting at once (a late result is dropped).

use super::result::{PlanResult, Planner};
use crate::render::scene::gripper_path;
use craneplan::Model;
use craneplan::collision::CollisionChecker;
use craneplan::planners::RunControl;
use craneplan::planning::{NetworkChoice, PlannerSettings, Problem, plan};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::time::Duration;
use web_time::Instant;

/// Everything a planner run needs, owned (sent to the worker).
#[derive(Clone, Debug)]
pub struct PlanRequest {
    pub model: Arc<Model>,
    pub problem: Problem,
    pub planner: Planner,
    /// The workbench's problem revision at the start (stale marking).
    pub problem_revision: u64,
    /// The settings the planner runs with (the workbench's).
    pub settings: PlannerSettings,
}

/// A running planner.
#[derive(Debug)]
pub struct Job {
    pub planner: Planner,
    started: Instant,
    cancelled: Arc<AtomicBool>,
    /// Progress fraction as `f64` bits.
    progress: Arc<AtomicU64>,
    result: Receiver<Result<PlanResult, String>>,
}

impl Job {
    pub fn spawn(request: PlanRequest, repaint: impl Fn() + Send + 'static) -> Job {
        let (tx, rx) = channel();
        let cancelled = Arc::new(AtomicBool::new(false));
        let progress = Arc::new(AtomicU64::new(0));
        let (flag, fraction) = (cancelled.clone(), progress.clone());
        let planner = request.planner;
        let started = Instant::now();
        // The browser has no threads here: the planner runs to the end in this frame (VP-STO
        // ≈ 0.5 s, iLQR-MPC ≈ 0.3 s single-threaded), without progress or cancel.
        #[cfg(target_arch = "wasm32")]
        {
            let _ = (&flag, &fraction);
            tx.send(run(&request, &RunControl::default())).ok();
            repaint();
        }
        #[cfg(not(target_arch = "wasm32"))]
        let spawned =
            std::thread::Builder::new().name(format!("planner-{}", planner.label())).spawn(move || {
                let report = |f: f64| fraction.store(f.to_bits(), Ordering::Relaxed);
                let control = RunControl { cancel: Some(&flag), progress: Some(&report) };
                let result = run(&request, &control);
                if !flag.load(Ordering::Relaxed) {
                    tx.send(result).ok();
                    repaint();
                }
            });
        #[cfg(not(target_arch = "wasm32"))]
        if let Err(e) = spawned {
            eprintln!("cannot start the planner thread: {e}");
        }
        Job { planner, started, cancelled, progress, result: rx }
    }

    /// The planner's own estimate of how far it is, in [0, 1].
    pub fn progress(&self) -> f64 {
        f64::from_bits(self.progress.load(Ordering::Relaxed))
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

/// One planner run with the request's settings (by default the thesis' Tables 4.2 / 4.3,
/// as `craneplan plan`), validated densely on the worker.
pub fn run(r: &PlanRequest, control: &RunControl) -> Result<PlanResult, String> {
    let m = &*r.model;
    let outcome = plan(m, r.planner, &r.problem, &r.settings, NetworkChoice::Shipped, control)
        .map_err(|e| e.to_string())?;
    if outcome.trajectory.is_empty() {
        return Err(format!("no trajectory ({})", outcome.stop));
    }
    let mut checker = CollisionChecker::new(m, &r.problem.scenario.scene());
    let metrics = Some(outcome.metrics(m, &r.problem, &mut checker));
    Ok(PlanResult {
        planner: r.planner,
        path: gripper_path(m, &outcome.trajectory.q),
        problem: r.problem.clone(),
        outcome,
        metrics,
        problem_revision: r.problem_revision,
        network: None,
    })
}
