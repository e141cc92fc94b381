//! trailer.toml: axle spacing, which sensor node sits on which axle, per-node calibration,
//! where the GNSS antenna is relative to the front trailer axle, the whole vehicle's axles
//! and static loads (for the processor's excitation-normalised damping indicator), and the
//! trailer's own resonances (which the analysis band keeps clear of, crate::config::bridges).

use serde::{Deserialize, Serialize};

use super::{Check, ConfigError, ConfigFile};
use crate::axle::Axle;

/// The truck-trailer preset's trailer body mode and axle hop, Hz ([`TrailerResonances`]).
const BODY_BOUNCE_HZ: f64 = 1.81;
const WHEEL_HOP_HZ: f64 = 8.85;

/// The trailer's geometry and sensor map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrailerConfig {
    /// Distance from the front to the rear trailer axle.
    pub axle_spacing_m: f64,
    /// GNSS antenna position relative to the front trailer axle.
    pub gnss_antenna: AntennaOffset,
    /// One entry per accelerometer node (`[[node]]` tables).
    #[serde(rename = "node")]
    pub nodes: Vec<NodeConfig>,
    /// The whole vehicle as moving loads; without it the processor falls back to the paper's
    /// peak PSD as its damping indicator.
    #[serde(default)]
    pub vehicle: Option<VehicleConfig>,
    /// The trailer's own resonances; without them the default analysis band is +-40 % around
    /// the bridge's expected f1, whatever the trailer does there.
    #[serde(default)]
    pub resonances: Option<TrailerResonances>,
}

/// The trailer's own vertical resonances, Hz. The axle accelerometers see them on every road,
/// and the axle difference does not cancel them, so a spectrum peak near one is the trailer, not
/// the bridge (crate::config::bridges::BridgeEntry::analysis_band keeps them out of the band).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrailerResonances {
    /// The highest rigid-body mode of the trailer body on its suspension (bounce or pitch).
    pub body_bounce_hz: f64,
    /// The lowest axle-hop mode (unsprung mass between suspension and tyre).
    pub wheel_hop_hz: f64,
}

impl TrailerResonances {
    /// The simulator's truck-trailer preset: the trailer's modes from its mass and stiffness
    /// matrices (crates/process/tests/band.rs checks them against the preset), to 0.01 Hz.
    pub fn truck_trailer() -> Self {
        Self {
            body_bounce_hz: BODY_BOUNCE_HZ,
            wheel_hop_hz: WHEEL_HOP_HZ,
        }
    }

    /// `(key, frequency)` of each resonance, ascending.
    pub fn named_hz(&self) -> [(&'static str, f64); 2] {
        [
            ("resonances.body_bounce_hz", self.body_bounce_hz),
            ("resonances.wheel_hop_hz", self.wheel_hop_hz),
        ]
    }

    fn validate(&self, c: &Check<'_>) -> Result<(), ConfigError> {
        c.range("resonances.body_bounce_hz", self.body_bounce_hz, 0.2, 20.0)?;
        c.range("resonances.wheel_hop_hz", self.wheel_hop_hz, 1.0, 100.0)?;
        c.require(
            self.wheel_hop_hz > self.body_bounce_hz,
            "resonances.wheel_hop_hz",
            self.wheel_hop_hz,
            format!(
                "above resonances.body_bounce_hz = {} (the unsprung mass sits on the stiffer \
                 tyre)",
                self.body_bounce_hz
            ),
        )
    }
}

/// The whole vehicle (truck and trailer) as a row of moving axle loads, front to rear.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleConfig {
    /// Each axle's distance behind the vehicle's first axle, m (the first is 0).
    pub axle_offsets_m: Vec<f64>,
    /// Each axle's static load, kN.
    pub axle_loads_kn: Vec<f64>,
    /// Numbers (1 = the first axle) of the axles carrying the front and the rear sensor node.
    pub sensor_axles: [usize; 2],
}

impl VehicleConfig {
    /// The paper's truck-trailer as the simulator's preset builds it: a three-axle rigid truck
    /// and a two-axle trailer whose axles (4 and 5) carry the sensors. The loads are the
    /// preset's static solution (its sprung masses spread over the axles through the springs).
    pub fn truck_trailer() -> Self {
        Self {
            axle_offsets_m: vec![0.0, 4.0, 5.3, 8.3, 10.3],
            axle_loads_kn: vec![91.139, 117.122, 86.039, 31.392, 31.392],
            sensor_axles: [4, 5],
        }
    }

    /// Offsets of the front and rear sensor axles behind the first axle, m (after validation).
    pub fn sensor_offsets_m(&self) -> [f64; 2] {
        let at = |k: usize| {
            self.axle_offsets_m
                .get(k.wrapping_sub(1))
                .copied()
                .unwrap_or(f64::NAN)
        };
        [at(self.sensor_axles[0]), at(self.sensor_axles[1])]
    }

    /// Static loads in N.
    pub fn loads_n(&self) -> Vec<f64> {
        self.axle_loads_kn.iter().map(|kn| kn * 1e3).collect()
    }

    fn validate(&self, c: &Check<'_>, axle_spacing_m: f64) -> Result<(), ConfigError> {
        let n = self.axle_offsets_m.len();
        c.require(
            n >= 2,
            "vehicle.axle_offsets_m",
            format!("{n} axles"),
            "at least the two sensor axles",
        )?;
        c.require(
            self.axle_loads_kn.len() == n,
            "vehicle.axle_loads_kn",
            format!("{} loads", self.axle_loads_kn.len()),
            format!("one per axle ({n})"),
        )?;
        c.require(
            self.axle_offsets_m[0] == 0.0,
            "vehicle.axle_offsets_m[0]",
            self.axle_offsets_m[0],
            "0 (offsets are measured from the first axle)",
        )?;
        for i in 1..n {
            let key = format!("vehicle.axle_offsets_m[{i}]");
            c.range(&key, self.axle_offsets_m[i], 0.0, 100.0)?;
            c.require(
                self.axle_offsets_m[i] > self.axle_offsets_m[i - 1],
                key,
                self.axle_offsets_m[i],
                "more than the axle before it (front to rear)",
            )?;
        }
        for (i, load) in self.axle_loads_kn.iter().enumerate() {
            c.range(&format!("vehicle.axle_loads_kn[{i}]"), *load, 0.1, 500.0)?;
        }
        let [front, rear] = self.sensor_axles;
        for (i, k) in [front, rear].into_iter().enumerate() {
            c.require(
                (1..=n).contains(&k),
                format!("vehicle.sensor_axles[{i}]"),
                k,
                format!("an axle number from 1 to {n}"),
            )?;
        }
        c.require(
            rear > front,
            "vehicle.sensor_axles",
            format!("[{front}, {rear}]"),
            "the front sensor axle first, then the rear one",
        )?;
        let [f, r] = self.sensor_offsets_m();
        c.require(
            ((r - f) - axle_spacing_m).abs() <= 0.01,
            "vehicle.sensor_axles",
            format!("axles {} m apart", r - f),
            format!("axles axle_spacing_m = {axle_spacing_m} m apart (within 0.01 m)"),
        )
    }
}

/// Antenna offset from the point on the road under the middle of the front trailer axle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AntennaOffset {
    /// Towards the truck (direction of travel) is positive.
    pub forward_m: f64,
    /// To the left, seen in the direction of travel, is positive.
    pub left_m: f64,
    /// Above the road is positive.
    pub up_m: f64,
}

/// One accelerometer node.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeConfig {
    /// Node id as in the DBC's `DrivebyNode` attribute.
    pub id: u8,
    /// Axle the node is mounted on.
    pub axle: Axle,
    /// Calibration applied to the node's samples.
    #[serde(default)]
    pub calibration: Calibration,
}

/// Linear calibration: `calibrated = gain * measured + offset_mps2`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// Dimensionless scale factor.
    pub gain: f64,
    /// Added after scaling.
    pub offset_mps2: f64,
}

impl Default for Calibration {
    fn default() -> Self {
        Self {
            gain: 1.0,
            offset_mps2: 0.0,
        }
    }
}

impl Calibration {
    /// The calibrated acceleration for a measured one.
    pub fn apply(&self, measured_mps2: f64) -> f64 {
        self.gain * measured_mps2 + self.offset_mps2
    }
}

impl Default for TrailerConfig {
    fn default() -> Self {
        Self {
            axle_spacing_m: 2.0,
            gnss_antenna: AntennaOffset {
                forward_m: 1.0,
                left_m: 0.0,
                up_m: 1.5,
            },
            nodes: vec![
                NodeConfig {
                    id: 1,
                    axle: Axle::Front,
                    calibration: Calibration::default(),
                },
                NodeConfig {
                    id: 2,
                    axle: Axle::Rear,
                    calibration: Calibration::default(),
                },
            ],
            vehicle: Some(VehicleConfig::truck_trailer()),
            resonances: Some(TrailerResonances::truck_trailer()),
        }
    }
}

impl ConfigFile for TrailerConfig {
    fn check(&self, origin: &str) -> Result<(), ConfigError> {
        self.validate(origin)
    }
}

impl TrailerConfig {
    /// Checks ranges and that each axle has exactly one node.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let c = Check { origin };
        c.range("axle_spacing_m", self.axle_spacing_m, 0.1, 20.0)?;
        let a = &self.gnss_antenna;
        c.range("gnss_antenna.forward_m", a.forward_m, -50.0, 50.0)?;
        c.range("gnss_antenna.left_m", a.left_m, -5.0, 5.0)?;
        c.range("gnss_antenna.up_m", a.up_m, -1.0, 10.0)?;
        if let Some(v) = &self.vehicle {
            v.validate(&c, self.axle_spacing_m)?;
        }
        if let Some(r) = &self.resonances {
            r.validate(&c)?;
        }
        for (i, n) in self.nodes.iter().enumerate() {
            c.require(n.id != 0, format!("node[{i}].id"), n.id, "1 to 255")?;
            let dup = self.nodes[..i].iter().any(|m| m.id == n.id);
            c.require(
                !dup,
                format!("node[{i}].id"),
                n.id,
                "an id no other node has",
            )?;
            c.range(
                &format!("node[{i}].calibration.gain"),
                n.calibration.gain,
                0.1,
                10.0,
            )?;
            let key = format!("node[{i}].calibration.offset_mps2");
            c.range(&key, n.calibration.offset_mps2, -50.0, 50.0)?;
        }
        for axle in Axle::ALL {
            let on_axle: Vec<usize> = (0..self.nodes.len())
                .filter(|&i| self.nodes[i].axle == axle)
                .collect();
            match on_axle.as_slice() {
                [_] => {}
                [] => c.require(
                    false,
                    "node",
                    format!("no node on the {axle} axle"),
                    "one node with axle = \"front\" and one with axle = \"rear\"",
                )?,
                [_, second, ..] => c.require(
                    false,
                    format!("node[{second}].axle"),
                    format!("\"{axle}\" (a second node on it)"),
                    "one node per axle: \"front\" or \"rear\"",
                )?,
            }
        }
        Ok(())
    }

    /// The node mounted on `axle` (validation guarantees there is one).
    pub fn node_on(&self, axle: Axle) -> Option<&NodeConfig> {
        self.nodes.iter().find(|n| n.axle == axle)
    }

    /// The configuration of node `id`, if it is on the trailer.
    pub fn node(&self, id: u8) -> Option<&NodeConfig> {
        self.nodes.iter().find(|n| n.id == id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resonances_are_checked_by_name() {
        let bad = |r: TrailerResonances| {
            let cfg = TrailerConfig {
                resonances: Some(r),
                ..TrailerConfig::default()
            };
            match cfg.validate("t.toml") {
                Err(ConfigError::Invalid { key, .. }) => key,
                other => panic!("expected a validation error, got {other:?}"),
            }
        };
        let ok = TrailerResonances::truck_trailer();
        assert!(
            TrailerConfig::default().validate("t.toml").is_ok(),
            "the default is valid"
        );
        let key = bad(TrailerResonances {
            wheel_hop_hz: -1.0,
            ..ok
        });
        assert_eq!(key, "resonances.wheel_hop_hz");
        let key = bad(TrailerResonances {
            body_bounce_hz: 9.0,
            ..ok
        });
        assert_eq!(key, "resonances.wheel_hop_hz", "bounce above the hop");
        let key = bad(TrailerResonances {
            body_bounce_hz: f64::NAN,
            ..ok
        });
        assert_eq!(key, "resonances.body_bounce_hz");
        // An unknown key in the section is refused by the parser.
        let text = "axle_spacing_m = 2.0\n[gnss_antenna]\nforward_m = 1.0\nleft_m = 0.0\n\
                    up_m = 1.5\n[[node]]\nid = 1\naxle = \"front\"\n[[node]]\nid = 2\n\
                    axle = \"rear\"\n[resonances]\nbody_bounce_hz = 1.8\nwheel_hop = 8.8\n";
        let e = TrailerConfig::from_toml_str(text, "t.toml").expect_err("unknown key");
        assert!(e.to_string().contains("wheel_hop"), "{e}");
    }
}
