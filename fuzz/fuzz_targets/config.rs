//! libFuzzer target `config`: see `driveby_fuzz::config`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| driveby_fuzz::config(data));
