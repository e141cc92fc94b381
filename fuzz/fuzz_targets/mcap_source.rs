//! libFuzzer target `mcap_source`: see `driveby_fuzz::mcap_source`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| driveby_fuzz::mcap_source(data));
