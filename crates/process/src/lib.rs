//! The processor of drive-by bridge monitoring: from a stream of trailer-axle samples, GNSS
//! fixes and speed samples to crossing reports with damping indicators, baselines and change
//! warnings.
//!
//! | module | job |
//! |---|---|
//! | [`detector`] | which bridge is being crossed, when each trailer axle enters and leaves it, aborted crossings |
//! | [`series`] | bounded ring buffers of the streams and the uniform windows cut from them |
//! | [`analysis`] | **the** function: (samples, speed track, bridge) → [`CrossingReport`] |
//! | [`damping`] | the damping indicator the baselines compare: peak over the moving-load prediction |
//! | [`baseline`] | per-bridge baselines, the speed-matched change statistic, its self-calibrated alarm |
//! | [`processor`] | all of the above as one sans-io state machine, fed by live and offline paths |
//! | [`recording`] | offline input: MCAP recordings in the `wire::topics` format |
//! | [`live`] | live input: iceoryx2 subscribers on a WaitSet, and the `/crossing/report` publisher |
//! | [`reorder`] | the live inputs in time order across their services |
//! | [`store`] | SQLite results store with migrations and a non-blocking writer thread |
//!
//! ```
//! use driveby_process::processor::{Output, Processor};
//! use driveby_wire::config::{BridgesConfig, ProcessConfig, TrailerConfig};
//!
//! let bridges = BridgesConfig::default();
//! let mut p = Processor::new(&bridges.bridges, &TrailerConfig::default(), &ProcessConfig::default());
//! p.push_speed(0, 20.0);
//! p.finish();
//! assert!(p.take_outputs().iter().all(|o| !matches!(o, Output::Report(_))));
//! ```

pub mod analysis;
pub mod baseline;
pub mod damping;
pub mod detector;
pub mod error;
pub mod live;
pub mod processor;
pub mod recording;
pub mod reorder;
pub mod report;
pub mod series;
pub mod store;

pub use analysis::{CrossingInput, analyze_crossing};
pub use error::{ProcessError, Result};
pub use report::CrossingReport;
