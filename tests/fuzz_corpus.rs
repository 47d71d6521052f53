//! The fuzz targets' bodies on stable, as part of `cargo test`: every checked-in corpus input of each
//! target (`fuzz/corpus/<target>/`, which holds the seeds and every crash the campaigns found), then
//! random mutations of them. The bodies are the libFuzzer targets' own (`fuzz/src/lib.rs`, included
//! here as a module), so a regression that the corpus or a nearby input reaches fails here too, without
//! a nightly toolchain. With `MECHGEN_FUZZ_SECONDS=30` (as `.ci/run` sets) each target's mutations run
//! for that long; `cargo +nightly fuzz run TARGET` explores much further (see `fuzz/README.md`).

#[path = "../fuzz/src/lib.rs"]
mod bodies;

use std::path::Path;
use std::time::Instant;

use proptest::prelude::*;
use proptest::test_runner::{TestError, TestRunner};

/// The corpus of a target, sorted by file name, as (name, bytes).
fn corpus(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus").join(target);
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("corpus {}: {e}", dir.display()))
        .map(|entry| {
            let path = entry.expect("directory entry").path();
            let name = path.file_name().expect("a file name").to_string_lossy().into_owned();
            (name, std::fs::read(&path).expect("readable corpus file"))
        })
        .collect();
    files.sort();
    assert!(files.len() >= 10, "corpus {} has only {} inputs", dir.display(), files.len());
    files
}

/// One edit of an input, in the spirit of libFuzzer's mutators.
#[derive(Clone, Debug)]
enum Mutation {
    /// Overwrite the byte at a position (taken modulo the length) with another.
    Set(usize, u8),
    /// Insert a byte at a position.
    Insert(usize, u8),
    /// Remove up to `len` bytes from a position.
    Remove(usize, usize),
    /// Copy up to `len` bytes from one position to another (inserting them).
    Duplicate(usize, usize, usize),
    /// Insert one of the target's tokens at a position.
    Token(usize, usize),
    /// Insert up to `len` bytes of another corpus input (by index) at a position.
    Splice(usize, usize, usize, usize),
}

/// Bytes the mutations favour: digits, signs and punctuation of the grammars, then anything.
fn byte() -> impl Strategy<Value = u8> {
    prop_oneof![
        3 => prop::sample::select(b"0123456789.-+eE,:;=()[]^*/_ \n\"#".to_vec()),
        1 => any::<u8>(),
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let at = any::<usize>();
    prop_oneof![
        (at, byte()).prop_map(|(i, b)| Mutation::Set(i, b)),
        (at, byte()).prop_map(|(i, b)| Mutation::Insert(i, b)),
        (at, 1..16usize).prop_map(|(i, n)| Mutation::Remove(i, n)),
        (at, at, 1..32usize).prop_map(|(i, j, n)| Mutation::Duplicate(i, j, n)),
        (at, any::<usize>()).prop_map(|(i, k)| Mutation::Token(i, k)),
        (at, any::<usize>(), at, 1..64usize).prop_map(|(i, k, j, n)| Mutation::Splice(i, k, j, n)),
    ]
}

/// `input` after the edits; `tokens` and `others` are the target's tokens and corpus.
fn mutate(input: &[u8], edits: &[Mutation], tokens: &[&str], others: &[(String, Vec<u8>)]) -> Vec<u8> {
    let mut v = input.to_vec();
    let pos = |i: usize, len: usize| if len == 0 { 0 } else { i % (len + 1) };
    for edit in edits {
        match *edit {
            Mutation::Set(i, b) if !v.is_empty() => {
                let i = i % v.len();
                v[i] = b;
            }
            Mutation::Set(..) => v.push(b'0'),
            Mutation::Insert(i, b) => v.insert(pos(i, v.len()), b),
            Mutation::Remove(i, n) => {
                let i = pos(i, v.len());
                v.drain(i..(i + n).min(v.len()));
            }
            Mutation::Duplicate(from, to, n) => {
                let from = pos(from, v.len());
                let piece = v[from..(from + n).min(v.len())].to_vec();
                let to = pos(to, v.len());
                v.splice(to..to, piece);
            }
            Mutation::Token(i, k) => {
                let token = tokens[k % tokens.len()].as_bytes();
                let i = pos(i, v.len());
                v.splice(i..i, token.iter().copied());
            }
            Mutation::Splice(i, k, from, n) => {
                let other = &others[k % others.len()].1;
                let from = pos(from, other.len());
                let piece = &other[from..(from + n).min(other.len())];
                let i = pos(i, v.len());
                v.splice(i..i, piece.iter().copied());
            }
        }
    }
    v
}

#[rustfmt::skip]
const DECLARATION_TOKENS: &[&str] = &[
    "model m;", "coordinates ", "inputs ", "parameter ", "constant ", "dependent ", "constraint ",
    "kinetic = ", "potential = ", "dissipation = ", "force ", "option ", "output ", "domain ", "let ", " in ",
    "..", "_dot", "_ddot", "sin(", "cos(", "sqrt(", "atan2(", "exp(", "ln(", "pi", "inf", "^2", "1/2*", "-",
    "0.4279", "\"kg\"", ";", "(", ")",
];

#[rustfmt::skip]
const ROAD_TOKENS: &[&str] = &[
    "paper", "flat", "const:h=", "step:", "step5:", "pulse:", "square:", "sine:", "bump:", "pothole:", "iso8608:",
    "t0=", "t1=", "h=", "h0=", "h1=", "amp=", "period=", "delay=", "duty=", "freq=", "phase=", "length=",
    "depth=", "speed=", "seed=", "nmin=", "nmax=", "w=", "C,", "+", ",", "1e308", "-0", "nan", "inf", "5e-324",
];

#[rustfmt::skip]
const CSV_TOKENS: &[&str] = &["\n", "\r\n", ",", "#", "\"", "t,z\n", "1e308", "-1e308", "5e-324", "nan", "inf", "0.5"];

/// Runs `body` on every corpus input, naming the one that fails.
fn every_input(target: &str, body: fn(&[u8])) {
    for (name, input) in corpus(target) {
        if std::panic::catch_unwind(|| body(&input)).is_err() {
            panic!("fuzz/corpus/{target}/{name} fails the {target} target");
        }
    }
}

#[test]
fn declaration_corpus() {
    every_input("declaration", bodies::declaration);
}

#[test]
fn road_spec_corpus() {
    every_input("road_spec", bodies::road_spec);
}

#[test]
fn csv_profile_corpus() {
    every_input("csv_profile", bodies::csv_profile);
}

/// Mutations of a target's corpus: the strategy picks an input and up to `edits` edits of it.
fn mutated(target: &str, tokens: &'static [&'static str], edits: usize) -> impl Strategy<Value = Vec<u8>> {
    let files = corpus(target);
    (0..files.len(), prop::collection::vec(mutation(), 1..=edits))
        .prop_map(move |(k, e)| mutate(&files[k].1, &e, tokens, &files))
}

/// Runs `body` on `cases` inputs drawn from `strategy` or, when `MECHGEN_FUZZ_SECONDS` is set (as
/// `.ci/run` does), on batches of them until that many seconds have passed. A failing input is shrunk
/// and printed, to be added to the target's corpus once fixed.
fn run(target: &str, strategy: impl Strategy<Value = Vec<u8>>, cases: u32, body: fn(&[u8])) {
    let seconds = std::env::var("MECHGEN_FUZZ_SECONDS")
        .ok()
        .map(|s| s.parse::<f64>().unwrap_or_else(|_| panic!("MECHGEN_FUZZ_SECONDS={s} is not a number of seconds")));
    let start = Instant::now();
    let mut inputs = 0u64;
    loop {
        let config = ProptestConfig { cases, failure_persistence: None, ..ProptestConfig::default() };
        let mut runner = TestRunner::new(config);
        match runner.run(&strategy, |input| {
            body(&input);
            Ok(())
        }) {
            Ok(()) => inputs += u64::from(cases),
            Err(TestError::Fail(reason, input)) => panic!(
                "the {target} target fails on {:?} ({reason}); once fixed, add the input to fuzz/corpus/{target}/",
                String::from_utf8_lossy(&input)
            ),
            Err(e) => panic!("the {target} target: {e}"),
        }
        if seconds.is_none_or(|s| start.elapsed().as_secs_f64() >= s) {
            break;
        }
    }
    eprintln!("{target}: {inputs} inputs in {:.1} s", start.elapsed().as_secs_f64());
}

// A declaration that still compiles costs tens of milliseconds (a certified pose more), so fewer cases.
#[test]
fn declaration_mutations() {
    run("declaration", mutated("declaration", DECLARATION_TOKENS, 6), 96, bodies::declaration);
}

#[test]
fn road_spec_mutations() {
    run("road_spec", mutated("road_spec", ROAD_TOKENS, 8), 1024, bodies::road_spec);
}

#[test]
fn csv_profile_mutations() {
    run("csv_profile", mutated("csv_profile", CSV_TOKENS, 8), 1024, bodies::csv_profile);
}

#[test]
fn random_bytes() {
    fn all(input: &[u8]) {
        bodies::road_spec(input);
        bodies::csv_profile(input);
        bodies::declaration(input);
    }
    run("any", prop::collection::vec(any::<u8>(), 0..256), 1024, all);
}
