//! `driveby fleet hub-config --roster`: what it prints for a roster of password and nkey users
//! is a nats-server account the real nats-server accepts (`nats-server -t`, which also checks
//! every nkey), and a bad roster exits with the configuration code and a message naming the
//! file and the key.
#![cfg(feature = "fleet")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// bcrypt of "secret" at cost 4, from the C library's crypt(3) (libxcrypt).
const HASH: &str = "$2b$04$PbH/VU1epAxotlR3poHb4umlDNrSfExDCp1Cy1hFIigUczs5U9H6a";
/// User public keys of two ed25519 points (the base point and the identity), encoded as nkeys
/// are: prefix U, CRC-16 and base32, computed outside the nkeys crate.
const KEY_1: &str = "UBMGMZTGMZTGMZTGMZTGMZTGMZTGMZTGMZTGMZTGMZTGMZTGMZTGNGPY";
const KEY_2: &str = "UAAQAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAABVBG";

struct Dir(PathBuf);

impl Dir {
    fn new(tag: &str) -> Self {
        let p = std::env::temp_dir().join(format!("driveby-hub-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("temp dir");
        Self(p)
    }
    fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.0.join(name);
        std::fs::write(&p, text).expect("write");
        p
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn hub_config(roster: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_driveby"))
        .args(["fleet", "hub-config", "--roster"])
        .arg(roster)
        .output()
        .expect("run driveby")
}

fn nats_server_test(conf: &Path) -> Output {
    let bin = ["/usr/sbin/nats-server", "/usr/bin/nats-server"]
        .into_iter()
        .find(|p| Path::new(p).exists())
        .unwrap_or("nats-server");
    Command::new(bin)
        .arg("-t")
        .arg("-c")
        .arg(conf)
        .output()
        .expect("nats-server runs (apt-get install nats-server)")
}

/// The hub's configuration as the README shows it: JetStream on, the account included inside
/// `accounts { }`.
fn main_conf(dir: &Dir, account: &str) -> PathBuf {
    dir.write("acme.conf", account);
    dir.write(
        "hub.conf",
        &format!(
            "listen: 127.0.0.1:4222\njetstream {{ store_dir: \"{}\" }}\naccounts {{\n  include \"acme.conf\"\n}}\n",
            dir.0.join("js").display()
        ),
    )
}

#[test]
fn the_account_of_a_roster_of_password_and_nkey_users_passes_nats_server_t() {
    let dir = Dir::new("ok");
    let roster = dir.write(
        "roster.toml",
        &format!(
            "fleet = \"acme\"\n\
             [[trailer]]\nname = \"t1\"\npassword_hash = \"{HASH}\"\n\
             [[trailer]]\nname = \"t2\"\nnkey = \"{KEY_1}\"\n\
             [[ingest]]\nuser = \"ingest\"\npassword_hash = \"{HASH}\"\n\
             [[dashboard]]\nnkey = \"{KEY_2}\"\n\
             [[admin]]\nuser = \"operator\"\npassword_hash = \"{HASH}\"\n"
        ),
    );
    let out = hub_config(&roster);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "hub-config: {stderr}");
    let account = String::from_utf8(out.stdout).expect("utf-8");
    // Every user once, the trailers each with their own subjects only.
    for who in [
        "user: \"t1\"",
        KEY_1,
        "user: \"ingest\"",
        KEY_2,
        "user: \"operator\"",
    ] {
        assert_eq!(account.matches(who).count(), 1, "{who}: {account}");
    }
    let line_of = |who: &str| {
        let start = account.find(who).expect("user");
        let end = account[start..].find("] }").expect("its publish list") + start;
        account[start..end].to_owned()
    };
    let t1 = line_of("user: \"t1\"");
    assert!(t1.contains("\"driveby.v1.acme.t1.>\""), "{t1}");
    assert!(!t1.contains("acme.t2") && !t1.contains("-acme-t2"), "{t1}");
    assert!(account.contains("jetstream: enabled"), "{account}");

    let conf = main_conf(&dir, &account);
    let out = nats_server_test(&conf);
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "nats-server -t: {said}\n{account}");
    assert!(said.contains("is valid"), "{said}");

    // The check is a real one: a key nats-server does not take, or a cut account, fails it.
    let conf = main_conf(&dir, &account.replace(KEY_1, &KEY_1.replace('U', "A")));
    assert!(!nats_server_test(&conf).status.success());
    let cut = account.trim_end().trim_end_matches('}');
    let conf = main_conf(&dir, cut);
    assert!(!nats_server_test(&conf).status.success());
}

#[test]
fn a_roster_with_a_plaintext_password_exits_with_the_config_code_naming_the_file_and_key() {
    let dir = Dir::new("bad");
    let roster = dir.write(
        "roster.toml",
        "fleet = \"acme\"\n[[trailer]]\nname = \"t1\"\npassword_hash = \"hunter2-secret\"\n",
    );
    let out = hub_config(&roster);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(78), "EX_CONFIG: {stderr}");
    assert!(out.stdout.is_empty(), "nothing printed");
    assert!(
        stderr.contains(&roster.display().to_string())
            && stderr.contains("trailer[0].password_hash"),
        "{stderr}"
    );
    assert!(!stderr.contains("hunter2"), "{stderr}");
}
