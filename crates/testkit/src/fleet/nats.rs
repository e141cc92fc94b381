//! A 3-node NATS JetStream cluster on loopback for tests. Its fleet account is the one
//! `driveby fleet hub-config` ships: the test users are written to a roster (passwords as
//! bcrypt hashes, nkeys as public keys), [`driveby_fleet::hub::Roster`] reads it back and its
//! account text is included in every node's configuration, so the tests prove the shipped
//! permission lists, not a copy of them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use driveby_fleet::config::UplinkConfig;
use driveby_fleet::hub::Roster;

use super::{FLEET, TempDir, free_port};

/// What a test user is on the fleet's account (a roster section).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `[[trailer]]`: publishes only under its own name.
    Trailer,
    /// `[[ingest]]`: the ingest workers' permission list.
    Ingest,
    /// `[[dashboard]]`: reads the window buckets.
    Dashboard,
    /// `[[admin]]`: the whole account (the tests' stream, bucket and seeding tools).
    Admin,
}

/// A NATS user of the test cluster. With `nkey_seed` it authenticates by its nkey instead of
/// name and password.
pub struct User {
    pub name: String,
    pub password: String,
    pub role: Role,
    pub nkey_seed: Option<String>,
}

/// bcrypt cost of the test users' hashes: the lowest, so a sign-in costs about a millisecond.
const TEST_BCRYPT_COST: u32 = 4;

impl User {
    fn new(name: &str, role: Role) -> Self {
        Self {
            name: name.into(),
            password: format!("pw-{name}"),
            role,
            nkey_seed: None,
        }
    }
    pub fn trailer(name: &str) -> Self {
        Self::new(name, Role::Trailer)
    }
    /// A trailer that signs in with a fresh nkey pair.
    pub fn trailer_nkey(name: &str) -> Self {
        Self::trailer(name).with_nkey()
    }
    /// The tests' all-rights user (it makes streams and buckets and seeds objects as well as
    /// running workers): an `[[admin]]` of the roster. [`User::worker`] is the ingest workers'
    /// shipped role.
    pub fn ingest() -> Self {
        Self::new("ingest", Role::Admin)
    }
    /// An ingest worker with exactly the roster's `[[ingest]]` permissions.
    pub fn worker(name: &str) -> Self {
        Self::new(name, Role::Ingest)
    }
    /// A dashboard user with exactly the roster's `[[dashboard]]` permissions.
    pub fn dashboard(name: &str) -> Self {
        Self::new(name, Role::Dashboard)
    }
    /// The same user signing in with a fresh nkey pair instead of its password.
    pub fn with_nkey(self) -> Self {
        let pair = nkeys::KeyPair::new_user();
        Self {
            nkey_seed: Some(pair.seed().expect("a user key has a seed")),
            ..self
        }
    }
    pub fn credentials(&self) -> driveby_fleet::config::Credentials {
        if let Some(seed) = &self.nkey_seed {
            return driveby_fleet::config::Credentials::NkeySeed(seed.clone());
        }
        driveby_fleet::config::Credentials::UserPassword {
            user: self.name.clone(),
            password: self.password.clone(),
        }
    }
}

/// The roster of `users` in fleet [`FLEET`], as an operator would write it.
pub fn roster_toml(users: &[User]) -> String {
    let mut out = format!("fleet = \"{FLEET}\"\n");
    for u in users {
        let section = match u.role {
            Role::Trailer => "trailer",
            Role::Ingest => "ingest",
            Role::Dashboard => "dashboard",
            Role::Admin => "admin",
        };
        let _ = write!(out, "\n[[{section}]]\n");
        if u.role == Role::Trailer {
            let _ = writeln!(out, "name = \"{}\"", u.name);
        }
        match &u.nkey_seed {
            Some(seed) => {
                let public = nkeys::KeyPair::from_seed(seed).expect("seed").public_key();
                let _ = writeln!(out, "nkey = \"{public}\"");
            }
            None => {
                let hash = bcrypt::hash(&u.password, TEST_BCRYPT_COST).expect("bcrypt");
                if u.role != Role::Trailer {
                    let _ = writeln!(out, "user = \"{}\"", u.name);
                }
                let _ = writeln!(out, "password_hash = \"{hash}\"");
            }
        }
    }
    out
}

/// The path of the nats-server binary (Debian's package, else `PATH`).
pub fn nats_server() -> PathBuf {
    for p in ["/usr/sbin/nats-server", "/usr/bin/nats-server"] {
        if Path::new(p).exists() {
            return p.into();
        }
    }
    "nats-server".into()
}

/// Three JetStream servers clustered on loopback.
pub struct NatsCluster {
    pub dir: TempDir,
    pub ports: Vec<u16>,
    confs: Vec<PathBuf>,
    nodes: Vec<Option<Child>>,
}

impl NatsCluster {
    pub fn start(tag: &str, users: &[User]) -> Self {
        let dir = TempDir::new(&format!("nats-{tag}"));
        let ports: Vec<u16> = (0..3).map(|_| free_port()).collect();
        let routes: Vec<u16> = (0..3).map(|_| free_port()).collect();
        let route_list = routes
            .iter()
            .map(|p| format!("\"nats-route://127.0.0.1:{p}\""))
            .collect::<Vec<_>>()
            .join(", ");
        // The account exactly as `driveby fleet hub-config --roster` prints it.
        let roster = dir.path().join("roster.toml");
        std::fs::write(&roster, roster_toml(users)).expect("roster");
        let account = Roster::load(&roster)
            .expect("the test roster is valid")
            .account_config();
        std::fs::write(dir.path().join("account.conf"), account).expect("account config");
        let mut confs = Vec::new();
        for i in 0..3 {
            let store = dir.path().join(format!("js-n{i}"));
            let conf = format!(
                "server_name: n{i}\nlisten: 127.0.0.1:{}\n\
                 jetstream {{ store_dir: \"{}\", max_memory_store: 64MB, max_file_store: 1GB }}\n\
                 cluster {{ name: fleet-test, listen: 127.0.0.1:{}, routes: [{route_list}] }}\n\
                 accounts {{\n  include \"account.conf\"\n}}\n",
                ports[i],
                store.display(),
                routes[i]
            );
            let path = dir.path().join(format!("n{i}.conf"));
            std::fs::write(&path, conf).expect("nats config");
            confs.push(path);
        }
        let mut c = Self {
            dir,
            ports,
            confs,
            nodes: vec![None, None, None],
        };
        for i in 0..3 {
            c.start_node(i);
        }
        c
    }

    pub fn start_node(&mut self, i: usize) {
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.dir.path().join(format!("n{i}.log")))
            .expect("log file");
        let child = Command::new(nats_server())
            .arg("-c")
            .arg(&self.confs[i])
            .stdin(Stdio::null())
            .stdout(log.try_clone().expect("log"))
            .stderr(log)
            .spawn()
            .expect("nats-server runs (apt-get install nats-server)");
        self.nodes[i] = Some(child);
    }

    /// SIGKILL, no goodbye.
    pub fn kill_node(&mut self, i: usize) {
        if let Some(mut c) = self.nodes[i].take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    pub fn kill_all(&mut self) {
        (0..3).for_each(|i| self.kill_node(i));
    }

    pub fn start_all(&mut self) {
        (0..3).for_each(|i| self.start_node(i));
    }

    pub fn urls(&self) -> Vec<String> {
        self.ports
            .iter()
            .map(|p| format!("nats://127.0.0.1:{p}"))
            .collect()
    }

    pub fn log(&self, i: usize) -> String {
        std::fs::read_to_string(self.dir.path().join(format!("n{i}.log"))).unwrap_or_default()
    }
}

impl Drop for NatsCluster {
    fn drop(&mut self) {
        self.kill_all();
    }
}

/// The uplink of `trailer` (fleet [`FLEET`]) to `cluster`, sending from the results store
/// `store`, its spool in `dir`, polling and backing off in tens of milliseconds so that tests
/// wait on events, not on the shipped intervals.
pub fn uplink_config(
    cluster: &NatsCluster,
    dir: &Path,
    trailer: &str,
    store: &Path,
) -> UplinkConfig {
    let mut cfg = UplinkConfig::new(
        FLEET,
        trailer,
        store.to_path_buf(),
        dir.join(format!("{trailer}.uplink.sqlite")),
        cluster.urls(),
        User::trailer(trailer).credentials(),
    )
    .expect("uplink config");
    cfg.poll_interval = Duration::from_millis(50);
    cfg.backoff_min = Duration::from_millis(50);
    cfg.backoff_max = Duration::from_millis(500);
    cfg
}
