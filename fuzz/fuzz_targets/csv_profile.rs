//! libFuzzer target: [`mechgen_fuzz::csv_profile`] on every input.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| mechgen_fuzz::csv_profile(data));
