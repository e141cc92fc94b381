//! `driveby simulate`: one crossing from a scenario file and command-line overrides, written
//! as CSV or as an MCAP recording (by the extension of --out), or transmitted as CAN frames
//! (the virtual sensor), with a short printed summary.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use driveby_vbi::{RoadSurface, Scenario, Scheme, Simulated, VehicleConfig, VehiclePreset};

use crate::bridge_args::BridgeArgs;
use crate::cmd::sim_out;
use crate::crossing_csv;
use crate::exit_code::{Code, Failure, StdoutError};

#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// Scenario file (TOML); the built-in default crossing when absent.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Write the crossing here: FILE.csv (columns), `-` (the CSV on standard output, the
    /// summary on standard error) or FILE.mcap (the topics of a recording plus /sim/truth,
    /// frames encoded by the DBC and decoded again).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Transmit the crossing as CAN frames on this interface (e.g. vcan0).
    #[arg(long)]
    pub can: Option<String>,
    /// With --can: send at the real sample rate instead of as fast as possible.
    #[arg(long, requires = "can")]
    pub realtime: bool,
    /// Vehicle: sprung, quarter, quarter-pair or truck-trailer.
    #[arg(long)]
    pub vehicle: Option<VehiclePreset>,
    /// Speed when the front axle starts the approach, m/s.
    #[arg(long)]
    pub speed_mps: Option<f64>,
    /// Constant acceleration (negative: braking), m/s^2.
    #[arg(long)]
    pub accel_mps2: Option<f64>,
    /// Road: A..H (ISO 8608 class), smooth, or csv (with --road-csv).
    #[arg(long)]
    pub road: Option<RoadSurface>,
    /// Road profile CSV (x_m, h_m; x from the start of the bridge); implies --road csv.
    #[arg(long)]
    pub road_csv: Option<PathBuf>,
    /// Approach length before the bridge, m.
    #[arg(long)]
    pub approach_m: Option<f64>,
    /// Measurement noise on the acceleration channels, percent of each channel's std.
    #[arg(long)]
    pub noise_percent: Option<f64>,
    /// Seed for road and noise.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Free vibration after the last axle has left the bridge, s.
    #[arg(long)]
    pub tail_s: Option<f64>,
    /// Time step, s.
    #[arg(long)]
    pub dt_s: Option<f64>,
    /// Integration scheme: wilson or newmark.
    #[arg(long, value_parser = ["wilson", "newmark"])]
    pub scheme: Option<String>,
    #[command(flatten)]
    pub bridge: BridgeArgs,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The scenario after file and flags.
pub fn scenario_from(args: &SimulateArgs) -> Result<(Scenario, Option<String>)> {
    let mut s = match &args.scenario {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read scenario file {}", path.display()))?;
            let source = format!("scenario file {}", path.display());
            // Validation happens after the overrides, so a flag can repair a bad value.
            toml::from_str::<Scenario>(&text)
                .map_err(|e| Failure::error(Code::Config, format!("cannot parse {source}: {e}")))?
        }
        None => Scenario::default_crossing()?,
    };
    args.bridge.apply(&mut s.bridge);
    if let Some(v) = args.vehicle {
        s.vehicle = VehicleConfig::preset(v);
    }
    if let Some(v) = args.speed_mps {
        s.motion.speed_mps = v;
    }
    if let Some(a) = args.accel_mps2 {
        s.motion.accel_mps2 = a;
    }
    if let Some(r) = args.road {
        s.road.class = r;
    }
    if let Some(p) = &args.road_csv {
        s.road.class = RoadSurface::Csv;
        s.road.csv = Some(p.display().to_string());
    }
    if let Some(a) = args.approach_m {
        s.road.approach_m = a;
    }
    if let Some(n) = args.noise_percent {
        s.noise.percent = n;
    }
    if let Some(seed) = args.seed {
        s.seed = seed;
    }
    if let Some(t) = args.tail_s {
        s.solver.tail_s = t;
    }
    if let Some(dt) = args.dt_s {
        s.solver.dt_s = dt;
    }
    match args.scheme.as_deref() {
        Some("newmark") => s.solver.scheme = Scheme::NewmarkAverage,
        Some(_) => s.solver.scheme = Scheme::default(),
        None => {}
    }
    s.validate()?;
    let csv = match (&s.road.class, &s.road.csv) {
        (RoadSurface::Csv, Some(path)) => Some(
            std::fs::read_to_string(path)
                .with_context(|| format!("cannot read road profile {path}"))?,
        ),
        _ => None,
    };
    Ok((s, csv))
}

/// Free vibration recorded after the crossing in MCAP and CAN output (covers the processor's
/// default 0.2 s window margin with room to spare).
const STREAM_TAIL_S: f64 = 1.0;

pub fn run(args: &SimulateArgs) -> Result<()> {
    let (scenario, csv) = scenario_from(args)?;
    let started = Instant::now();
    let sim = scenario.simulate(csv.as_deref())?;
    let elapsed_s = started.elapsed().as_secs_f64();
    // A recording or a transmitted crossing is analysed with margins around the window, so it
    // runs on a little past the bridge unless --tail-s says otherwise.
    let mut streamed = scenario.clone();
    if args.tail_s.is_none() {
        streamed.solver.tail_s = streamed.solver.tail_s.max(STREAM_TAIL_S);
    }
    if let Some(path) = &args.out {
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
        {
            sim_out::write_mcap(path, &streamed, csv.clone())?;
        } else if path == Path::new("-") {
            let mut w = BufWriter::new(std::io::stdout().lock());
            crossing_csv::write(&mut w, &sim.crossing)
                .and_then(|()| std::io::Write::flush(&mut w))
                .map_err(StdoutError)?;
        } else {
            write_csv(path, &sim)?;
        }
    }
    if let Some(iface) = &args.can {
        sim_out::transmit(iface, &streamed, csv.clone(), args.realtime)?;
    }
    let to_stdout = args.out.as_deref() == Some(Path::new("-"));
    let written = args.out.as_deref().filter(|_| !to_stdout);
    let summary = summarize(&scenario, &sim, elapsed_s, written);
    let lines = if args.json {
        vec![serde_json::to_string_pretty(&summary)?]
    } else {
        summary_lines(&summary)
    };
    for line in lines {
        // With the CSV on standard output, the summary goes beside it on standard error.
        if to_stdout {
            errln!("{line}");
        } else {
            outln!("{line}")?;
        }
    }
    Ok(())
}

fn write_csv(path: &Path, sim: &Simulated) -> Result<()> {
    let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut w = BufWriter::new(file);
    crossing_csv::write(&mut w, &sim.crossing)
        .and_then(|()| std::io::Write::flush(&mut w))
        .with_context(|| format!("cannot write {}", path.display()))
}

fn peak_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

fn summarize(
    s: &Scenario,
    sim: &Simulated,
    elapsed_s: f64,
    out: Option<&Path>,
) -> serde_json::Value {
    let c = &sim.crossing;
    let axles: Vec<serde_json::Value> = c
        .axles
        .iter()
        .enumerate()
        .map(|(i, a)| {
            serde_json::json!({
                "axle": i + 1,
                "offset_m": c.axle_offsets_m[i],
                "peak_accel_mps2": peak_abs(&a.accel_mps2),
                "min_contact_force_n": a.contact_force_n.iter().cloned().fold(f64::INFINITY, f64::min),
            })
        })
        .collect();
    serde_json::json!({
        "vehicle": sim.vehicle.name,
        "sensor_axles": sim.vehicle.sensor_axles,
        "span_m": sim.bridge.span_m(),
        "frequencies_hz": sim.bridge.frequencies_hz().into_iter().take(3).collect::<Vec<_>>(),
        "damping_model": s.bridge.damping.model.name(),
        "damping_percent": s.bridge.damping.ratio_percent,
        "cracks": s.bridge.cracks,
        "road": s.road.class.to_string(),
        "speed_mps": s.motion.speed_mps,
        "accel_mps2": s.motion.accel_mps2,
        "noise_percent": s.noise.percent,
        "seed": s.seed,
        "samples": c.len(),
        "duration_s": c.t_s.last().copied().unwrap_or(0.0),
        "fs_hz": c.fs_hz(),
        "min_midspan_disp_m": c.midspan_disp_m.iter().cloned().fold(f64::INFINITY, f64::min),
        "peak_midspan_accel_mps2": peak_abs(&c.midspan_accel_mps2),
        "axles": axles,
        "wall_time_s": elapsed_s,
        "csv": out.map(|p| p.display().to_string()),
    })
}

/// The summary's lines.
fn summary_lines(v: &serde_json::Value) -> Vec<String> {
    let mut lines = Vec::new();
    let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    lines.push(format!(
        "{} over a {} m bridge (f1 = {:.3} Hz, {} damping {} %), road {}, {} m/s",
        v["vehicle"].as_str().unwrap_or("?"),
        f("span_m"),
        v["frequencies_hz"][0].as_f64().unwrap_or(f64::NAN),
        v["damping_model"].as_str().unwrap_or("?"),
        f("damping_percent"),
        v["road"].as_str().unwrap_or("?"),
        f("speed_mps"),
    ));
    lines.push(format!(
        "{} samples at {} Hz ({:.2} s simulated in {:.1} ms)",
        v["samples"],
        f("fs_hz"),
        f("duration_s"),
        f("wall_time_s") * 1e3
    ));
    lines.push(format!(
        "mid-span: min deflection {:.3} mm, peak acceleration {:.3} m/s^2",
        f("min_midspan_disp_m") * 1e3,
        f("peak_midspan_accel_mps2")
    ));
    if let Some(axles) = v["axles"].as_array() {
        for a in axles {
            lines.push(format!(
                "axle {} ({:.1} m): peak acceleration {:.3} m/s^2, min contact force {:.1} kN",
                a["axle"],
                a["offset_m"].as_f64().unwrap_or(f64::NAN),
                a["peak_accel_mps2"].as_f64().unwrap_or(f64::NAN),
                a["min_contact_force_n"].as_f64().unwrap_or(f64::NAN) / 1e3
            ));
        }
    }
    if let Some(p) = v["csv"].as_str() {
        lines.push(format!("wrote {p}"));
    }
    lines
}
