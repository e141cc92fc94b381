//! The paper's claims as checkable statements: each names the study part (experiment ids in
//! summary.json) that checks it, states our numbers, and gives a verdict. The claims
//! themselves are listed in [`super::claim_list`].

use serde::Serialize;

use super::experiments::{Experiment, Point, Summary, strictly_falling};

/// The outcome of checking one claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Held,
    NotHeld,
    /// The study run did not include the part that checks it (quick mode), or the paper's
    /// experiment is not reproduced at all.
    NotRun,
}

impl Verdict {
    pub fn of(held: bool) -> Self {
        if held { Self::Held } else { Self::NotHeld }
    }

    pub fn text(self) -> &'static str {
        match self {
            Self::Held => "held",
            Self::NotHeld => "not held",
            Self::NotRun => "not run",
        }
    }
}

/// One claim of the paper and our verdict.
#[derive(Debug, Clone, Serialize)]
pub struct Claim {
    pub id: String,
    /// Where in the paper.
    pub source: String,
    /// The claim, in the paper's sense.
    pub paper: String,
    /// Experiment ids (summary.json) that check it.
    pub parts: Vec<String>,
    /// Our numbers.
    pub ours: String,
    /// How "held" was decided.
    pub criterion: String,
    pub verdict: Verdict,
}

/// Read access to the summary for the claim checks.
pub struct Facts<'a> {
    pub summary: &'a Summary,
}

impl<'a> Facts<'a> {
    pub fn get(&self, id: &str) -> Option<&'a Experiment> {
        self.summary.experiments.iter().find(|e| e.id == id)
    }

    pub fn points(&self, id: &str) -> Option<&'a [Point]> {
        self.get(id).map(|e| e.points.as_slice())
    }

    /// Peak PSD of every point.
    pub fn peaks(&self, id: &str) -> Option<Vec<f64>> {
        self.points(id)?.iter().map(|p| p.peak_psd).collect()
    }

    /// Peak (bin) frequency of every point.
    pub fn freqs(&self, id: &str) -> Option<Vec<f64>> {
        self.points(id)?.iter().map(|p| p.peak_freq_hz).collect()
    }

    pub fn df_hz(&self, id: &str) -> Option<f64> {
        self.points(id)?.first()?.df_hz
    }

    pub fn f1_hz(&self, id: &str) -> Option<f64> {
        self.points(id)?.first()?.bridge_f1_hz
    }
}

/// Relative drop from the first to the last value, percent.
pub fn drop_percent(xs: &[f64]) -> f64 {
    match (xs.first(), xs.last()) {
        (Some(&a), Some(&b)) if a != 0.0 => 100.0 * (a - b) / a,
        _ => f64::NAN,
    }
}

/// (max - min) / max, percent.
pub fn spread_percent(xs: &[f64]) -> f64 {
    let max = xs.iter().copied().fold(f64::MIN, f64::max);
    let min = xs.iter().copied().fold(f64::MAX, f64::min);
    if max > 0.0 {
        100.0 * (max - min) / max
    } else {
        f64::NAN
    }
}

/// Successive differences x[k] - x[k + 1] (the decrease per damping step).
pub fn steps(xs: &[f64]) -> Vec<f64> {
    xs.windows(2).map(|w| w[0] - w[1]).collect()
}

/// Whether the peaks fall strictly and every peak lies within one bin of f1.
pub fn falls_at_f1(f: &Facts, id: &str) -> Option<(bool, bool)> {
    let peaks = f.peaks(id)?;
    let freqs = f.freqs(id)?;
    let (df, f1) = (f.df_hz(id)?, f.f1_hz(id)?);
    let near = freqs.iter().all(|x| (x - f1).abs() <= df + 1e-9);
    Some((strictly_falling(&peaks), near))
}

/// Short number formatting for the report.
pub fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".into()
    } else if !(1e-2..1e4).contains(&a) {
        format!("{x:.3e}")
    } else {
        format!("{x:.4}")
    }
}

/// A list of numbers.
pub fn nums(xs: &[f64]) -> String {
    xs.iter().map(|&x| num(x)).collect::<Vec<_>>().join(", ")
}

/// A list of percentages, one decimal.
pub fn pcts(xs: &[f64]) -> String {
    xs.iter()
        .map(|x| format!("{x:.1}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Builder of a claim with its verdict.
pub struct Draft {
    pub id: &'static str,
    pub source: &'static str,
    pub paper: &'static str,
    pub parts: &'static [&'static str],
    pub criterion: &'static str,
}

impl Draft {
    /// The claim with our numbers and verdict, or "not run" when the facts are missing.
    pub fn judge(self, outcome: Option<(bool, String)>) -> Claim {
        let (verdict, ours) = match outcome {
            Some((held, ours)) => (Verdict::of(held), ours),
            None if self.parts.is_empty() => {
                (Verdict::NotRun, "not reproduced by this study".to_string())
            }
            None => (
                Verdict::NotRun,
                "this run did not include the experiments that check it".to_string(),
            ),
        };
        Claim {
            id: self.id.to_string(),
            source: self.source.to_string(),
            paper: self.paper.to_string(),
            parts: self.parts.iter().map(|s| s.to_string()).collect(),
            ours,
            criterion: self.criterion.to_string(),
            verdict,
        }
    }
}

/// Checks every claim.
pub fn check(summary: &Summary) -> Vec<Claim> {
    super::claim_list::all(&Facts { summary })
}
