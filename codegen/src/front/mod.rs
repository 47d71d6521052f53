//! The front end of the declaration language: one grammar for the body of `mechanism! { ... }` and
//! for `.mech` files, parsed into a syntax tree free of parser types ([`ast`]) and a table of the
//! spans behind its locations ([`Spans`]), which later maps any stage's error back to the user's
//! tokens.

pub mod ast;
mod geometry;
mod parse;

use proc_macro2::{Span, TokenStream};

pub use parse::BRACKETS;

use crate::loc::Loc;

/// The spans behind the locations of one declaration.
#[derive(Clone, Debug)]
pub struct Spans(Vec<Span>);

impl Default for Spans {
    fn default() -> Self {
        Spans(vec![Span::call_site()])
    }
}

impl Spans {
    /// A new location for `span`.
    pub fn at(&mut self, span: Span) -> Loc {
        let loc = Loc(u32::try_from(self.0.len()).unwrap_or(u32::MAX));
        self.0.push(span);
        loc
    }

    /// The span behind `loc` (the whole declaration for an unknown location).
    pub fn span(&self, loc: Loc) -> Span {
        self.0.get(loc.0 as usize).copied().unwrap_or_else(Span::call_site)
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

/// Parses the tokens of a declaration.
pub fn parse(tokens: TokenStream) -> syn::Result<Parsed> {
    let mut spans = Spans::default();
    let declaration = parse::declaration(tokens, &mut spans)?;
    Ok(Parsed { declaration, spans })
}
