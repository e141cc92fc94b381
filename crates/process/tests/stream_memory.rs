//! `driveby analyze`'s read path streams: the peak memory of reading a recording through
//! `recording::feed_file_with`, taking the outputs as they come, does not grow with the recording's length. One simulated crossing is
//! repeated 40 and 160 times (20 s apart) into two files; a fresh child process reads each,
//! and the difference of the two children's peak RSS (VmHWM) must be a small fraction of the
//! difference of the two files' sizes. `--nocapture` prints the figures.

mod support;

use std::path::Path;
use std::process::Command;

use driveby_process::processor::{Output, Processor};
use driveby_process::recording::feed_file_with;
use driveby_wire::config::{ProcessConfig, TrailerConfig};
use support::{McapSink, Run, T0_NS, demo_bridge, scratch, simulate, streams};

const CHILD: &str = "DRIVEBY_STREAM_MEMORY_CHILD";

/// Peak resident set of this process, bytes.
fn vm_hwm() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    let kb = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        .expect("VmHWM in /proc/self/status");
    kb * 1024
}

/// The child side: reads the file named in the environment, prints crossings and VmHWM.
#[test]
#[ignore = "run by analyze_memory_does_not_grow_with_the_recording"]
fn stream_memory_child() {
    let Ok(path) = std::env::var(CHILD) else {
        return;
    };
    let mut p = Processor::new(
        &[demo_bridge()],
        &TrailerConfig::default(),
        &ProcessConfig::default(),
    );
    // As `driveby analyze` does: outputs taken (and printed) as they come.
    let mut reports = 0;
    let mut count = |outputs: Vec<Output>| {
        reports += outputs
            .iter()
            .filter(|o| matches!(o, Output::Report(_)))
            .count();
    };
    let summary =
        feed_file_with(Path::new(&path), &mut p, |p| count(p.take_outputs())).expect("readable");
    p.finish();
    count(p.take_outputs());
    println!(
        "CHILD messages={} reports={reports} hwm={}",
        summary.messages,
        vm_hwm()
    );
}

fn read_in_child(path: &Path) -> (u64, usize, u64) {
    let exe = std::env::current_exe().expect("test binary");
    let out = Command::new(exe)
        .args(["--exact", "stream_memory_child", "--ignored", "--nocapture"])
        .env(CHILD, path)
        .output()
        .expect("child runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "child failed: {text}");
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("CHILD "))
        .expect("the child's figures");
    let field = |name: &str| -> u64 {
        line.split_whitespace()
            .find_map(|kv| kv.strip_prefix(&format!("{name}=")))
            .and_then(|v| v.parse().ok())
            .expect("a figure")
    };
    (field("messages"), field("reports") as usize, field("hwm"))
}

#[test]
fn analyze_memory_does_not_grow_with_the_recording() {
    let bridge = demo_bridge();
    let trailer = TrailerConfig::default();
    let run = Run::default();
    let c = simulate(&run);
    let one = streams(&c, &run, &bridge, &trailer, 0);
    let dir = scratch("stream-memory");
    let mut figures = Vec::new();
    for repeats in [40u64, 160] {
        let path = dir.join(format!("long-{repeats}.mcap"));
        let file = std::io::BufWriter::new(std::fs::File::create(&path).expect("create"));
        let mut sink = McapSink::new(file);
        for k in 0..repeats {
            let shift = T0_NS + k * 20_000_000_000;
            for m in &one {
                let mut m = m.clone();
                match &mut m {
                    support::Msg::Accel(x) => x.t_ns += shift,
                    support::Msg::Gnss(x) => x.t_ns += shift,
                    support::Msg::Speed(x) => x.t_ns += shift,
                    support::Msg::Truth(x) => x.t_ns += shift,
                }
                sink.write(&m);
            }
        }
        drop(sink.finish());
        let size = std::fs::metadata(&path).expect("file").len();
        let (messages, reports, hwm) = read_in_child(&path);
        println!(
            "{repeats} crossings: {size} bytes, {messages} messages, {reports} reports, \
             peak RSS {hwm} bytes"
        );
        assert_eq!(messages, repeats * one.len() as u64);
        assert_eq!(reports as u64, repeats, "every crossing reported");
        figures.push((size, hwm));
    }
    let (small, long) = (figures[0], figures[1]);
    let grew = long.1.saturating_sub(small.1);
    // Holding the recording would grow the peak by more than the extra file size (the parsed
    // samples outweigh the compressed bytes); allocator and page noise is a few hundred KB,
    // which a tenth of the ~2 MB difference did not always cover. So: under half.
    assert!(
        grew * 2 < long.0 - small.0,
        "peak RSS grew {grew} bytes for {} more bytes of recording",
        long.0 - small.0
    );
    let _ = std::fs::remove_dir_all(&dir);
}
