//! The study's PNG figures: ROC curves of the headline comparison, detection rate against the
//! number of crossings, and crossings needed per case and state. Text uses the DejaVu Sans
//! font shipped in `crates/study/assets/` through plotters' pure-Rust `ab_glyph` renderer.
//! Log axes are drawn as linear axes of log10 values with tick labels showing the values.

use std::path::Path;

use anyhow::{Context, Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::cases::{HEADLINE_STATE, Plan, STATES};
use super::indicators::{Indicator, Target};
use super::report::{Study, best_for};
use super::trials::cell;

use crate::plot_style::{FONT, colour, ensure_font};

fn e<E: std::fmt::Display>(what: &'static str) -> impl Fn(E) -> anyhow::Error {
    move |err| anyhow!("{what}: {err}")
}

struct Line {
    label: String,
    points: Vec<(f64, f64)>,
    colour: RGBColor,
    markers: bool,
}

struct Chart<'a> {
    title: String,
    x_label: &'a str,
    y_label: &'a str,
    x: (f64, f64),
    y: (f64, f64),
    x_log: bool,
    y_log: bool,
    lines: Vec<Line>,
}

fn tick(log: bool) -> impl Fn(&f64) -> String {
    move |v| {
        let x = if log { 10f64.powf(*v) } else { *v };
        if log {
            format!("{:.0}", x)
        } else {
            format!("{x:.2}")
        }
    }
}

fn draw(area: &DrawingArea<BitMapBackend, Shift>, c: &Chart) -> Result<()> {
    let mut chart = ChartBuilder::on(area)
        .caption(&c.title, (FONT, 17))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(c.x.0..c.x.1, c.y.0..c.y.1)
        .map_err(e("chart"))?;
    let (xt, yt) = (tick(c.x_log), tick(c.y_log));
    chart
        .configure_mesh()
        .x_desc(c.x_label)
        .y_desc(c.y_label)
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 14))
        .x_label_formatter(&xt)
        .y_label_formatter(&yt)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(e("axes"))?;
    for l in &c.lines {
        let col = l.colour;
        let pts = l.points.clone();
        if l.markers {
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, col.filled())))
                .map_err(e("markers"))?;
        }
        chart
            .draw_series(LineSeries::new(pts, col.stroke_width(2)))
            .map_err(e("line"))?
            .label(l.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(3)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font((FONT, 11))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e("legend"))?;
    Ok(())
}

fn figure(path: &Path, title: &str, charts: &[Chart], rows: usize, cols: usize) -> Result<()> {
    ensure_font()?;
    let size = (560 * cols as u32 + 20, 420 * rows as u32 + 50);
    let mut rgb = vec![0u8; 3 * size.0 as usize * size.1 as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        root.fill(&WHITE).map_err(e("background"))?;
        let body = root.titled(title, (FONT, 20)).map_err(e("title"))?;
        for (area, c) in body.split_evenly((rows, cols)).iter().zip(charts) {
            draw(area, c)?;
        }
        root.present().map_err(e("rendering"))?;
    }
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), size.0, size.1);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Best);
    let mut w = enc
        .write_header()
        .with_context(|| format!("writing {}", path.display()))?;
    w.write_image_data(&rgb)
        .with_context(|| format!("writing {}", path.display()))?;
    w.finish()
        .with_context(|| format!("finishing {}", path.display()))
}

/// The indicators drawn: the paper's, a few alternatives, and the headline's best.
fn shown(study: &Study) -> Vec<&'static str> {
    let mut v = vec![
        Indicator::PaperPeakPsd.name(),
        Indicator::LogPeakPsd.name(),
        Indicator::SpeedMatchedPeakPsd.name(),
        Indicator::ExcitationNormPeakPsd.name(),
        Indicator::ExcitationNormBandPower.name(),
        Indicator::ContactPeakPsd.name(),
        Indicator::EnsembleRectPeak.name(),
    ];
    if !v.contains(&study.headline.best.indicator) {
        v.push(study.headline.best.indicator);
    }
    v
}

/// Writes roc_headline.png, detection_vs_crossings.png and crossings_needed.png.
pub fn write_all(dir: &Path, study: &Study, plan: &Plan) -> Result<()> {
    let head = &study.cases[plan.headline_case];
    let hstate = STATES[HEADLINE_STATE].id;
    let names = shown(study);
    let roc_chart = |n: usize| Chart {
        title: format!("ROC, {hstate} vs baseline, N = {n}"),
        x_label: "false-alarm rate",
        y_label: "detection rate",
        x: (0.0, 1.0),
        y: (0.0, 1.0),
        x_log: false,
        y_log: false,
        lines: names
            .iter()
            .enumerate()
            .filter_map(|(k, name)| {
                head.trials
                    .curves
                    .iter()
                    .find(|c| c.crossings == n && c.indicator == *name)
                    .map(|c| Line {
                        label: name.to_string(),
                        points: c.points.clone(),
                        colour: colour(k),
                        markers: false,
                    })
            })
            .collect(),
    };
    let ns: Vec<usize> = [1, 10]
        .into_iter()
        .filter(|n| plan.crossings.contains(n))
        .collect();
    let charts: Vec<Chart> = ns.iter().map(|&n| roc_chart(n)).collect();
    figure(
        &dir.join("roc_headline.png"),
        &format!("{}: ROC curves", head.case.id),
        &charts,
        1,
        charts.len().max(1),
    )?;

    let max_n = plan.crossings.last().copied().unwrap_or(1) as f64;
    let det = Chart {
        title: format!(
            "detection at {:.0} % false alarms, {hstate}",
            100.0 * plan.false_alarm_rate
        ),
        x_label: "crossings per state N",
        y_label: "detection rate",
        x: (0.0, max_n.log10() * 1.02 + 0.01),
        y: (0.0, 1.02),
        x_log: true,
        y_log: false,
        lines: names
            .iter()
            .enumerate()
            .map(|(k, name)| Line {
                label: name.to_string(),
                points: plan
                    .crossings
                    .iter()
                    .filter_map(|&n| {
                        cell(&head.trials.cells, hstate, n, name)
                            .map(|c| ((n as f64).log10(), c.operating_point.detection.rate))
                    })
                    .collect(),
                colour: colour(k),
                markers: true,
            })
            .chain(std::iter::once(Line {
                label: format!("{:.0} % target", 100.0 * plan.required_detection),
                points: vec![
                    (0.0, plan.required_detection),
                    (max_n.log10(), plan.required_detection),
                ],
                colour: RGBColor(180, 180, 180),
                markers: false,
            }))
            .collect(),
    };
    figure(
        &dir.join("detection_vs_crossings.png"),
        &format!("{}: detection rate against N", head.case.id),
        &[det],
        1,
        1,
    )?;

    // Crossings needed; "not reached" drawn at twice the largest N.
    let ceiling = (2.0 * max_n).log10();
    let needed_chart = |o: &super::report::CaseOutcome| {
        let series = |label: String, pick: &dyn Fn(&str) -> Option<usize>, k: usize| Line {
            label,
            points: STATES
                .iter()
                .enumerate()
                .skip(1)
                .map(|(i, s)| (i as f64, pick(s.id).map_or(ceiling, |n| (n as f64).log10())))
                .collect(),
            colour: colour(k),
            markers: true,
        };
        let paper = |s: &str| o.needed(s, Indicator::PaperPeakPsd.name());
        let best_d = |s: &str| best_for(o, s, Some(Target::DampingUp)).1;
        let best_f = |s: &str| best_for(o, s, Some(Target::FrequencyDown)).1;
        Chart {
            title: o.case.id.clone(),
            x_label: "state: 1-3 damping 2.5/3/4 %, 4-5 crack 0.1/0.2",
            y_label: "crossings needed",
            x: (0.8, STATES.len() as f64 - 0.8),
            y: (0.0, ceiling + 0.1),
            x_log: false,
            y_log: true,
            lines: vec![
                series("paper_peak_psd".into(), &paper, 0),
                series("best damping-type".into(), &best_d, 1),
                series("best frequency-type".into(), &best_f, 2),
            ],
        }
    };
    let charts: Vec<Chart> = study.cases.iter().map(needed_chart).collect();
    let cols = charts.len().clamp(1, 3);
    let rows = charts.len().div_ceil(cols).max(1);
    figure(
        &dir.join("crossings_needed.png"),
        &format!(
            "crossings needed for {:.0} % detection at {:.0} % false alarms (top = not reached by N = {max_n})",
            100.0 * plan.required_detection,
            100.0 * plan.false_alarm_rate
        ),
        &charts,
        rows,
        cols,
    )
}
