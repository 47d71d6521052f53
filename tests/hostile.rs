//! The hostile-input campaign of issue #12: odd numbers, malformed road specs, CSV files and
//! declarations, and paths that are not what they seem, across every subcommand. Every case must end
//! without a panic or an abort, with one `error: ` line and status 2 (bad input) or 1 (numerical
//! failure), or succeed without a NaN in what it wrote; and none may leave a temporary file, change a
//! file it was given, or replace a device.
//!
//! The table is the record of the campaign: each case is one line, grouped by subcommand, and a failing
//! case is reported with all the others rather than stopping the run.

// The campaign uses only part of the helpers.
#[allow(dead_code)]
#[path = "common/run.rs"]
mod run;

use std::ffi::{OsStr, OsString};
use std::os::unix::ffi::OsStrExt;
use std::path::Path;
use std::process::{Command, Stdio};

use run::{files, permissions_bind, temps};

/// What a case must do.
#[derive(Clone, Copy, Debug)]
enum Want {
    /// Fail with this status and one error line containing this text.
    Fail(i32, &'static str),
    /// Fail with this status and error line, but keep the outputs written (a study with failed samples).
    FailWrites(i32, &'static str),
    /// Succeed; whatever it wrote has no NaN.
    Ok,
}

/// Where a case's standard output goes.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Sink {
    /// A pipe read to the end.
    Read,
    /// `/dev/full`.
    Full,
    /// A pipe whose reader has gone.
    Closed,
}

struct Case {
    args: Vec<OsString>,
    want: Want,
    stdout: Sink,
    /// A FIFO that `cat /dev/zero` writes for the length of the case.
    feed: Option<&'static str>,
}

fn case(args: &[&str], want: Want) -> Case {
    Case { args: args.iter().map(OsString::from).collect(), want, stdout: Sink::Read, feed: None }
}

fn fail(args: &[&str], code: i32, needle: &'static str) -> Case {
    case(args, Want::Fail(code, needle))
}

fn pass(args: &[&str]) -> Case {
    case(args, Want::Ok)
}

const QC: &str = "quarter-car-linear";
const HEADER: &str = "zs,zu,zs_dot,zu_dot,zr,zr_dot";

/// The fixture files of every campaign directory: their names and contents.
fn fixtures() -> Vec<(&'static str, Vec<u8>)> {
    let mech = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("generated/models/mcpherson_paper.mech"))
        .expect("the shipped declaration");
    let text = |s: &str| s.as_bytes().to_vec();
    let states = |row: &str| format!("{HEADER}\n{row}\n").into_bytes();
    let wide_states = {
        let mut h: Vec<String> = (0..1_000_000).map(|i| format!("c{i}")).collect();
        h.extend(HEADER.split(',').map(str::to_string));
        format!("{}\n{}\n", h.join(","), vec!["0"; h.len()].join(",")).into_bytes()
    };
    let wide_road = format!("{}\n{}\n", vec!["0"; 1_000_000].join(","), vec!["0.1"; 1_000_000].join(",")).into_bytes();
    let mut bom_mech = b"\xef\xbb\xbf".to_vec();
    bom_mech.extend_from_slice(&mech);
    vec![
        ("d.mech", mech.clone()),
        ("crlf.mech", String::from_utf8_lossy(&mech).replace('\n', "\r\n").into_bytes()),
        ("bom.mech", bom_mech),
        ("empty.mech", Vec::new()),
        ("nul.mech", b"\0\0\0".to_vec()),
        ("latin1.mech", b"model caf\xe9;\n".to_vec()),
        ("comment.mech", text("// only a comment\n")),
        ("deep.mech", oscillator(&format!("{}x{}", "(".repeat(30_000), ")".repeat(30_000)))),
        ("signs.mech", oscillator(&format!("{}x", "-".repeat(30_000)))),
        ("powers.mech", oscillator(&format!("x{}", "^2".repeat(30_000)))),
        ("tower.mech", oscillator("x^2^2^2^2^2^2^2")),
        ("huge_const.mech", oscillator("1e4000*1e4000*1e4000*x^2")),
        ("root_neg.mech", oscillator("sqrt(-1)*x^2")),
        (
            "nan_design.mech",
            text(
                "model o;\ncoordinates x;\nparameter m: \"kg\" = 1;\nparameter k: \"N/m\" = 1;\nconstant L: \"m\" = 5;\nkinetic = 1/2*m*x_dot^2;\npotential = 1/2*k*L^(3/2)*sqrt(x - L);\n",
            ),
        ),
        ("many.mech", many_coordinates(513)),
        ("coupled.mech", coupled_coordinates(65)),
        (
            "bad_unit.mech",
            text(
                "model o;\ncoordinates x;\nparameter m: \"kg\" = 1;\nparameter k: \"N per meter\" = 1;\nkinetic = 1/2*m*x_dot^2;\npotential = 1/2*k*x^2;\n",
            ),
        ),
        (
            "no_domain.mech",
            text(
                "model b;\ncoordinates x;\nparameter m: \"kg\" = 1;\nconstant r: \"m\" = 1;\ndependent y = r;\nconstraint x^2 + y^2 = r^2;\nkinetic = 1/2*m*(x_dot^2 + y_dot^2);\n",
            ),
        ),
        (
            "far_domain.mech",
            text(
                "model b;\ncoordinates x in -5..5;\nparameter m: \"kg\" = 1;\nconstant r: \"m\" = 1;\ndependent y = r;\nconstraint x^2 + y^2 = r^2;\nkinetic = 1/2*m*(x_dot^2 + y_dot^2);\n",
            ),
        ),
        ("negative_t.mech", text("model o;\ncoordinates x;\nparameter m: \"kg\" = 1;\nkinetic = -1/2*m*x_dot^2;\n")),
        ("states.csv", states("0,0.01,0,0,0,0")),
        ("s_bom.csv", [&b"\xef\xbb\xbf"[..], &states("0,0,0,0,0,0")].concat()),
        (
            "s_crlf.csv",
            states("0,0,0,0,0,0").iter().flat_map(|&b| if b == b'\n' { vec![b'\r', b'\n'] } else { vec![b] }).collect(),
        ),
        ("s_header.csv", format!("{HEADER}\n").into_bytes()),
        ("s_empty.csv", Vec::new()),
        ("s_nul.csv", states("0,0,0,0,0,\0")),
        ("s_latin1.csv", [&states("0,0,0,0,0,0")[..], b"0,0,0,0,0,\xe9\n"].concat()),
        ("s_nan.csv", states("0,0,0,0,0,nan")),
        ("s_inf.csv", states("0,0,0,0,0,1e400")),
        ("s_hex.csv", states("0x1,0,0,0,0,0")),
        ("s_short.csv", states("0,0,0")),
        ("s_long.csv", states("0,0,0,0,0,0,0,0")),
        ("s_blank.csv", states("0,0,0,0,0,")),
        ("s_dup.csv", format!("{HEADER},zs\n0,0,0,0,0,0,1\n").into_bytes()),
        ("s_wide.csv", wide_states),
        ("s_huge.csv", states("0,0,0,0,1e308,0")),
        ("s_neg0.csv", states("-0,-0,-0,-0,-0,-0")),
        ("r_good.csv", text("t,z\n0,0\n0.1,0.01\n10,0.01\n")),
        ("r_bom.csv", text("\u{feff}0,0\n0.1,0.01\n10,0.01\n")),
        ("r_crlf.csv", text("t,z\r\n0,0\r\n0.1,0.01\r\n")),
        ("r_nul.csv", text("0,0\n0.1,\0\n")),
        ("r_esc.csv", text("0,0\n0.1,\u{1b}[31mred\n")),
        ("r_latin1.csv", b"0,0\n0.1,\xe9\n".to_vec()),
        ("r_subnormal.csv", text("0,0\n1e-320,1\n")),
        ("r_huge.csv", text("0,1e308\n1,-1e308\n")),
        ("r_empty.csv", Vec::new()),
        ("r_header.csv", text("t,z\n")),
        ("r_single.csv", text("0,0\n")),
        ("r_same_t.csv", text("0,0\n0,1\n")),
        ("r_nan.csv", text("0,0\n1,nan\n")),
        ("r_comments.csv", text("# a\n# b\n")),
        ("r_one_col.csv", text("0\n1\n")),
        ("r_wide.csv", wide_road),
    ]
}

/// A one-coordinate oscillator whose potential energy is `k` times `potential`.
fn oscillator(potential: &str) -> Vec<u8> {
    format!(
        "model o;\ncoordinates x;\nparameter m: \"kg\" = 1;\nparameter k: \"N/m\" = 100;\nkinetic = 1/2*m*x_dot^2;\npotential = 1/2*k*{potential};\n"
    )
    .into_bytes()
}

/// A declaration of `n` free masses.
fn many_coordinates(n: usize) -> Vec<u8> {
    let names: Vec<String> = (0..n).map(|i| format!("x{i}")).collect();
    let kinetic: Vec<String> = names.iter().map(|x| format!("1/2*m*{x}_dot^2")).collect();
    format!(
        "model many;\ncoordinates {};\nparameter m: \"kg\" = 1;\nkinetic = {};\n",
        names.join(", "),
        kinetic.join(" + ")
    )
    .into_bytes()
}

/// A declaration of `n` masses whose kinetic energy couples every pair (a dense mass matrix).
fn coupled_coordinates(n: usize) -> Vec<u8> {
    let names: Vec<String> = (0..n).map(|i| format!("x{i}")).collect();
    let rates: Vec<String> = names.iter().map(|x| format!("{x}_dot")).collect();
    let own: Vec<String> = rates.iter().map(|v| format!("1/2*m*{v}^2")).collect();
    format!(
        "model coupled;\ncoordinates {};\nparameter m: \"kg\" = 1;\nkinetic = 1/2*m*({})^2 + {};\n",
        names.join(", "),
        rates.join(" + "),
        own.join(" + ")
    )
    .into_bytes()
}

/// Runs the cases in a fresh directory holding the fixtures, and returns what went wrong.
fn campaign(cases: &[Case]) -> Vec<String> {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let d = dir.path();
    let fixtures = fixtures();
    for (name, bytes) in &fixtures {
        std::fs::write(d.join(name), bytes).expect("fixture");
    }
    std::fs::create_dir(d.join("dir")).expect("mkdir");
    run::mkfifo(&d.join("fifo"));
    run::mkfifo(&d.join("feed"));
    let fixed = files(d);
    let mut problems = Vec::new();
    for c in cases {
        let what = format!("mechgen {:?}", c.args);
        let feeder = c.feed.map(|name| {
            Command::new("sh")
                .arg("-c")
                .arg(format!("exec cat /dev/zero > {name}"))
                .current_dir(d)
                .stderr(Stdio::null())
                .spawn()
                .expect("sh runs")
        });
        let o = run_case(d, c);
        if let Some(mut feeder) = feeder {
            let _ = feeder.kill();
            let _ = feeder.wait();
        }
        if let Err(why) = check(d, c, &o) {
            problems.push(format!("{what}: {why}"));
        }
        for (name, bytes) in &fixtures {
            if std::fs::read(d.join(name)).ok().as_ref() != Some(bytes) {
                problems.push(format!("{what}: changed {name}"));
                std::fs::write(d.join(name), bytes).expect("fixture");
            }
        }
        for name in files(d).into_iter().filter(|f| !fixed.contains(f)) {
            let path = d.join(&name);
            if !matches!(c.want, Want::Fail(..)) && std::fs::read(&path).is_ok_and(|b| contains(&b, b"NaN")) {
                problems.push(format!("{what}: a NaN in {name}"));
            }
            if matches!(c.want, Want::Fail(..)) {
                problems.push(format!("{what}: left {name} behind"));
            }
            let _ = std::fs::remove_file(&path);
        }
    }
    for device in ["/dev/null", "/dev/full"] {
        use std::os::unix::fs::FileTypeExt;
        let kept = std::fs::symlink_metadata(device).is_ok_and(|m| m.file_type().is_char_device());
        if !kept {
            problems.push(format!("{device} is no longer a device"));
        }
    }
    problems
}

fn run_case(d: &Path, c: &Case) -> std::process::Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_mechgen"));
    command.args(&c.args).current_dir(d).stdin(Stdio::null()).stderr(Stdio::piped());
    match c.stdout {
        Sink::Read => {
            command.stdout(Stdio::piped());
            command.output().expect("the binary runs")
        }
        Sink::Full => {
            command.stdout(std::fs::OpenOptions::new().write(true).open("/dev/full").expect("/dev/full"));
            command.output().expect("the binary runs")
        }
        Sink::Closed => {
            command.stdout(Stdio::piped());
            let mut child = command.spawn().expect("the binary runs");
            drop(child.stdout.take());
            child.wait_with_output().expect("the binary ends")
        }
    }
}

fn contains(haystack: &[u8], needle: &[u8]) -> bool {
    haystack.windows(needle.len()).any(|w| w == needle)
}

fn check(d: &Path, c: &Case, o: &std::process::Output) -> Result<(), String> {
    let err = run::stderr(o);
    for bad in ["panicked", "internal error", "RUST_BACKTRACE", "overflow", "fatal runtime error"] {
        if err.contains(bad) {
            return Err(format!("`{bad}` in stderr: {err:?}"));
        }
    }
    if !temps(d).is_empty() {
        return Err(format!("left {:?}", temps(d)));
    }
    match c.want {
        Want::Fail(code, needle) | Want::FailWrites(code, needle) => {
            if o.status.code() != Some(code) {
                return Err(format!("status {:?}, not {code}: {err:?}", o.status.code()));
            }
            if err.lines().count() != 1 || !err.starts_with("error: ") || !err.contains(needle) {
                return Err(format!("not one error line with `{needle}`: {err:?}"));
            }
            if c.stdout == Sink::Read && !o.stdout.is_empty() && code == 2 {
                return Err("printed to stdout".into());
            }
        }
        Want::Ok => {
            if !o.status.success() {
                return Err(format!("status {:?}: {err:?}", o.status.code()));
            }
            if err.lines().any(|l| !l.starts_with("note: ")) {
                return Err(format!("stderr: {err:?}"));
            }
            if contains(&o.stdout, b"NaN") {
                return Err("a NaN on stdout".into());
            }
        }
    }
    Ok(())
}

fn assert_clean(problems: Vec<String>) {
    assert!(problems.is_empty(), "{} case(s) failed:\n{}", problems.len(), problems.join("\n"));
}

/// `simulate --model quarter-car-linear -o o.csv --t-end 0.2`, then `extra` (which may give its own
/// model and end).
fn sim(extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = vec!["simulate".into(), "-o".into(), "o.csv".into()];
    if !extra.contains(&"--model") {
        args.extend(["--model".into(), QC.into()]);
    }
    if !extra.contains(&"--t-end") {
        args.extend(["--t-end".into(), "0.2".into()]);
    }
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

fn sim_fail(extra: &[&str], code: i32, needle: &'static str) -> Case {
    let args = sim(extra);
    fail(&args.iter().map(String::as_str).collect::<Vec<_>>(), code, needle)
}

fn sim_pass(extra: &[&str]) -> Case {
    let args = sim(extra);
    pass(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

/// A step of 5 cm at 10 ms, so that the run moves.
const STEP: [&str; 2] = ["--road", "step:t0=0.01,t1=0.02,h=0.05"];

#[test]
fn simulate_survives_odd_numbers_and_options() {
    let s = |extra: &[&'static str]| -> Vec<&'static str> { [&STEP[..], extra].concat() };
    assert_clean(campaign(&[
        sim_fail(&["--t-end", "nan"], 2, "--t-end must be finite"),
        sim_fail(&["--t-end", "inf"], 2, "--t-end must be finite"),
        sim_fail(&["--t-end", "-inf"], 2, "unexpected argument '-i'"),
        sim_fail(&["--t-end", "1e400"], 2, "--t-end must be finite"),
        sim_fail(&["--t-end", "-0"], 2, "after --t0 = 0"),
        sim_fail(&["--t-end", ""], 2, "invalid value '' for '--t-end <S>'"),
        sim_fail(&["--t-end", "0x10"], 2, "invalid value '0x10'"),
        sim_fail(&["--t-end", "1_000"], 2, "invalid value '1_000'"),
        sim_fail(&["--t0", "-1e308", "--t-end", "1e308"], 2, "recorded points, more than the limit"),
        sim_fail(&["--t0", "1e300", "--t-end", "1.0000001e300"], 2, "recorded points, more than the limit"),
        sim_fail(&["--t0", "1e20", "--t-end", "1.00000000001e20", "--output-interval", "1e9"], 1, "step size fell"),
        sim_fail(&["--t0", "nan"], 2, "--t0 must be finite"),
        sim_fail(&["--dt", "1e-320"], 2, "is inf steps, more than the limit"),
        sim_fail(&["--dt", "1e308"], 2, "--dt 1e308 is longer than the run"),
        sim_fail(&["--dt", "-0"], 2, "--dt must be positive and finite"),
        sim_fail(&["--dt", "0.001", "--integrator", "euler", "--rtol", "1"], 2, "cannot be used with"),
        sim_fail(&s(&["--rtol", "1e-300"]), 2, "--rtol 1e-300 is below 1e-14"),
        sim_fail(&s(&["--rtol", "1e-17"]), 2, "--rtol 1e-17 is below 1e-14"),
        sim_pass(&s(&["--rtol", "1e-14"])),
        sim_pass(&s(&["--rtol", "1e300"])),
        sim_pass(&s(&["--atol", "1e300"])),
        sim_fail(&["--atol", "nan"], 2, "--atol must be finite"),
        sim_fail(&["--atol", "-1"], 2, "--atol must be finite and not negative"),
        sim_fail(&["--output-interval", "-1"], 2, "--output-interval must be positive"),
        sim_fail(&["--output-interval", "nan"], 2, "--output-interval must be positive"),
        sim_fail(&["--output-interval", "inf"], 2, "--output-interval must be positive"),
        sim_fail(&["--output-interval", "1e-300"], 2, "recorded points, more than the limit"),
        sim_pass(&["--output-interval", "1e300"]),
        sim_fail(&["--param", "ks=nan"], 2, "must be finite"),
        sim_fail(&["--param", "ks=1e400"], 2, "must be finite"),
        sim_fail(&["--param", "ms=0"], 2, "parameter `ms` = 0 is outside its range"),
        sim_fail(&["--param", "ms=-0"], 2, "is outside its range"),
        sim_fail(&s(&["--param", "ks=1e308"]), 1, "non-finite"),
        sim_fail(&s(&["--param", "ms=1e-300"]), 1, "non-finite"),
        sim_fail(&s(&["--param", "ks=1e308", "--integrator", "euler"]), 1, "non-finite"),
        sim_fail(&s(&["--param", "cs=1e308"]), 1, "non-finite"),
        sim_fail(&["--param", "=5"], 2, "has no parameter ``"),
        sim_fail(&["--param", "ks==5"], 2, "`=5` is not a number"),
        sim_fail(&["--param", ""], 2, "is not of the form name=value"),
        sim_pass(&["--param", "ks=5", "--param", "ks=6"]),
        sim_fail(&["--integrator", ""], 2, "a value is required for '--integrator <METHOD>'"),
        sim_fail(&["--model", ""], 2, "unknown model ``"),
        sim_fail(&["--model", "QUARTER-CAR-LINEAR"], 2, "unknown model"),
        sim_fail(&["--model", "\u{1b}[31mred"], 2, "unknown model `\\u{1b}[31mred`"),
        Case {
            args: ["simulate", "--model"]
                .iter()
                .map(OsString::from)
                .chain([OsStr::from_bytes(b"\xff").into()])
                .collect(),
            want: Want::Fail(2, "invalid UTF-8"),
            stdout: Sink::Read,
            feed: None,
        },
        sim_pass(&s(&["--integrator", "euler", "--dt", "1e-4"])),
        sim_fail(&s(&["--integrator", "euler", "--dt", "0.05", "--t-end", "100"]), 1, "non-finite"),
    ]));
}

#[test]
fn simulate_survives_road_specs_and_road_files() {
    let road = |spec: &'static str, code: i32, needle: &'static str| sim_fail(&["--road", spec], code, needle);
    let feed = |spec: &'static str, needle: &'static str| Case { feed: Some("feed"), ..road(spec, 2, needle) };
    assert_clean(campaign(&[
        road("", 2, "empty road spec"),
        road("+", 2, "empty road spec"),
        road("paper++flat", 2, "empty road spec"),
        road(":", 2, "unknown road kind ``"),
        road("step:", 2, "step: missing parameter"),
        road("step:t0=nan,t1=1,h=0.1", 2, "must be finite"),
        road("step:t0=1e400,t1=1,h=0.1", 2, "must be finite"),
        road("step:t0=0,t0=1,t1=1,h=0.1", 2, "t0"),
        road("step:t0=0,t1=1,h=0.1,,", 2, "step"),
        road("sine:amp=1,freq=1e308", 1, "non-finite"),
        road("sine:amp=1e308,freq=1", 1, "non-finite"),
        road("sine:amp=inf,freq=1", 2, "must be finite"),
        road("iso8608:Z,speed=20", 2, "`Z` is not a valid road class"),
        road("iso8608:C,speed=0", 2, "speed"),
        road("iso8608:C,speed=nan", 2, "speed"),
        road("iso8608:C,speed=20,length=-1", 2, "length"),
        road("iso8608:C,speed=20,seed=-1", 2, "seed"),
        road("iso8608:C,speed=20,seed=1e30", 2, "seed"),
        road("iso8608:C,speed=20,seed=nan", 2, "seed"),
        road("iso8608:C,speed=20,length=1e9", 2, "the grid would be too large"),
        sim_pass(&["--road", "iso8608:H,speed=1e308"]),
        road("bump:t0=0,length=0,h=1", 2, "length"),
        road("csv:", 2, "csv: missing parameter `path`"),
        road("csv:r_good.csv,speed=nan", 2, "speed"),
        road("csv:r_good.csv,speed=-1", 2, "speed"),
        road("csv:r_good.csv,interp=quadratic", 2, "not a valid interpolation"),
        road("csv:r_good.csv,foo=1", 2, "foo"),
        sim_pass(&["--road", "csv:r_good.csv,interp=cubic"]),
        sim_pass(&["--road", "csv:r_bom.csv"]),
        sim_pass(&["--road", "csv:r_crlf.csv"]),
        sim_pass(&["--road", "csv:r_wide.csv"]),
        road("csv:r_nul.csv", 2, "height `\\0` is not a finite number"),
        road("csv:r_esc.csv", 2, "height `\\u{1b}[31mred` is not a finite number"),
        road("csv:r_latin1.csv", 2, "invalid utf-8"),
        // Refused when read: a slope between two points that is not finite (too close, or too steep).
        road("csv:r_subnormal.csv", 2, "line 2: the slope from the previous point is not finite"),
        road("csv:r_huge.csv", 2, "line 2: the slope from the previous point is not finite"),
        road("csv:r_empty.csv", 2, "at least 2 points are needed, found 0"),
        road("csv:r_header.csv", 2, "at least 2 points are needed, found 0"),
        road("csv:r_single.csv", 2, "at least 2 points are needed, found 1"),
        road("csv:r_comments.csv", 2, "at least 2 points are needed, found 0"),
        road("csv:r_same_t.csv", 2, "is not after the previous one"),
        road("csv:r_nan.csv", 2, "is not a finite number"),
        road("csv:r_one_col.csv", 2, "expected 2 columns"),
        road("csv:dir", 2, "not a regular file or a pipe"),
        road("csv:/dev/zero", 2, "not a regular file or a pipe"),
        road("csv:/dev/urandom", 2, "not a regular file or a pipe"),
        road("csv:/proc/self/mem", 2, "cannot read road profile /proc/self/mem"),
        road("csv:missing.csv", 2, "cannot read road profile missing.csv"),
        feed("csv:feed", "larger than the limit of 64 MiB"),
        road("csv:o.csv", 2, "cannot read road profile o.csv"),
        sim_fail(&["--road", "paper", "--road", "flat"], 2, "has 1 input(s) (zr) but 2 --road spec(s)"),
    ]));
}

#[test]
fn simulate_survives_hostile_output_paths() {
    let root = !permissions_bind(Path::new(&std::env::temp_dir()));
    let ro = if root { Want::Ok } else { Want::Fail(2, "permission denied") };
    let mut cases = vec![
        fail(
            &["simulate", "--model", QC, "--t-end", "0.2", "-o", ""],
            2,
            "a value is required for '--output <OUT.csv>'",
        ),
        fail(&["simulate", "--model", QC, "--t-end", "0.2", "-o", "."], 2, "it is a directory"),
        fail(&["simulate", "--model", QC, "--t-end", "0.2", "-o", "/"], 2, "it is a directory"),
        fail(&["simulate", "--model", QC, "--t-end", "0.2", "-o", ".."], 2, "it is a directory"),
        fail(&["simulate", "--model", QC, "--t-end", "0.2", "-o", "dir"], 2, "cannot write dir: it is a directory"),
        fail(&["simulate", "--model", QC, "--t-end", "0.2", "-o", "/dev/full"], 2, "no space left on the device"),
        pass(&["simulate", "--model", QC, "--t-end", "0.2", "-o", "/dev/null"]),
        fail(&["simulate", "--model", QC, "--t-end", "0.2", "-o", "/proc/self/mem"], 2, "cannot write /proc/self/mem"),
        fail(&["simulate", "--model", QC, "--t-end", "0.2", "-o", "/proc/version"], 2, "cannot write /proc/version"),
        fail(&["simulate", "--model", QC, "--t-end", "0.2", "-o", "/no/such/x.csv"], 2, "does not exist"),
        fail(
            &["simulate", "--model", QC, "--t-end", "0.2", "-o", "new.csv/"],
            2,
            "names a directory that does not exist",
        ),
        fail(&["simulate", "--model", QC, "--t-end", "0.2", "-o", "states.csv/x.csv"], 2, "is not a directory"),
        fail(&["simulate", "--model", QC, "--t-end", "0.2", "-o", "fifo"], 2, "no process is reading the FIFO"),
        sim_pass(&["--plot", "x.PNG"]),
        sim_fail(&["--plot", "x.png.txt"], 2, "use a .png or .svg file name"),
        sim_fail(&["--plot", ".png"], 2, "use a .png or .svg file name"),
        sim_fail(&["--plot", "/dev/null"], 2, "use a .png or .svg file name"),
        sim_fail(&["--summary", "/dev/full"], 2, "cannot write /dev/full: no space left"),
        sim_fail(&["--summary", "o.csv"], 2, "are the same file"),
        sim_fail(&["--summary", "./dir/../o.csv"], 2, "are the same file"),
        sim_fail(&["--road", "csv:r_good.csv", "--summary", "r_good.csv"], 2, "an output may not overwrite an input"),
        case(&["simulate", "--model", QC, "--t-end", "0.2", "-o", "/dev/stdout"], Want::Ok),
        Case { stdout: Sink::Closed, ..pass(&["simulate", "--model", QC, "--t-end", "0.2", "-o", "/dev/stdout"]) },
        Case { stdout: Sink::Full, ..pass(&["simulate", "--model", QC, "--t-end", "0.2", "-o", "o.csv"]) },
    ];
    let dir = tempfile::tempdir().expect("a temporary directory");
    let ro_dir = dir.path().join("ro");
    std::fs::create_dir(&ro_dir).expect("mkdir");
    std::fs::set_permissions(&ro_dir, std::os::unix::fs::PermissionsExt::from_mode(0o555)).expect("chmod");
    let ro_out = ro_dir.join("x.csv").to_string_lossy().into_owned();
    let ro_case = case(&["simulate", "--model", QC, "--t-end", "0.2", "-o", &ro_out], ro);
    cases.push(ro_case);
    assert_clean(campaign(&cases));
}

#[test]
fn sweep_figures_models_bench_and_the_top_level_survive() {
    let sweep = |extra: &[&'static str]| -> Vec<&'static str> {
        [&["sweep", "--model", QC, "-o", "s.csv"][..], extra].concat()
    };
    assert_clean(campaign(&[
        fail(&sweep(&["--n", "0"]), 2, "--n must be at least 3"),
        fail(&sweep(&["--n", "-1"]), 2, "unexpected argument '-1'"),
        fail(&sweep(&["--n", "1e3"]), 2, "invalid value '1e3'"),
        fail(&sweep(&["--n", "18446744073709551615"]), 2, "more than the limit of 1000000 points"),
        fail(&sweep(&["--n", "18446744073709551616"]), 2, "invalid value"),
        fail(&sweep(&["--zu", "nan:1"]), 2, "is not a range"),
        fail(&sweep(&["--zu", "0:0"]), 2, "is not a range"),
        fail(&sweep(&["--zu", ""]), 2, "is not a range"),
        fail(&sweep(&["--zu", "::"]), 2, "is not a range"),
        fail(&sweep(&["--zu", "0:1:2"]), 2, "is not a range"),
        fail(&sweep(&["--zu", "-1e308:1e308"]), 1, "the outputs failed"),
        pass(&sweep(&["--zu", "1e300:1e301", "--n", "5"])),
        fail(
            &["sweep", "--model", "mcpherson-exact", "--zu", "-10:10", "-o", "s.csv"],
            1,
            "outside the declared domain",
        ),
        fail(&sweep(&["--plot", "s.csv"]), 2, "use a .png or .svg file name"),
        fail(&["sweep", "--model", QC, "-o", "x.svg", "--plot", "x.svg"], 2, "are the same file"),
        fail(&["figures", "-o", ""], 2, "a value is required"),
        fail(&["figures", "-o", "/dev/null"], 2, "it is not a directory"),
        fail(&["figures", "-o", "states.csv"], 2, "it is not a directory"),
        fail(&["figures", "-o", "/proc/self/new"], 2, "cannot write /proc/self/new"),
        fail(&["figures"], 2, "required arguments were not provided"),
        fail(&["figures", "-o", "f", "--extra"], 2, "unexpected argument '--extra'"),
        fail(&["models", "--params", "extra"], 2, "unexpected argument 'extra'"),
        fail(&["models", "--params=yes"], 2, "unexpected value 'yes'"),
        fail(&["models", ""], 2, "unexpected argument ''"),
        Case { stdout: Sink::Full, ..fail(&["models"], 2, "cannot write to standard output: no space left") },
        Case { stdout: Sink::Closed, ..pass(&["models", "--params"]) },
        fail(&["bench", "--model", ""], 2, "unknown model ``"),
        fail(&["bench"], 2, "required arguments were not provided"),
        fail(&["bench", "--model", QC, "--json", "--json"], 2, "cannot be used multiple times"),
        Case { stdout: Sink::Full, ..fail(&["bench", "--model", QC, "--quick", "--json"], 2, "no space left") },
        fail(&[], 2, "no subcommand given"),
        fail(&[""], 2, "unrecognized subcommand ''"),
        fail(&["-x"], 2, "unexpected argument '-x'"),
        fail(&["help", "nope"], 2, "unrecognized subcommand 'nope'"),
        Case {
            args: vec![OsStr::from_bytes(b"\xff").into()],
            want: Want::Fail(2, "unrecognized subcommand"),
            stdout: Sink::Read,
            feed: None,
        },
    ]));
}

#[test]
fn eval_survives_malformed_states_and_paths() {
    let e =
        |states: &str| ["eval", "--model", QC, "--states", states].iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let ev = |states: &'static str, code: i32, needle: &'static str| {
        let a = e(states);
        fail(&a.iter().map(String::as_str).collect::<Vec<_>>(), code, needle)
    };
    let ok = |states: &'static str| {
        let a = e(states);
        pass(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let with = |extra: &[&str], code: i32, needle: &'static str| {
        let a = [&["eval", "--model", QC, "--states", "states.csv"][..], extra].concat();
        fail(&a, code, needle)
    };
    assert_clean(campaign(&[
        ok("s_bom.csv"),
        ok("s_crlf.csv"),
        ok("s_header.csv"),
        ok("s_wide.csv"),
        ok("s_neg0.csv"),
        ev("s_empty.csv", 2, "missing column `zs`"),
        ev("s_nul.csv", 2, "`\\u{0}` in column `zr_dot` is not a number"),
        ev("s_latin1.csv", 2, "it is not UTF-8 text"),
        ev("s_nan.csv", 2, "column `zr_dot` is not finite"),
        ev("s_inf.csv", 2, "column `zr_dot` is not finite"),
        ev("s_hex.csv", 2, "`0x1` in column `zs` is not a number"),
        ev("s_short.csv", 2, "found record with 3 fields"),
        ev("s_long.csv", 2, "found record with 8 fields"),
        ev("s_blank.csv", 2, "`` in column `zr_dot` is not a number"),
        ev("s_dup.csv", 2, "column `zs` appears more than once"),
        Case { stdout: Sink::Read, ..ev("s_huge.csv", 1, "1 of 1 states are not ok") },
        ev("dir", 2, "cannot read dir: it is a directory"),
        ev("/dev/zero", 2, "cannot read /dev/zero: it is a character device"),
        ev("/dev/null", 2, "it is a character device"),
        ev("/proc/self/mem", 2, "cannot read /proc/self/mem"),
        ev("missing.csv", 2, "cannot read missing.csv: no such file or directory"),
        Case { feed: Some("feed"), ..ev("feed", 2, "feed is larger than the limit of 16 MiB for states files") },
        fail(&["eval", "--model", QC, "--states", ""], 2, "a value is required"),
        with(&["-o", "states.csv"], 2, "an output may not overwrite an input"),
        with(&["-o", "./dir/../states.csv"], 2, "an output may not overwrite an input"),
        with(&["-o", "/dev/full"], 2, "no space left"),
        with(&["-o", "dir"], 2, "it is a directory"),
        with(&["-o", "fifo"], 2, "no process is reading the FIFO"),
        with(&["--param", "ks=nan"], 2, "must be finite"),
        with(&["--param", "ks"], 2, "expected NAME=VALUE"),
        with(&["--param", "ms=0"], 2, "outside its range"),
        with(&["--param", "zz=1"], 2, "no parameter `zz`"),
        with(&["--mech", "d.mech"], 2, "cannot be used with"),
        fail(&["eval", "--states", "states.csv"], 2, "required arguments were not provided"),
        Case { stdout: Sink::Full, ..with(&[], 2, "cannot write to standard output: no space left") },
        Case { stdout: Sink::Closed, ..pass(&["eval", "--model", QC, "--states", "s_wide.csv"]) },
        fail(&["eval", "--mech", "d.mech", "--states", "states.csv", "-o", "d.mech"], 2, "may not overwrite an input"),
        fail(&["eval", "--mech", "empty.mech", "--states", "states.csv"], 2, "missing `model NAME;`"),
        fail(&["eval", "--mech", "dir", "--states", "states.csv"], 2, "it is a directory"),
        fail(&["eval", "--mech", "/dev/zero", "--states", "states.csv"], 2, "it is a character device"),
        fail(&["eval", "--mech", "d.mech", "--states", "states.csv", "--param", "ms=-1"], 2, "outside its range"),
    ]));
}

#[test]
fn generate_survives_malformed_declarations_and_paths() {
    assert_clean(campaign(&[
        pass(&["generate", "d.mech", "-o", "out.rs"]),
        pass(&["generate", "crlf.mech", "-o", "out.rs"]),
        pass(&["generate", "bom.mech", "-o", "out.rs"]),
        fail(&["generate", "empty.mech"], 2, "empty.mech:1:1: missing `model NAME;`"),
        fail(&["generate", "comment.mech"], 2, "missing `model NAME;`"),
        fail(&["generate", "nul.mech"], 2, "nul.mech:1:1"),
        fail(&["generate", "latin1.mech"], 2, "cannot read latin1.mech: it is not UTF-8 text (byte 9)"),
        fail(&["generate", "deep.mech"], 2, "brackets are nested more than 1024 levels deep"),
        fail(&["generate", "signs.mech"], 2, "the expression is nested more than 256 levels deep"),
        fail(&["generate", "powers.mech"], 2, "the expression is nested more than 256 levels deep"),
        fail(&["generate", "tower.mech"], 2, "the exponent is a power too large to compute exactly"),
        fail(&["generate", "huge_const.mech"], 2, "not finite"),
        fail(&["generate", "root_neg.mech"], 2, "square root (or other even root) of a negative number"),
        fail(&["generate", "nan_design.mech"], 2, "not finite at the design state"),
        fail(&["generate", "many.mech"], 2, "513 generalized coordinates: at most 512 are supported"),
        fail(&["generate", "coupled.mech"], 2, "the kinetic energy couples 65 coordinates"),
        fail(&["generate", "bad_unit.mech"], 2, "unknown unit `per`"),
        fail(&["generate", "no_domain.mech"], 2, "certified over a declared domain: bound `x`"),
        fail(&["generate", "far_domain.mech"], 2, "the pose is not certified over the declared domain"),
        fail(&["generate", "negative_t.mech"], 2, "the kinetic energy is not positive definite"),
        fail(&["eval", "--mech", "deep.mech", "--states", "states.csv"], 2, "nested more than"),
        fail(&["generate", ""], 2, "a value is required"),
        fail(&["generate", "dir"], 2, "cannot read dir: it is a directory"),
        fail(&["generate", "/dev/null"], 2, "it is a character device"),
        fail(&["generate", "/dev/urandom"], 2, "it is a character device"),
        fail(&["generate", "/proc/self/mem"], 2, "cannot read /proc/self/mem"),
        fail(&["generate", "missing.mech"], 2, "cannot read missing.mech: no such file or directory"),
        Case { feed: Some("feed"), ..fail(&["generate", "feed"], 2, "feed is larger than the limit of 1 MiB") },
        fail(&["generate", "d.mech", "-o", "d.mech"], 2, "-o d.mech is the input d.mech"),
        fail(&["generate", "d.mech", "-o", "dir/../d.mech"], 2, "may not overwrite an input"),
        fail(&["generate", "d.mech", "-o", "/dev/full"], 2, "no space left"),
        fail(&["generate", "d.mech", "-o", "fifo"], 2, "no process is reading the FIFO"),
        fail(&["generate", "d.mech", "-o", ""], 2, "a value is required"),
        pass(&["generate", "d.mech", "-o", "/dev/null"]),
        Case {
            stdout: Sink::Full,
            ..fail(&["generate", "d.mech"], 2, "cannot write to standard output: no space left")
        },
        Case { stdout: Sink::Closed, ..pass(&["generate", "d.mech"]) },
        fail(&["generate", "d.mech", "extra.mech"], 2, "unexpected argument 'extra.mech'"),
    ]));
}

#[test]
fn montecarlo_survives_odd_numbers_distributions_and_outputs() {
    let mc = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut args = vec!["montecarlo", "--model", QC, "--samples", "4", "--road", "flat", "-o", "m.json"];
        if !extra.contains(&"--t-end") {
            args.extend(["--t-end", "0.05"]);
        }
        args.extend_from_slice(extra);
        args
    };
    let vary = |dist: &'static str| mc(&["--vary", dist]);
    let base = ["montecarlo", "--model", QC, "--t-end", "0.05", "-o", "m.json", "--samples"];
    let samples = |n: &'static str| -> Vec<&'static str> { [&base[..], &[n]].concat() };
    assert_clean(campaign(&[
        fail(&samples("0"), 2, "--samples must be at least 1"),
        fail(&samples("-1"), 2, "unexpected argument '-1'"),
        fail(&samples("1e3"), 2, "invalid value '1e3'"),
        fail(&samples("18446744073709551615"), 2, "more than the limit of 1000000 samples"),
        fail(&samples("18446744073709551616"), 2, "invalid value"),
        fail(&samples("1000000000000"), 2, "more than the limit of 1000000 samples"),
        fail(&mc(&["--dt", "nan"]), 2, "dt"),
        fail(&mc(&["--dt", "0"]), 2, "dt"),
        fail(&mc(&["--dt", "inf"]), 2, "dt"),
        fail(&mc(&["--t-end", "nan"]), 2, "t_end"),
        fail(&mc(&["--t-end", "-1"]), 2, "t_end"),
        fail(&mc(&["--t-end", "1e6", "--dt", "1e-6"]), 2, "more than the limit of 10000000 steps per run"),
        fail(&mc(&["--warmup", "nan"]), 2, "metrics_from"),
        fail(&mc(&["--warmup", "100"]), 2, "metrics_from"),
        fail(&mc(&["--speed", "20"]), 2, "--speed applies to iso8608 roads only"),
        fail(
            &["montecarlo", "--model", QC, "--samples", "4", "--t-end", "0.05", "--speed", "nan", "-o", "m.json"],
            2,
            "speed",
        ),
        fail(
            &["montecarlo", "--model", QC, "--samples", "4", "--t-end", "0.05", "--speed", "0", "-o", "m.json"],
            2,
            "speed",
        ),
        fail(
            &["montecarlo", "--model", QC, "--samples", "4", "--t-end", "0.05", "--speed", "1e308", "-o", "m.json"],
            2,
            "grid",
        ),
        fail(&vary("ks=normal(nan,1)"), 2, "--vary `ks=normal(nan,1)`"),
        fail(&vary("ks=normal(1,inf)"), 2, "--vary"),
        fail(&vary("ks=normal(1e400,1)"), 2, "--vary"),
        fail(&vary("ks=normal(38404,-5%)"), 2, "--vary"),
        pass(&vary("ks=uniform(38404,38404)")),
        fail(&vary("ks="), 2, "--vary `ks=`"),
        fail(&vary("=normal(1,2)"), 2, "has no parameter ``"),
        fail(&vary("ks=normal(1,2"), 2, "missing `)`"),
        fail(&vary("ks=normal((1,2))"), 2, "--vary"),
        fail(&vary("ks=normal(1,2,3)"), 2, "normal takes 2 numbers, got 3"),
        fail(&vary("ks=lognormal(-1,1)"), 2, "--vary"),
        fail(&mc(&["--vary", "ks=normal(38404,5%)", "ks=normal(1,1)"]), 2, "is varied twice"),
        fail(&mc(&["--vary", "ks=normal(38404,5%)", "--param", "ks=1"]), 2, "also fixed by --param"),
        case(&vary("ms=normal(439,100%)"), Want::FailWrites(1, "samples failed (the outputs list them)")),
        fail(&mc(&["--lanes", "0"]), 2, "--lanes must be 1, 4 or 8"),
        fail(&mc(&["--lanes", "3"]), 2, "--lanes must be 1, 4 or 8"),
        fail(&mc(&["--lanes", "18446744073709551615"]), 2, "--lanes must be 1, 4 or 8"),
        pass(&mc(&["--threads", "18446744073709551615"])),
        fail(&mc(&["--metrics", ""]), 2, "unknown metric ``"),
        fail(&mc(&["--metrics", "body_accel_rms,,"]), 2, "unknown metric ``"),
        fail(&mc(&["--seed", "18446744073709551616"]), 2, "invalid value"),
        fail(&mc(&["--csv", "m.json"]), 2, "are the same file"),
        fail(&mc(&["--csv", "x.png", "--plot", "x.png"]), 2, "are the same file"),
        fail(&mc(&["--plot", "x.csv"]), 2, "use a .png or .svg file name"),
        fail(
            &["montecarlo", "--model", QC, "--samples", "4", "--road", "csv:r_good.csv", "-o", "r_good.csv"],
            2,
            "may not overwrite an input",
        ),
        fail(
            &["montecarlo", "--model", QC, "--samples", "4", "--road", "csv:/dev/zero", "-o", "m.json"],
            2,
            "not a regular file",
        ),
        fail(&mc(&["--csv", "/dev/full"]), 2, "cannot write /dev/full: no space left"),
        fail(&mc(&["--csv", "fifo"]), 2, "no process is reading the FIFO"),
        fail(&["montecarlo", "--model", "", "--samples", "4", "-o", "m.json"], 2, "unknown model ``"),
    ]));
}
