//! The acquisition daemon's parts, sans-io at the core and thin adapters at the edges:
//!
//! - [`source`]: frame sources — SocketCAN, candump logs, MCAP recordings, the simulator.
//! - [`clock`]: the node clock model (sample counter → host time), robust to jitter and drift.
//! - [`core`]: frames in, calibrated and time-stamped batches, GNSS fixes and speed out.
//! - [`health`]: counters and their published forms.
//! - [`recorder`] and [`recover`]: MCAP recording with rotation, and repair of a cut-off file.
//! - [`retention`]: deleting the oldest recordings to stay under a quota and above a free-space floor.
//! - [`ipc`]: iceoryx2 publishers with paired event services.
//! - [`daemon`] and [`service`]: the run loop and systemd integration.
//!
//! ```
//! use driveby_acquire::core::{AcquireCore, CoreConfig, Output};
//! use driveby_acquire::source::{RxFrame, RxKind};
//! use driveby_wire::can::{AccelFrame, Record, TypedCodec};
//! use driveby_wire::config::TrailerConfig;
//!
//! let codec = TypedCodec::from_dbc_str(driveby_wire::DRIVEBY_DBC)?;
//! let mut core = AcquireCore::new(codec.clone(), &TrailerConfig::default(), CoreConfig::default());
//! let mut out = Vec::new();
//! for i in 0..30u16 {
//!     let accel = AccelFrame::new(1, 3 * i, &[0.1, 0.2, 0.3]).expect("3 samples");
//!     let frame = codec.encode(&Record::Accel(accel))?;
//!     let t_ns = 1_000_000_000 + (3 * u64::from(i) + 2) * 1_000_000 + 150_000;
//!     core.push(&RxFrame { t_ns, kind: RxKind::Data(frame) }, &mut out);
//! }
//! core.flush(&mut out);
//! let Some(Output::Accel(batch)) = out.first() else { panic!("expected a batch") };
//! assert_eq!(batch.first_seq, 0);
//! assert!((batch.t_ns as i64 - 1_000_000_000).abs() < 1_000);
//! assert_eq!(core.counters().frames, 30);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod clock;
pub mod core;
pub mod daemon;
pub mod error;
pub mod health;
pub mod ipc;
pub mod recorder;
pub mod recover;
pub mod retention;
pub mod service;
pub mod source;
mod utc;

pub use error::{AcquireError, IpcError, RecordError, RecoverError, SourceError};
pub use utc::{utc_rfc3339_ms, utc_stamp};
