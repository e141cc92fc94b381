//! Is this status frame really from our node? A truck's own bus may carry another ECU's frames
//! on our status ids (0x310/0x311 are ordinary 11-bit ids), and decoded as ours they report
//! made-up temperatures and error bits. A status is taken only when it is plausible for one of
//! our nodes: reserved error bits clear, values inside what the sensor can report, a sample
//! rate that matches the rate the node's samples arrive at, the same firmware, rate and range
//! as the status taken before (unless the node says it reset), and not sooner than half the
//! DBC's cycle time after the previous one. A status from a node that has sent no sample is
//! held until the node's first sample, and a node that keeps sending status without samples
//! is reported as a conflict.

use driveby_wire::can::{NodeErrorFlags, NodeStatus};

use crate::health::StatusConflict;

/// Error bits the DBC leaves reserved (bits 5 to 7): our firmware sends them as 0.
const RESERVED_FLAGS: u8 = 0b1110_0000;
/// Die temperatures the node's sensor can report, °C.
const TEMPERATURE_C: (f64, f64) = (-40.0, 125.0);
/// The reported sample rate may differ from the measured one by this fraction.
const RATE_TOLERANCE: f64 = 0.2;

/// Per-node state of the check.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StatusGuard {
    accepted: Option<NodeStatus>,
    accepted_at_ns: Option<u64>,
    /// A status that arrived before the node's first sample, with its run-clock time and id.
    pub pending: Option<(NodeStatus, u64, u32)>,
}

impl StatusGuard {
    /// Checks `s`, arriving at run-clock time `now_ns` from a node whose samples arrive at
    /// `measured_rate_hz`; `min_interval_ns` is half the DBC cycle time. Takes it if it passes.
    pub fn check(
        &mut self,
        s: &NodeStatus,
        measured_rate_hz: f64,
        now_ns: u64,
        min_interval_ns: u64,
    ) -> Result<(), StatusConflict> {
        plausible(s, measured_rate_hz)?;
        if let Some(prev) = &self.accepted
            && !s.error_flags.has(NodeErrorFlags::RESET)
        {
            if prev.firmware != s.firmware {
                return Err(StatusConflict::Changed("firmware version"));
            }
            if prev.sample_rate_hz != s.sample_rate_hz {
                return Err(StatusConflict::Changed("sample rate"));
            }
            if prev.range_mps2 != s.range_mps2 {
                return Err(StatusConflict::Changed("range"));
            }
        }
        if let Some(t) = self.accepted_at_ns
            && now_ns.saturating_sub(t) < min_interval_ns
        {
            return Err(StatusConflict::TooFrequent);
        }
        self.accepted = Some(*s);
        self.accepted_at_ns = Some(now_ns);
        Ok(())
    }
}

fn plausible(s: &NodeStatus, measured_rate_hz: f64) -> Result<(), StatusConflict> {
    if s.error_flags.0 & RESERVED_FLAGS != 0 {
        return Err(StatusConflict::ReservedBits(s.error_flags.0));
    }
    let (t_min, t_max) = TEMPERATURE_C;
    if !(t_min..=t_max).contains(&s.temperature_c) {
        return Err(StatusConflict::Implausible("temperature"));
    }
    if s.range_mps2.is_nan() || s.range_mps2 <= 0.0 {
        return Err(StatusConflict::Implausible("range"));
    }
    let rate_ok = s.sample_rate_hz > 0.0
        && (s.sample_rate_hz - measured_rate_hz).abs() <= RATE_TOLERANCE * measured_rate_hz;
    if !rate_ok {
        return Err(StatusConflict::Implausible("sample rate"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use driveby_wire::can::FirmwareVersion;

    fn ours() -> NodeStatus {
        NodeStatus {
            node: 1,
            sample_rate_hz: 1000.0,
            range_mps2: 32.0,
            temperature_c: 25.0,
            error_flags: NodeErrorFlags(0),
            firmware: FirmwareVersion {
                major: 1,
                minor: 0,
                patch: 0,
            },
        }
    }

    #[test]
    fn takes_our_status_and_refuses_a_stranger() {
        let mut g = StatusGuard::default();
        let s = 1_000_000_000;
        assert_eq!(g.check(&ours(), 1000.3, 0, s / 2), Ok(()));
        let flags = NodeStatus {
            error_flags: NodeErrorFlags(221),
            ..ours()
        };
        assert_eq!(
            g.check(&flags, 1000.0, s, s / 2),
            Err(StatusConflict::ReservedBits(221))
        );
        let rate = NodeStatus {
            sample_rate_hz: 50.0,
            ..ours()
        };
        assert!(matches!(
            g.check(&rate, 1000.0, s, s / 2),
            Err(StatusConflict::Implausible(_))
        ));
        let fw = NodeStatus {
            firmware: FirmwareVersion {
                major: 3,
                minor: 1,
                patch: 4,
            },
            ..ours()
        };
        assert_eq!(
            g.check(&fw, 1000.0, s, s / 2),
            Err(StatusConflict::Changed("firmware version"))
        );
        assert_eq!(
            g.check(&ours(), 1000.0, s / 10, s / 2),
            Err(StatusConflict::TooFrequent)
        );
        assert_eq!(g.check(&ours(), 1000.0, s, s / 2), Ok(()));
        // After a reset the node may come back with new firmware.
        let reset = NodeStatus {
            error_flags: NodeErrorFlags(NodeErrorFlags::RESET),
            ..fw
        };
        assert_eq!(g.check(&reset, 1000.0, 2 * s, s / 2), Ok(()));
    }
}
