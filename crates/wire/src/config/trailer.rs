//! trailer.toml: axle spacing, which sensor node sits on which axle, per-node calibration and
//! where the GNSS antenna is relative to the front trailer axle.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Check, ConfigError, parse_toml, read};
use crate::axle::Axle;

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
        }
    }
}

impl TrailerConfig {
    /// Reads, parses and validates a trailer.toml.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        Self::from_toml_str(&read(path)?, &path.display().to_string())
    }

    /// Parses and validates TOML text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: Self = parse_toml(text, origin)?;
        cfg.validate(origin)?;
        Ok(cfg)
    }

    /// Checks ranges and that each axle has exactly one node.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let c = Check { origin };
        c.range("axle_spacing_m", self.axle_spacing_m, 0.1, 20.0)?;
        let a = &self.gnss_antenna;
        c.range("gnss_antenna.forward_m", a.forward_m, -50.0, 50.0)?;
        c.range("gnss_antenna.left_m", a.left_m, -5.0, 5.0)?;
        c.range("gnss_antenna.up_m", a.up_m, -1.0, 10.0)?;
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
