//! Repository rules, checked as ordinary tests (rust-analyzer's tidy): in the symbolic core the data
//! flows one way through the pipeline (front → mechanics → lower → emit) and the derivation knows no
//! syntax; in the core and the runtime every module says what it is for and rooms stay small.

use std::path::{Path, PathBuf};

/// The pipeline stages in order, with the foundation modules every stage may use.
const STAGES: [&str; 4] = ["front", "mechanics", "lower", "emit"];

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("readable source directory") {
        let path = entry.expect("directory entry").path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The sources of the symbolic core (`codegen/src`) or the runtime (`runtime/src`), by path relative to it.
fn sources_of(krate: &str) -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(krate).join("src");
    let mut files = Vec::new();
    sources(&root, &mut files);
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let rel = p.strip_prefix(&root).expect("under src").to_string_lossy().replace('\\', "/");
            (rel, std::fs::read_to_string(&p).expect("readable source"))
        })
        .collect()
}

/// The stage a source file belongs to (`front/parse.rs` → `front`), if any.
fn stage_of(rel: &str) -> Option<usize> {
    let top = rel.split('/').next().unwrap_or(rel).trim_end_matches(".rs");
    STAGES.iter().position(|s| *s == top)
}

/// The crate modules a file's code names (`crate::lower::...`, `use crate::{emit, ...}`).
fn crate_paths(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(i) = rest.find("crate::") {
            rest = &rest[i + "crate::".len()..];
            let name: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
            out.push(name);
        }
    }
    out
}

#[test]
fn no_stage_imports_a_later_stage() {
    let mut violations = Vec::new();
    for (rel, text) in sources_of("codegen") {
        let Some(stage) = stage_of(&rel) else { continue };
        for module in crate_paths(&text) {
            if let Some(other) = STAGES.iter().position(|s| *s == module)
                && other > stage
            {
                violations.push(format!("{rel} ({}) names crate::{module} ({})", STAGES[stage], STAGES[other]));
            }
            if module == "pipeline" {
                violations.push(format!("{rel} names the pipeline, which only the crate root may use"));
            }
        }
    }
    assert!(violations.is_empty(), "the pipeline turns back:\n{}", violations.join("\n"));
}

#[test]
fn derivation_and_lowering_know_no_syntax() {
    let mut violations = Vec::new();
    for (rel, text) in sources_of("codegen") {
        let Some(stage) = stage_of(&rel) else { continue };
        if !matches!(STAGES[stage], "mechanics" | "lower") {
            continue;
        }
        for needle in ["syn::", "proc_macro2", "quote!"] {
            if text.lines().any(|l| l.split("//").next().unwrap_or("").contains(needle)) {
                violations.push(format!("{rel} uses {needle}"));
            }
        }
    }
    assert!(violations.is_empty(), "syntax below the front end:\n{}", violations.join("\n"));
}

#[test]
fn every_module_says_what_it_is_for() {
    for krate in ["codegen", "runtime", "fmi"] {
        let missing: Vec<String> =
            sources_of(krate).into_iter().filter(|(_, t)| !t.starts_with("//!")).map(|(rel, _)| rel).collect();
        assert!(missing.is_empty(), "{krate}: files without a `//!` module doc: {missing:?}");
    }
}

/// Lengths of the functions of a file: `(name, first line, lines)`, by brace matching from each `fn`.
fn function_lengths(text: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let code = line.trim_start();
        if code.starts_with("//") {
            continue;
        }
        let Some(at) = code.find("fn ") else { continue };
        let before = &code[..at];
        if !before.split_whitespace().all(|w| matches!(w, "pub" | "pub(crate)" | "pub(super)" | "const" | "unsafe")) {
            continue;
        }
        let name: String = code[at + 3..].chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
        let (mut depth, mut started) = (0i64, false);
        for (j, l) in lines.iter().enumerate().skip(i) {
            for ch in l.chars() {
                match ch {
                    '{' => {
                        depth += 1;
                        started = true;
                    }
                    '}' => depth -= 1,
                    _ => {}
                }
            }
            if !started && l.trim_end().ends_with(';') {
                break;
            }
            if started && depth == 0 {
                out.push((name.clone(), i + 1, j - i + 1));
                break;
            }
        }
    }
    out
}

#[test]
fn rooms_stay_small() {
    let mut violations = Vec::new();
    for (rel, text) in sources_of("codegen").into_iter().chain(sources_of("runtime")).chain(sources_of("fmi")) {
        let n = text.lines().count();
        if n > 700 {
            violations.push(format!("{rel}: {n} lines (at most 700)"));
        }
        for (name, line, len) in function_lengths(&text) {
            if len > 150 {
                violations.push(format!("{rel}:{line}: fn {name} has {len} lines (at most 150)"));
            }
        }
    }
    assert!(violations.is_empty(), "rooms with two purposes?\n{}", violations.join("\n"));
}

#[test]
fn the_function_length_check_measures_functions() {
    let text = "//! x\nfn a() {\n    let x = 1;\n}\npub(crate) fn b(x: u8) -> u8 {\n    x\n}\n";
    assert_eq!(function_lengths(text), vec![("a".to_string(), 2, 3), ("b".to_string(), 5, 3)]);
}
