//! The README's first command, `driveby demo`, end to end: simulator, daemon, iceoryx2 and
//! processor as real child processes over the ten-crossing demo route. The first five crossings
//! (2 % damping) form the baseline and raise no alarm; the five at 5 % all alarm, each with the
//! indicator fallen below the baseline.

use std::path::Path;
use std::process::Command;

use driveby_process::store::Store;

#[test]
fn demo_alarms_on_every_crossing_after_the_damping_step_and_none_before() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let out = std::env::temp_dir().join(format!("driveby-demo-test-{}", std::process::id()));
    let run = Command::new(env!("CARGO_BIN_EXE_driveby"))
        .arg("demo")
        .arg("--out")
        .arg(&out)
        .arg("--config-dir")
        .arg(root.join("firmware-config"))
        .output()
        .expect("driveby demo runs");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "demo failed: {stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(stdout.contains("shared-memory residue: none"), "{stdout}");
    let rows = Store::open(out.join("demo.sqlite"))
        .expect("database")
        .history("demo-15m")
        .expect("history");
    assert_eq!(rows.len(), 10, "{stdout}");
    for (i, r) in rows.iter().enumerate() {
        assert!(r.complete, "crossing {}: {stdout}", i + 1);
        assert_eq!(r.damping_indicator.as_deref(), Some("excitation_norm"));
        if i < 5 {
            assert_eq!(r.warning, None, "crossing {} is a baseline crossing", i + 1);
        } else {
            assert_eq!(r.warning, Some(true), "crossing {}: {stdout}", i + 1);
            let (stat, threshold) = (r.statistic.expect("stat"), r.threshold.expect("threshold"));
            assert!(stat > threshold && threshold > 0.0, "crossing {}", i + 1);
        }
    }
    for plot in ["demo-15m-trend.png", "demo-15m-psd-10.png"] {
        assert!(out.join("report").join(plot).is_file(), "{plot} missing");
    }
    let _ = std::fs::remove_dir_all(&out);
}
