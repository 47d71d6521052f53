//! `geometry` statements and `template` statements of a declaration: the templates are collected while
//! the declaration is parsed, and every instance is expanded once it is read whole (so a template may
//! follow its use). An instance's arguments become constants and the template's statements are parsed
//! as if written at the `geometry` statement, each location noting the template's line.

use std::str::FromStr as _;

use proc_macro2::{Delimiter, Span, TokenStream, TokenTree};
use syn::parse::{ParseStream, Parser as _};
use syn::{Ident, Token};

use super::ast::{Declaration, Source};
use super::parse::{Statements, docs, kw};
use super::templates::{self, Template};

/// An argument of a `geometry` statement.
pub(super) enum InstanceArg {
    /// A hardpoint `(y, z)`.
    Point(Source, Source),
    /// A scalar.
    Scalar(Source),
}

/// A `geometry NAME(arguments)` statement, instantiated once the whole declaration is read.
pub(super) struct Instance {
    name: Ident,
    args: Vec<(Ident, InstanceArg)>,
    span: Span,
}

impl Statements<'_> {
    /// `geometry NAME(A = (y, z), ..., x = value)`: an instance of a template, expanded once the whole
    /// declaration is read.
    pub(super) fn geometry(&mut self, input: ParseStream, at: Span) -> syn::Result<()> {
        let name: Ident = input.parse()?;
        let content;
        syn::parenthesized!(content in input);
        let mut args: Vec<(Ident, InstanceArg)> = Vec::new();
        while !content.is_empty() {
            let arg: Ident = content.parse()?;
            content.parse::<Token![=]>()?;
            let value = if content.peek(syn::token::Paren) {
                let pair;
                syn::parenthesized!(pair in content);
                let y = self.design_value(&pair, arg.span())?;
                pair.parse::<Token![,]>()?;
                let z = self.design_value(&pair, arg.span())?;
                InstanceArg::Point(y, z)
            } else {
                InstanceArg::Scalar(self.design_value(&content, arg.span())?)
            };
            if args.iter().any(|a| a.0 == arg) {
                return Err(syn::Error::new(arg.span(), format!("argument `{arg}` given twice")));
            }
            args.push((arg, value));
            if !content.is_empty() {
                content.parse::<Token![,]>()?;
            }
        }
        self.instances.push(Instance { name, args, span: at });
        Ok(())
    }

    /// `template NAME(ARGS) [needs ...] { BODY }` in the declaration itself.
    pub(super) fn template(&mut self, input: ParseStream) -> syn::Result<()> {
        let k: kw::template = input.parse()?;
        let name: Ident = input.parse()?;
        let args: proc_macro2::Group = input.parse()?;
        let mut needs = Vec::new();
        if input.peek(kw::needs) {
            input.parse::<kw::needs>()?;
            needs = self.ident_list(input)?.into_iter().map(|n| n.text).collect();
        }
        let body = match input.parse::<TokenTree>()? {
            TokenTree::Group(g) if g.delimiter() == Delimiter::Brace => g,
            other => return Err(syn::Error::new(other.span(), "expected the template's body `{ ... }`")),
        };
        let header = format!("{name}{args} needs {}", needs.join(", "));
        let (name, args, needs) = templates::parse_header(&header).map_err(|m| syn::Error::new(k.span, m))?;
        // The body keeps its tokens, so errors inside an instance point at the template's own lines.
        self.templates.push(Template {
            name,
            args,
            needs,
            body: String::new(),
            tokens: Some(body.stream()),
            origin: "this declaration".into(),
            line: 0,
            column: 0,
        });
        Ok(())
    }

    /// Expands every `geometry` statement: the template's arguments become constants (a point `A` gives
    /// `A_y` and `A_z`), then its statements are parsed as if written at the `geometry` statement, each
    /// location noting the template's line.
    pub(super) fn instantiate(&mut self, d: &mut Declaration) -> syn::Result<()> {
        if self.instances.is_empty() && self.uses.is_empty() {
            return Ok(());
        }
        let mut known = templates::library();
        for (path, span) in std::mem::take(&mut self.uses) {
            let text = (self.load)(&path).map_err(|e| syn::Error::new(span, format!("cannot use \"{path}\": {e}")))?;
            let found = templates::parse_file(&text, &path)
                .map_err(|e| syn::Error::new(span, format!("{path}:{}:{}: {}", e.line, e.column, e.message)))?;
            known.extend(found);
        }
        known.extend(std::mem::take(&mut self.templates));
        for inst in std::mem::take(&mut self.instances) {
            let Some(t) = known.iter().rev().find(|t| inst.name == t.name).cloned() else {
                let names: Vec<String> = known.iter().map(|t| t.name.clone()).collect();
                return Err(syn::Error::new(
                    inst.name.span(),
                    format!("unknown geometry `{}` (known: {})", inst.name, names.join(", ")),
                ));
            };
            let instance = self.expand(&t, &inst)?;
            d.merge(instance).map_err(|e| syn::Error::new(inst.span, e))?;
            let missing: Vec<&String> =
                t.needs.iter().filter(|n| !d.params.iter().any(|p| p.name == *n.as_str())).collect();
            if !missing.is_empty() {
                let list: Vec<&str> = missing.iter().map(|s| s.as_str()).collect();
                return Err(syn::Error::new(
                    inst.span,
                    format!("geometry {} needs the parameters {}", t.name, list.join(", ")),
                ));
            }
            d.geometry = Some(self.spans.at(inst.span));
        }
        Ok(())
    }

    /// The declaration items of one instance of `t`.
    fn expand(&mut self, t: &Template, inst: &Instance) -> syn::Result<Declaration> {
        let names: Vec<&str> = t.args.iter().map(|a| a.0.as_str()).collect();
        let points: Vec<&str> = t.args.iter().filter(|a| a.1 == templates::Arg::Point).map(|a| a.0.as_str()).collect();
        let mut bindings = Vec::new();
        for (arg, kind) in &t.args {
            let given = inst.args.iter().find(|a| a.0 == arg.as_str()).map(|a| &a.1);
            let fail = |m: String| syn::Error::new(inst.span, m);
            match (kind, given) {
                (templates::Arg::Point, Some(InstanceArg::Point(y, z))) => {
                    let (y, z) = (self.scalar_text(y)?, self.scalar_text(z)?);
                    bindings.push(format!("constant {arg}_y: \"m\" = ({y})"));
                    bindings.push(format!("constant {arg}_z: \"m\" = ({z})"));
                }
                (templates::Arg::Scalar { unit, default }, given) => {
                    let value = match (given, default) {
                        (Some(InstanceArg::Scalar(v)), _) => self.scalar_text(v)?,
                        (Some(InstanceArg::Point(..)), _) => {
                            return Err(fail(format!(
                                "argument `{arg}` of geometry {} is a number, not a point",
                                t.name
                            )));
                        }
                        (None, Some(v)) => v.clone(),
                        (None, None) => {
                            return Err(fail(format!("geometry {} needs the argument `{arg}`", t.name)));
                        }
                    };
                    let unit = unit.as_ref().map_or_else(String::new, |u| format!(": \"{u}\""));
                    bindings.push(format!("constant {arg}{unit} = ({value})"));
                }
                (templates::Arg::Point, Some(InstanceArg::Scalar(_))) => {
                    return Err(fail(format!("argument `{arg}` of geometry {} is a point `(y, z)`", t.name)));
                }
                (templates::Arg::Point, None) => {
                    return Err(fail(format!("geometry {} needs hardpoint `{arg}` ({})", t.name, points.join(", "))));
                }
            }
        }
        if let Some(extra) = inst.args.iter().find(|a| !names.contains(&a.0.to_string().as_str())) {
            return Err(syn::Error::new(
                extra.0.span(),
                format!("unknown argument `{}` of geometry {} ({})", extra.0, t.name, names.join(", ")),
            ));
        }
        let mut instance = Declaration::default();
        let here = format!("in the arguments of geometry {}", t.name);
        for b in bindings {
            self.statement_text(&b, inst.span, &here, &mut instance)?;
        }
        if let Some(tokens) = &t.tokens {
            let note = format!("in geometry {}", t.name);
            for statement in split_statements(tokens.clone()) {
                self.statement_tokens(statement, &note, &mut instance)?;
            }
            return Ok(instance);
        }
        for (text, line, column) in templates::statements(&t.body) {
            let column = if line == 1 { t.column + column - 1 } else { column };
            let note = format!("in template `{}`, {}:{}:{}", t.name, t.origin, t.line + line - 1, column);
            self.statement_text(&text, inst.span, &note, &mut instance)?;
        }
        Ok(instance)
    }

    /// Parses one statement given as text, as if written at `span`, noting `note` on its locations.
    fn statement_text(&mut self, text: &str, span: Span, note: &str, d: &mut Declaration) -> syn::Result<()> {
        let tokens = TokenStream::from_str(text).map_err(|e| {
            let why = super::text::lex_error(text).map_or_else(|| e.to_string(), |t| t.message);
            syn::Error::new(span, format!("{why} ({note})"))
        })?;
        self.statement_tokens(respan(tokens, span), note, d)
    }

    /// Parses the tokens of one statement (without its `;`), noting `note` on its locations and errors.
    fn statement_tokens(&mut self, tokens: TokenStream, note: &str, d: &mut Declaration) -> syn::Result<()> {
        self.spans.set_note(Some(note.to_string()));
        let result = (|input: ParseStream| {
            let doc = docs(input)?;
            if input.peek(kw::geometry) || input.peek(kw::template) || input.peek(Token![use]) {
                return Err(input.error("a template may not use or instantiate templates"));
            }
            self.statement(input, d, doc)?;
            if !input.is_empty() {
                return Err(input.error("expected `;` after the statement"));
            }
            Ok(())
        })
        .parse2(tokens);
        self.spans.set_note(None);
        result.map_err(|e| syn::Error::new(e.span(), format!("{e} ({note})")))
    }
}

/// The statements of a token stream, split at its top-level `;` (doc comments stay with theirs).
fn split_statements(tokens: TokenStream) -> Vec<TokenStream> {
    let mut out = Vec::new();
    let mut current = Vec::new();
    for tt in tokens {
        match &tt {
            TokenTree::Punct(p) if p.as_char() == ';' => {
                if !current.is_empty() {
                    out.push(std::mem::take(&mut current).into_iter().collect());
                }
            }
            _ => current.push(tt),
        }
    }
    if !current.is_empty() {
        out.push(current.into_iter().collect());
    }
    out
}

/// `tokens` with every span (groups too) set to `span`, so errors in them point at it.
fn respan(tokens: TokenStream, span: Span) -> TokenStream {
    tokens
        .into_iter()
        .map(|mut tt| {
            if let TokenTree::Group(g) = &tt {
                let mut ng = proc_macro2::Group::new(g.delimiter(), respan(g.stream(), span));
                ng.set_span(span);
                tt = TokenTree::Group(ng);
            } else {
                tt.set_span(span);
            }
            tt
        })
        .collect()
}
