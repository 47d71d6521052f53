//! The file door of the declaration language: every compile-fail case of tests/ui/, written as a
//! `.mech` file, makes `mechgen generate` fail with exit code 2 and one line naming the same error at
//! the same line and column (the macro body starts one line later in the `.rs` case).

use std::path::Path;
use std::process::Command;

fn body_of(case: &str) -> &str {
    let start = case.find("mechgen::mechanism! {\n").expect("a mechanism! call") + "mechgen::mechanism! {\n".len();
    let end = case.rfind("}\n\nfn main").expect("the end of the call");
    &case[start..end]
}

#[test]
fn every_ui_case_fails_the_same_way_through_the_file_door() {
    let dir = tempfile::tempdir().unwrap();
    let mut cases = 0;
    let mut entries: Vec<_> = std::fs::read_dir("tests/ui").unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for path in entries.iter().filter(|p| p.extension().is_some_and(|e| e == "rs")) {
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let case = std::fs::read_to_string(path).unwrap();
        let expected = std::fs::read_to_string(path.with_extension("stderr")).unwrap();
        // The first error of the .stderr: its message and its position in the .rs file.
        let message = expected.lines().next().unwrap().strip_prefix("error: ").unwrap().to_string();
        let at = expected.lines().nth(1).unwrap().trim().strip_prefix("--> ").unwrap().to_string();
        let mut pos = at.rsplitn(3, ':');
        let column: usize = pos.next().unwrap().parse().unwrap();
        let line: usize = pos.next().unwrap().parse().unwrap();
        let mech = dir.path().join(format!("{name}.mech"));
        std::fs::write(&mech, body_of(&case)).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_mechgen"))
            .args(["generate", mech.to_str().unwrap(), "-o", dir.path().join("out.rs").to_str().unwrap()])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{name}: one line expected, got {stderr}");
        let want = format!("{}:{}:{}: {message}", mech.display(), line - 1, column);
        assert!(stderr.starts_with(&format!("error: {want}")), "{name}: expected `{want}`, got `{stderr}`");
        assert!(!Path::new(&dir.path().join("out.rs")).exists(), "{name}: no output file on failure");
        cases += 1;
    }
    assert!(cases >= 12, "only {cases} cases");
}
