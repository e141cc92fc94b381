//! `driveby fleet simulate` as a user runs it: one results store per trailer with every
//! simulated crossing in it (read back with the processor's store code), the same stores again
//! for the same seed on another number of threads and without the recordings (one a crossing),
//! the damaged bridge's truth from its day on, and usage errors for a fleet that cannot be made.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use driveby_process::store::Store;

fn driveby(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_driveby"))
        .args(args)
        .output()
        .expect("the driveby binary runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn temp(tag: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!("driveby-fleet-sim-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    p
}

/// Each trailer's stored reports, JSON by (bridge, entry time).
fn stores(out: &Path, trailers: &[&str]) -> BTreeMap<(String, String, u64), String> {
    let mut all = BTreeMap::new();
    for t in trailers {
        let store = Store::open(out.join(t).join("results.sqlite")).expect("a results store");
        for id in 1..=store.count().expect("count") {
            let r = store.report(id).expect("read").expect("a row");
            let json = r.to_json().expect("json");
            all.insert((t.to_string(), r.bridge_id.clone(), r.t_enter_ns), json);
        }
    }
    all
}

#[test]
fn a_small_fleet_is_stored_per_trailer_and_again_the_same() {
    let trailers = ["sim-trailer-0000", "sim-trailer-0001", "sim-trailer-0002"];
    let mut runs = Vec::new();
    // On two threads with recordings and on one without: each trailer's draws are its own,
    // whatever runs beside it, and writing recordings draws nothing.
    for (k, jobs) in ["2", "1"].into_iter().enumerate() {
        let out = temp(&format!("same{k}"));
        let o = out.to_str().expect("utf-8 path");
        let mut args = vec![
            "fleet",
            "simulate",
            "--trailers",
            "3",
            "--bridges",
            "2",
            "--route",
            "2",
            "--days",
            "3",
            "--damaged",
            "1",
            "--from-day",
            "1",
            "--damaged-damping",
            "4",
            "--jobs",
            jobs,
            "--out",
            o,
        ];
        if k == 0 {
            args.push("--recordings");
        }
        let (code, stdout, err) = driveby(&args);
        assert_eq!(code, Some(0), "{err}");
        assert!(
            stdout.starts_with("3 trailers, 2 bridges, 3 days: 18 crossings stored"),
            "{stdout}"
        );
        assert!(stdout.contains("sim-bridge-000  span 15 m"), "{stdout}");
        assert!(stdout.contains("damping 2 % -> 4 % from day 1"), "{stdout}");
        assert!(stdout.contains("truck-trailer") && stdout.contains("quarter-pair"));
        assert!(
            err.contains("18 crossings"),
            "progress and timing on stderr: {err}"
        );
        let got = stores(&out, &trailers);
        assert_eq!(got.len(), 18, "3 trailers x 2 bridges x 3 days");
        let fleet: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("fleet.json")).expect("fleet.json"),
        )
        .expect("json");
        assert_eq!(fleet["stored"], 18);
        for t in &trailers {
            let dir = out.join(t).join("recordings");
            let n = std::fs::read_dir(&dir).map_or(0, |d| d.count());
            assert_eq!(n, if k == 0 { 6 } else { 0 }, "{}", dir.display());
        }
        assert_eq!(stdout.contains("recordings "), k == 0, "{stdout}");
        runs.push(got);
        let _ = std::fs::remove_dir_all(&out);
    }
    assert_eq!(
        runs[0], runs[1],
        "the same seed stores the same reports, on any number of threads"
    );

    // The truth each report carries: the damaged bridge at 4 % from day 1, the other at 2 %.
    let start_ns = 1_767_225_600_000_000_000_u64;
    for ((_, bridge, t), json) in &runs[0] {
        let r: serde_json::Value = serde_json::from_str(json).expect("report");
        let day = (t - start_ns) / 86_400_000_000_000;
        assert!(day < 3, "{bridge} at {t}: day {day}");
        let want = if bridge == "sim-bridge-000" && day >= 1 {
            0.04
        } else {
            0.02
        };
        assert_eq!(
            r["truth"]["damping"].as_f64(),
            Some(want),
            "{bridge} day {day}"
        );
    }
}

#[test]
fn a_fleet_that_cannot_be_made_is_a_usage_error() {
    let out = temp("bad");
    let o = out.to_str().expect("utf-8 path");
    for (args, says) in [
        (
            vec!["--trailers", "2", "--bridges", "2", "--route", "3"],
            "route of 3",
        ),
        (vec!["--trailers", "0"], "at least one trailer"),
        (
            vec!["--bridges", "2", "--damaged", "3"],
            "3 damaged bridges of 2",
        ),
        (vec!["--spans", "100"], "spans"),
    ] {
        let mut all = vec!["fleet", "simulate", "--out", o];
        all.extend(args);
        let (code, _, err) = driveby(&all);
        assert_eq!(code, Some(64), "{all:?}: {err}");
        assert!(err.contains(says), "{all:?}: {err}");
    }
    assert!(!out.exists(), "nothing written for a refused fleet");
}

/// `a` and `b` agree: the same keys, strings and flags, and numbers to 1e-9 relative (the
/// recording's own float rounding), except the keys whose paths (`.quality.gnss`) are in
/// `skip`. Returns the first difference, by its path.
fn agree(
    a: &serde_json::Value,
    b: &serde_json::Value,
    path: &str,
    skip: &[&str],
) -> Result<(), String> {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            for k in keys {
                let p = format!("{path}.{k}");
                if skip.contains(&p.as_str()) {
                    continue;
                }
                match (x.get(k), y.get(k)) {
                    (Some(u), Some(v)) => agree(u, v, &p, skip)?,
                    _ => return Err(format!("{p}: in one report only")),
                }
            }
            Ok(())
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .try_for_each(|(i, (u, v))| agree(u, v, &format!("{path}[{i}]"), skip)),
        (Value::Number(x), Value::Number(y)) => {
            let (u, v) = (
                x.as_f64().unwrap_or(f64::NAN),
                y.as_f64().unwrap_or(f64::NAN),
            );
            if (u - v).abs() <= 1e-9 * u.abs().max(v.abs()) + 1e-12 {
                Ok(())
            } else {
                Err(format!("{path}: {u} against {v}"))
            }
        }
        _ if a == b => Ok(()),
        _ => Err(format!("{path}: {a} against {b}")),
    }
}

#[test]
fn each_trailers_recordings_analyse_to_the_reports_it_stored() {
    let out = temp("analyze");
    let o = out.to_str().expect("utf-8 path");
    let (code, _, err) = driveby(&[
        "fleet",
        "simulate",
        "--trailers",
        "2",
        "--bridges",
        "3",
        "--route",
        "2",
        "--days",
        "3",
        "--recordings",
        "--out",
        o,
    ]);
    assert_eq!(code, Some(0), "{err}");
    for t in ["sim-trailer-0000", "sim-trailer-0001"] {
        let dir = out.join(t);
        let mut files: Vec<String> = std::fs::read_dir(dir.join("recordings"))
            .expect("recordings")
            .map(|e| e.expect("entry").path().to_string_lossy().into_owned())
            .collect();
        files.sort();
        let (bridges, trailer) = (dir.join("bridges.toml"), dir.join("trailer.toml"));
        let mut args = vec!["analyze", "--json", "--psd"];
        args.extend(["--bridges", bridges.to_str().expect("utf-8")]);
        args.extend(["--trailer", trailer.to_str().expect("utf-8")]);
        args.extend(files.iter().map(String::as_str));
        let (code, stdout, err) = driveby(&args);
        assert_eq!(code, Some(0), "{err}");
        let analysed: Vec<serde_json::Value> = stdout
            .lines()
            .map(|l| serde_json::from_str(l).expect("a report"))
            .collect();
        let store = Store::open(dir.join("results.sqlite")).expect("store");
        assert_eq!(analysed.len() as i64, store.count().expect("count"), "{t}");
        assert_eq!(analysed.len(), 6, "{t}: 2 bridges x 3 days");
        for (id, a) in (1..).zip(&analysed) {
            let stored = store.report(id).expect("read").expect("row");
            let b: serde_json::Value =
                serde_json::from_str(&stored.to_json().expect("json")).expect("json");
            // Analysed from the recording, a report names its file (and the truth it would
            // have read from /sim/truth) and counts the GNSS fixes it read; the simulation's
            // carries its truth and placed the window without fixes.
            let skip = [".file", ".truth_damping", ".truth", ".quality.gnss"];
            if let Err(d) = agree(a, &b, "", &skip) {
                panic!("{t} crossing {id}: {d}");
            }
            assert!(
                a["quality"]["gnss"]["fixes"].as_u64() > Some(5),
                "{t} crossing {id}: the window was found from the recorded fixes: {}",
                a["quality"]
            );
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}
