//! `uplink.toml` (the trailer) and `fleet.toml` (the back office): serde structs with
//! defaults a test can set in code, validated so that a bad value names its key. Secrets are
//! never in these files, only the paths of the files holding them.

use std::net::IpAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use driveby_wire::config::ConfigError;
use serde::Deserialize;

use crate::error::{FleetError, Result};
use crate::statistic::StatConfig;
use crate::subjects::valid_token;

/// How a client proves who it is to the NATS servers.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AuthConfig {
    /// NATS user (with `password_file`).
    pub user: Option<String>,
    /// File holding the user's password (first line).
    pub password_file: Option<PathBuf>,
    /// File holding an nkey seed (`SU...`), instead of user and password.
    pub nkey_seed_file: Option<PathBuf>,
}

/// Credentials read from the files [`AuthConfig`] names.
#[derive(Clone, PartialEq)]
pub enum Credentials {
    None,
    UserPassword { user: String, password: String },
    NkeySeed(String),
}

impl std::fmt::Debug for Credentials {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::None => write!(f, "None"),
            Self::UserPassword { user, .. } => write!(f, "UserPassword({user}, ***)"),
            Self::NkeySeed(_) => write!(f, "NkeySeed(***)"),
        }
    }
}

/// The NATS connection: servers, TLS and credentials.
#[derive(Debug, Clone, PartialEq)]
pub struct NatsConfig {
    /// `nats://host:port` or `tls://host:port`, any of the cluster's servers.
    pub servers: Vec<String>,
    /// TLS required. Default: on unless every server is on loopback.
    pub tls: bool,
    /// Extra root certificate (PEM) for the servers' certificates.
    pub ca_file: Option<PathBuf>,
    pub credentials: Credentials,
    /// Where replies come: a trailer's own prefix (crate::subjects::trailer_inbox), which its
    /// permissions limit it to; `None`, the client's default (`_INBOX`), for the back office.
    pub inbox_prefix: Option<String>,
}

/// What `uplink.toml` holds.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct UplinkFile {
    fleet: String,
    trailer: String,
    /// The processor's results store (read only).
    store: PathBuf,
    /// The uplink's own state (which reports the hub has acknowledged).
    state: PathBuf,
    servers: Vec<String>,
    tls: Option<bool>,
    #[serde(default)]
    allow_plaintext: bool,
    ca_file: Option<PathBuf>,
    auth: Option<AuthConfig>,
    #[serde(default = "default_backlog_warn")]
    backlog_warn: u64,
    #[serde(default = "default_batch")]
    batch: usize,
    #[serde(default = "default_poll_s")]
    poll_interval_s: f64,
    #[serde(default = "default_ack_timeout_s")]
    ack_timeout_s: f64,
    #[serde(default = "default_backoff_min_s")]
    backoff_min_s: f64,
    #[serde(default = "default_backoff_max_s")]
    backoff_max_s: f64,
    /// The acquisition daemon's recordings folder, where each crossing's raw window is cut
    /// from; without it no raw windows are sent.
    recordings: Option<PathBuf>,
    #[serde(default = "default_window_backlog_mib")]
    window_backlog_mib: u64,
    #[serde(default = "default_window_replicas")]
    window_replicas: usize,
    #[serde(default = "default_health_interval_s")]
    health_interval_s: f64,
}

fn default_window_backlog_mib() -> u64 {
    1024
}
fn default_window_replicas() -> usize {
    3
}
fn default_health_interval_s() -> f64 {
    60.0
}
fn default_backlog_warn() -> u64 {
    10_000
}
fn default_batch() -> usize {
    64
}
fn default_poll_s() -> f64 {
    2.0
}
fn default_ack_timeout_s() -> f64 {
    10.0
}
fn default_backoff_min_s() -> f64 {
    0.5
}
fn default_backoff_max_s() -> f64 {
    60.0
}

/// The uplink's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct UplinkConfig {
    pub fleet: String,
    pub trailer: String,
    pub store: PathBuf,
    pub state: PathBuf,
    pub nats: NatsConfig,
    /// A backlog (stored, not yet acknowledged reports) above this count is reported.
    pub backlog_warn: u64,
    /// Reports in flight at once.
    pub batch: usize,
    /// How often the store is read for new reports.
    pub poll_interval: Duration,
    /// How long to wait for a PubAck.
    pub ack_timeout: Duration,
    /// Retry delays after a failed round: from `backoff_min`, doubling up to `backoff_max`.
    pub backoff_min: Duration,
    pub backoff_max: Duration,
    /// The recordings folder raw windows are cut from (`None`: no raw windows).
    pub recordings: Option<PathBuf>,
    /// Raw windows waiting for the hub may take this many bytes of the state file; past it the
    /// oldest windows are dropped (reports never are) and the health summary counts them.
    pub window_backlog_bytes: u64,
    /// Copies of the trailer's window bucket, when the uplink creates it.
    pub window_replicas: usize,
    /// How often a health summary is sent.
    pub health_interval: Duration,
}

impl UplinkConfig {
    /// Settings with the defaults of `uplink.toml`; plaintext is accepted only on loopback.
    pub fn new(
        fleet: &str,
        trailer: &str,
        store: PathBuf,
        state: PathBuf,
        servers: Vec<String>,
        credentials: Credentials,
    ) -> Result<Self> {
        let origin = "uplink settings";
        check_names(origin, fleet, trailer)?;
        let mut nats = nats_config(origin, servers, None, false, None, credentials)?;
        nats.inbox_prefix = Some(crate::subjects::trailer_inbox(fleet, trailer));
        Ok(Self {
            fleet: fleet.to_owned(),
            trailer: trailer.to_owned(),
            store,
            state,
            nats,
            backlog_warn: default_backlog_warn(),
            batch: default_batch(),
            poll_interval: secs(default_poll_s()),
            ack_timeout: secs(default_ack_timeout_s()),
            backoff_min: secs(default_backoff_min_s()),
            backoff_max: secs(default_backoff_max_s()),
            recordings: None,
            window_backlog_bytes: default_window_backlog_mib() << 20,
            window_replicas: default_window_replicas(),
            health_interval: secs(default_health_interval_s()),
        })
    }

    /// Reads and validates `uplink.toml`.
    pub fn load(path: &Path) -> Result<Self> {
        let origin = path.display().to_string();
        let f: UplinkFile = parse(path)?;
        check_names(&origin, &f.fleet, &f.trailer)?;
        let credentials = read_credentials(&origin, f.auth.as_ref())?;
        let mut nats = nats_config(
            &origin,
            f.servers,
            f.tls,
            f.allow_plaintext,
            f.ca_file,
            credentials,
        )?;
        nats.inbox_prefix = Some(crate::subjects::trailer_inbox(&f.fleet, &f.trailer));
        if f.batch == 0 || f.batch > 10_000 {
            return Err(FleetError::invalid(&origin, "batch", f.batch, "1 to 10000"));
        }
        for (key, v) in [
            ("poll_interval_s", f.poll_interval_s),
            ("ack_timeout_s", f.ack_timeout_s),
            ("backoff_min_s", f.backoff_min_s),
            ("backoff_max_s", f.backoff_max_s),
            ("health_interval_s", f.health_interval_s),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 86_400.0) {
                return Err(FleetError::invalid(&origin, key, v, "0 < s <= 86400"));
            }
        }
        if !(1..=5).contains(&f.window_replicas) {
            return Err(FleetError::invalid(
                &origin,
                "window_replicas",
                f.window_replicas,
                "1 to 5",
            ));
        }
        if f.backoff_max_s < f.backoff_min_s {
            return Err(FleetError::invalid(
                &origin,
                "backoff_max_s",
                f.backoff_max_s,
                "at least backoff_min_s",
            ));
        }
        Ok(Self {
            fleet: f.fleet,
            trailer: f.trailer,
            store: f.store,
            state: f.state,
            nats,
            backlog_warn: f.backlog_warn,
            batch: f.batch,
            poll_interval: secs(f.poll_interval_s),
            ack_timeout: secs(f.ack_timeout_s),
            backoff_min: secs(f.backoff_min_s),
            backoff_max: secs(f.backoff_max_s),
            recordings: f.recordings,
            window_backlog_bytes: f.window_backlog_mib.saturating_mul(1 << 20),
            window_replicas: f.window_replicas,
            health_interval: secs(f.health_interval_s),
        })
    }
}

/// What `fleet.toml` holds.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct FleetFile {
    servers: Vec<String>,
    tls: Option<bool>,
    #[serde(default)]
    allow_plaintext: bool,
    ca_file: Option<PathBuf>,
    auth: Option<AuthConfig>,
    postgres: String,
    #[serde(default = "default_durable")]
    durable: String,
    #[serde(default = "default_replicas")]
    replicas: usize,
    #[serde(default = "default_ingest_batch")]
    batch: usize,
    #[serde(default)]
    statistic: StatFile,
}

/// fleet.toml `[statistic]`: each key optional, the defaults of [`StatConfig`].
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct StatFile {
    baseline: Option<usize>,
    sliding: Option<usize>,
    draws: Option<usize>,
    stop_after: Option<usize>,
    warning_rate: Option<f64>,
    alarm_rate: Option<f64>,
    evaluate_every_s: Option<f64>,
}

/// The longest `statistic.evaluate_every_s` accepted: 30 days.
const MAX_EVALUATE_EVERY_S: f64 = 30.0 * 86_400.0;

fn stat_config(origin: &str, f: &StatFile) -> Result<StatConfig> {
    let d = StatConfig::default();
    let c = StatConfig {
        baseline: f.baseline.unwrap_or(d.baseline),
        sliding: f.sliding.unwrap_or(d.sliding),
        draws: f.draws.unwrap_or(d.draws),
        stop_after: f.stop_after.unwrap_or(d.stop_after),
        warning_rate: f.warning_rate.unwrap_or(d.warning_rate),
        alarm_rate: f.alarm_rate.unwrap_or(d.alarm_rate),
        ..d
    };
    let c = match f.evaluate_every_s {
        None => c,
        Some(v) if (0.0..=MAX_EVALUATE_EVERY_S).contains(&v) => StatConfig {
            evaluate_every: secs(v),
            ..c
        },
        Some(v) => {
            return Err(FleetError::invalid(
                origin,
                "statistic.evaluate_every_s",
                v,
                "0 (every change) to 2592000 (30 days)",
            ));
        }
    };
    if !(10..=1000).contains(&c.baseline) {
        return Err(FleetError::invalid(
            origin,
            "statistic.baseline",
            c.baseline,
            "10 to 1000",
        ));
    }
    if !(1..c.baseline).contains(&c.sliding) {
        return Err(FleetError::invalid(
            origin,
            "statistic.sliding",
            c.sliding,
            "1 to one less than statistic.baseline",
        ));
    }
    if !(99..=1_000_000).contains(&c.draws) {
        return Err(FleetError::invalid(
            origin,
            "statistic.draws",
            c.draws,
            "99 to 1000000",
        ));
    }
    if c.stop_after > c.draws {
        return Err(FleetError::invalid(
            origin,
            "statistic.stop_after",
            c.stop_after,
            "0 (draw every split) to statistic.draws",
        ));
    }
    for (key, v) in [
        ("statistic.warning_rate", c.warning_rate),
        ("statistic.alarm_rate", c.alarm_rate),
    ] {
        if !(v > 0.0 && v < 0.5) {
            return Err(FleetError::invalid(origin, key, v, "between 0 and 0.5"));
        }
    }
    if c.alarm_rate > c.warning_rate {
        return Err(FleetError::invalid(
            origin,
            "statistic.alarm_rate",
            c.alarm_rate,
            "at most statistic.warning_rate",
        ));
    }
    Ok(c)
}

fn default_durable() -> String {
    "ingest".into()
}
fn default_replicas() -> usize {
    3
}
fn default_ingest_batch() -> usize {
    200
}

/// The back office's settings (ingest workers and status).
#[derive(Debug, Clone, PartialEq)]
pub struct FleetConfig {
    pub nats: NatsConfig,
    /// A libpq connection string (`host=... port=... user=... dbname=...`).
    pub postgres: String,
    /// The durable consumer every worker shares.
    pub durable: String,
    /// Copies of the stream (1 for a lone server, 3 for a cluster).
    pub replicas: usize,
    /// Messages fetched and committed together.
    pub batch: usize,
    /// The fleet statistic's settings.
    pub statistic: StatConfig,
}

impl FleetConfig {
    /// Settings with the defaults of `fleet.toml`.
    pub fn new(servers: Vec<String>, credentials: Credentials, postgres: &str) -> Result<Self> {
        let origin = "fleet settings";
        let nats = nats_config(origin, servers, None, false, None, credentials)?;
        Ok(Self {
            nats,
            postgres: postgres.to_owned(),
            durable: default_durable(),
            replicas: default_replicas(),
            batch: default_ingest_batch(),
            statistic: StatConfig::default(),
        })
    }

    /// Reads and validates `fleet.toml`.
    pub fn load(path: &Path) -> Result<Self> {
        let origin = path.display().to_string();
        let f: FleetFile = parse(path)?;
        let credentials = read_credentials(&origin, f.auth.as_ref())?;
        let nats = nats_config(
            &origin,
            f.servers,
            f.tls,
            f.allow_plaintext,
            f.ca_file,
            credentials,
        )?;
        if !valid_token(&f.durable) {
            return Err(FleetError::invalid(
                &origin,
                "durable",
                &f.durable,
                "letters, digits, - and _",
            ));
        }
        if !(1..=5).contains(&f.replicas) {
            return Err(FleetError::invalid(
                &origin, "replicas", f.replicas, "1 to 5",
            ));
        }
        if f.batch == 0 || f.batch > 10_000 {
            return Err(FleetError::invalid(&origin, "batch", f.batch, "1 to 10000"));
        }
        Ok(Self {
            nats,
            postgres: f.postgres,
            durable: f.durable,
            replicas: f.replicas,
            batch: f.batch,
            statistic: stat_config(&origin, &f.statistic)?,
        })
    }
}

fn secs(s: f64) -> Duration {
    Duration::from_secs_f64(s)
}

fn parse<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
        path: path.display().to_string(),
        source,
    })?;
    toml::from_str(&text).map_err(|e| {
        FleetError::Config(ConfigError::Parse {
            origin: path.display().to_string(),
            message: e.to_string().trim_end().to_owned(),
        })
    })
}

fn check_names(origin: &str, fleet: &str, trailer: &str) -> Result<()> {
    for (key, v) in [("fleet", fleet), ("trailer", trailer)] {
        if !valid_token(v) {
            return Err(FleetError::invalid(
                origin,
                key,
                format!("{v:?}"),
                "1 to 64 ASCII letters, digits, - and _",
            ));
        }
    }
    Ok(())
}

fn read_secret(origin: &str, key: &str, path: &Path) -> Result<String> {
    let text = std::fs::read_to_string(path).map_err(|source| FleetError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let line = text.lines().next().unwrap_or("").trim().to_owned();
    if line.is_empty() {
        return Err(FleetError::invalid(
            origin,
            key,
            path.display(),
            "a file whose first line is the secret",
        ));
    }
    Ok(line)
}

fn read_credentials(origin: &str, auth: Option<&AuthConfig>) -> Result<Credentials> {
    let Some(a) = auth else {
        return Ok(Credentials::None);
    };
    match (&a.user, &a.password_file, &a.nkey_seed_file) {
        (Some(user), Some(pw), None) => Ok(Credentials::UserPassword {
            user: user.clone(),
            password: read_secret(origin, "auth.password_file", pw)?,
        }),
        (None, None, Some(seed)) => Ok(Credentials::NkeySeed(read_secret(
            origin,
            "auth.nkey_seed_file",
            seed,
        )?)),
        (None, None, None) => Ok(Credentials::None),
        _ => Err(FleetError::invalid(
            origin,
            "auth",
            "that combination",
            "user with password_file, or nkey_seed_file alone",
        )),
    }
}

/// The host of a server URL (`nats://user@host:port`, `host:port`, `[::1]:4222`).
pub fn server_host(url: &str) -> &str {
    let rest = url.split_once("://").map_or(url, |(_, r)| r);
    let rest = rest.rsplit_once('@').map_or(rest, |(_, r)| r);
    let rest = rest.split('/').next().unwrap_or(rest);
    if let Some(v6) = rest.strip_prefix('[') {
        return v6.split(']').next().unwrap_or(v6);
    }
    rest.rsplit_once(':').map_or(rest, |(h, _)| h)
}

/// The host is this machine: `localhost` or a loopback address.
pub fn is_loopback_host(host: &str) -> bool {
    host.eq_ignore_ascii_case("localhost")
        || host.parse::<IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// Servers, TLS and credentials checked: TLS defaults to on unless every server is on
/// loopback, and plaintext to a host elsewhere is refused unless `allow_plaintext`.
pub fn nats_config(
    origin: &str,
    servers: Vec<String>,
    tls: Option<bool>,
    allow_plaintext: bool,
    ca_file: Option<PathBuf>,
    credentials: Credentials,
) -> Result<NatsConfig> {
    if servers.is_empty() {
        return Err(FleetError::invalid(
            origin,
            "servers",
            "[]",
            "at least one server URL",
        ));
    }
    let remote: Vec<&str> = servers
        .iter()
        .map(|s| server_host(s))
        .filter(|h| !is_loopback_host(h))
        .collect();
    let tls_scheme = servers.iter().any(|s| s.starts_with("tls://"));
    let tls = tls.unwrap_or(!remote.is_empty()) || tls_scheme;
    if !tls && !remote.is_empty() && !allow_plaintext {
        return Err(FleetError::invalid(
            origin,
            "tls",
            "false",
            &format!(
                "true for servers off this machine ({}); plaintext there needs allow_plaintext = true",
                remote.join(", ")
            ),
        ));
    }
    Ok(NatsConfig {
        servers,
        tls,
        ca_file,
        credentials,
        inbox_prefix: None,
    })
}
