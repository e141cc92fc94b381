//! The detection study end to end in `--quick` mode (seconds): every output is written, the
//! JSON carries the headline in the agreed shape, and the same seed gives the same numbers.
//! The full study is `driveby study detection --out DIR` (minutes).

use driveby_study::detection;

use std::path::PathBuf;

fn out_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("driveby-detection-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn headline(dir: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("detection.json")).expect("detection.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    v["headline"].clone()
}

#[test]
fn quick_study_writes_report_json_and_figures_reproducibly() {
    let a = out_dir("a");
    let args = detection::DetectionArgs {
        out: a.clone(),
        seed: 3,
        quick: true,
    };
    detection::run(&args).expect("quick study");
    for f in [
        "detection.json",
        "REPORT.md",
        "roc_headline.png",
        "detection_vs_crossings.png",
        "crossings_needed.png",
    ] {
        let meta = std::fs::metadata(a.join(f)).unwrap_or_else(|_| panic!("{f} missing"));
        assert!(meta.len() > 100, "{f} is empty");
    }
    let h = headline(&a);
    assert!(h.get("paper_peak_psd").is_some(), "{h}");
    let best = &h["best"];
    assert!(best["indicator"].is_string(), "{h}");
    assert!(
        best["crossings_needed"].is_null() || best["crossings_needed"].is_u64(),
        "{h}"
    );
    // The processor's own alarm ran on the study's crossings: a rate for the unchanged bridge
    // and for the headline change, with the design the quick plan ships.
    let alarm = &h["processor_alarm"];
    assert_eq!(
        alarm["indicator"], "excitation_norm_sensitivity_weighted",
        "{h}"
    );
    assert_eq!(
        (
            alarm["baseline_crossings"].as_u64(),
            alarm["sliding"].as_u64()
        ),
        (Some(5), Some(2))
    );
    let report = std::fs::read_to_string(a.join("REPORT.md")).expect("report");
    // A rate where the processor made enough indicators to run its alarm; where it refused too
    // many crossings, no rate, and the report says how many it read.
    for key in ["false_alarm_rate", "detection_rate"] {
        match alarm[key].as_f64() {
            Some(r) => assert!((0.0..=1.0).contains(&r), "{key}: {h}"),
            None => assert!(
                report.contains("not run: indicators for"),
                "{key} missing and the report does not say why: {h}"
            ),
        }
    }
    assert!(report.contains("## Headline") && report.contains("paper_peak_psd"));
    assert!(report.contains("## The processor's alarm, as shipped"));
    assert!(report.contains("## Where the scatter comes from"));

    let b = out_dir("b");
    detection::run(&detection::DetectionArgs {
        out: b.clone(),
        ..args
    })
    .expect("again");
    let strip = |d: &std::path::Path| {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("detection.json")).expect("json"))
                .expect("json");
        v["timing"] = serde_json::Value::Null;
        v
    };
    assert_eq!(strip(&a), strip(&b), "same seed, same study");
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

/// The error budget's runs are controlled comparisons: with the study's own nuisances, its
/// baseline-only pool is crossing for crossing the full pool's baseline state (same road,
/// trailer, speeds and draws); and more damping lowers the predicted peak on average.
#[test]
fn budget_runs_repeat_the_study_crossings_and_damping_lowers_the_prediction() {
    use detection::cases::{Plan, STATES};
    let plan = Plan::quick();
    let case = detection::cases::Case {
        pool_per_state: 3,
        ..plan.cases[0].clone()
    };
    let full = detection::pool::simulate_case(&case, 0, &plan.variation, 5).expect("full pool");
    let base = detection::pool::simulate_states(&case, 0, &plan.variation, 5, 1).expect("one");
    assert_eq!(full.states.len(), STATES.len());
    assert_eq!(base.states.len(), 1);
    let key = |p: &detection::pool::Pool| -> Vec<(f64, f64)> {
        p.states[0]
            .iter()
            .map(|x| (x.speed_mps, x.peak_psd))
            .collect()
    };
    assert_eq!(key(&full), key(&base));

    let budget = detection::budget::run(&case, 0, &plan.variation, 5, 4).expect("budget");
    assert_eq!(budget.rows.len(), 6);
    for r in &budget.rows {
        assert!(r.residual_rms.is_finite() && r.residual_rms > 0.0, "{r:?}");
    }
    let s = &budget.sensitivity;
    let mean = s.ln_change.iter().sum::<f64>() / s.ln_change.len() as f64;
    assert!(mean < 0.0, "damping up, predicted peak down: {s:?}");
    // 1 + CV^2 is at least 1 by construction; what can go wrong is a mean of zero.
    assert!(s.weighting_gain_bound.is_finite(), "{s:?}");
    assert_eq!(s.ln_change.len(), s.speeds_mps.len());
}
