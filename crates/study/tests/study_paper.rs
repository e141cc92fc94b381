//! Runs the paper study in `--quick` mode (what `driveby study paper --quick` runs) and checks
//! what it writes: the structure of summary.json, valid PNGs, the held / not held lines of REPORT.md, and two physical
//! results (the quarter pair's difference peak falls with damping at the bridge frequency's
//! bin; the truck-trailer's sits within one bin of 5.86 Hz at 20 m/s).

use std::path::PathBuf;

use driveby_study::paper::{PaperArgs, run};
use serde_json::Value;

fn out_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("driveby-study-paper-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn experiment<'a>(summary: &'a Value, id: &str) -> &'a Value {
    summary["experiments"]
        .as_array()
        .expect("experiments array")
        .iter()
        .find(|e| e["id"] == id)
        .unwrap_or_else(|| panic!("experiment {id} missing"))
}

fn peaks(e: &Value, key: &str) -> Vec<f64> {
    e["points"]
        .as_array()
        .expect("points")
        .iter()
        .map(|p| p[key].as_f64().expect("number"))
        .collect()
}

#[test]
fn quick_paper_study_writes_a_consistent_report() {
    let out = out_dir();
    run(&PaperArgs {
        out: out.clone(),
        seed: 1,
        quick: true,
        jobs: 2,
    })
    .expect("the quick paper study");

    let text = std::fs::read_to_string(out.join("summary.json")).expect("summary.json");
    let summary: Value = serde_json::from_str(&text).expect("valid JSON");
    let experiments = summary["experiments"].as_array().expect("experiments");
    assert!(
        experiments.len() > 20,
        "only {} experiments",
        experiments.len()
    );
    for e in experiments {
        for key in [
            "figure",
            "vehicle",
            "speed_mps",
            "road_class",
            "span_m",
            "noise_percent",
            "damping_model",
            "signal",
            "points",
        ] {
            assert!(e.get(key).is_some(), "{} lacks {key}", e["id"]);
        }
        for p in e["points"].as_array().expect("points") {
            assert!(p["damping_percent"].is_number());
            assert!(p.get("peak_psd").is_some() && p.get("peak_freq_hz").is_some());
        }
    }
    let figures: Vec<&str> = experiments
        .iter()
        .filter_map(|e| e["figure"].as_str())
        .collect();
    for fig in [
        "5", "6", "7", "8", "T2", "T3", "10", "11", "12", "14", "15", "16",
    ] {
        assert!(figures.contains(&fig), "no experiment for figure {fig}");
    }
    let crack = experiment(&summary, "table3");
    for p in crack["points"].as_array().expect("points") {
        assert!(p["crack_delta"].is_number() && p["expected_freq_hz"].is_number());
    }
    let fleet = experiment(&summary, "fig16-axle0.5pct");
    for p in fleet["points"].as_array().expect("points") {
        assert!(p["peak_psd_mean"].is_number() && p["peak_psd_std"].is_number());
    }

    // The paper's main claim on the quarter pair: the difference peak falls strictly with
    // damping 0..5 %, at a bin within one bin spacing of the bridge's first frequency.
    let q = experiment(&summary, "fig05-difference");
    let p = peaks(q, "peak_psd");
    assert_eq!(p.len(), 6);
    assert!(p.windows(2).all(|w| w[1] < w[0]), "not falling: {p:?}");
    let f1 = q["points"][0]["bridge_f1_hz"].as_f64().expect("f1");
    let df = q["points"][0]["df_hz"].as_f64().expect("df");
    assert!((df - 1000.0 / 1024.0).abs() < 1e-9, "bin spacing {df}");
    for f in peaks(q, "peak_freq_hz") {
        assert!((f - f1).abs() <= df, "peak {f} Hz vs f1 {f1} Hz");
    }
    // The truck-trailer at 20 m/s: every peak within one bin of f1, the undamped one on the
    // paper's 5.86 Hz bin (6 x 1000/1024).
    let tt = peaks(experiment(&summary, "fig10-difference"), "peak_freq_hz");
    for f in &tt {
        assert!((f - f1).abs() <= df, "truck-trailer peak at {f} Hz");
    }
    assert!(
        (tt[0] - 6.0 * df).abs() < 1e-9,
        "undamped peak at {} Hz",
        tt[0]
    );

    let pngs: Vec<PathBuf> = std::fs::read_dir(&out)
        .expect("out dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    assert!(pngs.len() >= 12, "only {} PNGs", pngs.len());
    for png in &pngs {
        let bytes = std::fs::read(png).expect("png");
        assert!(bytes.len() > 1000, "{} is tiny", png.display());
        assert_eq!(
            &bytes[..8],
            b"\x89PNG\r\n\x1a\n",
            "{} is not a PNG",
            png.display()
        );
    }

    let report = std::fs::read_to_string(out.join("REPORT.md")).expect("REPORT.md");
    assert!(report.contains("| **held** |"), "no held claim");
    assert!(report.contains("| **not held** |") || report.contains("| **not run** |"));
    let c03 = report
        .lines()
        .find(|l| l.starts_with("| C03 |"))
        .expect("claim C03 line");
    assert!(c03.ends_with("| **held** |"), "{c03}");
    for png in &pngs {
        let name = png.file_name().and_then(|n| n.to_str()).expect("name");
        assert!(report.contains(name), "REPORT.md does not show {name}");
    }
    // The prose's verdicts are the claims table's: the noise note names each noise claim
    // with the verdict its row gives, so the text cannot contradict the table.
    assert!(!report.contains("{{"), "a placeholder was left unfilled");
    let noise_note = report
        .lines()
        .find(|l| l.starts_with("- **Noise.**"))
        .expect("the noise note");
    for id in ["C26", "C27", "C28", "C29"] {
        let row = report
            .lines()
            .find(|l| l.starts_with(&format!("| {id} |")))
            .expect("claim row");
        let verdict = row
            .rsplit("| **")
            .next()
            .and_then(|v| v.strip_suffix("** |"))
            .expect("verdict cell");
        assert!(
            noise_note.contains(&format!("{id} {verdict}")),
            "the noise note says otherwise than row {id} ({verdict}): {noise_note}"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
