//! The indicators the study compares, each an alarm over one baseline set and one current set
//! of crossings, with the threshold the shipped alarm computes from those crossings alone
//! (driveby_process::baseline::change_alarm: a permutation test over splits of the two sets
//! together). `shipped` is what the processor compares; the others are research indicators,
//! not shipped, named as such:
//!
//! - `frequency_matched` (research): the processor's indicator with its linear dependence on
//!   the measured peak frequency (a temperature proxy) removed by least squares over baseline
//!   and current set together. The fit is the same for every split of the two sets, so the
//!   permutation threshold stays exact.
//! - `paper_peak` (research): the paper's indicator, the logarithm of the difference-PSD peak,
//!   through the same speed-matched comparison.

use driveby_process::baseline::change_alarm;
use serde::Serialize;

use super::pool::ShippedPoint;

/// An indicator the study can alarm on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Indicator {
    Shipped,
    FrequencyMatched,
    PaperPeak,
}

/// Every indicator, the shipped one first.
pub const INDICATORS: [Indicator; 3] = [
    Indicator::Shipped,
    Indicator::FrequencyMatched,
    Indicator::PaperPeak,
];

impl Indicator {
    pub fn id(self) -> &'static str {
        match self {
            Self::Shipped => "shipped",
            Self::FrequencyMatched => "frequency_matched",
            Self::PaperPeak => "paper_peak",
        }
    }

    /// Whether the processor runs it.
    pub fn is_shipped(self) -> bool {
        self == Self::Shipped
    }

    /// The values this indicator compares for `base` followed by `cur`.
    fn values(self, base: &[ShippedPoint], cur: &[ShippedPoint]) -> Vec<f64> {
        let all = base.iter().chain(cur);
        match self {
            Self::Shipped => all.map(|p| p.value).collect(),
            Self::PaperPeak => all.map(|p| p.peak_psd.ln()).collect(),
            Self::FrequencyMatched => {
                let pts: Vec<(f64, f64)> = all.map(|p| (p.peak_freq_hz, p.value)).collect();
                let n = pts.len() as f64;
                let mf = pts.iter().map(|p| p.0).sum::<f64>() / n;
                let mv = pts.iter().map(|p| p.1).sum::<f64>() / n;
                let sff: f64 = pts.iter().map(|p| (p.0 - mf).powi(2)).sum();
                let sfv: f64 = pts.iter().map(|p| (p.0 - mf) * (p.1 - mv)).sum();
                let slope = if sff > 0.0 { sfv / sff } else { 0.0 };
                pts.iter().map(|p| p.1 - slope * (p.0 - mf)).collect()
            }
        }
    }
}

/// The alarm of `indicator` with `base` as the baseline and `cur` as the current set, at
/// `false_alarm_rate`: `(statistic, threshold)`, alarm when the statistic is above. Only these
/// crossings enter it; `None` when the shipped function makes no statistic of them.
pub fn alarm(
    indicator: Indicator,
    bridge_id: &str,
    base: &[ShippedPoint],
    cur: &[ShippedPoint],
    false_alarm_rate: f64,
) -> Option<(f64, f64)> {
    let values = indicator.values(base, cur);
    let (bv, cv) = values.split_at(base.len());
    let speeds = |s: &[ShippedPoint]| -> Vec<f64> { s.iter().map(|p| p.speed_mps).collect() };
    let falls = |s: &[ShippedPoint]| -> Vec<f64> { s.iter().map(|p| p.expected_fall).collect() };
    let (bs, bf, cs, cf) = (speeds(base), falls(base), speeds(cur), falls(cur));
    change_alarm(bridge_id, [bv, &bs, &bf], [cv, &cs, &cf], false_alarm_rate)
}
