//! The shipped indicator on the paper's crossings: for every damping sweep the study simulates
//! (one set-up, damping 0 .. 5 %), the damping indicator the processor itself computes
//! (crate::shipped, with the processor's own band and moving-load prediction), whether it falls
//! as damping rises, and in how many noisy realisations it does. Written as `shipped.json` and
//! a section of REPORT.md; every number comes from this run's crossings.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use serde::Serialize;

use super::cases::{Case, VehicleChoice};
use super::simulate::CaseOutput;

/// One damping sweep of one set-up.
#[derive(Debug, Clone, Serialize)]
pub struct Sweep {
    /// The set-up: vehicle, speed, road, road seed, approach, span, damping model, crack.
    pub setup: String,
    pub damping_percent: Vec<f64>,
    /// The processor's indicator at each damping level (noise-free); `None` where it made none.
    pub value: Vec<Option<f64>>,
    /// The processor's reason where it made none (the first one met).
    pub refusal: Option<String>,
    /// Whether the noise-free indicator falls strictly with damping.
    pub falls: Option<bool>,
    /// Noisy realisations compared, and in how many the indicator fell strictly.
    pub noisy_realisations: usize,
    pub noisy_falls: usize,
}

fn setup_of(c: &Case) -> String {
    let vehicle = match &c.vehicle {
        VehicleChoice::Fleet { axle_percent, .. } => format!("fleet-axle{axle_percent}pct"),
        other => other.label(),
    };
    format!(
        "{vehicle}, {} m/s, road {} (seed {}, to {} cycle/m), {} m approach, {} m span, {}, \
         crack {}",
        c.speed_mps,
        c.road,
        c.road_seed,
        c.road_n_max_cycle_per_m,
        c.approach_m,
        c.span_m,
        c.damping_model.name(),
        c.crack_delta
    )
}

fn strictly_falling(v: &[Option<f64>]) -> Option<bool> {
    let v: Option<Vec<f64>> = v.iter().copied().collect();
    v.map(|v| v.windows(2).all(|w| w[1] < w[0]))
}

/// Every damping sweep (set-ups with at least two damping levels, fleets member by member).
pub fn sweeps(outputs: &[CaseOutput]) -> Vec<Sweep> {
    let mut groups: BTreeMap<String, Vec<&CaseOutput>> = BTreeMap::new();
    for o in outputs {
        let member = match o.case.vehicle {
            VehicleChoice::Fleet { member, .. } => format!(" member {member:02}"),
            _ => String::new(),
        };
        groups
            .entry(format!("{}{member}", setup_of(&o.case)))
            .or_default()
            .push(o);
    }
    groups
        .into_iter()
        .filter(|(_, g)| g.len() >= 2)
        .map(|(setup, mut g)| {
            g.sort_by(|a, b| a.case.damping_percent.total_cmp(&b.case.damping_percent));
            let value: Vec<Option<f64>> = g.iter().map(|o| o.shipped.value).collect();
            let realisations = g.iter().map(|o| o.shipped_noisy.len()).min().unwrap_or(0);
            let noisy_falls = (0..realisations)
                .filter(|&r| {
                    let v: Vec<Option<f64>> = g.iter().map(|o| o.shipped_noisy[r]).collect();
                    strictly_falling(&v) == Some(true)
                })
                .count();
            Sweep {
                setup,
                damping_percent: g.iter().map(|o| o.case.damping_percent).collect(),
                falls: strictly_falling(&value),
                value,
                refusal: g.iter().find_map(|o| o.shipped.refusal.clone()),
                noisy_realisations: realisations,
                noisy_falls,
            }
        })
        .collect()
}

/// Writes `shipped.json`.
pub fn write_json(out: &Path, sweeps: &[Sweep]) -> Result<()> {
    let json = serde_json::to_string_pretty(sweeps).context("serialising the shipped sweeps")?;
    std::fs::write(out.join("shipped.json"), json).context("writing shipped.json")
}

/// The report's two tables of this section, as markdown rows: (one row per set-up, one row
/// per fleet). The prose around them is in `REPORT.template.md`.
pub fn table_rows(sweeps: &[Sweep]) -> (String, String) {
    let mut setups = String::new();
    for s in sweeps.iter().filter(|s| !s.setup.contains("member")) {
        let values: Vec<String> = s
            .value
            .iter()
            .map(|v| v.map_or("-".into(), |v| format!("{v:.3}")))
            .collect();
        let damping: Vec<String> = s.damping_percent.iter().map(|d| format!("{d}")).collect();
        let falls = match (s.falls, &s.refusal) {
            (Some(true), _) => "yes".to_string(),
            (Some(false), _) => "no".to_string(),
            (None, Some(r)) => format!("no indicator: {}", r.replace('|', "\\|")),
            (None, None) => "no indicator".to_string(),
        };
        let noisy = if s.noisy_realisations > 0 {
            format!(
                "{} of {} ({:.0} %)",
                s.noisy_falls,
                s.noisy_realisations,
                100.0 * s.noisy_falls as f64 / s.noisy_realisations as f64
            )
        } else {
            "-".into()
        };
        let _ = writeln!(
            setups,
            "| {} | {} | {} | {falls} | {noisy} |",
            s.setup,
            damping.join(", "),
            values.join(", ")
        );
    }
    let mut fleets = String::new();
    for pct in ["0.5", "1"] {
        let tag = format!("fleet-axle{pct}pct");
        let of: Vec<&Sweep> = sweeps
            .iter()
            .filter(|s| s.setup.contains("member") && s.setup.starts_with(&tag))
            .collect();
        if of.is_empty() {
            continue;
        }
        let falling = of.iter().filter(|s| s.falls == Some(true)).count();
        let none = of.iter().filter(|s| s.falls.is_none()).count();
        let _ = writeln!(fleets, "| {pct} % | {} | {falling} | {none} |", of.len());
    }
    (setups.trim_end().to_string(), fleets.trim_end().to_string())
}
