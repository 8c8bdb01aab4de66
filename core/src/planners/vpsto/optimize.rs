//! The generic via-point search: CMA-ES over a [`ViaPointSpace`] with a batch cost of
//! [`Rollouts`] ([`optimize`]), and the population evaluation (sequential or on the rayon
//! pool) that it and the crane planner share.

use super::cmaes::{Cmaes, CmaesOptions};
use super::{Rollouts, ViaPointSpace};
use crate::planners::StopReason;

/// Result of [`optimize`].
#[derive(Clone, Debug)]
pub struct OptimizeResult {
    /// Best whitened candidate and its cost.
    pub x: Vec<f64>,
    pub cost: f64,
    pub iterations: usize,
    pub evaluations: usize,
    pub stop: StopReason,
}

/// A per-candidate cost `cost(rollouts, candidate) -> f64` as the batch cost
/// [`optimize`] takes.
pub fn per_candidate<F>(cost: F) -> impl Fn(&Rollouts, &mut [f64]) + Sync
where
    F: Fn(&Rollouts, usize) -> f64 + Sync,
{
    move |ro: &Rollouts, out: &mut [f64]| {
        for (i, v) in out.iter_mut().enumerate() {
            *v = cost(ro, i);
        }
    }
}

/// Minimise a cost over `space` from whitened `x0` with CMA-ES. The cost values all
/// candidates of a rollout at once, `cost(rollouts, out)` with one value per candidate
/// (`out.len()` = [`Rollouts::n_candidates`]), so that it can run over all candidates
/// together (as the reference mirror's box test does); [`per_candidate`] adapts a cost of
/// one candidate. With `parallel` (and the `parallel` feature) the candidates of a
/// generation are costed in chunks on the rayon pool; `cost` then runs concurrently and
/// must be `Sync`.
pub fn optimize<F>(
    space: &ViaPointSpace,
    x0: &[f64],
    options: CmaesOptions,
    parallel: bool,
    cost: F,
) -> OptimizeResult
where
    F: Fn(&Rollouts, &mut [f64]) + Sync,
{
    let es = Cmaes::new(x0, options);
    let mut ro = space.rollout(&[]);
    let r = es.minimize(|pop, out| eval_population(space, pop, out, parallel, &mut ro, &cost));
    // The final mean is usually closer to the optimum than the best sample (pycma's
    // `xfavorite`): one more evaluation, and the better of the two is returned.
    space.rollout_into(&r.mean, &mut ro);
    let mut mean_cost = [0.0];
    cost(&ro, &mut mean_cost);
    let mean_cost = mean_cost[0];
    let (x, f) = if mean_cost < r.f_best { (r.mean, mean_cost) } else { (r.x_best, r.f_best) };
    OptimizeResult { x, cost: f, iterations: r.iterations, evaluations: r.evaluations, stop: r.stop }
}

/// Cost of every candidate of a population (row per candidate) into `out`. The population
/// is rolled out and then costed, in one chunk on the sequential path (λ = 50, five joints:
/// ~200 KB of positions, in L2); `ro` is that path's buffer. With `parallel` rayon workers
/// take chunks of two candidates with buffers of their own.
pub(super) fn eval_population<F: Fn(&Rollouts, &mut [f64]) + Sync>(
    space: &ViaPointSpace,
    pop: &[f64],
    out: &mut [f64],
    parallel: bool,
    ro: &mut Rollouts,
    cost: &F,
) {
    let dim = space.dim();
    let chunk = |ro: &mut Rollouts, first: usize, out: &mut [f64]| {
        space.rollout_into(&pop[first * dim..(first + out.len()) * dim], ro);
        cost(ro, out);
    };
    #[cfg(feature = "parallel")]
    if parallel {
        use rayon::prelude::*;
        const PAR_CHUNK: usize = 2;
        out.par_chunks_mut(PAR_CHUNK)
            .enumerate()
            .for_each_init(|| space.rollout(&[]), |ro, (c, o)| chunk(ro, c * PAR_CHUNK, o));
        return;
    }
    let _ = parallel;
    // Up to 64 candidates at once: three knot products per generation. Chunks of 8 (whose
    // positions stay in L1) measured slower, the gemm calls' overhead outweighing the cache.
    const CHUNK: usize = 64;
    for (c, o) in out.chunks_mut(CHUNK).enumerate() {
        chunk(ro, c * CHUNK, o);
    }
}
