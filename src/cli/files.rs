//! Files named on the command line: where an output really goes (symbolic links and `..` resolved),
//! what kind of file a name is, the identity (device and inode) that tells when two names are one
//! file, and inputs read whole with a byte limit.

use std::fs::{self, Metadata};
use std::io::{self, Read};
use std::path::{Path, PathBuf};

use super::CliError;

/// What a name refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Nothing (yet).
    Missing,
    /// A regular file.
    Regular,
    /// A directory.
    Directory,
    /// A character device (`/dev/null`, `/dev/full`, a terminal).
    CharDevice,
    /// A block device (a disk).
    BlockDevice,
    /// A FIFO or a pipe (`/dev/stdout` in a pipeline, `<(...)` in a shell).
    Fifo,
    /// A Unix socket.
    Socket,
}

impl Kind {
    /// The kind of an existing file.
    pub fn of(meta: &Metadata) -> Self {
        let t = meta.file_type();
        if t.is_file() {
            return Self::Regular;
        }
        if t.is_dir() {
            return Self::Directory;
        }
        special(&t)
    }

    /// How an error message names it.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Missing => "missing",
            Self::Regular => "a regular file",
            Self::Directory => "a directory",
            Self::CharDevice => "a character device",
            Self::BlockDevice => "a block device",
            Self::Fifo => "a FIFO",
            Self::Socket => "a socket",
        }
    }
}

#[cfg(unix)]
fn special(t: &fs::FileType) -> Kind {
    use std::os::unix::fs::FileTypeExt;
    if t.is_char_device() {
        Kind::CharDevice
    } else if t.is_block_device() {
        Kind::BlockDevice
    } else if t.is_fifo() {
        Kind::Fifo
    } else {
        Kind::Socket
    }
}

#[cfg(not(unix))]
fn special(_: &fs::FileType) -> Kind {
    Kind::CharDevice
}

/// One file, as far as two names can be told apart: its resolved path, and the device and inode of
/// the file when it exists (which also match for two hard links).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileId {
    path: PathBuf,
    inode: Option<(u64, u64)>,
}

impl FileId {
    /// True when both name the same file.
    pub fn same(&self, other: &Self) -> bool {
        self.path == other.path || (self.inode.is_some() && self.inode == other.inode)
    }
}

#[cfg(unix)]
fn inode(meta: &Metadata) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    Some((meta.dev(), meta.ino()))
}

#[cfg(not(unix))]
fn inode(_: &Metadata) -> Option<(u64, u64)> {
    None
}

/// Where an output goes.
#[derive(Debug)]
pub struct Target {
    /// The destination with every symbolic link and `..` resolved: the link's target is replaced, not
    /// the link.
    pub path: PathBuf,
    /// What is there now.
    pub kind: Kind,
    /// Its identity.
    pub id: FileId,
    /// Its metadata, when it exists.
    pub meta: Option<Metadata>,
}

/// Resolves an output path; the error says why it cannot be written (without the path).
pub fn resolve_output(path: &Path) -> Result<Target, String> {
    match fs::metadata(path) {
        Ok(meta) => {
            // A pipe's name in /proc (`/dev/stdout` in a pipeline) leads to `pipe:[...]`, which is no
            // path: such a name is kept as given, and opened as given.
            let resolved = fs::canonicalize(path).or_else(|_| std::path::absolute(path)).map_err(|e| describe(&e))?;
            let kind = Kind::of(&meta);
            Ok(Target {
                id: FileId { path: resolved.clone(), inode: inode(&meta) },
                path: resolved,
                kind,
                meta: Some(meta),
            })
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            if fs::symlink_metadata(path).is_ok() {
                return Err("it is a symbolic link to a file that does not exist".into());
            }
            if path.to_string_lossy().ends_with('/') {
                return Err("it names a directory that does not exist".into());
            }
            let Some(name) = path.file_name() else {
                return Err("it is not a file name".into());
            };
            let dir = match path.parent() {
                Some(d) if !d.as_os_str().is_empty() => d,
                _ => Path::new("."),
            };
            let resolved_dir = match fs::canonicalize(dir) {
                Ok(d) if d.is_dir() => d,
                Ok(_) => return Err(format!("{} is not a directory", dir.display())),
                Err(e) if e.kind() == io::ErrorKind::NotFound => {
                    return Err(format!("directory {} does not exist", dir.display()));
                }
                Err(e) => return Err(describe(&e)),
            };
            let resolved = resolved_dir.join(name);
            Ok(Target {
                id: FileId { path: resolved.clone(), inode: None },
                path: resolved,
                kind: Kind::Missing,
                meta: None,
            })
        }
        Err(e) => Err(describe(&e)),
    }
}

/// The identity of an input, when it exists (one that does not cannot be overwritten by an output).
pub fn input_id(path: &Path) -> Option<FileId> {
    let meta = fs::metadata(path).ok()?;
    let resolved = fs::canonicalize(path).or_else(|_| std::path::absolute(path)).ok()?;
    Some(FileId { path: resolved, inode: inode(&meta) })
}

/// Reads an input file whole as UTF-8 text, refusing more than `limit` bytes. `what` names the limit
/// in the error (`.mech files`). Regular files and pipes are read; directories, devices and sockets
/// are refused, since a device such as `/dev/zero` never ends and the limit would only turn a hang
/// into a long wait.
pub fn read_input(path: &Path, limit: u64, what: &str) -> Result<String, CliError> {
    let fail = |why: String| CliError::Input(format!("cannot read {}: {why}", path.display()));
    if path.as_os_str().is_empty() {
        return Err(CliError::Input("an input path is empty".into()));
    }
    let meta = fs::metadata(path).map_err(|e| fail(describe(&e)))?;
    let kind = Kind::of(&meta);
    match kind {
        Kind::Regular | Kind::Fifo => {}
        _ => return Err(fail(format!("it is {}, not a file", kind.describe()))),
    }
    let too_big =
        || CliError::Input(format!("{} is larger than the limit of {} for {what}", path.display(), bytes(limit)));
    if kind == Kind::Regular && meta.len() > limit {
        return Err(too_big());
    }
    let file = fs::File::open(path).map_err(|e| fail(describe(&e)))?;
    let mut data = Vec::new();
    file.take(limit.saturating_add(1)).read_to_end(&mut data).map_err(|e| fail(describe(&e)))?;
    if data.len() as u64 > limit {
        return Err(too_big());
    }
    String::from_utf8(data).map_err(|e| fail(format!("it is not UTF-8 text (byte {})", e.utf8_error().valid_up_to())))
}

/// A byte count as the limits are written in the help (`1 MiB`).
pub fn bytes(n: u64) -> String {
    const MIB: u64 = 1 << 20;
    const KIB: u64 = 1 << 10;
    if n >= MIB && n.is_multiple_of(MIB) {
        format!("{} MiB", n / MIB)
    } else if n >= KIB && n.is_multiple_of(KIB) {
        format!("{} KiB", n / KIB)
    } else {
        format!("{n} bytes")
    }
}

/// An I/O error in words, without the paths some libraries attach to it.
pub fn describe(e: &io::Error) -> String {
    match e.kind() {
        io::ErrorKind::PermissionDenied => "permission denied".into(),
        io::ErrorKind::NotFound => "no such file or directory".into(),
        io::ErrorKind::StorageFull => "no space left on the device".into(),
        io::ErrorKind::ReadOnlyFilesystem => "read-only file system".into(),
        io::ErrorKind::NotADirectory => "a component of the path is not a directory".into(),
        io::ErrorKind::IsADirectory => "it is a directory".into(),
        io::ErrorKind::BrokenPipe => "the reading end of the pipe was closed".into(),
        _ => {
            let text = e.to_string();
            // `Invalid argument (os error 22)` reads better without the number.
            match text.find(" (os error") {
                Some(i) => text[..i].to_string(),
                None => text,
            }
        }
    }
}
