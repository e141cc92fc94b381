//! The text form of a status snapshot: one short section per part of the trailer, the
//! problems an installer must fix first, then the warnings. Plain text, fits 100 columns.

use std::fmt::Write;

use super::check::Problem;
use super::snapshot::{DaemonReport, Snapshot};

const MIB: f64 = 1024.0 * 1024.0;

fn opt<T: std::fmt::Display>(v: Option<T>, unit: &str) -> String {
    v.map_or_else(|| "-".to_owned(), |v| format!("{v}{unit}"))
}

fn opt_f(v: Option<f64>, digits: usize, unit: &str) -> String {
    v.map_or_else(|| "-".to_owned(), |v| format!("{v:.digits$}{unit}"))
}

/// The snapshot as text, ending with the problems and warnings.
pub fn text(s: &Snapshot, problems: &[Problem], warnings: &[Problem]) -> String {
    let mut o = String::new();
    let verdict = if problems.is_empty() {
        "OK".to_owned()
    } else {
        format!("{} PROBLEM(S)", problems.len())
    };
    let _ = writeln!(o, "driveby status: {verdict}");
    let a = &s.acquire;
    let _ = writeln!(
        o,
        "\nacquire    {} (node {}, health on {})",
        if a.running { "running" } else { "NOT RUNNING" },
        a.node_name,
        a.health_service
    );
    match &a.report {
        Some(r) => daemon(&mut o, r),
        None => {
            let _ = writeln!(o, "           no health report received");
        }
    }
    let p = &s.processor;
    let _ = writeln!(
        o,
        "\nprocessor  {} (node {}), store {}",
        if p.running { "running" } else { "NOT RUNNING" },
        p.node_name,
        p.store
    );
    match (&p.last_crossing, p.crossings) {
        (Some(c), n) => {
            let _ = writeln!(
                o,
                "           {} crossings; last: bridge {}, {}{}, {:.1} m/s, left the deck {}",
                opt(n, ""),
                c.bridge_id,
                c.outcome,
                if c.complete { "" } else { " (incomplete)" },
                c.speed_mps,
                ago(s.t_ns, c.t_exit_ns)
            );
        }
        (None, _) => {
            let _ = writeln!(o, "           no crossing stored yet");
        }
    }
    let _ = match &s.uplink {
        Some(u) => match (u.backlog, &u.error) {
            (Some(b), _) => writeln!(
                o,
                "\nuplink     backlog {b} reports unsent, {} sent{}",
                u.sent.unwrap_or(0),
                if u.state_exists {
                    format!(" (state {})", u.state_file)
                } else {
                    " (the uplink has not run yet)".to_string()
                }
            ),
            (None, e) => writeln!(
                o,
                "\nuplink     backlog unknown: {}",
                e.as_deref().unwrap_or("unreadable")
            ),
        },
        None => writeln!(o, "\nuplink     no uplink configured (--uplink-config)"),
    };
    for (title, list) in [("problems", problems), ("warnings", warnings)] {
        if !list.is_empty() {
            let _ = writeln!(o, "\n{title}:");
            for p in list {
                let _ = writeln!(o, "  - {}", p.message);
            }
        }
    }
    o
}

/// How long before `now_ns` the time `t_ns` was, readably.
fn ago(now_ns: u64, t_ns: u64) -> String {
    let s = now_ns.saturating_sub(t_ns) as f64 / 1e9;
    match s {
        _ if t_ns > now_ns => format!("at {t_ns} ns (ahead of this clock)"),
        _ if s < 120.0 => format!("{s:.0} s ago"),
        _ if s < 7200.0 => format!("{:.0} min ago", s / 60.0),
        _ if s < 172_800.0 => format!("{:.1} h ago", s / 3600.0),
        _ => format!("{:.0} days ago", s / 86_400.0),
    }
}

fn daemon(o: &mut String, r: &DaemonReport) {
    let _ = writeln!(o, "           up {:.1} s", r.run_s);
    let _ = writeln!(
        o,
        "\nnode  axle   state   rate Hz (measured)  frames    gaps  lost  temp °C  errors  firmware"
    );
    for n in &r.nodes {
        let _ = writeln!(
            o,
            "{:<5} {:<6} {:<7} {:>7} ({:>8})  {:>8} {:>6} {:>5} {:>8}  {:<7} {}{}",
            n.node,
            n.axle.as_deref().unwrap_or("-"),
            if n.alive { "alive" } else { "SILENT" },
            opt_f(n.reported_rate_hz, 0, ""),
            opt_f(n.measured_rate_hz, 1, ""),
            n.frames,
            n.counter_gaps,
            n.missing_samples,
            opt_f(n.temperature_c, 1, ""),
            if n.errors.is_empty() {
                "none".to_owned()
            } else {
                n.errors.join(",")
            },
            n.firmware.as_deref().unwrap_or("-"),
            n.status_conflict
                .map_or_else(String::new, |c| format!("  conflict: {c}")),
        );
    }
    let g = &r.gnss;
    let _ = writeln!(
        o,
        "\ngnss       fix {}, {} satellites, {} ({} fixes, {}/s)",
        g.fix.unwrap_or("none"),
        opt(g.satellites, ""),
        opt_f(g.speed_mps, 1, " m/s"),
        g.fixes,
        opt_f(g.fixes_per_s, 1, "")
    );
    let sp = &r.speed;
    let _ = writeln!(
        o,
        "speed      {}, {} ({} samples, {}/s, {} switches, {} frames from other senders)",
        sp.source_address.map_or_else(
            || "NO SOURCE".to_owned(),
            |sa| format!("J1939 SA {sa:#04x}")
        ),
        opt_f(sp.speed_mps, 1, " m/s"),
        sp.samples,
        opt_f(sp.samples_per_s, 1, ""),
        sp.switches,
        sp.other_sender_frames
    );
    let b = &r.bus;
    let _ = writeln!(
        o,
        "can bus    {} frames, {} error frames, {} bus-off, {} malformed, {} unknown ids, \
         {} bad lengths, {} time jumps",
        b.frames,
        b.error_frames,
        b.bus_off,
        b.malformed,
        b.unknown_ids,
        b.bad_lengths,
        b.time_jumps
    );
    match &r.recording {
        Some(rec) => {
            let _ = writeln!(
                o,
                "recording  {}: {} frames received, {} durable\n\
                 disk       {} free (floor {}), recordings {:.0} MiB; retention deleted {} \
                 files, {:.1} MiB{}",
                rec.file.as_deref().unwrap_or("no file open"),
                rec.frames_received,
                rec.frames_durable,
                opt_f(rec.disk_free_bytes.map(|b| b as f64 / MIB), 0, " MiB"),
                opt_f(rec.disk_floor_bytes.map(|b| b as f64 / MIB), 0, " MiB"),
                rec.usage_bytes as f64 / MIB,
                rec.files_deleted,
                rec.bytes_deleted as f64 / MIB,
                if rec.retention_errors > 0 {
                    format!(", {} failed sweeps", rec.retention_errors)
                } else {
                    String::new()
                }
            );
        }
        None => {
            let _ = writeln!(o, "recording  off");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::ago;

    #[test]
    fn ages_read_in_the_unit_that_fits() {
        let s = 1_000_000_000;
        assert_eq!(ago(100 * s, 58 * s), "42 s ago");
        assert_eq!(ago(10_000 * s, 10_000 * s - 600 * s), "10 min ago");
        assert_eq!(ago(100_000 * s, 100_000 * s - 9_000 * s), "2.5 h ago");
        assert_eq!(ago(10 * 86_400 * s, 3 * 86_400 * s), "7 days ago");
        assert_eq!(ago(s, 2 * s), "at 2000000000 ns (ahead of this clock)");
    }
}
