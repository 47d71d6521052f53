//! The parser of the declaration language, one grammar for the macro body and for `.mech` files.
//!
//! ```text
//! /// Doc comment of the model.
//! model mcpherson_paper "mcpherson-paper";
//! coordinates zs, zu;                   // implies zs_dot, zs_ddot, ...
//! inputs zr;                            // implies zr_dot
//! /// Sprung mass.
//! parameter ms: "kg" = 439.4;
//! constant YP0 = 0.2490;
//! dependent YC = YC0, beta = 0;      // design values: needed when a constraint is nonlinear
//! constraint YP - YC - f*beta = e;
//! let l = sqrt(B) - L03;
//! kinetic = 1/2*ms*zs_dot^2 + ...;
//! potential = ...;
//! dissipation = ...;
//! force zs = ...;                       // generalized force on a coordinate
//! option drop_velocity_products;
//! option small_angle(beta, theta);
//! /// Camber angle.
//! output beta = beta;
//! ```

use proc_macro2::{Delimiter, Span, TokenStream, TokenTree};
use syn::ext::IdentExt as _;
use syn::parse::{ParseStream, Parser as _};
use syn::{Ident, LitStr, Token};

use super::ast::{
    Constraint, Declaration, DomainDecl, Energy, Name, NamedExpr, OptionDecl, ParamDecl, RangeDecl, Source, UnitDecl,
};
use super::instances::Instance;
use super::templates::Template;
use super::{Loader, Spans};
use crate::expr::MAX_DEPTH;
use crate::loc::Loc;

pub(super) mod kw {
    syn::custom_keyword!(model);
    syn::custom_keyword!(coordinates);
    syn::custom_keyword!(inputs);
    syn::custom_keyword!(parameter);
    syn::custom_keyword!(constant);
    syn::custom_keyword!(dependent);
    syn::custom_keyword!(constraint);
    syn::custom_keyword!(kinetic);
    syn::custom_keyword!(potential);
    syn::custom_keyword!(dissipation);
    syn::custom_keyword!(force);
    syn::custom_keyword!(option);
    syn::custom_keyword!(output);
    syn::custom_keyword!(geometry);
    syn::custom_keyword!(domain);
    syn::custom_keyword!(template);
    syn::custom_keyword!(needs);
}

/// Parses a whole declaration, recording the span of every name and expression token in `spans`;
/// `load` reads the files of its `use` statements.
pub fn declaration(tokens: TokenStream, spans: &mut Spans, load: &Loader<'_>) -> syn::Result<Declaration> {
    // The statements are parsed inside a group spanning the last token, so that an error at the end of
    // the declaration ("unexpected end of input") points at that token, not at the call site (which
    // a `.mech` file reports as 1:1).
    let end = tokens.clone().into_iter().last().map(|t| match t {
        TokenTree::Group(g) => g.span_close(),
        t => t.span(),
    });
    let mut group = proc_macro2::Group::new(Delimiter::Brace, tokens);
    if let Some(end) = end {
        group.set_span(end);
    }
    let parser = |input: ParseStream| {
        let content;
        syn::braced!(content in input);
        Statements { spans: &mut *spans, load, templates: Vec::new(), instances: Vec::new(), uses: Vec::new() }
            .parse(&content)
    };
    parser.parse2(TokenStream::from(TokenTree::Group(group)))
}

/// The statement parser: the span table it fills, the reader of used files, and the templates and
/// instances met so far.
pub(super) struct Statements<'s> {
    pub(super) spans: &'s mut Spans,
    pub(super) load: &'s Loader<'s>,
    pub(super) templates: Vec<Template>,
    pub(super) instances: Vec<Instance>,
    pub(super) uses: Vec<(String, Span)>,
}

/// Doc comments (`/// ...`, which arrive as `#[doc = "..."]`) before a statement.
pub(super) fn docs(input: ParseStream) -> syn::Result<String> {
    let mut lines = Vec::new();
    while input.peek(Token![#]) {
        if input.peek2(Token![!]) {
            return Err(input.error(
                "inner doc comments (`//!`) are not allowed: write `///` to document the statement below, or `//` for a comment",
            ));
        }
        let pound_token = input.parse()?;
        let content;
        let bracket_token = syn::bracketed!(content in input);
        let meta = content.parse()?;
        let attr = syn::Attribute { pound_token, style: syn::AttrStyle::Outer, bracket_token, meta };
        match &attr.meta {
            syn::Meta::NameValue(nv) if nv.path.is_ident("doc") => {
                if let syn::Expr::Lit(syn::ExprLit { lit: syn::Lit::Str(s), .. }) = &nv.value {
                    lines.push(s.value().trim().to_string());
                }
            }
            _ => return Err(syn::Error::new_spanned(attr, "only doc comments are allowed here")),
        }
    }
    Ok(lines.join(" "))
}

/// Where an expression ends besides the statement's `;`.
#[derive(Clone, Copy, Default)]
struct Stops {
    eq: bool,
    comma: bool,
    range: bool,
    keyword_in: bool,
}

/// Tokens up to (not including) the next top-level `;` or one of `stops`.
fn tokens_until(input: ParseStream, stops: Stops) -> syn::Result<Vec<TokenTree>> {
    let mut tokens = Vec::new();
    let at_end = |input: ParseStream| {
        input.is_empty()
            || input.peek(Token![;])
            || (stops.comma && input.peek(Token![,]))
            || (stops.eq && input.peek(Token![=]) && !input.peek(Token![==]))
            || (stops.range && input.peek(Token![..]))
            || (stops.keyword_in && input.peek(Token![in]))
    };
    while !at_end(input) {
        // A statement keyword right after an operand starts the next statement: the `;` is missing.
        let next_is_statement =
            || input.fork().call(Ident::parse_any).is_ok_and(|i: Ident| STATEMENTS.contains(&i.to_string().as_str()));
        if let Some(last) = tokens.last().filter(|t| !matches!(t, TokenTree::Punct(_)))
            && next_is_statement()
        {
            return Err(syn::Error::new(last.span(), "expected `;` after the expression"));
        }
        tokens.push(input.parse::<TokenTree>()?);
    }
    Ok(tokens)
}

/// The words that begin a statement.
const STATEMENTS: [&str; 16] = [
    "model",
    "coordinates",
    "inputs",
    "parameter",
    "constant",
    "dependent",
    "constraint",
    "let",
    "kinetic",
    "potential",
    "dissipation",
    "force",
    "option",
    "output",
    "geometry",
    "domain",
];

impl Statements<'_> {
    fn name(&mut self, ident: &Ident) -> Name {
        Name { text: ident.to_string(), loc: self.spans.at(ident.span()) }
    }

    fn ident(&mut self, input: ParseStream) -> syn::Result<Name> {
        let ident: Ident = input.parse()?;
        Ok(self.name(&ident))
    }

    /// `: "unit"`, if present.
    fn unit(&mut self, input: ParseStream) -> syn::Result<Option<UnitDecl>> {
        if !input.peek(Token![:]) {
            return Ok(None);
        }
        input.parse::<Token![:]>()?;
        let lit: LitStr = input.parse()?;
        Ok(Some(UnitDecl { text: lit.value(), loc: self.spans.at(lit.span()) }))
    }

    pub(super) fn ident_list(&mut self, input: ParseStream) -> syn::Result<Vec<Name>> {
        let first = input.call(syn::ext::IdentExt::parse_any)?;
        let mut out = vec![self.name(&first)];
        while input.peek(Token![,]) {
            input.parse::<Token![,]>()?;
            let next = input.call(syn::ext::IdentExt::parse_any)?;
            out.push(self.name(&next));
        }
        Ok(out)
    }

    /// An expression up to the next top-level `;` (or `=`), `at` the statement's keyword.
    fn expr(&mut self, input: ParseStream, stop_at_eq: bool, at: Span) -> syn::Result<Source> {
        let tokens = tokens_until(input, Stops { eq: stop_at_eq, ..Stops::default() })?;
        if tokens.is_empty() {
            return Err(syn::Error::new(at, "expected an expression"));
        }
        Ok(self.source(&tokens))
    }

    /// A design value up to the next top-level `,` or `;`.
    pub(super) fn design_value(&mut self, input: ParseStream, at: Span) -> syn::Result<Source> {
        let tokens = tokens_until(input, Stops { comma: true, ..Stops::default() })?;
        if tokens.is_empty() {
            return Err(syn::Error::new(at, "expected a design value"));
        }
        Ok(self.source(&tokens))
    }

    /// `in LO..HI` after the expression `expr` of a range declared at `loc`.
    fn range(&mut self, input: ParseStream, expr: Source, loc: Loc) -> syn::Result<DomainDecl> {
        let k: Token![in] = input.parse()?;
        let lo = tokens_until(input, Stops { range: true, comma: true, ..Stops::default() })?;
        if lo.is_empty() {
            return Err(syn::Error::new(k.span, "expected the lower bound of the range (`in LO..HI`)"));
        }
        let dots: Token![..] = input.parse()?;
        let hi = tokens_until(input, Stops { comma: true, ..Stops::default() })?;
        if hi.is_empty() {
            return Err(syn::Error::new(dots.spans[1], "expected the upper bound of the range (`in LO..HI`)"));
        }
        Ok(DomainDecl { expr, lo: self.source(&lo), hi: self.source(&hi), loc })
    }

    /// `in (LO, HI)` or `in [LO, HI]` after a parameter's default.
    fn param_range(&mut self, input: ParseStream) -> syn::Result<RangeDecl> {
        let k: Token![in] = input.parse()?;
        let group: proc_macro2::Group = match input.parse::<TokenTree>() {
            Ok(TokenTree::Group(g)) if matches!(g.delimiter(), Delimiter::Parenthesis | Delimiter::Bracket) => g,
            _ => {
                return Err(syn::Error::new(
                    k.span,
                    "expected a range after `in`: `(lo, hi)` excludes its bounds, `[lo, hi]` includes them (`inf` for none)",
                ));
            }
        };
        let open = group.delimiter() == Delimiter::Parenthesis;
        let loc = self.spans.at(group.span());
        let two_bounds = || syn::Error::new(group.span(), "expected two bounds: `(lo, hi)` or `[lo, hi]`");
        let bounds = |input: ParseStream| -> syn::Result<(Vec<TokenTree>, Vec<TokenTree>)> {
            let lo = tokens_until(input, Stops { comma: true, ..Stops::default() })?;
            if !input.peek(Token![,]) {
                return Err(two_bounds());
            }
            input.parse::<Token![,]>()?;
            let hi = tokens_until(input, Stops::default())?;
            Ok((lo, hi))
        };
        let (lo, hi) = bounds.parse2(group.stream())?;
        if lo.is_empty() || hi.is_empty() {
            return Err(two_bounds());
        }
        Ok(RangeDecl { lo: self.source(&lo), hi: self.source(&hi), open, loc })
    }

    /// `coordinates q1 [in LO..HI], q2 [in LO..HI], ...`.
    fn coordinates(&mut self, input: ParseStream, d: &mut Declaration) -> syn::Result<()> {
        loop {
            let ident = input.call(syn::ext::IdentExt::parse_any)?;
            let name = self.name(&ident);
            let unit = self.unit(input)?;
            d.coordinate_units.push(unit);
            if input.peek(Token![in]) {
                let expr = self.source(&[TokenTree::Ident(ident.clone())]);
                let range = self.range(input, expr, name.loc)?;
                d.domains.push(range);
            }
            d.coordinates.push(name);
            if !input.peek(Token![,]) {
                return Ok(());
            }
            input.parse::<Token![,]>()?;
        }
    }

    /// `domain EXPR in LO..HI`.
    fn domain(&mut self, input: ParseStream, d: &mut Declaration, at: Span) -> syn::Result<()> {
        let tokens = tokens_until(input, Stops { keyword_in: true, ..Stops::default() })?;
        if tokens.is_empty() {
            return Err(syn::Error::new(
                at,
                "expected a combination of the coordinates (`domain zu - zs in -0.1..0.1;`)",
            ));
        }
        if !input.peek(Token![in]) {
            return Err(syn::Error::new(
                at,
                "expected `in LO..HI` after the combination (`domain zu - zs in -0.1..0.1;`)",
            ));
        }
        let expr = self.source(&tokens);
        let loc = self.spans.at(at);
        let range = self.range(input, expr, loc)?;
        d.domains.push(range);
        Ok(())
    }

    /// The expression text of `tokens` with the location of each token.
    fn source(&mut self, tokens: &[TokenTree]) -> Source {
        let loc = self.spans.at(tokens[0].span());
        let mut source = Source { text: String::new(), pieces: Vec::new(), loc, bracket: None, too_deep: None };
        self.walk(tokens, &mut source, 0);
        source
    }

    fn walk(&mut self, tts: &[TokenTree], out: &mut Source, depth: usize) {
        for tt in tts {
            if out.bracket.is_some() || out.too_deep.is_some() {
                return;
            }
            if !out.text.is_empty() {
                out.text.push(' ');
            }
            let start = out.text.len();
            match tt {
                TokenTree::Group(g) => match g.delimiter() {
                    Delimiter::Parenthesis | Delimiter::None if depth >= MAX_DEPTH => {
                        out.too_deep = Some(self.spans.at(g.span_open()));
                        return;
                    }
                    Delimiter::Parenthesis | Delimiter::None => {
                        out.text.push('(');
                        out.pieces.push((start..start + 1, self.spans.at(g.span_open())));
                        let inner: Vec<TokenTree> = g.stream().into_iter().collect();
                        self.walk(&inner, out, depth + 1);
                        let end = out.text.len();
                        out.text.push(')');
                        out.pieces.push((end..end + 1, self.spans.at(g.span_close())));
                        continue;
                    }
                    _ => {
                        out.bracket = Some(self.spans.at(g.span()));
                        return;
                    }
                },
                TokenTree::Ident(i) => out.text.push_str(&i.to_string()),
                TokenTree::Punct(p) => out.text.push(p.as_char()),
                TokenTree::Literal(l) => out.text.push_str(&l.to_string()),
            }
            out.pieces.push((start..out.text.len(), self.spans.at(tt.span())));
        }
    }

    fn parse(mut self, input: ParseStream) -> syn::Result<Declaration> {
        let mut d = Declaration::default();
        while !input.is_empty() {
            let at = input.span();
            let documented = input.peek(Token![#]);
            let doc = docs(input)?;
            if documented && input.is_empty() {
                return Err(syn::Error::new(
                    at,
                    "a doc comment (`///`) must be followed by the statement it documents: write `//` for a plain comment",
                ));
            }
            if input.peek(kw::template) {
                self.template(input)?;
                if input.peek(Token![;]) {
                    input.parse::<Token![;]>()?;
                }
                continue;
            }
            self.statement(input, &mut d, doc)?;
            if input.is_empty() {
                return Err(syn::Error::new(input.span(), "expected `;` at the end of the last statement"));
            }
            input.parse::<Token![;]>()?;
        }
        self.instantiate(&mut d)?;
        // A geometry's own range applies unless the declaration states its domain.
        if d.domains.is_empty() {
            d.domains = std::mem::take(&mut d.geometry_domains);
        }
        Ok(d)
    }

    /// One statement, without its `;`.
    pub(super) fn statement(&mut self, input: ParseStream, d: &mut Declaration, doc: String) -> syn::Result<()> {
        let la = input.lookahead1();
        if la.peek(kw::model) {
            let k: kw::model = input.parse()?;
            if d.name.is_some() {
                return Err(syn::Error::new(k.span, "the model is named twice"));
            }
            d.name = Some(self.ident(input)?);
            if input.peek(LitStr) {
                d.display_name = Some(input.parse::<LitStr>()?.value());
            }
            d.doc = doc;
        } else if la.peek(kw::coordinates) {
            input.parse::<kw::coordinates>()?;
            self.coordinates(input, d)?;
        } else if la.peek(kw::domain) {
            let k: kw::domain = input.parse()?;
            self.domain(input, d, k.span)?;
        } else if la.peek(kw::inputs) {
            input.parse::<kw::inputs>()?;
            loop {
                let name = self.ident(input)?;
                let unit = self.unit(input)?;
                d.inputs.push(name);
                d.input_units.push(unit);
                if !input.peek(Token![,]) {
                    break;
                }
                input.parse::<Token![,]>()?;
            }
        } else if la.peek(kw::parameter) {
            let k: kw::parameter = input.parse()?;
            let name = self.ident(input)?;
            let unit = self.unit(input)?;
            input.parse::<Token![=]>()?;
            let tokens = tokens_until(input, Stops { keyword_in: true, ..Stops::default() })?;
            if tokens.is_empty() {
                return Err(syn::Error::new(k.span, "expected an expression"));
            }
            let default = self.source(&tokens);
            let range = if input.peek(Token![in]) { Some(self.param_range(input)?) } else { None };
            d.params.push(ParamDecl { name, unit, default, range, doc });
        } else if la.peek(kw::constant) {
            let k: kw::constant = input.parse()?;
            let named = self.named_with_unit(input, k.span, doc)?;
            d.constants.push(named);
        } else if la.peek(kw::dependent) {
            let k: kw::dependent = input.parse()?;
            self.dependents(input, d, k.span)?;
        } else if la.peek(kw::constraint) {
            let k: kw::constraint = input.parse()?;
            let lhs = self.expr(input, true, k.span)?;
            input.parse::<Token![=]>()?;
            let rhs = self.expr(input, false, k.span)?;
            d.constraints.push(Constraint { lhs, rhs, loc: self.spans.at(k.span) });
        } else if la.peek(Token![let]) {
            let k: Token![let] = input.parse()?;
            let named = self.named_with_unit(input, k.span, doc)?;
            d.lets.push(named);
        } else if la.peek(kw::kinetic) || la.peek(kw::potential) || la.peek(kw::dissipation) {
            self.energy(input, d)?;
        } else if la.peek(kw::force) {
            let k: kw::force = input.parse()?;
            let named = self.named(input, k.span, doc)?;
            d.forces.push(named);
        } else if la.peek(kw::option) {
            input.parse::<kw::option>()?;
            self.option(input, d)?;
        } else if la.peek(kw::geometry) {
            let k: kw::geometry = input.parse()?;
            self.geometry(input, k.span)?;
        } else if la.peek(Token![use]) {
            input.parse::<Token![use]>()?;
            let path: LitStr = input.parse()?;
            self.uses.push((path.value(), path.span()));
        } else if la.peek(kw::output) {
            let k: kw::output = input.parse()?;
            let named = self.named_with_unit(input, k.span, doc)?;
            d.outputs.push(named);
        } else {
            return Err(la.error());
        }
        Ok(())
    }

    /// `NAME = expression` after a keyword at `at`.
    fn named(&mut self, input: ParseStream, at: Span, doc: String) -> syn::Result<NamedExpr> {
        let name = self.ident(input)?;
        input.parse::<Token![=]>()?;
        let expr = self.expr(input, false, at)?;
        Ok(NamedExpr { name, unit: None, expr, doc })
    }

    /// `NAME [: "unit"] = expression` after a keyword at `at`.
    fn named_with_unit(&mut self, input: ParseStream, at: Span, doc: String) -> syn::Result<NamedExpr> {
        let name = self.ident(input)?;
        let unit = self.unit(input)?;
        input.parse::<Token![=]>()?;
        let expr = self.expr(input, false, at)?;
        Ok(NamedExpr { name, unit, expr, doc })
    }

    /// `dependent x [= design], y [= design], ...`.
    fn dependents(&mut self, input: ParseStream, d: &mut Declaration, at: Span) -> syn::Result<()> {
        let loc = self.spans.at(at);
        d.dependents_loc.get_or_insert(loc);
        loop {
            let name = input.call(syn::ext::IdentExt::parse_any)?;
            d.dependents.push(self.name(&name));
            let unit = self.unit(input)?;
            d.dependent_units.push(unit);
            if input.peek(Token![=]) {
                input.parse::<Token![=]>()?;
                let value = self.design_value(input, at)?;
                d.design.push(Some(value));
            } else {
                d.design.push(None);
            }
            if !input.peek(Token![,]) {
                return Ok(());
            }
            input.parse::<Token![,]>()?;
        }
    }

    /// `kinetic = ...`, `potential = ...` or `dissipation = ...`.
    fn energy(&mut self, input: ParseStream, d: &mut Declaration) -> syn::Result<()> {
        let which: Ident = input.call(syn::ext::IdentExt::parse_any)?;
        input.parse::<Token![=]>()?;
        let energy = Energy { keyword: self.spans.at(which.span()), expr: self.expr(input, false, which.span())? };
        let slot = match which.to_string().as_str() {
            "kinetic" => &mut d.kinetic,
            "potential" => &mut d.potential,
            _ => &mut d.dissipation,
        };
        if slot.is_some() {
            return Err(syn::Error::new(which.span(), format!("`{which}` energy declared twice")));
        }
        *slot = Some(energy);
        Ok(())
    }

    /// `option NAME` or `option NAME(list)`.
    fn option(&mut self, input: ParseStream, d: &mut Declaration) -> syn::Result<()> {
        let name: Ident = input.parse()?;
        match name.to_string().as_str() {
            "drop_velocity_products" => d.options.push(OptionDecl::DropVelocityProducts),
            "small_angle" => {
                let content;
                syn::parenthesized!(content in input);
                let list = self.ident_list(&content)?;
                d.options.push(OptionDecl::SmallAngle(list));
            }
            other => {
                return Err(syn::Error::new(
                    name.span(),
                    format!("unknown option `{other}` (known: drop_velocity_products, small_angle(...))"),
                ));
            }
        }
        Ok(())
    }

    /// The text of a scalar expression (a hardpoint coordinate), refusing brackets.
    pub(super) fn scalar_text(&self, s: &Source) -> syn::Result<String> {
        match s.bracket {
            Some(loc) => Err(syn::Error::new(self.spans.span(loc), BRACKETS)),
            None => Ok(s.text.clone()),
        }
    }
}

/// The message for a bracket or brace group in an expression.
pub const BRACKETS: &str = "not a scalar expression: brackets and braces are not allowed in expressions";
