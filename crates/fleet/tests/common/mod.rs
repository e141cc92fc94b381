//! The fleet tests' real servers (3-node NATS JetStream cluster, throwaway PostgreSQL) and
//! report helpers, kept in the shared test-support crate; `mod common;` in a test file brings
//! them in by their old names.
#![allow(unused_imports)]

pub use driveby_testkit::fleet::*;
