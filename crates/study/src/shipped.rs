//! The shipped analysis on a simulated crossing: the crossing's two sensor axles and its speed
//! as the acquisition streams carry them (64-sample batches on one clock, 10 Hz speed samples),
//! cut into the processor's window by the processor's own buffers
//! (`driveby_process::series`), and read by the one per-crossing function the trailer and
//! `driveby analyze` run (`driveby_process::analyze_crossing`), with the band, damping
//! indicator and quality flags it computes. A study that reports a number "as shipped" takes it
//! from the [`CrossingReport`] this returns, never from a chain of its own.
//!
//! The only thing not taken from the live path is the crossing detector: the deck entry and exit
//! times of the sensor axles are the simulation's truth (interpolated between samples) rather
//! than GNSS fixes, so a study is not limited by a GNSS model it does not study.

use anyhow::{Context, Result, bail};
use driveby_process::CrossingReport;
use driveby_process::analysis::{CrossingInput, analyze_crossing, window_ns};
use driveby_process::detector::{CrossingEvent, GnssStats, Outcome};
use driveby_process::series::{AxleBuffer, SpeedTrack};
use driveby_vbi::{Crossing, VehicleModel};
use driveby_wire::config::{
    AnalysisConfig, BridgeEntry, LatLon, TrailerConfig, TrailerResonances, VehicleConfig,
};

/// Stream time of the crossing's first sample, ns (any value past the processor's margins).
pub const T0_NS: u64 = 1_000_000_000;
/// Samples per acquisition batch.
pub(crate) const BATCH_SAMPLES: usize = 64;
/// Interval of the speed samples, samples of the crossing (10 Hz at 1 kHz).
pub(crate) const SPEED_EVERY: usize = 100;

/// How long a simulated record must run on after the last sensor axle leaves the deck for the
/// processor to see the crossing as it would on the road: its analysis window's margin after
/// the rear axle's exit, plus two GNSS fix intervals for the detector to see the exit.
pub fn tail_s(analysis: &AnalysisConfig) -> f64 {
    analysis.margin_after_s + 0.2
}

/// What the processor is configured with: the bridge, the trailer and the analysis settings.
#[derive(Debug, Clone)]
pub struct ShippedDesign {
    pub bridge: BridgeEntry,
    /// Axle spacing, vehicle axles and loads, resonances (trailer.toml).
    pub trailer: TrailerConfig,
    pub analysis: AnalysisConfig,
}

impl ShippedDesign {
    /// The design a bridge owner would configure for a simulated bridge of `span_m` and first
    /// frequency `f1_hz`, crossed by `vehicle` with the trailer `resonances` in trailer.toml:
    /// the default analysis settings, the vehicle's nominal axles and static loads.
    pub fn for_vehicle(
        bridge_id: &str,
        span_m: f64,
        f1_hz: f64,
        vehicle: &VehicleModel,
        resonances: Option<TrailerResonances>,
    ) -> Result<Self> {
        let vehicle = vehicle_config(vehicle)?;
        let [front_m, rear_m] = vehicle.sensor_offsets_m();
        Ok(Self {
            bridge: bridge_entry(bridge_id, span_m, f1_hz),
            trailer: TrailerConfig {
                axle_spacing_m: rear_m - front_m,
                vehicle: Some(vehicle),
                resonances,
                ..TrailerConfig::default()
            },
            analysis: AnalysisConfig::default(),
        })
    }

    /// The sensor axles' indices (0 = the first axle) in the crossing.
    pub(crate) fn sensor_indices(&self) -> Result<[usize; 2]> {
        let v = self
            .trailer
            .vehicle
            .as_ref()
            .context("the design names no vehicle, so no sensor axles")?;
        let [a, b] = v.sensor_axles;
        if a == 0 || b == 0 {
            bail!("sensor axles are numbered from 1, got {a} and {b}");
        }
        Ok([a - 1, b - 1])
    }
}

/// A bridge entry for a simulated deck of `span_m` with expected first frequency `f1_hz`. The
/// deck's coordinates only matter to the GNSS detector, which the studies do not run.
pub fn bridge_entry(id: &str, span_m: f64, f1_hz: f64) -> BridgeEntry {
    let north_deg = (span_m / driveby_wire::config::bridges::EARTH_RADIUS_M).to_degrees();
    BridgeEntry {
        id: id.to_string(),
        name: format!("simulated {span_m} m span"),
        span_m,
        deck_start: LatLon {
            lat_deg: 0.0,
            lon_deg: 0.0,
        },
        deck_end: LatLon {
            lat_deg: north_deg,
            lon_deg: 0.0,
        },
        expected_f1_hz: Some(f1_hz),
        band_hz: None,
    }
}

/// The vehicle as trailer.toml `[vehicle]` describes it: axle offsets behind the first axle,
/// static axle loads (kN) and the sensor axles.
pub fn vehicle_config(v: &VehicleModel) -> Result<VehicleConfig> {
    let first_m = v.axles.first().context("the vehicle has no axles")?.x_m;
    let loads_n = v.matrices()?.static_loads_n;
    let [a, b] = v
        .sensor_axles
        .context("the vehicle names no sensor axles")?;
    Ok(VehicleConfig {
        axle_offsets_m: v.axles.iter().map(|a| a.x_m - first_m).collect(),
        axle_loads_kn: loads_n.iter().map(|n| n / 1e3).collect(),
        sensor_axles: [a, b],
    })
}

/// The stream time of crossing sample `k`, ns, for a record starting at `t0_ns`.
pub(crate) fn sample_t_ns(c: &Crossing, t0_ns: u64, k: usize) -> u64 {
    t0_ns + (c.t_s[k] * 1e9).round() as u64
}

/// When the axle `offset_m` behind the first reaches deck position `x_m`, ns (linear between
/// the samples either side), for a record starting at `t0_ns`.
fn time_at(c: &Crossing, t0_ns: u64, offset_m: f64, x_m: f64) -> Result<u64> {
    let k = c
        .x_front_m
        .iter()
        .position(|&x| x - offset_m >= x_m)
        .with_context(|| format!("the axle never reaches {x_m} m on the deck"))?;
    if k == 0 {
        bail!("the record starts with the axle already past {x_m} m on the deck");
    }
    let (x0, x1) = (c.x_front_m[k - 1] - offset_m, c.x_front_m[k] - offset_m);
    let (t0, t1) = (c.t_s[k - 1], c.t_s[k]);
    let t_s = t0 + (x_m - x0) / (x1 - x0) * (t1 - t0);
    Ok(t0_ns + (t_s * 1e9).round() as u64)
}

/// The detector's event for a complete crossing, timed from the simulation's truth, with the
/// deck placed `gnss_error_m` along the road from where it is (a GNSS position error: the
/// detector sees each axle at its true position plus the error, so each time is that of the
/// true position minus the error).
fn event(
    c: &Crossing,
    design: &ShippedDesign,
    sensors: [usize; 2],
    gnss_error_m: f64,
    t0_ns: u64,
) -> Result<CrossingEvent> {
    let span = c.span_m;
    let offset = |i: usize| {
        c.axle_offsets_m
            .get(i)
            .copied()
            .with_context(|| format!("the crossing has no axle {}", i + 1))
    };
    let (front_m, rear_m) = (offset(sensors[0])?, offset(sensors[1])?);
    let (start, end) = (-gnss_error_m, span - gnss_error_m);
    let rear_exit = time_at(c, t0_ns, rear_m, end)?;
    Ok(CrossingEvent {
        bridge_id: design.bridge.id.clone(),
        direction: 1,
        outcome: Outcome::Complete,
        t_front_enter_ns: time_at(c, t0_ns, front_m, start)?,
        t_front_exit_ns: Some(time_at(c, t0_ns, front_m, end)?),
        t_rear_enter_ns: Some(time_at(c, t0_ns, rear_m, start)?),
        t_rear_exit_ns: Some(rear_exit),
        t_end_ns: rear_exit,
        gnss: GnssStats::default(),
    })
}

/// The processor's report of crossing `c`, whose sensor axles carried `front_mps2` and
/// `rear_mps2` (the crossing's own accelerations, or a noisy copy of them).
pub fn analyze_axles(
    c: &Crossing,
    front_mps2: &[f64],
    rear_mps2: &[f64],
    design: &ShippedDesign,
) -> Result<CrossingReport> {
    analyze_axles_placed(c, front_mps2, rear_mps2, design, 0.0)
}

/// As [`analyze_axles`], with the crossing window placed by a GNSS fix `gnss_error_m` off
/// along the road (positive: the receiver reads the trailer ahead of where it is, so the
/// window opens and closes early).
pub fn analyze_axles_placed(
    c: &Crossing,
    front_mps2: &[f64],
    rear_mps2: &[f64],
    design: &ShippedDesign,
    gnss_error_m: f64,
) -> Result<CrossingReport> {
    analyze_axles_at(c, front_mps2, rear_mps2, design, gnss_error_m, T0_NS)
}

/// As [`analyze_axles_placed`], with the record's first sample at stream time `t0_ns` (a
/// fleet's crossings at their own times of day).
pub fn analyze_axles_at(
    c: &Crossing,
    front_mps2: &[f64],
    rear_mps2: &[f64],
    design: &ShippedDesign,
    gnss_error_m: f64,
    t0_ns: u64,
) -> Result<CrossingReport> {
    let n = c.len();
    if front_mps2.len() != n || rear_mps2.len() != n {
        bail!(
            "sensor channels of {} and {} samples for a crossing of {n}",
            front_mps2.len(),
            rear_mps2.len()
        );
    }
    let sensors = design.sensor_indices()?;
    let ev = event(c, design, sensors, gnss_error_m, t0_ns)?;
    let fs_hz = c.fs_hz();
    let keep_s = c.t_s.last().copied().unwrap_or(0.0) + 1.0;
    let mut front = AxleBuffer::new(keep_s);
    let mut rear = AxleBuffer::new(keep_s);
    let mut speed = SpeedTrack::new(keep_s);
    for k in (0..n).step_by(BATCH_SAMPLES) {
        let end = (k + BATCH_SAMPLES).min(n);
        front.push(sample_t_ns(c, t0_ns, k), fs_hz, &front_mps2[k..end]);
        rear.push(sample_t_ns(c, t0_ns, k), fs_hz, &rear_mps2[k..end]);
    }
    for k in (SPEED_EVERY / 2..n).step_by(SPEED_EVERY) {
        speed.push(sample_t_ns(c, t0_ns, k), c.speed_mps[k]);
    }
    let (w0, w1) = window_ns(&ev, &design.analysis);
    let front = front.extract(w0, w1);
    let rear = rear.extract(w0, w1);
    let speed = speed.window(w0, w1);
    Ok(analyze_crossing(&CrossingInput {
        event: &ev,
        front: front.as_ref(),
        rear: rear.as_ref(),
        speed: &speed,
        bridge: &design.bridge,
        axle_spacing_m: design.trailer.axle_spacing_m,
        vehicle: design.trailer.vehicle.as_ref(),
        resonances: design.trailer.resonances.as_ref(),
        config: &design.analysis,
    }))
}

/// The processor's report of crossing `c` as simulated.
pub fn analyze(c: &Crossing, design: &ShippedDesign) -> Result<CrossingReport> {
    analyze_placed(c, design, 0.0)
}

/// The processor's report of crossing `c` as simulated, its window placed by a GNSS fix
/// `gnss_error_m` off along the road (see [`analyze_axles_placed`]).
pub fn analyze_placed(
    c: &Crossing,
    design: &ShippedDesign,
    gnss_error_m: f64,
) -> Result<CrossingReport> {
    analyze_at(c, design, gnss_error_m, T0_NS)
}

/// As [`analyze_placed`], with the record's first sample at stream time `t0_ns`.
pub fn analyze_at(
    c: &Crossing,
    design: &ShippedDesign,
    gnss_error_m: f64,
    t0_ns: u64,
) -> Result<CrossingReport> {
    let [f, r] = design.sensor_indices()?;
    let (front, rear) = match (c.axles.get(f), c.axles.get(r)) {
        (Some(f), Some(r)) => (&f.accel_mps2, &r.accel_mps2),
        _ => bail!(
            "the crossing lacks the sensor axles {} and {}",
            f + 1,
            r + 1
        ),
    };
    analyze_axles_at(c, front, rear, design, gnss_error_m, t0_ns)
}
