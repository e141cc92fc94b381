//! Which trailer axle a sensor sits on; shared by config, MCAP topics and IPC payloads.

use serde::{Deserialize, Serialize};

/// A trailer axle. The front axle meets the road first; the rear one follows an axle spacing later.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axle {
    /// Front trailer axle.
    Front,
    /// Rear trailer axle.
    Rear,
}

impl Axle {
    /// Both axles, front first.
    pub const ALL: [Axle; 2] = [Axle::Front, Axle::Rear];

    /// The name used in TOML and JSON: "front" or "rear".
    pub fn as_str(self) -> &'static str {
        match self {
            Axle::Front => "front",
            Axle::Rear => "rear",
        }
    }

    /// Code used in IPC payloads: 0 front, 1 rear.
    pub fn code(self) -> u8 {
        match self {
            Axle::Front => 0,
            Axle::Rear => 1,
        }
    }

    /// Inverse of [`Axle::code`].
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(Axle::Front),
            1 => Some(Axle::Rear),
            _ => None,
        }
    }
}

impl std::fmt::Display for Axle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}
