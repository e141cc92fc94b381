//! A throwaway PostgreSQL cluster for tests: initdb and pg_ctl from the installed server, run as
//! `nobody` when the tests run as root (the server refuses root), on a free loopback port.

use std::path::PathBuf;
use std::process::{Command, Stdio};

use super::{TempDir, free_port};

fn pg_bin(name: &str) -> PathBuf {
    let mut found: Vec<PathBuf> = std::fs::read_dir("/usr/lib/postgresql")
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.path().join("bin").join(name))
                .filter(|p| p.exists())
                .collect()
        })
        .unwrap_or_default();
    found.sort();
    found.pop().unwrap_or_else(|| name.into())
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false)
}

/// Runs a PostgreSQL tool, as `nobody` when we are root (the server refuses root).
fn pg_run(args: &[String]) -> std::process::Output {
    let mut cmd = if is_root() {
        let line = args
            .iter()
            .map(|a| format!("'{a}'"))
            .collect::<Vec<_>>()
            .join(" ");
        let mut c = Command::new("su");
        c.args(["-s", "/bin/bash", "nobody", "-c", &line]);
        c
    } else {
        let mut c = Command::new(&args[0]);
        c.args(&args[1..]);
        c
    };
    cmd.stdin(Stdio::null())
        .output()
        .expect("PostgreSQL tools run")
}

/// A throwaway PostgreSQL cluster.
pub struct Postgres {
    _dir: TempDir,
    data: PathBuf,
    pub port: u16,
}

impl Postgres {
    pub fn start(tag: &str) -> Self {
        let dir = TempDir::new(&format!("pg-{tag}"));
        let data = dir.path().join("data");
        std::fs::create_dir_all(&data).expect("pg dir");
        if is_root() {
            let st = Command::new("chown")
                .args(["-R", "nobody"])
                .arg(dir.path())
                .status()
                .expect("chown");
            assert!(st.success(), "chown nobody");
        }
        let d = data.display().to_string();
        let port = free_port();
        let out = pg_run(&[
            pg_bin("initdb").display().to_string(),
            "-D".into(),
            d.clone(),
            "-A".into(),
            "trust".into(),
            "-U".into(),
            "postgres".into(),
            "--no-sync".into(),
        ]);
        assert!(
            out.status.success(),
            "initdb: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let out = pg_run(&[
            pg_bin("pg_ctl").display().to_string(),
            "-D".into(),
            d.clone(),
            "-o".into(),
            format!("-p {port} -k {d} -c listen_addresses=127.0.0.1 -c fsync=off"),
            "-l".into(),
            format!("{d}/log"),
            "-w".into(),
            "start".into(),
        ]);
        assert!(
            out.status.success(),
            "pg_ctl start: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        Self {
            _dir: dir,
            data,
            port,
        }
    }

    pub fn conn_str(&self) -> String {
        format!(
            "host=127.0.0.1 port={} user=postgres dbname=postgres",
            self.port
        )
    }

    /// `pg_ctl restart -m fast`: every connection is cut, the server comes back on its port.
    pub fn restart(&self) {
        let d = self.data.display().to_string();
        let out = pg_run(&[
            pg_bin("pg_ctl").display().to_string(),
            "-D".into(),
            d.clone(),
            "-m".into(),
            "fast".into(),
            "-o".into(),
            format!(
                "-p {} -k {d} -c listen_addresses=127.0.0.1 -c fsync=off",
                self.port
            ),
            "-l".into(),
            format!("{d}/log"),
            "-w".into(),
            "restart".into(),
        ]);
        assert!(
            out.status.success(),
            "pg_ctl restart: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

impl Drop for Postgres {
    fn drop(&mut self) {
        let _ = pg_run(&[
            pg_bin("pg_ctl").display().to_string(),
            "-D".into(),
            self.data.display().to_string(),
            "-m".into(),
            "immediate".into(),
            "-w".into(),
            "stop".into(),
        ]);
    }
}

/// Runs `f` with a client of the test database, migrated to the fleet's schema, on a small
/// runtime of its own.
pub fn with_pg<T>(pg: &Postgres, f: impl AsyncFnOnce(&tokio_postgres::Client) -> T) -> T {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("runtime");
    rt.block_on(async {
        let mut c = driveby_fleet::pg::connect(&pg.conn_str())
            .await
            .expect("connect");
        driveby_fleet::pg::migrate(&mut c).await.expect("migrate");
        f(&c).await
    })
}
