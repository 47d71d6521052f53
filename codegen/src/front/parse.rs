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

use proc_macro2::{Delimiter, Span, TokenTree};
use syn::parse::{Parse, ParseStream};
use syn::{Ident, LitStr, Token};

use super::ast::{Constraint, Declaration, Energy, ExprTokens, NamedExpr, OptionDecl, ParamDecl};

mod kw {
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
}

/// Doc comments (`/// ...`, which arrive as `#[doc = "..."]`) before a statement.
fn docs(input: ParseStream) -> syn::Result<String> {
    let mut lines = Vec::new();
    for attr in input.call(syn::Attribute::parse_outer)? {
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

/// Tokens up to (not including) the next top-level `;` or `=`, as an expression.
fn expr_until(input: ParseStream, stop_at_eq: bool, at: Span) -> syn::Result<ExprTokens> {
    let mut tokens = Vec::new();
    let at_end = |input: ParseStream| {
        input.is_empty() || input.peek(Token![;]) || (stop_at_eq && input.peek(Token![=]) && !input.peek(Token![==]))
    };
    while !at_end(input) {
        let tt: TokenTree = input.parse()?;
        tokens.push(tt);
    }
    let span = tokens.first().map_or(at, TokenTree::span);
    if tokens.is_empty() {
        return Err(syn::Error::new(at, "expected an expression"));
    }
    Ok(ExprTokens { tokens, span })
}

/// Tokens up to the next top-level `,` or `;`.
fn expr_until_comma(input: ParseStream, at: Span) -> syn::Result<ExprTokens> {
    let mut tokens = Vec::new();
    while !input.is_empty() && !input.peek(Token![;]) && !input.peek(Token![,]) {
        tokens.push(input.parse::<TokenTree>()?);
    }
    let span = tokens.first().map_or(at, TokenTree::span);
    if tokens.is_empty() {
        return Err(syn::Error::new(at, "expected a design value"));
    }
    Ok(ExprTokens { tokens, span })
}

fn ident_list(input: ParseStream) -> syn::Result<Vec<Ident>> {
    let mut out = vec![input.call(syn::ext::IdentExt::parse_any)?];
    while input.peek(Token![,]) {
        input.parse::<Token![,]>()?;
        out.push(input.call(syn::ext::IdentExt::parse_any)?);
    }
    Ok(out)
}

impl Parse for Declaration {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let mut d = Declaration::default();
        while !input.is_empty() {
            let doc = docs(input)?;
            let la = input.lookahead1();
            if la.peek(kw::model) {
                let k: kw::model = input.parse()?;
                if d.name.is_some() {
                    return Err(syn::Error::new(k.span, "the model is named twice"));
                }
                d.name = Some(input.parse()?);
                if input.peek(LitStr) {
                    d.display_name = Some(input.parse::<LitStr>()?.value());
                }
                d.doc = doc;
            } else if la.peek(kw::coordinates) {
                input.parse::<kw::coordinates>()?;
                d.coordinates.extend(ident_list(input)?);
            } else if la.peek(kw::inputs) {
                input.parse::<kw::inputs>()?;
                d.inputs.extend(ident_list(input)?);
            } else if la.peek(kw::parameter) {
                let k: kw::parameter = input.parse()?;
                let name: Ident = input.parse()?;
                let unit = if input.peek(Token![:]) {
                    input.parse::<Token![:]>()?;
                    input.parse::<LitStr>()?.value()
                } else {
                    String::new()
                };
                input.parse::<Token![=]>()?;
                let default = expr_until(input, false, k.span)?;
                d.params.push(ParamDecl { name, unit, default, doc });
            } else if la.peek(kw::constant) {
                let k: kw::constant = input.parse()?;
                let name: Ident = input.parse()?;
                input.parse::<Token![=]>()?;
                d.constants.push(NamedExpr { name, expr: expr_until(input, false, k.span)?, doc });
            } else if la.peek(kw::dependent) {
                let k: kw::dependent = input.parse()?;
                d.dependents_span.get_or_insert(k.span);
                loop {
                    d.dependents.push(input.call(syn::ext::IdentExt::parse_any)?);
                    if input.peek(Token![=]) {
                        input.parse::<Token![=]>()?;
                        d.design.push(Some(expr_until_comma(input, k.span)?));
                    } else {
                        d.design.push(None);
                    }
                    if !input.peek(Token![,]) {
                        break;
                    }
                    input.parse::<Token![,]>()?;
                }
            } else if la.peek(kw::constraint) {
                let k: kw::constraint = input.parse()?;
                let lhs = expr_until(input, true, k.span)?;
                input.parse::<Token![=]>()?;
                let rhs = expr_until(input, false, k.span)?;
                d.constraints.push(Constraint { lhs, rhs, span: k.span });
            } else if la.peek(Token![let]) {
                let k: Token![let] = input.parse()?;
                let name: Ident = input.parse()?;
                input.parse::<Token![=]>()?;
                d.lets.push(NamedExpr { name, expr: expr_until(input, false, k.span)?, doc });
            } else if la.peek(kw::kinetic) || la.peek(kw::potential) || la.peek(kw::dissipation) {
                let which: Ident = input.call(syn::ext::IdentExt::parse_any)?;
                input.parse::<Token![=]>()?;
                let energy = Energy { keyword: which.span(), expr: expr_until(input, false, which.span())? };
                let slot = match which.to_string().as_str() {
                    "kinetic" => &mut d.kinetic,
                    "potential" => &mut d.potential,
                    _ => &mut d.dissipation,
                };
                if slot.is_some() {
                    return Err(syn::Error::new(which.span(), format!("`{which}` energy declared twice")));
                }
                *slot = Some(energy);
            } else if la.peek(kw::force) {
                let k: kw::force = input.parse()?;
                let name: Ident = input.parse()?;
                input.parse::<Token![=]>()?;
                d.forces.push(NamedExpr { name, expr: expr_until(input, false, k.span)?, doc });
            } else if la.peek(kw::option) {
                input.parse::<kw::option>()?;
                let name: Ident = input.parse()?;
                match name.to_string().as_str() {
                    "drop_velocity_products" => d.options.push(OptionDecl::DropVelocityProducts(name.span())),
                    "small_angle" => {
                        let content;
                        syn::parenthesized!(content in input);
                        let list = ident_list(&content)?;
                        d.options.push(OptionDecl::SmallAngle(name.span(), list));
                    }
                    other => {
                        return Err(syn::Error::new(
                            name.span(),
                            format!("unknown option `{other}` (known: drop_velocity_products, small_angle(...))"),
                        ));
                    }
                }
            } else if la.peek(kw::geometry) {
                let k: kw::geometry = input.parse()?;
                let kind: Ident = input.parse()?;
                if kind != "mcpherson" {
                    return Err(syn::Error::new(kind.span(), format!("unknown geometry `{kind}` (known: mcpherson)")));
                }
                let content;
                syn::parenthesized!(content in input);
                let mut points: Vec<(String, (String, String))> = Vec::new();
                while !content.is_empty() {
                    let name: Ident = content.parse()?;
                    content.parse::<Token![=]>()?;
                    let pair;
                    syn::parenthesized!(pair in content);
                    let y = expr_until_comma(&pair, name.span())?;
                    pair.parse::<Token![,]>()?;
                    let z = expr_until_comma(&pair, name.span())?;
                    let text = |e: &ExprTokens| tokens_to_text(e).map(|t| t.0);
                    if points.iter().any(|p| name == p.0) {
                        return Err(syn::Error::new(name.span(), format!("hardpoint `{name}` given twice")));
                    }
                    points.push((name.to_string(), (text(&y)?, text(&z)?)));
                    if !content.is_empty() {
                        content.parse::<Token![,]>()?;
                    }
                }
                let mut ordered = Vec::with_capacity(5);
                for want in super::geometry::MCPHERSON_POINTS {
                    match points.iter().find(|p| p.0 == want) {
                        Some(p) => ordered.push(p.1.clone()),
                        None => {
                            return Err(syn::Error::new(
                                k.span,
                                format!("geometry mcpherson needs hardpoint `{want}` (Q, P, C, T, M)"),
                            ));
                        }
                    }
                }
                if let Some(extra) = points.iter().find(|p| !super::geometry::MCPHERSON_POINTS.contains(&p.0.as_str()))
                {
                    return Err(syn::Error::new(k.span, format!("unknown hardpoint `{}` (Q, P, C, T, M)", extra.0)));
                }
                let arr: [(String, String); 5] =
                    ordered.try_into().map_err(|_| syn::Error::new(k.span, "five hardpoints"))?;
                let g = super::geometry::mcpherson(&arr, k.span)?;
                d.merge(g, k.span)?;
                d.geometry = Some(k.span);
            } else if la.peek(kw::output) {
                let k: kw::output = input.parse()?;
                let name: Ident = input.parse()?;
                input.parse::<Token![=]>()?;
                d.outputs.push(NamedExpr { name, expr: expr_until(input, false, k.span)?, doc });
            } else {
                return Err(la.error());
            }
            input.parse::<Token![;]>()?;
        }
        if let Some(span) = d.geometry {
            let missing: Vec<&str> = super::geometry::MCPHERSON_PARAMS
                .iter()
                .copied()
                .filter(|p| !d.params.iter().any(|x| x.name == *p))
                .collect();
            if !missing.is_empty() {
                return Err(syn::Error::new(
                    span,
                    format!("geometry mcpherson needs the parameters {}", missing.join(", ")),
                ));
            }
        }
        Ok(d)
    }
}

impl Declaration {
    /// Adds the items of a generated declaration (a geometry) to this one.
    fn merge(&mut self, g: Declaration, span: Span) -> syn::Result<()> {
        self.coordinates.extend(g.coordinates);
        self.inputs.extend(g.inputs);
        self.params.extend(g.params);
        self.constants.extend(g.constants);
        self.dependents.extend(g.dependents);
        self.design.extend(g.design);
        self.dependents_span = self.dependents_span.or(g.dependents_span);
        self.constraints.extend(g.constraints);
        self.lets.extend(g.lets);
        for (slot, e) in
            [(&mut self.kinetic, g.kinetic), (&mut self.potential, g.potential), (&mut self.dissipation, g.dissipation)]
        {
            if e.is_some() {
                if slot.is_some() {
                    return Err(syn::Error::new(span, "the geometry declares the energies; do not declare them again"));
                }
                *slot = e;
            }
        }
        self.forces.extend(g.forces);
        self.options.extend(g.options);
        self.outputs.extend(g.outputs);
        Ok(())
    }
}

/// Byte ranges of the expression text and the span of the token each came from.
pub type SpanMap = Vec<(std::ops::Range<usize>, Span)>;

/// The text of expression tokens for the expression parser, and the byte range of each token in it.
pub fn tokens_to_text(e: &ExprTokens) -> Result<(String, SpanMap), syn::Error> {
    let mut text = String::new();
    let mut map = Vec::new();
    fn walk(
        tts: &[TokenTree],
        text: &mut String,
        map: &mut Vec<(std::ops::Range<usize>, Span)>,
    ) -> Result<(), syn::Error> {
        for tt in tts {
            if !text.is_empty() {
                text.push(' ');
            }
            let start = text.len();
            match tt {
                TokenTree::Group(g) => match g.delimiter() {
                    Delimiter::Parenthesis | Delimiter::None => {
                        text.push('(');
                        map.push((start..start + 1, g.span_open()));
                        let inner: Vec<TokenTree> = g.stream().into_iter().collect();
                        walk(&inner, text, map)?;
                        let end = text.len();
                        text.push(')');
                        map.push((end..end + 1, g.span_close()));
                        continue;
                    }
                    _ => {
                        return Err(syn::Error::new(
                            g.span(),
                            "not a scalar expression: brackets and braces are not allowed in expressions",
                        ));
                    }
                },
                TokenTree::Ident(i) => text.push_str(&i.to_string()),
                TokenTree::Punct(p) => text.push(p.as_char()),
                TokenTree::Literal(l) => text.push_str(&l.to_string()),
            }
            map.push((start..text.len(), tt.span()));
        }
        Ok(())
    }
    walk(&e.tokens, &mut text, &mut map)?;
    Ok((text, map))
}
