//! `driveby demo`: the whole onboard chain on one machine with no hardware. The built-in
//! simulator acts as the virtual sensor inside the acquisition daemon, which streams through
//! iceoryx2 to the live processor; the route crosses the demo bridge ten times while its damping
//! steps from 2 % to 5 %. Prints the crossings (true damping beside the measured indicators) and
//! where the plots, recordings and database are, and leaves no shared-memory residue.

use std::collections::BTreeSet;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use driveby_process::store::{HistoryRow, Store};
use driveby_wire::config::ConfigFile;
use driveby_wire::config::{BridgesConfig, Iceoryx2Config};

use crate::cmd::report;
use crate::exit_code::Code;

#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Where the database, recordings, logs and plots go.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// The firmware-config folder (bridges.toml, trailer.toml, demo/process.toml, demo/route.toml ...).
    #[arg(long, default_value = "firmware-config")]
    pub config_dir: PathBuf,
    /// Stream at the recorded rate instead of as fast as possible.
    #[arg(long)]
    pub realtime: bool,
    /// iceoryx2.toml for both processes (services, iceoryx2 root and file prefix)
    /// [default: CONFIG_DIR/iceoryx2.toml].
    #[arg(long)]
    pub iceoryx2: Option<PathBuf>,
}

const BRIDGE_ID: &str = "demo-15m";
/// True damping of each crossing of firmware-config/demo/route.toml, in order.
const ROUTE_DAMPING_PERCENT: [f64; 10] = [2.0, 2.0, 2.0, 2.0, 2.0, 5.0, 5.0, 5.0, 5.0, 5.0];

pub fn run(args: &DemoArgs) -> Result<()> {
    let cfg = &args.config_dir;
    let route = cfg.join("demo/route.toml");
    for needed in [cfg.join("demo/process.toml"), route.clone()] {
        if !needed.is_file() {
            fail!(
                Code::Config,
                "missing {}: run the demo from the repository root or pass --config-dir",
                needed.display()
            );
        }
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let db = args.out.join("demo.sqlite");
    for stale in ["demo.sqlite", "demo.sqlite-wal", "demo.sqlite-shm"] {
        let _ = std::fs::remove_file(args.out.join(stale));
    }
    let record = args.out.join("recordings");
    let _ = std::fs::remove_dir_all(&record);
    let exe = std::env::current_exe().context("locating the driveby binary")?;
    let ice_file = args
        .iceoryx2
        .clone()
        .unwrap_or_else(|| cfg.join("iceoryx2.toml"));
    let ice = Iceoryx2Config::from_file(&ice_file)?;
    let world = IpcWorld::of(&ice);
    let shm_before = world.files();
    let started = Instant::now();

    outln!("driveby demo: simulator -> acquisition daemon -> iceoryx2 -> processor")?;
    let (mut processor, ready) = spawn_logged(
        Command::new(&exe)
            .args(["process", "--log-format", "json", "--config"])
            .arg(cfg.join("demo/process.toml"))
            .arg("--db")
            .arg(&db)
            .arg("--iceoryx2")
            .arg(&ice_file),
        &args.out.join("process.log"),
        "driveby process ready",
    )?;
    if ready.recv_timeout(Duration::from_secs(30)).is_err() {
        terminate(&mut processor);
        fail!(
            Code::Unavailable,
            "the processor did not become ready within 30 s; see {}",
            args.out.join("process.log").display()
        );
    }
    let mut acquire = Command::new(&exe);
    acquire
        .args(["acquire", "--log", "json", "--source"])
        .arg(format!("sim:{}", route.display()))
        .arg("--bridges")
        .arg(cfg.join("bridges.toml"))
        .arg("--record")
        .arg(&record)
        .arg("--iceoryx2")
        .arg(&ice_file)
        .arg(if args.realtime {
            "--realtime"
        } else {
            "--fast"
        });
    let (mut daemon, _) = spawn_logged(&mut acquire, &args.out.join("acquire.log"), "")?;
    let status = daemon
        .wait()
        .context("waiting for the acquisition daemon")?;
    if !status.success() {
        terminate(&mut processor);
        fail!(
            Code::Unavailable,
            "the acquisition daemon failed ({status}); see {}",
            args.out.join("acquire.log").display()
        );
    }
    let rows = wait_for_crossings(&db, ROUTE_DAMPING_PERCENT.len(), Duration::from_secs(60));
    let exit = terminate(&mut processor);
    let rows = match rows {
        Ok(rows) => rows,
        Err(e) => fail!(
            Code::Internal,
            "{e:#}; see {}",
            args.out.join("process.log").display()
        ),
    };
    print_table(&rows)?;
    outln!(
        "change, threshold: the indicator's fall against the baseline at the same speed, in \
         units of the fall 2 % -> 3 % damping would cause"
    )?;
    outln!()?;
    let plots = args.out.join("report");
    let store = Store::open(&db).with_context(|| format!("opening {}", db.display()))?;
    let f1_hz = BridgesConfig::from_file(cfg.join("bridges.toml"))?
        .bridges
        .iter()
        .find(|b| b.id == BRIDGE_ID)
        .and_then(|b| b.expected_f1_hz);
    report::write_plots(&store, BRIDGE_ID, &rows, &plots, None, f1_hz)?;
    let residue: Vec<String> = world.files().difference(&shm_before).cloned().collect();
    outln!()?;
    outln!("database:   {}", db.display())?;
    outln!("recordings: {}", record.display())?;
    outln!("plots:      {}", plots.display())?;
    outln!(
        "logs:       {} and {}",
        args.out.join("acquire.log").display(),
        args.out.join("process.log").display()
    )?;
    outln!(
        "processor exit: {}; shared-memory residue: {}; {:.1} s in all",
        exit.map_or("unknown".to_string(), |s| s.to_string()),
        if residue.is_empty() {
            "none".to_string()
        } else {
            residue.join(", ")
        },
        started.elapsed().as_secs_f64()
    )?;
    if !residue.is_empty() {
        fail!(
            Code::Internal,
            "iceoryx2 files were left behind: {}",
            residue.join(", ")
        );
    }
    Ok(())
}

/// Starts a child whose stdout and stderr go to `log`; the receiver fires once a line
/// containing `ready_marker` appears on either (never, for an empty marker).
fn spawn_logged(
    cmd: &mut Command,
    log: &Path,
    ready_marker: &str,
) -> Result<(Child, mpsc::Receiver<()>)> {
    let file = std::fs::File::create(log).with_context(|| format!("creating {}", log.display()))?;
    let sink = Arc::new(Mutex::new(file));
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("starting {cmd:?}"))?;
    let (tx, rx) = mpsc::channel();
    let streams: [Option<Box<dyn std::io::Read + Send>>; 2] = [
        child
            .stdout
            .take()
            .map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
        child
            .stderr
            .take()
            .map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
    ];
    for stream in streams.into_iter().flatten() {
        let (tx, sink, marker) = (tx.clone(), Arc::clone(&sink), ready_marker.to_string());
        std::thread::spawn(move || {
            for line in BufReader::new(stream).lines().map_while(|l| l.ok()) {
                if let Ok(mut f) = sink.lock() {
                    let _ = writeln!(f, "{line}");
                }
                if !marker.is_empty() && line.contains(&marker) {
                    let _ = tx.send(());
                }
            }
        });
    }
    Ok((child, rx))
}

/// Polls the results store until `count` crossings are in it.
fn wait_for_crossings(db: &Path, count: usize, timeout: Duration) -> Result<Vec<HistoryRow>> {
    let deadline = Instant::now() + timeout;
    loop {
        let rows = Store::open(db)
            .and_then(|s| s.history(BRIDGE_ID))
            .unwrap_or_default();
        if rows.len() >= count {
            return Ok(rows);
        }
        if Instant::now() > deadline {
            bail!(
                "the processor reported {} of {count} crossings within {timeout:?}",
                rows.len()
            );
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// SIGTERM and wait, so the processor finishes its store and leaves iceoryx2 cleanly.
fn terminate(child: &mut Child) -> Option<std::process::ExitStatus> {
    let _ = Command::new("kill")
        .arg("-TERM")
        .arg(child.id().to_string())
        .status();
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        if let Ok(Some(status)) = child.try_wait() {
            return Some(status);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = child.kill();
    child.wait().ok()
}

/// The crossings as a table. The change and its threshold are in units of the fall that a
/// damping rise from 2 % to 3 % is expected to cause (see driveby_process::baseline).
fn print_table(rows: &[HistoryRow]) -> Result<()> {
    outln!()?;
    outln!(
        " #  true damping  speed    peak f    peak PSD      indicator   change  threshold  alarm"
    )?;
    outln!("         [%]      [m/s]    [Hz]    [(m/s2)2/Hz]     [ln]     [fall]   [fall]")?;
    for (i, r) in rows.iter().enumerate() {
        let truth = ROUTE_DAMPING_PERCENT.get(i).copied().unwrap_or(f64::NAN);
        let opt = |v: Option<f64>, p: usize| v.map_or("-".to_string(), |x| format!("{x:.p$}"));
        let sci = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.3e}"));
        outln!(
            "{:>2}  {:>8.1}    {:>7.2}  {:>7}   {:>12}   {:>9}  {:>7}   {:>7}    {}",
            i + 1,
            truth,
            r.speed_mps,
            opt(r.peak_freq_hz, 2),
            sci(r.peak_psd),
            opt(r.damping_value, 3),
            opt(r.statistic, 3),
            opt(r.threshold, 3),
            match r.warning {
                Some(true) => "WARNING",
                Some(false) => "-",
                None =>
                    if r.complete {
                        "baseline"
                    } else {
                        "incomplete"
                    },
            }
        )?;
    }
    Ok(())
}

/// Where one iceoryx2 root and prefix keep their files: shared memory in /dev/shm (named by the
/// prefix) and node and service files under the root folder.
struct IpcWorld {
    root: PathBuf,
    prefix: String,
}

/// iceoryx2's defaults, used where iceoryx2.toml names no root or prefix.
const IOX2_ROOT: &str = "/tmp/iceoryx2";
const IOX2_PREFIX: &str = "iox2_";
/// The suffix of the one segment iceoryx2 keeps on purpose after its last node has gone: the
/// global counter from which it numbers nodes (`<prefix>..._node.0_10_0.global_mgmt`). It is
/// made by the first node on a machine, so a check that counted it failed every first run.
const KEPT_SUFFIX: &str = ".global_mgmt";

impl IpcWorld {
    fn of(ice: &Iceoryx2Config) -> Self {
        Self {
            root: ice
                .root_path
                .clone()
                .unwrap_or_else(|| PathBuf::from(IOX2_ROOT)),
            prefix: ice.prefix.clone().unwrap_or_else(|| IOX2_PREFIX.to_owned()),
        }
    }

    /// Files this world has now, except the one iceoryx2 keeps on purpose.
    fn files(&self) -> BTreeSet<String> {
        let mut out = BTreeSet::new();
        if let Ok(entries) = std::fs::read_dir("/dev/shm") {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if name.starts_with(&self.prefix) {
                    out.insert(format!("/dev/shm/{name}"));
                }
            }
        }
        // iceoryx2 keeps its node and service folders once made; only files in them are residue.
        files_under(&self.root, &self.prefix, &mut out);
        out.retain(|f| !f.ends_with(KEPT_SUFFIX));
        out
    }
}

/// Files under `dir` whose names start with `prefix`, at any depth.
fn files_under(dir: &Path, prefix: &str, out: &mut BTreeSet<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        if e.file_type().is_ok_and(|t| t.is_dir()) {
            files_under(&path, prefix, out);
        } else if e.file_name().to_string_lossy().starts_with(prefix) {
            out.insert(path.display().to_string());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn residue_is_this_worlds_files_at_any_depth_but_not_its_folders_or_kept_counter() {
        let root = std::env::temp_dir().join(format!("driveby-residue-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(root.join("nodes/a")).expect("folders");
        std::fs::create_dir_all(root.join("services")).expect("folders");
        let prefix = format!("unit{}_", std::process::id());
        let world = IpcWorld {
            root: root.clone(),
            prefix: prefix.clone(),
        };
        assert!(world.files().is_empty(), "empty folders are not residue");
        let kept = format!("{prefix}1234_node.0_10_0.global_mgmt");
        std::fs::write(root.join(&kept), b"x").expect("file");
        std::fs::write(root.join("nodes/a/other_x.details"), b"x").expect("file");
        assert!(
            world.files().is_empty(),
            "the kept counter and another prefix's files are not residue: {:?}",
            world.files()
        );
        let left = root.join(format!("nodes/a/{prefix}x.details"));
        std::fs::write(&left, b"x").expect("file");
        assert_eq!(
            world.files().into_iter().collect::<Vec<_>>(),
            vec![left.display().to_string()]
        );
        let _ = std::fs::remove_dir_all(&root);
    }
}
