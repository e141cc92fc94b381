//! The fleet: crossing reports leaving the trailer and the back office that gathers them.
//!
//! | module | job |
//! |---|---|
//! | [`subjects`] | subject names (`driveby.v1.<fleet>.<trailer>.report`), the stream, message ids |
//! | [`envelope`] | the published message: a stored report with its identity |
//! | [`config`] | `uplink.toml` and `fleet.toml`, TLS rules |
//! | [`hub`] | the roster to the hub's nats-server account: every user's permission lists |
//! | [`connect`] | one NATS connection: credentials, TLS, endless reconnects |
//! | [`uplink`] | the trailer's results store to JetStream, store and forward |
//! | [`ingest`] | durable pull consumer workers: JetStream to PostgreSQL, exactly once |
//! | [`ingest_health`] | the workers' health-summary consumer: `trailer_health` |
//! | [`pg`] | the PostgreSQL connection and its versioned migrations |
//! | [`statistic`] | the fleet statistic, pure: per-trailer permutation p-values, Stouffer per bridge, trailer problems |
//! | [`evaluate`] | the bridges' evaluations in PostgreSQL: queue, per-trailer stats, flags, states, alarms |
//! | [`status`] | bridges, their states, crossings, trailers and alarms from PostgreSQL |
//!
//! Async code (tokio) stays inside this crate: each entry point has a `*_blocking` form that
//! runs it on its own small runtime. Feature `back-office` (default) brings [`ingest`], [`pg`]
//! and [`status`]; a trailer needs only [`uplink`].

pub mod config;
pub mod connect;
pub mod envelope;
pub mod error;
#[cfg(feature = "back-office")]
pub mod evaluate;
pub mod hub;
#[cfg(feature = "back-office")]
pub mod ingest;
#[cfg(feature = "back-office")]
pub mod ingest_health;
#[cfg(feature = "back-office")]
pub mod pg;
pub mod statistic;
#[cfg(feature = "back-office")]
pub mod status;
pub mod subjects;
pub mod uplink;

pub use error::{FleetError, Result};
/// The stop signal the `run` functions watch: send `true` to end them.
pub use tokio::sync::watch;
