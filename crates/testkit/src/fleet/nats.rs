//! A 3-node NATS JetStream cluster on loopback for tests, with the users (trailers with their
//! publish permissions, by password or nkey, and the ingest worker) of the fleet's account.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use driveby_fleet::config::UplinkConfig;

use super::{FLEET, TempDir, free_port};

/// A NATS user of the test cluster; `publish` limits what it may publish to. With `nkey_seed`
/// it authenticates by its nkey instead of name and password.
pub struct User {
    pub name: String,
    pub password: String,
    pub publish: Option<Vec<String>>,
    pub nkey_seed: Option<String>,
}

impl User {
    pub fn trailer(name: &str) -> Self {
        Self {
            name: name.into(),
            password: format!("pw-{name}"),
            publish: Some(driveby_fleet::subjects::trailer_permissions(FLEET, name)),
            nkey_seed: None,
        }
    }
    /// A trailer that signs in with a fresh nkey pair.
    pub fn trailer_nkey(name: &str) -> Self {
        let pair = nkeys::KeyPair::new_user();
        Self {
            nkey_seed: Some(pair.seed().expect("a user key has a seed")),
            ..Self::trailer(name)
        }
    }
    pub fn ingest() -> Self {
        Self {
            name: "ingest".into(),
            password: "pw-ingest".into(),
            publish: None,
            nkey_seed: None,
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

fn nats_server() -> PathBuf {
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
        let users_conf = users
            .iter()
            .map(|u| {
                let who = match &u.nkey_seed {
                    Some(seed) => format!(
                        "nkey: \"{}\"",
                        nkeys::KeyPair::from_seed(seed)
                            .expect("seed")
                            .public_key()
                    ),
                    None => format!("user: \"{}\", password: \"{}\"", u.name, u.password),
                };
                match &u.publish {
                    None => format!("{{ {who} }}"),
                    Some(p) => {
                        let p = p
                            .iter()
                            .map(|s| format!("\"{s}\""))
                            .collect::<Vec<_>>()
                            .join(", ");
                        format!(
                            "{{ {who}, permissions: {{ publish: {{ allow: [{p}] }}, subscribe: {{ allow: [\"_INBOX.>\"] }} }} }}"
                        )
                    }
                }
            })
            .collect::<Vec<_>>()
            .join("\n      ");
        let mut confs = Vec::new();
        for i in 0..3 {
            let store = dir.path().join(format!("js-n{i}"));
            let conf = format!(
                "server_name: n{i}\nlisten: 127.0.0.1:{}\n\
                 jetstream {{ store_dir: \"{}\", max_memory_store: 64MB, max_file_store: 1GB }}\n\
                 cluster {{ name: fleet-test, listen: 127.0.0.1:{}, routes: [{route_list}] }}\n\
                 accounts {{\n  FLEET {{\n    jetstream: enabled\n    users: [\n      {users_conf}\n    ]\n  }}\n}}\n",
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
