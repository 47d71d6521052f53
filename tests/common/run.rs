//! Running the built `mechgen` binary from the command-line tests: its output, the one-line error
//! checks, what a directory holds afterwards, and whether permissions bind (they do not for root).

use std::ffi::OsStr;
use std::path::Path;
use std::process::{Command, Output, Stdio};

/// Runs `mechgen args...` in `dir` with no standard input.
pub fn mechgen<S: AsRef<OsStr>>(dir: &Path, args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mechgen"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .output()
        .expect("the binary runs")
}

/// Standard output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The names in `dir`, sorted.
pub fn files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("readable directory")
        .map(|e| e.expect("directory entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// The temporary files `mechgen` left in `dir`.
pub fn temps(dir: &Path) -> Vec<String> {
    files(dir).into_iter().filter(|f| f.starts_with(".mechgen-")).collect()
}

/// Asserts that `o` failed with status `code` and exactly one line on stderr, starting `error: ` and
/// containing `needle`, with no panic and nothing on stdout; returns the line.
pub fn assert_fails(o: &Output, code: i32, what: &str, needle: &str) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "{what}: {err}");
    assert_eq!(err.lines().count(), 1, "{what}: not one line: {err:?}");
    assert!(err.starts_with("error: "), "{what}: {err}");
    assert!(err.contains(needle), "{what}: `{needle}` not in {err:?}");
    assert!(!err.contains("panicked") && !err.contains("internal error"), "{what}: {err}");
    assert_eq!(stdout(o), "", "{what} printed to stdout");
    err
}

/// Runs `args` in `dir` and asserts it fails as [`assert_fails`] says, leaving nothing in `dir` but
/// the names in `keep`.
pub fn fails<S: AsRef<OsStr> + std::fmt::Debug>(
    dir: &Path,
    code: i32,
    args: &[S],
    needle: &str,
    keep: &[&str],
) -> String {
    let o = mechgen(dir, args);
    let err = assert_fails(&o, code, &format!("mechgen {args:?}"), needle);
    let left: Vec<String> = files(dir).into_iter().filter(|f| !keep.contains(&f.as_str())).collect();
    assert!(left.is_empty(), "mechgen {args:?} left {left:?} behind");
    err
}

/// Runs `args` in `dir` and asserts success with a quiet stderr; returns stdout.
pub fn ok<S: AsRef<OsStr> + std::fmt::Debug>(dir: &Path, args: &[S]) -> String {
    let o = mechgen(dir, args);
    assert!(o.status.success(), "mechgen {args:?} failed: {}", stderr(&o));
    assert_eq!(stderr(&o), "", "mechgen {args:?} wrote to stderr");
    assert!(temps(dir).is_empty(), "mechgen {args:?} left temporary files");
    stdout(&o)
}

/// True when file permissions bind this process (false for root, which reads and writes anything).
pub fn permissions_bind(dir: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    let probe = dir.join(".permission-probe");
    std::fs::write(&probe, "x").expect("writable test directory");
    std::fs::set_permissions(&probe, std::fs::Permissions::from_mode(0o000)).expect("chmod");
    let binds = std::fs::read(&probe).is_err();
    std::fs::remove_file(&probe).expect("removable probe");
    binds
}

/// Makes a FIFO at `path` (with the system's `mkfifo`).
pub fn mkfifo(path: &Path) {
    let status = Command::new("mkfifo").arg(path).status().expect("mkfifo runs");
    assert!(status.success(), "mkfifo {}", path.display());
}
