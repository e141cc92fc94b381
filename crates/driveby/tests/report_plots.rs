//! `driveby report` on a results store filled by `driveby analyze --db`: the table prints entry
//! times in UTC (checked against Python's datetime), and the PSD plot draws the analysis band,
//! the bridge's f1 and the peak where they belong (pixels of their colours counted and located
//! in the PNG against the frequencies they stand for).
#![cfg(feature = "plots")]

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

// The PSD plot's colours (cmd/report_plots.rs), each used by one thing only.
const PSD_LINE: [u8; 3] = [0, 0, 255];
const BAND_FILL: [u8; 3] = [200, 235, 200];
const PEAK_MARK: [u8; 3] = [220, 0, 0];
const F1_LINE: [u8; 3] = [255, 140, 0];

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn driveby(args: &[&std::ffi::OsStr]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_driveby"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run driveby");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// RFC 3339 UTC with milliseconds of each time, by Python's datetime.
fn python_utc(ns: &[u64]) -> Vec<String> {
    let python = std::env::var("DRIVEBY_PYTHON").unwrap_or_else(|_| "python3".to_owned());
    let list: Vec<String> = ns.iter().map(u64::to_string).collect();
    let out = Command::new(python)
        .args([
            "-c",
            "import sys, datetime\n\
             for a in sys.argv[1:]:\n\
             \x20   n = int(a); t = datetime.datetime.fromtimestamp(n // 10**9, datetime.timezone.utc)\n\
             \x20   print(t.strftime('%Y-%m-%dT%H:%M:%S') + '.%03dZ' % (n % 10**9 // 10**6))",
        ])
        .args(&list)
        .output()
        .expect("python (set DRIVEBY_PYTHON, see tests/setup.sh)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_owned)
        .collect()
}

/// The PNG's size and its RGB pixels.
fn read_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::fs::File::open(path).expect("open png"));
    let mut reader = decoder.read_info().expect("png header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("png data");
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// Columns (x) of every pixel of `colour`.
fn columns_of(width: u32, rgb: &[u8], colour: [u8; 3]) -> Vec<u32> {
    rgb.chunks_exact(3)
        .enumerate()
        .filter(|(_, p)| *p == colour)
        .map(|(i, _)| i as u32 % width)
        .collect()
}

#[test]
fn report_prints_utc_and_the_psd_plot_marks_band_f1_and_peak() {
    let dir = std::env::temp_dir().join(format!("driveby-report-plots-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch");
    let db = dir.join("results.sqlite");
    let files: Vec<PathBuf> = ["d2-v20-A.mcap", "d2-v20-B.mcap", "d5-v20-A.mcap"]
        .iter()
        .map(|f| repo().join("replay").join(f))
        .collect();
    let config = repo().join("firmware-config/process.toml");
    let mut args: Vec<&std::ffi::OsStr> = vec![
        "analyze".as_ref(),
        "--json".as_ref(),
        "--config".as_ref(),
        config.as_os_str(),
        "--db".as_ref(),
        db.as_os_str(),
    ];
    args.extend(files.iter().map(|f| f.as_os_str()));
    let (ok, out, err) = driveby(&args);
    assert!(ok, "analyze: {err}");
    let reports: Vec<Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON line"))
        .collect();
    assert_eq!(reports.len(), 3, "{out}");

    let plots = dir.join("plots");
    let (ok, table, err) = driveby(&[
        "report".as_ref(),
        "--bridge".as_ref(),
        "demo-15m".as_ref(),
        "--db".as_ref(),
        db.as_os_str(),
        "--config".as_ref(),
        config.as_os_str(),
        "--out".as_ref(),
        plots.as_os_str(),
    ]);
    assert!(ok, "report: {err}");
    // Entry times in UTC, as Python prints them; no raw nanoseconds.
    let ns: Vec<u64> = reports
        .iter()
        .map(|r| r["t_enter_ns"].as_u64().expect("t_enter_ns"))
        .collect();
    for (t, utc) in ns.iter().zip(python_utc(&ns)) {
        assert!(table.contains(&utc), "{utc} in the table:\n{table}");
        assert!(
            !table.contains(&t.to_string()),
            "raw {t} in the table:\n{table}"
        );
    }
    assert!(table.contains("entered (UTC)"), "{table}");

    // The PSD plot of the latest complete crossing.
    let last = reports
        .iter()
        .rev()
        .find(|r| r["complete"] == true && r["peak_psd"].is_number())
        .expect("a complete crossing");
    let psd_png = std::fs::read_dir(&plots)
        .expect("plots dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.to_string_lossy().contains("-psd-"))
        .expect("a PSD plot");
    let (w, h, rgb) = read_png(&psd_png);
    assert_eq!((w, h), (900, 500));
    let band = columns_of(w, &rgb, BAND_FILL);
    let f1 = columns_of(w, &rgb, F1_LINE);
    let peak = columns_of(w, &rgb, PEAK_MARK);
    let line = columns_of(w, &rgb, PSD_LINE);
    assert!(band.len() > 5_000, "the band is drawn: {} px", band.len());
    assert!(f1.len() > 150, "the f1 line is drawn: {} px", f1.len());
    assert!(peak.len() > 60, "the peak is marked: {} px", peak.len());
    assert!(line.len() > 500, "the spectrum is drawn: {} px", line.len());
    // Where: each mark's column, as a fraction across the band's columns, matches its
    // frequency's fraction across the band (f1 from bridges.toml, the peak from the report).
    let (b0, b1) = (
        *band.iter().min().expect("band") as f64,
        *band.iter().max().expect("band") as f64,
    );
    let mean = |c: &[u32]| c.iter().map(|&x| x as f64).sum::<f64>() / c.len() as f64;
    let lo = last["indicators"]["band"]["lo_hz"]
        .as_f64()
        .expect("band lo");
    let hi = last["indicators"]["band"]["hi_hz"]
        .as_f64()
        .expect("band hi");
    let f_peak = last["peak_freq_hz"].as_f64().expect("peak");
    for (what, cols, f) in [("f1", &f1, 5.655), ("peak", &peak, f_peak)] {
        let at = (mean(cols) - b0) / (b1 - b0);
        let want = (f - lo) / (hi - lo);
        assert!(
            (at - want).abs() < 0.03,
            "{what} at {at:.3} of the band, {f} Hz is at {want:.3}"
        );
    }
    let trend = plots.join("demo-15m-trend.png");
    let (w, h, _) = read_png(&trend);
    assert_eq!((w, h), (900, 500));
    let _ = std::fs::remove_dir_all(&dir);
}
