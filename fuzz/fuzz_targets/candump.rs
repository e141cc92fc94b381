//! libFuzzer target `candump`: see `driveby_fuzz::candump`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| driveby_fuzz::candump(data));
