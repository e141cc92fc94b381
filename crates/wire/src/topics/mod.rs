//! MCAP topics: names, JSON message structs and their JSON Schemas.
//!
//! Every topic is written with message encoding `json` and schema encoding `jsonschema`;
//! a message's log_time is its `t_ns`.

mod messages;
pub mod schemas;

pub use messages::{
    AcquireHealthMsg, CanFrameMsg, GnssFixMsg, NodeHealthMsg, SimCrackMsg, SimTruthMsg,
    SpeedSource, TrailerAccelMsg, VehicleSpeedMsg,
};

/// MCAP message encoding of every topic.
pub const MESSAGE_ENCODING: &str = "json";
/// MCAP schema encoding of every topic.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// A topic and its schema.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Topic {
    /// Channel topic, e.g. `/can/frames`.
    pub name: &'static str,
    /// Schema record name.
    pub schema_name: &'static str,
    /// The JSON Schema text.
    pub schema: &'static str,
}

/// Raw frames.
pub const CAN_FRAMES: Topic = Topic {
    name: "/can/frames",
    schema_name: "driveby.CanFrame",
    schema: schemas::CAN_FRAME,
};
/// Axle acceleration batches.
pub const TRAILER_ACCEL: Topic = Topic {
    name: "/trailer/accel",
    schema_name: "driveby.TrailerAccel",
    schema: schemas::TRAILER_ACCEL,
};
/// GNSS fixes.
pub const GNSS_FIX: Topic = Topic {
    name: "/gnss/fix",
    schema_name: "driveby.GnssFix",
    schema: schemas::GNSS_FIX,
};
/// Vehicle speed.
pub const VEHICLE_SPEED: Topic = Topic {
    name: "/vehicle/speed",
    schema_name: "driveby.VehicleSpeed",
    schema: schemas::VEHICLE_SPEED,
};
/// Acquisition health.
pub const ACQUIRE_HEALTH: Topic = Topic {
    name: "/acquire/health",
    schema_name: "driveby.AcquireHealth",
    schema: schemas::ACQUIRE_HEALTH,
};
/// Simulation ground truth.
pub const SIM_TRUTH: Topic = Topic {
    name: "/sim/truth",
    schema_name: "driveby.SimTruth",
    schema: schemas::SIM_TRUTH,
};

/// Crossing reports of `driveby process` (iceoryx2 service `driveby/crossing/report`, payload
/// `ipc::CrossingReportJson`); not recorded by acquisition, so not in [`ALL`].
pub const CROSSING_REPORT_TOPIC: &str = "/crossing/report";

/// All topics.
pub const ALL: [Topic; 6] = [
    CAN_FRAMES,
    TRAILER_ACCEL,
    GNSS_FIX,
    VEHICLE_SPEED,
    ACQUIRE_HEALTH,
    SIM_TRUTH,
];

/// The topic called `name`.
pub fn by_name(name: &str) -> Option<Topic> {
    ALL.into_iter().find(|t| t.name == name)
}
