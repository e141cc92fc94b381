//! The fleet's errors: each names what failed and where (file, server, subject, row).

use std::path::PathBuf;

/// What can go wrong in the uplink, the ingest workers and the status query.
#[derive(Debug, thiserror::Error)]
pub enum FleetError {
    /// A configuration file or value is missing, malformed or unsafe.
    #[error(transparent)]
    Config(#[from] driveby_wire::config::ConfigError),
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// An SQLite database (the processor's store or the uplink's state) failed.
    #[error("sqlite {}: {source}", path.display())]
    Sqlite {
        path: PathBuf,
        #[source]
        source: rusqlite::Error,
    },
    /// The NATS server could not be reached or refused a request.
    #[error("nats {what}: {msg}")]
    Nats { what: String, msg: String },
    /// PostgreSQL failed.
    #[cfg(feature = "back-office")]
    #[error("postgres {what}: {source}")]
    Postgres {
        what: String,
        #[source]
        source: tokio_postgres::Error,
    },
    /// A migration recorded in `schema_migrations` differs from the one in this build, or the
    /// database was migrated by a newer build.
    #[error("postgres migrations: {0}")]
    Migration(String),
    /// The async runtime could not start.
    #[error("starting the async runtime: {0}")]
    Runtime(std::io::Error),
}

impl FleetError {
    pub(crate) fn invalid(
        origin: &str,
        key: &str,
        value: impl std::fmt::Display,
        allowed: &str,
    ) -> Self {
        Self::Config(driveby_wire::config::ConfigError::Invalid {
            origin: origin.to_owned(),
            key: key.to_owned(),
            value: value.to_string(),
            allowed: allowed.to_owned(),
        })
    }

    pub(crate) fn nats(what: impl Into<String>, err: impl std::fmt::Display) -> Self {
        Self::Nats {
            what: what.into(),
            msg: err.to_string(),
        }
    }

    #[cfg(feature = "back-office")]
    pub(crate) fn pg(what: impl Into<String>) -> impl FnOnce(tokio_postgres::Error) -> Self {
        let what = what.into();
        move |source| Self::Postgres { what, source }
    }

    pub(crate) fn sqlite(path: &std::path::Path) -> impl FnOnce(rusqlite::Error) -> Self {
        let path = path.to_path_buf();
        move |source| Self::Sqlite { path, source }
    }
}

/// The fleet's result type.
pub type Result<T, E = FleetError> = std::result::Result<T, E>;
