//! One module per subcommand.

pub mod acquire;
pub mod analyze;
pub mod demo;
#[cfg(feature = "fleet")]
pub mod fleet;
#[cfg(all(feature = "fleet", feature = "studies"))]
pub mod fleet_simulate;
pub mod input_check;
pub mod modal;
pub mod process;
pub mod recover;
pub mod replay;
pub mod report;
#[cfg(feature = "plots")]
pub mod report_plots;
pub mod sim_out;
pub mod simulate;
pub mod status;
#[cfg(feature = "uplink")]
pub mod uplink;
