//! The dashboard's errors: what a request or the server's start can fail on, each naming
//! what failed. A request's error becomes a short page with its status; the detail goes to
//! the log, not to the browser.

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum WebError {
    /// PostgreSQL failed.
    #[error("postgres {what}: {source}")]
    Postgres {
        what: String,
        #[source]
        source: tokio_postgres::Error,
    },
    /// The fleet crate failed (connecting, migrating).
    #[error(transparent)]
    Fleet(#[from] driveby_fleet::FleetError),
    /// The bridge registry could not be read.
    #[error(transparent)]
    Config(#[from] driveby_wire::config::ConfigError),
    /// Listening or another I/O operation failed.
    #[error("{what}: {source}")]
    Io {
        what: String,
        #[source]
        source: std::io::Error,
    },
    /// A password could not be hashed, or a stored hash is malformed.
    #[error("password hash: {0}")]
    Hash(String),
    /// The operating system gave no random bytes.
    #[error("random bytes: {0}")]
    Random(String),
    /// A value given by a person (command line, form) is not allowed.
    #[error("{what}: {why}")]
    Invalid { what: String, why: String },
    /// Not signed in.
    #[error("not signed in")]
    Unauthorized,
    /// Signed in, but the role does not allow it, or the form's CSRF token is wrong.
    #[error("forbidden: {0}")]
    Forbidden(&'static str),
    /// Nothing there (or nothing this account's fleet may see).
    #[error("not found")]
    NotFound,
}

impl WebError {
    pub fn pg(what: impl Into<String>) -> impl FnOnce(tokio_postgres::Error) -> Self {
        let what = what.into();
        move |source| Self::Postgres { what, source }
    }

    pub fn invalid(what: impl Into<String>, why: impl Into<String>) -> Self {
        Self::Invalid {
            what: what.into(),
            why: why.into(),
        }
    }

    fn status(&self) -> StatusCode {
        match self {
            Self::Unauthorized => StatusCode::UNAUTHORIZED,
            Self::Forbidden(_) => StatusCode::FORBIDDEN,
            Self::NotFound => StatusCode::NOT_FOUND,
            Self::Invalid { .. } => StatusCode::BAD_REQUEST,
            Self::Postgres { .. } => StatusCode::SERVICE_UNAVAILABLE,
            _ => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }
}

impl IntoResponse for WebError {
    fn into_response(self) -> Response {
        let status = self.status();
        let shown = match &self {
            Self::Invalid { what, why } => format!("{what}: {why}"),
            Self::Forbidden(why) => format!("forbidden: {why}"),
            Self::Unauthorized => "sign in first".to_owned(),
            Self::NotFound => "not found".to_owned(),
            Self::Postgres { .. } => "the fleet database is not answering".to_owned(),
            _ => "internal error".to_owned(),
        };
        if status.is_server_error() {
            tracing::warn!(error = %self, "request failed");
        }
        (status, crate::html::error_page(status, &shown)).into_response()
    }
}

/// The dashboard's result type.
pub type Result<T, E = WebError> = std::result::Result<T, E>;
