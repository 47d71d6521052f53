//! The `.fmu` archive: a zip of `modelDescription.xml`, `binaries/linux64/<modelIdentifier>.so` and,
//! optionally, `sources/`. Built in memory with fixed timestamps, so the same inputs give the same
//! bytes, and handed to the caller to write whole.

use std::io::{Cursor, Write as _};

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

/// Files placed under `sources/` (paths relative to it, `/`-separated), in the order given.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FmuSources {
    /// `(path, contents)` pairs.
    pub files: Vec<(String, Vec<u8>)>,
}

/// The platform directory of the running build (`linux64`, `darwin64`, `win64`), the FMI 2.0 name.
pub fn platform() -> &'static str {
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("macos", _) => "darwin64",
        ("windows", "x86") => "win32",
        ("windows", _) => "win64",
        (_, "x86") => "linux32",
        _ => "linux64",
    }
}

/// The shared-library suffix of the running build.
pub fn library_suffix() -> &'static str {
    std::env::consts::DLL_SUFFIX
}

/// The bytes of an FMU: `modelDescription.xml`, the library as
/// `binaries/<platform>/<model_identifier><suffix>`, then the sources.
pub fn fmu_archive(
    model_identifier: &str,
    description: &str,
    library: &[u8],
    sources: &FmuSources,
) -> zip::result::ZipResult<Vec<u8>> {
    let mut zip = ZipWriter::new(Cursor::new(Vec::new()));
    let options = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .last_modified_time(DateTime::default())
        .unix_permissions(0o644);
    zip.start_file("modelDescription.xml", options)?;
    zip.write_all(description.as_bytes())?;
    let library_path = format!("binaries/{}/{model_identifier}{}", platform(), library_suffix());
    zip.start_file(library_path, options.unix_permissions(0o755))?;
    zip.write_all(library)?;
    for (path, contents) in &sources.files {
        zip.start_file(format!("sources/{path}"), options)?;
        zip.write_all(contents)?;
    }
    Ok(zip.finish()?.into_inner())
}
