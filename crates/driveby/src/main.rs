//! `driveby`: the one user-facing command of the drive-by bridge monitoring system.

// Every print goes through `outln!` or `errln!`, so a closed pipe is never a panic.
#![deny(clippy::print_stdout, clippy::print_stderr)]

#[macro_use]
mod exit_code;
#[macro_use]
mod stdout;

mod bridge_args;
mod cmd;
mod crossing_csv;
mod logging;
#[cfg(feature = "plots")]
mod plot_style;
mod process_files;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use exit_code::Code;

#[derive(Parser)]
#[command(
    name = "driveby",
    version,
    about = "Drive-by bridge monitoring: simulate, acquire, analyse",
    after_help = exit_code::HELP
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The whole chain on the built-in simulator: ten crossings, damping 2 % then 5 %.
    Demo(cmd::demo::DemoArgs),
    /// Print the bridge's first natural frequencies.
    Modal(cmd::modal::ModalArgs),
    /// Simulate one crossing with the built-in vehicle-bridge interaction model.
    Simulate(cmd::simulate::SimulateArgs),
    /// Run the acquisition daemon: frames in, iceoryx2 streams and MCAP recordings out.
    Acquire(cmd::acquire::AcquireArgs),
    /// Turn a truncated MCAP recording into a valid one.
    Recover(cmd::recover::RecoverArgs),
    /// Run the live processor: crossings from the iceoryx2 streams to reports, store, alarms.
    Process(cmd::process::ProcessArgs),
    /// Analyse MCAP recordings offline: one report per crossing.
    Analyze(cmd::analyze::AnalyzeArgs),
    /// Replay MCAP recordings into a live processor (--to ipc).
    Replay(cmd::replay::ReplayArgs),
    /// A bridge's crossing history from the results store, with trend and PSD plots.
    Report(cmd::report::ReportArgs),
    /// Is the trailer working? Nodes, GNSS, speed, CAN bus, recording, processor, live.
    Status(cmd::status::StatusArgs),
    /// Send the stored crossing reports to the fleet's NATS JetStream (store and forward).
    #[cfg(feature = "uplink")]
    Uplink(cmd::uplink::UplinkArgs),
    /// The back office: ingest workers (JetStream to PostgreSQL) and the fleet's status.
    #[cfg(feature = "fleet")]
    Fleet(cmd::fleet::FleetArgs),
    /// Run a simulation study and write its figures and report.
    #[cfg(feature = "studies")]
    Study(driveby_study::StudyArgs),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version are not errors; everything else clap reports is usage.
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() {
                Code::Usage.status()
            } else {
                Code::Ok.status()
            });
        }
    };
    let result = match cli.command {
        Command::Demo(args) => cmd::demo::run(&args),
        Command::Modal(args) => cmd::modal::run(&args),
        Command::Simulate(args) => cmd::simulate::run(&args),
        Command::Acquire(args) => cmd::acquire::run(&args),
        Command::Recover(args) => cmd::recover::run(&args),
        Command::Process(args) => cmd::process::run(&args),
        Command::Analyze(args) => cmd::analyze::run(&args),
        Command::Replay(args) => cmd::replay::run(&args),
        Command::Report(args) => cmd::report::run(&args),
        Command::Status(args) => cmd::status::run(&args),
        #[cfg(feature = "uplink")]
        Command::Uplink(args) => cmd::uplink::run(&args),
        #[cfg(feature = "fleet")]
        Command::Fleet(args) => cmd::fleet::run(&args),
        #[cfg(feature = "studies")]
        Command::Study(args) => driveby_study::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            let code = exit_code::classify(&err);
            if code != Code::BrokenPipe {
                errln!("error: {}", exit_code::one_line(&err));
            }
            ExitCode::from(code.status())
        }
    }
}
