//! Which J1939 sender the vehicle speed comes from. Several ECUs of a truck send CCVS1 (engine,
//! brakes, tachograph, a trailer's EBS), each from its own source address, and two of them
//! averaged or interleaved are no speed at all. The selector publishes one sender at a time:
//! the highest-ranked listed sender heard recently, kept until it falls silent. Every other
//! sender's frames are counted and dropped.

/// Most source addresses a priority list holds.
pub const MAX_SPEED_SOURCES: usize = 16;

/// J1939 source addresses allowed to give the vehicle speed, best first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SpeedPriority {
    addrs: [u8; MAX_SPEED_SOURCES],
    len: u8,
}

impl SpeedPriority {
    /// Engine #1 (0x00), then the brake system controller (0x0B), then the tachograph (0xEE).
    pub const DEFAULT_ADDRESSES: [u8; 3] = [0x00, 0x0B, 0xEE];

    /// A list of 1 to [`MAX_SPEED_SOURCES`] distinct addresses; `None` otherwise.
    pub fn new(addrs: &[u8]) -> Option<Self> {
        if addrs.is_empty() || addrs.len() > MAX_SPEED_SOURCES {
            return None;
        }
        if addrs
            .iter()
            .enumerate()
            .any(|(i, a)| addrs[..i].contains(a))
        {
            return None;
        }
        let mut buf = [0u8; MAX_SPEED_SOURCES];
        buf[..addrs.len()].copy_from_slice(addrs);
        Some(Self {
            addrs: buf,
            len: addrs.len() as u8,
        })
    }

    /// The addresses, best first.
    pub fn addresses(&self) -> &[u8] {
        &self.addrs[..usize::from(self.len)]
    }

    /// Position of `sa` in the list.
    pub fn rank(&self, sa: u8) -> Option<usize> {
        self.addresses().iter().position(|&a| a == sa)
    }
}

impl Default for SpeedPriority {
    fn default() -> Self {
        let d = Self::DEFAULT_ADDRESSES;
        let mut addrs = [0u8; MAX_SPEED_SOURCES];
        addrs[..d.len()].copy_from_slice(&d);
        Self {
            addrs,
            len: d.len() as u8,
        }
    }
}

/// What to do with one speed frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpeedDecision {
    /// Publish it: it is from the chosen sender.
    Use,
    /// Publish it: its sender is chosen from now on (`from` was chosen before, if any).
    Switched {
        /// The previous sender.
        from: Option<u8>,
        /// The new sender.
        to: u8,
    },
    /// Drop it: another sender is chosen, or it is not on the list, or it carries no speed.
    Ignore,
}

/// Chooses one sender among those on the list.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedSelector {
    priority: SpeedPriority,
    silent_after_ns: u64,
    chosen: Option<u8>,
    /// Run-clock time each listed sender last gave a speed, by rank.
    seen: [Option<u64>; MAX_SPEED_SOURCES],
}

impl SpeedSelector {
    /// A selector over `priority`; a sender with no speed for `silent_after_ns` is silent.
    pub fn new(priority: SpeedPriority, silent_after_ns: u64) -> Self {
        Self {
            priority,
            silent_after_ns,
            chosen: None,
            seen: [None; MAX_SPEED_SOURCES],
        }
    }

    /// The sender in use.
    pub fn chosen(&self) -> Option<u8> {
        self.chosen
    }

    fn alive(&self, rank: usize, now_ns: u64) -> bool {
        self.seen[rank].is_some_and(|t| now_ns.saturating_sub(t) <= self.silent_after_ns)
    }

    /// A frame from `sa` at run-clock time `now_ns`; `available` is false for "not available".
    pub fn offer(&mut self, sa: u8, available: bool, now_ns: u64) -> SpeedDecision {
        let Some(rank) = self.priority.rank(sa) else {
            return SpeedDecision::Ignore;
        };
        if !available {
            return SpeedDecision::Ignore;
        }
        if self.chosen == Some(sa) {
            self.seen[rank] = Some(now_ns);
            return SpeedDecision::Use;
        }
        let chosen_alive = self
            .chosen
            .and_then(|c| self.priority.rank(c))
            .is_some_and(|r| self.alive(r, now_ns));
        self.seen[rank] = Some(now_ns);
        if chosen_alive {
            return SpeedDecision::Ignore;
        }
        // The chosen sender is silent (or none was chosen): take the best one alive now.
        let best = (0..usize::from(self.priority.len)).find(|&r| self.alive(r, now_ns));
        if best != Some(rank) {
            return SpeedDecision::Ignore;
        }
        let from = self.chosen.replace(sa);
        SpeedDecision::Switched { from, to: sa }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn keeps_one_sender_until_it_falls_silent() {
        let p = SpeedPriority::new(&[0x00, 0x0B]).expect("valid list");
        let mut s = SpeedSelector::new(p, 500 * MS);
        // The brakes are heard first and chosen; the engine joining does not take over.
        assert_eq!(
            s.offer(0x0B, true, 0),
            SpeedDecision::Switched {
                from: None,
                to: 0x0B
            }
        );
        assert_eq!(s.offer(0x00, true, 10 * MS), SpeedDecision::Ignore);
        assert_eq!(s.offer(0x0B, true, 100 * MS), SpeedDecision::Use);
        assert_eq!(
            s.offer(0xEE, true, 110 * MS),
            SpeedDecision::Ignore,
            "not listed"
        );
        assert_eq!(s.offer(0x0B, false, 150 * MS), SpeedDecision::Ignore);
        // The brakes fall silent: the engine, alive, takes over.
        assert_eq!(s.offer(0x00, true, 400 * MS), SpeedDecision::Ignore);
        assert_eq!(
            s.offer(0x00, true, 700 * MS),
            SpeedDecision::Switched {
                from: Some(0x0B),
                to: 0x00
            }
        );
        assert_eq!(s.offer(0x0B, true, 710 * MS), SpeedDecision::Ignore);
        assert_eq!(s.chosen(), Some(0x00));
    }

    #[test]
    fn a_priority_list_is_short_and_distinct() {
        assert!(SpeedPriority::new(&[]).is_none());
        assert!(SpeedPriority::new(&[1, 2, 1]).is_none());
        assert!(SpeedPriority::new(&[0; 17]).is_none());
        assert_eq!(SpeedPriority::default().addresses(), &[0x00, 0x0B, 0xEE]);
    }
}
