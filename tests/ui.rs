//! Compile-fail cases of `mechgen::mechanism!`: each file in tests/ui/ makes one mistake a user makes,
//! and its `.stderr` records the error pointing at the user's tokens.

#[test]
fn ui() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
}
