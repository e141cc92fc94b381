//! `driveby`: the one user-facing command of the drive-by bridge monitoring system.

mod bridge_args;
mod cmd;
mod crossing_csv;
mod study;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "driveby",
    version,
    about = "Drive-by bridge monitoring: simulate, acquire, analyse"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the bridge's first natural frequencies.
    Modal(cmd::modal::ModalArgs),
    /// Simulate one crossing with the built-in vehicle-bridge interaction model.
    Simulate(cmd::simulate::SimulateArgs),
    /// Run a simulation study and write its figures and report.
    Study(study::StudyArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Modal(args) => cmd::modal::run(&args),
        Command::Simulate(args) => cmd::simulate::run(&args),
        Command::Study(args) => study::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
