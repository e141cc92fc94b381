//! A complete simulation case as one value: bridge, vehicle, road, motion, solver and noise.
//! It deserialises from a scenario TOML file and is what the `driveby simulate` flags override.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::bridge::{Bridge, BridgeConfig};
use crate::coupled::{Crossing, RunSpan, VehicleBlock, run};
use crate::error::{Result, VbiError, require_non_negative};
use crate::gnss::GnssErrorConfig;
use crate::motion::{SolverSettings, SpeedProfile};
use crate::noise::add_noise;
use crate::road::{IsoSynthesis, RoadClass, RoadProfile};
use crate::vehicle::VehicleModel;

const DEFAULT_SCENARIO: &str = include_str!("../presets/default-scenario.toml");

/// The built-in vehicles (data files under presets/vehicles).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VehiclePreset {
    Sprung,
    Quarter,
    QuarterPair,
    TruckTrailer,
}

impl VehiclePreset {
    pub const ALL: [Self; 4] = [
        Self::Sprung,
        Self::Quarter,
        Self::QuarterPair,
        Self::TruckTrailer,
    ];

    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Sprung => "sprung",
            Self::Quarter => "quarter",
            Self::QuarterPair => "quarter-pair",
            Self::TruckTrailer => "truck-trailer",
        }
    }

    /// The preset's vehicle description.
    pub fn model(self) -> Result<VehicleModel> {
        let text = match self {
            Self::Sprung => include_str!("../presets/vehicles/sprung.toml"),
            Self::Quarter => include_str!("../presets/vehicles/quarter.toml"),
            Self::QuarterPair => include_str!("../presets/vehicles/quarter-pair.toml"),
            Self::TruckTrailer => include_str!("../presets/vehicles/truck-trailer.toml"),
        };
        let model: VehicleModel = toml::from_str(text).map_err(|e| VbiError::Parse {
            what: format!("built-in vehicle preset `{}`", self.name()),
            reason: e.to_string(),
        })?;
        model.validate()?;
        Ok(model)
    }
}

impl FromStr for VehiclePreset {
    type Err = VbiError;
    fn from_str(s: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|p| p.name() == s).ok_or_else(|| {
            VbiError::config(
                "vehicle.preset",
                format!("unknown vehicle `{s}`; allowed: sprung, quarter, quarter-pair, truck-trailer"),
            )
        })
    }
}

/// Either a built-in vehicle or a full description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleConfig {
    #[serde(default)]
    pub preset: Option<VehiclePreset>,
    #[serde(default)]
    pub model: Option<VehicleModel>,
}

impl VehicleConfig {
    /// A built-in vehicle.
    pub fn preset(preset: VehiclePreset) -> Self {
        Self {
            preset: Some(preset),
            model: None,
        }
    }

    /// The vehicle this configuration names.
    pub fn resolve(&self) -> Result<VehicleModel> {
        match (&self.preset, &self.model) {
            (Some(p), None) => p.model(),
            (None, Some(m)) => {
                m.validate()?;
                Ok(m.clone())
            }
            _ => Err(VbiError::config(
                "vehicle",
                "give exactly one of `preset` (sprung, quarter, quarter-pair, truck-trailer) or \
                 a `[vehicle.model]` table",
            )),
        }
    }
}

/// Road surface: smooth, an ISO 8608 class, or a measured profile (CSV of x_m, h_m).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RoadSurface {
    Smooth,
    Iso(RoadClass),
    Csv,
}

impl FromStr for RoadSurface {
    type Err = VbiError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "smooth" => Ok(Self::Smooth),
            "csv" => Ok(Self::Csv),
            _ => s.parse::<RoadClass>().map(Self::Iso).map_err(|_| {
                VbiError::config(
                    "road.class",
                    format!("unknown road `{s}`; allowed: A, B, C, D, E, F, G, H, smooth, csv"),
                )
            }),
        }
    }
}

impl fmt::Display for RoadSurface {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Smooth => f.write_str("smooth"),
            Self::Csv => f.write_str("csv"),
            Self::Iso(c) => write!(f, "{}", c.letter()),
        }
    }
}

impl Serialize for RoadSurface {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for RoadSurface {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// Road configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadConfig {
    #[serde(default = "default_surface")]
    pub class: RoadSurface,
    /// Length of road before the bridge, from which the front axle starts.
    #[serde(default = "default_approach")]
    pub approach_m: f64,
    /// Seed of the ISO profile; the scenario seed when absent.
    #[serde(default)]
    pub seed: Option<u64>,
    /// Path of a CSV profile (x_m, h_m, x from the start of the bridge) when class = "csv";
    /// read by the caller, since this crate does no I/O.
    #[serde(default)]
    pub csv: Option<String>,
    #[serde(default)]
    pub synthesis: IsoSynthesis,
}

fn default_surface() -> RoadSurface {
    RoadSurface::Iso(RoadClass::A)
}

fn default_approach() -> f64 {
    100.0
}

impl Default for RoadConfig {
    fn default() -> Self {
        Self {
            class: default_surface(),
            approach_m: default_approach(),
            seed: None,
            csv: None,
            synthesis: IsoSynthesis::default(),
        }
    }
}

/// Measurement noise on the acceleration channels.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfig {
    /// Noise standard deviation as a percentage of each channel's (see [`crate::noise`]).
    #[serde(default)]
    pub percent: f64,
    /// Seed of the noise; derived from the scenario seed when absent.
    #[serde(default)]
    pub seed: Option<u64>,
}

/// One simulated crossing, fully specified.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    #[serde(default)]
    pub seed: u64,
    pub bridge: BridgeConfig,
    pub vehicle: VehicleConfig,
    #[serde(default)]
    pub road: RoadConfig,
    pub motion: SpeedProfile,
    #[serde(default)]
    pub solver: SolverSettings,
    #[serde(default)]
    pub noise: NoiseConfig,
    /// Errors of the position and speed inputs (exact by default).
    #[serde(default)]
    pub gnss: GnssErrorConfig,
}

impl Scenario {
    /// The built-in default (presets/default-scenario.toml).
    pub fn default_crossing() -> Result<Self> {
        Self::from_toml(DEFAULT_SCENARIO, "built-in default scenario")
    }

    /// Parses and validates a scenario file's text; `source` names it in errors.
    pub fn from_toml(text: &str, source: &str) -> Result<Self> {
        let s: Self = toml::from_str(text).map_err(|e| VbiError::Parse {
            what: source.to_string(),
            reason: e.to_string(),
        })?;
        s.validate()?;
        Ok(s)
    }

    /// Checks every part, naming the first key at fault.
    pub fn validate(&self) -> Result<()> {
        self.bridge.properties()?;
        self.bridge.damping.validate()?;
        self.vehicle.resolve()?;
        self.motion.validate()?;
        self.solver.validate()?;
        require_non_negative("road.approach_m", self.road.approach_m)?;
        if self.road.class == RoadSurface::Csv && self.road.csv.is_none() {
            return Err(VbiError::config(
                "road.csv",
                "class = \"csv\" needs a csv path",
            ));
        }
        self.gnss.validate()?;
        if !(self.noise.percent.is_finite() && (0.0..=100.0).contains(&self.noise.percent)) {
            return Err(VbiError::config("noise.percent", "must lie in [0, 100]"));
        }
        Ok(())
    }

    /// Builds the road; `csv_text` is the content of `road.csv` when the class is "csv".
    pub fn road_profile(
        &self,
        vehicle_length_m: f64,
        csv_text: Option<&str>,
    ) -> Result<RoadProfile> {
        let r = &self.road;
        match r.class {
            RoadSurface::Smooth => Ok(RoadProfile::Smooth),
            RoadSurface::Iso(class) => {
                let x0 = -r.approach_m - vehicle_length_m - 10.0;
                let x1 = self.bridge.span_m + vehicle_length_m + 10.0;
                RoadProfile::iso8608(class, r.seed.unwrap_or(self.seed), x0, x1, &r.synthesis)
            }
            RoadSurface::Csv => {
                let text = csv_text.ok_or_else(|| {
                    VbiError::config("road.csv", "the CSV profile's content was not supplied")
                })?;
                let source = r.csv.as_deref().unwrap_or("road CSV");
                RoadProfile::from_csv(text, source)
            }
        }
    }

    /// Builds everything and runs the crossing (noise included).
    pub fn simulate(&self, csv_text: Option<&str>) -> Result<Simulated> {
        self.validate()?;
        let bridge = Bridge::build(&self.bridge)?;
        let vehicle = self.vehicle.resolve()?;
        let road = self.road_profile(vehicle.length_m(), csv_text)?;
        let crossing = self.simulate_with(&bridge, &vehicle, &road)?;
        Ok(Simulated {
            bridge,
            vehicle,
            crossing,
        })
    }

    /// Runs the crossing on already built parts (for sweeps that share them).
    pub fn simulate_with(
        &self,
        bridge: &Bridge,
        vehicle: &VehicleModel,
        road: &RoadProfile,
    ) -> Result<Crossing> {
        let block = VehicleBlock::from_model(vehicle)?;
        let x_start = -self.road.approach_m;
        let (lo, hi) = road.range_m();
        let x_end = bridge.span_m() + vehicle.length_m();
        if x_start - vehicle.length_m() < lo || x_end > hi {
            return Err(VbiError::config(
                "road.csv",
                format!(
                    "the profile covers x = {lo} .. {hi} m but the run needs {} .. {x_end} m \
                     (approach and vehicle length included)",
                    x_start - vehicle.length_m()
                ),
            ));
        }
        let cross_s = self.motion.time_to_travel(x_end - x_start)?;
        let span = RunSpan {
            x_start_front_m: x_start,
            duration_s: cross_s + self.solver.tail_s,
        };
        let mut crossing = run(bridge, &block, road, self.motion, span, &self.solver)?;
        if self.noise.percent > 0.0 {
            let base = self.noise.seed.unwrap_or(self.seed ^ 0x6e6f_6973_6531);
            for (i, axle) in crossing.axles.iter_mut().enumerate() {
                add_noise(
                    &mut axle.accel_mps2,
                    self.noise.percent,
                    base.wrapping_add(i as u64),
                )?;
            }
            add_noise(
                &mut crossing.midspan_accel_mps2,
                self.noise.percent,
                base.wrapping_add(1000),
            )?;
        }
        Ok(crossing)
    }
}

/// The outcome of [`Scenario::simulate`]: the parts it built and the recorded crossing.
#[derive(Debug, Clone)]
pub struct Simulated {
    pub bridge: Bridge,
    pub vehicle: VehicleModel,
    pub crossing: Crossing,
}
