//! libFuzzer target `analyze_feed`: see `driveby_fuzz::analyze_feed`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| driveby_fuzz::analyze_feed(data));
