//! The `driveby modal` and `driveby simulate` commands as a user runs them: outputs, CSV layout
//! and the errors for bad input.

use std::process::Command;

fn driveby(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_driveby"))
        .args(args)
        .output()
        .expect("the driveby binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn modal_json_gives_the_papers_frequencies_and_a_crack_lowers_them() {
    let (ok, out, err) = driveby(&["modal", "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    let f: Vec<f64> = v["frequencies_hz"]
        .as_array()
        .expect("array")
        .iter()
        .filter_map(|x| x.as_f64())
        .collect();
    assert!(
        (f[0] - 5.6553).abs() < 1e-3 && (f[1] - 22.621).abs() < 1e-2,
        "{f:?}"
    );
    let (ok, out, _) = driveby(&["modal", "--json", "--crack-delta", "0.5"]);
    assert!(ok);
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    let f1 = v["frequencies_hz"][0].as_f64().expect("f1");
    assert!(
        (f1 - 4.97).abs() / 4.97 < 0.02,
        "Table 3 gives 4.97 Hz, got {f1}"
    );
}

#[test]
fn simulate_writes_the_documented_csv() {
    let dir = std::env::temp_dir().join(format!("driveby-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let csv = dir.join("crossing.csv");
    let csv_arg = csv.to_str().expect("utf-8 path");
    let (ok, out, err) = driveby(&[
        "simulate",
        "--vehicle",
        "quarter-pair",
        "--road",
        "smooth",
        "--approach-m",
        "10",
        "--out",
        csv_arg,
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("quarter-pair"), "{out}");
    let text = std::fs::read_to_string(&csv).expect("csv written");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let expected = [
        "t_s",
        "x_front_m",
        "axle1_accel_mps2",
        "axle1_contact_force_n",
        "axle1_road_m",
        "axle1_bridge_defl_m",
        "axle2_accel_mps2",
        "axle2_contact_force_n",
        "axle2_road_m",
        "axle2_bridge_defl_m",
        "bridge_midspan_disp_m",
        "bridge_midspan_accel_mps2",
    ];
    assert_eq!(&header[..expected.len()], &expected);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().expect("number")).collect())
        .collect();
    let first = &rows[0];
    let last = &rows[rows.len() - 1];
    assert_eq!(first[0], 0.0);
    assert_eq!(
        first[1], -10.0,
        "front axle starts at the start of the approach"
    );
    // Ends when the rear car (2 m behind) has left the 15 m bridge.
    assert!(
        (last[1] - 17.0).abs() < 0.021,
        "ends at x_front = {}",
        last[1]
    );
    // Static contact force of each quarter car: 10 t x 9.81.
    assert!((first[3] - 98_100.0).abs() < 1.0, "{}", first[3]);
    // Vertical is positive upward: the bridge sags under the cars.
    let min_mid = rows.iter().map(|r| r[10]).fold(f64::INFINITY, f64::min);
    assert!(
        min_mid < -5e-4 && min_mid > -5e-3,
        "mid-span minimum {min_mid}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_names_the_key_and_the_allowed_values() {
    let (ok, _, err) = driveby(&["simulate", "--vehicle", "bus"]);
    assert!(!ok);
    assert!(
        err.contains("vehicle") && err.contains("truck-trailer"),
        "{err}"
    );
    let (ok, _, err) = driveby(&["simulate", "--road", "Z"]);
    assert!(!ok);
    assert!(
        err.contains("road.class") && err.contains("smooth"),
        "{err}"
    );
    let (ok, _, err) = driveby(&["simulate", "--damping-percent", "40"]);
    assert!(!ok);
    assert!(err.contains("damping.ratio_percent"), "{err}");
    let (ok, _, err) = driveby(&["simulate", "--scenario", "/nonexistent/scenario.toml"]);
    assert!(!ok);
    assert!(err.contains("/nonexistent/scenario.toml"), "{err}");
    let (ok, _, err) = driveby(&["modal", "--span-m", "40"]);
    assert!(!ok);
    assert!(
        err.contains("bridge.span_m") && err.contains("9..21"),
        "{err}"
    );
}
