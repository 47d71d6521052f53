//! libFuzzer target: [`mechgen_fuzz::road_spec`] on every input.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| mechgen_fuzz::road_spec(data));
