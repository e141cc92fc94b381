//! The paper's claims on the sweeps: speed (Fig. 11), road class (Fig. 12), other road
//! profiles, span, the same with 2 % noise (Figs. 14, 15), and the fleet (Fig. 16).

use super::cases::{ROADS, SPANS_M, SPEEDS_MPS};
use super::claims::{Claim, Draft, Facts, drop_percent, nums, pcts, steps};
use super::experiments::strictly_falling;

/// The sweep claims, in the paper's order.
pub fn all(f: &Facts) -> Vec<Claim> {
    vec![
        speeds_fall(f),
        speeds_low_damping(f),
        speeds_best_20(f),
        roads_fall(f),
        roads_absolute(f),
        roads_percent(f),
        road_seeds(f),
        spans_fall(f),
        spans_shorter(f),
    ]
}

fn speed_id(v: f64) -> String {
    format!("fig11-{v}mps")
}

/// Each id's peaks strictly falling; the text lists them.
fn all_fall(f: &Facts, ids: &[(String, String)]) -> Option<(bool, String)> {
    let mut ok = true;
    let mut parts = Vec::new();
    for (id, name) in ids {
        let p = f.peaks(id)?;
        let falls = strictly_falling(&p);
        ok &= falls;
        parts.push(format!(
            "{name}: {} (drop {:.1} %{})",
            nums(&p),
            drop_percent(&p),
            if falls { "" } else { ", NOT strictly falling" }
        ));
    }
    Some((ok, parts.join("; ")))
}

fn speeds_fall(f: &Facts) -> Claim {
    let ids: Vec<(String, String)> = SPEEDS_MPS
        .iter()
        .map(|&v| (speed_id(v), format!("{v} m/s")))
        .collect();
    Draft {
        id: "C17",
        source: "Fig. 11",
        paper: "For each speed (14, 20, 28 m/s) the peak PSD decreases as bridge damping increases.",
        parts: &["fig11-14mps", "fig11-20mps", "fig11-28mps"],
        criterion: "peak PSD strictly falling over 0-5 % at every speed",
    }
    .judge(all_fall(f, &ids))
}

fn speeds_low_damping(f: &Facts) -> Claim {
    let out = (|| {
        let mut ok = true;
        let mut parts = Vec::new();
        for &v in &SPEEDS_MPS {
            let s = steps(&f.peaks(&speed_id(v))?);
            ok &= strictly_falling(&s);
            parts.push(format!("{v} m/s: {}", nums(&s)));
        }
        Some((ok, format!("decrease per 1 % step: {}", parts.join("; "))))
    })();
    Draft {
        id: "C18",
        source: "Fig. 11",
        paper: "The peak PSD is more sensitive to damping changes at low damping and less at high \
                damping.",
        parts: &["fig11-14mps", "fig11-20mps", "fig11-28mps"],
        criterion: "the decrease per 1 % damping step strictly shrinks with damping at every speed",
    }
    .judge(out)
}

fn speeds_best_20(f: &Facts) -> Claim {
    let out = (|| {
        let mut abs = Vec::new();
        let mut rel = Vec::new();
        for &v in &SPEEDS_MPS {
            let p = f.peaks(&speed_id(v))?;
            abs.push(p[0] - p[1]);
            rel.push(100.0 * (p[0] - p[1]) / p[0]);
        }
        let best = |xs: &[f64]| {
            xs.iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map_or(0.0, |(i, _)| SPEEDS_MPS[i])
        };
        Some((
            best(&abs) == 20.0,
            format!(
                "decrease 0 -> 1 % at 14/20/28 m/s: {} (m/s²)²/Hz (largest at {} m/s); relative \
                 {} % (largest at {} m/s)",
                nums(&abs),
                best(&abs),
                pcts(&rel),
                best(&rel)
            ),
        ))
    })();
    Draft {
        id: "C19",
        source: "Fig. 11",
        paper: "Sensitivity to damping is greatest at the highway speed of 20 m/s.",
        parts: &["fig11-14mps", "fig11-20mps", "fig11-28mps"],
        criterion: "the absolute decrease 0 -> 1 % is largest at 20 m/s",
    }
    .judge(out)
}

pub(super) fn road_id(noisy: bool, letter: char) -> String {
    format!("fig{}-road{letter}", if noisy { "14" } else { "12" })
}

fn roads_fall(f: &Facts) -> Claim {
    let ids: Vec<(String, String)> = ROADS
        .iter()
        .map(|r| (road_id(false, r.letter()), format!("class {}", r.letter())))
        .collect();
    Draft {
        id: "C20",
        source: "Fig. 12",
        paper: "On roads of class A, B and C the peak PSD falls as damping rises.",
        parts: &["fig12-roadA", "fig12-roadB", "fig12-roadC"],
        criterion: "peak PSD strictly falling over 0-5 % for every class",
    }
    .judge(all_fall(f, &ids))
}

/// (absolute drop, percent drop) 0 -> 5 % per road class A, B, C.
fn road_drops(f: &Facts) -> Option<(Vec<f64>, Vec<f64>)> {
    let mut abs = Vec::new();
    let mut rel = Vec::new();
    for r in &ROADS {
        let p = f.peaks(&road_id(false, r.letter()))?;
        abs.push(p.first()? - p.last()?);
        rel.push(drop_percent(&p));
    }
    Some((abs, rel))
}

fn roads_absolute(f: &Facts) -> Claim {
    let out = road_drops(f).map(|(abs, _)| {
        let rev: Vec<f64> = abs.iter().rev().copied().collect();
        (
            strictly_falling(&rev),
            format!(
                "peak PSD drop 0 -> 5 % for A, B, C: {} (m/s²)²/Hz",
                nums(&abs)
            ),
        )
    });
    Draft {
        id: "C21",
        source: "Fig. 12",
        paper: "Absolute changes in peak PSD with damping are greater on rougher roads.",
        parts: &["fig12-roadA", "fig12-roadB", "fig12-roadC"],
        criterion: "absolute drop 0 -> 5 % grows strictly from A to B to C",
    }
    .judge(out)
}

fn roads_percent(f: &Facts) -> Claim {
    let out = road_drops(f).map(|(_, rel)| {
        (
            strictly_falling(&rel),
            format!("relative drop 0 -> 5 % for A, B, C: {} %", pcts(&rel)),
        )
    });
    Draft {
        id: "C22",
        source: "Fig. 12",
        paper: "Percentage changes in peak PSD with damping are greater on smoother roads.",
        parts: &["fig12-roadA", "fig12-roadB", "fig12-roadC"],
        criterion: "relative drop 0 -> 5 % shrinks strictly from A to B to C",
    }
    .judge(out)
}

fn road_seeds(f: &Facts) -> Claim {
    let ids: Vec<(String, String)> = f
        .summary
        .experiments
        .iter()
        .filter(|e| e.figure == "road-seeds")
        .map(|e| (e.id.clone(), e.id.replace("road-seed-", "seed ")))
        .collect();
    let out = if ids.is_empty() {
        None
    } else {
        all_fall(f, &ids)
    };
    Draft {
        id: "C23",
        source: "Road roughness section",
        paper: "Other randomly generated road profiles have no effect on the effectiveness of the \
                approach.",
        parts: &["road-seed-*"],
        criterion: "peak PSD strictly falling 0-5 % on every other class A profile",
    }
    .judge(out)
}

pub(super) fn span_id(noisy: bool, span: f64) -> String {
    format!("{}-span{span}m", if noisy { "fig15" } else { "span" })
}

fn spans_fall(f: &Facts) -> Claim {
    let ids: Vec<(String, String)> = SPANS_M
        .iter()
        .map(|&s| (span_id(false, s), format!("{s} m")))
        .collect();
    Draft {
        id: "C24",
        source: "Span section",
        paper: "Changes in peak PSD are detected for changes in damping on every span (10, 15, \
                20, 25 m).",
        parts: &[
            "span-span10m",
            "span-span15m",
            "span-span20m",
            "span-span25m",
        ],
        criterion: "peak PSD strictly falling over 0-5 % on every span",
    }
    .judge(all_fall(f, &ids))
}

fn spans_shorter(f: &Facts) -> Claim {
    let out = (|| {
        let rel: Vec<f64> = SPANS_M
            .iter()
            .map(|&s| f.peaks(&span_id(false, s)).map(|p| drop_percent(&p)))
            .collect::<Option<_>>()?;
        Some((
            strictly_falling(&rel),
            format!("relative drop 0 -> 5 % for 10/15/20/25 m: {} %", pcts(&rel)),
        ))
    })();
    Draft {
        id: "C25",
        source: "Span section, Conclusions",
        paper: "The peak PSD is more sensitive to damping on shorter spans.",
        parts: &[
            "span-span10m",
            "span-span15m",
            "span-span20m",
            "span-span25m",
        ],
        criterion: "relative drop 0 -> 5 % shrinks strictly with span",
    }
    .judge(out)
}
