//! Linearisation of the whole horizon: dynamics Jacobians `A_k`, `B_k` and constraint rows
//! with gradients of every stage, written in place into the solver's buffers (no
//! allocation once their capacity is there), on all cores with one persistent scratch per
//! thread. The stages go out in blocks of [`BLOCK`] that idle threads steal, so a thread
//! the machine does not schedule holds up at most one block. The stages are independent,
//! so the result does not depend on the split.

use super::AlIlqr;
use crate::dynamics::State;
use crate::model::{ActuatedVector, Model};
use crate::planners::ilqr::constraints::{ConstraintRow, Constraints};
use crate::planners::ilqr::{ControlMatrix, LinearizeScratch, StateMatrix, linearize};
use std::sync::Mutex;
use web_time::Instant;

/// Stages per parallel task.
#[cfg(feature = "parallel")]
const BLOCK: usize = 8;

/// One thread's scratch for stage linearisations, with the CPU time it spent.
#[derive(Debug)]
pub(super) struct Worker {
    pub(super) scratch: LinearizeScratch,
    constraints: Constraints,
    dynamics_s: f64,
    constraints_s: f64,
}

/// One worker per thread of the pool (one without the `parallel` feature).
pub(super) fn workers(model: &Model, constraints: &Constraints) -> Vec<Mutex<Worker>> {
    #[cfg(feature = "parallel")]
    let threads = rayon::current_num_threads().max(1);
    #[cfg(not(feature = "parallel"))]
    let threads = 1;
    (0..threads)
        .map(|_| {
            Mutex::new(Worker {
                scratch: LinearizeScratch::new(model),
                constraints: constraints.clone(),
                dynamics_s: 0.0,
                constraints_s: 0.0,
            })
        })
        .collect()
}

/// The iterate a linearisation reads.
struct Iterate<'a> {
    model: &'a Model,
    n: usize,
    xs: &'a [State],
    us: &'a [ActuatedVector],
    lambda: &'a [Vec<f64>],
}

impl Worker {
    /// Stages `first..first + rows.len()`: Jacobians (stages < N) and constraint rows.
    fn run(
        &mut self,
        it: &Iterate,
        first: usize,
        a: &mut [StateMatrix],
        b: &mut [ControlMatrix],
        rows: &mut [Vec<ConstraintRow>],
    ) {
        let zero = ActuatedVector::zeros();
        for (i, rows) in rows.iter_mut().enumerate() {
            let k = first + i;
            let u = it.us.get(k).unwrap_or(&zero);
            let t0 = Instant::now();
            if k < it.n {
                let (_, ak, bk) = linearize(it.model, &mut self.scratch, &it.xs[k], u);
                a[i] = ak;
                b[i] = bk;
            }
            let t1 = Instant::now();
            let lambda = it.lambda.get(k).map_or(&[][..], |l| &l[..]);
            // For k < N the linearisation left the kinematics of x_k in the scratch.
            let fk = (k < it.n).then_some(&self.scratch.data);
            self.constraints.stage_with_fk(it.model, fk, k, it.n, &it.xs[k], u, true, lambda, rows);
            self.dynamics_s += (t1 - t0).as_secs_f64();
            self.constraints_s += t1.elapsed().as_secs_f64();
        }
    }
}

impl AlIlqr<'_> {
    /// Jacobians of the dynamics and constraint rows with gradients along the iterate.
    pub(super) fn linearize_all(&mut self) {
        let t0 = Instant::now();
        self.unlinearized_violation = None;
        let n = self.settings.horizon;
        let stages = n + 1;
        self.a.resize(stages, StateMatrix::identity());
        self.b.resize(stages, ControlMatrix::zeros());
        self.rows.resize_with(stages, Vec::new);
        let it = Iterate { model: self.model, n, xs: &self.xs, us: &self.us, lambda: &self.lambda };
        #[cfg(feature = "parallel")]
        {
            use rayon::prelude::*;
            let workers = &self.workers;
            self.a
                .par_chunks_mut(BLOCK)
                .zip(self.b.par_chunks_mut(BLOCK))
                .zip(self.rows.par_chunks_mut(BLOCK))
                .enumerate()
                .for_each(|(c, ((a, b), rows))| {
                    // One worker per pool thread: the lock is never contended.
                    let slot = rayon::current_thread_index().unwrap_or(0) % workers.len();
                    let mut w = workers[slot].lock().unwrap_or_else(|e| e.into_inner());
                    w.run(&it, c * BLOCK, a, b, rows);
                });
        }
        #[cfg(not(feature = "parallel"))]
        {
            let w = self.workers[0].get_mut().unwrap_or_else(|e| e.into_inner());
            w.run(&it, 0, &mut self.a, &mut self.b, &mut self.rows);
        }
        let (mut dynamics, mut constraints) = (0.0, 0.0);
        for w in &mut self.workers {
            let w = w.get_mut().unwrap_or_else(|e| e.into_inner());
            dynamics += w.dynamics_s;
            constraints += w.constraints_s;
        }
        let p = &mut self.profile;
        p.linearizations += 1;
        p.stages_linearized += n;
        p.linearize_s += t0.elapsed().as_secs_f64();
        p.dynamics_cpu_s = dynamics;
        p.constraints_cpu_s = constraints;
    }
}
