//! The sweep figures (Figs. 11, 12, 14-16, the span study and the other road profiles): peak
//! PSD against damping, with noise realisations and fleet spread as error bars.

use std::path::Path;

use anyhow::{Context, Result};

use super::figures::{FigureFile, peaks_panel, rows, spread_panel};
use super::plot::{Panel, Series, Style, figure};

/// Draws the sweep figures into `out`.
pub fn draw(s: &super::experiments::Summary, out: &Path) -> Result<Vec<FigureFile>> {
    let mut files = Vec::new();
    let mut add = |name: &str, caption: &str, draw: &dyn Fn(&Path) -> Result<()>| -> Result<()> {
        draw(&out.join(name)).with_context(|| format!("drawing {name}"))?;
        files.push(FigureFile {
            file: name.to_string(),
            caption: caption.to_string(),
        });
        Ok(())
    };
    let speeds: Vec<(String, String)> = [14.0, 20.0, 28.0]
        .iter()
        .map(|v| (format!("fig11-{v}mps"), format!("{v} m/s")))
        .collect();
    add(
        "fig11_speeds.png",
        "Fig. 11: decrease of peak PSD per 1 % damping step for three speeds",
        &|p| {
            let r = rows(s, &speeds)?;
            let mut a = Panel::new(
                "(a) decrease of peak PSD per 1 % damping step",
                "Damping step starts at [%]",
                "Decrease in peak PSD [(m/s²)²/Hz]",
            );
            for (i, (e, label)) in r.iter().enumerate() {
                let pts = e
                    .points
                    .windows(2)
                    .filter_map(|w| Some((w[0].damping_percent, w[0].peak_psd? - w[1].peak_psd?)))
                    .collect();
                a.series
                    .push(Series::new(label.clone(), pts, Style::LineMarkers, i));
            }
            let b = peaks_panel(&r, "(b) peak PSD relative to 0 % damping", true);
            figure(
                p,
                "Fig. 11: speed sensitivity, 15 m, class A, no noise",
                &[a, b],
                1,
                2,
            )
        },
    )?;
    let sweep = |prefix: &str, noisy: bool| -> Vec<(String, String)> {
        match prefix {
            "road" => ['A', 'B', 'C']
                .iter()
                .map(|c| {
                    (
                        format!("fig{}-road{c}", if noisy { "14" } else { "12" }),
                        format!("class {c}"),
                    )
                })
                .collect(),
            "span" => [10.0, 15.0, 20.0, 25.0]
                .iter()
                .map(|m| {
                    (
                        format!("{}-span{m}m", if noisy { "fig15" } else { "span" }),
                        format!("{m} m"),
                    )
                })
                .collect(),
            _ => [14.0, 20.0, 28.0]
                .iter()
                .map(|v| (format!("fig11-noise-{v}mps"), format!("{v} m/s")))
                .collect(),
        }
    };
    for (name, caption, title, ids) in [
        (
            "fig12_roads.png",
            "Fig. 12: peak PSD against damping, road classes A, B, C",
            "Fig. 12: road classes, 20 m/s, 15 m, no noise",
            sweep("road", false),
        ),
        (
            "span_study.png",
            "Span study (no figure in the paper): peak PSD against damping, 10-25 m",
            "Span study: 20 m/s, class A, no noise",
            sweep("span", false),
        ),
    ] {
        add(name, caption, &|p| {
            let r = rows(s, &ids)?;
            figure(
                p,
                title,
                &[
                    peaks_panel(&r, "(a) peak PSD", false),
                    peaks_panel(&r, "(b) relative to 0 % damping", true),
                ],
                1,
                2,
            )
        })?;
    }
    for (name, caption, title, ids) in [
        (
            "fig11_speeds_noise.png",
            "Speeds with 2 % noise (omitted in the paper)",
            "Speeds with 2 % noise: 15 m, class A",
            sweep("speed", true),
        ),
        (
            "fig14_roads_noise.png",
            "Fig. 14: road classes with 2 % noise",
            "Fig. 14: road classes with 2 % noise, 20 m/s, 15 m",
            sweep("road", true),
        ),
        (
            "fig15_spans_noise.png",
            "Fig. 15: spans with 2 % noise",
            "Fig. 15: spans with 2 % noise, 20 m/s, class A",
            sweep("span", true),
        ),
    ] {
        add(name, caption, &|p| {
            let r = rows(s, &ids)?;
            let n = r.first().and_then(|(e, _)| e.realisations).unwrap_or(0);
            figure(
                p,
                title,
                &[
                    peaks_panel(&r, "(a) one noise realisation", false),
                    spread_panel(&r, &format!("(b) mean ± 1 std over {n} realisations")),
                ],
                1,
                2,
            )
        })?;
    }
    add(
        "fig16_fleet.png",
        "Fig. 16: fleet mean ± one standard deviation of the peak PSD",
        &|p| {
            let ids: Vec<(String, String)> = [0.5, 1.0]
                .iter()
                .map(|a| (format!("fig16-axle{a}pct"), format!("{a} % axle scatter")))
                .collect();
            let r = rows(s, &ids)?;
            let n = r.first().and_then(|(e, _)| e.realisations).unwrap_or(0);
            figure(
                p,
                &format!(
                    "Fig. 16: fleet of {n} truck-trailers, 10 % overall scatter, 20 m/s, 15 m, class A"
                ),
                &[spread_panel(&r, "mean ± 1 std (shifted apart along x)")],
                1,
                1,
            )
        },
    )?;
    let seeds: Vec<(String, String)> = s
        .experiments
        .iter()
        .filter(|e| e.figure == "road-seeds" || e.id == "fig12-roadA")
        .map(|e| {
            (
                e.id.clone(),
                if e.id == "fig12-roadA" {
                    "base profile".to_string()
                } else {
                    e.id.replace("road-seed-", "seed ")
                },
            )
        })
        .collect();
    if seeds.len() > 1 {
        add(
            "road_seeds.png",
            "Other random class A profiles (the paper: no effect)",
            &|p| {
                let r = rows(s, &seeds)?;
                figure(
                    p,
                    "Other class A road profiles: 20 m/s, 15 m, no noise",
                    &[
                        peaks_panel(&r, "(a) peak PSD", false),
                        peaks_panel(&r, "(b) relative to 0 % damping", true),
                    ],
                    1,
                    2,
                )
            },
        )?;
    }
    Ok(files)
}
