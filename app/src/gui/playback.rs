//! One timeline for every shown trajectory: play, pause, scrub, speed, loop.

/// Playback state; `time` is the trajectory time shown, s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timeline {
    pub time: f64,
    pub playing: bool,
    /// Playback speed, trajectory seconds per wall second.
    pub speed: f64,
    /// Start over at the end instead of stopping.
    pub looping: bool,
}

impl Default for Timeline {
    fn default() -> Self {
        Timeline { time: 0.0, playing: false, speed: 1.0, looping: true }
    }
}

/// Playback speeds offered.
pub const SPEEDS: [f64; 5] = [0.25, 0.5, 1.0, 2.0, 4.0];

impl Timeline {
    /// Advance by `dt` wall seconds on a timeline ending at `end` s; returns whether the
    /// time changed.
    pub fn advance(&mut self, dt: f64, end: f64) -> bool {
        if !self.playing || end <= 0.0 {
            return false;
        }
        let before = self.time;
        self.time += dt.max(0.0) * self.speed;
        if self.time >= end {
            if self.looping {
                self.time %= end;
            } else {
                self.time = end;
                self.playing = false;
            }
        }
        self.time != before
    }

    /// Back to the start, playing (a new result arrived).
    pub fn restart(&mut self) {
        self.time = 0.0;
        self.playing = true;
    }

    /// Jump to `t`, kept inside `[0, end]`.
    pub fn scrub(&mut self, t: f64, end: f64) {
        self.time = t.clamp(0.0, end.max(0.0));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loops_or_stops_at_the_end() {
        let mut t = Timeline { playing: true, speed: 2.0, ..Timeline::default() };
        assert!(t.advance(1.0, 5.0));
        assert_eq!(t.time, 2.0);
        t.advance(2.0, 5.0); // 6 s → wraps to 1 s
        assert!((t.time - 1.0).abs() < 1e-12 && t.playing);
        t.looping = false;
        t.advance(10.0, 5.0);
        assert_eq!((t.time, t.playing), (5.0, false));
        assert!(!t.advance(1.0, 5.0), "paused: time stays");
    }
}
