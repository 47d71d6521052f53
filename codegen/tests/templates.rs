//! Geometry templates: the shipped library, templates of a used file and of the declaration itself,
//! and every way an instance can be wrong, each error at the user's statement with the template's line.

use std::path::Path;

use mechgen_codegen::{FileError, compile_file, generate_file};

const LIBRARY_MCPHERSON: &str = include_str!("../geometries/mcpherson.mech");

/// The nine parameters the suspension templates need.
const PARAMS: &str = r#"
parameter ms: "kg" = 439.4;
parameter mu: "kg" = 42.3;
parameter ks: "N/m" = 38404;
parameter bs: "N*s/m" = 3593.4;
parameter kt: "N/m" = 310000;
parameter ktl: "N/m" = 190000;
parameter bt: "N*s/m" = 3100;
parameter R: "m" = 0.3;
parameter IC: "kg*m^2" = 1.0;
"#;

const POINTS: &str =
    "Q = (0, 0), P = (0.2490, -0.0608), C = (0.4279, 0.0388), T = (0.2179, 0.3782), M = (0.2049, 0.5249)";

fn declaration(geometry: &str) -> String {
    format!("model t;\n{geometry}\n{PARAMS}")
}

fn first_error(text: &str, origin: &str) -> FileError {
    match compile_file(text, origin) {
        Ok(_) => panic!("expected an error for\n{text}"),
        Err(mut e) => e.remove(0),
    }
}

/// The 1-based line of the first line of `text` containing `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).expect(needle) + 1
}

#[test]
fn an_inline_template_and_a_used_file_expand_exactly_like_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let lib = declaration(&format!("geometry mcpherson({POINTS});"));
    let reference = generate_file(&lib, "t.mech", "test", "mechgen_runtime").unwrap();
    // The same template under another name, written in the declaration (after its use).
    let mine = LIBRARY_MCPHERSON.replace("template mcpherson(", "template mine(");
    let inline = format!("{}\n{mine}", declaration(&format!("geometry mine({POINTS});")));
    assert_eq!(generate_file(&inline, "t.mech", "test", "mechgen_runtime").unwrap(), reference);
    // ... and in a file next to the declaration.
    std::fs::write(dir.path().join("mine.mech"), &mine).unwrap();
    let used = format!("use \"mine.mech\";\n{}", declaration(&format!("geometry mine({POINTS});")));
    let origin = dir.path().join("t.mech");
    let text = generate_file(&used, origin.to_str().unwrap(), "test", "mechgen_runtime").unwrap();
    assert_eq!(text.lines().skip(1).collect::<Vec<_>>(), reference.lines().skip(1).collect::<Vec<_>>());
}

#[test]
fn scalar_arguments_have_defaults_and_can_be_given() {
    let travel = |geometry: &str| {
        let c = compile_file(&declaration(geometry), "t.mech").unwrap();
        let d = &c.mechanism.domains;
        assert_eq!(d.len(), 1);
        (d[0].lo, d[0].hi)
    };
    assert_eq!(travel(&format!("geometry mcpherson({POINTS});")), (-0.2, 0.2));
    assert_eq!(travel(&format!("geometry mcpherson({POINTS}, travel = 0.15);")), (-0.15, 0.15));
    // A domain of the declaration's own replaces the template's.
    let own = format!("geometry mcpherson({POINTS});\ndomain zu - zs in -0.1..0.1;");
    assert_eq!(travel(&own), (-0.1, 0.1));
}

#[test]
fn an_error_inside_a_used_template_names_the_instance_and_the_template_line() {
    let dir = tempfile::tempdir().unwrap();
    let broken = LIBRARY_MCPHERSON
        .replace("template mcpherson(", "template mine(")
        .replace("let Zt = zu - zr;", "let Zt = zu - zr_typo;");
    let template = dir.path().join("mine.mech");
    std::fs::write(&template, &broken).unwrap();
    let text = format!("use \"mine.mech\";\n{}", declaration(&format!("geometry mine({POINTS});")));
    let origin = dir.path().join("t.mech");
    let e = first_error(&text, origin.to_str().unwrap());
    assert_eq!((e.line, e.column), (line_of(&text, "geometry mine"), 1), "{e}");
    let at = format!("{}:{}:5", "mine.mech", line_of(&broken, "zr_typo"));
    assert!(e.message.contains("zr_typo"), "{e}");
    assert!(e.message.ends_with(&format!("(in template `mine`, {at})")), "{e}");

    // A syntax error inside the template is reported the same way.
    let broken = LIBRARY_MCPHERSON
        .replace("template mcpherson(", "template mine(")
        .replace("let Zt = zu - zr;", "let Zt = zu - - * zr;");
    std::fs::write(&template, &broken).unwrap();
    let e = first_error(&text, origin.to_str().unwrap());
    assert_eq!(e.line, line_of(&text, "geometry mine"), "{e}");
    assert!(e.message.ends_with(&format!("(in template `mine`, mine.mech:{}:5)", line_of(&broken, "- - *"))), "{e}");
}

#[test]
fn an_error_inside_an_inline_template_points_at_its_own_line() {
    let template = "template wheel(C: point) needs m {\n    coordinates z;\n    kinetic = 1/2*m*z_dot^2;\n    \
                    potential = 1/2*k*z^2;\n}\n";
    let text = format!("model t;\nparameter m: \"kg\" = 1;\ngeometry wheel(C = (0, 0));\n{template}");
    let e = first_error(&text, "t.mech");
    assert_eq!(e.line, line_of(&text, "potential"), "{e}");
    assert!(e.message.contains("`k`") && e.message.ends_with("(in geometry wheel)"), "{e}");
    // A statement without its `;`.
    let text = text.replace("coordinates z;", "coordinates z");
    let e = first_error(&text, "t.mech");
    assert_eq!(e.line, line_of(&text, "kinetic"), "{e}");
}

#[test]
fn instances_that_do_not_match_their_template_are_refused_at_the_geometry_statement() {
    let cases = [
        ("geometry macpherson(Q = (0, 0));", "unknown geometry `macpherson` (known: mcpherson, double_wishbone)"),
        (
            "geometry mcpherson(Q = (0, 0), P = (0.2490, -0.0608), C = (0.4279, 0.0388), T = (0.2179, 0.3782));",
            "geometry mcpherson needs hardpoint `M` (Q, P, C, T, M)",
        ),
        (&format!("geometry mcpherson({POINTS}, N = (1, 1));"), "unknown argument `N` of geometry mcpherson"),
        (&format!("geometry mcpherson({POINTS}, Q = (1, 1));"), "argument `Q` given twice"),
        (
            &format!("geometry mcpherson({POINTS}, travel = (1, 1));"),
            "argument `travel` of geometry mcpherson is a number",
        ),
        (
            &format!("geometry mcpherson({});", POINTS.replace("Q = (0, 0)", "Q = 0")),
            "argument `Q` of geometry mcpherson is a point `(y, z)`",
        ),
    ];
    for (geometry, want) in &cases {
        let text = declaration(geometry);
        let e = first_error(&text, "t.mech");
        assert_eq!(e.line, 2, "{geometry}: {e}");
        assert!(e.message.contains(want), "{geometry}: expected `{want}`, got `{e}`");
    }
    // The template's needs are checked.
    let e = first_error(&format!("model t;\ngeometry mcpherson({POINTS});\nparameter ms: \"kg\" = 1;"), "t.mech");
    assert_eq!(e.line, 2);
    assert!(e.message.contains("geometry mcpherson needs the parameters mu, ks, bs, kt, ktl, bt, R, IC"), "{e}");
    // A template may not instantiate another.
    let text = "model t;\ngeometry outer();\ntemplate outer() { geometry mcpherson(Q = (0, 0)); }";
    let e = first_error(text, "t.mech");
    assert!(e.message.contains("a template may not use or instantiate templates"), "{e}");
}

#[test]
fn used_files_must_be_readable_template_files() {
    let dir = tempfile::tempdir().unwrap();
    let origin = dir.path().join("t.mech");
    let origin = origin.to_str().unwrap();
    let with_use = |path: &str| format!("model t;\nuse \"{path}\";\ngeometry mine({POINTS});\n{PARAMS}");
    let cases: Vec<(String, &str)> = vec![
        ("missing.mech".into(), "cannot use \"missing.mech\": no such file"),
        (".".into(), "is not a regular file"),
        ("big.mech".into(), "at most 1048576 are read"),
        ("bad.mech".into(), "bad.mech:2:1: bad.mech may hold only `template NAME(...) { ... }` statements"),
        ("open.mech".into(), "the template's body is not closed"),
        ("latin1.mech".into(), "not UTF-8"),
    ];
    std::fs::write(dir.path().join("big.mech"), vec![b' '; (1 << 20) + 1]).unwrap();
    std::fs::write(dir.path().join("bad.mech"), "// a comment\nmodel x;\n").unwrap();
    std::fs::write(dir.path().join("open.mech"), "template mine(Q: point) {\n coordinates z;\n").unwrap();
    std::fs::write(dir.path().join("latin1.mech"), b"template mine() { // caf\xe9\n}").unwrap();
    for (path, want) in &cases {
        let text = with_use(path);
        let e = first_error(&text, origin);
        assert_eq!((e.line, e.column), (2, 5), "{path}: {e}");
        assert!(e.message.contains(want), "{path}: expected `{want}`, got `{e}`");
    }
    if Path::new("/dev/zero").exists() {
        let e = first_error(&with_use("/dev/zero"), origin);
        assert!(e.message.contains("not a regular file"), "{e}");
    }
    // A used file is read even when none of its templates is instantiated.
    for geometry in [format!("geometry mcpherson({POINTS});"), String::new()] {
        let text = format!("model t;\nuse \"missing.mech\";\n{geometry}\n{PARAMS}");
        let e = first_error(&text, origin);
        assert!(e.message.contains("no such file"), "{e}");
    }
}
