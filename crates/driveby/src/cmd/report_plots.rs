//! The PNG plots of `driveby report` (and the demo): the trend of the damping indicator per
//! crossing with the baseline band and the alarms, and one crossing's difference PSD with the
//! analysis band, its peak and the bridge's expected f1. Behind the `plots` feature.

use std::path::Path;

use anyhow::{Context, Result};
use driveby_acquire::utc_rfc3339_ms;
use driveby_process::store::{HistoryRow, Store};
use plotters::prelude::*;

use crate::exit_code::Code;

const SIZE: (u32, u32) = (900, 500);

/// The PSD plot's colours, each used by one thing only (the tests count them).
const PSD_LINE: RGBColor = RGBColor(0, 0, 255);
const BAND_FILL: RGBColor = RGBColor(200, 235, 200);
const PEAK_MARK: RGBColor = RGBColor(220, 0, 0);
const F1_LINE: RGBColor = RGBColor(255, 140, 0);

/// What the PSD plot marks besides the spectrum.
struct PsdMarks {
    /// The analysis band the peak is searched in, Hz.
    band: Option<(f64, f64)>,
    /// The peak: frequency (Hz) and density.
    peak: Option<(f64, f64)>,
    /// The bridge's expected first natural frequency (bridges.toml), Hz.
    f1_hz: Option<f64>,
}

/// The trend plot's x tick label: the crossing number at whole numbers, nothing between.
fn crossing_label(x: f64) -> String {
    if (x - x.round()).abs() < 1e-9 && x >= 1.0 {
        format!("{}", x.round() as i64)
    } else {
        String::new()
    }
}

/// Writes the trend plot and the PSD plot of crossing `crossing` (the latest complete one when
/// absent) into `out`, printing where they went; `f1_hz` is the bridge's expected f1.
pub fn write_plots(
    store: &Store,
    bridge: &str,
    rows: &[HistoryRow],
    out: &Path,
    crossing: Option<i64>,
    f1_hz: Option<f64>,
) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let _ = crate::plot_style::ensure_font();
    let band = store
        .baselines()?
        .readable
        .into_iter()
        .find(|b| b.bridge_id == bridge)
        .and_then(|b| b.band());
    let trend = out.join(format!("{}-trend.png", bridge));
    trend_plot(&trend, bridge, rows, band)?;
    outln!("trend plot: {}", trend.display())?;
    let id = crossing.or_else(|| {
        rows.iter()
            .rev()
            .find(|r| r.complete && r.peak_psd.is_some())
            .map(|r| r.id)
    });
    if let Some(id) = id {
        let report = store
            .report(id)?
            .with_context(|| format!("no crossing {id} in the store"))?;
        let Some(psd) = report.psd else {
            fail!(
                Code::DataErr,
                "crossing {id} has no PSD (incomplete crossing)"
            );
        };
        let path = out.join(format!("{}-psd-{id}.png", bridge));
        let points: Vec<(f64, f64)> = psd
            .density
            .iter()
            .enumerate()
            .map(|(k, d)| (k as f64 * psd.df_hz, *d))
            .collect();
        let marks = PsdMarks {
            band: report
                .indicators
                .as_ref()
                .map(|i| (i.band.lo_hz, i.band.hi_hz)),
            peak: report.peak_freq_hz.zip(report.peak_psd),
            f1_hz,
        };
        psd_plot(
            &path,
            &format!(
                "{bridge} crossing {id}, {}: difference PSD",
                utc_rfc3339_ms(report.t_enter_ns)
            ),
            &points,
            &marks,
        )?;
        outln!("PSD plot: {}", path.display())?;
    }
    Ok(())
}

fn save_png(
    path: &Path,
    draw: impl FnOnce(&DrawingArea<BitMapBackend, plotters::coord::Shift>) -> Result<()>,
) -> Result<()> {
    let (w, h) = SIZE;
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
        draw(&root)?;
        root.present().map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().context("PNG header")?;
    writer.write_image_data(&rgb).context("PNG data")?;
    Ok(())
}

fn trend_plot(
    path: &Path,
    bridge: &str,
    rows: &[HistoryRow],
    band: Option<(f64, f64)>,
) -> Result<()> {
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .enumerate()
        .filter_map(|(i, r)| {
            r.damping_value
                .filter(|v| v.is_finite() && r.complete)
                .map(|v| ((i + 1) as f64, v))
        })
        .collect();
    let alarmed: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|p| rows[p.0 as usize - 1].warning == Some(true))
        .collect();
    let y_desc = match rows.iter().find_map(|r| r.damping_indicator.as_deref()) {
        Some("paper_peak") => "ln peak PSD [(m/s²)²/Hz]",
        _ => "ln(peak PSD / predicted peak) [arbitrary offset]",
    };
    let n = rows.len().max(2) as f64;
    let (x0, x1) = (0.5, n + 0.5);
    let (mut lo, mut hi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    if let Some((m, s)) = band {
        lo = lo.min(m - 2.0 * s);
        hi = hi.max(m + 2.0 * s);
    }
    if !lo.is_finite() {
        (lo, hi) = (-1.0, 1.0);
    }
    let pad = 0.1 * (hi - lo).max(0.1);
    save_png(path, |root| {
        let e = |e: DrawingAreaErrorKind<_>| anyhow::anyhow!("{e}");
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!("{bridge}: damping indicator per crossing"),
                ("sans-serif", 22),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, (lo - pad)..(hi + pad))
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("crossing number (in time order)")
            .x_labels((rows.len() + 1).min(12))
            .x_label_formatter(&|x| crossing_label(*x))
            .y_desc(y_desc)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        if let Some((m, s)) = band {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x0, m - 2.0 * s), (x1, m + 2.0 * s)],
                    BLUE.mix(0.15).filled(),
                )))
                .map_err(e)?
                .label("baseline mean ± 2 std");
            chart
                .draw_series(LineSeries::new([(x0, m), (x1, m)], BLUE.stroke_width(1)))
                .map_err(e)?;
        }
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), BLACK.stroke_width(1)))
            .map_err(e)?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, BLACK.filled())))
            .map_err(e)?
            .label("complete crossings");
        chart
            .draw_series(alarmed.iter().map(|&p| Circle::new(p, 6, RED.filled())))
            .map_err(e)?
            .label("alarm");
        Ok(())
    })
}

fn psd_plot(path: &Path, title: &str, pts: &[(f64, f64)], marks: &PsdMarks) -> Result<()> {
    let f_max = pts.last().map_or(16.0, |p| p.0).max(1.0);
    let d_max = pts.iter().map(|p| p.1).fold(0.0f64, f64::max).max(1e-30);
    let top = d_max * 1.15;
    save_png(path, |root| {
        let e = |e: DrawingAreaErrorKind<_>| anyhow::anyhow!("{e}");
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..f_max, 0.0..top)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("frequency [Hz]")
            .y_desc("PSD [(m/s²)²/Hz]")
            .y_label_formatter(&|v| format!("{v:.1e}"))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        let text = ("sans-serif", 14).into_font().color(&BLACK);
        if let Some((lo, hi)) = marks.band {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(lo, 0.0), (hi, top)],
                    BAND_FILL.filled(),
                )))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("analysis band {lo:.2}-{hi:.2} Hz"),
                    (hi, top * 0.97),
                    text.clone(),
                )))
                .map_err(e)?;
        }
        if let Some(f1) = marks.f1_hz.filter(|f| (0.0..f_max).contains(f)) {
            chart
                .draw_series(DashedLineSeries::new(
                    [(f1, 0.0), (f1, top)],
                    8,
                    5,
                    F1_LINE.stroke_width(2),
                ))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("f1 {f1:.2} Hz (bridges.toml)"),
                    (f1, top * 0.90),
                    text.clone(),
                )))
                .map_err(e)?;
        }
        chart
            .draw_series(LineSeries::new(
                pts.iter().copied(),
                PSD_LINE.stroke_width(2),
            ))
            .map_err(e)?;
        if let Some((f, d)) = marks.peak {
            chart
                .draw_series(std::iter::once(Circle::new((f, d), 6, PEAK_MARK.filled())))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("  peak {f:.2} Hz, {d:.2e}"),
                    (f, d),
                    text.clone(),
                )))
                .map_err(e)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::crossing_label;

    #[test]
    fn trend_ticks_are_whole_crossing_numbers() {
        assert_eq!(crossing_label(1.0), "1");
        assert_eq!(crossing_label(10.0), "10");
        assert_eq!(crossing_label(2.5), "");
        assert_eq!(crossing_label(0.5), "");
        assert_eq!(crossing_label(0.0), "");
    }
}
