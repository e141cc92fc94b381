//! The crossing report's shipped JSON Schema (driveby_wire::report::SCHEMA) against what the
//! programs really write: every line of `driveby analyze --json` on a recording and every
//! `report_json` row the same run stores, validated by python `jsonschema` (an independent
//! validator), beside a report written before `schema_version` existed. Broken reports must be
//! refused by the same schema, so the check can fail.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde_json::Value;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Validates `valid` (each must pass) and `invalid` (each must fail) with python jsonschema.
fn python_jsonschema(valid: &[Value], invalid: &[Value]) {
    let request = serde_json::json!({"topics": [{
        "name": "crossing report",
        "schema": driveby_wire::report::SCHEMA,
        "valid": valid,
        "invalid": invalid,
    }]});
    let python = std::env::var("DRIVEBY_PYTHON").unwrap_or_else(|_| "python3".to_owned());
    let script = root().join("crates/wire/tests/jsonschema_check.py");
    let mut child = Command::new(&python)
        .arg(&script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| {
            panic!("cannot run `{python}` ({e}): needs python 3 with jsonschema (tests/setup.sh)")
        });
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(request.to_string().as_bytes())
        .expect("request written");
    let out = child.wait_with_output().expect("python ran");
    assert!(
        out.status.success(),
        "jsonschema check failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn analyze_json_and_stored_reports_validate_against_the_shipped_schema() {
    let dir = std::env::temp_dir().join(format!("driveby-report-schema-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let db = dir.join("results.sqlite");
    let out = Command::new(env!("CARGO_BIN_EXE_driveby"))
        .arg("analyze")
        .arg(root().join("replay/d2-v20-A.mcap"))
        .arg(root().join("replay/d0-v20-A.mcap"))
        .arg("--json")
        .arg("--db")
        .arg(&db)
        .output()
        .expect("driveby analyze runs");
    assert!(
        out.status.success(),
        "analyze failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("each line is JSON"))
        .collect();
    assert_eq!(lines.len(), 2, "one crossing per recording");
    for l in &lines {
        assert_eq!(l["schema_version"], driveby_wire::report::SCHEMA_VERSION);
    }
    let conn = rusqlite::Connection::open(&db).expect("store opens");
    let stored: Vec<Value> = conn
        .prepare("SELECT report_json FROM crossings ORDER BY id")
        .expect("query")
        .query_map([], |r| r.get::<_, String>(0))
        .expect("rows")
        .map(|j| serde_json::from_str(&j.expect("row")).expect("stored JSON"))
        .collect();
    assert_eq!(stored.len(), 2, "both crossings stored");
    let old: Value = serde_json::from_str(include_str!(
        "../../wire/tests/data/crossing-report-unversioned.json"
    ))
    .expect("old report");

    let mut valid = lines.clone();
    valid.extend(stored.iter().cloned());
    valid.push(old.clone());
    let broken = |f: &dyn Fn(&mut Value)| {
        let mut v = stored[0].clone();
        f(&mut v);
        v
    };
    let invalid = vec![
        broken(&|v| {
            v.as_object_mut().expect("object").remove("bridge_id");
        }),
        broken(&|v| v["outcome"] = "teleported".into()),
        broken(&|v| v["quality"]["flags"] = serde_json::json!(["sunspots"])),
        broken(&|v| v["schema_version"] = (-1).into()),
        broken(&|v| v["t_enter_ns"] = "yesterday".into()),
    ];
    python_jsonschema(&valid, &invalid);
    let _ = std::fs::remove_dir_all(&dir);
}
