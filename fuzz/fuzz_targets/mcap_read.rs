//! libFuzzer target `mcap_read`: see `driveby_fuzz::mcap_read`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| driveby_fuzz::mcap_read(data));
