//! The PNG plots of `driveby report` (and the demo): the trend of the damping indicator per
//! crossing with the baseline band and the alarms, and one crossing's difference PSD with the
//! analysis band, its peak and the bridge's expected f1. Behind the `plots` feature.

use std::path::Path;

use anyhow::{Context, Result};
use driveby_process::store::{HistoryRow, Store};
use plotters::prelude::*;

use crate::exit_code::Code;

const SIZE: (u32, u32) = (900, 500);

/// Writes the trend plot and the PSD plot of crossing `crossing` (the latest complete one when
/// absent) into `out`, printing where they went.
pub fn write_plots(
    store: &Store,
    bridge: &str,
    rows: &[HistoryRow],
    out: &Path,
    crossing: Option<i64>,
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
        let band = report
            .indicators
            .as_ref()
            .map(|i| (i.band.lo_hz, i.band.hi_hz));
        psd_plot(
            &path,
            &format!("{} crossing {id}: difference PSD", bridge),
            &points,
            band,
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
                .map(|v| (i as f64, v))
        })
        .collect();
    let alarmed: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|p| rows[p.0 as usize].warning == Some(true))
        .collect();
    let y_desc = match rows.iter().find_map(|r| r.damping_indicator.as_deref()) {
        Some("paper_peak") => "ln peak PSD [(m/s²)²/Hz]",
        _ => "ln(peak PSD / predicted peak) [arbitrary offset]",
    };
    let n = rows.len().max(2) as f64;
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
            .build_cartesian_2d(-0.5..n - 0.5, (lo - pad)..(hi + pad))
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("crossing (order in the store)")
            .y_desc(y_desc)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        if let Some((m, s)) = band {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(-0.5, m - 2.0 * s), (n - 0.5, m + 2.0 * s)],
                    BLUE.mix(0.15).filled(),
                )))
                .map_err(e)?
                .label("baseline mean ± 2 std");
            chart
                .draw_series(LineSeries::new(
                    [(-0.5, m), (n - 0.5, m)],
                    BLUE.stroke_width(1),
                ))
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

fn psd_plot(path: &Path, title: &str, pts: &[(f64, f64)], band: Option<(f64, f64)>) -> Result<()> {
    let f_max = pts.last().map_or(16.0, |p| p.0).max(1.0);
    let d_max = pts.iter().map(|p| p.1).fold(0.0f64, f64::max).max(1e-30);
    save_png(path, |root| {
        let e = |e: DrawingAreaErrorKind<_>| anyhow::anyhow!("{e}");
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..f_max, 0.0..d_max * 1.1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("frequency [Hz]")
            .y_desc("PSD [(m/s²)²/Hz]")
            .y_label_formatter(&|v| format!("{v:.1e}"))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        if let Some((lo, hi)) = band {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(lo, 0.0), (hi, d_max * 1.1)],
                    GREEN.mix(0.12).filled(),
                )))
                .map_err(e)?;
        }
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), BLUE.stroke_width(2)))
            .map_err(e)?;
        Ok(())
    })
}
