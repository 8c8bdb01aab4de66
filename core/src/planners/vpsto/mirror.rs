//! The public reference VP-STO's benchmark problem, shared by the test and the
//! benchmark that compare against it: a 5-DoF point robot from q0 = 0 to qT = 1 (all
//! joints) with zero boundary velocities, velocity limits [1, 1, 1, 0.8, 0.8], acceleration
//! limits [4, 4, 4, 6, 6], an axis-aligned box obstacle centred at 0.5 (every joint) with
//! half-extent 0.25, 8 free via-points, K = 100.

use super::{Rollouts, ViaPointSpace};

/// The problem's search space (N = 10 knots incl. start and goal, K = 100 phases).
pub fn space() -> ViaPointSpace {
    ViaPointSpace::new(&[0.0; 5], &[1.0; 5], &[1.0, 1.0, 1.0, 0.8, 0.8], &[4.0, 4.0, 4.0, 6.0, 6.0], 10, 100)
}

/// The box: centre 0.5 and half-extent 0.25 in every joint.
const CENTER: [f64; 5] = [0.5; 5];
const HALF: [f64; 5] = [0.25; 5];

/// The reference's cost of candidate `c`: `T + 1000·(points inside the box)/K +
/// 1000·(limit violations)/(D·K)`.
pub fn cost(space: &ViaPointSpace, ro: &Rollouts, c: usize) -> f64 {
    let inside = ro
        .phases(c)
        .filter(|p| p.clone().zip(CENTER.iter().zip(&HALF)).all(|(q, (c, h))| (q - c).abs() < *h))
        .count();
    combine(space, ro, c, inside as f64)
}

/// The problem's search space whose rollouts count the phases inside the box in the same
/// pass as the positions, keeping none ([`ViaPointSpace::counting_box`]): what the
/// benchmark searches with [`cost_batch`]; the same results, bit for bit, as [`space`].
pub fn counting_space() -> ViaPointSpace {
    space().counting_box(&CENTER, &HALF)
}

/// [`cost`] of every candidate of `ro` into `out`: the box test runs over all candidates
/// at once ([`Rollouts::count_inside_box`], or the counts of a [`counting_space`]'s
/// rollout); the same values as [`cost`], bit for bit.
pub fn cost_batch(space: &ViaPointSpace, ro: &Rollouts, out: &mut [f64]) {
    match ro.box_counts() {
        Some(counts) => {
            assert_eq!(space.counted_box(), Some((&CENTER[..], &HALF[..])), "the mirror's box");
            out.copy_from_slice(counts);
        }
        None => ro.count_inside_box(&CENTER, &HALF, out),
    }
    for (c, v) in out.iter_mut().enumerate() {
        *v = combine(space, ro, c, *v);
    }
}

#[inline]
fn combine(space: &ViaPointSpace, ro: &Rollouts, c: usize, inside: f64) -> f64 {
    let (t, viol) = ro.duration_and_violations(c, &space.v_max, &space.a_max);
    let k_pts = ro.n_phases();
    t + 1000.0 * inside / k_pts as f64 + 1000.0 * viol as f64 / (5 * k_pts) as f64
}
