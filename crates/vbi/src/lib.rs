//! Vehicle-bridge interaction simulator: the ground truth driveby is tested against and the
//! virtual sensor that lets the whole chain run without hardware.
//!
//! A pure library (no I/O, no threads), deterministic for a given seed: an Euler-Bernoulli FE
//! beam with damage, vehicles described by data, ISO 8608 roads, and the coupled system stepped
//! with Wilson-theta (or Newmark for cross-checks).
//!
//! ```
//! use driveby_vbi::{Scenario, VehiclePreset, VehicleConfig};
//!
//! let mut scenario = Scenario::default_crossing()?;
//! scenario.vehicle = VehicleConfig::preset(VehiclePreset::QuarterPair);
//! let sim = scenario.simulate(None)?;
//! let f1 = sim.bridge.frequencies_hz()[0];
//! assert!((f1 - 5.655).abs() < 0.01);
//! // Static deflection under the cars is negative (vertical quantities are positive upward).
//! let min = sim.crossing.midspan_disp_m.iter().cloned().fold(f64::INFINITY, f64::min);
//! assert!(min < 0.0);
//! # Ok::<(), driveby_vbi::VbiError>(())
//! ```

pub mod beam;
pub mod bridge;
pub mod coupled;
pub mod damage;
pub mod damping;
pub mod error;
pub mod fleet;
pub mod gnss;
pub mod integrator;
pub mod modal;
pub mod motion;
pub mod noise;
pub mod road;
pub mod scenario;
pub mod sections;
mod sparse;
pub mod vehicle;

pub use beam::{Beam, BeamProperties, Support};
pub use bridge::{Bridge, BridgeConfig};
pub use coupled::{AxleTrace, Crossing, RunSpan, VehicleBlock, run};
pub use damage::{Crack, PAPER_BEAM_DEPTH_M, PAPER_CRACK_AT_M};
pub use damping::{Damping, DampingModel};
pub use error::{Result, VbiError};
pub use fleet::{FleetScatter, sample_fleet};
pub use gnss::{FixError, GnssErrorConfig, GnssErrors};
pub use modal::{Modes, modal_analysis};
pub use motion::{Scheme, SolverSettings, SpeedProfile};
pub use road::{IsoSynthesis, RoadClass, RoadProfile};
pub use scenario::{
    NoiseConfig, RoadConfig, RoadSurface, Scenario, Simulated, VehicleConfig, VehiclePreset,
};
pub use vehicle::{Axle, Body, VehicleModel};
