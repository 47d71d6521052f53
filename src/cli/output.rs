//! Output files that appear whole or not at all: each is written to a temporary file in its
//! destination directory and renamed over the destination once complete.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use tempfile::NamedTempFile;

use super::CliError;

/// An output file being written. Dropping it without [`commit`](Self::commit) removes the temporary
/// file and leaves the destination untouched.
#[derive(Debug)]
pub struct Output {
    path: PathBuf,
    temp: NamedTempFile,
}

impl Output {
    /// Checks that `path` can be written and opens its temporary file (named `.mechgen-*<ext>` beside
    /// it, so that writers which pick a format from the extension see the right one).
    pub fn create(path: &Path) -> Result<Self, CliError> {
        let fail = |why: String| CliError::Input(format!("cannot write {}: {why}", path.display()));
        if path.as_os_str().is_empty() {
            return Err(CliError::Input("an output path is empty".into()));
        }
        if path.is_dir() {
            return Err(fail("it is a directory".into()));
        }
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        if !dir.is_dir() {
            return Err(fail(format!("directory {} does not exist", dir.display())));
        }
        let suffix = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
        let mut builder = tempfile::Builder::new();
        builder.prefix(".mechgen-").suffix(&suffix);
        // Temporary files are private (0600) by default; the result should get the permissions of any
        // newly created file (0666 less the umask).
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
        let temp = builder.tempfile_in(dir).map_err(|e| fail(describe(&e)))?;
        Ok(Self { path: path.to_path_buf(), temp })
    }

    /// The destination.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The temporary file's path (for writers that open files themselves).
    pub fn temp_path(&self) -> &Path {
        self.temp.path()
    }

    /// The open temporary file.
    pub fn file(&mut self) -> &mut File {
        self.temp.as_file_mut()
    }

    /// Writes `f`'s output to the temporary file, mapping I/O errors to a message naming the destination.
    pub fn write_with(&mut self, f: impl FnOnce(&mut File) -> io::Result<()>) -> Result<(), CliError> {
        let path = self.path.clone();
        let file = self.file();
        f(file).and_then(|()| file.flush()).map_err(|e| write_error(&path, &e))
    }

    /// Renames the complete temporary file over the destination.
    pub fn commit(self) -> Result<(), CliError> {
        let path = self.path;
        self.temp.as_file().sync_all().map_err(|e| write_error(&path, &e))?;
        self.temp.persist(&path).map_err(|e| write_error(&path, &e.error))?;
        Ok(())
    }
}

/// The message for a failed write to `path`.
pub fn write_error(path: &Path, e: &io::Error) -> CliError {
    CliError::Input(format!("cannot write {}: {}", path.display(), describe(e)))
}

/// An I/O error without the temporary path some libraries attach to it.
fn describe(e: &io::Error) -> String {
    match e.kind() {
        io::ErrorKind::PermissionDenied => "permission denied".into(),
        io::ErrorKind::NotFound => "no such file or directory".into(),
        io::ErrorKind::StorageFull => "no space left on the device".into(),
        io::ErrorKind::ReadOnlyFilesystem => "read-only file system".into(),
        _ => e.to_string(),
    }
}

/// Commits every output, in order.
pub fn commit_all(outputs: impl IntoIterator<Item = Output>) -> Result<(), CliError> {
    outputs.into_iter().try_for_each(Output::commit)
}
