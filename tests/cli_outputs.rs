//! The rules for outputs (src/cli/output.rs), signals (src/cli/interrupt.rs), the resource limits
//! (src/cli/limits.rs) and bare `mechgen`, on the built binary: one test per rule. Each passes as
//! root and as a normal user.

#[path = "common/run.rs"]
mod run;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use run::{fails, files, mechgen, mkfifo, ok, permissions_bind, temps};

/// A short quarter-car run writing `out` (`-o`), then `extra`.
fn sim<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["simulate", "--model", "quarter-car-linear", "--t-end", "0.2", "-o", out];
    args.extend_from_slice(extra);
    args
}

fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("a temporary directory")
}

#[cfg(unix)]
fn is_char_device(path: &Path) -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_char_device())
}

#[test]
fn character_devices_are_written_in_place_and_never_replaced() {
    let dir = tempdir();
    let d = dir.path();
    let say = ok(d, &sim("/dev/null", &["--summary", "s.json"]));
    assert!(say.contains("wrote /dev/null, s.json"), "{say}");
    assert!(is_char_device(Path::new("/dev/null")), "/dev/null is still a device");
    std::fs::remove_file(d.join("s.json")).expect("the summary was written");
    // A device that fails on write fails the command, and the other outputs are not written either.
    fails(d, 2, &sim("/dev/full", &["--summary", "s.json"]), "cannot write /dev/full: no space left", &[]);
    assert!(is_char_device(Path::new("/dev/full")), "/dev/full is still a device");
    // Through a symbolic link whose name gives the plot format.
    std::os::unix::fs::symlink("/dev/null", d.join("null.png")).expect("symlink");
    ok(d, &sim("out.csv", &["--plot", "null.png"]));
    assert!(is_char_device(Path::new("/dev/null")));
    assert_eq!(files(d), ["null.png", "out.csv"]);
}

#[test]
fn a_fifo_is_written_in_place_when_read_and_refused_when_not() {
    let dir = tempdir();
    let d = dir.path();
    mkfifo(&d.join("pipe"));
    fails(d, 2, &sim("pipe", &[]), "cannot write pipe: no process is reading the FIFO", &["pipe"]);
    let reader = Command::new("cat").arg(d.join("pipe")).stdout(Stdio::piped()).spawn().expect("cat runs");
    // The reader must have opened the FIFO before the command delivers its output.
    std::thread::sleep(Duration::from_millis(200));
    ok(d, &sim("pipe", &[]));
    let text = String::from_utf8(reader.wait_with_output().expect("cat ends").stdout).expect("text");
    assert!(text.starts_with("t [s],zs [m],zu [m],") && text.lines().count() == 202, "{}", text.lines().count());
    assert_eq!(files(d), ["pipe"]);
}

#[test]
fn directories_block_devices_and_sockets_are_refused() {
    let dir = tempdir();
    let d = dir.path();
    std::fs::create_dir(d.join("sub")).expect("mkdir");
    let _socket = std::os::unix::net::UnixListener::bind(d.join("sock")).expect("a socket");
    let keep = ["sub", "sock"];
    fails(d, 2, &sim("sub", &[]), "cannot write sub: it is a directory", &keep);
    fails(d, 2, &sim("sock", &[]), "cannot write sock: it is a socket", &keep);
    let block = std::fs::read_dir("/dev").into_iter().flatten().flatten().map(|e| e.path()).find(|p| {
        use std::os::unix::fs::FileTypeExt;
        std::fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_block_device())
    });
    if let Some(block) = block {
        let path = block.to_string_lossy().into_owned();
        fails(d, 2, &sim(&path, &[]), "it is a block device", &keep);
    }
}

#[test]
fn two_outputs_of_one_command_may_not_be_one_file() {
    let dir = tempdir();
    let d = dir.path();
    std::fs::write(d.join("old.csv"), "old").expect("write");
    std::os::unix::fs::symlink("old.csv", d.join("link.csv")).expect("symlink");
    std::fs::hard_link(d.join("old.csv"), d.join("hard.csv")).expect("hard link");
    std::fs::create_dir(d.join("sub")).expect("mkdir");
    let keep = ["old.csv", "link.csv", "hard.csv", "sub"];
    let same = "are the same file; give each output its own";
    fails(d, 2, &sim("same.csv", &["--summary", "same.csv"]), same, &keep);
    fails(d, 2, &sim("old.csv", &["--summary", "link.csv"]), "-o old.csv and --summary link.csv", &keep);
    fails(d, 2, &sim("old.csv", &["--summary", "hard.csv"]), same, &keep);
    fails(d, 2, &sim("x.svg", &["--plot", "sub/../x.svg"]), same, &keep);
    let mc = ["montecarlo", "--model", "quarter-car-linear", "--samples", "4", "--t-end", "0.1", "-o", "mc.json"];
    fails(d, 2, &[&mc[..], &["--csv", "x.png", "--plot", "x.png"]].concat(), same, &keep);
    fails(d, 2, &[&mc[..], &["--csv", "mc.json"]].concat(), same, &keep);
    assert_eq!(std::fs::read_to_string(d.join("old.csv")).expect("kept"), "old");
}

#[test]
fn an_output_may_not_overwrite_an_input() {
    let dir = tempdir();
    let d = dir.path();
    let mech = Path::new(env!("CARGO_MANIFEST_DIR")).join("generated/models/mcpherson_paper.mech");
    std::fs::copy(&mech, d.join("d.mech")).expect("copy");
    std::fs::write(d.join("s.csv"), "zs,zu,zs_dot,zu_dot,zr,zr_dot\n0,0,0,0,0,0\n").expect("write");
    std::fs::write(d.join("road.csv"), "t,z\n0,0\n1,0.01\n").expect("write");
    std::fs::hard_link(d.join("s.csv"), d.join("hard.csv")).expect("hard link");
    std::os::unix::fs::symlink("road.csv", d.join("link.csv")).expect("symlink");
    let keep = ["d.mech", "s.csv", "road.csv", "hard.csv", "link.csv"];
    let before: Vec<Vec<u8>> = keep.iter().map(|f| std::fs::read(d.join(f)).expect("read")).collect();
    let refused = "an output may not overwrite an input";
    fails(d, 2, &["generate", "d.mech", "-o", "d.mech"], "-o d.mech is the input d.mech", &keep);
    std::fs::create_dir(d.join("x")).expect("mkdir");
    let keep = [&keep[..], &["x"]].concat();
    fails(d, 2, &["generate", "d.mech", "-o", "./x/../d.mech"], refused, &keep);
    let eval = ["eval", "--model", "quarter-car-linear", "--states", "s.csv", "-o"];
    fails(d, 2, &[&eval[..], &["s.csv"]].concat(), "-o s.csv is the input --states s.csv", &keep);
    fails(d, 2, &[&eval[..], &["hard.csv"]].concat(), refused, &keep);
    fails(d, 2, &["eval", "--mech", "d.mech", "--states", "s.csv", "-o", "d.mech"], "the input --mech d.mech", &keep);
    fails(d, 2, &sim("road.csv", &["--road", "csv:road.csv"]), "the input --road csv:road.csv", &keep);
    fails(d, 2, &sim("o.csv", &["--road", "csv:road.csv", "--summary", "link.csv"]), refused, &keep);
    let mc = ["montecarlo", "--model", "quarter-car-linear", "--samples", "4", "--t-end", "0.1", "--road"];
    fails(d, 2, &[&mc[..], &["csv:road.csv", "-o", "x.json", "--csv", "road.csv"]].concat(), refused, &keep);
    let after: Vec<Vec<u8>> = keep[..5].iter().map(|f| std::fs::read(d.join(f)).expect("read")).collect();
    assert_eq!(before, after, "an input changed");
}

#[test]
fn a_symbolic_link_is_followed_and_kept_and_a_dangling_one_refused() {
    let dir = tempdir();
    let d = dir.path();
    std::fs::create_dir(d.join("real")).expect("mkdir");
    std::fs::write(d.join("real/run.csv"), "old").expect("write");
    std::os::unix::fs::symlink("real/run.csv", d.join("run.csv")).expect("symlink");
    ok(d, &sim("run.csv", &[]));
    assert!(std::fs::symlink_metadata(d.join("run.csv")).expect("the link").file_type().is_symlink());
    let text = std::fs::read_to_string(d.join("real/run.csv")).expect("the target");
    assert!(text.starts_with("t [s],zs [m],zu [m],"), "the target was replaced: {text:.40}");
    assert_eq!(files(&d.join("real")), ["run.csv"], "the temporary file went beside the target");
    std::os::unix::fs::symlink("nowhere.csv", d.join("dangling.csv")).expect("symlink");
    fails(
        d,
        2,
        &sim("dangling.csv", &[]),
        "a symbolic link to a file that does not exist",
        &["real", "run.csv", "dangling.csv"],
    );
}

#[test]
fn a_file_the_user_may_not_write_is_kept() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempdir();
    let d = dir.path();
    std::fs::write(d.join("ro.csv"), "old").expect("write");
    std::fs::set_permissions(d.join("ro.csv"), std::fs::Permissions::from_mode(0o444)).expect("chmod");
    if permissions_bind(d) {
        fails(d, 2, &sim("ro.csv", &[]), "cannot write ro.csv: permission denied", &["ro.csv"]);
        assert_eq!(std::fs::read_to_string(d.join("ro.csv")).expect("kept"), "old");
    } else {
        // Root may write it, as it may with `>`; the replacement keeps the file's permissions.
        ok(d, &sim("ro.csv", &[]));
        let meta = std::fs::metadata(d.join("ro.csv")).expect("written");
        assert_eq!(meta.permissions().mode() & 0o777, 0o444);
    }
}

/// Spawns `mechgen args` in `dir`, waits until a `.mechgen-*` temporary file appears in `watch`,
/// sends `signal` and returns the exit status and stderr.
fn interrupt(dir: &Path, watch: &Path, args: &[&str], signal: &str) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_mechgen"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let started = Instant::now();
    while !watch.is_dir() || temps(watch).is_empty() {
        if started.elapsed() > Duration::from_secs(20) || child.try_wait().expect("wait").is_some() {
            let _ = child.kill();
            panic!("mechgen {args:?} wrote no temporary file");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let status = Command::new("kill").args([signal, &child.id().to_string()]).status().expect("kill runs");
    assert!(status.success());
    finish(child, args)
}

fn finish(mut child: Child, args: &[&str]) -> (Option<i32>, String) {
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            let mut err = String::new();
            std::io::Read::read_to_string(&mut child.stderr.take().expect("piped"), &mut err).expect("stderr");
            return (status.code(), err);
        }
        if started.elapsed() > Duration::from_secs(10) {
            let _ = child.kill();
            panic!("mechgen {args:?} did not end after the signal");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn sigint_ends_a_run_with_130_and_leaves_the_old_outputs() {
    let dir = tempdir();
    let d = dir.path();
    std::fs::write(d.join("run.csv"), "old").expect("write");
    let args = [
        &["simulate", "--model", "quarter-car-linear", "--road", "flat", "--t-end", "1000", "--dt", "1e-4"][..],
        &["--output-interval", "1", "-o", "run.csv", "--plot", "run.png", "--summary", "run.json"],
    ]
    .concat();
    let (code, err) = interrupt(d, d, &args, "-INT");
    assert_eq!(code, Some(130), "{err}");
    assert_eq!(err, "error: interrupted by SIGINT; no output was written\n");
    assert_eq!(files(d), ["run.csv"]);
    assert_eq!(std::fs::read_to_string(d.join("run.csv")).expect("kept"), "old");
}

#[test]
fn sigterm_ends_a_study_with_143_and_writes_none_of_its_outputs() {
    let dir = tempdir();
    let d = dir.path();
    std::fs::write(d.join("mc.csv"), "old").expect("write");
    let args = ["montecarlo", "--model", "mcpherson-exact", "--samples", "100000", "--t-end", "10"];
    let args = [&args[..], &["-o", "mc.json", "--csv", "mc.csv", "--plot", "mc.png"]].concat();
    let (code, err) = interrupt(d, d, &args, "-TERM");
    assert_eq!(code, Some(143), "{err}");
    assert!(err.ends_with("error: interrupted by SIGTERM; no output was written\n"), "{err}");
    assert_eq!(files(d), ["mc.csv"]);
    assert_eq!(std::fs::read_to_string(d.join("mc.csv")).expect("kept"), "old");
}

#[test]
fn a_signal_while_figures_are_drawn_writes_none_and_removes_the_new_directory() {
    let dir = tempdir();
    let d = dir.path();
    let (code, err) = interrupt(d, &d.join("figs/new"), &["figures", "-o", "figs/new"], "-INT");
    assert_eq!(code, Some(130), "{err}");
    assert!(files(d).is_empty(), "left {:?}", files(d));
    // An existing directory and its old figures stay as they were.
    std::fs::create_dir(d.join("old")).expect("mkdir");
    std::fs::write(d.join("old/fig6.csv"), "old").expect("write");
    let (code, err) = interrupt(d, &d.join("old"), &["figures", "-o", "old"], "-TERM");
    assert_eq!(code, Some(143), "{err}");
    assert_eq!(files(&d.join("old")), ["fig6.csv"]);
    assert_eq!(std::fs::read_to_string(d.join("old/fig6.csv")).expect("kept"), "old");
}

#[test]
fn a_signal_ends_a_command_blocked_on_a_fifo_input() {
    let dir = tempdir();
    let d = dir.path();
    mkfifo(&d.join("road"));
    let child = Command::new(env!("CARGO_BIN_EXE_mechgen"))
        .args(["simulate", "--model", "quarter-car-linear", "--road", "csv:road", "-o", "run.csv"])
        .current_dir(d)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    // Nothing writes the FIFO: the command waits in its open until the signal.
    std::thread::sleep(Duration::from_millis(300));
    let status = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().expect("kill runs");
    assert!(status.success());
    let (code, err) = finish(child, &["simulate"]);
    assert_eq!(code, Some(143), "{err}");
    assert_eq!(files(d), ["road"]);
}

#[test]
fn parallel_runs_writing_one_file_leave_one_whole_file() {
    let dir = tempdir();
    let d = dir.path();
    let runs: Vec<Child> = (0..4)
        .map(|i| {
            let ks = format!("ks={}", 30000 + 1000 * i);
            Command::new(env!("CARGO_BIN_EXE_mechgen"))
                .args(sim("same.csv", &["--road", "step:t0=0.01,t1=0.02,h=0.05", "--param", &ks]))
                .current_dir(d)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .expect("the binary runs")
        })
        .collect();
    for child in runs {
        let out = child.wait_with_output().expect("ends");
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    assert_eq!(files(d), ["same.csv"]);
    let text = std::fs::read_to_string(d.join("same.csv")).expect("written");
    assert!(text.starts_with("t [s],zs [m],zu [m],") && text.lines().count() == 202 && text.ends_with('\n'));
}

#[test]
fn bare_mechgen_is_one_line_with_status_2() {
    let dir = tempdir();
    let o = mechgen::<&str>(dir.path(), &[]);
    run::assert_fails(&o, 2, "mechgen", "no subcommand given; run `mechgen --help` for the list");
}

/// One resource limit: the subcommand whose `--help` states it and how, the arguments that go just
/// past it with what the error says, and (where running it is cheap) the arguments just at it with
/// the error they give instead, if any.
struct Limit {
    help: &'static str,
    stated: &'static str,
    past: &'static [&'static str],
    error: &'static str,
    at: Option<(&'static [&'static str], Option<&'static str>)>,
}

const MC: &str = "montecarlo";

const LIMITS: &[Limit] = &[
    Limit {
        help: MC,
        stated: "at most 1000000 samples",
        past: &[MC, "--model", "quarter-car-linear", "--samples", "1000001", "-o", "x.json"],
        error: "--samples 1000001 is more than the limit of 1000000 samples",
        at: None,
    },
    Limit {
        help: MC,
        stated: "10000000 steps per sample",
        past: &[MC, "--model", "quarter-car-linear", "--samples", "1", "--t-end", "10000.001", "-o", "x.json"],
        error: "is 10000001 steps, more than the limit of 10000000 steps per run",
        at: None,
    },
    Limit {
        help: MC,
        stated: "1e10 units of work",
        past: &[
            MC,
            "--model",
            "quarter-car-linear",
            "--samples",
            "1000000",
            "--t-end",
            "10.001",
            "--road",
            "flat",
            "-o",
            "x.json",
        ],
        error: "x 10001 steps is 1.0001e10 units of work, more than the limit of 1e10 per study",
        at: None,
    },
    Limit {
        help: MC,
        stated: "samples x (steps + the grid points of each sample's ISO 8608 road",
        past: &[MC, "--model", "quarter-car-linear", "--samples", "1000000", "--t-end", "5.393", "-o", "x.json"],
        error: "(5393 steps + 4608 road grid points) is 1.0001e10 units of work",
        at: None,
    },
    Limit {
        help: "simulate",
        stated: "at most 10000000 steps per run",
        past: &["simulate", "--model", "quarter-car-linear", "--t-end", "1000.0001", "--dt", "1e-4", "-o", "x.csv"],
        error: "steps, more than the limit of 10000000 steps per run",
        at: None,
    },
    Limit {
        help: "simulate",
        stated: "at most 1e7 recorded points",
        past: &["simulate", "--model", "quarter-car-linear", "--road", "flat", "--t-end", "10000", "-o", "x.csv"],
        error: "gives 10000002 recorded points, more than the limit of 1e7",
        at: None,
    },
    Limit {
        help: "sweep",
        stated: "at most 1000000",
        past: &["sweep", "--model", "quarter-car-linear", "--n", "1000001", "-o", "x.csv"],
        error: "--n 1000001 is more than the limit of 1000000 points per sweep",
        at: None,
    },
    Limit {
        help: "generate",
        stated: "at most 1 MiB",
        past: &["generate", "over.mech"],
        error: "over.mech is larger than the limit of 1 MiB for .mech files",
        at: Some((&["generate", "at.mech"], Some("missing `model NAME;`"))),
    },
    Limit {
        help: "eval",
        stated: "(at most 1 MiB)",
        past: &["eval", "--mech", "over.mech", "--states", "at.csv"],
        error: "over.mech is larger than the limit of 1 MiB for .mech files",
        at: None,
    },
    Limit {
        help: "eval",
        stated: "at most 16 MiB",
        past: &["eval", "--model", "quarter-car-linear", "--states", "over.csv"],
        error: "over.csv is larger than the limit of 16 MiB for states files",
        at: Some((&["eval", "--model", "quarter-car-linear", "--states", "at.csv", "-o", "out.csv"], None)),
    },
    Limit {
        help: "simulate",
        stated: "at most 64 MiB read from a csv: road file",
        past: &["simulate", "--model", "quarter-car-linear", "--road", "csv:over.csv", "-o", "x.csv"],
        error: "cannot read road profile over.csv: larger than the limit of 64 MiB",
        at: None,
    },
    Limit {
        help: MC,
        stated: "at most 64 MiB read from a csv: road file",
        past: &[MC, "--model", "quarter-car-linear", "--samples", "1", "--road", "csv:over.csv", "-o", "x.json"],
        error: "cannot read road profile over.csv: larger than the limit of 64 MiB",
        at: None,
    },
];

/// A file of `len` bytes: `head`, then newlines (which every reader skips), or a sparse run of zero
/// bytes when the file is only to be refused by its size.
fn sized(path: &Path, head: &str, len: u64, sparse: bool) {
    let mut text = head.to_string();
    if !sparse {
        text.push_str(&"\n".repeat(len as usize - head.len()));
    }
    std::fs::write(path, text).expect("write");
    std::fs::OpenOptions::new().write(true).open(path).and_then(|f| f.set_len(len)).expect("size");
}

#[test]
fn every_limit_is_stated_in_help_and_enforced_just_past_it() {
    let dir = tempdir();
    let d = dir.path();
    let states = "zs,zu,zs_dot,zu_dot,zr,zr_dot\n0,0,0,0,0,0\n";
    sized(&d.join("at.mech"), "", 1 << 20, false);
    sized(&d.join("over.mech"), "", (1 << 20) + 1, true);
    sized(&d.join("at.csv"), states, 16 << 20, false);
    sized(&d.join("over.csv"), states, (16 << 20) + 1, true);
    let road = d.join("road");
    std::fs::create_dir(&road).expect("mkdir");
    sized(&road.join("over.csv"), "t,z\n0,0\n1,0\n", (64 << 20) + 1, true);
    let keep = ["at.mech", "over.mech", "at.csv", "over.csv", "road"];
    for limit in LIMITS {
        let help = ok(d, &[limit.help, "--help"]);
        assert!(help.contains(limit.stated), "`mechgen {} --help` does not state `{}`", limit.help, limit.stated);
        let at_road = limit.past.iter().any(|a| a.starts_with("csv:"));
        let here = if at_road { road.as_path() } else { d };
        let keep: &[&str] = if at_road { &["over.csv"] } else { &keep };
        fails(here, 2, limit.past, limit.error, keep);
        if let Some((args, error)) = limit.at {
            match error {
                Some(error) => {
                    let err = fails(d, 2, args, error, keep);
                    assert!(!err.contains("limit"), "{args:?} is at the limit, not past it: {err}");
                }
                None => {
                    ok(d, args);
                    std::fs::remove_file(d.join("out.csv")).expect("an output");
                }
            }
        }
    }
}

#[test]
fn threads_beyond_the_cores_are_capped_with_a_note() {
    let dir = tempdir();
    let d = dir.path();
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    let args = |threads: &str| {
        let t: Vec<String> = ["montecarlo", "--model", "quarter-car-linear", "--samples", "8", "--t-end", "0.05"]
            .iter()
            .map(|s| s.to_string())
            .chain(["--road".into(), "flat".into(), "--threads".into(), threads.into(), "-o".into(), "mc.json".into()])
            .collect();
        t
    };
    ok(d, &args(&cores.to_string()));
    for asked in [(cores + 1).to_string(), usize::MAX.to_string()] {
        let o = mechgen(d, &args(&asked));
        assert!(o.status.success(), "{}", run::stderr(&o));
        assert_eq!(
            run::stderr(&o),
            format!("note: --threads {asked} is more than the {cores} cores here; used {cores}\n")
        );
        let summary = std::fs::read_to_string(d.join("mc.json")).expect("written");
        assert!(summary.contains(&format!("\"threads_used\": {cores}")), "{summary}");
    }
    assert!(ok(d, &[MC, "--help"]).contains("capped to them"));
}
