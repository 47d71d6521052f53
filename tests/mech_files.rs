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

/// `eval` through the generated solver and through the interpreter of the declaration agree exactly,
/// and both reproduce the independent reference states.
#[test]
fn eval_of_the_shipped_model_and_of_its_declaration_agree_with_the_reference() {
    let dir = tempfile::tempdir().unwrap();
    let reference = std::fs::read_to_string("tests/data/reference_states.csv").unwrap();
    let mut states = String::from("zu,zs,zs_dot,zu_dot,zr,zr_dot\n"); // any column order
    let mut expected: Vec<Vec<f64>> = Vec::new();
    for line in reference.lines().skip(1).filter(|l| l.starts_with("mcpherson-paper,")) {
        let v: Vec<f64> = line.split(',').skip(1).map(|x| x.parse().unwrap()).collect();
        states.push_str(&format!("{},{},{},{},{},{}\n", v[1], v[0], v[2], v[3], v[4], v[5]));
        expected.push(v);
    }
    let input = dir.path().join("states.csv");
    std::fs::write(&input, states).unwrap();
    let mut outputs = Vec::new();
    for source in [["--model", "mcpherson-paper"], ["--mech", "generated/models/mcpherson_paper.mech"]] {
        let out = dir.path().join("out.csv");
        let status = Command::new(env!("CARGO_BIN_EXE_mechgen"))
            .args(["eval", source[0], source[1], "--states", input.to_str().unwrap(), "-o", out.to_str().unwrap()])
            .status()
            .unwrap();
        assert!(status.success());
        outputs.push(std::fs::read_to_string(&out).unwrap());
    }
    assert_eq!(outputs[0], outputs[1], "generated and interpreted eval differ");
    let mut lines = outputs[0].lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    for (line, want) in lines.zip(&expected) {
        let numbers = line.strip_suffix(",ok").expect("every reference state is ok");
        let v: Vec<f64> = numbers.split(',').map(|x| x.parse().unwrap()).collect();
        let columns = [
            ("zs_ddot [m/s^2]", 6),
            ("zu_ddot [m/s^2]", 7),
            ("yc [m]", 8),
            ("beta [rad]", 9),
            ("theta [rad]", 10),
            ("l [m]", 11),
            ("ytl [m]", 12),
        ];
        for (name, k) in columns {
            let (a, b) = (v[col(name)], want[k]);
            assert!((a - b).abs() <= 1e-9 * b.abs() || (a - b).abs() <= 1e-12, "{name}: {a} vs {b}");
        }
    }
}
