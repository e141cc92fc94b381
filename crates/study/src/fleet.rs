//! A simulated fleet for the back office (`driveby fleet simulate`): K trailers of several
//! vehicle types, each with its own unit spread and payload, crossing M bridges on D days, with
//! a damping step on some bridges from a given day. Every crossing is simulated with
//! `driveby_vbi`, read by the processor's own analysis at its time of day
//! ([`crate::shipped::analyze_at`]), compared with the trailer's own baseline of the bridge as
//! the processor does (`driveby_process::baseline::Baselines`), and stored in the trailer's
//! results store with the processor's store code (`driveby_process::store::Store`), which is
//! what the trailer's uplink reads. Seeded: the same plan writes the same reports.
//!
//! The bridges are the detection study's (spans 15, 10, 20 and 25 m in turn, ISO class A
//! roads, the registry's annual-mean first frequency); each bridge has one road, which every
//! trailer crossing it drives, and one weather per day (its frequency factor), which every
//! crossing of that day sees. Each trailer drives a fixed route of `route` bridges once a day,
//! leaving at its own time of day, at a speed of its own per crossing. The bridges stand in a row
//! along the equator, [`BRIDGE_SPACING_DEG`] of longitude apart. With `recordings`, each
//! crossing is also written as the acquisition daemon records it
//! (`<out>/<trailer>/recordings/`, [`crate::recording`]), so the trailer's uplink cuts and sends
//! its raw window as a real trailer's does, with the trailer's `bridges.toml` and `trailer.toml`
//! beside them, so `driveby analyze` reads them again as its processor would.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result, bail};
use driveby_process::baseline::Baselines;
use driveby_process::report::Truth;
use driveby_process::store::Store;
use driveby_vbi::{
    DampingModel, IsoSynthesis, RoadClass, RoadProfile, Scenario, SpeedProfile, VehicleModel,
    VehiclePreset,
};
use driveby_wire::config::{
    AnalysisConfig, BaselineConfig, BridgeEntry, BridgesConfig, LatLon, TrailerResonances,
};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;

use crate::detection::cases::Variation;
use crate::detection::pool::{bridge, drifted, registry_f1_hz, unit_spread};
use crate::rng::Rng;
use crate::shipped::{self, ShippedDesign};

const KEY_ROAD: u64 = 0xf1ee_70ad;
const KEY_TRAILER: u64 = 0xf1ee_77a1;
const KEY_WEATHER: u64 = 0xf1ee_73e7;
const KEY_TRIP: u64 = 0xf1ee_7c05;
const DAY_NS: u64 = 86_400_000_000_000;
/// Longitude between neighbouring bridges, degrees (1.1 km on the equator).
pub const BRIDGE_SPACING_DEG: f64 = 0.01;
/// The vehicle types of the fleet, in turn: the two presets with a sensor pair.
const TYPES: [VehiclePreset; 2] = [VehiclePreset::TruckTrailer, VehiclePreset::QuarterPair];

/// What fleet to simulate.
#[derive(Debug, Clone, Serialize)]
pub struct FleetPlan {
    pub trailers: usize,
    pub bridges: usize,
    pub days: usize,
    /// Bridge spans, m, in turn (bridge k has `spans_m[k % len]`).
    pub spans_m: Vec<f64>,
    /// Bridges each trailer crosses every day (at most `bridges`).
    pub route: usize,
    /// The first `damaged` bridges change damping from `from_day` on.
    pub damaged: usize,
    pub from_day: usize,
    /// Damping ratio of every bridge, percent, and of a damaged one from `from_day`.
    pub damping_percent: f64,
    pub damaged_percent: f64,
    pub seed: u64,
    /// Midnight of day 0, ns since the Unix epoch.
    pub start_ns: u64,
    /// Day 0's day of the year (0 = 1 January), for the season's stiffness.
    pub first_day_of_year: f64,
    /// The trip-to-trip confounders and the day's weather (the detection study's).
    pub variation: Variation,
    /// Payload of each trailer, percent of its type's loaded body mass: drawn once per trailer
    /// uniformly within +- this.
    pub payload_percent: f64,
    /// Each crossing also written as the daemon's recording, for the uplink's raw windows.
    pub recordings: bool,
}

impl FleetPlan {
    /// A fleet of `trailers` over `bridges` for `days` days with the defaults: routes of up to
    /// 3 bridges, none damaged, 2 % damping (3 % once damaged), from 1 January 2026.
    pub fn new(trailers: usize, bridges: usize, days: usize) -> Self {
        Self {
            trailers,
            bridges,
            days,
            spans_m: vec![15.0, 20.0, 25.0],
            route: bridges.min(3),
            damaged: 0,
            from_day: days / 2,
            damping_percent: 2.0,
            damaged_percent: 3.0,
            seed: 1,
            start_ns: 1_767_225_600 * 1_000_000_000,
            first_day_of_year: 0.0,
            variation: Variation::default(),
            payload_percent: 20.0,
            recordings: false,
        }
    }

    /// An error naming what is out of range, if anything is.
    pub fn validate(&self) -> Result<()> {
        if self.trailers == 0 || self.bridges == 0 || self.days == 0 {
            bail!("a fleet needs at least one trailer, one bridge and one day");
        }
        if self.route == 0 || self.route > self.bridges {
            bail!(
                "a route of {} bridges out of {} (1 to {} allowed)",
                self.route,
                self.bridges,
                self.bridges
            );
        }
        if self.spans_m.is_empty()
            || !self
                .spans_m
                .iter()
                .all(|s| s.is_finite() && (5.0..=60.0).contains(s))
        {
            bail!("bridge spans {:?} m: 5 to 60 m each", self.spans_m);
        }
        if self.damaged > self.bridges {
            bail!("{} damaged bridges of {}", self.damaged, self.bridges);
        }
        for (what, p) in [
            ("damping", self.damping_percent),
            ("damaged damping", self.damaged_percent),
        ] {
            if !(p.is_finite() && p > 0.0 && p < 20.0) {
                bail!("{what} {p} %: 0 < percent < 20");
            }
        }
        if !(self.payload_percent.is_finite() && (0.0..50.0).contains(&self.payload_percent)) {
            bail!("payload spread {} %: 0 to 50", self.payload_percent);
        }
        Ok(())
    }

    /// Bridge `k`'s id.
    pub fn bridge_id(k: usize) -> String {
        format!("sim-bridge-{k:03}")
    }

    /// Trailer `i`'s id (also its folder under the output directory).
    pub fn trailer_id(i: usize) -> String {
        format!("sim-trailer-{i:04}")
    }

    /// The bridges trailer `i` crosses each day, in the order it crosses them: consecutive
    /// ones from `i * route`, so every bridge is on about as many routes as any other.
    pub fn route_of(&self, i: usize) -> Vec<usize> {
        (0..self.route)
            .map(|j| (i * self.route + j) % self.bridges)
            .collect()
    }

    /// Bridge `k`'s damping on `day`, percent.
    pub fn damping_on(&self, k: usize, day: usize) -> f64 {
        if k < self.damaged && day >= self.from_day {
            self.damaged_percent
        } else {
            self.damping_percent
        }
    }
}

/// One bridge of the fleet, as simulated and as its owner configured it.
#[derive(Debug, Clone, Serialize)]
pub struct FleetBridge {
    pub id: String,
    pub span_m: f64,
    /// The registry's first frequency (the annual-mean intact bridge), Hz.
    pub f1_hz: f64,
    pub road_seed: u64,
    /// Where its deck starts (it runs north from there).
    pub deck_start: LatLon,
    /// From this day on its damping is the plan's `damaged_percent` (None: never).
    pub damaged_from_day: Option<usize>,
}

/// One trailer of the fleet and what it stored.
#[derive(Debug, Clone, Serialize)]
pub struct FleetTrailer {
    pub id: String,
    pub vehicle: String,
    /// Its payload: the loaded body's mass over the preset's.
    pub payload_factor: f64,
    pub route: Vec<String>,
    pub store: PathBuf,
    /// The folder of its crossings' recordings (with the plan's `recordings`).
    pub recordings: Option<PathBuf>,
    /// Their size, bytes.
    pub recording_bytes: u64,
    pub crossings: usize,
    /// Reports stored (a crossing already in the store is not stored again).
    pub stored: usize,
    /// Reports with a damping indicator the fleet statistic can use.
    pub with_indicator: usize,
}

/// What [`simulate`] made.
#[derive(Debug, Clone, Serialize)]
pub struct FleetRun {
    pub plan: FleetPlan,
    pub bridges: Vec<FleetBridge>,
    pub trailers: Vec<FleetTrailer>,
    pub crossings: usize,
    pub stored: usize,
    pub with_indicator: usize,
    /// Bytes of all the recordings written (0 without the plan's `recordings`).
    pub recording_bytes: u64,
    pub seconds: f64,
    pub threads: usize,
}

/// The trailer type's vehicle and the resonances its trailer.toml names.
fn preset(t: VehiclePreset) -> Result<(VehicleModel, Option<TrailerResonances>)> {
    let res = match t {
        VehiclePreset::TruckTrailer => Some(TrailerResonances::truck_trailer()),
        _ => None,
    };
    Ok((t.model()?, res))
}

/// Trailer `i`'s own unit of its type (each axle and body off the data sheet by the unit
/// spread) with its payload on the loaded body (the truck's, or the front car's).
fn unit(plan: &FleetPlan, base: &VehicleModel, i: usize) -> (VehicleModel, f64) {
    let mut rng = Rng::keyed(plan.seed, &[KEY_TRAILER, i as u64]);
    let mut v = base.clone();
    unit_spread(&mut v, plan.variation.trailer_unit_percent, &mut rng);
    let payload = 1.0 + plan.payload_percent / 100.0 * (2.0 * rng.uniform() - 1.0);
    if let Some(body) = v.bodies.first_mut() {
        body.mass_kg *= payload;
        if let Some(i) = body.pitch_inertia_kgm2.as_mut() {
            *i *= payload;
        }
    }
    (v, payload)
}

/// Where bridge `k`'s deck starts: `k` spacings east of the first, on the equator.
fn deck_start(k: usize) -> LatLon {
    LatLon {
        lat_deg: 0.0,
        lon_deg: k as f64 * BRIDGE_SPACING_DEG,
    }
}

/// `entry` moved, its shape kept, so that its deck starts at `start`.
fn placed(entry: &BridgeEntry, start: LatLon) -> BridgeEntry {
    let mut e = entry.clone();
    let (north, east) = (
        start.lat_deg - e.deck_start.lat_deg,
        start.lon_deg - e.deck_start.lon_deg,
    );
    for p in [&mut e.deck_start, &mut e.deck_end] {
        p.lat_deg += north;
        p.lon_deg += east;
    }
    e
}

/// Writes what a trailer's processor reads beside its recordings: `bridges.toml` with the
/// bridges of its route and `trailer.toml`, as its owner configured them.
fn write_configs(dir: &Path, designs: &[ShippedDesign]) -> Result<()> {
    let bridges = BridgesConfig {
        bridges: designs.iter().map(|d| d.bridge.clone()).collect(),
    };
    let trailer = &designs.first().context("a route of no bridge")?.trailer;
    for (name, text) in [
        ("bridges.toml", toml::to_string(&bridges)?),
        ("trailer.toml", toml::to_string(trailer)?),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// A progress bar on a terminal; elsewhere a line now and then.
fn progress(len: usize) -> ProgressBar {
    if !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len as u64);
    if let Ok(style) = ProgressStyle::with_template(
        "fleet: [{elapsed_precise}] {wide_bar} {pos}/{len} crossings (eta {eta})",
    ) {
        bar.set_style(style);
    }
    bar
}

/// [`simulate`] on `jobs` worker threads (0: every core).
pub fn simulate_on(plan: &FleetPlan, out: &Path, jobs: usize) -> Result<FleetRun> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .context("starting the worker threads")?
        .install(|| simulate(plan, out))
}

/// Simulates the fleet of `plan` into `out`: one folder per trailer holding its results store
/// (`<out>/<trailer>/results.sqlite`), and `<out>/fleet.json` describing what was made. Runs on
/// the current rayon pool, one trailer per task; progress on stderr.
pub fn simulate(plan: &FleetPlan, out: &Path) -> Result<FleetRun> {
    plan.validate()?;
    let start = Instant::now();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let var = &plan.variation;
    let mut scenario = Scenario::default_crossing()?;
    scenario.noise.percent = var.noise_percent;
    scenario.solver.tail_s =
        shipped::tail_s(&AnalysisConfig::default()) + 3.0 * var.gnss_error_m / var.speed_min_mps;
    let types: Vec<(VehicleModel, Option<TrailerResonances>)> =
        TYPES.iter().map(|&t| preset(t)).collect::<Result<_>>()?;
    let longest = types
        .iter()
        .map(|(v, _)| v.length_m())
        .fold(0.0_f64, f64::max);

    let mut bridges = Vec::new();
    let mut roads = Vec::new();
    for k in 0..plan.bridges {
        let span_m = plan.spans_m[k % plan.spans_m.len()];
        let road_seed = Rng::keyed(plan.seed, &[KEY_ROAD, k as u64]).next_u64();
        roads.push(RoadProfile::iso8608(
            RoadClass::A,
            road_seed,
            -scenario.road.approach_m - longest - 10.0,
            span_m + longest + 10.0,
            &IsoSynthesis::default(),
        )?);
        bridges.push(FleetBridge {
            id: FleetPlan::bridge_id(k),
            span_m,
            f1_hz: registry_f1_hz(span_m)?,
            road_seed,
            deck_start: deck_start(k),
            damaged_from_day: (k < plan.damaged).then_some(plan.from_day),
        });
    }
    // One weather per bridge and day: the season's frequency factor and the day's own.
    let weather: Vec<Vec<f64>> = (0..plan.bridges)
        .map(|k| {
            (0..plan.days)
                .map(|d| {
                    let mut rng = Rng::keyed(plan.seed, &[KEY_WEATHER, k as u64, d as u64]);
                    var.season_factor(plan.first_day_of_year + d as f64)
                        * (1.0 + var.weather_percent / 100.0 * rng.normal())
                })
                .collect()
        })
        .collect();

    let total = plan.trailers * plan.days * plan.route;
    eprintln!(
        "fleet: simulating {} trailers x {} bridges a day x {} days ({total} crossings) over {} bridges on {} threads",
        plan.trailers,
        plan.route,
        plan.days,
        plan.bridges,
        rayon::current_num_threads()
    );
    let bar = progress(total);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let trailers: Vec<FleetTrailer> = (0..plan.trailers)
        .into_par_iter()
        .map(|i| {
            let t = simulate_trailer(plan, i, out, &types, &bridges, &roads, &weather, &scenario)
                .with_context(|| format!("trailer {}", FleetPlan::trailer_id(i)))?;
            bar.inc(t.crossings as u64);
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if bar.is_hidden() && (n.is_multiple_of(50) || n == plan.trailers) {
                eprintln!(
                    "fleet: {n} of {} trailers stored ({:.1} s)",
                    plan.trailers,
                    start.elapsed().as_secs_f64()
                );
            }
            Ok(t)
        })
        .collect::<Result<_>>()?;
    bar.finish_and_clear();
    let run = FleetRun {
        plan: plan.clone(),
        crossings: trailers.iter().map(|t| t.crossings).sum(),
        stored: trailers.iter().map(|t| t.stored).sum(),
        with_indicator: trailers.iter().map(|t| t.with_indicator).sum(),
        recording_bytes: trailers.iter().map(|t| t.recording_bytes).sum(),
        bridges,
        trailers,
        seconds: start.elapsed().as_secs_f64(),
        threads: rayon::current_num_threads(),
    };
    let json = serde_json::to_string_pretty(&run)?;
    let path = out.join("fleet.json");
    std::fs::write(&path, json).with_context(|| format!("writing {}", path.display()))?;
    eprintln!(
        "fleet: {} crossings ({} with a damping indicator) in {:.1} s",
        run.crossings, run.with_indicator, run.seconds
    );
    Ok(run)
}

/// Trailer `i`'s days, in time order: simulated, read, compared with its baselines, stored.
#[allow(clippy::too_many_arguments)]
fn simulate_trailer(
    plan: &FleetPlan,
    i: usize,
    out: &Path,
    types: &[(VehicleModel, Option<TrailerResonances>)],
    bridges: &[FleetBridge],
    roads: &[RoadProfile],
    weather: &[Vec<f64>],
    scenario: &Scenario,
) -> Result<FleetTrailer> {
    let ty = i % types.len();
    let (nominal, resonances) = &types[ty];
    let (vehicle, payload_factor) = unit(plan, nominal, i);
    let id = FleetPlan::trailer_id(i);
    let dir = out.join(&id);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let store_path = dir.join("results.sqlite");
    let mut store = Store::open(&store_path)?;
    let recordings = plan.recordings.then(|| dir.join("recordings"));
    if let Some(r) = &recordings {
        std::fs::create_dir_all(r).with_context(|| format!("creating {}", r.display()))?;
    }
    let mut recording_bytes = 0;
    let route = plan.route_of(i);
    // What the owner configured: each bridge as the registry has it, the type's data sheet.
    let designs: Vec<ShippedDesign> = route
        .iter()
        .map(|&k| {
            let b = &bridges[k];
            let mut d = ShippedDesign::for_vehicle(&b.id, b.span_m, b.f1_hz, nominal, *resonances)?;
            d.bridge = placed(&d.bridge, b.deck_start);
            Ok(d)
        })
        .collect::<Result<_>>()?;
    if recordings.is_some() {
        write_configs(&dir, &designs)?;
    }
    let vehicle_cfg = designs.first().and_then(|d| d.trailer.vehicle.clone());
    let mut baselines = Baselines::new(BaselineConfig::default(), vehicle_cfg);
    let var = &plan.variation;
    let (mut crossings, mut stored, mut with_indicator) = (0, 0, 0);
    for day in 0..plan.days {
        let mut rng = Rng::keyed(plan.seed, &[KEY_TRIP, i as u64, day as u64]);
        // Leaves between 06:00 and 14:00; 20 to 60 minutes between bridges.
        let mut t_ns = plan.start_ns
            + day as u64 * DAY_NS
            + ((6.0 + 8.0 * rng.uniform()) * 3600e9).round() as u64;
        for (j, &k) in route.iter().enumerate() {
            let b = &bridges[k];
            let damping = plan.damping_on(k, day);
            let speed = rng.between(var.speed_min_mps, var.speed_max_mps);
            let gnss_error_m = (var.gnss_error_m * rng.normal())
                .clamp(-3.0 * var.gnss_error_m, 3.0 * var.gnss_error_m);
            let v = drifted(&vehicle, var, &mut rng);
            let noise_seed = rng.next_u64();
            let what = || format!("day {day} on {}", b.id);
            let frequency_factor = weather
                .get(k)
                .and_then(|w| w.get(day))
                .copied()
                .with_context(what)?;
            let deck = bridge(b.span_m, damping, 0.0, frequency_factor).with_context(what)?;
            let mut sc = scenario.clone();
            sc.bridge = deck.config.clone();
            sc.motion = SpeedProfile::constant(speed);
            sc.noise.seed = Some(noise_seed);
            let crossing = sc.simulate_with(&deck, &v, &roads[k]).with_context(what)?;
            if let Some(r) = &recordings {
                let path = r.join(format!("{t_ns}.mcap"));
                recording_bytes += crate::recording::write_recording(
                    &path,
                    &crossing,
                    &designs[j],
                    gnss_error_m,
                    t_ns,
                )
                .with_context(what)?;
            }
            let mut report = shipped::analyze_at(&crossing, &designs[j], gnss_error_m, t_ns)
                .with_context(what)?;
            report.truth = Some(Truth {
                damping: damping / 100.0,
                damping_model: DampingModel::default().name().to_owned(),
                road: RoadClass::A.letter().to_string(),
                seed: b.road_seed,
            });
            // As the processor does: the change against this trailer's baseline, then the
            // report and (when it entered the baseline or sliding set) the baseline stored.
            report.change = baselines.update(&report);
            let usable = baselines.usable(&report).is_some();
            crossings += 1;
            if store.insert_if_new(&report)?.is_some() {
                stored += 1;
            }
            if usable {
                with_indicator += 1;
                if let Some(snapshot) = baselines.snapshot(&b.id) {
                    store.save_baseline(&snapshot, report.t_exit_ns)?;
                }
            }
            t_ns += ((20.0 + 40.0 * rng.uniform()) * 60e9).round() as u64;
        }
    }
    Ok(FleetTrailer {
        id,
        vehicle: TYPES[ty].name().to_owned(),
        payload_factor,
        route: route.iter().map(|&k| bridges[k].id.clone()).collect(),
        store: store_path,
        recordings,
        recording_bytes,
        crossings,
        stored,
        with_indicator,
    })
}
