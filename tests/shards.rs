//! A Monte-Carlo study run as N shard processes of the `mechgen` binary and merged is the single run of
//! the same study: the summary (but for the record of how it ran), the per-sample CSV and the PNG
//! histograms byte for byte. Merges of parts that are not one whole study are refused in one line with
//! exit status 2, and nothing is written.

use std::fs;
use std::path::Path;
use std::process::{Command, Output};

fn mechgen(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mechgen")).args(args).current_dir(dir).output().expect("the binary runs")
}

fn ok(dir: &Path, args: &[&str]) -> String {
    let o = mechgen(dir, args);
    assert!(o.status.success(), "mechgen {args:?} failed: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Asserts exit status 2, one `error: ` line containing `needle`, and that no `-o` output appeared.
fn refused(dir: &Path, args: &[&str], needle: &str) {
    let o = mechgen(dir, args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "mechgen {args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "not one line: {err:?}");
    assert!(err.starts_with("error: ") && err.contains(needle), "`{needle}` not in {err:?}");
    assert!(!dir.join("merged.json").exists(), "an output was written");
}

/// The study: a class C road per sample and two varied parameters, short runs.
const STUDY: &[&str] = &[
    "montecarlo",
    "--model",
    "quarter-car-linear",
    "--samples",
    "203",
    "--seed",
    "11",
    "--t-end",
    "1.5",
    "--warmup",
    "0.5",
    "--vary",
    "ks=normal(30000,8%)",
    "ms=uniform(380,440)",
    "--param",
    "ct=150",
];

fn study(extra: &[&str]) -> Vec<String> {
    STUDY.iter().chain(extra).map(|s| s.to_string()).collect()
}

fn run(dir: &Path, args: &[String]) -> String {
    ok(dir, &args.iter().map(String::as_str).collect::<Vec<_>>())
}

/// The summary with the numbers that record how the study ran (its time and throughput) blanked.
fn without_timing(summary: &str) -> String {
    summary
        .lines()
        .map(|l| {
            let key = l.trim_start().split(':').next().unwrap_or("");
            if ["\"wall_time_s\"", "\"samples_per_s\"", "\"sample_steps_per_s\""].contains(&key) {
                format!("{key}: (timing)")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn shards_run_as_separate_processes_merge_into_the_single_run_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    run(d, &study(&["--threads", "2", "-o", "single.json", "--csv", "single.csv", "--plot", "single.png"]));
    // Four shards of uneven size (203 = 50 + 51 + 51 + 51), each a process of its own, some in other
    // lanes than the single run (the summary records the widest).
    let mut parts = Vec::new();
    for (i, lanes) in [(0, "1"), (1, "4"), (2, "4"), (3, "1")] {
        let part = format!("part{i}.json");
        let line = run(d, &study(&["--shard", &format!("{i}/4"), "--lanes", lanes, "--threads", "2", "-o", &part]));
        assert!(line.contains(&format!("shard {i}/4")), "{line}");
        parts.push(part);
    }
    // The parts in another order than the shards'.
    let mut merge = vec!["merge", &parts[2], &parts[0], &parts[3], &parts[1]];
    merge.extend(["-o", "merged.json", "--csv", "merged.csv", "--plot", "merged.png"]);
    let line = ok(d, &merge);
    assert!(line.contains("merged 4 parts of 203 samples"), "{line}");

    let read = |f: &str| fs::read(d.join(f)).unwrap();
    let (single, merged) = (read("single.json"), read("merged.json"));
    let (single, merged) = (String::from_utf8(single).unwrap(), String::from_utf8(merged).unwrap());
    assert_eq!(without_timing(&single), without_timing(&merged));
    assert_eq!(read("single.csv"), read("merged.csv"), "the per-sample CSVs differ");
    assert_eq!(read("single.png"), read("merged.png"), "the histograms differ");

    // What the CSV holds is the study: 203 rows numbered 0..203 with the varied parameters in range.
    let csv = String::from_utf8(read("merged.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 203);
    for (i, row) in rows.iter().enumerate() {
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells[0], i.to_string());
        let ms: f64 = cells[2].parse().unwrap();
        assert!((380.0..=440.0).contains(&ms), "row {i}: ms = {ms}");
        assert!(row.ends_with(",ok,"), "row {i} failed: {row}");
    }
    // The merged summary's time is the parts' compute time: positive.
    let s: serde_json::Value = serde_json::from_str(&merged).unwrap();
    assert!(s["wall_time_s"].as_f64().unwrap() > 0.0);
    assert_eq!(s["samples"], 203);
}

#[test]
fn merges_of_parts_that_are_not_one_whole_study_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for i in 0..3 {
        run(d, &study(&["--shard", &format!("{i}/3"), "--threads", "1", "-o", &format!("p{i}.json")]));
    }
    let mut other = study(&["--shard", "1/3", "--threads", "1", "-o", "other1.json"]);
    other[6] = "12".into(); // --seed 12
    run(d, &other);
    let merge = |parts: &[&str]| {
        let mut args = vec!["merge"];
        args.extend(parts);
        args.extend(["-o", "merged.json", "--csv", "merged.csv"]);
        args.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let check = |parts: &[&str], needle: &str| {
        let args = merge(parts);
        refused(d, &args.iter().map(String::as_str).collect::<Vec<_>>(), needle);
        assert!(!d.join("merged.csv").exists());
    };
    check(&["p0.json", "p2.json"], "shard 1/3 of the study is missing");
    check(&["p0.json", "p1.json", "p1.json", "p2.json"], "shard 1/3 is given twice");
    check(&["p0.json", "other1.json", "p2.json"], "parts of different studies: they differ in seed (11 vs 12)");

    // A part of another split of the same study.
    run(d, &study(&["--shard", "0/2", "--threads", "1", "-o", "half0.json"]));
    check(&["p0.json", "half0.json", "p2.json"], "all parts must come from one split");

    // A truncated part, a file that is not a part, and a part whose results were cut.
    let whole = fs::read_to_string(d.join("p1.json")).unwrap();
    fs::write(d.join("cut.json"), &whole[..whole.len() / 2]).unwrap();
    check(&["p0.json", "cut.json", "p2.json"], "cut.json: the part ends early");
    fs::write(d.join("junk.json"), "{\"format\": \"something else\"}").unwrap();
    check(&["p0.json", "junk.json", "p2.json"], "junk.json: not a mechgen montecarlo part");
    let mut part: serde_json::Value = serde_json::from_str(&whole).unwrap();
    part["results"].as_array_mut().unwrap().pop();
    fs::write(d.join("short.json"), part.to_string()).unwrap();
    check(&["p0.json", "short.json", "p2.json"], "short.json: shard 1/3 should hold 68 samples and holds 67");
    part["mechgen"] = "0.0.1".into();
    fs::write(d.join("old.json"), part.to_string()).unwrap();
    check(&["p0.json", "old.json", "p2.json"], "written by mechgen 0.0.1");

    // Shard specs and outputs of a shard.
    let bad_shard = study(&["--shard", "3/3", "-o", "x.json"]);
    let o = mechgen(d, &bad_shard.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is not a shard I/N"));
    let csv_shard = study(&["--shard", "0/3", "-o", "merged.json", "--csv", "x.csv"]);
    refused(d, &csv_shard.iter().map(String::as_str).collect::<Vec<_>>(), "are written by `mechgen merge`");

    // The good parts still merge (and were left untouched by the refusals).
    ok(d, &["merge", "p1.json", "p0.json", "p2.json", "-o", "merged.json"]);
}
