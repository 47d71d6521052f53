//! `--mech FILE.mech` on `simulate`, `sweep`, `montecarlo` and `bench`: a copy of a shipped model's
//! declaration, written by the test, is built into a loadable solver and runs through the same code
//! as the registered model, with the same files bit for bit; `--initial` sets the start state; a
//! second build of a declaration runs no cargo; bad declarations and names are one line, exit 2.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::SystemTime;

/// The cache shared by the tests that build solvers (the runtime compiles once per test run).
fn cache() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("mechgen-cache")
}

fn mechgen(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mechgen"))
        .env("MECHGEN_CACHE", cache())
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// Runs a command that must succeed quietly (no progress off a terminal) and returns its stdout.
fn ok(dir: &Path, args: &[&str]) -> String {
    let o = mechgen(dir, args);
    assert!(o.status.success(), "mechgen {args:?} failed: {}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(String::from_utf8_lossy(&o.stderr), "", "mechgen {args:?} wrote to stderr");
    String::from_utf8(o.stdout).unwrap()
}

/// Runs a command that must fail with exit status 2 and one line on stderr containing `needle`.
fn fails(dir: &Path, args: &[&str], needle: &str) {
    let o = mechgen(dir, args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "mechgen {args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "mechgen {args:?}: {err}");
    assert!(err.starts_with("error: ") && err.contains(needle), "mechgen {args:?}: {err}");
}

/// A directory with `paper.mech`, a verbatim copy of the shipped paper model's declaration.
fn workdir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("paper.mech"), include_str!("../generated/models/mcpherson_paper.mech")).unwrap();
    dir
}

fn read(path: PathBuf) -> Vec<u8> {
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Runs `args` once with `--model mcpherson-paper` and once with `--mech paper.mech`, writing to
/// `<stem>-model.<ext>` and `<stem>-mech.<ext>`, and returns both files.
fn both(d: &Path, args: &[&str], file_args: &[(&str, &str)]) -> Vec<(Vec<u8>, Vec<u8>)> {
    let mut files = Vec::new();
    for (which, source) in [("model", ["--model", "mcpherson-paper"]), ("mech", ["--mech", "paper.mech"])] {
        let mut full: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        full.extend(source.iter().map(|s| s.to_string()));
        for (flag, name) in file_args {
            full.push(flag.to_string());
            full.push(format!("{which}-{name}"));
        }
        let refs: Vec<&str> = full.iter().map(String::as_str).collect();
        ok(d, &refs);
    }
    for (_, name) in file_args {
        files.push((read(d.join(format!("model-{name}"))), read(d.join(format!("mech-{name}")))));
    }
    files
}

#[test]
fn simulate_and_sweep_through_a_declaration_write_the_shipped_models_files_bit_for_bit() {
    let dir = workdir();
    let d = dir.path();
    // dopri5 (the default) with its step-size control, a summary and a changed parameter.
    let files = both(
        d,
        &["simulate", "--t-end", "17", "--param", "ks=30000"],
        &[("-o", "run.csv"), ("--summary", "summary.json")],
    );
    let (csv, summary) = (&files[0], &files[1]);
    assert!(csv.0.len() > 100_000);
    assert!(csv.0 == csv.1, "the CSV files differ");
    assert_eq!(without_timing(&summary.0), without_timing(&summary.1));
    // The fused RK4 step from a start state given by name.
    for (model, mech) in both(
        d,
        &["simulate", "--t-end", "3", "--dt", "0.001", "--initial", "zs=0.01,zu_dot=-0.2", "--initial", "zu=0.002"],
        &[("-o", "rk4.csv")],
    ) {
        assert!(model == mech, "the RK4 runs differ");
    }
    for (model, mech) in both(d, &["sweep", "--n", "51"], &[("-o", "sweep.csv")]) {
        assert_eq!(String::from_utf8(model).unwrap(), String::from_utf8(mech).unwrap());
    }
}

#[test]
fn the_start_state_is_the_one_given() {
    let dir = workdir();
    let d = dir.path();
    ok(
        d,
        &[
            "simulate",
            "--mech",
            "paper.mech",
            "--road",
            "flat",
            "--t-end",
            "0.01",
            "--dt",
            "0.001",
            "--initial",
            "zs=0.01,zu_dot=-0.2",
            "-o",
            "start.csv",
        ],
    );
    let text = String::from_utf8(read(d.join("start.csv"))).unwrap();
    let mut rows = text.lines();
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    let first: Vec<f64> = rows.next().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    let col = |name: &str| header.iter().position(|h| h.split(' ').next() == Some(name)).unwrap();
    assert_eq!(first[col("t")], 0.0);
    assert_eq!(first[col("zs")], 0.01);
    assert_eq!(first[col("zu")], 0.0);
    assert_eq!(first[col("zs_dot")], 0.0);
    assert_eq!(first[col("zu_dot")], -0.2);
    fails(
        d,
        &["simulate", "--mech", "paper.mech", "--initial", "zz=1", "-o", "x.csv"],
        "no coordinate or velocity `zz`",
    );
    fails(d, &["simulate", "--model", "mcpherson-paper", "--initial", "zs=a", "-o", "x.csv"], "`a` is not a number");
    fails(d, &["simulate", "--model", "mcpherson-paper", "--initial", "zs=1,zs=2", "-o", "x.csv"], "given twice");
    assert!(!d.join("x.csv").exists());
}

/// A summary without its wall time and throughput (the only numbers that differ between two runs).
fn without_timing(json: &[u8]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(json).unwrap();
    let map = v.as_object_mut().unwrap();
    assert!(map.remove("wall_time_s").is_some());
    map.remove("throughput");
    v
}

#[test]
fn a_monte_carlo_study_of_a_declaration_is_the_shipped_models_in_every_lane_width() {
    let dir = workdir();
    let d = dir.path();
    let mut csvs = Vec::new();
    for lanes in ["1", "4", "8"] {
        let files = both(
            d,
            &[
                "montecarlo",
                "--samples",
                "13",
                "--t-end",
                "1.5",
                "--seed",
                "7",
                "--threads",
                "2",
                "--lanes",
                lanes,
                "--vary",
                "ks=normal(38404,5%)",
                "ms=uniform(400,480)",
            ],
            &[("-o", "mc.json"), ("--csv", "mc.csv")],
        );
        let (json, csv) = (&files[0], &files[1]);
        assert_eq!(without_timing(&json.0), without_timing(&json.1), "{lanes} lanes");
        assert!(csv.0 == csv.1, "{lanes} lanes: the CSV files differ");
        csvs.push(csv.1.clone());
    }
    // 13 samples fill no whole vector of 8: the padded lanes change nothing either.
    assert!(csvs[0] == csvs[1] && csvs[0] == csvs[2], "the lane widths differ");
    assert_eq!(String::from_utf8_lossy(&csvs[0]).lines().count(), 14);

    // A start state given by name: recorded in the summary, the same through both, and not at rest.
    let files = both(
        d,
        &[
            "montecarlo",
            "--samples",
            "5",
            "--t-end",
            "1",
            "--initial",
            "zs=0.02,zu_dot=0.1",
            "--metrics",
            "suspension_travel_max",
        ],
        &[("-o", "start.json")],
    );
    let (model, mech) = (without_timing(&files[0].0), without_timing(&files[0].1));
    assert_eq!(model, mech);
    assert_eq!(model["initial"], serde_json::json!({"zs": 0.02, "zu_dot": 0.1}));
    ok(
        d,
        &[
            "montecarlo",
            "--model",
            "mcpherson-paper",
            "--samples",
            "5",
            "--t-end",
            "1",
            "--metrics",
            "suspension_travel_max",
            "-o",
            "rest.json",
        ],
    );
    let rest = without_timing(&read(d.join("rest.json")));
    assert!(rest.get("initial").is_none());
    let travel = |v: &serde_json::Value| v["metrics"]["suspension_travel_max"]["max"].as_f64().unwrap();
    assert!(travel(&model) > travel(&rest) + 0.005, "{} vs {}", travel(&model), travel(&rest));
    fails(d, &["montecarlo", "--mech", "paper.mech", "--samples", "2", "--initial", "q=1", "-o", "x.json"], "`q`");
}

#[test]
fn bench_measures_a_declaration_as_it_measures_a_shipped_model() {
    let dir = workdir();
    let d = dir.path();
    let mech: serde_json::Value =
        serde_json::from_str(&ok(d, &["bench", "--mech", "paper.mech", "--quick", "--json"])).unwrap();
    let model: serde_json::Value =
        serde_json::from_str(&ok(d, &["bench", "--model", "mcpherson-paper", "--quick", "--json"])).unwrap();
    let keys = |v: &serde_json::Value| v.as_object().unwrap().keys().cloned().collect::<Vec<_>>();
    assert_eq!(keys(&mech), keys(&model));
    for key in ["rhs_ns", "rhs_bare_ns", "rk4_step_ns", "batch_sample_steps_per_s_1t"] {
        let v = mech[key].as_f64().unwrap_or_else(|| panic!("{key}: {}", mech[key]));
        assert!(v.is_finite() && v > 0.0, "{key} = {v}");
    }
}

fn modified(path: &Path) -> SystemTime {
    std::fs::metadata(path).and_then(|m| m.modified()).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn a_second_build_of_a_declaration_runs_no_cargo_and_writes_the_same_files() {
    let dir = workdir();
    let d = dir.path();
    let first = ok(d, &["build", "--mech", "paper.mech", "-o", "one"]);
    assert!(first.starts_with("mcpherson-paper: 2 coordinate(s), 1 input(s), 5 output(s), 9 parameter(s);"), "{first}");
    // The cache entry: its library and cargo's log are only written by a build that runs cargo.
    let entry = std::fs::read_dir(cache().join("solvers"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .find(|p| std::fs::read(p.join("declaration.mech")).is_ok_and(|t| t == read(d.join("paper.mech"))))
        .expect("a cache entry holds the declaration");
    let (library, log) = (entry.join("libmcpherson_paper.so"), entry.join("build.log"));
    let before = (modified(&library), modified(&log));
    let second = ok(d, &["build", "--mech", "paper.mech", "-o", "two"]);
    assert!(second.contains("; from the cache;"), "{second}");
    assert_eq!((modified(&library), modified(&log)), before);
    for name in ["libmcpherson_paper.so", "mcpherson_paper.h"] {
        assert!(read(d.join("one").join(name)) == read(d.join("two").join(name)), "{name} differs");
    }
    let header = String::from_utf8(read(d.join("two/mcpherson_paper.h"))).unwrap();
    assert!(header.contains("#define MECHGEN_PARAM_ks 2\n") && header.contains("int32_t mechgen_step_rk4("));
}

#[test]
fn bad_declarations_and_sources_are_one_line_and_exit_2() {
    let dir = workdir();
    let d = dir.path();
    std::fs::write(d.join("bad.mech"), "model broken \"broken\";\ncoordinates x;\nkinetic = 1/2 * m * x_dot^2\n")
        .unwrap();
    fails(d, &["build", "--mech", "bad.mech", "-o", "out"], "bad.mech");
    assert!(!d.join("out").exists(), "a failed build leaves no directory");
    fails(d, &["simulate", "--mech", "bad.mech", "-o", "x.csv"], "bad.mech");
    fails(d, &["sweep", "--mech", "missing.mech", "-o", "x.csv"], "missing.mech");
    fails(
        d,
        &["montecarlo", "--mech", "paper.mech", "--model", "mcpherson-paper", "--samples", "2", "-o", "x.json"],
        "cannot be used with",
    );
    fails(d, &["bench", "--quick"], "--model");
    fails(d, &["build", "--model", "quarter-car-linear", "-o", "out"], "written by hand");
    fails(d, &["build", "--model", "nope", "-o", "out"], "unknown model `nope`");
    assert!(!d.join("x.csv").exists() && !d.join("x.json").exists() && !d.join("out").exists());
}
