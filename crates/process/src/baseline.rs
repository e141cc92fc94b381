//! Baselines and change: per bridge, the first N good crossings form a baseline of the damping
//! indicator (log10 of the difference-PSD peak, which falls as damping rises); every later good
//! crossing gets a z-score against it, and the last few together a two-sample test (Welch's t,
//! from driveby_dsp::stats). A warning is raised when the sliding mean has moved by more than
//! the configured shift and the test is significant.

use std::collections::{HashMap, VecDeque};

use driveby_dsp::stats::{summarize, welch_t_test};
use driveby_wire::config::BaselineConfig;
use serde::{Deserialize, Serialize};

use crate::report::CrossingReport;

/// Change statistics of one crossing against its bridge's baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChangeStat {
    /// This crossing's log10(peak PSD).
    pub value_log10: f64,
    /// Crossings in the baseline.
    pub baseline_n: usize,
    pub baseline_mean_log10: f64,
    pub baseline_std_log10: Option<f64>,
    /// (value - baseline mean) / baseline std.
    pub z: Option<f64>,
    /// Crossings in the sliding set (this one included).
    pub sliding_n: usize,
    /// Sliding mean minus baseline mean, log10 units (negative: peak fell, damping rose).
    pub shift_log10: f64,
    /// Welch's t-test p-value, baseline against the sliding set.
    pub p_value: Option<f64>,
    /// The shift exceeds the configured level and is significant.
    pub warning: bool,
}

/// A bridge's baseline as stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BaselineSnapshot {
    pub bridge_id: String,
    /// log10(peak PSD) of the baseline crossings (fewer than N while it is being built).
    pub values_log10: Vec<f64>,
    /// The sliding set's values.
    pub recent_log10: Vec<f64>,
}

impl BaselineSnapshot {
    /// Mean and standard deviation of the baseline, once it has two values.
    pub fn band(&self) -> Option<(f64, f64)> {
        let s = summarize(&self.values_log10).ok()?;
        Some((s.mean, s.std?))
    }
}

#[derive(Debug, Clone, Default)]
struct BridgeBaseline {
    values: Vec<f64>,
    recent: VecDeque<f64>,
}

/// Baselines of all bridges.
#[derive(Debug, Clone)]
pub struct Baselines {
    cfg: BaselineConfig,
    bridges: HashMap<String, BridgeBaseline>,
}

impl Baselines {
    /// Empty baselines.
    pub fn new(cfg: BaselineConfig) -> Self {
        Self {
            cfg,
            bridges: HashMap::new(),
        }
    }

    /// Restores a stored baseline.
    pub fn restore(&mut self, snapshot: &BaselineSnapshot) {
        self.bridges.insert(
            snapshot.bridge_id.clone(),
            BridgeBaseline {
                values: snapshot.values_log10.clone(),
                recent: snapshot.recent_log10.iter().copied().collect(),
            },
        );
    }

    /// The current state of `bridge_id`.
    pub fn snapshot(&self, bridge_id: &str) -> Option<BaselineSnapshot> {
        self.bridges.get(bridge_id).map(|b| BaselineSnapshot {
            bridge_id: bridge_id.to_owned(),
            values_log10: b.values.clone(),
            recent_log10: b.recent.iter().copied().collect(),
        })
    }

    /// Whether a report may enter a baseline or a comparison.
    pub fn usable(report: &CrossingReport) -> Option<f64> {
        let peak = report.peak_psd?;
        (report.complete && report.quality.is_good() && peak > 0.0 && peak.is_finite())
            .then(|| peak.log10())
    }

    /// Adds a crossing: into the baseline while it is being built (`None`), else compared.
    pub fn update(&mut self, report: &CrossingReport) -> Option<ChangeStat> {
        let value = Self::usable(report)?;
        let cfg = self.cfg;
        let b = self.bridges.entry(report.bridge_id.clone()).or_default();
        if b.values.len() < cfg.crossings {
            b.values.push(value);
            return None;
        }
        b.recent.push_back(value);
        while b.recent.len() > cfg.sliding {
            b.recent.pop_front();
        }
        let base = summarize(&b.values).ok()?;
        let recent: Vec<f64> = b.recent.iter().copied().collect();
        let sliding_mean = recent.iter().sum::<f64>() / recent.len() as f64;
        let shift_log10 = sliding_mean - base.mean;
        let p_value = (recent.len() >= 2)
            .then(|| welch_t_test(&b.values, &recent).ok())
            .flatten()
            .map(|t| t.p_value)
            .filter(|p| p.is_finite());
        let significant = p_value.is_none_or(|p| p < cfg.alpha) && recent.len() >= 2;
        Some(ChangeStat {
            value_log10: value,
            baseline_n: base.n,
            baseline_mean_log10: base.mean,
            baseline_std_log10: base.std,
            z: base
                .std
                .filter(|s| *s > 0.0)
                .map(|s| (value - base.mean) / s),
            sliding_n: recent.len(),
            shift_log10,
            p_value,
            warning: shift_log10.abs() > cfg.warn_log10_shift && significant,
        })
    }
}
