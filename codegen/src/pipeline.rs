//! The pipeline: syntax ([`front`](crate::front)) → validated mechanism and derivation
//! ([`mechanics`](crate::mechanics)) → SSA lists ([`lower`](crate::lower)) → tokens
//! ([`emit`](crate::emit)). The macro shim, the command line and the build step call these entry
//! points; this module is the only one that sees every stage, and it maps the later stages' errors back
//! to the user's tokens.

use std::cell::RefCell;
use std::fmt;
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use proc_macro2::TokenStream;
use quote::quote;

use crate::emit::{EmitOptions, emit_module, pretty};
use crate::front::{self, Spans};
use crate::lower::Compiled;
use crate::mechanics::{self, MechError};

/// The errors of the later stages as one spanned `syn::Error`.
fn spanned(spans: &Spans, errors: Vec<MechError>) -> syn::Error {
    let message = |e: &MechError| match spans.note(e.loc) {
        Some(note) => format!("{} ({note})", e.kind),
        None => e.kind.to_string(),
    };
    let mut it = errors.into_iter().map(|e| syn::Error::new(spans.span(e.loc), message(&e)));
    let mut first = it.next().unwrap_or_else(|| syn::Error::new(spans.span(crate::loc::Loc::WHOLE), "unknown error"));
    for e in it {
        first.combine(e);
    }
    first
}

/// Validates, derives and lowers a parsed declaration.
fn compile_parsed(parsed: &front::Parsed) -> syn::Result<Compiled> {
    let spans = &parsed.spans;
    let mut mech = mechanics::validate(&parsed.declaration).map_err(|e| spanned(spans, e))?;
    let derivation = mech.derive().map_err(|e| spanned(spans, vec![e]))?;
    let span = spans.span(mech.name_loc);
    Compiled::new(mech, derivation).map_err(|e| syn::Error::new(span, e))
}

/// The directory `use "path";` statements of a macro are relative to: the crate's manifest directory
/// (where Cargo runs the compiler), else the working directory.
fn crate_dir() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR").map_or_else(|| PathBuf::from("."), PathBuf::from)
}

/// Reads a template file named by `use`, relative to `base`: a regular file of at most
/// [`MAX_DECLARATION_BYTES`] of UTF-8 text. Returns the path read and the text.
fn read_used(base: &Path, path: &str) -> Result<(PathBuf, String), String> {
    let full = base.join(path);
    let describe = |e: std::io::Error| match e.kind() {
        std::io::ErrorKind::NotFound => format!("no such file (looked for {})", full.display()),
        std::io::ErrorKind::PermissionDenied => "permission denied".to_string(),
        std::io::ErrorKind::InvalidData => "the file is not UTF-8 text".to_string(),
        _ => e.to_string(),
    };
    let meta = std::fs::metadata(&full).map_err(describe)?;
    if !meta.is_file() {
        return Err(format!("{} is not a regular file", full.display()));
    }
    let limit = MAX_DECLARATION_BYTES as u64;
    if meta.len() > limit {
        return Err(format!("the file is {} bytes; at most {MAX_DECLARATION_BYTES} are read", meta.len()));
    }
    let mut text = String::new();
    std::fs::File::open(&full).map_err(describe)?.take(limit + 1).read_to_string(&mut text).map_err(describe)?;
    if text.len() as u64 > limit {
        return Err(format!("the file grew beyond {MAX_DECLARATION_BYTES} bytes while read"));
    }
    Ok((full, text))
}

/// Parses tokens, reading used files relative to `base`; also returns the paths read.
fn parse_at(tokens: TokenStream, base: &Path) -> (syn::Result<front::Parsed>, Vec<PathBuf>) {
    let used = RefCell::new(Vec::new());
    let load = |path: &str| {
        let (full, text) = read_used(base, path)?;
        used.borrow_mut().push(full);
        Ok(text)
    };
    let parsed = front::parse(tokens, &load);
    (parsed, used.into_inner())
}

/// Parses, validates, derives and lowers a declaration; `use "path";` is relative to the crate's
/// manifest directory.
pub fn compile(tokens: TokenStream) -> syn::Result<Compiled> {
    compile_parsed(&parse_at(tokens, &crate_dir()).0?)
}

/// The expansion of `mechanism! { ... }`: the solver module, or the errors as `compile_error!`s
/// pointing at the user's tokens. The runtime is reached through the facade (`::mechgen::runtime`).
pub fn expand(tokens: TokenStream) -> TokenStream {
    let opts = EmitOptions { runtime: quote!(::mechgen::runtime), ..EmitOptions::default() };
    let (parsed, used) = parse_at(tokens, &crate_dir());
    let name =
        parsed.as_ref().ok().and_then(|p| p.declaration.name.as_ref().map(|n| (n.text.clone(), p.spans.span(n.loc))));
    let result = parsed.and_then(|p| {
        let c = compile_parsed(&p)?;
        let span = p.spans.span(c.mechanism.name_loc);
        emit_module(&c, &opts).map_err(|e| syn::Error::new(span, e))
    });
    match result {
        // The used files are included (as unused bytes) so that Cargo rebuilds when one changes.
        Ok(ts) => {
            let paths = used.iter().filter_map(|p| std::fs::canonicalize(p).ok()).map(|p| p.display().to_string());
            quote!(#ts #(const _: &[u8] = include_bytes!(#paths);)*)
        }
        Err(e) => {
            // One real error, not a cascade: the module still exists (empty) beside the error.
            let err = e.into_compile_error();
            match name {
                Some((n, span)) => {
                    let n = proc_macro2::Ident::new(&n, span);
                    quote!(#err #[allow(dead_code)] pub mod #n {})
                }
                None => err,
            }
        }
    }
}

/// The absolute path `::a::b` of a crate path `a::b` (identifiers separated by `::`).
fn runtime_path(runtime: &str) -> Result<TokenStream, String> {
    let segments: Vec<&str> = runtime.trim_start_matches("::").split("::").collect();
    let valid = |s: &&str| {
        s.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    };
    if segments.is_empty() || !segments.iter().all(valid) {
        return Err(format!("`{runtime}` is not a crate path (such as `mechgen::runtime` or `mechgen_runtime`)"));
    }
    let idents = segments.iter().map(|s| proc_macro2::Ident::new(s, proc_macro2::Span::call_site()));
    Ok(quote!(#(:: #idents)*))
}

/// An error in a `.mech` file, with its position.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileError {
    /// Path or name of the file.
    pub origin: String,
    /// Line (1-based).
    pub line: usize,
    /// Column (1-based).
    pub column: usize,
    /// The message.
    pub message: String,
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}: {}", self.origin, self.line, self.column, self.message)
    }
}

impl std::error::Error for FileError {}

fn file_errors(origin: &str, e: syn::Error) -> Vec<FileError> {
    e.into_iter()
        .map(|e| {
            let start = e.span().start();
            FileError {
                origin: origin.to_string(),
                line: start.line.max(1),
                column: start.column + 1,
                message: e.to_string(),
            }
        })
        .collect()
}

/// The most bytes of declaration text the file door reads.
pub const MAX_DECLARATION_BYTES: usize = 1 << 20;

/// Compiles the text of a `.mech` file; errors carry line and column.
pub fn compile_file(text: &str, origin: &str) -> Result<Compiled, Vec<FileError>> {
    let refuse =
        |line: usize, column: usize, message: String| vec![FileError { origin: origin.into(), line, column, message }];
    if text.len() > MAX_DECLARATION_BYTES {
        let message = format!("the declaration is {} bytes; at most {MAX_DECLARATION_BYTES} are read", text.len());
        return Err(refuse(1, 1, message));
    }
    let limit = 4 * crate::expr::MAX_DEPTH;
    if let Some((line, column)) = front::text::too_deep(text, limit) {
        return Err(refuse(line, column, format!("brackets are nested more than {limit} levels deep")));
    }
    let tokens = TokenStream::from_str(text).map_err(|e| match front::text::lex_error(text) {
        Some(t) => refuse(t.line, t.column, t.message),
        None => {
            let start = e.span().start();
            refuse(
                start.line.max(1),
                start.column + 1,
                "this is no token of the language (a malformed number, say)".to_string(),
            )
        }
    })?;
    let base = Path::new(origin).parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    let base = if base.as_os_str().is_empty() { PathBuf::from(".") } else { base };
    parse_at(tokens, &base).0.and_then(|p| compile_parsed(&p)).map_err(|e| file_errors(origin, e))
}

/// The Rust source of the solver declared in a `.mech` file, pretty-printed with a banner naming the
/// command that regenerates it. The runtime is reached at `runtime`: `mechgen::runtime` for a crate that
/// depends on `mechgen`, `mechgen_runtime` for one that depends on `mechgen-runtime` alone (`no_std`).
pub fn generate_file(text: &str, origin: &str, command: &str, runtime: &str) -> Result<String, Vec<FileError>> {
    let c = compile_file(text, origin)?;
    let err = |m: String| vec![FileError { origin: origin.into(), line: 1, column: 1, message: m }];
    let path = runtime_path(runtime).map_err(err)?;
    let tokens =
        emit_module(&c, &EmitOptions { runtime: path, ..EmitOptions::default() }).map_err(|e| err(e.to_string()))?;
    let body = pretty(&tokens).map_err(|e| err(e.to_string()))?;
    Ok(format!(
        "// Generated by `{command}` from `{origin}`. Do not edit by hand: change the declaration and regenerate.\n\n{body}"
    ))
}
