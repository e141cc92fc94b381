//! Puts the live inputs in time order across their services before the processor sees them.
//!
//! The live loop drains the accel, GNSS and speed services one after the other and sorts what it
//! took. A sample published while a drain runs can land in the next drain although it is older
//! than what the drain just fed: an accel batch published after a GNSS fix the GNSS queue already
//! gave up. Fed as it comes, the processor would see that batch after the fix, which a
//! recording read offline never does, and the crossing's window could differ. So the other
//! streams' items are held until the leading stream (stream 0, the accelerations: a batch every
//! few milliseconds) has delivered something at least as new; the leader itself is never held,
//! so a report waits a batch at most, not a GNSS interval. A leader more than
//! [`SILENT_AFTER_NS`] behind the newest item is not waited for: a dead sensor node must not hold
//! GNSS and speed back.

/// How far (stream time) a stream may fall behind the newest before it is not waited for.
pub const SILENT_AFTER_NS: u64 = 1_000_000_000;

/// Items of `STREAMS` streams, released in time order.
pub struct Reorder<T, const STREAMS: usize> {
    /// (time, arrival number, item); the arrival number keeps equal times in arrival order.
    pending: Vec<(u64, u64, T)>,
    newest: [Option<u64>; STREAMS],
    arrivals: u64,
}

impl<T, const STREAMS: usize> Default for Reorder<T, STREAMS> {
    fn default() -> Self {
        Self {
            pending: Vec::new(),
            newest: [None; STREAMS],
            arrivals: 0,
        }
    }
}

impl<T, const STREAMS: usize> Reorder<T, STREAMS> {
    /// Holds `item` of stream `stream` (0-based, below `STREAMS`) stamped `t_ns`.
    pub fn push(&mut self, stream: usize, t_ns: u64, item: T) {
        if let Some(n) = self.newest.get_mut(stream) {
            *n = Some(n.map_or(t_ns, |n| n.max(t_ns)));
        }
        self.pending.push((t_ns, self.arrivals, item));
        self.arrivals += 1;
    }

    /// Items the leading stream has passed (all of them while it is silent), oldest first.
    pub fn ready(&mut self) -> Vec<T> {
        let Some(newest) = self.newest.iter().flatten().copied().max() else {
            return Vec::new();
        };
        let watermark = match self.newest.first().copied().flatten() {
            Some(leader) if leader.saturating_add(SILENT_AFTER_NS) >= newest => leader,
            _ => newest,
        };
        self.take(|t| t <= watermark)
    }

    /// Every held item, oldest first (the input stopped, or the loop ends).
    pub fn flush(&mut self) -> Vec<T> {
        self.take(|_| true)
    }

    /// Items held.
    pub fn len(&self) -> usize {
        self.pending.len()
    }

    /// Whether nothing is held.
    pub fn is_empty(&self) -> bool {
        self.pending.is_empty()
    }

    fn take(&mut self, due: impl Fn(u64) -> bool) -> Vec<T> {
        self.pending.sort_by_key(|&(t, k, _)| (t, k));
        let n = self.pending.partition_point(|&(t, _, _)| due(t));
        self.pending.drain(..n).map(|(_, _, item)| item).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_older_accel_batch_of_a_later_drain_still_comes_before_the_fix() {
        let mut r: Reorder<&str, 3> = Reorder::default();
        // Drain 1: accel to 10, then the GNSS fix at 30 (published after the accel batch at 20,
        // which the accel queue had already been drained past) and speed at 15.
        r.push(0, 10, "a10");
        r.push(1, 30, "g30");
        r.push(2, 15, "s15");
        assert_eq!(
            r.ready(),
            vec!["a10"],
            "the accelerations have only reached 10"
        );
        // Drain 2: the batch at 20 that missed drain 1, and more.
        r.push(0, 20, "a20");
        r.push(2, 35, "s35");
        r.push(0, 40, "a40");
        assert_eq!(r.ready(), vec!["s15", "a20", "g30", "s35", "a40"]);
        assert!(r.is_empty());
    }

    #[test]
    fn the_leader_is_never_held_and_equal_times_keep_arrival_order() {
        let mut r: Reorder<&str, 3> = Reorder::default();
        r.push(1, 5, "g5");
        r.push(0, 5, "a5");
        r.push(2, 5, "s5");
        r.push(0, 6, "a6");
        assert_eq!(r.ready(), vec!["g5", "a5", "s5", "a6"]);
        r.push(0, 7, "a7");
        assert_eq!(
            r.ready(),
            vec!["a7"],
            "GNSS and speed quiet: the accelerations go on"
        );
    }

    #[test]
    fn a_silent_leader_is_not_waited_for() {
        let mut r: Reorder<&str, 3> = Reorder::default();
        r.push(0, 0, "a0");
        r.push(1, 5, "g5");
        assert_eq!(r.ready(), vec!["a0"]);
        // The accelerations stop; GNSS and speed run on past the silence limit.
        r.push(2, SILENT_AFTER_NS + 10, "s-late");
        assert_eq!(r.ready(), vec!["g5", "s-late"]);
        assert_eq!(r.len(), 0);
        assert!(r.flush().is_empty());
    }

    #[test]
    fn nothing_is_released_before_any_stream_delivers() {
        let mut r: Reorder<u8, 2> = Reorder::default();
        assert!(r.ready().is_empty());
        assert!(r.flush().is_empty());
    }
}
