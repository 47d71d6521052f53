//! The `mechgen` command-line tool.
fn main() {}
