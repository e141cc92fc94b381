//! One module per subcommand.

pub mod modal;
pub mod simulate;
