//! The public reference VP-STO's benchmark problem (issue 3), shared by the test and the
//! benchmark that compare against it: a 5-DoF point robot from q0 = 0 to qT = 1 (all
//! joints) with zero boundary velocities, velocity limits [1, 1, 1, 0.8, 0.8], acceleration
//! limits [4, 4, 4, 6, 6], an axis-aligned box obstacle centred at 0.5 (every joint) with
//! half-extent 0.25, 8 free via-points, K = 100.

use super::{Rollouts, ViaPointSpace};

/// The problem's search space (N = 10 knots incl. start and goal, K = 100 phases).
pub fn space() -> ViaPointSpace {
    ViaPointSpace::new(&[0.0; 5], &[1.0; 5], &[1.0, 1.0, 1.0, 0.8, 0.8], &[4.0, 4.0, 4.0, 6.0, 6.0], 10, 100)
}

/// The reference's cost of candidate `c`: `T + 1000·(points inside the box)/K +
/// 1000·(limit violations)/(D·K)`.
#[inline]
pub fn cost(space: &ViaPointSpace, ro: &Rollouts, c: usize) -> f64 {
    let (t, viol) = ro.duration_and_violations(c, &space.v_max, &space.a_max);
    let k_pts = ro.n_phases();
    // Branch-free over the five joints (`&`, not `&&`: which joint leaves the box first is
    // unpredictable), unrolled by the fixed size.
    let inside: usize = ro
        .phases(c)
        .map(|p| {
            let q: &[f64; 5] = p.try_into().expect("five joints");
            usize::from(q.iter().fold(true, |a, q| a & ((q - 0.5).abs() < 0.25)))
        })
        .sum();
    t + 1000.0 * inside as f64 / k_pts as f64 + 1000.0 * viol as f64 / (5 * k_pts) as f64
}
