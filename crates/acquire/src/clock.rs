//! Node clock model: maps an accelerometer node's wrapping 16-bit sample counter to host time,
//! from nothing but the frames' receive timestamps. Sans-io: numbers in, numbers out.
//!
//! A frame leaves the node right after its last sample, so its receive time is that sample's
//! time plus a fixed latency plus a *non-negative* delay (bus arbitration, driver queues). The
//! receive times therefore lie on or above a straight line in sample-counter space, and that
//! lower envelope is the node clock. The model keeps, per block of frames, the least-delayed
//! frame, fits a line through the last few seconds of those points (slope = the node's sample
//! period in host time, so drift is tracked), and never lets the line sit above a frame that
//! arrived earlier than it predicts. Jitter only delays frames, so it does not bias the
//! envelope; bursts and long delays are simply not the minimum of their block.
//!
//! Counter discontinuities are resolved with the host time: the number of samples that should
//! have passed picks the right wrap count even after a silence longer than 65 536 samples, and a
//! counter that goes backwards (a node reset) restarts the model. Nothing is ever filled in:
//! every discontinuity is returned to the caller.

use std::collections::VecDeque;

/// Settings of the clock model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClockConfig {
    /// The node's nominal sample rate, Hz.
    pub nominal_rate_hz: f64,
    /// Fixed delay from a frame's last sample to its reception, ns (node processing plus the
    /// frame's time on the wire); not observable from timestamps, so it is configured.
    pub latency_ns: u64,
    /// Frames per envelope block.
    pub block_frames: usize,
    /// Blocks in the fitting window.
    pub window_blocks: usize,
    /// Largest drift the fit accepts, ppm.
    pub max_drift_ppm: f64,
    /// A block whose least-delayed frame is this much later than the model restarts it (host
    /// clock step), ns.
    pub step_reset_ns: f64,
}

impl Default for ClockConfig {
    fn default() -> Self {
        Self {
            nominal_rate_hz: 1000.0,
            latency_ns: 150_000,
            block_frames: 32,
            window_blocks: 32,
            max_drift_ppm: 300.0,
            step_reset_ns: 5e6,
        }
    }
}

/// A break in a node's sample counter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Discontinuity {
    /// `missing` samples were never received.
    Gap {
        /// Samples lost.
        missing: u64,
    },
    /// The counter went back by `back_by` (node reset or a replayed frame); the model restarted
    /// and `missing` samples are estimated from the host time to have passed.
    Backwards {
        /// How far the counter went back.
        back_by: u64,
        /// Samples estimated to be missing.
        missing: u64,
    },
}

impl Discontinuity {
    /// Samples lost (measured or estimated).
    pub fn missing(&self) -> u64 {
        match *self {
            Discontinuity::Gap { missing } | Discontinuity::Backwards { missing, .. } => missing,
        }
    }
}

/// The result of one observed frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Observation {
    /// Unwrapped counter of the frame's first sample (monotonic across wraps and resets).
    pub seq: u64,
    /// A break before this frame.
    pub discontinuity: Option<Discontinuity>,
}

#[derive(Debug, Clone)]
struct State {
    next_seq: u64,
    /// Added to a frame's counter to put it on the unwrapped scale modulo 2^16: zero until the
    /// node resets, then what keeps the unwrapped counter monotonic across the reset.
    counter_offset: u16,
    ref_seq: u64,
    ref_t_ns: u64,
    /// Envelope line `t - ref_t = a + b * (seq_last - ref_seq)`, ns.
    a: f64,
    b: f64,
    points: VecDeque<(f64, f64)>,
    best: Option<(f64, f64)>,
    block_n: usize,
    /// A run of late blocks: (lateness of the last, how many), ns.
    step: Option<(f64, u32)>,
}

/// Consecutive equally late blocks that mean the host clock stepped.
const STEP_BLOCKS: u32 = 3;

/// Clock model of one node.
#[derive(Debug, Clone)]
pub struct NodeClock {
    cfg: ClockConfig,
    period_ns: f64,
    state: Option<State>,
}

impl NodeClock {
    /// A model that has seen nothing yet.
    pub fn new(cfg: ClockConfig) -> Self {
        Self {
            period_ns: 1e9 / cfg.nominal_rate_hz,
            cfg,
            state: None,
        }
    }

    fn start(&self, seq: u64, counter: u16, n: usize, t_ns: u64) -> State {
        State {
            next_seq: seq + n as u64,
            counter_offset: (seq as u16).wrapping_sub(counter),
            ref_seq: seq,
            ref_t_ns: t_ns,
            a: -self.period_ns * (n as f64 - 1.0),
            b: self.period_ns,
            points: VecDeque::with_capacity(self.cfg.window_blocks + 1),
            best: None,
            block_n: 0,
            step: None,
        }
    }

    /// Takes one frame of `n` samples whose first sample has counter `counter`, received at `t_ns`.
    pub fn observe(&mut self, counter: u16, n: usize, t_ns: u64) -> Observation {
        let n = n.max(1);
        let Some(st) = &self.state else {
            self.state = Some(self.start(u64::from(counter), counter, n, t_ns));
            return Observation {
                seq: u64::from(counter),
                discontinuity: None,
            };
        };
        let expected = st.next_seq;
        let delta = i64::from(
            counter
                .wrapping_add(st.counter_offset)
                .wrapping_sub(expected as u16),
        );
        // Where the host clock says this frame's first sample should be.
        let y = t_ns as f64 - st.ref_t_ns as f64;
        let x_last = (y - st.a) / st.b;
        let by_time = st.ref_seq as f64 + x_last - (n as f64 - 1.0) - expected as f64;
        let wraps = ((by_time - delta as f64) / 65536.0).round() as i64;
        let step = delta + 65536 * wraps;
        let (seq, discontinuity) = match step {
            0 => (expected, None),
            s if s > 0 => (
                expected + s as u64,
                Some(Discontinuity::Gap { missing: s as u64 }),
            ),
            s => {
                let missing = by_time.round().max(0.0) as u64;
                let seq = expected + missing;
                self.state = Some(self.start(seq, counter, n, t_ns));
                return Observation {
                    seq,
                    discontinuity: Some(Discontinuity::Backwards {
                        back_by: s.unsigned_abs(),
                        missing,
                    }),
                };
            }
        };
        self.update(seq, n, t_ns);
        Observation { seq, discontinuity }
    }

    fn update(&mut self, seq: u64, n: usize, t_ns: u64) {
        let cfg = self.cfg;
        let period_ns = self.period_ns;
        let Some(st) = &mut self.state else {
            return;
        };
        st.next_seq = seq + n as u64;
        let x = (seq + n as u64 - 1) as f64 - st.ref_seq as f64;
        let y = t_ns as f64 - st.ref_t_ns as f64;
        let r = y - (st.a + st.b * x);
        if r < 0.0 {
            // No frame arrives before its samples exist: the envelope is at most here.
            st.a += r;
        }
        let r_best = st.best.map(|(bx, by)| by - (st.a + st.b * bx));
        if r_best.is_none_or(|rb| y - (st.a + st.b * x) < rb) {
            st.best = Some((x, y));
        }
        st.block_n += 1;
        if st.block_n < cfg.block_frames {
            return;
        }
        st.block_n = 0;
        let Some((bx, by)) = st.best.take() else {
            return;
        };
        let late_ns = by - (st.a + st.b * bx);
        if late_ns > cfg.step_reset_ns {
            // Even the best frame of the block is late: a backlog after a stall (the delay
            // shrinks block by block) or a host clock step (it stays). Only a delay that
            // persists for STEP_BLOCKS blocks moves the model; until then the point is ignored.
            let same = st
                .step
                .is_some_and(|(prev, _)| (late_ns - prev).abs() < cfg.step_reset_ns / 5.0);
            let count = if same {
                st.step.map_or(1, |(_, c)| c + 1)
            } else {
                1
            };
            st.step = Some((late_ns, count));
            if count < STEP_BLOCKS {
                return;
            }
            st.points.clear();
            st.a = by - st.b * bx;
        }
        st.step = None;
        st.points.push_back((bx, by));
        if st.points.len() > cfg.window_blocks {
            st.points.pop_front();
        }
        fit(st, period_ns, cfg.max_drift_ppm);
    }

    /// Host time of the sample with unwrapped counter `seq`, ns; `None` before the first frame.
    pub fn sample_t_ns(&self, seq: u64) -> Option<u64> {
        let st = self.state.as_ref()?;
        let x = seq as f64 - st.ref_seq as f64;
        let t = st.ref_t_ns as f64 + st.a + st.b * x - self.cfg.latency_ns as f64;
        Some(t.max(0.0).round() as u64)
    }

    /// The node's sample rate in host time, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.state
            .as_ref()
            .map_or(self.cfg.nominal_rate_hz, |st| 1e9 / st.b)
    }

    /// Counter the next frame should start with, unwrapped.
    pub fn next_seq(&self) -> Option<u64> {
        self.state.as_ref().map(|st| st.next_seq)
    }
}

/// Least-squares line through the envelope points, slope limited to the drift bound.
fn fit(st: &mut State, period_ns: f64, max_drift_ppm: f64) {
    let m = st.points.len() as f64;
    let (sx, sy) = st
        .points
        .iter()
        .fold((0.0, 0.0), |(sx, sy), &(x, y)| (sx + x, sy + y));
    let (mx, my) = (sx / m, sy / m);
    let (sxx, sxy) = st.points.iter().fold((0.0, 0.0), |(sxx, sxy), &(x, y)| {
        (sxx + (x - mx) * (x - mx), sxy + (x - mx) * (y - my))
    });
    let b = if st.points.len() >= 2 && sxx > 0.0 {
        let lim = period_ns * max_drift_ppm * 1e-6;
        (sxy / sxx).clamp(period_ns - lim, period_ns + lim)
    } else {
        st.b
    };
    st.b = b;
    st.a = my - b * mx;
}
