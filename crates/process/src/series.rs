//! Bounded ring buffers of the streams (axle sample batches, speed samples) and the uniform
//! series cut out of them for one crossing window. Live and offline paths share them, so both
//! see exactly the same windows.
//!
//! Both are bounded in memory whatever the input says: a batch whose rate is not a sane
//! accelerometer rate, or contradicts the rate of the batches already held, is refused (and
//! counted, with the reason), and a gap-filled series never grows past the buffer's sample
//! budget. A forged rate or time stamp costs the crossing it lands in, not the process.

use std::collections::VecDeque;

/// Highest sample rate accepted, Hz: far above any axle accelerometer (ours run at 1 kHz).
pub const MAX_RATE_HZ: f64 = 50_000.0;

/// Relative difference between a batch's rate and the held batches' rate that counts as a
/// contradiction (clock-model estimates of one node differ by far less).
pub const RATE_TOLERANCE: f64 = 0.01;

/// Why a batch was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BatchRefused {
    /// The rate is not finite, not positive, or above [`MAX_RATE_HZ`].
    #[error(
        "batch at {t_ns} ns: sample rate {rate_hz} Hz is not a usable rate (0 to {MAX_RATE_HZ} Hz)"
    )]
    BadRate {
        /// Batch time, ns.
        t_ns: u64,
        /// The rate it claimed, Hz.
        rate_hz: f64,
    },
    /// The rate contradicts that of the batches already held.
    #[error(
        "batch at {t_ns} ns: sample rate {rate_hz} Hz contradicts the stream's {stream_rate_hz} Hz"
    )]
    RateMismatch {
        /// Batch time, ns.
        t_ns: u64,
        /// The rate it claimed, Hz.
        rate_hz: f64,
        /// The rate of the held batches, Hz.
        stream_rate_hz: f64,
    },
    /// The batch alone exceeds the sample budget.
    #[error("batch at {t_ns} ns: {samples} samples exceed the buffer's budget of {budget}")]
    TooLarge {
        /// Batch time, ns.
        t_ns: u64,
        /// Samples in it.
        samples: usize,
        /// The budget.
        budget: usize,
    },
}

/// One batch of consecutive samples from one axle.
#[derive(Debug, Clone, PartialEq)]
struct Batch {
    t_ns: u64,
    rate_hz: f64,
    samples_mps2: Vec<f64>,
}

impl Batch {
    fn sample_t_ns(&self, i: usize) -> u64 {
        self.t_ns + (i as f64 * 1e9 / self.rate_hz).round() as u64
    }

    fn end_ns(&self) -> u64 {
        self.sample_t_ns(self.samples_mps2.len())
    }
}

/// A uniformly sampled stretch of one axle's signal; gaps are filled linearly and counted.
#[derive(Debug, Clone, PartialEq)]
pub struct AxleSeries {
    /// Time of the first sample, ns.
    pub t0_ns: u64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Samples on the grid `t0_ns + k * 1e9 / rate_hz`, m/s².
    pub samples_mps2: Vec<f64>,
    /// Samples that were missing and filled by linear interpolation.
    pub missing: usize,
    /// Longest filled gap, s.
    pub longest_gap_s: f64,
}

impl AxleSeries {
    /// Time just after the last sample, ns.
    pub fn end_ns(&self) -> u64 {
        self.t0_ns + (self.samples_mps2.len() as f64 * 1e9 / self.rate_hz).round() as u64
    }
}

/// The recent samples of one axle, at most `keep_ns` of stream time.
#[derive(Debug, Clone)]
pub struct AxleBuffer {
    batches: VecDeque<Batch>,
    keep_ns: u64,
    /// Most samples a series cut from this buffer may hold, gaps included.
    sample_budget: usize,
    /// Batches dropped because they went back in time.
    pub out_of_order: u64,
    /// Batches refused (bad or contradicting rate, too large).
    pub refused: u64,
    /// Why the last batch was refused.
    pub last_refusal: Option<BatchRefused>,
    /// Series cut short at the sample budget.
    pub clamped: u64,
}

impl AxleBuffer {
    /// A buffer keeping `keep_s` seconds, with the sample budget of `keep_s` at
    /// [`MAX_RATE_HZ`].
    pub fn new(keep_s: f64) -> Self {
        let budget = (keep_s.max(0.0) * MAX_RATE_HZ).ceil();
        Self::with_sample_budget(keep_s, budget.min(usize::MAX as f64) as usize)
    }

    /// A buffer keeping `keep_s` seconds whose series hold at most `sample_budget` samples.
    pub fn with_sample_budget(keep_s: f64, sample_budget: usize) -> Self {
        Self {
            batches: VecDeque::new(),
            keep_ns: (keep_s * 1e9) as u64,
            sample_budget,
            out_of_order: 0,
            refused: 0,
            last_refusal: None,
            clamped: 0,
        }
    }

    /// Appends a batch as [`try_push`](Self::try_push) does; a refusal is counted in
    /// `refused` and kept in `last_refusal`.
    pub fn push(&mut self, t_ns: u64, rate_hz: f64, samples_mps2: &[f64]) {
        if let Err(e) = self.try_push(t_ns, rate_hz, samples_mps2) {
            self.refused += 1;
            self.last_refusal = Some(e);
        }
    }

    /// Appends a batch; batches starting before the end of the previous one are dropped (and
    /// counted in `out_of_order`). A rate that is unusable or contradicts the held batches',
    /// or a batch larger than the sample budget, is refused; what was held stays.
    pub fn try_push(
        &mut self,
        t_ns: u64,
        rate_hz: f64,
        samples_mps2: &[f64],
    ) -> Result<(), BatchRefused> {
        if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= MAX_RATE_HZ) {
            return Err(BatchRefused::BadRate { t_ns, rate_hz });
        }
        if samples_mps2.len() > self.sample_budget {
            return Err(BatchRefused::TooLarge {
                t_ns,
                samples: samples_mps2.len(),
                budget: self.sample_budget,
            });
        }
        if samples_mps2.is_empty() {
            return Ok(());
        }
        if let Some(last) = self.batches.back() {
            if (rate_hz - last.rate_hz).abs() > RATE_TOLERANCE * last.rate_hz {
                return Err(BatchRefused::RateMismatch {
                    t_ns,
                    rate_hz,
                    stream_rate_hz: last.rate_hz,
                });
            }
            // Allow half a sample of clock jitter.
            let tolerance_ns = (0.5e9 / rate_hz) as u64;
            if t_ns.saturating_add(tolerance_ns) < last.end_ns() {
                self.out_of_order += 1;
                return Ok(());
            }
        }
        self.batches.push_back(Batch {
            t_ns,
            rate_hz,
            samples_mps2: samples_mps2.to_vec(),
        });
        let newest = self.end_ns().unwrap_or(t_ns);
        while let Some(first) = self.batches.front() {
            if first.end_ns().saturating_add(self.keep_ns) < newest {
                self.batches.pop_front();
            } else {
                break;
            }
        }
        Ok(())
    }

    /// Time just after the newest sample, ns.
    pub fn end_ns(&self) -> Option<u64> {
        self.batches.back().map(Batch::end_ns)
    }

    /// Time of the oldest sample held, ns.
    pub fn start_ns(&self) -> Option<u64> {
        self.batches.front().map(|b| b.t_ns)
    }

    /// Drops everything (after a restart of the stream).
    pub fn clear(&mut self) {
        self.batches.clear();
    }

    /// The samples with times in `[from_ns, to_ns)` on a uniform grid starting at the first
    /// sample at or after `from_ns`; `None` if there is none. The series stops at the sample
    /// budget (counted in `clamped`), gaps included.
    pub fn extract(&mut self, from_ns: u64, to_ns: u64) -> Option<AxleSeries> {
        let mut out: Option<AxleSeries> = None;
        let budget = self.sample_budget;
        'batches: for b in &self.batches {
            if b.end_ns() <= from_ns || b.t_ns >= to_ns {
                continue;
            }
            for (i, &v) in b.samples_mps2.iter().enumerate() {
                let t = b.sample_t_ns(i);
                if t < from_ns || t >= to_ns {
                    continue;
                }
                let s = out.get_or_insert_with(|| AxleSeries {
                    t0_ns: t,
                    rate_hz: b.rate_hz,
                    samples_mps2: Vec::new(),
                    missing: 0,
                    longest_gap_s: 0.0,
                });
                let k = ((t - s.t0_ns) as f64 * s.rate_hz / 1e9).round();
                if k >= budget as f64 {
                    self.clamped += 1;
                    break 'batches;
                }
                let k = k as usize;
                let n = s.samples_mps2.len();
                if k < n {
                    continue;
                }
                if k > n {
                    let last = s.samples_mps2.last().copied().unwrap_or(v);
                    let gap = k - n;
                    for j in 1..=gap {
                        let w = j as f64 / (gap + 1) as f64;
                        s.samples_mps2.push(last + w * (v - last));
                    }
                    s.missing += gap;
                    s.longest_gap_s = s.longest_gap_s.max(gap as f64 / s.rate_hz);
                }
                s.samples_mps2.push(v);
            }
        }
        out
    }
}

/// The recent vehicle speed samples.
#[derive(Debug, Clone)]
pub struct SpeedTrack {
    samples: VecDeque<(u64, f64)>,
    keep_ns: u64,
}

impl SpeedTrack {
    /// A track keeping `keep_s` seconds.
    pub fn new(keep_s: f64) -> Self {
        Self {
            samples: VecDeque::new(),
            keep_ns: (keep_s * 1e9) as u64,
        }
    }

    /// Appends a sample; non-finite, negative or out-of-order samples are ignored.
    pub fn push(&mut self, t_ns: u64, speed_mps: f64) {
        if !(speed_mps.is_finite() && speed_mps >= 0.0) {
            return;
        }
        if self.samples.back().is_some_and(|&(t, _)| t_ns <= t) {
            return;
        }
        self.samples.push_back((t_ns, speed_mps));
        while self
            .samples
            .front()
            .is_some_and(|&(t, _)| t + self.keep_ns < t_ns)
        {
            self.samples.pop_front();
        }
    }

    /// Time of the newest sample, ns.
    pub fn end_ns(&self) -> Option<u64> {
        self.samples.back().map(|&(t, _)| t)
    }

    /// Drops everything.
    pub fn clear(&mut self) {
        self.samples.clear();
    }

    /// The samples in `[from_ns, to_ns]` plus one on either side where available.
    pub fn window(&self, from_ns: u64, to_ns: u64) -> Vec<(u64, f64)> {
        let first = self
            .samples
            .iter()
            .rposition(|&(t, _)| t <= from_ns)
            .unwrap_or(0);
        let mut out = Vec::new();
        for &(t, v) in self.samples.iter().skip(first) {
            out.push((t, v));
            if t >= to_ns {
                break;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_are_filled_and_counted() {
        let mut b = AxleBuffer::new(10.0);
        b.push(0, 1000.0, &[0.0, 1.0, 2.0]);
        // Samples 3 and 4 lost.
        b.push(5_000_000, 1000.0, &[5.0, 6.0]);
        let s = b.extract(0, u64::MAX).expect("samples");
        assert_eq!(s.samples_mps2, vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(s.missing, 2);
        assert!((s.longest_gap_s - 0.002).abs() < 1e-12);
        let w = b.extract(2_000_000, 6_000_000).expect("window");
        assert_eq!((w.t0_ns, w.samples_mps2.len()), (2_000_000, 4));
    }

    #[test]
    fn a_forged_or_contradicting_rate_is_refused_and_what_was_held_stays() {
        let mut b = AxleBuffer::new(10.0);
        // A first batch claiming a GHz rate would make every later gap a billion samples.
        b.push(0, 1e9, &[1.0]);
        assert!(matches!(
            b.last_refusal,
            Some(BatchRefused::BadRate { rate_hz, .. }) if rate_hz == 1e9
        ));
        b.push(0, 1000.0, &[0.0, 1.0]);
        let e = b
            .try_push(2_000_000, 2000.0, &[2.0])
            .expect_err("contradicts 1 kHz");
        assert_eq!(
            e.to_string(),
            "batch at 2000000 ns: sample rate 2000 Hz contradicts the stream's 1000 Hz"
        );
        for bad in [f64::NAN, -1.0, 0.0, f64::INFINITY] {
            assert!(b.try_push(2_000_000, bad, &[2.0]).is_err(), "{bad}");
        }
        b.push(2_000_000, 1000.5, &[2.0]);
        let s = b.extract(0, u64::MAX).expect("samples");
        assert_eq!(s.samples_mps2, vec![0.0, 1.0, 2.0]);
        assert_eq!((b.refused, b.clamped), (1, 0));
    }

    #[test]
    fn a_gap_filled_series_stops_at_the_sample_budget() {
        let mut b = AxleBuffer::with_sample_budget(1e6, 1000);
        b.push(0, 1000.0, &[0.0; 10]);
        // 100 000 s later at the same rate: a 1e8-sample gap.
        b.push(100_000_000_000_000, 1000.0, &[1.0; 10]);
        let s = b.extract(0, u64::MAX).expect("samples");
        assert_eq!(s.samples_mps2, vec![0.0; 10]);
        assert_eq!(b.clamped, 1);
        let e = b.try_push(200_000_000_000_000, 1000.0, &[0.0; 1001]);
        assert!(matches!(
            e,
            Err(BatchRefused::TooLarge {
                samples: 1001,
                budget: 1000,
                ..
            })
        ));
    }

    #[test]
    fn buffers_are_bounded() {
        let mut b = AxleBuffer::new(1.0);
        for k in 0..100u64 {
            b.push(k * 64_000_000, 1000.0, &[0.0; 64]);
        }
        let held = b.end_ns().unwrap_or(0) - b.start_ns().unwrap_or(0);
        assert!(held <= 1_200_000_000, "{held}");
        let mut s = SpeedTrack::new(1.0);
        for k in 0..100u64 {
            s.push(k * 100_000_000, 10.0);
        }
        assert!(s.window(0, u64::MAX).len() <= 12);
    }
}
