//! The run's monotonic clock: what health intervals and node silence are measured on.
//!
//! A live source gives it the host's monotonic time. A replayed source has only the frames'
//! own times, so the clock follows them step by step, frame to frame rather than to the
//! largest time seen: a step forward of more than `max_step_ns` or back by more than
//! `max_back_ns` is a time jump. The clock does not move on a jump, it is counted, and the next
//! step is measured from the frame after the jump. One frame from the future therefore costs
//! two jumps and no silence, and a wall clock stepped back costs one jump.

/// A step of the frames' time the clock ignored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimeJump {
    /// Frame time before the jump, ns.
    pub from_ns: u64,
    /// Frame time after it, ns.
    pub to_ns: u64,
}

impl TimeJump {
    /// The step, ns (negative backwards).
    pub fn step_ns(&self) -> i128 {
        i128::from(self.to_ns) - i128::from(self.from_ns)
    }
}

/// The clock's limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunClockConfig {
    /// Largest forward step between two frames the clock follows, ns.
    pub max_step_ns: u64,
    /// Largest backward step that is only reordering (the clock stays), ns.
    pub max_back_ns: u64,
}

impl Default for RunClockConfig {
    fn default() -> Self {
        Self {
            max_step_ns: 10_000_000_000,
            max_back_ns: 100_000_000,
        }
    }
}

/// A clock that never runs backwards and ignores jumps of the data's time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunClock {
    cfg: RunClockConfig,
    now_ns: Option<u64>,
    last_data_ns: Option<u64>,
    host: bool,
    jumps: u64,
}

impl RunClock {
    /// A clock that has seen nothing yet.
    pub fn new(cfg: RunClockConfig) -> Self {
        Self {
            cfg,
            now_ns: None,
            last_data_ns: None,
            host: false,
            jumps: 0,
        }
    }

    /// The clock's time, ns (starts at the first time it was given); `None` before that.
    pub fn now_ns(&self) -> Option<u64> {
        self.now_ns
    }

    /// Time jumps ignored so far.
    pub fn jumps(&self) -> u64 {
        self.jumps
    }

    /// From now on the clock is the host's monotonic time; frame times no longer move it.
    pub fn host(&mut self, mono_ns: u64) {
        self.host = true;
        self.now_ns = Some(self.now_ns.map_or(mono_ns, |n| n.max(mono_ns)));
    }

    /// Follows a frame's time; returns the jump if this step is one.
    pub fn follow(&mut self, t_ns: u64) -> Option<TimeJump> {
        let prev = self.last_data_ns.replace(t_ns);
        let Some(prev) = prev else {
            if !self.host {
                self.now_ns.get_or_insert(t_ns);
            }
            return None;
        };
        let forward = t_ns >= prev && t_ns - prev <= self.cfg.max_step_ns;
        let reorder = t_ns < prev && prev - t_ns <= self.cfg.max_back_ns;
        if forward {
            if !self.host {
                self.now_ns = self.now_ns.map(|n| n.saturating_add(t_ns - prev));
            }
            None
        } else if reorder {
            // Keep the later time as the reference so reordering never moves the clock twice.
            self.last_data_ns = Some(prev);
            None
        } else {
            self.jumps += 1;
            Some(TimeJump {
                from_ns: prev,
                to_ns: t_ns,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    #[test]
    fn follows_steps_and_ignores_jumps() {
        let mut c = RunClock::new(RunClockConfig::default());
        let t0 = 10_000 * S;
        assert_eq!(c.follow(t0), None);
        assert_eq!(c.follow(t0 + S), None);
        // One frame a year ahead, then back to normal: two jumps, the clock does not move.
        let year = 365 * 86_400 * S;
        assert!(c.follow(t0 + S + year).is_some());
        assert!(c.follow(t0 + 2 * S).is_some());
        assert_eq!(c.now_ns(), Some(t0 + S));
        assert_eq!(c.follow(t0 + 3 * S), None);
        assert_eq!(c.now_ns(), Some(t0 + 2 * S));
        // The wall clock steps back an hour: one jump, then the clock runs on from there.
        let back = t0 - 3600 * S;
        assert!(c.follow(back + 3 * S).is_some());
        assert_eq!(c.follow(back + 4 * S), None);
        assert_eq!(c.now_ns(), Some(t0 + 3 * S));
        // Reordering within 100 ms is not a jump and does not move the clock.
        assert_eq!(c.follow(back + 4 * S - S / 20), None);
        assert_eq!(c.follow(back + 4 * S + S / 10), None);
        assert_eq!(c.now_ns(), Some(t0 + 3 * S + S / 10));
        assert_eq!(c.jumps(), 3);
    }

    #[test]
    fn host_time_wins_over_frame_times() {
        let mut c = RunClock::new(RunClockConfig::default());
        c.host(5 * S);
        assert_eq!(c.follow(1_000 * S), None);
        assert!(c.follow(S).is_some(), "a jump is still reported");
        assert_eq!(c.now_ns(), Some(5 * S));
        c.host(4 * S);
        assert_eq!(c.now_ns(), Some(5 * S), "never backwards");
        c.host(6 * S);
        assert_eq!(c.now_ns(), Some(6 * S));
    }
}
