//! libFuzzer target `recover`: see `driveby_fuzz::recover_file`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| driveby_fuzz::recover_file(data));
