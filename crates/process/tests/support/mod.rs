//! Test support: the workspace's testkit (simulated streams, MCAP writer, iceoryx2 stand-in
//! publisher), a dev-dependency.

#![allow(unused_imports)]

pub mod clean_report;

pub use driveby_testkit::*;
