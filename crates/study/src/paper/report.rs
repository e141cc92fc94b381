//! Writes `summary.json` (every number) and `REPORT.md`: the fixed prose of
//! `REPORT.template.md`, every number, verdict and table row from this run.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use driveby_vbi::{BridgeConfig, Scheme, SolverSettings};
use driveby_wire::config::TrailerResonances;
use serde::Serialize;

use super::analysis::{BAND_HALF_FRACTION, MIN_BAND_HALF_BINS, WIDE_BAND_HALF_FRACTION};
use super::cases::{BASE_SPAN_M, BASE_SPEED_MPS, PlanSize};
use super::claim_list::tally;
use super::claims::{Claim, num};
use super::experiments::{Experiment, Point, Summary, strictly_falling};
use super::figures::FigureFile;
use super::shipped_section::{self, Sweep};

const TEMPLATE: &str = include_str!("REPORT.template.md");

/// How the chain was run: the settings the report's method section quotes.
#[derive(Debug, Clone, Serialize)]
pub struct Method {
    pub beam_elements: usize,
    pub scheme: Scheme,
    pub dt_s: f64,
    pub approach_m: f64,
    pub slow_approach_m: f64,
    pub noise_realisations: usize,
    pub fleet_members: usize,
    pub band_half_fraction: f64,
    pub min_band_half_bins: f64,
    pub wide_band_half_fraction: f64,
}

impl Method {
    /// The settings of a study of this size.
    pub fn of(size: &PlanSize) -> Self {
        let solver = SolverSettings::default();
        Self {
            beam_elements: BridgeConfig::for_span(BASE_SPAN_M).elements,
            scheme: solver.scheme,
            dt_s: solver.dt_s,
            approach_m: size.approach_m,
            slow_approach_m: size.slow_approach_m,
            noise_realisations: size.noise_realisations,
            fleet_members: size.fleet_members,
            band_half_fraction: BAND_HALF_FRACTION,
            min_band_half_bins: MIN_BAND_HALF_BINS,
            wide_band_half_fraction: WIDE_BAND_HALF_FRACTION,
        }
    }
}

#[derive(Serialize)]
struct Json<'a> {
    #[serde(flatten)]
    summary: &'a Summary,
    claims: &'a [Claim],
    total_s: f64,
}

fn esc(s: &str) -> String {
    s.replace('|', "\\|")
}

/// Writes summary.json and REPORT.md into `out`.
pub fn write(
    out: &Path,
    summary: &Summary,
    claims: &[Claim],
    figures: &[FigureFile],
    sweeps: &[Sweep],
    total_s: f64,
) -> Result<()> {
    let json = serde_json::to_string_pretty(&Json {
        summary,
        claims,
        total_s,
    })
    .context("serialising the summary")?;
    std::fs::write(out.join("summary.json"), json).context("writing summary.json")?;
    let text = markdown(summary, claims, figures, sweeps, total_s)?;
    std::fs::write(out.join("REPORT.md"), text).context("writing REPORT.md")?;
    Ok(())
}

/// REPORT.md's text.
pub fn markdown(
    s: &Summary,
    claims: &[Claim],
    figures: &[FigureFile],
    sweeps: &[Sweep],
    total_s: f64,
) -> Result<String> {
    crate::template::fill(
        "paper/REPORT.template.md",
        TEMPLATE,
        &values(s, claims, figures, sweeps, total_s),
    )
}

/// Placeholder values, inserted under their names.
struct Values(BTreeMap<String, String>);

impl Values {
    fn set(&mut self, name: &str, value: impl Into<String>) {
        self.0.insert(name.to_string(), value.into());
    }
}

fn values(
    s: &Summary,
    claims: &[Claim],
    figures: &[FigureFile],
    sweeps: &[Sweep],
    total_s: f64,
) -> BTreeMap<String, String> {
    let mut v = Values(BTreeMap::new());
    let (held, not_held, not_run) = tally(claims);
    let m = &s.method;
    v.set(
        "command",
        format!(
            "driveby study paper{}",
            if s.quick { " --quick" } else { "" }
        ),
    );
    v.set("seed", s.seed.to_string());
    v.set("crossings", s.crossings.to_string());
    v.set("jobs", s.jobs.to_string());
    v.set("simulate_s", format!("{:.1}", s.simulate_s));
    v.set("total_s", format!("{total_s:.1}"));
    v.set("run_size", if s.quick { "quick" } else { "full" });
    v.set(
        "damping_levels",
        list(&s.damping_levels_percent, |d| d.to_string()),
    );
    v.set("noise_realisations", m.noise_realisations.to_string());
    v.set("fleet_members", m.fleet_members.to_string());
    v.set("approach_m", format!("{}", m.approach_m));
    v.set("slow_approach_m", format!("{}", m.slow_approach_m));
    v.set("held", held.to_string());
    v.set("not_held", not_held.to_string());
    v.set("not_run", not_run.to_string());
    v.set("claims_table", claim_rows(claims));
    v.set("verdict_list", verdict_rows(claims));
    v.set("table23_rows", table23_rows(s));
    for id in [
        "C03", "C06", "C09", "C10", "C13", "C24", "C25", "C26", "C27", "C28", "C29", "C30", "C31",
    ] {
        let verdict = claims
            .iter()
            .find(|c| c.id == id)
            .map_or("not checked", |c| c.verdict.text());
        v.set(&format!("verdict_{id}"), verdict);
    }
    resolution(&mut v, s);
    noise(&mut v, s);
    span10(&mut v, s);
    slow_runs(&mut v, s);
    midspan(&mut v, s);
    fleet(&mut v, s);
    let (setups, fleets) = shipped_section::table_rows(sweeps);
    v.set("shipped_rows", setups);
    v.set("shipped_fleet_rows", fleets);
    let mut figs = String::new();
    for f in figures {
        let _ = writeln!(figs, "### {}\n\n![{}]({})\n", f.caption, f.caption, f.file);
    }
    v.set("figures", figs.trim_end());
    v.set("elements", m.beam_elements.to_string());
    v.set(
        "scheme",
        match m.scheme {
            Scheme::WilsonTheta { theta } => format!("Wilson-theta (theta = {theta})"),
            Scheme::NewmarkAverage => "Newmark average acceleration".to_string(),
        },
    );
    v.set("dt_ms", format!("{}", 1e3 * m.dt_s));
    v.set("sample_rate_hz", format!("{:.0}", 1.0 / m.dt_s));
    v.set(
        "band_percent",
        format!("{:.0}", 100.0 * m.band_half_fraction),
    );
    v.set("min_band_bins", format!("{}", m.min_band_half_bins));
    v.set(
        "wide_band_percent",
        format!("{:.0}", 100.0 * m.wide_band_half_fraction),
    );
    v.0
}

fn list<T>(xs: &[T], f: impl Fn(&T) -> String) -> String {
    xs.iter().map(f).collect::<Vec<_>>().join(", ")
}

fn opt(x: Option<f64>) -> String {
    x.map_or("-".to_string(), num)
}

fn claim_rows(claims: &[Claim]) -> String {
    let rows: Vec<String> = claims
        .iter()
        .map(|c| {
            format!(
                "| {} | {} | {} | {} | **{}** |",
                c.id,
                esc(&c.source),
                esc(&c.paper),
                esc(&c.ours),
                c.verdict.text()
            )
        })
        .collect();
    rows.join("\n")
}

fn verdict_rows(claims: &[Claim]) -> String {
    let rows: Vec<String> = claims
        .iter()
        .map(|c| {
            let parts = if c.parts.is_empty() {
                "-".to_string()
            } else {
                c.parts.join(", ")
            };
            format!(
                "- **{}** ({}): {}. Checked by: {parts}.",
                c.id,
                c.verdict.text(),
                c.criterion
            )
        })
        .collect();
    rows.join("\n")
}

fn find<'a>(s: &'a Summary, id: &str) -> Option<&'a Experiment> {
    s.experiments.iter().find(|e| e.id == id)
}

fn first_point<'a>(s: &'a Summary, id: &str) -> Option<&'a Point> {
    find(s, id)?.points.first()
}

fn table23_rows(s: &Summary) -> String {
    let (t2, t3, t3f, f7) = (
        find(s, "table2"),
        find(s, "table3"),
        find(s, "table3-fineroad"),
        find(s, "fig07-crack"),
    );
    let Some(t2) = t2 else {
        return String::new();
    };
    let cell = |e: Option<&Experiment>, k: usize| {
        opt(e.and_then(|e| e.points.get(k)).and_then(|p| p.peak_freq_hz))
    };
    let rows: Vec<String> = t2
        .points
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let paper = opt(t3
                .and_then(|e| e.points.get(k))
                .and_then(|q| q.paper_freq_hz));
            format!(
                "| {:.0} | {} | {} | {paper} | {} | {} | {} |",
                100.0 * p.crack_delta.unwrap_or(0.0),
                opt(p.expected_freq_hz),
                cell(Some(t2), k),
                cell(t3, k),
                cell(t3f, k),
                cell(f7, k)
            )
        })
        .collect();
    rows.join("\n")
}

/// The window and the bins around f1 at highway speed; the band's reach.
fn resolution(v: &mut Values, s: &Summary) {
    let p = first_point(s, "fig10-difference");
    let samples = p.and_then(|p| p.samples);
    let df = p.and_then(|p| p.df_hz);
    let f1 = p.and_then(|p| p.bridge_f1_hz);
    v.set(
        "window_samples",
        samples.map_or("-".into(), |n| n.to_string()),
    );
    v.set("df_fast_hz", opt(df));
    v.set("f1_hz", opt(f1));
    let (below, above) = match (df, f1) {
        (Some(df), Some(f1)) if df > 0.0 => {
            (Some((f1 / df).floor() * df), Some((f1 / df).ceil() * df))
        }
        _ => (None, None),
    };
    v.set("bin_below_f1_hz", opt(below));
    v.set("bin_above_f1_hz", opt(above));
    let split = f1.map(|f1| (f1, BASE_SPEED_MPS / (2.0 * BASE_SPAN_M)));
    v.set("split_low_hz", opt(split.map(|(f, d)| f - d)));
    v.set("split_high_hz", opt(split.map(|(f, d)| f + d)));
    v.set(
        "quarter_peak_hz",
        opt(first_point(s, "fig05-difference").and_then(|p| p.peak_freq_hz)),
    );
    v.set(
        "quarter_wide_peak_hz",
        opt(first_point(s, "fig05-difference-wideband").and_then(|p| p.peak_freq_hz)),
    );
    v.set("quarter_drop", drop_of(find(s, "fig05-difference")));
    v.set(
        "quarter_wide_drop",
        drop_of(find(s, "fig05-difference-wideband")),
    );
    let slow = first_point(s, "table3");
    v.set("df_slow_hz", opt(slow.and_then(|p| p.df_hz)));
    v.set(
        "slow_window_samples",
        slow.and_then(|p| p.samples)
            .map_or("-".into(), |n| n.to_string()),
    );
}

/// The peak's fall from the first to the last level, percent of the first.
fn drop_of(e: Option<&Experiment>) -> String {
    let peaks: Option<Vec<f64>> = e.and_then(|e| e.points.iter().map(|p| p.peak_psd).collect());
    match peaks.as_deref() {
        Some([first, .., last]) if *first != 0.0 => {
            format!("{:.1}", 100.0 * (first - last) / first)
        }
        _ => "-".to_string(),
    }
}

/// "k of n realisations (x %)" of a noisy experiment.
fn falls_of(e: Option<&Experiment>) -> String {
    match e.and_then(|e| Some((e.monotone_fraction?, e.realisations?))) {
        Some((frac, n)) => format!(
            "{} of {n} realisations ({:.0} %)",
            (frac * n as f64).round(),
            100.0 * frac
        ),
        None => "-".to_string(),
    }
}

fn noise(v: &mut Values, s: &Summary) {
    let (c, a) = (first_point(s, "fig14-roadC"), first_point(s, "fig14-roadA"));
    v.set("noise_floor_c", opt(c.and_then(|p| p.noise_floor_psd)));
    v.set("noise_floor_a", opt(a.and_then(|p| p.noise_floor_psd)));
    v.set("noise_peak_c", opt(c.and_then(|p| p.peak_psd)));
    v.set("noise_peak_a", opt(a.and_then(|p| p.peak_psd)));
    v.set("noise_falls_c", falls_of(find(s, "fig14-roadC")));
    v.set("noise_falls_a", falls_of(find(s, "fig14-roadA")));
}

fn span10(v: &mut Values, s: &Summary) {
    let p = first_point(s, "span-span10m");
    let hop = TrailerResonances::truck_trailer().wheel_hop_hz;
    v.set(
        "span10_samples",
        p.and_then(|p| p.samples)
            .map_or("-".into(), |n| n.to_string()),
    );
    v.set("span10_df_hz", opt(p.and_then(|p| p.df_hz)));
    v.set("span10_f1_hz", opt(p.and_then(|p| p.bridge_f1_hz)));
    v.set("span10_peak_hz", opt(p.and_then(|p| p.peak_freq_hz)));
    v.set("wheel_hop_hz", num(hop));
    let bins = p
        .and_then(|p| Some((p.bridge_f1_hz?, p.df_hz?)))
        .map(|(f1, df)| format!("{:.1}", (hop - f1).abs() / df));
    v.set("span10_hop_bins", bins.unwrap_or_else(|| "-".into()));
}

/// Crack depths (percent) whose 1 m/s peak bin is, and is not, the paper's.
fn matches(e: Option<&Experiment>) -> (String, String) {
    let Some(e) = e else {
        return ("-".into(), "-".into());
    };
    let (mut hit, mut miss) = (Vec::new(), Vec::new());
    for p in &e.points {
        let depth = format!("{:.0}", 100.0 * p.crack_delta.unwrap_or(0.0));
        match (p.peak_freq_hz, p.paper_freq_hz, p.df_hz) {
            (Some(ours), Some(paper), Some(df)) if df > 0.0 => {
                let bins = ((ours - paper) / df).round();
                if bins == 0.0 {
                    hit.push(depth);
                } else {
                    miss.push(format!("{depth} % ({bins:+.0} bins)"));
                }
            }
            _ => {}
        }
    }
    let none = || "none".to_string();
    (
        if hit.is_empty() {
            none()
        } else {
            hit.join(", ")
        },
        if miss.is_empty() {
            none()
        } else {
            miss.join(", ")
        },
    )
}

fn slow_runs(v: &mut Values, s: &Summary) {
    let (hit, miss) = matches(find(s, "table3"));
    v.set("slow_match", hit);
    v.set("slow_miss", miss);
    let (hit, miss) = matches(find(s, "table3-fineroad"));
    v.set("fine_match", hit);
    v.set("fine_miss", miss);
}

fn peak_freqs(e: Option<&Experiment>) -> String {
    e.map_or("-".into(), |e| {
        list(&e.points, |p| {
            p.peak_freq_hz.map_or("-".into(), |f| format!("{f:.2}"))
        })
    })
}

fn falls_text(e: Option<&Experiment>) -> &'static str {
    let peaks: Option<Vec<f64>> = e.and_then(|e| e.points.iter().map(|p| p.peak_psd).collect());
    match peaks {
        Some(p) if strictly_falling(&p) => "falls strictly",
        Some(_) => "does not fall strictly",
        None => "is missing",
    }
}

fn midspan(v: &mut Values, s: &Summary) {
    let rear = find(s, "fig10-midspan");
    let front = find(s, "fig10-midspan-front-window");
    v.set("midspan_rear_peaks", peak_freqs(rear));
    v.set("midspan_rear_falls", falls_text(rear));
    v.set("midspan_front_peaks", peak_freqs(front));
    v.set("midspan_front_falls", falls_text(front));
    v.set("difference_peaks", peak_freqs(find(s, "fig10-difference")));
}

fn fleet(v: &mut Values, s: &Summary) {
    let cv = first_point(s, "fig16-axle0.5pct")
        .and_then(|p| Some((p.peak_psd_std?, p.peak_psd_mean?)))
        .filter(|(_, mean)| *mean != 0.0)
        .map(|(std, mean)| format!("{:.0}", 100.0 * std / mean));
    v.set("fleet_cv_percent", cv.unwrap_or_else(|| "-".into()));
}
