//! The fuzz targets on stable Rust, in the normal test suite: each target's body (the same
//! functions the libFuzzer binaries call, `fuzz/src/lib.rs`) is fed its seed corpus and a few
//! thousand seeded mutations of it. A panic fails the test and leaves the input in the temp dir
//! to replay with `fuzz/run.sh TARGET` or a unit test. The long runs are `fuzz/run.sh`.

#[path = "../../../fuzz/src/lib.rs"]
mod targets;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every file under `dir` (recursively) whose name ends with one of `exts`.
fn files(dir: &Path, exts: &[&str], out: &mut Vec<Vec<u8>>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        panic!("seed folder {} is missing", dir.display());
    };
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for p in paths {
        if p.is_dir() {
            files(&p, exts, out);
        } else if exts.iter().any(|x| p.to_string_lossy().ends_with(x)) {
            out.push(std::fs::read(&p).expect("seed file"));
        }
    }
}

/// The seed corpus of a target: the same folders `fuzz/run.sh` hands libFuzzer.
fn seeds(target: &str) -> Vec<Vec<u8>> {
    let r = repo();
    let mut out = Vec::new();
    match target {
        "can_decode" => files(&r.join("fuzz/seeds/can_decode"), &[".bin"], &mut out),
        "dbc_load" => {
            files(&r.join("firmware-config"), &[".dbc"], &mut out);
            files(&r.join("crates/wire/tests/data"), &[".dbc"], &mut out);
        }
        "candump" => {
            files(&r.join("fuzz/seeds/candump"), &[".log"], &mut out);
            files(&r.join("crates/acquire/tests/data"), &[".log"], &mut out);
        }
        "config" => {
            files(&r.join("firmware-config"), &[".toml"], &mut out);
            files(&r.join("fuzz/seeds/config"), &[".toml"], &mut out);
        }
        "crossing_report" | "statistic_usable" => {
            files(&r.join("fuzz/seeds/crossing_report"), &[".json"], &mut out)
        }
        "web_cookie" => files(&r.join("fuzz/seeds/web_cookie"), &[".txt"], &mut out),
        "web_forms" => files(&r.join("fuzz/seeds/web_forms"), &[".txt"], &mut out),
        "sample_messages" => files(&r.join("fuzz/seeds/sample_messages"), &[".bin"], &mut out),
        "fleet_envelopes" => files(&r.join("fuzz/seeds/fleet_envelopes"), &[".txt"], &mut out),
        _ => {
            files(&r.join("replay"), &[".mcap"], &mut out);
            files(&r.join("fuzz/seeds/mcap"), &[".mcap"], &mut out);
        }
    }
    assert!(!out.is_empty(), "{target}: no seeds");
    out
}

/// splitmix64, so every run feeds the same inputs.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

/// One mutation of `seed` (possibly spliced with `other`), the kinds libFuzzer also makes.
fn mutate(seed: &[u8], other: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut b = seed.to_vec();
    for _ in 0..1 + rng.below(4) {
        let n = b.len();
        match rng.below(8) {
            0 if n > 0 => {
                let i = rng.below(n);
                b[i] ^= 1 << rng.below(8);
            }
            1 if n > 0 => {
                let i = rng.below(n);
                b[i] = rng.next() as u8;
            }
            2 => {
                let i = rng.below(n + 1);
                let extra: Vec<u8> = (0..1 + rng.below(16)).map(|_| rng.next() as u8).collect();
                b.splice(i..i, extra);
            }
            3 if n > 0 => {
                let i = rng.below(n);
                let j = (i + 1 + rng.below(64)).min(n);
                b.drain(i..j);
            }
            4 => b.truncate(rng.below(n + 1)),
            5 if n >= 8 => {
                // A length-like field set to a hostile value.
                let i = rng.below(n - 7);
                let v = [
                    0,
                    1,
                    u64::MAX,
                    3_400_000_000_000_000_000,
                    u32::MAX as u64,
                    n as u64 * 2,
                ][rng.below(6)];
                b[i..i + 8].copy_from_slice(&v.to_le_bytes());
            }
            6 if !other.is_empty() => {
                let i = rng.below(n + 1);
                let j = rng.below(other.len());
                let k = (j + 1 + rng.below(256)).min(other.len());
                b.splice(i..i, other[j..k].iter().copied());
            }
            _ if n > 1 => {
                let i = rng.below(n);
                let j = (i + 1 + rng.below(32)).min(n);
                let copy = b[i..j].to_vec();
                let at = rng.below(n);
                b.splice(at..at, copy);
            }
            _ => b.push(rng.next() as u8),
        }
    }
    b
}

fn run_target(name: &str, mutations: usize) {
    let target = targets::TARGETS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|&(_, f)| f)
        .expect("a known target");
    let seeds = seeds(name);
    let mut rng = Rng(0x5eed ^ name.len() as u64);
    let run = |input: &[u8], what: &str| {
        if catch_unwind(AssertUnwindSafe(|| target(input))).is_err() {
            let path = std::env::temp_dir().join(format!("driveby-fuzz-crash-{name}.bin"));
            let _ = std::fs::write(&path, input);
            panic!(
                "{name} panicked on {what}; input saved to {}",
                path.display()
            );
        }
    };
    for (i, s) in seeds.iter().enumerate() {
        run(s, &format!("seed {i}"));
    }
    for k in 0..mutations {
        let seed = &seeds[rng.below(seeds.len())];
        let other = &seeds[rng.below(seeds.len())];
        let input = mutate(seed, other, &mut rng);
        run(&input, &format!("mutation {k}"));
    }
}

#[test]
fn can_decode_survives_its_seeds_and_mutations() {
    run_target("can_decode", 3000);
}

#[test]
fn dbc_load_survives_its_seeds_and_mutations() {
    run_target("dbc_load", 300);
}

#[test]
fn candump_survives_its_seeds_and_mutations() {
    run_target("candump", 600);
}

#[test]
fn config_loaders_survive_their_seeds_and_mutations() {
    run_target("config", 1500);
}

#[test]
fn crossing_report_survives_its_seeds_and_mutations() {
    run_target("crossing_report", 3000);
}

#[test]
fn mcap_read_survives_its_seeds_and_mutations() {
    run_target("mcap_read", 300);
}

#[test]
fn analyze_feed_survives_its_seeds_and_mutations() {
    run_target("analyze_feed", 120);
}

#[test]
fn recover_survives_its_seeds_and_mutations() {
    run_target("recover", 100);
}

#[test]
fn mcap_source_survives_its_seeds_and_mutations() {
    run_target("mcap_source", 120);
}

#[test]
fn sample_messages_survive_their_seeds_and_mutations() {
    run_target("sample_messages", 3000);
}

#[test]
fn web_cookie_survives_its_seeds_and_mutations() {
    run_target("web_cookie", 3000);
}

#[test]
fn web_forms_survive_their_seeds_and_mutations() {
    run_target("web_forms", 3000);
}

#[test]
fn statistic_usable_survives_its_seeds_and_mutations() {
    run_target("statistic_usable", 3000);
}

#[test]
fn fleet_envelopes_survive_their_seeds_and_mutations() {
    run_target("fleet_envelopes", 3000);
}

/// The envelope seeds reach the checks behind a successful decode, and the one on another
/// trailer's subject is refused: otherwise the target would fuzz only the error paths.
#[test]
fn fleet_envelope_seeds_decode_as_published() {
    use driveby_fleet::envelope::{EnvelopeError, HealthEnvelope, ReportEnvelope};
    let seed = |name: &str| {
        let data =
            std::fs::read(repo().join("fuzz/seeds/fleet_envelopes").join(name)).expect("seed file");
        let split = data.iter().position(|&b| b == b'\n').expect("subject line");
        let subject = String::from_utf8(data[..split].to_vec()).expect("UTF-8 subject");
        (subject, data[split + 1..].to_vec())
    };
    let (subject, payload) = seed("report.txt");
    let env = ReportEnvelope::decode(&subject, &payload).expect("the report seed decodes");
    assert_eq!((env.fleet.as_str(), env.trailer.as_str()), ("acme", "t-01"));
    let (subject, payload) = seed("health.txt");
    let h = HealthEnvelope::decode(&subject, &payload).expect("the health seed decodes");
    assert_eq!(h.nodes.len(), 3);
    let (subject, payload) = seed("report-wrong-subject.txt");
    assert!(matches!(
        ReportEnvelope::decode(&subject, &payload),
        Err(EnvelopeError::SubjectMismatch { .. })
    ));
}

#[test]
fn every_target_has_a_smoke_test() {
    let names: Vec<&str> = targets::TARGETS.iter().map(|(n, _)| *n).collect();
    let this = include_str!("fuzz_smoke.rs");
    for n in names {
        assert!(
            this.contains(&format!("run_target(\"{n}\"")),
            "{n} has no smoke run"
        );
    }
}
