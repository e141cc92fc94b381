//! The detection study's honesty, in seconds: the held-out worlds share no road, trailer or
//! noise seed with the training worlds; a trial's threshold is the shipped alarm's on that
//! trial's own baseline and current crossings and nothing else; and the `--quick` study writes
//! every output with the choice made on training worlds and the headline on held-out ones.
//! The full study is `driveby study detection --out DIR` (minutes, release).

use std::collections::HashSet;
use std::path::PathBuf;

use driveby_process::baseline::change_alarm;
use driveby_study::detection::{self, alarm, cases, pool, trials};

fn out_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("driveby-detection-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A tiny plan: the headline bridge, one season, two worlds (one of each role), few crossings.
fn tiny() -> cases::Plan {
    let mut plan = cases::Plan::quick();
    plan.seasons = vec![1];
    let c = &mut plan.cases[0];
    c.states = vec![0, cases::HEADLINE_STATE];
    c.baseline_pool = 8;
    c.changed_pool = 3;
    plan
}

#[test]
fn heldout_worlds_share_no_seed_with_training_worlds() {
    // Every world of the full plan: roads keyed by world, disjoint across roles.
    let full = cases::Plan::full();
    for c in 0..full.cases.len() {
        let worlds = full.worlds(c);
        let train: HashSet<u64> = worlds
            .iter()
            .filter(|w| w.role == cases::Role::Training)
            .map(|w| pool::road_seed(1, w))
            .collect();
        let held: Vec<u64> = worlds
            .iter()
            .filter(|w| w.role == cases::Role::HeldOut)
            .map(|w| pool::road_seed(1, w))
            .collect();
        assert!(!held.is_empty(), "case {c} has no held-out world");
        assert!(
            held.iter().all(|s| !train.contains(s)),
            "case {c}: a road seed is shared"
        );
    }
    // The crossings themselves: every noise seed and road of a held-out world is its own.
    let plan = tiny();
    let bar = indicatif::ProgressBar::hidden();
    let pools: Vec<pool::WorldPool> = plan
        .worlds(0)
        .into_iter()
        .map(|w| pool::simulate_world(&plan, w, 9, &bar).expect("world"))
        .collect();
    let seeds = |role: cases::Role| -> (HashSet<u64>, HashSet<u64>) {
        let rs: Vec<&pool::Reading> = pools
            .iter()
            .filter(|p| p.world.role == role)
            .flat_map(|p| p.readings.iter().flatten().flatten())
            .collect();
        assert!(!rs.is_empty(), "{role:?}: no crossings");
        (
            rs.iter().map(|r| r.road_seed).collect(),
            rs.iter().map(|r| r.noise_seed).collect(),
        )
    };
    let (train_roads, train_noise) = seeds(cases::Role::Training);
    let (held_roads, held_noise) = seeds(cases::Role::HeldOut);
    assert!(train_roads.is_disjoint(&held_roads));
    assert!(train_noise.is_disjoint(&held_noise));
    // Trips differ crossing by crossing: speeds are drawn per crossing in 15-25 m/s.
    let speeds: Vec<f64> = pools
        .iter()
        .flat_map(|p| p.readings.iter().flatten().flatten())
        .map(|r| r.speed_true_mps)
        .collect();
    assert!(
        speeds.iter().all(|s| (15.0..25.0).contains(s)),
        "{speeds:?}"
    );
    assert!(speeds.windows(2).any(|w| w[0] != w[1]));
}

#[test]
fn a_trials_threshold_is_the_shipped_alarm_on_its_own_crossings_only() {
    let plan = tiny();
    let case = &plan.cases[0];
    let bar = indicatif::ProgressBar::hidden();
    let w = plan.worlds(0)[1];
    assert_eq!(w.role, cases::Role::HeldOut);
    let mut world = pool::simulate_world(&plan, w, 4, &bar).expect("world");
    let cell = trials::Cell {
        state: cases::HEADLINE_STATE,
        baseline_season: 1,
        current_season: 1,
        crossings: 2,
    };
    let inds = [alarm::Indicator::Shipped];
    let trial = trials::run_trial(&plan, case, &world, &cell, 0, &inds, 4).expect("a trial");
    let (stat, threshold) = trial.alarms[0].expect("an alarm");
    // The same numbers from the processor's function, given only those crossings.
    let base = trials::points(&world, &plan, case, 1, 0);
    let cur = trials::points(&world, &plan, case, 1, cases::HEADLINE_STATE);
    let pick = |pts: &[pool::ShippedPoint], idx: &[usize]| -> [Vec<f64>; 3] {
        [
            idx.iter().map(|&i| pts[i].value).collect(),
            idx.iter().map(|&i| pts[i].speed_mps).collect(),
            idx.iter().map(|&i| pts[i].expected_fall).collect(),
        ]
    };
    let [bv, bs, bf] = pick(&base, &trial.baseline);
    let [cv, cs, cf] = pick(&cur, &trial.current);
    let direct = change_alarm(
        &case.id,
        [&bv, &bs, &bf],
        [&cv, &cs, &cf],
        plan.false_alarm_rate,
    )
    .expect("the processor's alarm");
    assert_eq!((stat, threshold), direct);
    // A crossing outside the trial, however wild, changes nothing; one inside does.
    let outside = (0..base.len())
        .find(|i| !trial.baseline.contains(i))
        .expect("a baseline crossing outside the trial");
    let mut k = 0;
    for r in world.readings[0][0].iter_mut() {
        if let Some(p) = r.shipped.as_mut() {
            if k == outside {
                p.value += 50.0;
            }
            k += 1;
        }
    }
    let again = trials::run_trial(&plan, case, &world, &cell, 0, &inds, 4).expect("again");
    assert_eq!(again.alarms[0], Some((stat, threshold)));
    let inside = trial.baseline[0];
    k = 0;
    for r in world.readings[0][0].iter_mut() {
        if let Some(p) = r.shipped.as_mut() {
            if k == inside {
                p.value += 50.0;
            }
            k += 1;
        }
    }
    let moved = trials::run_trial(&plan, case, &world, &cell, 0, &inds, 4).expect("moved");
    assert_ne!(moved.alarms[0], Some((stat, threshold)));
}

#[test]
fn quick_study_chooses_on_training_and_reports_on_heldout() {
    let dir = out_dir("quick");
    let args = detection::DetectionArgs {
        out: dir.clone(),
        seed: 3,
        quick: true,
        jobs: 2,
        season_percent: None,
        trials: None,
    };
    detection::run(&args).expect("quick study");
    for f in [
        "summary.json",
        "REPORT.md",
        "change_sizes.png",
        "seasonal_false_alarms_shipped.png",
        "detection_vs_crossings.png",
    ] {
        let meta = std::fs::metadata(dir.join(f)).unwrap_or_else(|_| panic!("{f} missing"));
        assert!(meta.len() > 100, "{f} is empty");
    }
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    assert!(v["training"].as_array().is_some_and(|a| !a.is_empty()));
    assert!(
        v["training"]
            .as_array()
            .into_iter()
            .flatten()
            .all(|r| r["role"] == "training")
    );
    for case in v["heldout"].as_array().expect("held-out results") {
        assert!(
            case.as_array()
                .into_iter()
                .flatten()
                .all(|r| r["role"] == "held_out")
        );
    }
    let chosen = v["choice"]["chosen"].as_str().expect("a chosen indicator");
    assert!(
        ["shipped", "frequency_matched", "paper_peak"].contains(&chosen),
        "{chosen}"
    );
    assert_eq!(v["goals"].as_array().map(Vec::len), Some(2));
    let report = std::fs::read_to_string(dir.join("REPORT.md")).expect("report");
    assert!(report.contains("REDUCED run"), "a quick run says it is one");
    assert!(!report.contains("{{"), "every placeholder filled");
    let _ = std::fs::remove_dir_all(&dir);
}
