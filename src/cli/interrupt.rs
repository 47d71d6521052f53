//! SIGINT and SIGTERM: the command ends with exit status 130 or 143, every temporary output file is
//! removed and every destination is left as it was.
//!
//! A thread of its own waits for the signals (signal-hook's self-pipe iterator), so the work on the
//! other threads needs no polling and a blocking call (a read from a pipe that never ends, an open of
//! a FIFO) cannot delay the exit. The temporary files and the directories a command created are kept
//! in one list behind one lock: [`Output`](super::output::Output) creates, renames and removes its
//! temporary file while holding it, and the signal thread takes it to clean up and exits without
//! releasing it, so a temporary file is never created after the clean-up nor renamed halfway through
//! a commit.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, PoisonError};

#[cfg(unix)]
use signal_hook::consts::{SIGINT, SIGTERM};
#[cfg(unix)]
use signal_hook::iterator::Signals;

/// What the signal thread removes: temporary files, then the directories created for outputs (only
/// while empty, deepest first).
#[derive(Debug, Default)]
pub struct Pending {
    temps: Vec<PathBuf>,
    dirs: Vec<PathBuf>,
    stage: Stage,
}

/// How far the outputs have got, for the report of a signal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Stage {
    /// Nothing has reached a destination.
    #[default]
    Working,
    /// Outputs to devices or pipes are being streamed (files are renamed after them).
    Streaming,
    /// The files have been renamed over their destinations.
    Committed,
}

impl Pending {
    /// Records a temporary file to remove on a signal.
    pub fn add_temp(&mut self, path: &Path) {
        self.temps.push(path.to_path_buf());
    }

    /// Forgets a temporary file (renamed over its destination, or removed).
    pub fn forget_temp(&mut self, path: &Path) {
        self.temps.retain(|p| p != path);
    }

    /// Records a directory created for outputs, to remove on a signal while it is empty.
    pub fn add_dir(&mut self, path: &Path) {
        self.dirs.push(path.to_path_buf());
    }

    /// Forgets a created directory (kept, or already removed).
    pub fn forget_dir(&mut self, path: &Path) {
        self.dirs.retain(|p| p != path);
    }

    /// Notes how far the outputs have got.
    pub fn set_stage(&mut self, stage: Stage) {
        self.stage = stage;
    }

    fn clean_up(&mut self) {
        for temp in self.temps.drain(..) {
            let _ = std::fs::remove_file(temp);
        }
        for dir in self.dirs.drain(..).rev() {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

static PENDING: Mutex<Pending> = Mutex::new(Pending { temps: Vec::new(), dirs: Vec::new(), stage: Stage::Working });

/// The list of pending files, locked. A panic while it was held leaves it usable: every change to
/// it is a single push or retain.
pub fn pending() -> MutexGuard<'static, Pending> {
    PENDING.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Starts the signal thread. Without it (the operating system refused the handlers, which does not
/// happen on a working system) the signals keep their default action and may leave temporary files.
#[cfg(unix)]
pub fn install() {
    let Ok(mut signals) = Signals::new([SIGINT, SIGTERM]) else { return };
    let spawned = std::thread::Builder::new().name("signals".into()).spawn(move || {
        if let Some(signal) = signals.forever().next() {
            stop(signal);
        }
    });
    // A process that cannot start a thread keeps the default actions, as above.
    drop(spawned);
}

/// Elsewhere the signals keep their default action.
#[cfg(not(unix))]
pub fn install() {}

/// Removes what is pending, reports the signal on one line and exits with 128 + its number.
#[cfg(unix)]
fn stop(signal: i32) -> ! {
    let mut pending = pending();
    let stage = pending.stage;
    pending.clean_up();
    let name = if signal == SIGINT { "SIGINT" } else { "SIGTERM" };
    let what = match stage {
        Stage::Working => "no output was written",
        Stage::Streaming => "an output to a device or pipe may be incomplete; no file was written",
        Stage::Committed => "the outputs had been written",
    };
    // A progress bar may be on the line: clear it first.
    let clear = if std::io::stderr().is_terminal() { "\r\x1b[2K" } else { "" };
    eprintln!("{clear}error: interrupted by {name}; {what}");
    // The lock is held to the end: no other thread creates or renames an output after the clean-up.
    std::process::exit(128 + signal)
}
