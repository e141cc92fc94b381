//! Statistics checked against scipy.stats / scipy.special values committed in
//! `tests/reference/stats_reference.json` (made by `make_psd_reference.py`).

#![allow(clippy::unwrap_used)]

use driveby_dsp::stats::special::{betainc_regularized, erfc, ln_gamma, normal_sf, student_t_sf};
use driveby_dsp::stats::{mann_whitney_u, summarize, welch_t_test};
use serde::Deserialize;

#[derive(Deserialize)]
struct Reference {
    tests: Vec<TwoSample>,
    erfc: Vec<Xv>,
    gammaln: Vec<Xv>,
    betainc: Vec<Beta>,
    t_sf: Vec<TSf>,
    norm_sf: Vec<NormSf>,
}

#[derive(Deserialize)]
struct TwoSample {
    name: String,
    a: Vec<f64>,
    b: Vec<f64>,
    welch_t: f64,
    welch_df: f64,
    welch_p: f64,
    mwu_u: f64,
    mwu_p: f64,
    mean_a: f64,
    std_a: f64,
    sem_a: f64,
    median_a: f64,
}

#[derive(Deserialize)]
struct Xv {
    x: f64,
    value: f64,
}

#[derive(Deserialize)]
struct Beta {
    a: f64,
    b: f64,
    x: f64,
    value: f64,
}

#[derive(Deserialize)]
struct TSf {
    t: f64,
    df: f64,
    value: f64,
}

#[derive(Deserialize)]
struct NormSf {
    z: f64,
    value: f64,
}

fn load() -> Reference {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/reference/stats_reference.json"
    );
    let text = std::fs::read_to_string(path).expect("reference JSON is committed");
    serde_json::from_str(&text).expect("reference JSON parses")
}

/// Relative error, with an absolute floor for values that are exactly zero.
fn rel(got: f64, want: f64) -> f64 {
    if want == 0.0 {
        got.abs()
    } else {
        (got - want).abs() / want.abs()
    }
}

#[test]
fn special_functions_match_scipy() {
    let r = load();
    let mut worst: f64 = 0.0;
    for c in &r.erfc {
        let e = rel(erfc(c.x), c.value);
        assert!(e < 1e-13, "erfc({}) rel err {e:e}", c.x);
        worst = worst.max(e);
    }
    for c in &r.gammaln {
        // ln Γ crosses zero near 1 and 2: compare absolutely there.
        let e = (ln_gamma(c.x) - c.value).abs() / c.value.abs().max(1.0);
        assert!(e < 1e-13, "gammaln({}) err {e:e}", c.x);
        worst = worst.max(e);
    }
    for c in &r.betainc {
        let e = rel(betainc_regularized(c.a, c.b, c.x), c.value);
        assert!(
            e < 1e-12,
            "betainc({}, {}, {}) rel err {e:e}",
            c.a,
            c.b,
            c.x
        );
        worst = worst.max(e);
    }
    for c in &r.t_sf {
        let e = rel(student_t_sf(c.t, c.df), c.value);
        assert!(e < 1e-12, "t.sf({}, {}) rel err {e:e}", c.t, c.df);
        worst = worst.max(e);
    }
    for c in &r.norm_sf {
        let e = rel(normal_sf(c.z), c.value);
        assert!(e < 1e-13, "norm.sf({}) rel err {e:e}", c.z);
        worst = worst.max(e);
    }
    println!("special functions: worst relative error {worst:.2e}");
}

#[test]
fn two_sample_tests_match_scipy() {
    let r = load();
    let mut worst: f64 = 0.0;
    for c in &r.tests {
        let t = welch_t_test(&c.a, &c.b).unwrap();
        let u = mann_whitney_u(&c.a, &c.b).unwrap();
        let s = summarize(&c.a).unwrap();
        let errs = [
            (
                "welch t",
                (t.t - c.welch_t).abs() / c.welch_t.abs().max(1e-300),
            ),
            ("welch df", rel(t.df, c.welch_df)),
            ("welch p", rel(t.p_value, c.welch_p)),
            ("mwu U", rel(u.u, c.mwu_u)),
            ("mwu p", rel(u.p_value, c.mwu_p)),
            ("mean", rel(s.mean, c.mean_a)),
            ("std", rel(s.std.unwrap(), c.std_a)),
            ("sem", rel(s.sem.unwrap(), c.sem_a)),
            ("median", rel(s.median, c.median_a)),
        ];
        for (what, e) in errs {
            // t = 0 exactly for equal means: compare absolutely then.
            let e = if what == "welch t" && c.welch_t == 0.0 {
                t.t.abs()
            } else {
                e
            };
            assert!(e < 1e-9, "{}: {what} rel err {e:e}", c.name);
            worst = worst.max(e);
        }
        println!(
            "{:<16} t {:>9.4} p {:.3e} | U {:>6} p {:.3e}",
            c.name, t.t, t.p_value, u.u, u.p_value
        );
    }
    println!("two-sample tests: worst relative error {worst:.2e}");
}
