//! Real servers for the fleet's and the dashboard's tests (feature `fleet`): a 3-node NATS
//! JetStream cluster ([`nats`]) and a throwaway PostgreSQL cluster ([`postgres`]), each on free
//! loopback ports in its own temporary directory and stopped when its guard drops; trailer
//! results stores filled with real crossing reports ([`reports`]); raw-window excerpts checked
//! with python `mcap` ([`windows`]); where a bench's CPU time goes ([`cpu`]) and the figures
//! the benches share ([`bench`]); and the small tools they share: temporary directories, free
//! ports, waiting for a condition.

pub mod bench;
pub mod cpu;
pub mod nats;
pub mod postgres;
pub mod reports;
pub mod windows;

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

pub use nats::{NatsCluster, Role, User, nats_server, roster_toml, uplink_config};
pub use postgres::{Postgres, with_pg};
pub use reports::{fill_store, fleet_count, fleet_rows, real_report};

/// The fleet every test trailer belongs to.
pub const FLEET: &str = "acme";

/// A directory removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        static N: AtomicU32 = AtomicU32::new(0);
        let p = std::env::temp_dir().join(format!(
            "driveby-fleet-{tag}-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("temp dir");
        Self(p)
    }
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A port nobody listens on right now, below the kernel's ephemeral range where it can: a
/// port handed out by binding port 0 comes from that range, where any outgoing connection
/// (the tests' own clients, reconnecting while a server restarts) may take it before the
/// server that is to listen on it starts. Each call of a process tries the next port.
pub fn free_port() -> u16 {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    const FLOOR: u32 = 10_000;
    let ephemeral_low = std::fs::read_to_string("/proc/sys/net/ipv4/ip_local_port_range")
        .ok()
        .and_then(|t| t.split_whitespace().next()?.parse::<u32>().ok())
        .unwrap_or(32_768);
    let span = ephemeral_low.saturating_sub(FLOOR);
    if span >= 1_000 {
        // Processes start apart, so two test binaries rarely try the same ports.
        let start = std::process::id().wrapping_mul(7_919) % span;
        for _ in 0..span {
            let port = FLOOR + (start + NEXT.fetch_add(1, Ordering::Relaxed)) % span;
            if TcpListener::bind(("127.0.0.1", port as u16)).is_ok() {
                return port as u16;
            }
        }
    }
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

/// Sends the fleet's log (info and up, `RUST_LOG` to change) to the test harness's captured
/// output, so a failing test prints what its workers and uplinks did. Safe to call from every
/// test of a binary: the first call installs it.
pub fn log_to_test_output() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_test_writer()
        .try_init();
}

/// Polls `f` until it returns `Some`, failing the test with `what` after `limit`.
pub async fn wait_for<T, F, Fut>(what: &str, limit: Duration, mut f: F) -> T
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = Option<T>>,
{
    let end = Instant::now() + limit;
    loop {
        if let Some(v) = f().await {
            return v;
        }
        assert!(Instant::now() < end, "timed out waiting for {what}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}
