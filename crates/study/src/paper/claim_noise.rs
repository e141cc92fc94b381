//! The paper's claims with 2 % measurement noise (Figs. 14, 15 and the omitted speed
//! figure) and on the fleet (Fig. 16).

use super::cases::{FLEET_AXLE_PERCENT, ROADS, SPANS_M, SPEEDS_MPS};
use super::claim_sweeps::{road_id, span_id};
use super::claims::{Claim, Draft, Facts, num, nums};
use super::experiments::strictly_falling;

/// The noise and fleet claims, in the paper's order.
pub fn all(f: &Facts) -> Vec<Claim> {
    vec![
        noise_speeds(f),
        noise_road_c(f),
        noise_short_spans(f),
        noise_long_spans(f),
        fleet_half_percent(f),
        fleet_one_percent(f),
    ]
}

/// (realisation-0 strictly falling, fraction of realisations strictly falling) of a noisy run.
fn noisy(f: &Facts, id: &str) -> Option<(bool, f64)> {
    let e = f.get(id)?;
    Some((strictly_falling(&f.peaks(id)?), e.monotone_fraction?))
}

fn noise_text(f: &Facts, ids: &[(String, String)]) -> Option<Vec<(String, bool, f64)>> {
    ids.iter()
        .map(|(id, name)| noisy(f, id).map(|(a, b)| (name.clone(), a, b)))
        .collect()
}

fn describe(rows: &[(String, bool, f64)], n: usize) -> String {
    rows.iter()
        .map(|(name, first, frac)| {
            format!(
                "{name}: realisation 1 {}, {:.0} % of {n} realisations strictly falling",
                if *first { "falls" } else { "does not fall" },
                100.0 * frac
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

fn realisations(f: &Facts, id: &str) -> usize {
    f.get(id).and_then(|e| e.realisations).unwrap_or(0)
}

fn noise_speeds(f: &Facts) -> Claim {
    let ids: Vec<(String, String)> = SPEEDS_MPS
        .iter()
        .map(|&v| (format!("fig11-noise-{v}mps"), format!("{v} m/s")))
        .collect();
    let n = realisations(f, "fig11-noise-20mps");
    let out = noise_text(f, &ids)
        .map(|rows| (rows.iter().all(|r| r.1 && r.2 >= 0.9), describe(&rows, n)));
    Draft {
        id: "C26",
        source: "Noise section (speeds, figure omitted in the paper)",
        paper: "With 2 % noise the falling trend holds at 14, 20 and 28 m/s.",
        parts: &[
            "fig11-noise-14mps",
            "fig11-noise-20mps",
            "fig11-noise-28mps",
        ],
        criterion: "first realisation strictly falling and >= 90 % of realisations strictly \
                    falling at every speed",
    }
    .judge(out)
}

fn noise_road_c(f: &Facts) -> Claim {
    let ids: Vec<(String, String)> = ROADS
        .iter()
        .map(|r| (road_id(true, r.letter()), format!("class {}", r.letter())))
        .collect();
    let n = realisations(f, "fig14-roadC");
    let out = noise_text(f, &ids).map(|rows| (rows[2].2 < 0.5, describe(&rows, n)));
    Draft {
        id: "C27",
        source: "Fig. 14",
        paper: "With 2 % noise the falling trend on the class C road is not reliable (the peak \
                does not change from 3 % to 4 %).",
        parts: &["fig14-roadA", "fig14-roadB", "fig14-roadC"],
        criterion: "fewer than half of the noise realisations on class C fall strictly",
    }
    .judge(out)
}

fn span_rows(f: &Facts) -> Option<Vec<(String, bool, f64)>> {
    let ids: Vec<(String, String)> = SPANS_M
        .iter()
        .map(|&s| (span_id(true, s), format!("{s} m")))
        .collect();
    noise_text(f, &ids)
}

fn noise_short_spans(f: &Facts) -> Claim {
    let n = realisations(f, "fig15-span15m");
    let out = span_rows(f).map(|rows| (rows[..2].iter().all(|r| r.2 >= 0.9), describe(&rows, n)));
    Draft {
        id: "C28",
        source: "Fig. 15",
        paper: "With 2 % noise the approach works for the shorter spans (10 m and 15 m).",
        parts: &["fig15-span10m", "fig15-span15m"],
        criterion: ">= 90 % of noise realisations strictly falling on 10 m and on 15 m",
    }
    .judge(out)
}

fn noise_long_spans(f: &Facts) -> Claim {
    let n = realisations(f, "fig15-span20m");
    let out = span_rows(f).map(|rows| (rows[2..].iter().all(|r| r.2 < 0.5), describe(&rows, n)));
    Draft {
        id: "C29",
        source: "Fig. 15, Conclusions",
        paper: "With 2 % noise the approach is insensitive on the longer spans (20 m, 25 m).",
        parts: &["fig15-span20m", "fig15-span25m"],
        criterion: "fewer than half of the noise realisations strictly falling on 20 m and on 25 m",
    }
    .judge(out)
}

fn fleet_id(axle_percent: f64) -> String {
    format!("fig16-axle{axle_percent}pct")
}

/// (means strictly falling, largest adjacent Welch p, mean coefficient of variation %).
fn fleet_facts(f: &Facts, axle_percent: f64) -> Option<(bool, f64, f64, String)> {
    let id = fleet_id(axle_percent);
    let e = f.get(&id)?;
    let means = f.peaks(&id)?;
    let worst_p = e
        .level_tests
        .iter()
        .map(|t| t.welch_p.unwrap_or(1.0))
        .fold(0.0, f64::max);
    let cvs: Vec<f64> = e
        .points
        .iter()
        .filter_map(|p| Some(100.0 * p.peak_psd_std? / p.peak_psd_mean?))
        .collect();
    let cv = cvs.iter().sum::<f64>() / cvs.len().max(1) as f64;
    let text = format!(
        "{axle_percent} % axle scatter, {} vehicles: mean peak {} (m/s²)²/Hz, mean CV {cv:.1} %, \
         adjacent-level Welch p <= {}, {:.0} % of vehicles strictly falling",
        e.realisations.unwrap_or(0),
        nums(&means),
        num(worst_p),
        100.0 * e.monotone_fraction.unwrap_or(0.0)
    );
    Some((strictly_falling(&means), worst_p, cv, text))
}

fn fleet_half_percent(f: &Facts) -> Claim {
    let out =
        fleet_facts(f, FLEET_AXLE_PERCENT[0]).map(|(falls, p, _, text)| (falls && p < 0.05, text));
    Draft {
        id: "C30",
        source: "Fig. 16",
        paper: "With 10 % overall and 0.5 % between-axle scatter in a fleet of 50, the damping \
                change is detected quite effectively.",
        parts: &["fig16-axle0.5pct"],
        criterion: "fleet-mean peak strictly falling and every adjacent pair of damping levels \
                    separated at Welch p < 0.05",
    }
    .judge(out)
}

fn fleet_one_percent(f: &Facts) -> Claim {
    let out = (|| {
        let (_, p_half, cv_half, _) = fleet_facts(f, FLEET_AXLE_PERCENT[0])?;
        let (_, p_one, cv_one, text) = fleet_facts(f, FLEET_AXLE_PERCENT[1])?;
        Some((
            p_one > p_half && cv_one > cv_half,
            format!(
                "{text}; against 0.5 %: worst p {} vs {}, CV {cv_one:.1} % vs {cv_half:.1} %",
                num(p_one),
                num(p_half)
            ),
        ))
    })();
    Draft {
        id: "C31",
        source: "Fig. 16",
        paper: "With 1 % between-axle scatter the method is less effective than with 0.5 %.",
        parts: &["fig16-axle1pct", "fig16-axle0.5pct"],
        criterion: "larger worst adjacent-level p-value and larger scatter (CV) than at 0.5 %",
    }
    .judge(out)
}
