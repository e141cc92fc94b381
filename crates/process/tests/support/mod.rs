//! Test support: the crate's `testing` module (simulated streams, MCAP writer, iceoryx2
//! stand-in publisher), enabled for tests through the crate's dev-dependency on itself.

#![allow(unused_imports)]

pub use driveby_process::testing::*;
