//! libFuzzer target `crossing_report`: see `driveby_fuzz::crossing_report`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| driveby_fuzz::crossing_report(data));
