//! A trajectory of all 7 joints sampled at a fixed step: what every planner returns and
//! what validation, metrics and the renderer read.

use crate::model::{ActuatedVector, JointVector};

/// A trajectory of all 7 joints sampled at a fixed step from `t = 0`.
///
/// Between samples the motion is taken as constant-acceleration (exactly what the
/// discrete dynamics (4.10) assume), so [`Trajectory::sample`] is exact for iLQR output
/// and accurate to O(dt²) for densely sampled splines.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// Sampling step, s.
    pub dt: f64,
    /// Joint positions per sample, natural order (rad, m).
    pub q: Vec<JointVector>,
    /// Joint velocities per sample (rad/s, m/s).
    pub qd: Vec<JointVector>,
    /// Controls u = accelerations of q1, q2, q3, q4, q7 per step (rad/s², m/s²), one fewer
    /// than samples; `None` for planners that do not output controls (VP-STO).
    pub u: Option<Vec<ActuatedVector>>,
}

impl Trajectory {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.q.len()
    }

    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }

    /// Duration, s (time of the last sample).
    pub fn duration(&self) -> f64 {
        self.len().saturating_sub(1) as f64 * self.dt
    }

    /// Sample times, s.
    pub fn times(&self) -> Vec<f64> {
        (0..self.len()).map(|k| k as f64 * self.dt).collect()
    }

    /// Position and velocity at time `t` (clamped to the trajectory), constant
    /// acceleration between samples.
    pub fn sample(&self, t: f64) -> (JointVector, JointVector) {
        assert!(!self.is_empty(), "sampling an empty trajectory");
        let last = self.len() - 1;
        let s = (t / self.dt).clamp(0.0, last as f64);
        if last == 0 || s >= last as f64 {
            return (self.q[last], self.qd[last]);
        }
        let k = s.floor() as usize;
        self.sample_in(k, (s - k as f64) * self.dt)
    }

    /// Position and velocity `tau` s into the interval from sample `k` to `k + 1`
    /// (`0 <= tau <= dt`), constant acceleration: what [`Self::sample`] interpolates.
    pub fn sample_in(&self, k: usize, tau: f64) -> (JointVector, JointVector) {
        let a = (self.qd[k + 1] - self.qd[k]) / self.dt;
        (self.q[k] + self.qd[k] * tau + a * (0.5 * tau * tau), self.qd[k] + a * tau)
    }

    /// Normalised grapple energy at the last sample (0 = at rest, 1 = at rest 90° off
    /// equilibrium; 0 for an empty trajectory).
    pub fn final_energy(&self, model: &crate::Model) -> f64 {
        match (self.q.last(), self.qd.last()) {
            (Some(q), Some(qd)) => {
                crate::dynamics::grapple_energy(model, &mut crate::Data::new(model), q, qd).normalized
            }
            _ => 0.0,
        }
    }

    /// Acceleration on the interval starting at sample `k`.
    pub fn acceleration(&self, k: usize) -> JointVector {
        (self.qd[k + 1] - self.qd[k]) / self.dt
    }
}
