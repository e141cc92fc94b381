//! libFuzzer target `sample_messages`: see `driveby_fuzz::sample_messages`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| driveby_fuzz::sample_messages(data));
