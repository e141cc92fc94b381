//! libFuzzer target `can_decode`: see `driveby_fuzz::can_decode`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| driveby_fuzz::can_decode(data));
