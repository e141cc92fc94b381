//! Baselines and change, as docs/study-detection recommends: per bridge, the first N good
//! crossings form a baseline of the damping indicator (crate::damping) together with their
//! speeds. Every later good crossing joins a sliding set of the last M, and the set is compared
//! with the baseline at matched speed: each current crossing against the baseline read off at
//! its own speed. The falls are fitted, over the set, to the fall the moving-load prediction
//! expects of each crossing for a damping rise of 2 % -> 3 % (crate::damping), each crossing
//! weighted by the inverse of the baseline's own scatter near its speed: a matched filter
//! (driveby_dsp::normalise::sensitivity_weighted_change). Near a cancellation speed the
//! indicator scatters several times more than elsewhere and hardly feels damping, so such
//! crossings count little.
//!
//! The statistic is "baseline minus current" in units of that expected fall, so it is positive
//! when the indicator fell (the bridge returned less energy near f1 than at the same speed
//! before: damping rose), and about 1 when it fell as much as 2 % -> 3 % damping would. The alarm
//! is a permutation test on the bridge's own crossings: the threshold is the upper
//! `false_alarm_rate` quantile of the same statistic over splits of the pool (baseline and
//! current set together) into a baseline and a current set of the real sizes
//! (driveby_dsp::normalise::split_null_by). With no change every crossing of the pool is
//! exchangeable, so the real split is one draw among the splits and the false-alarm rate holds
//! whatever the distribution and however short the baseline. (Splitting the baseline alone
//! leaves out the baseline's own error at the current speeds: on a 10-crossing baseline it gave
//! 6.8 % false alarms for 5 %.) The splits are fixed by the bridge id and the set sizes, so live
//! and offline runs raise the same alarms.
//!
//! One gross outlier in a baseline (another truck, a crossing the detector cut wrong, a truck
//! braking on the deck with a clean quality record) would move both: the speed-matched
//! baseline near its speed and, because it lands in the pseudo-current set of two splits in
//! five, the threshold. So when a baseline is complete its crossings are screened
//! (driveby_dsp::normalise::gross_outliers): a crossing more than [`OUTLIER_CUT_SIGMAS`] robust
//! local sigmas from the speed-matched baseline of the others is excluded and counted, and the
//! baseline fills up again from the next crossings; at most [`MAX_EXCLUDED_SHARE`] of it.

use std::collections::{HashMap, VecDeque};

use driveby_dsp::normalise::{
    gross_outliers, partition, sensitivity_weighted_change, speed_matched_baseline, split_null_by,
};
use driveby_dsp::roc::threshold_at_far;
use driveby_dsp::stats::summarize;
use driveby_wire::config::{BaselineConfig, VehicleConfig};
use serde::{Deserialize, Serialize};

use crate::damping::IndicatorKind;
use crate::report::CrossingReport;

/// Splits of the pool drawn for the alarm threshold (all of them when there are fewer).
pub const NULL_DRAWS: usize = 2000;

/// A baseline crossing farther than this from the speed-matched baseline of the others, in
/// robust local sigmas, is excluded. Leave-one-out residuals over a scale read from a few
/// neighbours have heavier tails than a normal: on simulated clean 50-crossing baselines
/// (crates/dsp/tests/baseline_null.rs) a cut of 6 excluded 49 good crossings in 1000 baselines,
/// 8 excludes 10 where the scatter jumps four-fold at a cancellation speed and 1 where it is
/// even. A gross outlier (another truck or payload, a crossing cut wrong) is tens of sigmas out.
pub const OUTLIER_CUT_SIGMAS: f64 = 8.0;

/// At most this share of a baseline's size is ever excluded: beyond it the "outliers" are the
/// bridge's or the fleet's own spread, and the baseline completes with them.
pub const MAX_EXCLUDED_SHARE: f64 = 0.1;

pub use driveby_wire::report::ChangeStat;

/// A bridge's baseline as stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaselineSnapshot {
    pub bridge_id: String,
    pub indicator: IndicatorKind,
    /// The vehicle the excitation prediction used: another payload or truck shifts the
    /// indicator, so its baseline does not carry over.
    #[serde(default)]
    pub vehicle: Option<VehicleConfig>,
    /// The baseline crossings (fewer than N while it is being built).
    pub values: Vec<f64>,
    pub speeds_mps: Vec<f64>,
    pub expected_falls: Vec<f64>,
    /// The sliding set.
    pub recent: Vec<f64>,
    pub recent_speeds_mps: Vec<f64>,
    pub recent_expected_falls: Vec<f64>,
    /// Crossings excluded from the baseline as gross outliers.
    #[serde(default)]
    pub excluded: u32,
    /// The analysis band its crossings' peaks were read in, Hz: another band (bridges.toml,
    /// trailer.toml [resonances]) reads another peak, so the baseline does not carry over.
    #[serde(default)]
    pub band_hz: Option<[f64; 2]>,
}

impl BaselineSnapshot {
    /// Mean and standard deviation of the baseline values, once it has two.
    pub fn band(&self) -> Option<(f64, f64)> {
        let s = summarize(&self.values).ok()?;
        Some((s.mean, s.std?))
    }
}

/// Why a stored baseline was not restored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RestoreError {
    #[error("baseline of {bridge}: made with indicator {found}, the processor now uses {using}")]
    OtherIndicator {
        bridge: String,
        found: &'static str,
        using: &'static str,
    },
    #[error(
        "baseline of {bridge}: made with another vehicle (trailer.toml [vehicle] changed: axles \
         or loads), so its indicator values are not comparable"
    )]
    OtherVehicle { bridge: String },
    #[error(
        "baseline of {bridge}: made in the analysis band {found:?} Hz, the processor now uses \
         {using:?} Hz (bridges.toml band or expected_f1_hz, or trailer.toml [resonances], \
         changed), so its indicator values are not comparable"
    )]
    OtherBand {
        bridge: String,
        found: Option<[f64; 2]>,
        using: [f64; 2],
    },
    #[error("baseline of {bridge}: {what} has {found} values, {expected} expected")]
    Inconsistent {
        bridge: String,
        what: &'static str,
        found: usize,
        expected: usize,
    },
}

/// One usable crossing: indicator, speed, expected fall.
type Usable = (f64, f64, f64);

#[derive(Debug, Clone, Default)]
struct BridgeBaseline {
    values: Vec<f64>,
    speeds: Vec<f64>,
    falls: Vec<f64>,
    recent: VecDeque<Usable>,
    /// Crossings excluded as gross outliers.
    excluded: u32,
    /// The analysis band of its crossings.
    band_hz: Option<[f64; 2]>,
}

impl BridgeBaseline {
    /// Screens a complete baseline of `n` crossings for gross outliers; the excluded ones leave
    /// it (the next crossings take their places) and are counted.
    fn screen(&mut self, bridge_id: &str, n: usize) {
        let budget =
            ((n as f64 * MAX_EXCLUDED_SHARE) as usize).saturating_sub(self.excluded as usize);
        if budget == 0 {
            return;
        }
        let Ok(mut out) = gross_outliers(&self.values, &self.speeds, OUTLIER_CUT_SIGMAS, budget)
        else {
            return;
        };
        out.sort_unstable();
        for &i in out.iter().rev() {
            tracing::warn!(
                bridge = bridge_id,
                value = self.values[i],
                speed_mps = self.speeds[i],
                "baseline crossing excluded as a gross outlier"
            );
            self.values.remove(i);
            self.speeds.remove(i);
            self.falls.remove(i);
        }
        self.excluded += out.len() as u32;
    }
}

/// Baselines of all bridges.
#[derive(Debug, Clone)]
pub struct Baselines {
    cfg: BaselineConfig,
    indicator: IndicatorKind,
    vehicle: Option<VehicleConfig>,
    bridges: HashMap<String, BridgeBaseline>,
}

impl Baselines {
    /// Empty baselines of the indicator a processor with (or without) `vehicle` computes.
    pub fn new(cfg: BaselineConfig, vehicle: Option<VehicleConfig>) -> Self {
        Self {
            cfg,
            indicator: IndicatorKind::for_vehicle(vehicle.as_ref()),
            vehicle,
            bridges: HashMap::new(),
        }
    }

    /// Restores a stored baseline; one of another indicator, or inconsistent, is refused (the
    /// bridge then builds a new baseline from its next crossings).
    pub fn restore(&mut self, s: &BaselineSnapshot) -> Result<(), RestoreError> {
        if s.indicator != self.indicator {
            return Err(RestoreError::OtherIndicator {
                bridge: s.bridge_id.clone(),
                found: s.indicator.name(),
                using: self.indicator.name(),
            });
        }
        if s.vehicle != self.vehicle {
            return Err(RestoreError::OtherVehicle {
                bridge: s.bridge_id.clone(),
            });
        }
        for (what, found, expected) in [
            ("speeds_mps", s.speeds_mps.len(), s.values.len()),
            ("expected_falls", s.expected_falls.len(), s.values.len()),
            (
                "recent_speeds_mps",
                s.recent_speeds_mps.len(),
                s.recent.len(),
            ),
            (
                "recent_expected_falls",
                s.recent_expected_falls.len(),
                s.recent.len(),
            ),
        ] {
            if found != expected {
                return Err(RestoreError::Inconsistent {
                    bridge: s.bridge_id.clone(),
                    what,
                    found,
                    expected,
                });
            }
        }
        self.bridges.insert(
            s.bridge_id.clone(),
            BridgeBaseline {
                values: s.values.clone(),
                speeds: s.speeds_mps.clone(),
                falls: s.expected_falls.clone(),
                recent: s
                    .recent
                    .iter()
                    .zip(&s.recent_speeds_mps)
                    .zip(&s.recent_expected_falls)
                    .map(|((&v, &sp), &f)| (v, sp, f))
                    .collect(),
                excluded: s.excluded,
                band_hz: s.band_hz,
            },
        );
        Ok(())
    }

    /// The current state of `bridge_id`.
    pub fn snapshot(&self, bridge_id: &str) -> Option<BaselineSnapshot> {
        self.bridges.get(bridge_id).map(|b| BaselineSnapshot {
            bridge_id: bridge_id.to_owned(),
            indicator: self.indicator,
            vehicle: self.vehicle.clone(),
            values: b.values.clone(),
            speeds_mps: b.speeds.clone(),
            expected_falls: b.falls.clone(),
            recent: b.recent.iter().map(|r| r.0).collect(),
            recent_speeds_mps: b.recent.iter().map(|r| r.1).collect(),
            recent_expected_falls: b.recent.iter().map(|r| r.2).collect(),
            excluded: b.excluded,
            band_hz: b.band_hz,
        })
    }

    /// The (indicator, speed, expected fall) of a report that may enter a baseline or a
    /// comparison.
    pub fn usable(&self, report: &CrossingReport) -> Option<Usable> {
        let d = report.damping?;
        (report.complete
            && report.quality.is_good()
            && d.kind == self.indicator
            && d.value.is_finite()
            && d.expected_fall.is_finite()
            && report.speed_mps.is_finite()
            && report.speed_mps > 0.0)
            .then_some((d.value, report.speed_mps, d.expected_fall))
    }

    /// Adds a crossing: into the baseline while it is being built (`None`), else compared.
    pub fn update(&mut self, report: &CrossingReport) -> Option<ChangeStat> {
        let (value, speed, fall) = self.usable(report)?;
        let cfg = self.cfg;
        let b = self.bridges.entry(report.bridge_id.clone()).or_default();
        if b.band_hz.is_none() {
            b.band_hz = report
                .indicators
                .as_ref()
                .map(|i| [i.band.lo_hz, i.band.hi_hz]);
        }
        if b.values.len() < cfg.crossings {
            b.values.push(value);
            b.speeds.push(speed);
            b.falls.push(fall);
            if b.values.len() == cfg.crossings {
                b.screen(&report.bridge_id, cfg.crossings);
            }
            return None;
        }
        b.recent.push_back((value, speed, fall));
        while b.recent.len() > cfg.sliding {
            b.recent.pop_front();
        }
        let cur_v: Vec<f64> = b.recent.iter().map(|r| r.0).collect();
        let cur_s: Vec<f64> = b.recent.iter().map(|r| r.1).collect();
        let cur_f: Vec<f64> = b.recent.iter().map(|r| r.2).collect();
        let m = cur_v.len();
        let base = [&b.values[..], &b.speeds[..], &b.falls[..]];
        let (statistic, threshold) = change_alarm(
            &report.bridge_id,
            base,
            [&cur_v, &cur_s, &cur_f],
            cfg.false_alarm_rate,
        )?;
        let expected = speed_matched_baseline(&b.values, &b.speeds).ok()?(speed);
        Some(ChangeStat {
            indicator: self.indicator,
            value,
            expected,
            speed_mps: speed,
            expected_fall: fall,
            baseline_n: b.values.len(),
            sliding_n: m,
            statistic,
            threshold,
            warning: statistic > threshold,
        })
    }
}

/// The change statistic of a current set against a baseline (indicator values and speeds):
/// baseline minus current at matched speed, fitted over the current set to each crossing's
/// expected fall, with weights that follow the baseline's own scatter at each crossing's speed
/// (sensitivity_weighted_change). In units of the expected fall.
pub fn change_statistic(
    base_values: &[f64],
    base_speeds: &[f64],
    current_values: &[f64],
    current_speeds: &[f64],
    current_falls: &[f64],
) -> Option<f64> {
    sensitivity_weighted_change(
        base_values,
        base_speeds,
        current_values,
        current_speeds,
        current_falls,
    )
    .ok()
    .map(|c| -c)
}

/// The change statistic of `current` against `base` (each `[values, speeds, expected falls]`)
/// and its alarm threshold: the upper `false_alarm_rate` quantile of the statistic over splits
/// of baseline and current together into sets of the same two sizes, the splits fixed by
/// `bridge_id` and the sizes. Alarm when the statistic is above the threshold.
pub fn change_alarm(
    bridge_id: &str,
    base: [&[f64]; 3],
    current: [&[f64]; 3],
    false_alarm_rate: f64,
) -> Option<(f64, f64)> {
    let [values, speeds, falls] = base;
    let [cur_v, cur_s, cur_f] = current;
    if speeds.len() != values.len()
        || falls.len() != values.len()
        || cur_s.len() != cur_v.len()
        || cur_f.len() != cur_v.len()
    {
        return None;
    }
    let statistic = change_statistic(values, speeds, cur_v, cur_s, cur_f)?;
    let (n, m) = (values.len(), cur_v.len());
    let pool =
        |base: &[f64], cur: &[f64]| -> Vec<f64> { base.iter().chain(cur).copied().collect() };
    let (pv, ps, pf) = (pool(values, cur_v), pool(speeds, cur_s), pool(falls, cur_f));
    let seed = fnv1a(bridge_id.as_bytes()) ^ ((n as u64) << 32 | m as u64);
    let null = split_null_by(n + m, m, NULL_DRAWS, seed, |in_current| {
        let (base_v, split_v) = partition(&pv, in_current);
        let (base_s, split_s) = partition(&ps, in_current);
        let (_, split_f) = partition(&pf, in_current);
        sensitivity_weighted_change(&base_v, &base_s, &split_v, &split_s, &split_f).map(|c| -c)
    })
    .ok()?;
    let threshold = threshold_at_far(&null, false_alarm_rate).ok()?;
    Some((statistic, threshold))
}

/// 64-bit FNV-1a: a fixed seed per bridge id.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}
