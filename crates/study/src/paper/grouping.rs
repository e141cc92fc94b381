//! Builds the summary: selects the case outputs of each study part and turns them into the
//! paper's experiments (figures, tables, the fleet statistics, the Fig. 3 traces).

use anyhow::{Context, Result};
use driveby_dsp::stats::summarize as stats_summary;
use driveby_vbi::{DampingModel, RoadClass, RoadSurface, VehiclePreset};

use super::analysis::WIDE_BAND_HALF_FRACTION;
use super::cases::{
    BASE_SPAN_M, BASE_SPEED_MPS, CRACK_DELTAS, DEFAULT_ROAD_N_MAX, FINE_ROAD_N_MAX,
    FLEET_AXLE_PERCENT, Plan, ROADS, SLOW_SPEED_MPS, SPANS_M, SPEEDS_MPS, VehicleChoice,
};
use super::experiments::{
    DisplacementCurve, Experiment, LevelTest, PAPER_TABLE3, Point, Select, Signal, Summary,
    experiment, is_tt, strictly_falling, tt_base,
};
use super::run::Outputs;
use super::simulate::CaseOutput;

/// Groups every output into the paper's experiments.
pub fn summarize(plan: &Plan, outputs: &Outputs) -> Result<Summary> {
    let sel = Select {
        all: &outputs.cases,
    };
    let seed = plan.seed;
    let a = RoadSurface::Iso(RoadClass::A);
    let mut ex = Vec::new();
    for (model, fig) in [
        (DampingModel::Rayleigh, "5"),
        (DampingModel::Hysteresis, "6"),
    ] {
        let rows = sel.rows(|o| {
            o.case.vehicle == VehicleChoice::Preset(VehiclePreset::QuarterPair)
                && o.case.damping_model == model
        });
        let rows = nonempty(rows, "the quarter pair")?;
        ex.push(experiment(
            &format!("fig0{fig}-difference"),
            fig,
            &rows,
            Signal::Diff,
            false,
        ));
        ex.push(experiment(
            &format!("fig0{fig}-axle1"),
            fig,
            &rows,
            Signal::Front,
            false,
        ));
        ex.push(experiment(
            &format!("fig0{fig}-axle2"),
            fig,
            &rows,
            Signal::Rear,
            false,
        ));
    }
    if let Some(e) = ex.iter().find(|e| e.id == "fig05-difference") {
        let mut w = e.clone();
        w.id = "fig05-difference-wideband".into();
        w.figure = "5-wideband".into();
        for p in &mut w.points {
            let spec = e
                .spectra
                .iter()
                .find(|c| c.label == format!("damping {} %", p.damping_percent));
            if let (Some(c), Some(f1)) = (spec, p.bridge_f1_hz)
                && let Some((f, d)) = c.spectrum.peak_near(f1, WIDE_BAND_HALF_FRACTION)
            {
                p.peak_psd = Some(d);
                p.peak_freq_hz = Some(f);
                p.peak_freq_interp_hz = None;
                p.band_power = None;
            }
        }
        w.spectra.clear();
        ex.push(w);
    }
    for (speed, fig, n_max) in [
        (BASE_SPEED_MPS, "7", DEFAULT_ROAD_N_MAX),
        (SLOW_SPEED_MPS, "8", DEFAULT_ROAD_N_MAX),
        (SLOW_SPEED_MPS, "8-fineroad", FINE_ROAD_N_MAX),
    ] {
        let rows = sel.rows(|o| {
            is_tt(o)
                && o.case.speed_mps == speed
                && o.case.road_n_max_cycle_per_m == n_max
                && o.case.damping_percent == 0.0
                && o.case.road == a
                && o.case.span_m == BASE_SPAN_M
                && o.case.road_seed == seed
                && CRACK_DELTAS.contains(&o.case.crack_delta)
        });
        let rows = nonempty(rows, "the crack study")?;
        let mut e = experiment(&format!("fig0{fig}-crack"), fig, &rows, Signal::Diff, false);
        if n_max != DEFAULT_ROAD_N_MAX {
            e.road_class = format!("A (to {n_max} cycle/m)");
        }
        for (p, o) in e.points.iter_mut().zip(&rows) {
            p.crack_delta = Some(o.case.crack_delta);
            if let Some(&(_, exp, paper)) = PAPER_TABLE3.iter().find(|t| t.0 == o.case.crack_delta)
            {
                p.expected_freq_hz = Some(exp);
                p.paper_freq_hz = (speed == SLOW_SPEED_MPS).then_some(paper);
            }
        }
        if speed == SLOW_SPEED_MPS {
            let fine = n_max != DEFAULT_ROAD_N_MAX;
            let mut t3 = e.clone();
            t3.id = if fine {
                "table3-fineroad".into()
            } else {
                "table3".into()
            };
            t3.figure = "T3".into();
            t3.spectra.clear();
            ex.push(t3);
        }
        if fig == "8" {
            let mut t2 = e.clone();
            t2.id = "table2".into();
            t2.figure = "T2".into();
            t2.signal = "modal".into();
            t2.spectra.clear();
            for p in &mut t2.points {
                *p = Point {
                    damping_percent: 0.0,
                    peak_freq_hz: p.bridge_f1_hz,
                    bridge_f1_hz: p.bridge_f1_hz,
                    crack_delta: p.crack_delta,
                    expected_freq_hz: p.expected_freq_hz,
                    ..Point::default()
                };
            }
            ex.push(t2);
        }
        ex.push(e);
    }
    let base = sel.rows(|o| {
        tt_base(o, seed, BASE_SPEED_MPS, a, BASE_SPAN_M)
            && o.case.approach_m == plan.size.approach_m
    });
    let base = nonempty(base, "the truck-trailer base case")?;
    for (sig, name) in [
        (Signal::Front, "axle4"),
        (Signal::Rear, "axle5"),
        (Signal::Diff, "difference"),
        (Signal::Midspan, "midspan"),
        (Signal::MidspanFrontWindow, "midspan-front-window"),
    ] {
        ex.push(experiment(
            &format!("fig10-{name}"),
            "10",
            &base,
            sig,
            false,
        ));
    }
    let smooth = nonempty(
        sel.rows(|o| tt_base(o, seed, BASE_SPEED_MPS, RoadSurface::Smooth, BASE_SPAN_M)),
        "the smooth-road control",
    )?;
    ex.push(experiment(
        "smooth-difference",
        "10-smooth",
        &smooth,
        Signal::Diff,
        false,
    ));
    ex.push(experiment(
        "smooth-axle4",
        "10-smooth",
        &smooth,
        Signal::Front,
        false,
    ));
    for noisy in [false, true] {
        let tag = if noisy { "-noise" } else { "" };
        for &v in &SPEEDS_MPS {
            let rows = nonempty(
                sel.rows(|o| tt_base(o, seed, v, a, BASE_SPAN_M)),
                "the speed study",
            )?;
            ex.push(experiment(
                &format!("fig11{tag}-{v}mps"),
                if noisy { "11-noise" } else { "11" },
                &rows,
                Signal::Diff,
                noisy,
            ));
        }
        for &r in &ROADS {
            let road = RoadSurface::Iso(r);
            let rows = nonempty(
                sel.rows(|o| tt_base(o, seed, BASE_SPEED_MPS, road, BASE_SPAN_M)),
                "the road study",
            )?;
            ex.push(experiment(
                &format!("fig{}-road{}", if noisy { "14" } else { "12" }, r.letter()),
                if noisy { "14" } else { "12" },
                &rows,
                Signal::Diff,
                noisy,
            ));
        }
        for &span in &SPANS_M {
            let rows = nonempty(
                sel.rows(|o| tt_base(o, seed, BASE_SPEED_MPS, a, span)),
                "the span study",
            )?;
            ex.push(experiment(
                &format!("{}-span{span}m", if noisy { "fig15" } else { "span" }),
                if noisy { "15" } else { "span" },
                &rows,
                Signal::Diff,
                noisy,
            ));
        }
    }
    for s in 1..=plan.size.extra_road_seeds as u64 {
        let rs = seed.wrapping_add(100 * s);
        let rows = nonempty(
            sel.rows(|o| tt_base(o, rs, BASE_SPEED_MPS, a, BASE_SPAN_M)),
            "the road seeds",
        )?;
        let mut e = experiment(
            &format!("road-seed-{rs}"),
            "road-seeds",
            &rows,
            Signal::Diff,
            false,
        );
        e.spectra.clear();
        ex.push(e);
    }
    for &axle_percent in &FLEET_AXLE_PERCENT {
        ex.push(fleet_experiment(&sel, axle_percent, plan)?);
    }
    let displacement = sel
        .rows(|o| o.displacement.is_some())
        .into_iter()
        .filter_map(|o| {
            o.displacement.as_ref().map(|d| DisplacementCurve {
                damping_percent: o.case.damping_percent,
                x_front_m: thin(&d.x_front_m),
                front_m: thin(&d.front_m),
                x_rear_m: thin(&d.x_rear_m),
                rear_m: thin(&d.rear_m),
                diff_m: thin(&d.diff_m),
            })
        })
        .collect();
    Ok(Summary {
        study: "paper".into(),
        seed,
        quick: plan.quick,
        crossings: plan.cases.len(),
        jobs: outputs.jobs,
        simulate_s: outputs.simulate_s,
        method: super::report::Method::of(&plan.size),
        damping_levels_percent: plan.size.damping_levels.to_vec(),
        experiments: ex,
        displacement,
        linearity: None,
    })
}

/// Every third sample (and the last): enough to draw a displacement trace.
fn thin(x: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = x.iter().step_by(3).copied().collect();
    if x.len() % 3 != 1
        && let Some(&last) = x.last()
    {
        out.push(last);
    }
    out
}

fn nonempty<'a>(rows: Vec<&'a CaseOutput>, what: &str) -> Result<Vec<&'a CaseOutput>> {
    if rows.is_empty() {
        anyhow::bail!("no case was simulated for {what}");
    }
    Ok(rows)
}

fn fleet_experiment(sel: &Select, axle_percent: f64, plan: &Plan) -> Result<Experiment> {
    let levels = plan.size.damping_levels;
    let mut per_level: Vec<Vec<f64>> = Vec::new();
    let mut rows_at = Vec::new();
    for &xi in levels {
        let rows = sel.rows(|o| {
            matches!(o.case.vehicle, VehicleChoice::Fleet { axle_percent: p, .. } if p == axle_percent)
                && o.case.damping_percent == xi
        });
        let rows = nonempty(rows, "the fleet")?;
        per_level.push(rows.iter().map(|o| o.diff.peak_psd).collect());
        rows_at.push(rows);
    }
    let members = per_level[0].len();
    let mut points = Vec::new();
    for (k, &xi) in levels.iter().enumerate() {
        let s = stats_summary(&per_level[k]).context("fleet summary")?;
        let freqs: Vec<f64> = rows_at[k].iter().map(|o| o.diff.peak_freq_hz).collect();
        let f = stats_summary(&freqs).context("fleet frequency summary")?;
        points.push(Point {
            damping_percent: xi,
            peak_psd: Some(s.mean),
            peak_freq_hz: Some(f.median),
            peak_psd_mean: Some(s.mean),
            peak_psd_std: s.std,
            samples: Some(s.n),
            bridge_f1_hz: rows_at[k].first().map(|o| o.f1_hz),
            ..Point::default()
        });
    }
    let level_tests = levels
        .windows(2)
        .enumerate()
        .map(|(k, w)| LevelTest {
            from_percent: w[0],
            to_percent: w[1],
            welch_p: driveby_dsp::stats::welch_t_test(&per_level[k], &per_level[k + 1])
                .ok()
                .map(|t| t.p_value),
            mann_whitney_p: driveby_dsp::stats::mann_whitney_u(&per_level[k], &per_level[k + 1])
                .ok()
                .map(|t| t.p_value),
        })
        .collect();
    // Members are listed in the same order at every level (plan order, one per member).
    let falling = (0..members)
        .filter(|&m| strictly_falling(&per_level.iter().map(|l| l[m]).collect::<Vec<_>>()))
        .count();
    Ok(Experiment {
        id: format!("fig16-axle{axle_percent}pct"),
        figure: "16".into(),
        vehicle: format!("truck-trailer fleet of {members}"),
        speed_mps: BASE_SPEED_MPS,
        road_class: "A".into(),
        span_m: BASE_SPAN_M,
        noise_percent: 0.0,
        damping_model: "rayleigh".into(),
        signal: "difference".into(),
        points,
        monotone_fraction: Some(falling as f64 / members as f64),
        realisations: Some(members),
        level_tests,
        spectra: Vec::new(),
    })
}
