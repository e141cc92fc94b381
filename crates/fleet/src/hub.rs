//! `driveby fleet hub-config`: the nats-server account of one fleet, generated from its roster,
//! so that a real hub gives every trailer exactly the permission lists of [`crate::subjects`].
//!
//! The roster (`roster.toml`) lists who may sign in to the fleet's account and as what; it holds
//! public keys and bcrypt hashes only, never a password or an nkey seed:
//!
//! ```toml
//! fleet = "acme"
//! # account = "acme"           # the account's name on the hub (default: the fleet's)
//!
//! [[trailer]]
//! name = "t1"                  # the trailer's subject token, as in its uplink.toml
//! nkey = "UD..."               # the public key of the trailer's nkey pair (its seed stays on it)
//!
//! [[trailer]]
//! name = "t2"
//! password_hash = "$2a$11$..." # signs in as user "t2" (`user = "..."` for another name)
//!
//! [[ingest]]                   # the ingest workers (fleet.toml's [auth])
//! user = "ingest"
//! password_hash = "$2a$11$..."
//!
//! [[dashboard]]                # optional: `driveby fleet web`, read-only on the window buckets
//! nkey = "U..."
//!
//! [[admin]]                    # optional: every subject of the account (the operator's tools)
//! user = "operator"
//! password_hash = "$2a$11$..."
//! ```
//!
//! Each entry signs in by `nkey` (a user public key `U...`) or by `user` with `password_hash`
//! (a bcrypt hash made by `nats server passwd` or `mkpasswd -m bcrypt`); a trailer's `user`
//! defaults to its `name`. A trailer may publish only [`subjects::trailer_permissions`]; an
//! ingest worker [`subjects::ingest_permissions`] and the reads of every trailer's window
//! bucket; the dashboard those reads alone. A trailer subscribes only to its own replies
//! ([`subjects::trailer_reply_subscribe`], the inbox its uplink uses), the back office to the
//! default inbox ([`subjects::REPLY_SUBSCRIBE`]). [`Roster::account_config`] writes the account as an entry
//! of a nats-server `accounts { }` block, with JetStream enabled, to be included there.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use driveby_wire::config::ConfigError;
use serde::Deserialize;
use serde::de::IgnoredAny;

use crate::error::{FleetError, Result};
use crate::subjects::{self, valid_token};

/// How a roster entry signs in.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Login {
    /// A user nkey's public key (`U...`).
    Nkey(String),
    /// A user name and the bcrypt hash of its password.
    Password { user: String, hash: String },
}

/// What a roster entry may do on the account.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Role {
    /// Publishes its own reports, health summaries and window bucket (the trailer's name).
    Trailer(String),
    /// Creates and consumes the stream, reads the window buckets.
    Ingest,
    /// Reads the window buckets.
    Dashboard,
    /// Anything in the account.
    Admin,
}

/// One user of the account.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Member {
    pub role: Role,
    pub login: Login,
}

/// A checked roster: every name a valid subject token, every login well formed and used once.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Roster {
    pub fleet: String,
    pub account: String,
    pub members: Vec<Member>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RosterFile {
    fleet: String,
    account: Option<String>,
    #[serde(default)]
    trailer: Vec<Entry>,
    #[serde(default)]
    ingest: Vec<Entry>,
    #[serde(default)]
    dashboard: Vec<Entry>,
    #[serde(default)]
    admin: Vec<Entry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    /// The trailer's name (trailers only).
    name: Option<String>,
    user: Option<String>,
    nkey: Option<String>,
    password_hash: Option<String>,
    /// Refused: read only to say so without echoing its value.
    password: Option<IgnoredAny>,
}

const TOKEN: &str = "1 to 64 ASCII letters, digits, - and _";
const HIDDEN: &str = "(value not shown)";

/// `$2a$`, `$2b$` or `$2y$`, a two-digit cost 04 to 31, `$`, then 53 characters of bcrypt's
/// base64 (22 of salt, 31 of hash): 60 in all.
pub fn is_bcrypt_hash(s: &str) -> bool {
    let b = s.as_bytes();
    b.len() == 60
        && (s.starts_with("$2a$") || s.starts_with("$2b$") || s.starts_with("$2y$"))
        && b[4].is_ascii_digit()
        && b[5].is_ascii_digit()
        && (4..=31).contains(&((b[4] - b'0') * 10 + (b[5] - b'0')))
        && b[6] == b'$'
        && b[7..]
            .iter()
            .all(|c| c.is_ascii_alphanumeric() || *c == b'.' || *c == b'/')
}

/// A user nkey's public key: `U...`, 56 characters, its checksum and curve point valid.
pub fn is_user_public_key(s: &str) -> bool {
    nkeys::KeyPair::from_public_key(s).is_ok_and(|k| k.key_pair_type() == nkeys::KeyPairType::User)
}

impl Roster {
    /// Reads and checks `path`; errors name the file and the key (never a secret's value).
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&path.display().to_string(), &text)
    }

    /// Checks the roster text `text`; `origin` names it in errors.
    pub fn parse(origin: &str, text: &str) -> Result<Self> {
        let file: RosterFile = toml::from_str(text).map_err(|e| {
            FleetError::Config(ConfigError::Parse {
                origin: origin.to_owned(),
                message: e.to_string().trim_end().to_owned(),
            })
        })?;
        if !valid_token(&file.fleet) {
            return Err(FleetError::invalid(
                origin,
                "fleet",
                format!("{:?}", file.fleet),
                TOKEN,
            ));
        }
        let account = file.account.unwrap_or_else(|| file.fleet.clone());
        if !valid_token(&account) {
            return Err(FleetError::invalid(
                origin,
                "account",
                format!("{account:?}"),
                TOKEN,
            ));
        }
        let mut members = Vec::new();
        // Where each trailer name, user name and nkey was first seen, for the repeats.
        let mut seen: BTreeMap<(&str, String), String> = BTreeMap::new();
        let mut once = |what: &'static str, value: &str, key: String| -> Result<()> {
            if let Some(first) = seen.get(&(what, value.to_owned())) {
                return Err(FleetError::invalid(
                    origin,
                    &key,
                    format!("{value:?}"),
                    &format!("a {what} not already given at {first}"),
                ));
            }
            seen.insert((what, value.to_owned()), key);
            Ok(())
        };
        for (section, entries) in [
            ("trailer", &file.trailer),
            ("ingest", &file.ingest),
            ("dashboard", &file.dashboard),
            ("admin", &file.admin),
        ] {
            for (i, e) in entries.iter().enumerate() {
                let at = format!("{section}[{i}]");
                let role = match (section, &e.name) {
                    ("trailer", Some(name)) => {
                        if !valid_token(name) {
                            return Err(FleetError::invalid(
                                origin,
                                &format!("{at}.name"),
                                format!("{name:?}"),
                                TOKEN,
                            ));
                        }
                        once("trailer", name, format!("{at}.name"))?;
                        Role::Trailer(name.clone())
                    }
                    ("trailer", None) => {
                        return Err(FleetError::invalid(
                            origin,
                            &format!("{at}.name"),
                            "nothing",
                            "the trailer's name, as in its uplink.toml",
                        ));
                    }
                    (_, Some(_)) => {
                        return Err(FleetError::invalid(
                            origin,
                            &format!("{at}.name"),
                            "a name",
                            "name only on a [[trailer]]; `user` names a password login",
                        ));
                    }
                    ("ingest", None) => Role::Ingest,
                    ("dashboard", None) => Role::Dashboard,
                    _ => Role::Admin,
                };
                let login = login(origin, &at, e)?;
                match &login {
                    Login::Nkey(k) => once("nkey", k, format!("{at}.nkey"))?,
                    Login::Password { user, .. } => once("user", user, format!("{at}.user"))?,
                }
                members.push(Member { role, login });
            }
        }
        Ok(Self {
            fleet: file.fleet,
            account,
            members,
        })
    }

    /// The account as an entry of a nats-server `accounts { }` block (include the text there):
    /// JetStream enabled, one user per member with its publish and subscribe allow lists.
    pub fn account_config(&self) -> String {
        let trailers: Vec<&str> = self
            .members
            .iter()
            .filter_map(|m| match &m.role {
                Role::Trailer(t) => Some(t.as_str()),
                _ => None,
            })
            .collect();
        let window_reads: Vec<String> = trailers
            .iter()
            .flat_map(|t| subjects::window_read_permissions(&self.fleet, t))
            .collect();
        let mut out = format!(
            "# The nats-server account of fleet {fleet}: `driveby fleet hub-config` wrote it from\n\
             # the fleet's roster. Include it inside the hub's `accounts {{ }}` block.\n\
             {account} {{\n  jetstream: enabled\n  users: [\n",
            fleet = self.fleet,
            account = self.account,
        );
        for m in &self.members {
            // A trailer hears only its own replies; the back office uses the default inbox.
            let replies = match &m.role {
                Role::Trailer(t) => subjects::trailer_reply_subscribe(&self.fleet, t),
                _ => subjects::REPLY_SUBSCRIBE.to_owned(),
            };
            let (what, publish) = match &m.role {
                Role::Trailer(t) => (
                    format!("trailer {t}"),
                    Some(subjects::trailer_permissions(&self.fleet, t)),
                ),
                Role::Ingest => {
                    let mut p = subjects::ingest_permissions();
                    p.extend(window_reads.iter().cloned());
                    ("ingest worker".to_owned(), Some(p))
                }
                Role::Dashboard => ("dashboard".to_owned(), Some(window_reads.clone())),
                Role::Admin => ("admin: the whole account".to_owned(), None),
            };
            let who = match &m.login {
                Login::Nkey(k) => format!("nkey: \"{k}\""),
                Login::Password { user, hash } => format!("user: \"{user}\", password: \"{hash}\""),
            };
            let _ = writeln!(out, "    # {what}");
            match publish {
                // An empty allow list could read as no list at all: deny everything instead.
                Some(p) if p.is_empty() => {
                    let _ = writeln!(
                        out,
                        "    {{ {who}, permissions: {{\n      publish: {{ deny: [\">\"] }}\n      subscribe: {{ allow: [\"{replies}\"] }}\n    }} }}"
                    );
                }
                None => {
                    let _ = writeln!(out, "    {{ {who} }}");
                }
                Some(p) => {
                    let _ = writeln!(
                        out,
                        "    {{ {who}, permissions: {{\n      publish: {{ allow: [{}] }}\n      subscribe: {{ allow: [\"{replies}\"] }}\n    }} }}",
                        quoted(&p),
                    );
                }
            }
        }
        out.push_str("  ]\n}\n");
        out
    }
}

fn quoted(list: &[String]) -> String {
    list.iter()
        .map(|s| format!("\"{s}\""))
        .collect::<Vec<_>>()
        .join(", ")
}

fn login(origin: &str, at: &str, e: &Entry) -> Result<Login> {
    if e.password.is_some() {
        return Err(FleetError::invalid(
            origin,
            &format!("{at}.password"),
            HIDDEN,
            "no password in the roster: password_hash, a bcrypt hash from `nats server passwd` \
             or `mkpasswd -m bcrypt`",
        ));
    }
    match (&e.nkey, &e.password_hash) {
        (Some(k), None) => {
            if e.user.is_some() {
                return Err(FleetError::invalid(
                    origin,
                    &format!("{at}.user"),
                    "a user name",
                    "no user name with an nkey (the key is the login)",
                ));
            }
            if !is_user_public_key(k) {
                // A seed (`S...`) is a secret: say so without showing it.
                let shown = if k.starts_with('S') {
                    "(a seed, not shown)".to_owned()
                } else {
                    format!("{k:?}")
                };
                return Err(FleetError::invalid(
                    origin,
                    &format!("{at}.nkey"),
                    shown,
                    "a user nkey's public key (U..., 56 characters, the seed stays on the client)",
                ));
            }
            Ok(Login::Nkey(k.clone()))
        }
        (None, Some(hash)) => {
            if !is_bcrypt_hash(hash) {
                return Err(FleetError::invalid(
                    origin,
                    &format!("{at}.password_hash"),
                    HIDDEN,
                    "a bcrypt hash ($2a$/$2b$/$2y$, cost 04-31, 60 characters) from \
                     `nats server passwd` or `mkpasswd -m bcrypt`",
                ));
            }
            let user = match (&e.user, &e.name) {
                (Some(u), _) => u,
                (None, Some(name)) => name,
                (None, None) => {
                    return Err(FleetError::invalid(
                        origin,
                        &format!("{at}.user"),
                        "nothing",
                        "the user name the password signs in as",
                    ));
                }
            };
            if !valid_token(user) {
                return Err(FleetError::invalid(
                    origin,
                    &format!("{at}.user"),
                    format!("{user:?}"),
                    TOKEN,
                ));
            }
            Ok(Login::Password {
                user: user.clone(),
                hash: hash.clone(),
            })
        }
        _ => Err(FleetError::invalid(
            origin,
            at,
            "that combination",
            "nkey alone, or password_hash (with user, or a trailer's name)",
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dashboard_of_a_fleet_without_trailers_may_publish_nothing() {
        let key = nkeys::KeyPair::new_user().public_key();
        let r = Roster::parse(
            "r",
            &format!("fleet = \"f\"\n[[dashboard]]\nnkey = \"{key}\"\n"),
        )
        .expect("valid");
        let text = r.account_config();
        assert!(text.contains("publish: { deny: [\">\"] }"), "{text}");
        assert!(!text.contains("allow: []"), "{text}");
    }

    #[test]
    fn bcrypt_hashes_are_told_from_other_text() {
        // bcrypt of "secret" at cost 4 from the C library's crypt(3) (libxcrypt).
        let h = "$2b$04$PbH/VU1epAxotlR3poHb4umlDNrSfExDCp1Cy1hFIigUczs5U9H6a";
        assert!(is_bcrypt_hash(h));
        assert!(is_bcrypt_hash(&h.replacen("$2b$", "$2a$", 1)));
        assert!(!is_bcrypt_hash(&h.replacen("$2b$", "$2x$", 1)));
        assert!(!is_bcrypt_hash(&h.replacen("$04$", "$03$", 1)));
        assert!(!is_bcrypt_hash(&h.replacen("$04$", "$32$", 1)));
        assert!(!is_bcrypt_hash(&h[..59]));
        assert!(!is_bcrypt_hash(&h.replacen('/', "!", 1)));
        assert!(!is_bcrypt_hash("secret"));
    }
}
