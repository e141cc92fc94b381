//! The choice of the indicator, made on the training worlds only: among the indicators whose
//! worst false-alarm rate over every pair of baseline season and current season stays at or
//! below the plan's bound, the one that detects the headline change best with baseline and
//! current set in the same season; if none stays below the bound, the one whose worst
//! false-alarm rate is lowest. The held-out worlds never enter it.

use serde::Serialize;

use super::alarm::Indicator;
use super::cases::{HEADLINE_STATE, Plan};
use super::trials::{CellResult, pooled};

/// One indicator's training figures.
#[derive(Debug, Clone, Serialize)]
pub struct Candidate {
    pub indicator: Indicator,
    pub shipped: bool,
    /// Highest false-alarm rate over season pairs (unchanged bridge).
    pub worst_false_alarm: Option<f64>,
    /// Which pair, as [baseline season, current season] indices.
    pub worst_pair: Option<[usize; 2]>,
    /// Detection of the headline change, same season, pooled over seasons.
    pub detection: Option<f64>,
    pub admissible: bool,
}

/// The training figures and the indicator chosen from them.
#[derive(Debug, Clone, Serialize)]
pub struct Choice {
    pub candidates: Vec<Candidate>,
    pub chosen: Indicator,
    /// Whether any indicator met the false-alarm bound on the training worlds.
    pub any_admissible: bool,
}

/// Chooses among `indicators` from the training `results` at `plan.choice_crossings`.
pub fn choose(plan: &Plan, results: &[CellResult], indicators: &[Indicator]) -> Choice {
    let n = plan.choice_crossings;
    let candidates: Vec<Candidate> = indicators
        .iter()
        .map(|&ind| {
            let mut worst: Option<(f64, [usize; 2])> = None;
            for r in results
                .iter()
                .filter(|r| r.indicator == ind && r.cell.state == 0 && r.cell.crossings == n)
            {
                if let Some(a) = r.alarms
                    && worst.is_none_or(|(w, _)| a.rate > w)
                {
                    worst = Some((a.rate, [r.cell.baseline_season, r.cell.current_season]));
                }
            }
            let detection = pooled(results, ind, |c| {
                c.state == HEADLINE_STATE
                    && c.crossings == n
                    && c.baseline_season == c.current_season
            })
            .map(|p| p.rate);
            let admissible =
                worst.is_some_and(|(w, _)| w <= plan.choice_max_false_alarm) && detection.is_some();
            Candidate {
                indicator: ind,
                shipped: ind.is_shipped(),
                worst_false_alarm: worst.map(|w| w.0),
                worst_pair: worst.map(|w| w.1),
                detection,
                admissible,
            }
        })
        .collect();
    let any_admissible = candidates.iter().any(|c| c.admissible);
    let key = |c: &Candidate| -> f64 {
        if any_admissible {
            if c.admissible {
                c.detection.unwrap_or(f64::NEG_INFINITY)
            } else {
                f64::NEG_INFINITY
            }
        } else {
            -c.worst_false_alarm.unwrap_or(f64::INFINITY)
        }
    };
    let chosen = candidates
        .iter()
        .fold(None::<&Candidate>, |best, c| match best {
            Some(b) if key(b) >= key(c) => Some(b),
            _ => Some(c),
        })
        .map_or(Indicator::Shipped, |c| c.indicator);
    Choice {
        candidates,
        chosen,
        any_admissible,
    }
}
