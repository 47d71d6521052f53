//! Geometry templates: a family of mechanisms written once in the declaration language, with named
//! hardpoint and scalar arguments, and instantiated by `geometry NAME(A = (y, z), ..., x = value);`.
//!
//! ```text
//! template mcpherson(Q: point, P: point, C: point, T: point, M: point, travel: "m" = 0.2)
//!     needs ms, mu, ks, bs, kt, ktl, bt, R, IC
//! {
//!     coordinates zs, zu;
//!     constant YQ0 = Q_y;          // a point argument Q gives the constants Q_y and Q_z (m)
//!     domain zu - zs in -travel..travel;
//!     ...
//! }
//! ```
//!
//! Templates come from the shipped library (`codegen/geometries/*.mech`, built in), from files named by
//! `use "path.mech";`, or from `template` statements of the declaration itself. A template is kept as
//! text with its origin, so that an error inside an instance names both the instantiating statement and
//! the template's line.

/// The shipped templates: their origin and text.
const LIBRARY: [(&str, &str); 2] = [
    ("codegen/geometries/mcpherson.mech", include_str!("../../geometries/mcpherson.mech")),
    ("codegen/geometries/double_wishbone.mech", include_str!("../../geometries/double_wishbone.mech")),
];

/// A template argument.
#[derive(Clone, Debug, PartialEq)]
pub enum Arg {
    /// A hardpoint `(y, z)`, in metres.
    Point,
    /// A scalar with a unit and an optional default (text).
    Scalar {
        /// Its unit, if declared.
        unit: Option<String>,
        /// Its default value, if any.
        default: Option<String>,
    },
}

/// A geometry template.
#[derive(Clone, Debug)]
pub struct Template {
    /// Its name.
    pub name: String,
    /// Its arguments, in order.
    pub args: Vec<(String, Arg)>,
    /// The parameters an instantiating declaration must declare.
    pub needs: Vec<String>,
    /// The body: the statements between the braces, as text (from a file)...
    pub body: String,
    /// ... or as tokens (written in the declaration itself).
    pub tokens: Option<proc_macro2::TokenStream>,
    /// Where it was read from (a path, or a description).
    pub origin: String,
    /// The 1-based line and column in `origin` where the body starts (0 when unknown).
    pub line: usize,
    /// The column of the body's start.
    pub column: usize,
}

/// A position in a text: 1-based line and column.
fn position(text: &str, byte: usize) -> (usize, usize) {
    let before = &text[..byte.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rfind('\n').map_or(before.chars().count(), |n| before[n + 1..].chars().count()) + 1;
    (line, column)
}

/// The bytes of `text` that are code (not in a comment or a string literal), with the bracket depth
/// before each: `(byte, char, depth)`.
fn code_chars(text: &str) -> Vec<(usize, char, usize)> {
    let mut out = Vec::new();
    let mut depth = 0usize;
    let mut chars = text.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        match c {
            '/' if chars.peek().is_some_and(|&(_, n)| n == '/') => {
                for (_, n) in chars.by_ref() {
                    if n == '\n' {
                        break;
                    }
                }
            }
            '/' if chars.peek().is_some_and(|&(_, n)| n == '*') => {
                chars.next();
                let mut last = ' ';
                for (_, n) in chars.by_ref() {
                    if last == '*' && n == '/' {
                        break;
                    }
                    last = n;
                }
            }
            '"' => {
                out.push((i, c, depth));
                while let Some((j, n)) = chars.next() {
                    if n == '\\' {
                        chars.next();
                    } else if n == '"' {
                        out.push((j, n, depth));
                        break;
                    }
                }
            }
            '(' | '[' | '{' => {
                out.push((i, c, depth));
                depth += 1;
            }
            ')' | ']' | '}' => {
                depth = depth.saturating_sub(1);
                out.push((i, c, depth));
            }
            _ => out.push((i, c, depth)),
        }
    }
    out
}

/// The statements of a template body: their text (without the `;`) and their 1-based line and column
/// in the body.
pub fn statements(body: &str) -> Vec<(String, usize, usize)> {
    let mut out = Vec::new();
    let (mut start, mut first) = (0, None);
    for (i, c, depth) in code_chars(body) {
        if c == ';' && depth == 0 {
            // The statement's position is its first code character (comments before it are skipped).
            if let Some(f) = first {
                let (line, column) = position(body, f);
                out.push((body[start..i].to_string(), line, column));
            }
            (start, first) = (i + 1, None);
        } else if first.is_none() && !c.is_whitespace() {
            first = Some(i);
        }
    }
    out
}

/// Why a template file could not be read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TemplateError {
    /// The 1-based line and column.
    pub line: usize,
    /// The column.
    pub column: usize,
    /// What is wrong.
    pub message: String,
}

/// The templates of a file's text: only `template` statements (and comments) may appear in it.
pub fn parse_file(text: &str, origin: &str) -> Result<Vec<Template>, TemplateError> {
    let code = code_chars(text);
    let mut templates = Vec::new();
    let mut k = 0;
    let err = |byte: usize, message: String| {
        let (line, column) = position(text, byte);
        TemplateError { line, column, message }
    };
    while k < code.len() {
        let (i, c, _) = code[k];
        if c.is_whitespace() {
            k += 1;
            continue;
        }
        if !text[i..].starts_with("template") {
            return Err(err(i, format!("{origin} may hold only `template NAME(...) {{ ... }}` statements")));
        }
        // The header runs to the body's `{` at depth 0; the body to the matching `}`.
        let open = code[k..].iter().find(|&&(_, c, d)| c == '{' && d == 0).map(|x| x.0);
        let Some(open) = open else { return Err(err(i, "a template needs a body `{ ... }`".into())) };
        let close = code.iter().find(|&&(j, c, d)| j > open && c == '}' && d == 0).map(|x| x.0);
        let Some(close) = close else { return Err(err(open, "the template's body is not closed".into())) };
        let header = parse_header(&text[i + "template".len()..open]).map_err(|m| err(i, m))?;
        let (line, column) = position(text, open + 1);
        templates.push(Template {
            name: header.0,
            args: header.1,
            needs: header.2,
            body: text[open + 1..close].to_string(),
            tokens: None,
            origin: origin.to_string(),
            line,
            column,
        });
        k = code.iter().position(|&(j, _, _)| j > close).unwrap_or(code.len());
        // An optional `;` after the body.
        if code.get(k).is_some_and(|&(_, c, _)| c == ';') {
            k += 1;
        }
    }
    Ok(templates)
}

/// A template header `NAME(ARG, ...) [needs a, b, ...]`: the name, the arguments and the needs.
pub type Header = (String, Vec<(String, Arg)>, Vec<String>);

/// Parses a header's text (after the keyword `template`).
pub fn parse_header(text: &str) -> Result<Header, String> {
    let text = text.trim();
    let open = text.find('(').ok_or("expected `template NAME(arguments)`")?;
    let name = text[..open].trim();
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(format!("`{name}` is not a template name"));
    }
    let close = text.rfind(')').ok_or("the template's arguments are not closed")?;
    let mut args = Vec::new();
    for arg in split_top(&text[open + 1..close]) {
        let arg = arg.trim();
        if arg.is_empty() {
            continue;
        }
        let (head, default) = match arg.split_once('=') {
            Some((h, d)) => (h.trim(), Some(d.trim().to_string())),
            None => (arg, None),
        };
        let (name, kind) = match head.split_once(':') {
            Some((n, k)) => (n.trim(), k.trim()),
            None => (head, ""),
        };
        let kind = match kind {
            "point" if default.is_none() => Arg::Point,
            "point" => return Err(format!("the point argument `{name}` cannot have a default")),
            "" => Arg::Scalar { unit: None, default },
            k if k.starts_with('"') && k.ends_with('"') && k.len() >= 2 => {
                Arg::Scalar { unit: Some(k[1..k.len() - 1].to_string()), default }
            }
            k => return Err(format!("argument `{name}`: expected `: point` or `: \"unit\"`, found `{k}`")),
        };
        args.push((name.to_string(), kind));
    }
    let rest = text[close + 1..].trim();
    let needs = match rest.strip_prefix("needs") {
        Some(list) => list.split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect(),
        None if rest.is_empty() => Vec::new(),
        None => return Err(format!("expected `needs a, b, ...` or the body, found `{rest}`")),
    };
    Ok((name.to_string(), args, needs))
}

/// `text` split at the commas outside brackets.
fn split_top(text: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, c, depth) in code_chars(text) {
        if c == ',' && depth == 0 {
            out.push(&text[start..i]);
            start = i + 1;
        }
    }
    out.push(&text[start..]);
    out
}

/// The shipped templates.
pub fn library() -> Vec<Template> {
    LIBRARY.iter().flat_map(|(origin, text)| parse_file(text, origin).unwrap_or_default()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_library_parses_and_its_statements_have_positions() {
        let lib = library();
        let names: Vec<&str> = lib.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["mcpherson", "double_wishbone"]);
        let m = &lib[0];
        assert_eq!(m.args.len(), 6);
        assert_eq!(m.args[0], ("Q".to_string(), Arg::Point));
        assert_eq!(m.args[5].1, Arg::Scalar { unit: Some("m".into()), default: Some("0.2".into()) });
        assert!(m.needs.contains(&"IC".to_string()));
        let first = &statements(&m.body)[0];
        assert_eq!(first.0.trim(), "coordinates zs, zu");
        assert_eq!(m.line + first.1 - 1, 10, "the first statement is on line 10 of the file");
    }

    #[test]
    fn statements_skip_comments_and_strings() {
        let s = statements("a = \";\"; // b; c\n d = 1;");
        assert_eq!(s.len(), 2);
        assert_eq!((s[1].1, s[1].2), (2, 2));
        assert!(parse_file("model x;", "f.mech").is_err());
        assert!(parse_header("bad name(A: point)").is_err());
        assert!(parse_header("t(A: point = 1)").is_err());
    }
}
