//! The front end of the declaration language: one grammar for the body of `mechanism! { ... }` and
//! for `.mech` files, parsed into a syntax tree free of parser types ([`ast`]) and a table of the
//! spans behind its locations ([`Spans`]), which later maps any stage's error back to the user's
//! tokens.

pub mod ast;
mod instances;
mod parse;
mod templates;
pub mod text;

use std::rc::Rc;

use proc_macro2::{Span, TokenStream};

pub use parse::BRACKETS;

use crate::loc::Loc;

/// The spans behind the locations of one declaration, each with an optional note (where inside a
/// template instance it comes from).
#[derive(Clone, Debug)]
pub struct Spans {
    spans: Vec<(Span, Option<Rc<str>>)>,
    /// The note given to the locations made now (while a template instance is parsed).
    note: Option<Rc<str>>,
}

impl Default for Spans {
    fn default() -> Self {
        Spans { spans: vec![(Span::call_site(), None)], note: None }
    }
}

impl Spans {
    /// A new location for `span`.
    pub fn at(&mut self, span: Span) -> Loc {
        let loc = Loc(u32::try_from(self.spans.len()).unwrap_or(u32::MAX));
        self.spans.push((span, self.note.clone()));
        loc
    }

    /// The span behind `loc` (the whole declaration for an unknown location).
    pub fn span(&self, loc: Loc) -> Span {
        self.spans.get(loc.0 as usize).map_or_else(Span::call_site, |s| s.0)
    }

    /// The note of `loc` (`in template mcpherson, codegen/geometries/mcpherson.mech:21:5`), if any.
    pub fn note(&self, loc: Loc) -> Option<&str> {
        self.spans.get(loc.0 as usize).and_then(|s| s.1.as_deref())
    }

    /// Sets the note of the locations made from now on.
    pub(crate) fn set_note(&mut self, note: Option<String>) {
        self.note = note.map(Rc::from);
    }
}

/// A parsed declaration and the spans of its locations.
#[derive(Clone, Debug)]
pub struct Parsed {
    /// The declaration.
    pub declaration: ast::Declaration,
    /// The spans behind its locations.
    pub spans: Spans,
}

/// Reads the file a `use "path";` statement names: its text, or why not.
pub type Loader<'a> = dyn Fn(&str) -> Result<String, String> + 'a;

/// Parses the tokens of a declaration; `load` reads the files of `use` statements.
pub fn parse(tokens: TokenStream, load: &Loader<'_>) -> syn::Result<Parsed> {
    let mut spans = Spans::default();
    let declaration = parse::declaration(tokens, &mut spans, load)?;
    Ok(Parsed { declaration, spans })
}
