//! Where a fleet bench's CPU time goes, from Linux's /proc: this process (the bench's ingest
//! workers, each on a thread of its own), the PostgreSQL server's processes, the nats-servers,
//! and the whole machine's busy and idle time. A throughput figure then says whether the
//! machine had a core to spare: a second worker can only go faster on an idle core.

use std::time::Instant;

/// /proc reports process and machine times in USER_HZ ticks, 100 a second on Linux.
const TICKS_PER_S: f64 = 100.0;

/// Cumulative CPU seconds at one instant.
#[derive(Debug, Clone, Copy)]
pub struct CpuSample {
    at: Instant,
    own_s: f64,
    postgres_s: f64,
    nats_s: f64,
    busy_s: f64,
    idle_s: f64,
}

/// CPU used between two samples, in cores (CPU seconds over wall seconds).
#[derive(Debug, Clone, Copy)]
pub struct CpuUse {
    pub wall_s: f64,
    pub own_cores: f64,
    pub postgres_cores: f64,
    pub nats_cores: f64,
    pub busy_cores: f64,
    pub idle_cores: f64,
    pub cores: usize,
}

/// A process's user and system time, s, and its command name, from its stat line.
fn process_times(stat: &str) -> Option<(String, f64)> {
    let open = stat.find('(')?;
    let close = stat.rfind(')')?;
    let comm = stat.get(open + 1..close)?.to_owned();
    let rest: Vec<&str> = stat.get(close + 1..)?.split_whitespace().collect();
    // After the command: state, ppid, ... ; utime and stime are the 14th and 15th fields.
    let utime: f64 = rest.get(11)?.parse().ok()?;
    let stime: f64 = rest.get(12)?.parse().ok()?;
    Some((comm, (utime + stime) / TICKS_PER_S))
}

/// The machine's busy and idle seconds, summed over its cores (/proc/stat's first line).
fn machine_times() -> (f64, f64) {
    let stat = std::fs::read_to_string("/proc/stat").unwrap_or_default();
    let v: Vec<f64> = stat
        .lines()
        .next()
        .unwrap_or_default()
        .split_whitespace()
        .skip(1)
        .filter_map(|x| x.parse().ok())
        .collect();
    let at = |i: usize| v.get(i).copied().unwrap_or(0.0);
    // user nice system idle iowait irq softirq steal
    let busy = at(0) + at(1) + at(2) + at(5) + at(6) + at(7);
    let idle = at(3) + at(4);
    (busy / TICKS_PER_S, idle / TICKS_PER_S)
}

/// Samples the CPU times now.
pub fn sample() -> CpuSample {
    let own_s = std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| process_times(&s))
        .map_or(0.0, |(_, t)| t);
    let (mut postgres_s, mut nats_s) = (0.0, 0.0);
    if let Ok(dir) = std::fs::read_dir("/proc") {
        for e in dir.flatten() {
            let name = e.file_name();
            if !name.to_string_lossy().bytes().all(|b| b.is_ascii_digit()) {
                continue;
            }
            let Some((comm, t)) = std::fs::read_to_string(e.path().join("stat"))
                .ok()
                .and_then(|s| process_times(&s))
            else {
                continue;
            };
            match comm.as_str() {
                "postgres" => postgres_s += t,
                "nats-server" => nats_s += t,
                _ => {}
            }
        }
    }
    let (busy_s, idle_s) = machine_times();
    CpuSample {
        at: Instant::now(),
        own_s,
        postgres_s,
        nats_s,
        busy_s,
        idle_s,
    }
}

impl CpuSample {
    /// What was used from `before` to this sample.
    pub fn since(&self, before: &CpuSample) -> CpuUse {
        let wall_s = self.at.duration_since(before.at).as_secs_f64().max(1e-9);
        CpuUse {
            wall_s,
            own_cores: (self.own_s - before.own_s) / wall_s,
            postgres_cores: (self.postgres_s - before.postgres_s) / wall_s,
            nats_cores: (self.nats_s - before.nats_s) / wall_s,
            busy_cores: (self.busy_s - before.busy_s) / wall_s,
            idle_cores: (self.idle_s - before.idle_s) / wall_s,
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }
}

impl std::fmt::Display for CpuUse {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "CPU over {:.1} s, in cores: this process (the workers) {:.2}, PostgreSQL {:.2}, \
             NATS {:.2}; the machine busy {:.2} and idle {:.2} of {}",
            self.wall_s,
            self.own_cores,
            self.postgres_cores,
            self.nats_cores,
            self.busy_cores,
            self.idle_cores,
            self.cores
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stat_line_with_spaces_in_its_command_reads() {
        let line = "4242 (nats server) S 1 4242 4242 0 -1 4194560 100 0 0 0 250 50 0 0 20 0 \
                    9 0 12345 1000 10 18446744073709551615";
        let (comm, t) = process_times(line).expect("parsed");
        assert_eq!(comm, "nats server");
        assert!((t - 3.0).abs() < 1e-12, "{t}");
    }

    #[test]
    fn a_busy_loop_counts_as_this_process_and_within_the_machines_busy_time() {
        let before = sample();
        let mut x = 0u64;
        let after = loop {
            for _ in 0..1_000_000 {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
            }
            let now = sample();
            if now.own_s - before.own_s >= 0.2 {
                break now;
            }
            assert!(
                now.at.duration_since(before.at).as_secs() < 120,
                "0.2 s of CPU not counted in 2 minutes"
            );
        };
        std::hint::black_box(x);
        // The machine's busy time holds this process's (to a tick of each of the two reads).
        let own = after.own_s - before.own_s;
        let busy = after.busy_s - before.busy_s;
        assert!(
            busy >= own - 0.03,
            "machine busy {busy} s, this process {own} s"
        );
        assert!(after.since(&before).own_cores > 0.0);
    }
}
