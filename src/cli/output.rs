//! Output files that never destroy: each is written to a temporary file and reaches its destination
//! only when every output of the command is complete, all of them or none.
//!
//! The rules, each checked when an output is opened (before any work) and each a one-line input error:
//!
//! - A regular file, new or existing, is written to a temporary `.mechgen-*` file beside it and
//!   renamed over it. An existing file keeps its permissions; one the user may not write is refused.
//! - A symbolic link is followed: the file it points to is replaced and the link is kept. A link to a
//!   file that does not exist is refused.
//! - A character device (`/dev/null`, `/dev/full`, a terminal) and a FIFO or pipe (`/dev/stdout` in a
//!   pipeline, `>(...)` in a shell) are written in place, never replaced: the output is first
//!   completed in a temporary file in the system's temporary directory, then copied in. A FIFO that
//!   no process is reading is refused at that moment rather than waited for.
//! - A directory, a block device and a socket are refused.
//! - Two outputs of one command may not be one file, nor an output one of the command's inputs (the
//!   same resolved path, or the same device and inode: hard links count).
//!
//! A commit streams the in-place outputs first and then renames the files, all under the lock of
//! [`interrupt`](super::interrupt), so a signal removes every temporary file and finds each
//! destination either untouched or (once the renames have started) replaced whole.

use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use tempfile::NamedTempFile;

use super::CliError;
use super::files::{self, FileId, Kind, describe};
use super::interrupt::{self, Stage};

/// The inputs and outputs of one command, so that each new output is checked against them.
#[derive(Debug, Default)]
pub struct Outputs {
    inputs: Vec<(String, FileId)>,
    outputs: Vec<(String, FileId)>,
}

impl Outputs {
    /// No inputs or outputs yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Records an input (`label` is how the command line gave it, e.g. `--states s.csv`), so that no
    /// output overwrites it. An input that does not exist cannot be overwritten and is left out.
    pub fn input(&mut self, label: String, path: &Path) {
        if let Some(id) = files::input_id(path) {
            self.inputs.push((label, id));
        }
    }

    /// Opens the output `path`, given by option `option` (`-o`, `--plot`, or a file name).
    pub fn create(&mut self, option: &str, path: &Path) -> Result<Output, CliError> {
        let label = if option.is_empty() { path.display().to_string() } else { format!("{option} {}", path.display()) };
        let (output, id) = Output::create(path)?;
        if let Some((other, _)) = self.outputs.iter().find(|(_, o)| o.same(&id)) {
            return Err(CliError::Input(format!("{other} and {label} are the same file; give each output its own")));
        }
        if let Some((input, _)) = self.inputs.iter().find(|(_, i)| i.same(&id)) {
            return Err(CliError::Input(format!("{label} is the input {input}; an output may not overwrite an input")));
        }
        self.outputs.push((label, id));
        Ok(output)
    }
}

/// How an output reaches its destination.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Delivery {
    /// Renamed over it.
    Rename,
    /// Copied into a character device.
    Device,
    /// Copied into a FIFO or pipe.
    Fifo,
}

/// An output file being written. Dropping it without [`commit_all`] removes the temporary file and
/// leaves the destination untouched.
#[derive(Debug)]
pub struct Output {
    path: PathBuf,
    target: PathBuf,
    delivery: Delivery,
    /// `Some` until the output is committed.
    temp: Option<NamedTempFile>,
}

impl Output {
    /// Checks that `path` can be written and opens its temporary file (named `.mechgen-*<ext>`, so that
    /// writers which pick a format from the extension see the right one).
    fn create(path: &Path) -> Result<(Self, FileId), CliError> {
        let fail = |why: String| CliError::Input(format!("cannot write {}: {why}", path.display()));
        if path.as_os_str().is_empty() {
            return Err(CliError::Input("an output path is empty".into()));
        }
        let target = files::resolve_output(path).map_err(fail)?;
        let delivery = match target.kind {
            Kind::Missing | Kind::Regular => Delivery::Rename,
            Kind::CharDevice => Delivery::Device,
            Kind::Fifo => Delivery::Fifo,
            Kind::Directory => return Err(fail("it is a directory".into())),
            Kind::BlockDevice | Kind::Socket => {
                return Err(fail(format!(
                    "it is {}; outputs go to files, character devices and pipes",
                    target.kind.describe()
                )));
            }
        };
        // Opening for writing (without truncating, and not for a FIFO, whose reader would see the end of
        // the data) checks the permission now rather than after the work.
        if matches!(target.kind, Kind::Regular | Kind::CharDevice) {
            OpenOptions::new().write(true).open(&target.path).map_err(|e| fail(describe(&e)))?;
        }
        let dir = match delivery {
            Delivery::Rename => target.path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf),
            Delivery::Device | Delivery::Fifo => std::env::temp_dir(),
        };
        let suffix = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
        let mut builder = tempfile::Builder::new();
        builder.prefix(".mechgen-").suffix(&suffix);
        // Temporary files are private (0600) by default; the result should get the permissions of any
        // newly created file (0666 less the umask), or those of the file it replaces.
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
        let temp = {
            let mut pending = interrupt::pending();
            let temp = builder.tempfile_in(&dir).map_err(|e| fail(describe(&e)))?;
            pending.add_temp(temp.path());
            temp
        };
        let output = Self { path: path.to_path_buf(), target: target.path, delivery, temp: Some(temp) };
        if let (Some(meta), Delivery::Rename) = (&target.meta, delivery) {
            std::fs::set_permissions(output.temp_path(), meta.permissions()).map_err(|e| fail(describe(&e)))?;
        }
        Ok((output, target.id))
    }

    fn temp(&self) -> &NamedTempFile {
        self.temp.as_ref().expect("an output has its temporary file until it is committed")
    }

    /// The destination, as given.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The temporary file's path (for writers that open files themselves).
    pub fn temp_path(&self) -> &Path {
        self.temp().path()
    }

    /// The open temporary file.
    pub fn file(&mut self) -> &mut File {
        self.temp.as_mut().expect("an output has its temporary file until it is committed").as_file_mut()
    }

    /// Writes `f`'s output to the temporary file, mapping I/O errors to a message naming the destination.
    pub fn write_with(&mut self, f: impl FnOnce(&mut File) -> io::Result<()>) -> Result<(), CliError> {
        let path = self.path.clone();
        let file = self.file();
        f(file).and_then(|()| file.flush()).map_err(|e| write_error(&path, &e))
    }

    /// Copies the complete temporary file into the device or FIFO.
    fn stream(&self) -> Result<(), CliError> {
        let fail = |e: &io::Error| write_error(&self.path, e);
        let mut source = File::open(self.temp_path()).map_err(|e| fail(&e))?;
        let (mut sink, _probe) = match self.delivery {
            Delivery::Fifo => open_fifo(&self.target).map_err(|e| {
                if is_no_reader(&e) {
                    CliError::Input(format!("cannot write {}: no process is reading the FIFO", self.path.display()))
                } else {
                    fail(&e)
                }
            })?,
            _ => (OpenOptions::new().write(true).open(&self.target).map_err(|e| fail(&e))?, None),
        };
        match io::copy(&mut source, &mut sink).and_then(|_| sink.flush()) {
            // A reader that stops early (`| head`) has taken what it wanted.
            Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Ok(()),
            other => other.map(|_| ()).map_err(|e| fail(&e)),
        }
    }

    /// Renames the temporary file over the destination, with the lock of the pending files held.
    fn rename(&mut self, pending: &mut interrupt::Pending) -> Result<(), CliError> {
        let Some(temp) = self.temp.take() else { return Ok(()) };
        let temp_path = temp.path().to_path_buf();
        match temp.persist(&self.target) {
            Ok(_) => {
                pending.forget_temp(&temp_path);
                Ok(())
            }
            Err(e) => {
                self.temp = Some(e.file);
                Err(write_error(&self.path, &e.error))
            }
        }
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        if let Some(temp) = self.temp.take() {
            let mut pending = interrupt::pending();
            pending.forget_temp(temp.path());
            drop(temp);
        }
    }
}

/// Opens a FIFO for writing without waiting for a reader: the non-blocking open fails at once when
/// there is none; the blocking one, done while the probe is still open (so the reader never sees the
/// end of the data in between), then returns at once. The probe is returned to be closed after.
#[cfg(unix)]
fn open_fifo(path: &Path) -> io::Result<(File, Option<File>)> {
    use std::os::unix::fs::OpenOptionsExt;
    let probe = OpenOptions::new().write(true).custom_flags(libc::O_NONBLOCK).open(path)?;
    let file = OpenOptions::new().write(true).open(path)?;
    Ok((file, Some(probe)))
}

#[cfg(not(unix))]
fn open_fifo(path: &Path) -> io::Result<(File, Option<File>)> {
    Ok((OpenOptions::new().write(true).open(path)?, None))
}

#[cfg(unix)]
fn is_no_reader(e: &io::Error) -> bool {
    e.raw_os_error() == Some(libc::ENXIO)
}

#[cfg(not(unix))]
fn is_no_reader(_: &io::Error) -> bool {
    false
}

/// The message for a failed write to `path`.
pub fn write_error(path: &Path, e: &io::Error) -> CliError {
    CliError::Input(format!("cannot write {}: {}", path.display(), describe(e)))
}

/// Delivers every output, all or none: each temporary file is synced (a full disk shows here), the
/// devices and FIFOs are streamed, then every file is renamed over its destination in one hold of
/// the lock. On an error the outputs not yet delivered are removed.
pub fn commit_all(outputs: impl IntoIterator<Item = Output>) -> Result<(), CliError> {
    let mut outputs: Vec<Output> = outputs.into_iter().collect();
    for o in &outputs {
        o.temp().as_file().sync_all().map_err(|e| write_error(&o.path, &e))?;
    }
    if outputs.iter().any(|o| o.delivery != Delivery::Rename) {
        interrupt::pending().set_stage(Stage::Streaming);
        for o in outputs.iter().filter(|o| o.delivery != Delivery::Rename) {
            o.stream()?;
        }
    }
    // The lock is released before `outputs` is dropped: dropping an output takes it too.
    let mut pending = interrupt::pending();
    let mut result = Ok(());
    for o in outputs.iter_mut().filter(|o| o.delivery == Delivery::Rename) {
        result = o.rename(&mut pending);
        if result.is_err() {
            break;
        }
    }
    if result.is_ok() {
        pending.set_stage(Stage::Committed);
    }
    drop(pending);
    drop(outputs);
    result
}

/// A directory created for outputs: removed again (while empty) unless [`keep`](Self::keep) is
/// called, and on a signal.
#[derive(Debug)]
pub struct CreatedDir {
    /// The directories created, outermost first.
    created: Vec<PathBuf>,
}

impl CreatedDir {
    /// Creates `dir` and any missing parents.
    pub fn create(dir: &Path) -> Result<Self, CliError> {
        let mut missing = Vec::new();
        let mut at = Some(dir);
        while let Some(d) = at.filter(|d| !d.as_os_str().is_empty() && std::fs::symlink_metadata(d).is_err()) {
            missing.push(d.to_path_buf());
            at = d.parent();
        }
        missing.reverse();
        let mut pending = interrupt::pending();
        for d in &missing {
            pending.add_dir(d);
        }
        let made = std::fs::create_dir_all(dir);
        drop(pending);
        let created = Self { created: missing };
        made.map_err(|e| write_error(dir, &e))?;
        Ok(created)
    }

    /// Keeps the directories.
    pub fn keep(mut self) {
        let mut pending = interrupt::pending();
        for d in self.created.drain(..) {
            pending.forget_dir(&d);
        }
    }
}

impl Drop for CreatedDir {
    fn drop(&mut self) {
        let mut pending = interrupt::pending();
        for d in self.created.drain(..).rev() {
            pending.forget_dir(&d);
            let _ = std::fs::remove_dir(&d);
        }
    }
}
