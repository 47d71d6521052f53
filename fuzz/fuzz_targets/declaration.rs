//! libFuzzer target: [`mechgen_fuzz::declaration`] on every input.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| mechgen_fuzz::declaration(data));
