//! Plot helpers over plotters: multi-panel PNG figures of line, marker and error-bar series.
//!
//! Font and colours come from [`crate::plot_style`].

use std::path::Path;

use anyhow::{Context, Result, anyhow};
use plotters::prelude::*;

pub use crate::plot_style::colour;
use crate::plot_style::{FONT, ensure_font};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    Line,
    LineMarkers,
    /// Markers with vertical error bars (`Series::err` is the half-length).
    ErrorBars,
}

/// One series of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    pub err: Vec<f64>,
    pub colour: RGBColor,
}

impl Series {
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: Style, i: usize) -> Self {
        Self {
            label: label.into(),
            points,
            style,
            err: Vec::new(),
            colour: colour(i),
        }
    }
}

/// One chart.
#[derive(Debug, Clone)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// x range; the data's when absent.
    pub x_range: Option<(f64, f64)>,
    pub legend: SeriesLabelPosition,
    /// Plot log10 of the values (ticks still show the values).
    pub y_log10: bool,
}

impl Panel {
    pub fn new(title: impl Into<String>, x_label: &str, y_label: &str) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            series: Vec::new(),
            x_range: None,
            legend: SeriesLabelPosition::UpperRight,
            y_log10: false,
        }
    }
}

fn err<E: std::fmt::Display>(what: &'static str) -> impl Fn(E) -> anyhow::Error {
    move |e| anyhow!("{what}: {e}")
}

/// Data range of a panel, padded; y includes error bars.
fn ranges(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for s in &panel.series {
        for (k, &(x, y)) in s.points.iter().enumerate() {
            if let Some((a, b)) = panel.x_range
                && (x < a || x > b)
            {
                continue;
            }
            let e = s.err.get(k).copied().unwrap_or(0.0);
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y - e);
            y1 = y1.max(y + e);
        }
    }
    if x0 > x1 {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let (x0, x1) = panel.x_range.unwrap_or((x0, x1));
    let pad = if y1 > y0 {
        0.06 * (y1 - y0)
    } else {
        y0.abs().max(1e-12) * 0.1
    };
    ((x0, x1.max(x0 + 1e-9)), (y0 - pad, y1 + pad))
}

/// Short tick labels: scientific notation for very large or small magnitudes, no trailing
/// zeros.
fn tick(v: &f64) -> String {
    let a = v.abs();
    if a < 1e-12 {
        return "0".into();
    }
    if !(1e-2..1e4).contains(&a) {
        return format!("{v:.1e}");
    }
    let s = if a < 1.0 {
        format!("{v:.3}")
    } else {
        format!("{v:.2}")
    };
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Tick label of a log10 axis: the value itself.
fn log_tick(v: &f64) -> String {
    format!("{:.1e}", 10f64.powf(*v))
}

/// The panel with log10 applied to y where asked (non-positive values dropped).
fn transformed(panel: &Panel) -> Panel {
    let mut p = panel.clone();
    if p.y_log10 {
        for s in &mut p.series {
            s.points = s
                .points
                .iter()
                .filter(|(_, y)| *y > 0.0)
                .map(|&(x, y)| (x, y.log10()))
                .collect();
            s.err.clear();
        }
    }
    p
}

fn draw_panel(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    panel: &Panel,
) -> Result<()> {
    let panel = &transformed(panel);
    let ((x0, x1), (y0, y1)) = ranges(panel);
    let y_tick: &dyn Fn(&f64) -> String = if panel.y_log10 { &log_tick } else { &tick };
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, 18))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(78)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err("chart"))?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .x_label_formatter(&tick)
        .y_label_formatter(y_tick)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err("axes"))?;
    for s in &panel.series {
        let c = s.colour;
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|&(x, _)| x >= x0 && x <= x1)
            .collect();
        let anno = match s.style {
            Style::Line => chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(err("line"))?,
            Style::LineMarkers => {
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
                    .map_err(err("markers"))?;
                chart
                    .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                    .map_err(err("line"))?
            }
            Style::ErrorBars => {
                chart
                    .draw_series(s.points.iter().enumerate().map(|(k, &(x, y))| {
                        let e = s.err.get(k).copied().unwrap_or(0.0);
                        ErrorBar::new_vertical(x, y - e, y, y + e, c.stroke_width(2), 10)
                    }))
                    .map_err(err("error bars"))?;
                chart
                    .draw_series(LineSeries::new(pts, c.stroke_width(1)))
                    .map_err(err("line"))?
            }
        };
        anno.label(s.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(3)));
    }
    chart
        .configure_series_labels()
        .position(panel.legend.clone())
        .label_font((FONT, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err("legend"))?;
    Ok(())
}

/// Draws `panels` on a `rows` x `cols` grid under `title` into the PNG at `path`.
pub fn figure(path: &Path, title: &str, panels: &[Panel], rows: usize, cols: usize) -> Result<()> {
    ensure_font()?;
    let size = ((620 * cols as u32 + 40).max(900), 440 * rows as u32 + 50);
    let mut rgb = vec![0u8; 3 * size.0 as usize * size.1 as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        root.fill(&WHITE).map_err(err("background"))?;
        let body = root.titled(title, (FONT, 22)).map_err(err("title"))?;
        for (area, panel) in body.split_evenly((rows, cols)).iter().zip(panels) {
            draw_panel(area, panel)?;
        }
        root.present().map_err(err("rendering"))?;
    }
    write_png(path, size, &rgb)
}

/// Encodes an RGB buffer as a compact PNG (best compression, adaptive filters).
pub fn write_png(path: &Path, (w, h): (u32, u32), rgb: &[u8]) -> Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Best);
    enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    let mut writer = enc
        .write_header()
        .with_context(|| format!("writing {}", path.display()))?;
    writer
        .write_image_data(rgb)
        .with_context(|| format!("writing {}", path.display()))?;
    writer
        .finish()
        .with_context(|| format!("finishing {}", path.display()))
}
