//! Runs the built `mechgen` binary: every subcommand on good input (CSV headers and contents, plot file
//! signatures, the summary against the CSV), and every kind of bad input (exit status 2, one line on
//! stderr, no panic, and no output file or temporary file left behind).

use std::path::Path;
use std::process::{Command, Output};

/// Runs `mechgen args...` in `dir`.
fn mechgen(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mechgen")).args(args).current_dir(dir).output().expect("the binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts success with a quiet stderr (no progress bar off a terminal) and returns stdout.
fn ok(dir: &Path, args: &[&str]) -> String {
    let o = mechgen(dir, args);
    assert!(o.status.success(), "mechgen {args:?} failed: {}", stderr(&o));
    assert_eq!(stderr(&o), "", "mechgen {args:?} wrote to stderr");
    stdout(&o)
}

/// Asserts failure with status `code`, exactly one line on stderr that starts with `error: ` and
/// contains `needle`, nothing on stdout, and nothing left in `dir` but the files in `keep`.
fn fails(dir: &Path, code: i32, args: &[&str], needle: &str, keep: &[&str]) -> String {
    let o = mechgen(dir, args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(code), "mechgen {args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "mechgen {args:?}: not one line: {err:?}");
    assert!(err.starts_with("error: "), "{err}");
    assert!(err.contains(needle), "mechgen {args:?}: `{needle}` not in {err:?}");
    assert!(!err.contains("panicked") && !err.contains("RUST_BACKTRACE"), "{err}");
    assert_eq!(stdout(&o), "", "mechgen {args:?} printed to stdout");
    let mut left: Vec<String> = files(dir).into_iter().filter(|f| !keep.contains(&f.as_str())).collect();
    left.sort();
    assert!(left.is_empty(), "mechgen {args:?} left {left:?} behind");
    err
}

fn files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect()
}

/// A CSV file as its header and rows of numbers.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    let rows = lines.map(|l| l.split(',').map(|v| v.parse().unwrap_or_else(|_| panic!("`{v}` in {l}"))).collect());
    (header, rows.collect())
}

fn column(header: &[String], rows: &[Vec<f64>], name: &str) -> Vec<f64> {
    let j = header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    rows.iter().map(|r| r[j]).collect()
}

fn assert_png(path: &Path) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(bytes.len() > 1000 && bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{} is not a PNG", path.display());
}

fn assert_svg(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"), "{} is not an SVG", path.display());
}

fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

const QUARTER_CAR_HEADER: &str = "t [s],zs [m],zu [m],zs_dot [m/s],zu_dot [m/s],zs_ddot [m/s^2],zu_ddot [m/s^2],\
                                  zr [m],suspension_deflection [m],tyre_deflection [m],tyre_force [N],zr_dot [m/s]";

#[test]
fn models_lists_the_quarter_car_on_one_line() {
    let dir = tempdir();
    let text = ok(dir.path(), &["models"]);
    assert!(text.lines().all(|l| l.contains("coordinates: ") && l.contains("outputs: ")), "{text}");
    let line = text.lines().find(|l| l.starts_with("quarter-car-linear ")).expect("listed");
    for part in ["coordinates: zs, zu", "inputs: zr", "outputs: 3", "quarter car"] {
        assert!(line.contains(part), "{line}");
    }
    let text = ok(dir.path(), &["models", "--params"]);
    assert!(text.contains("--param ks=38404 N/m  suspension stiffness"), "{text}");
}

#[test]
fn simulate_on_the_paper_road_writes_csv_plot_and_summary() {
    let dir = tempdir();
    let d = dir.path();
    let say = ok(
        d,
        &[
            "simulate",
            "--model",
            "quarter-car-linear",
            "--road",
            "paper",
            "--output-interval",
            "0.01",
            "-o",
            "run.csv",
            "--plot",
            "run.png",
            "--summary",
            "run.json",
        ],
    );
    assert!(say.contains("wrote run.csv, run.png, run.json"), "{say}");
    let text = std::fs::read_to_string(d.join("run.csv")).unwrap();
    assert_eq!(text.lines().next(), Some(QUARTER_CAR_HEADER));
    let (header, rows) = read_csv(&d.join("run.csv"));
    // The paper road's default end is 50 s; the grid keeps round times.
    assert_eq!(rows.len(), 5001);
    let t = column(&header, &rows, "t [s]");
    assert_eq!((t[0], t[1], t[1500], t[5000]), (0.0, 0.01, 15.0, 50.0));
    let zs = column(&header, &rows, "zs [m]");
    let zr = column(&header, &rows, "zr [m]");
    // At rest before the bump, on the 50 mm step in between, back near 0 after the step down.
    assert!(zs[..1500].iter().all(|v| *v == 0.0));
    assert_eq!(zr[2500], 0.05);
    assert!((zs[3400] - 0.05).abs() < 1e-6, "{}", zs[3400]);
    assert!(zs[5000].abs() < 1e-6 && zr[5000] == 0.0, "{}", zs[5000]);
    // The suspension deflection output is zs - zu in every row.
    let zu = column(&header, &rows, "zu [m]");
    let defl = column(&header, &rows, "suspension_deflection [m]");
    assert!((0..rows.len()).all(|i| (defl[i] - (zs[i] - zu[i])).abs() < 1e-15));
    assert_png(&d.join("run.png"));

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("run.json")).unwrap()).unwrap();
    let s = &summary["coordinates"]["zs"];
    let csv_max = zs.iter().copied().fold(f64::MIN, f64::max);
    let csv_min = zs.iter().copied().fold(f64::MAX, f64::min);
    assert_eq!(s["max"].as_f64(), Some(csv_max));
    assert_eq!(s["min"].as_f64(), Some(csv_min));
    assert!(csv_max > 0.06 && csv_max < 0.08, "overshoot of the 50 mm step: {csv_max}");
    assert_eq!(summary["last_breakpoint"].as_f64(), Some(35.01));
    assert_eq!(summary["points"].as_u64(), Some(5001));
    assert_eq!(summary["method"]["integrator"], "dopri5");
    let settle = s["settling_time_2pct"].as_f64().unwrap();
    assert!(settle > 0.2 && settle < 5.0, "{settle}");
    let overshoot = s["overshoot"].as_f64().unwrap();
    assert!((overshoot - (s["final"].as_f64().unwrap() - csv_min)).abs() < 1e-15, "{overshoot}");
    let zs_ddot = column(&header, &rows, "zs_ddot [m/s^2]");
    let peak = zs_ddot.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert_eq!(s["peak_abs_acceleration"].as_f64(), Some(peak));
    let rms_zr = (zr.iter().map(|v| v * v).sum::<f64>() / zr.len() as f64).sqrt();
    assert!((summary["rms"]["zr"].as_f64().unwrap() - rms_zr).abs() < 1e-15);
}

#[test]
fn fixed_step_runs_take_parameters_and_plot_svg() {
    let dir = tempdir();
    let d = dir.path();
    let base = ["simulate", "--model", "quarter-car-linear", "--road", "step:t0=0.1,t1=0.11,h=0.02", "--t-end", "1.5"];
    let run = |extra: &[&str], out: &str| {
        let mut args: Vec<&str> = base.to_vec();
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--output-interval", "0.005", "-o", out]);
        ok(d, &args);
        read_csv(&d.join(out))
    };
    let (header, rk4) = run(&["--dt", "0.001", "--plot", "rk4.svg", "--summary", "rk4.json"], "rk4.csv");
    let (_, euler) = run(&["--integrator", "euler", "--dt", "0.0001"], "euler.csv");
    let (_, dopri) = run(&["--integrator", "dopri5", "--rtol", "1e-10"], "dopri.csv");
    let (_, soft) = run(&["--param", "ks=20000", "-p", "cs=1000"], "soft.csv");
    assert_eq!(header.join(","), QUARTER_CAR_HEADER);
    assert_eq!(rk4.len(), 301);
    assert_svg(&d.join("rk4.svg"));
    let zs = |rows: &[Vec<f64>]| column(&header, rows, "zs [m]");
    let worst = |a: &[f64], b: &[f64]| a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(worst(&zs(&rk4), &zs(&dopri)) < 1e-7, "rk4 vs dopri5: {}", worst(&zs(&rk4), &zs(&dopri)));
    assert!(worst(&zs(&euler), &zs(&dopri)) < 1e-4, "euler vs dopri5: {}", worst(&zs(&euler), &zs(&dopri)));
    assert!(worst(&zs(&soft), &zs(&dopri)) > 1e-3, "the parameters changed nothing");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("rk4.json")).unwrap()).unwrap();
    assert_eq!(summary["method"], serde_json::json!({"integrator": "rk4", "dt": 0.001}));
    assert_eq!(summary["parameters"]["ks"].as_f64(), Some(38404.0));
    assert_eq!(summary["steps"].as_u64(), Some(1500));
}

#[test]
fn sweep_writes_every_output_against_wheel_travel() {
    let dir = tempdir();
    let d = dir.path();
    ok(d, &["sweep", "--model", "quarter-car-linear", "-o", "sweep.csv", "--plot", "sweep.png"]);
    let (header, rows) = read_csv(&d.join("sweep.csv"));
    assert_eq!(header.join(","), "zu [m],suspension_deflection [m],tyre_deflection [m],tyre_force [N]");
    assert_eq!(rows.len(), 201);
    let zu = column(&header, &rows, "zu [m]");
    assert_eq!((zu[0], zu[100], zu[150], zu[200]), (-0.1, 0.0, 0.05, 0.1));
    let defl = column(&header, &rows, "suspension_deflection [m]");
    assert!((0..201).all(|i| defl[i] == -zu[i]), "zs = 0 throughout");
    assert_png(&d.join("sweep.png"));
    ok(d, &["sweep", "--model", "quarter-car-linear", "--zu", "-0.05:0.05", "--n", "11", "-o", "small.csv"]);
    let (_, rows) = read_csv(&d.join("small.csv"));
    assert_eq!(rows.iter().map(|r| r[0]).collect::<Vec<_>>()[..3], [-0.05, -0.04, -0.03]);
}

/// Each registered model's name and outputs, from `mechgen models --params`.
fn registered(dir: &Path) -> Vec<(String, Vec<String>)> {
    let text = ok(dir, &["models", "--params"]);
    let mut models: Vec<(String, Vec<String>)> = Vec::new();
    for line in text.lines() {
        if let Some(outputs) = line.strip_prefix("    outputs: ") {
            let last = models.last_mut().expect("a model line comes first");
            last.1 = outputs.split(", ").map(str::to_string).collect();
        } else if !line.starts_with(' ') {
            models.push((line.split_whitespace().next().unwrap().to_string(), Vec::new()));
        }
    }
    models
}

#[test]
fn figures_draws_what_the_registered_models_allow_and_notes_the_rest() {
    let dir = tempdir();
    let out = dir.path().join("figs");
    let models = registered(dir.path());
    let say = ok(dir.path(), &["figures", "-o", "figs"]);
    for stem in ["fig6", "fig7"] {
        assert_png(&out.join(format!("{stem}.png")));
        assert_svg(&out.join(format!("{stem}.svg")));
        assert!(say.contains(&format!("{stem}: ")), "{say}");
    }
    let (header, rows) = read_csv(&out.join("fig6.csv"));
    assert_eq!(&header[..2], ["t [s]", "zr [m]"]);
    assert!(header.contains(&"zs:quarter-car-linear [m]".to_string()), "{header:?}");
    assert_eq!(header.len(), 2 + models.len(), "every model has zs: {header:?}");
    assert_eq!(rows.len(), 5001);
    let (header, rows) = read_csv(&out.join("fig7.csv"));
    let j = header.iter().position(|h| h == "zs_ddot:quarter-car-linear [mm/s^2]").expect("quarter car in fig7");
    let peak = rows.iter().map(|r| r[j]).fold(f64::MIN, f64::max);
    assert!(peak > 10_000.0 && peak < 30_000.0, "peak sprung-mass acceleration {peak} mm/s^2");
    for (stem, output, column, unit) in
        [("fig8", "beta", "camber", "deg"), ("fig9", "ytl", "track_width_variation", "m")]
    {
        let able: Vec<&str> =
            models.iter().filter(|(_, outs)| outs.iter().any(|o| o == output)).map(|(n, _)| n.as_str()).collect();
        if able.is_empty() {
            assert!(say.contains(&format!("{stem}: skipped: no registered model has")), "{say}");
            assert!(!out.join(format!("{stem}.png")).exists());
            continue;
        }
        assert_png(&out.join(format!("{stem}.png")));
        assert_svg(&out.join(format!("{stem}.svg")));
        let (header, rows) = read_csv(&out.join(format!("{stem}.csv")));
        assert_eq!(header[0], "zu [m]");
        for name in &able {
            assert!(header.contains(&format!("{column}:{name} [{unit}]")), "{stem}: {header:?}");
        }
        assert_eq!(rows.len(), 201);
    }
    // The shipped double wishbone's kinematic curves over its domain, in the units the figure shows.
    assert!(models.iter().any(|(name, _)| name == "double-wishbone"), "{models:?}");
    assert!(say.contains("double-wishbone: kinematic curves against wheel travel (double-wishbone): "), "{say}");
    assert_png(&out.join("double-wishbone.png"));
    assert_svg(&out.join("double-wishbone.svg"));
    let (header, rows) = read_csv(&out.join("double-wishbone.csv"));
    assert_eq!(
        header.join(","),
        "wheel_travel [mm],beta [deg],ytl [mm],yc_shift [mm],rc_height [mm],motion_ratio [1],wheel_rate [N/m]"
    );
    assert_eq!(rows.len(), 241);
    assert_eq!((rows[0][0], rows[120][0], rows[240][0]), (-120.0, 0.0, 120.0));
    // At the design position the camber, the track change and the wheel-centre shift are zero.
    for j in 1..4 {
        assert!(rows[120][j].abs() < 1e-9, "{}: {}", header[j], rows[120][j]);
    }
}

#[test]
fn the_paper_model_has_the_mcpherson_columns_and_its_kinematics() {
    let dir = tempdir();
    let d = dir.path();
    let args = ["simulate", "--model", "mcpherson-paper", "--t0", "14.9", "--t-end", "15.5", "-o", "p.csv"];
    ok(d, &[&args[..], &["--plot", "p.png"]].concat());
    let (header, rows) = read_csv(&d.join("p.csv"));
    assert_eq!(
        header.join(","),
        "t [s],zs [m],zu [m],zs_dot [m/s],zu_dot [m/s],zs_ddot [m/s^2],zu_ddot [m/s^2],zr [m],\
         yc [m],beta [rad],theta [rad],l [m],ytl [m],zr_dot [m/s]"
    );
    assert_eq!(rows[0][8], 0.4279, "yc at rest is YC0");
    assert_png(&d.join("p.png"));
    ok(d, &["sweep", "--model", "mcpherson-paper", "--n", "21", "-o", "s.csv"]);
    let (header, rows) = read_csv(&d.join("s.csv"));
    assert_eq!(header.join(","), "zu [m],yc [m],beta [rad],theta [rad],l [m],ytl [m],motion_ratio [1]");
    // The paper's strut length depends on zs only (docs/mcpherson.md#why-the-printed-model-is-degenerate): no motion ratio.
    assert!(rows.iter().all(|r| r[6].abs() < 1e-12), "{rows:?}");
    // Camber rate 1/e = -5.590 rad/m.
    let rate = (rows[20][2] - rows[0][2]) / 0.2;
    assert!((rate + 5.590).abs() < 1e-3, "{rate}");
    fails(
        d,
        2,
        &["simulate", "--model", "mcpherson-paper", "-p", "r=0.3", "-o", "x.csv"],
        "has no parameter `r`",
        &["p.csv", "p.png", "s.csv"],
    );
}

#[test]
fn help_and_version_succeed() {
    let dir = tempdir();
    let help = ok(dir.path(), &["--help"]);
    for word in ["models", "simulate", "sweep", "figures", "Exit status"] {
        assert!(help.contains(word), "{help}");
    }
    let help = ok(dir.path(), &["simulate", "--help"]);
    for word in ["--road <SPEC>", "--dt <S>", "--integrator <METHOD>", "--param <NAME=VALUE>", "iso8608"] {
        assert!(help.contains(word), "{help}");
    }
    assert!(ok(dir.path(), &["--version"]).starts_with("mechgen "));
}

const SIM: [&str; 4] = ["simulate", "--model", "quarter-car-linear", "-o"];

fn sim<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut args: Vec<&str> = SIM.to_vec();
    args.push("out.csv");
    args.extend_from_slice(&["--t-end", "0.2"]);
    args.extend_from_slice(extra);
    args
}

#[test]
fn bad_models_parameters_and_options_are_one_line_errors_with_status_2() {
    let dir = tempdir();
    let d = dir.path();
    let cases: &[(&[&str], &str)] = &[
        (&["simulate", "--model", "nope", "-o", "out.csv"], "unknown model `nope` (known models: "),
        (&sim(&["--param", "kk=1"]), "has no parameter `kk` (parameters: ms, mu, ks, cs, kt, ct)"),
        (&sim(&["--param", "ks"]), "--param `ks` is not of the form name=value"),
        (&sim(&["--param", "ks=soft"]), "--param ks: `soft` is not a number"),
        (&sim(&["--param", "ks=inf"]), "must be finite"),
        (&sim(&["--dt", "0"]), "--dt must be positive and finite, got 0"),
        (&sim(&["--dt", "-0.001"]), "--dt must be positive and finite, got -0.001"),
        (&sim(&["--dt", "nan"]), "--dt must be positive and finite, got NaN"),
        (&sim(&["--dt", "inf", "--integrator", "euler"]), "--dt must be positive and finite, got inf"),
        (&sim(&["--dt", "0.001", "--integrator", "dopri5"]), "--dt applies to rk4 and euler"),
        (&sim(&["--rtol", "0"]), "--rtol must be positive and finite"),
        (&sim(&["--rtol", "1e-6", "--integrator", "rk4"]), "--rtol and --atol apply to dopri5"),
        (&sim(&["--dt", "0.001", "--rtol", "1e-6"]), "cannot be used with"),
        (&sim(&["--t0", "1"]), "--t-end must be finite and after --t0 = 1, got 0.2"),
        (&sim(&["--output-interval", "0"]), "--output-interval must be positive and finite"),
        (&sim(&["--output-interval", "1e-12"]), "recorded points, more than the limit of 1e7"),
        (&sim(&["--integrator", "rk5"]), "invalid value 'rk5' for '--integrator <METHOD>'"),
        (&sim(&["--dt", "fast"]), "invalid value 'fast' for '--dt <S>'"),
        (&sim(&["--t_end", "1"]), "unexpected argument '--t_end' found"),
        (&["simulate", "--model", "quarter-car-linear"], "required arguments were not provided: --output <OUT.csv>"),
        (&["simulate", "-o", "out.csv", "--model"], "a value is required for '--model <NAME>'"),
        (&["frobnicate"], "unrecognized subcommand 'frobnicate'"),
        (
            &["sweep", "--model", "quarter-car-linear", "--zu", "0.1:-0.1", "-o", "out.csv"],
            "--zu `0.1:-0.1` is not a range",
        ),
        (&["sweep", "--model", "quarter-car-linear", "--n", "2", "-o", "out.csv"], "--n must be at least 3"),
        (&["sweep", "--model", "nope", "-o", "out.csv"], "unknown model `nope`"),
        (&["sweep", "--model", "quarter-car-linear", "-p", "zz=1", "-o", "out.csv"], "has no parameter `zz`"),
    ];
    for (args, needle) in cases {
        fails(d, 2, args, needle, &[]);
    }
    // Usage errors point to the help of their subcommand.
    let err = fails(d, 2, &sim(&["--t_end", "1"]), "similar argument exists: '--t-end'", &[]);
    assert!(err.contains("see `mechgen simulate --help`"), "{err}");
}

#[test]
fn bad_road_specs_and_road_files_are_one_line_errors_with_status_2() {
    let dir = tempdir();
    let d = dir.path();
    std::fs::write(d.join("bad.csv"), "t,z\n0,0\n1,oops\n").unwrap();
    std::fs::write(d.join("backwards.csv"), "t,z\n0,0\n2,0.1\n1,0\n").unwrap();
    let keep = ["bad.csv", "backwards.csv"];
    let cases: &[(&str, &str)] = &[
        ("gravel", "road `gravel`: unknown road kind `gravel` (known: paper, flat"),
        ("step:t0=15,h=0.05", "step: missing parameter `t1`"),
        ("step:t0=2,t1=1,h=0.05", "invalid step road: t1 = 1 must be after t0"),
        ("paper+", "empty road spec"),
        ("csv:missing.csv", "cannot read road profile missing.csv"),
        ("csv:bad.csv", "road profile bad.csv, line 3"),
        ("csv:backwards.csv", "is not after the previous one"),
    ];
    for (spec, needle) in cases {
        fails(d, 2, &sim(&["--road", spec]), needle, &keep);
    }
    fails(d, 2, &sim(&["--road", "paper", "--road", "flat"]), "has 1 input(s) (zr) but 2 --road spec(s)", &keep);
    // A good CSV road works.
    std::fs::write(d.join("good.csv"), "t,z\n0,0\n0.1,0.01\n10,0.01\n").unwrap();
    ok(d, &sim(&["--road", "csv:good.csv"]));
    let (header, rows) = read_csv(&d.join("out.csv"));
    assert_eq!(column(&header, &rows, "zr [m]")[100], 0.01);
}

#[test]
fn unwritable_outputs_fail_before_the_run_and_leave_nothing_behind() {
    let dir = tempdir();
    let d = dir.path();
    std::fs::create_dir(d.join("sub")).unwrap();
    std::fs::write(d.join("file"), "not a directory").unwrap();
    let keep = ["sub", "file"];
    fails(
        d,
        2,
        &[&SIM[..], &["no/such/dir/out.csv"]].concat(),
        "cannot write no/such/dir/out.csv: directory no/such/dir does not exist",
        &keep,
    );
    fails(d, 2, &[&SIM[..], &["sub"]].concat(), "cannot write sub: it is a directory", &keep);
    // Neither the CSV nor the summary appears when the plot cannot be written.
    fails(d, 2, &sim(&["--summary", "s.json", "--plot", "no/plot.png"]), "cannot write no/plot.png", &keep);
    fails(d, 2, &sim(&["--plot", "run.jpg"]), "cannot plot to run.jpg: use a .png or .svg file name", &keep);
    fails(d, 2, &sim(&["--summary", "file/s.json"]), "cannot write file/s.json", &keep);
    fails(d, 2, &["sweep", "--model", "quarter-car-linear", "-o", "no/s.csv"], "cannot write no/s.csv", &keep);
    fails(d, 2, &["figures", "-o", "file"], "cannot write figures to file: it is not a directory", &keep);
    assert!(files(&d.join("sub")).is_empty());
}

#[test]
fn a_numerical_failure_names_the_time_and_the_state_with_status_1() {
    let dir = tempdir();
    let d = dir.path();
    // Semi-implicit Euler at 50 ms is far beyond the stability limit of the 90 rad/s wheel hop.
    let args = [
        &SIM[..],
        &["out.csv", "--road", "step:t0=0.1,t1=0.2,h=0.05", "--integrator", "euler", "--dt", "0.05"],
        &["--t-end", "1000", "--output-interval", "0.05", "--plot", "out.png", "--summary", "out.json"],
    ]
    .concat();
    let err = fails(d, 1, &args, "simulation of quarter-car-linear failed: the ", &[]);
    // The model reports the non-finite acceleration (or the driver the non-finite state), with the
    // last accepted state.
    assert!(err.contains("non-finite"), "{err}");
    for part in [" at t = ", " s: zs = ", ", zu = ", ", zs_dot = ", ", zu_dot = "] {
        assert!(err.contains(part), "{part} not in {err}");
    }
}

#[test]
fn existing_outputs_are_replaced_whole_and_kept_when_a_run_fails() {
    let dir = tempdir();
    let d = dir.path();
    std::fs::write(d.join("out.csv"), "old").unwrap();
    fails(d, 2, &sim(&["--dt", "0"]), "--dt must be positive", &["out.csv"]);
    assert_eq!(std::fs::read_to_string(d.join("out.csv")).unwrap(), "old");
    ok(d, &sim(&[]));
    let text = std::fs::read_to_string(d.join("out.csv")).unwrap();
    assert!(text.starts_with(QUARTER_CAR_HEADER) && text.lines().count() == 202, "{}", text.lines().count());
    assert_eq!(files(d), ["out.csv"]);
}

#[test]
fn eval_prints_accelerations_and_outputs_at_given_states() {
    let dir = tempdir();
    let d = dir.path();
    std::fs::write(d.join("states.csv"), "zr_dot,zr,zu_dot,zs_dot,zu,zs\n0,0,0,0,0,0\n0,0.01,0,0,0,0.02\n").unwrap();
    let text = ok(d, &["eval", "--model", "quarter-car-linear", "--states", "states.csv"]);
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "zs [m],zu [m],zs_dot [m/s],zu_dot [m/s],zr [m],zr_dot [m/s],zs_ddot [m/s^2],zu_ddot [m/s^2],\
             suspension_deflection [m],tyre_deflection [m],tyre_force [N],status"
        )
    );
    assert_eq!(lines.next(), Some("0,0,0,0,0,0,0,0,0,0,0,ok"));
    // zs'' = -ks zs / ms; zu'' = (ks zs + kt zr) / mu; the tyre pushes with kt zr.
    let line = lines.next().unwrap();
    let row: Vec<f64> = line.strip_suffix(",ok").unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    assert!((row[6] + 38404.0 * 0.02 / 439.4).abs() < 1e-12, "{row:?}");
    assert!((row[7] - (38404.0 * 0.02 + 310000.0 * 0.01) / 42.3).abs() < 1e-9, "{row:?}");
    ok(d, &["eval", "--model", "quarter-car-linear", "--states", "states.csv", "-o", "out.csv"]);
    assert_eq!(std::fs::read_to_string(d.join("out.csv")).unwrap(), text);
    std::fs::write(d.join("short.csv"), "zs,zu\n0,0\n").unwrap();
    let keep = ["states.csv", "out.csv", "short.csv"];
    fails(d, 2, &["eval", "--model", "nope", "--states", "states.csv"], "unknown model `nope`", &keep);
    fails(d, 2, &["eval", "--model", "quarter-car-linear", "--states", "none.csv"], "cannot read none.csv", &keep);
    fails(d, 2, &["eval", "--model", "quarter-car-linear", "--states", "short.csv"], "missing column `zs_dot`", &keep);
    // Headers may carry units, which must be the model's.
    std::fs::write(d.join("units.csv"), "zs [m],zu [m],zs_dot [m/s],zu_dot,zr [m],zr_dot [m/s]\n0,0,0,0,0.01,0\n")
        .unwrap();
    let text = ok(d, &["eval", "--model", "quarter-car-linear", "--states", "units.csv"]);
    assert!(text.starts_with("zs [m],zu [m],zs_dot [m/s],zu_dot [m/s],zr [m],zr_dot [m/s],zs_ddot [m/s^2]"), "{text}");
    std::fs::write(d.join("mm.csv"), "zs [mm],zu,zs_dot,zu_dot,zr,zr_dot\n0,0,0,0,0,0\n").unwrap();
    let keep = ["states.csv", "out.csv", "short.csv", "units.csv", "mm.csv"];
    let args = ["eval", "--model", "quarter-car-linear", "--states", "mm.csv"];
    fails(d, 2, &args, "column `zs [mm]` is in the wrong unit: the model takes zs in m", &keep);
}

#[test]
fn eval_reads_back_what_simulate_writes() {
    let dir = tempdir();
    let d = dir.path();
    let args = ["simulate", "--model", "quarter-car-linear", "--road", "sine:amp=0.01,freq=2", "--t-end", "0.5"];
    ok(d, &[&args[..], &["--output-interval", "0.1", "-o", "run.csv"]].concat());
    let (header, rows) = read_csv(&d.join("run.csv"));
    ok(d, &["eval", "--model", "quarter-car-linear", "--states", "run.csv", "-o", "eval.csv"]);
    let text = std::fs::read_to_string(d.join("eval.csv")).unwrap();
    assert_eq!(text.lines().count(), rows.len() + 1);
    let eval_header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let acc = eval_header.iter().position(|h| *h == "zs_ddot [m/s^2]").expect("zs_ddot in eval");
    let sim = column(&header, &rows, "zs_ddot [m/s^2]");
    for (line, want) in text.lines().skip(1).zip(sim) {
        let got: f64 = line.split(',').nth(acc).unwrap().parse().unwrap();
        assert!((got - want).abs() <= 1e-9 * want.abs().max(1.0), "{got} vs {want}");
    }
}

#[test]
fn generate_emits_the_shipped_declaration() {
    let dir = tempdir();
    let d = dir.path();
    let mech = Path::new(env!("CARGO_MANIFEST_DIR")).join("generated/models/mcpherson_paper.mech");
    let mech = mech.to_str().unwrap();
    let code = ok(d, &["generate", mech]);
    assert!(code.starts_with("// Generated by `mechgen generate "), "{}", &code[..200.min(code.len())]);
    assert!(code.contains("pub mod mcpherson_paper"));
    ok(d, &["generate", mech, "-o", "paper.rs"]);
    assert!(std::fs::read_to_string(d.join("paper.rs")).unwrap().contains("pub mod mcpherson_paper"));
    fails(d, 2, &["generate", "none.mech"], "cannot read none.mech", &["paper.rs"]);
}

/// The arguments of a small Monte-Carlo study of the paper model, then `extra`.
fn montecarlo<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["montecarlo", "--model", "mcpherson-paper", "--samples", "16", "--seed", "3", "--t-end", "1"];
    args.extend_from_slice(extra);
    args
}

/// A per-sample CSV as its header and rows of text fields.
fn read_text_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    (header, lines.map(|l| l.split(',').map(str::to_string).collect()).collect())
}

#[test]
fn montecarlo_writes_the_summary_the_samples_and_the_histograms() {
    let dir = tempdir();
    let d = dir.path();
    let vary = ["--vary", "ks=normal(38404,5%)", "ms=uniform(400,480)", "--road", "iso8608:C", "--speed", "20"];
    let outputs = ["--threads", "2", "-o", "mc.json", "--csv", "mc.csv", "--plot", "mc.png"];
    let line = ok(d, &montecarlo(&[&vary[..], &outputs[..]].concat()));
    assert!(line.starts_with("mcpherson-paper: 16 samples x 1000 steps in "), "{line}");
    assert!(line.contains(", 0 failed; wrote mc.json, mc.csv, mc.png") && line.lines().count() == 1, "{line}");
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("mc.json")).unwrap()).unwrap();
    for key in ["model", "samples", "seed", "vary", "road", "speed", "t_end", "dt", "threads", "lanes"] {
        assert!(s.get(key).is_some(), "no `{key}` in the summary");
    }
    assert_eq!(
        (s["model"].as_str(), s["samples"].as_u64(), s["seed"].as_u64()),
        (Some("mcpherson-paper"), Some(16), Some(3))
    );
    assert_eq!(s["vary"]["ks"], "normal(38404,5%)");
    assert_eq!((s["speed"].as_f64(), s["t_end"].as_f64(), s["dt"].as_f64()), (Some(20.0), Some(1.0), Some(0.001)));
    assert_eq!((s["failures"].as_u64(), s["steps_per_sample"].as_u64()), (Some(0), Some(1000)));
    assert!(s["wall_time_s"].as_f64().unwrap() > 0.0);
    for key in ["samples_per_s", "sample_steps_per_s"] {
        assert!(s["throughput"][key].as_f64().unwrap() > 0.0, "{key}");
    }
    let metrics = ["body_accel_rms", "body_accel_wk_rms", "tyre_load_rms", "suspension_travel_max", "camber_rms"];
    for m in metrics {
        let stat = |k: &str| s["metrics"][m][k].as_f64().unwrap_or_else(|| panic!("{m}.{k}"));
        for k in ["mean", "std", "p5", "p50", "p95", "min", "max"] {
            assert!(stat(k).is_finite(), "{m}.{k}");
        }
        assert!(stat("min") <= stat("p5") && stat("p5") <= stat("p50") && stat("p50") <= stat("p95"), "{m}");
        assert!(stat("p95") <= stat("max") && stat("min") > 0.0 && stat("std") > 0.0, "{m}");
    }
    let (header, rows) = read_text_csv(&d.join("mc.csv"));
    let mut expected = vec!["sample", "ks [N/m]", "ms [kg]"];
    expected.extend(["body_accel_rms [m/s^2]", "body_accel_wk_rms [m/s^2]", "tyre_load_rms [N]"]);
    expected.extend(["suspension_travel_max [m]", "camber_rms [rad]", "status", "t_fail [s]"]);
    assert_eq!(header, expected);
    assert_eq!(rows.len(), 16);
    let number = |r: &Vec<String>, j: usize| r[j].parse::<f64>().unwrap();
    for (i, r) in rows.iter().enumerate() {
        assert_eq!((r[0].parse::<usize>().unwrap(), r[8].as_str(), r[9].as_str()), (i, "ok", ""));
        assert!((number(r, 1) / 38404.0 - 1.0).abs() < 0.3 && (400.0..=480.0).contains(&number(r, 2)), "{r:?}");
    }
    let mean = rows.iter().map(|r| number(r, 3)).sum::<f64>() / 16.0;
    assert!((mean / s["metrics"]["body_accel_rms"]["mean"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert_png(&d.join("mc.png"));
    // The same seed on one thread in scalar lanes gives the same samples, digit for digit.
    ok(
        d,
        &montecarlo(&[&vary[..], &["--threads", "1", "--lanes", "1", "-o", "one.json", "--csv", "one.csv"]].concat()),
    );
    assert_eq!(std::fs::read(d.join("one.csv")).unwrap(), std::fs::read(d.join("mc.csv")).unwrap());
    // And on the portable SIMD path (the default is the widest this CPU has).
    ok(d, &montecarlo(&[&vary[..], &["--simd", "portable", "-o", "sse.json", "--csv", "sse.csv"]].concat()));
    assert_eq!(std::fs::read(d.join("sse.csv")).unwrap(), std::fs::read(d.join("mc.csv")).unwrap());
}

#[test]
fn montecarlo_bad_input_is_one_line_with_status_2() {
    let dir = tempdir();
    let d = dir.path();
    let o = ["-o", "mc.json", "--csv", "mc.csv"];
    fails(d, 2, &montecarlo(&["--vary", "kk=normal(1,2)", o[0], o[1]]), "no parameter `kk`", &[]);
    fails(d, 2, &montecarlo(&["--vary", "ks=normal(38404)", o[0], o[1]]), "normal takes 2 numbers", &[]);
    fails(d, 2, &montecarlo(&["--vary", "ks=beta(1,2)", o[0], o[1]]), "unknown distribution `beta`", &[]);
    fails(d, 2, &montecarlo(&["--vary", "ms=uniform(480,400)", o[0], o[1]]), "lo <= hi", &[]);
    fails(d, 2, &montecarlo(&["--road", "iso8608:C,seed=2", o[0], o[1]]), "seed comes from --seed", &[]);
    fails(d, 2, &montecarlo(&["--metrics", "camber", o[0], o[1]]), "unknown metric `camber`", &[]);
    fails(d, 2, &montecarlo(&["--simd", "sse9", o[0], o[1]]), "unknown SIMD path `sse9`", &[]);
    let qc =
        ["montecarlo", "--model", "quarter-car-linear", "--samples", "4", "--metrics", "camber_rms", "-o", "x.json"];
    fails(d, 2, &qc, "needs an output `beta`", &[]);
}

#[test]
fn montecarlo_lists_failed_samples_and_exits_with_status_1() {
    let dir = tempdir();
    let d = dir.path();
    // A standard deviation as large as the mean gives some samples a negative sprung mass.
    let o = mechgen(d, &montecarlo(&["--vary", "ms=normal(439,100%)", "-o", "mc.json", "--csv", "mc.csv"]));
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: ") && err.contains("samples failed (the outputs list them)"), "{err}");
    assert!(err.contains("did not run: parameter `ms` = -") && err.contains("is outside its range (0, inf)"), "{err}");
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("mc.json")).unwrap()).unwrap();
    let failures = s["failures"].as_u64().unwrap();
    assert!(failures > 0 && failures < 16, "{failures}");
    assert_eq!(s["failed_samples"].as_array().unwrap().len() as u64, failures);
    assert!(s["failed_samples"][0]["sample"].as_u64().is_some());
    let (_, rows) = read_text_csv(&d.join("mc.csv"));
    let failed = rows.iter().filter(|r| r[r.len() - 2] != "ok").count() as u64;
    assert_eq!(failed, failures);
}

#[test]
fn bench_json_is_one_object_with_the_figures_and_the_job() {
    let dir = tempdir();
    let d = dir.path();
    let out = ok(d, &["bench", "--model", "mcpherson-paper", "--json", "--quick"]);
    assert_eq!(out.lines().count(), 1, "{out}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let object = v.as_object().unwrap();
    let mut keys: Vec<&str> = object.keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(
        keys,
        [
            "batch_sample_steps_per_s",
            "batch_sample_steps_per_s_1t",
            "engine_overhead",
            "job",
            "lanes",
            "rhs_bare_ns",
            "rhs_ns",
            "rk4_step_lanes_ns",
            "rk4_step_ns",
            "rk4_step_road_ns",
            "simd",
            "threads"
        ]
    );
    for (k, value) in object.iter().filter(|(k, _)| k.ends_with("_ns") || k.ends_with("_per_s") || k.ends_with("_1t")) {
        let x = value.as_f64().unwrap_or_else(|| panic!("{k} is not a number"));
        assert!(x.is_finite() && x > 0.0, "{k} = {x}");
    }
    assert_eq!(v["job"]["name"], "step");
    let description = v["job"]["description"].as_str().unwrap();
    assert!(description.contains("ms, mu, ks, bs, kt, ktl, bt uniform within +-10 %"), "{description}");
    assert!(description.contains("step:t0=1,t1=1.01,h=0.05+step:t0=6,t1=6.01,h=-0.05"), "{description}");
    // A hand-written model has no bare rhs; the iso job; a changed job says so.
    let out = ok(d, &["bench", "--model", "quarter-car-linear", "--json", "--quick", "--job", "iso", "--lanes", "4"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["rhs_bare_ns"].is_null());
    assert_eq!(v["job"]["name"], "iso");
    assert_eq!(v["lanes"], 4);
    let out = ok(d, &["bench", "--model", "mcpherson-paper", "--json", "--quick", "--road", "sine:amp=0.01,freq=2"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["job"]["name"], "step*");
    assert!(v["job"]["description"].as_str().unwrap().ends_with("[changed: road sine:amp=0.01,freq=2]"));
    let table = ok(d, &["bench", "--model", "quarter-car-linear", "--quick"]);
    assert!(table.starts_with("quarter-car-linear:") && table.contains("rk4_step_road_ns"), "{table}");
    fails(d, 2, &["bench", "--model", "nope"], "unknown model `nope`", &[]);
    fails(d, 2, &["bench", "--model", "mcpherson-paper", "--job", "ramp"], "known: step, iso", &[]);
    fails(d, 2, &["bench", "--model", "mcpherson-paper", "--lanes", "3"], "--lanes must be 1, 4 or 8", &[]);
    fails(d, 2, &["bench", "--model", "mcpherson-paper", "--simd", "neon"], "unknown SIMD path `neon`", &[]);
    fails(d, 2, &["bench", "--model", "mcpherson-paper", "--threads", "100000"], "cores", &[]);
    fails(d, 2, &["bench", "--model", "mcpherson-paper", "--samples", "0"], "--samples must be", &[]);
    fails(d, 2, &["bench", "--model", "mcpherson-paper", "--t-end", "-1"], "--t-end must be positive", &[]);
    fails(d, 2, &["bench", "--model", "mcpherson-paper", "--metrics", "speed"], "unknown metric", &[]);
    fails(d, 2, &["bench", "--model", "mcpherson-paper", "--road", "iso8608:Z"], "road class", &[]);
    fails(d, 2, &["bench", "--model", "mcpherson-paper", "--samples", "1000000", "--t-end", "1000"], "limit", &[]);
}

#[test]
fn eval_reports_states_outside_the_domain_in_a_status_column_and_exits_1() {
    let dir = tempdir();
    let d = dir.path();
    std::fs::write(
        d.join("states.csv"),
        "zs,zu,zs_dot,zu_dot,zr,zr_dot\n0,0.1,0,0,0,0\n0,0.25,0,0,0,0\n0.1,-0.15,0,0,0,0\n",
    )
    .unwrap();
    let mech = Path::new(env!("CARGO_MANIFEST_DIR")).join("generated/models/mcpherson_exact.mech");
    let mut texts = Vec::new();
    for source in [["--model", "mcpherson-exact"], ["--mech", mech.to_str().unwrap()]] {
        let args = ["eval", source[0], source[1], "--states", "states.csv", "-o", "out.csv"];
        let o = mechgen(d, &args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains("2 of 3 states are not ok") && err.contains("row 3 (out_of_domain"), "{err}");
        // The output is written whole: every row, each with its status.
        let text = std::fs::read_to_string(d.join("out.csv")).unwrap();
        let status: Vec<&str> = text.lines().map(|l| l.rsplit(',').next().unwrap()).collect();
        // 0.25 m of bump or rebound is beyond where the certified pose solve finds the pose, too.
        assert_eq!(status, ["status", "ok", "out_of_domain+singular", "out_of_domain+singular"], "{text}");
        texts.push(text);
    }
    // The interpreter applies the same checks as the emitted solver, and gives the same numbers where
    // the state is OK (outside, the values are flagged and need not agree to the last bit).
    let ok_rows = |t: &str| {
        t.lines().filter(|l| l.ends_with(",ok") || l.ends_with(",status")).map(str::to_string).collect::<Vec<_>>()
    };
    assert_eq!(ok_rows(&texts[0]), ok_rows(&texts[1]));
}

#[test]
fn generate_refuses_a_domain_the_mechanism_cannot_reach() {
    let dir = tempdir();
    let d = dir.path();
    let decl = "model bead;\ncoordinates x in -1.2..1.2;\nparameter m: \"kg\" = 1;\nconstant r: \"m\" = 1;\ndependent y = r;\nconstraint x^2 + y^2 = r^2;\nkinetic = 1/2*m*(x_dot^2 + y_dot^2);\n";
    std::fs::write(d.join("bead.mech"), decl).unwrap();
    let err = fails(
        d,
        2,
        &["generate", "bead.mech", "-o", "bead.rs"],
        "bead.mech:6:1: the pose is not certified",
        &["bead.mech"],
    );
    assert!(err.contains("at x = 1.00") && err.contains("narrow the domain"), "{err}");
    // Narrowed, it generates: the closed form y = sqrt(1 - x^2), certified.
    std::fs::write(d.join("bead.mech"), decl.replace("-1.2..1.2", "-0.9..0.9")).unwrap();
    ok(d, &["generate", "bead.mech", "-o", "bead.rs"]);
    assert!(std::fs::read_to_string(d.join("bead.rs")).unwrap().contains("closed form then 0 Newton step(s)"));
}
