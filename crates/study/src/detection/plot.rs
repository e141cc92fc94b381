//! The study's PNG figures, each readable without the report: categorical axes (bridge states,
//! seasons) are labelled by name, one category per tick, and their marks are never joined by
//! lines; every mark is a held-out rate with its 95 % Wilson interval as a vertical bar; the
//! legend says what each colour is; axes carry units.

use std::path::Path;

use anyhow::{Result, anyhow};
use plotters::prelude::*;

use super::alarm::Indicator;
use super::cases::{HEADLINE_STATE, SEASONS, STATES};
use super::report::{HeadRow, Study, head_rows};
use super::trials::pooled;
use crate::plot_style::{FONT, colour, ensure_font};
use driveby_dsp::roc::Proportion;

fn e<E: std::fmt::Display>(what: &'static str) -> impl Fn(E) -> anyhow::Error {
    move |err| anyhow!("{what}: {err}")
}

/// One series of marks: label, colour and (x, rate, lo, hi) per mark.
struct Series {
    label: String,
    colour: RGBColor,
    marks: Vec<(f64, f64, f64, f64)>,
    joined: bool,
}

struct Figure<'a> {
    title: String,
    x_desc: &'a str,
    y_desc: &'a str,
    /// Category names (x = 0, 1, ...), or empty for a numeric x axis over `x_range`.
    categories: Vec<String>,
    x_range: (f64, f64),
    y_max: f64,
    /// Horizontal reference lines: value and legend label.
    refs: Vec<(f64, String)>,
    series: Vec<Series>,
}

fn draw(path: &Path, f: &Figure) -> Result<()> {
    ensure_font()?;
    let size = (900u32, 520u32);
    let mut rgb = vec![0u8; 3 * size.0 as usize * size.1 as usize];
    draw_into(&mut rgb, size, f)?;
    crate::paper::plot::write_png(path, size, &rgb)
}

fn draw_into(rgb: &mut [u8], size: (u32, u32), f: &Figure) -> Result<()> {
    let root = BitMapBackend::with_buffer(rgb, size).into_drawing_area();
    root.fill(&WHITE).map_err(e("background"))?;
    let (x0, x1) = if f.categories.is_empty() {
        f.x_range
    } else {
        (-0.5, f.categories.len() as f64 - 0.5)
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(&f.title, (FONT, 18))
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, 0.0..f.y_max)
        .map_err(e("chart"))?;
    let cats = f.categories.clone();
    let x_fmt = move |v: &f64| -> String {
        if cats.is_empty() {
            format!("{v:.0}")
        } else {
            let k = v.round();
            if (v - k).abs() < 1e-6 && k >= 0.0 {
                cats.get(k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        }
    };
    let y_fmt = |v: &f64| format!("{:.0}", 100.0 * v);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(f.x_desc)
        .y_desc(f.y_desc)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .light_line_style(RGBColor(235, 235, 235));
    if !f.categories.is_empty() {
        mesh.x_labels(4 * f.categories.len() + 1).disable_x_mesh();
    }
    mesh.draw().map_err(e("axes"))?;
    for (k, (y, label)) in f.refs.iter().enumerate() {
        let col = RGBColor(120, 120, 120);
        let style = ShapeStyle::from(&col).stroke_width(1 + k as u32);
        chart
            .draw_series(DashedLineSeries::new(vec![(x0, *y), (x1, *y)], 6, 4, style))
            .map_err(e("reference"))?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
    }
    for s in &f.series {
        let col = s.colour;
        if s.joined {
            chart
                .draw_series(LineSeries::new(s.marks.iter().map(|m| (m.0, m.1)), col))
                .map_err(e("line"))?;
        }
        chart
            .draw_series(
                s.marks.iter().map(|&(x, _, lo, hi)| {
                    ErrorBar::new_vertical(x, lo, (lo + hi) / 2.0, hi, col, 6)
                }),
            )
            .map_err(e("interval"))?;
        chart
            .draw_series(
                s.marks
                    .iter()
                    .map(|&(x, y, _, _)| Circle::new((x, y), 5, col.filled())),
            )
            .map_err(e("marks"))?
            .label(s.label.clone())
            .legend(move |(x, y)| Circle::new((x + 9, y), 5, col.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font((FONT, 13))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(e("legend"))?;
    root.present().map_err(e("rendering"))?;
    Ok(())
}

fn mark(x: f64, p: Option<Proportion>) -> Option<(f64, f64, f64, f64)> {
    p.map(|p| (x, p.rate, p.lo, p.hi))
}

/// Detection per bridge state (categories) at each number of crossings, same season.
fn change_sizes(out: &Path, study: &Study, ind: Indicator) -> Result<()> {
    let plan = &study.plan;
    let case = &plan.cases[plan.headline_case];
    let results = study
        .heldout
        .get(plan.headline_case)
        .map_or(&[][..], Vec::as_slice);
    let k = case.crossings.len() as f64;
    let series = case
        .crossings
        .iter()
        .enumerate()
        .map(|(j, &n)| Series {
            label: format!("{n} crossings per state"),
            colour: colour(j + 1),
            marks: case
                .states
                .iter()
                .enumerate()
                .filter_map(|(i, &s)| {
                    let dx = (j as f64 - (k - 1.0) / 2.0) * 0.12;
                    mark(
                        i as f64 + dx,
                        pooled(results, ind, |c| {
                            c.state == s
                                && c.crossings == n
                                && c.baseline_season == c.current_season
                        }),
                    )
                })
                .collect(),
            joined: false,
        })
        .collect();
    draw(
        &out.join("change_sizes.png"),
        &Figure {
            title: format!(
                "Alarms per bridge state, {} m span, class {}, held-out worlds, `{}`",
                case.span_m,
                case.road.letter(),
                ind.id()
            ),
            x_desc: "state of the bridge when the current set was driven (unchanged: false alarms)",
            y_desc: "alarm rate, % of trials",
            categories: case
                .states
                .iter()
                .map(|&s| STATES[s].label.to_string())
                .collect(),
            x_range: (0.0, 1.0),
            y_max: 1.05,
            refs: vec![
                (
                    plan.required_detection,
                    format!("goal: {:.0} % detection", 100.0 * plan.required_detection),
                ),
                (
                    plan.false_alarm_rate,
                    format!(
                        "alarm set for {:.0} % false alarms",
                        100.0 * plan.false_alarm_rate
                    ),
                ),
            ],
            series,
        },
    )
}

/// False alarms per baseline season (categories), one mark per current season.
fn seasons(out: &Path, study: &Study, ind: Indicator) -> Result<()> {
    let plan = &study.plan;
    let results = study
        .heldout
        .get(plan.headline_case)
        .map_or(&[][..], Vec::as_slice);
    let n = plan.choice_crossings;
    let k = plan.seasons.len() as f64;
    let mut y_max: f64 = 0.2;
    let series: Vec<Series> = plan
        .seasons
        .iter()
        .enumerate()
        .map(|(j, &t)| Series {
            label: format!("current set in {}", SEASONS[t].id),
            colour: colour(j + 1),
            marks: plan
                .seasons
                .iter()
                .enumerate()
                .filter_map(|(i, &b)| {
                    let dx = (j as f64 - (k - 1.0) / 2.0) * 0.14;
                    mark(
                        i as f64 + dx,
                        pooled(results, ind, |c| {
                            c.state == 0
                                && c.crossings == n
                                && c.baseline_season == b
                                && c.current_season == t
                        }),
                    )
                })
                .collect(),
            joined: false,
        })
        .collect();
    for s in &series {
        for m in &s.marks {
            y_max = y_max.max(m.3 * 1.1);
        }
    }
    draw(
        &out.join(format!("seasonal_false_alarms_{}.png", ind.id())),
        &Figure {
            title: format!(
                "False alarms on the unchanged bridge, {n} crossings per state, `{}`",
                ind.id()
            ),
            x_desc: "season the baseline was learned in",
            y_desc: "false-alarm rate, % of trials",
            categories: plan
                .seasons
                .iter()
                .map(|&s| SEASONS[s].id.to_string())
                .collect(),
            x_range: (0.0, 1.0),
            y_max: y_max.min(1.05),
            refs: vec![(
                plan.false_alarm_rate,
                format!("alarm set for {:.0} %", 100.0 * plan.false_alarm_rate),
            )],
            series,
        },
    )
}

/// Reads one rate off a headline row.
type Pick = fn(&HeadRow) -> Option<Proportion>;

/// Detection of the headline change and false alarms against the number of crossings.
fn crossings(out: &Path, study: &Study) -> Result<()> {
    let plan = &study.plan;
    let case = &plan.cases[plan.headline_case];
    let results = study
        .heldout
        .get(plan.headline_case)
        .map_or(&[][..], Vec::as_slice);
    let rows = head_rows(
        results,
        study.choice.chosen,
        &case.crossings,
        HEADLINE_STATE,
    );
    let pick: [(&str, Pick); 4] = [
        ("2 -> 3 % detected, same season", |r| r.same_detection),
        ("2 -> 3 % detected, one season later", |r| r.next_detection),
        ("false alarms, same season", |r| r.same_false_alarm),
        ("false alarms, one season later", |r| r.next_false_alarm),
    ];
    let series = pick
        .iter()
        .enumerate()
        .map(|(j, (label, f))| Series {
            label: label.to_string(),
            colour: colour(j + 1),
            marks: rows
                .iter()
                .filter_map(|r| mark(r.crossings as f64, f(r)))
                .collect(),
            joined: true,
        })
        .collect();
    let max_n = case.crossings.iter().max().copied().unwrap_or(1) as f64;
    draw(
        &out.join("detection_vs_crossings.png"),
        &Figure {
            title: format!(
                "{} m span, class {}, held-out worlds, `{}`",
                case.span_m,
                case.road.letter(),
                study.choice.chosen.id()
            ),
            x_desc: "crossings per state (baseline and current set each)",
            y_desc: "rate, % of trials",
            categories: Vec::new(),
            x_range: (0.0, max_n + 1.0),
            y_max: 1.05,
            refs: vec![
                (
                    plan.required_detection,
                    format!("goal: {:.0} % detection", 100.0 * plan.required_detection),
                ),
                (
                    plan.false_alarm_rate,
                    format!("{:.0} % false alarms", 100.0 * plan.false_alarm_rate),
                ),
            ],
            series,
        },
    )
}

/// Writes every figure.
pub fn write_all(out: &Path, study: &Study) -> Result<()> {
    change_sizes(out, study, study.choice.chosen)?;
    seasons(out, study, Indicator::Shipped)?;
    if !study.choice.chosen.is_shipped() {
        seasons(out, study, study.choice.chosen)?;
    }
    crossings(out, study)
}
