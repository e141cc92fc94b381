//! One PNG per figure of the paper, drawn from the summary (so every plotted number is also in
//! summary.json).

use std::path::Path;

use anyhow::{Context, Result};

use super::experiments::{Experiment, Summary};
use plotters::prelude::SeriesLabelPosition;

use super::plot::{Panel, Series, Style, figure};

/// A written figure and what it shows.
#[derive(Debug, Clone)]
pub struct FigureFile {
    pub file: String,
    pub caption: String,
}

pub(super) const PSD_AXIS: &str = "PSD [(m/s²)²/Hz]";
pub(super) const PEAK_AXIS: &str = "Peak PSD [(m/s²)²/Hz]";
pub(super) const DAMPING_AXIS: &str = "Bridge damping ratio [%]";
pub(super) const FREQ_AXIS: &str = "Frequency [Hz]";

pub(super) fn get<'a>(s: &'a Summary, id: &str) -> Result<&'a Experiment> {
    s.experiments
        .iter()
        .find(|e| e.id == id)
        .with_context(|| format!("experiment `{id}` missing from the summary"))
}

/// The spectra of one experiment, one series per damping level or crack depth.
pub(super) fn psd_panel(e: &Experiment, title: &str, x_range: (f64, f64)) -> Panel {
    let mut p = Panel::new(title, FREQ_AXIS, PSD_AXIS);
    p.x_range = Some(x_range);
    for (i, c) in e.spectra.iter().enumerate() {
        let pts = c
            .spectrum
            .freq_hz
            .iter()
            .copied()
            .zip(c.spectrum.psd.iter().copied())
            .collect();
        p.series
            .push(Series::new(c.label.clone(), pts, Style::Line, i));
    }
    p
}

/// Peak PSD against damping, one series per experiment; `relative` divides by the 0 % value.
pub(super) fn peaks_panel(rows: &[(&Experiment, String)], title: &str, relative: bool) -> Panel {
    let y = if relative {
        "Peak PSD / peak PSD at 0 % [-]"
    } else {
        PEAK_AXIS
    };
    let mut p = Panel::new(title, DAMPING_AXIS, y);
    for (i, (e, label)) in rows.iter().enumerate() {
        let base = e.points.first().and_then(|q| q.peak_psd).unwrap_or(1.0);
        let pts = e
            .points
            .iter()
            .filter_map(|q| {
                let v = q.peak_psd?;
                Some((q.damping_percent, if relative { v / base } else { v }))
            })
            .collect();
        p.series
            .push(Series::new(label.clone(), pts, Style::LineMarkers, i));
    }
    p
}

/// Mean +/- one standard deviation against damping, series shifted apart along x.
pub(super) fn spread_panel(rows: &[(&Experiment, String)], title: &str) -> Panel {
    let mut p = Panel::new(title, DAMPING_AXIS, PEAK_AXIS);
    let n = rows.len() as f64;
    for (i, (e, label)) in rows.iter().enumerate() {
        let shift = 0.06 * (i as f64 - (n - 1.0) / 2.0);
        let mut s = Series::new(label.clone(), Vec::new(), Style::ErrorBars, i);
        for q in &e.points {
            if let (Some(m), Some(sd)) = (q.peak_psd_mean, q.peak_psd_std) {
                s.points.push((q.damping_percent + shift, m));
                s.err.push(sd);
            }
        }
        p.series.push(s);
    }
    p
}

pub(super) fn rows<'a>(
    s: &'a Summary,
    ids: &[(String, String)],
) -> Result<Vec<(&'a Experiment, String)>> {
    ids.iter()
        .map(|(id, label)| Ok((get(s, id)?, label.clone())))
        .collect()
}

fn displacement_figure(s: &Summary, path: &Path) -> Result<()> {
    let mut a = Panel::new(
        "(a) under axle 1",
        "Axle position on the bridge [m]",
        "Bridge displacement [mm]",
    );
    let mut b = Panel::new(
        "(b) under axle 2",
        "Axle position on the bridge [m]",
        "Bridge displacement [mm]",
    );
    let mut c = Panel::new(
        "(c) difference, axle 2 - axle 1 at the same point",
        "Position on the bridge [m]",
        "Displacement difference [mm]",
    );
    for (i, d) in s.displacement.iter().enumerate() {
        let label = format!("damping {} %", d.damping_percent);
        let mm = |x: &[f64], y: &[f64]| -> Vec<(f64, f64)> {
            x.iter().zip(y).map(|(x, y)| (*x, 1e3 * y)).collect()
        };
        a.series.push(Series::new(
            label.clone(),
            mm(&d.x_front_m, &d.front_m),
            Style::Line,
            i,
        ));
        b.series.push(Series::new(
            label.clone(),
            mm(&d.x_rear_m, &d.rear_m),
            Style::Line,
            i,
        ));
        c.series.push(Series::new(
            label,
            mm(&d.x_rear_m, &d.diff_m),
            Style::Line,
            i,
        ));
    }
    for p in [&mut a, &mut b, &mut c] {
        p.legend = SeriesLabelPosition::LowerRight;
    }
    figure(
        path,
        "Fig. 3: bridge displacement under each quarter car, 20 m/s, 15 m, class A",
        &[a, b, c],
        1,
        3,
    )
}

/// Draws every figure into `out`.
pub fn draw_all(s: &Summary, out: &Path) -> Result<Vec<FigureFile>> {
    let mut files = Vec::new();
    let mut add = |name: &str, caption: &str, draw: &dyn Fn(&Path) -> Result<()>| -> Result<()> {
        draw(&out.join(name)).with_context(|| format!("drawing {name}"))?;
        files.push(FigureFile {
            file: name.to_string(),
            caption: caption.to_string(),
        });
        Ok(())
    };
    add(
        "fig03_bridge_displacement.png",
        "Fig. 3: bridge displacement under each axle and their difference",
        &|p| displacement_figure(s, p),
    )?;
    for (fig, model) in [("05", "Rayleigh"), ("06", "hysteresis")] {
        let name = format!("fig{fig}_quarter_pair_{}.png", model.to_lowercase());
        let caption = format!(
            "Fig. {}: quarter-car pair, PSD of the acceleration difference, {model} damping",
            &fig[1..]
        );
        add(&name, &caption, &|p| {
            let d = psd_panel(
                get(s, &format!("fig{fig}-difference"))?,
                "(a) acceleration difference",
                (0.0, 20.0),
            );
            let a = psd_panel(
                get(s, &format!("fig{fig}-axle1"))?,
                "(b) axle 1 alone",
                (0.0, 20.0),
            );
            figure(
                p,
                &format!(
                    "Fig. {}: quarter-car pair, 20 m/s, 15 m, class A, {model} damping",
                    &fig[1..]
                ),
                &[d, a],
                1,
                2,
            )
        })?;
    }
    add(
        "fig07_crack_20mps.png",
        "Fig. 7: crack depths 0-50 %, difference PSD at 20 m/s",
        &|p| {
            let d = psd_panel(
                get(s, "fig07-crack")?,
                "acceleration difference, undamped beam",
                (0.0, 15.0),
            );
            figure(
                p,
                "Fig. 7: truck-trailer at 20 m/s over the cracked 15 m beam",
                &[d],
                1,
                1,
            )
        },
    )?;
    add(
        "fig08_crack_1mps.png",
        "Fig. 8: crack depths 0-50 %, difference PSD at 1 m/s (two road bands)",
        &|p| {
            let mut a = psd_panel(
                get(s, "fig08-crack")?,
                "(a) road to 4 cycle/m (simulator default)",
                (4.5, 6.5),
            );
            let mut b = psd_panel(
                get(s, "fig08-fineroad-crack")?,
                "(b) road to 8 cycle/m",
                (4.5, 6.5),
            );
            a.y_log10 = true;
            b.y_log10 = true;
            figure(
                p,
                "Fig. 8: truck-trailer at 1 m/s over the cracked 15 m beam",
                &[a, b],
                1,
                2,
            )
        },
    )?;
    add(
        "fig10_truck_trailer_psd.png",
        "Fig. 10: truck-trailer at 20 m/s: axle 4, axle 5, difference, mid-span",
        &|p| {
            let panels = [
                psd_panel(
                    get(s, "fig10-axle4")?,
                    "(a) axle 4 acceleration",
                    (0.0, 20.0),
                ),
                psd_panel(
                    get(s, "fig10-axle5")?,
                    "(b) axle 5 acceleration",
                    (0.0, 20.0),
                ),
                psd_panel(
                    get(s, "fig10-difference")?,
                    "(c) axle acceleration difference",
                    (0.0, 20.0),
                ),
                psd_panel(
                    get(s, "fig10-midspan")?,
                    "(d) bridge mid-span acceleration",
                    (0.0, 20.0),
                ),
            ];
            figure(
                p,
                "Fig. 10: truck-trailer, 20 m/s, 15 m, class A, Rayleigh damping 0-5 %",
                &panels,
                2,
                2,
            )
        },
    )?;
    files.extend(super::figures_sweeps::draw(s, out)?);
    Ok(files)
}
