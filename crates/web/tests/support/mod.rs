//! What the dashboard's tests share: a throwaway PostgreSQL (the fleet tests' harness, from
//! `driveby_testkit::fleet`), the server started for real on a free loopback port, a small
//! HTTP/1.1 client over a socket, logins, and a seeded database: two fleets whose crossings are real processor reports,
//! with evaluations and alarms in the shape of the fleet's 0002 contract tables ([`seed`]), or
//! a fleet fed through the real uplink, NATS and ingest ([`fleet`]).
#![allow(dead_code)]

pub mod fleet;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::mpsc;

use driveby_web::auth::Role;
use driveby_web::server::{WebConfig, serve_blocking};
use driveby_web::watch;

pub use common::{Postgres, real_report, with_pg};
/// The real servers and reports of the fleet's tests, shared through the test-support crate.
pub use driveby_testkit::fleet as common;

/// The server on its own thread; stopped when dropped.
pub struct Server {
    pub addr: SocketAddr,
    stop: watch::Sender<bool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Server {
    pub fn start(pg: &Postgres, bridges: Option<std::path::PathBuf>) -> Self {
        Self::start_with(pg, |cfg| cfg.bridges = bridges)
    }

    /// The server with settings `adjust` changes.
    pub fn start_with(pg: &Postgres, adjust: impl FnOnce(&mut WebConfig)) -> Self {
        let mut cfg = WebConfig::new(&pg.conn_str(), "127.0.0.1:0".parse().expect("addr"));
        adjust(&mut cfg);
        let (stop, rx) = watch::channel(false);
        let (tx, bound) = mpsc::channel();
        let thread = std::thread::spawn(move || {
            let r = serve_blocking(&cfg, rx, |a| {
                let _ = tx.send(a);
            });
            if let Err(e) = r {
                panic!("the dashboard failed: {e}");
            }
        });
        let addr = bound.recv().expect("the server binds its port");
        Self {
            addr,
            stop,
            thread: Some(thread),
        }
    }

    pub fn url(&self, path: &str) -> String {
        format!("http://{}{path}", self.addr)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.stop.send(true);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// One answer.
#[derive(Debug)]
pub struct Resp {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: String,
}

impl Resp {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }
    pub fn set_cookies(&self) -> Vec<&str> {
        self.headers
            .iter()
            .filter(|(k, _)| k.eq_ignore_ascii_case("set-cookie"))
            .map(|(_, v)| v.as_str())
            .collect()
    }
    /// The value a Set-Cookie gives `name`.
    pub fn cookie(&self, name: &str) -> Option<String> {
        self.set_cookies().iter().find_map(|c| {
            let first = c.split(';').next()?;
            let (k, v) = first.split_once('=')?;
            (k == name).then(|| v.to_owned())
        })
    }
}

/// Percent-encodes a form value.
pub fn enc(s: &str) -> String {
    s.bytes()
        .map(|b| {
            if b.is_ascii_alphanumeric() || b"-_.~".contains(&b) {
                (b as char).to_string()
            } else {
                format!("%{b:02X}")
            }
        })
        .collect()
}

/// One request on its own connection (`Connection: close`), the answer read to its end.
pub fn request(
    addr: SocketAddr,
    method: &str,
    path: &str,
    cookie: Option<&str>,
    form: Option<&str>,
) -> Resp {
    let mut s = TcpStream::connect(addr).expect("connect to the dashboard");
    let mut req = format!("{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n");
    if let Some(c) = cookie {
        req.push_str(&format!("Cookie: {c}\r\n"));
    }
    if let Some(f) = form {
        req.push_str(&format!(
            "Content-Type: application/x-www-form-urlencoded\r\nContent-Length: {}\r\n\r\n{f}",
            f.len()
        ));
    } else {
        req.push_str("\r\n");
    }
    s.write_all(req.as_bytes()).expect("send");
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).expect("read the answer");
    let text = String::from_utf8_lossy(&raw).into_owned();
    let (head, body) = text.split_once("\r\n\r\n").expect("an HTTP answer");
    let mut lines = head.lines();
    let status = lines
        .next()
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|c| c.parse().ok())
        .expect("a status line");
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_owned(), v.trim().to_owned()))
        .collect();
    let chunked = headers
        .iter()
        .any(|(k, v)| k.eq_ignore_ascii_case("transfer-encoding") && v.contains("chunked"));
    let body = if chunked {
        dechunk(body)
    } else {
        body.to_owned()
    };
    Resp {
        status,
        headers,
        body,
    }
}

fn dechunk(mut s: &str) -> String {
    let mut out = String::new();
    while let Some((size, rest)) = s.split_once("\r\n") {
        let n = usize::from_str_radix(size.trim(), 16).unwrap_or(0);
        if n == 0 || rest.len() < n {
            break;
        }
        out.push_str(&rest[..n]);
        s = rest[n..].trim_start_matches("\r\n");
    }
    out
}

pub fn get(addr: SocketAddr, path: &str, cookie: Option<&str>) -> Resp {
    request(addr, "GET", path, cookie, None)
}

pub fn post(addr: SocketAddr, path: &str, cookie: Option<&str>, form: &str) -> Resp {
    request(addr, "POST", path, cookie, Some(form))
}

/// The value of the first hidden `csrf` field of a page.
pub fn csrf_of(html: &str) -> String {
    let at = html
        .find(r#"name="csrf" value=""#)
        .expect("a page with a CSRF field");
    let rest = &html[at + r#"name="csrf" value=""#.len()..];
    rest[..rest.find('"').expect("end of the value")].to_owned()
}

/// A signed-in browser: its session cookie and its CSRF token.
pub struct Login {
    pub cookie: String,
    pub csrf: String,
}

/// Logs in through the login form; panics when refused.
pub fn login(addr: SocketAddr, user: &str, password: &str) -> Login {
    let form = get(addr, "/login", None);
    assert_eq!(form.status, 200);
    let lc = form
        .cookie("driveby_login_csrf")
        .expect("the login CSRF cookie");
    let token = csrf_of(&form.body);
    let r = post(
        addr,
        "/login",
        Some(&format!("driveby_login_csrf={lc}")),
        &format!(
            "csrf={token}&username={}&password={}",
            enc(user),
            enc(password)
        ),
    );
    assert_eq!(r.status, 303, "login of {user}: {}", r.body);
    let token = r.cookie("driveby_session").expect("a session cookie");
    let cookie = format!("driveby_session={token}");
    let page = get(addr, "/bridges", Some(&cookie));
    assert_eq!(page.status, 200);
    Login {
        csrf: csrf_of(&page.body),
        cookie,
    }
}

/// The password every test account gets.
pub const PASSWORD: &str = "correct horse battery";

/// Creates accounts through the accounts module.
pub fn add_users(pg: &Postgres, users: &[(&str, &str, Role)]) {
    with_pg(pg, async |c| {
        for (fleet, name, role) in users {
            driveby_web::accounts::add_user(c, "test", fleet, name, *role, PASSWORD, false)
                .await
                .expect("add user");
        }
    })
}

/// Now on the trailer clock, ns.
pub fn now_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .expect("clock after 1970")
        .as_nanos() as i64
}

/// One seeded bridge: `n` daily crossings by each of `trailers`, the damping indicator
/// stepping down by `step` after half of them (a damaged bridge) or not; one evaluation per
/// day whose statistic crosses `threshold` after the step; and, if it does, an open alarm.
pub struct SeedBridge<'a> {
    pub fleet: &'a str,
    pub bridge: &'a str,
    pub trailers: &'a [&'a str],
    pub days: i64,
    pub step: f64,
}

/// What [`seed`] stored.
#[derive(Debug, Default)]
pub struct Seeded {
    pub crossing_ids: Vec<i64>,
    pub evaluations: usize,
    pub alarm_id: Option<i64>,
}

pub const THRESHOLD: f64 = 3.0;

pub fn seed(pg: &Postgres, b: &SeedBridge) -> Seeded {
    let base = real_report().clone();
    with_pg(pg, async |c| {
        let mut out = Seeded::default();
        let t0 = now_ns() - b.days * 86_400_000_000_000;
        for day in 0..b.days {
            for (k, trailer) in b.trailers.iter().enumerate() {
                let mut r = base.clone();
                r.bridge_id = b.bridge.to_owned();
                r.t_enter_ns = (t0 + day * 86_400_000_000_000 + k as i64 * 600_000_000_000) as u64;
                r.t_exit_ns = r.t_enter_ns + 2_000_000_000;
                r.speed_mps = 18.0 + ((day + k as i64) % 5) as f64;
                if let Some(d) = r.damping.as_mut() {
                    d.value += 0.05 * k as f64 - if day >= b.days / 2 { b.step } else { 0.0 };
                }
                let json = serde_json::to_value(&r).expect("report json");
                let row = c
                    .query_one(
                        "INSERT INTO crossings (fleet, trailer, bridge_id, t_enter_ns, t_exit_ns,
                            outcome, complete, speed_mps, report, source_row, stream_seq)
                         VALUES ($1, $2, $3, $4, $5, 'complete', $6, $7, ($8::text)::jsonb, $9, $9)
                         RETURNING id",
                        &[
                            &b.fleet,
                            trailer,
                            &b.bridge,
                            &(r.t_enter_ns as i64),
                            &(r.t_exit_ns as i64),
                            &r.complete,
                            &r.speed_mps,
                            &json.to_string(),
                            &(day * 10 + k as i64),
                        ],
                    )
                    .await
                    .expect("insert crossing");
                out.crossing_ids.push(row.get(0));
            }
            let learning = day < 3;
            let stat = if learning {
                None
            } else if day >= b.days / 2 && b.step > 0.0 {
                Some(THRESHOLD + 1.0 + 0.1 * day as f64)
            } else {
                Some(0.2 * ((day % 3) as f64 - 1.0))
            };
            let state = match stat {
                None => "learning",
                Some(s) if s > THRESHOLD => "alarm",
                Some(s) if s > 1.64 => "warning",
                Some(_) => "normal",
            };
            let t_ns = t0 + day * 86_400_000_000_000;
            let e: i64 = c
                .query_one(
                    "INSERT INTO bridge_evaluations (fleet, bridge_id, t_ns, statistic, p_value,
                        threshold, warning_threshold, state, n_trailers, n_trailers_seen,
                        n_trailers_flagged, n_crossings)
                     VALUES ($1, $2, $3, $4, NULL, $5, 1.64, $6, $7, $7, 0, $8) RETURNING id",
                    &[
                        &b.fleet,
                        &b.bridge,
                        &t_ns,
                        &stat,
                        &THRESHOLD,
                        &state,
                        &(b.trailers.len() as i32),
                        &((day + 1) * b.trailers.len() as i64),
                    ],
                )
                .await
                .expect("insert evaluation")
                .get(0);
            out.evaluations += 1;
            if state == "alarm" && out.alarm_id.is_none() {
                let a: i64 = c
                    .query_one(
                        "INSERT INTO alarms (fleet, bridge_id, evaluation_id, statistic, threshold, t_ns)
                         VALUES ($1, $2, $3, $4, $5, $6) RETURNING id",
                        &[&b.fleet, &b.bridge, &e, &stat.unwrap_or(0.0), &THRESHOLD, &t_ns],
                    )
                    .await
                    .expect("insert alarm")
                    .get(0);
                out.alarm_id = Some(a);
            }
        }
        out
    })
}
