//! Validation: from the syntax tree to a [`Mechanism`] in a pool, with every error pointing at the
//! user's tokens. Several errors are collected in one pass and reported together.

use std::collections::HashMap;

use proc_macro2::Span;
use syn::Ident;

use super::ast::{Declaration, ExprTokens, OptionDecl};
use super::parse::tokens_to_text;
use crate::expr::{ExprId, ParseErrorKind, Pool, SymbolId, SymbolKind};
use crate::mechanics::{Mechanism, Output, Param};

/// Collects errors (serde's `Ctxt`): report them all, not just the first.
#[derive(Default)]
pub(crate) struct Errors(Vec<syn::Error>);

impl Errors {
    pub(crate) fn push(&mut self, e: syn::Error) {
        self.0.push(e);
    }

    pub(crate) fn at(&mut self, span: Span, msg: impl std::fmt::Display) {
        self.0.push(syn::Error::new(span, msg));
    }

    pub(crate) fn finish(self) -> Result<(), syn::Error> {
        let mut it = self.0.into_iter();
        match it.next() {
            None => Ok(()),
            Some(mut first) => {
                for e in it {
                    first.combine(e);
                }
                Err(first)
            }
        }
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// Names in scope and what they stand for.
struct Scope {
    names: HashMap<String, SymbolId>,
    /// Symbols whose `_dot` may be written (dependent coordinates and intermediates).
    rate_bases: HashMap<String, SymbolId>,
    /// `X_dot` symbols created on first use, to be defined as `d X / dt` once `X` is defined.
    pending_rates: Vec<(SymbolId, SymbolId)>,
}

struct Builder {
    pool: Pool,
    scope: Scope,
    errors: Errors,
    declared: HashMap<String, Span>,
}

impl Builder {
    /// Declares a name, reporting a duplicate or a reserved name.
    fn claim(&mut self, name: &Ident) -> bool {
        let s = name.to_string();
        if s.starts_with("__") {
            self.errors.at(name.span(), format!("`{s}`: names starting with `__` are reserved for generated code"));
            return false;
        }
        if s == "t" {
            self.errors.at(name.span(), "`t` is time and cannot be redeclared");
            return false;
        }
        if let Some(_prev) = self.declared.get(&s) {
            self.errors.at(name.span(), format!("`{s}` is declared twice"));
            return false;
        }
        self.declared.insert(s, name.span());
        true
    }

    fn declare(&mut self, name: &Ident, kind: SymbolKind) -> Option<SymbolId> {
        if !self.claim(name) {
            return None;
        }
        self.pool_declare(&name.to_string(), name.span(), kind)
    }

    /// Declares a name implied by another (`zs_dot` by `zs`).
    fn declare_implied(&mut self, name: &str, span: Span, kind: SymbolKind) -> Option<SymbolId> {
        if self.declared.contains_key(name) {
            self.errors.at(span, format!("`{name}` is declared twice (it is implied by this declaration)"));
            return None;
        }
        self.declared.insert(name.to_string(), span);
        self.pool_declare(name, span, kind)
    }

    fn pool_declare(&mut self, name: &str, span: Span, kind: SymbolKind) -> Option<SymbolId> {
        match self.pool.declare(name, kind) {
            Ok(id) => {
                self.scope.names.insert(name.to_string(), id);
                Some(id)
            }
            Err(e) => {
                self.errors.at(span, e);
                None
            }
        }
    }

    /// Parses an expression, resolving names in scope.
    fn expr(&mut self, e: &ExprTokens) -> Option<ExprId> {
        let (text, map) = match tokens_to_text(e) {
            Ok(x) => x,
            Err(err) => {
                self.errors.push(err);
                return None;
            }
        };
        let scope = &mut self.scope;
        let result = self.pool.parse_with(&text, &mut |pool, name| {
            if let Some(&id) = scope.names.get(name) {
                return Some(id);
            }
            let base = name.strip_suffix("_dot")?;
            let &base_id = scope.rate_bases.get(base)?;
            let id = pool.declare(name, SymbolKind::Intermediate).ok()?;
            scope.names.insert(name.to_string(), id);
            scope.pending_rates.push((id, base_id));
            Some(id)
        });
        match result {
            Ok(id) => Some(id),
            Err(err) => {
                let span = map
                    .iter()
                    .find(|(r, _)| r.start <= err.span.start && err.span.start < r.end.max(r.start + 1))
                    .or_else(|| map.iter().rev().find(|(r, _)| r.start <= err.span.start))
                    .map_or(e.span, |(_, s)| *s);
                let msg = match &err.kind {
                    ParseErrorKind::UnexpectedToken(t) if t == "," => {
                        "not a scalar expression: unexpected `,`".to_string()
                    }
                    ParseErrorKind::UnexpectedChar(c) if "[]{}".contains(*c) => {
                        format!("not a scalar expression: unexpected `{c}`")
                    }
                    kind => kind.to_string(),
                };
                self.errors.at(span, msg);
                None
            }
        }
    }
}

/// Validates a declaration and builds its mechanism.
pub fn build(decl: &Declaration) -> Result<Mechanism, syn::Error> {
    let mut b = Builder {
        pool: Pool::new(),
        scope: Scope { names: HashMap::new(), rate_bases: HashMap::new(), pending_rates: Vec::new() },
        errors: Errors::default(),
        declared: HashMap::new(),
    };
    let Some(name) = decl.name.clone() else {
        return Err(syn::Error::new(Span::call_site(), "missing `model NAME;`: every mechanism needs a name"));
    };
    b.pool.defer_derivatives();
    let time = b.pool.declare("t", SymbolKind::Time).expect("fresh pool");
    b.scope.names.insert("t".into(), time);
    b.declared.insert("t".into(), Span::call_site());

    let mut coords = Vec::new();
    let mut vels = Vec::new();
    let mut accs = Vec::new();
    for c in &decl.coordinates {
        let Some(q) = b.declare(c, SymbolKind::Coordinate) else { continue };
        let v = b.declare_implied(&format!("{c}_dot"), c.span(), SymbolKind::Velocity);
        let a = b.declare_implied(&format!("{c}_ddot"), c.span(), SymbolKind::Acceleration);
        if let (Some(v), Some(a)) = (v, a) {
            coords.push(q);
            vels.push(v);
            accs.push(a);
        }
    }
    if decl.coordinates.is_empty() {
        b.errors.at(name.span(), "declare at least one generalized coordinate (`coordinates q1, q2;`)");
    }
    let mut inputs = Vec::new();
    let mut input_rates = Vec::new();
    for u in &decl.inputs {
        let Some(s) = b.declare(u, SymbolKind::Input) else { continue };
        if let Some(r) = b.declare_implied(&format!("{u}_dot"), u.span(), SymbolKind::InputDerivative) {
            inputs.push(s);
            input_rates.push(r);
        }
    }
    let mut params = Vec::new();
    for p in &decl.params {
        let default = b.expr(&p.default);
        let Some(s) = b.declare(&p.name, SymbolKind::Parameter) else { continue };
        let Some(default) = default else { continue };
        let value = b.pool.fold_constants(default).ok().and_then(|v| b.pool.eval_exact_f64(v));
        match value {
            Some(v) if v.is_finite() => params.push(Param {
                symbol: s,
                name: p.name.to_string(),
                unit: p.unit.clone(),
                doc: p.doc.clone(),
                default: v,
            }),
            Some(_) => b.errors.at(p.default.span, format!("default of `{}` is not a finite number", p.name)),
            None => b.errors.at(p.default.span, format!("default of `{}` must be a constant expression", p.name)),
        }
    }
    for c in &decl.constants {
        let value = b.expr(&c.expr);
        if !b.claim(&c.name) {
            continue;
        }
        let Some(value) = value else { continue };
        match b.pool.declare_constant(&c.name.to_string(), value) {
            Ok(id) => {
                b.scope.names.insert(c.name.to_string(), id);
            }
            Err(e) => b.errors.at(c.expr.span, e),
        }
    }
    let mut dependents = Vec::new();
    let mut design = Vec::new();
    for (d, value) in decl.dependents.iter().zip(&decl.design) {
        let v = value.as_ref().and_then(|v| b.expr(v));
        if let Some(s) = b.declare(d, SymbolKind::Intermediate) {
            b.scope.rate_bases.insert(d.to_string(), s);
            dependents.push(s);
            design.push(v);
        }
    }
    // Intermediates may use dependents and each other, in declaration order.
    let mut lets = Vec::new();
    for l in &decl.lets {
        let def = b.expr(&l.expr);
        let Some(s) = b.declare(&l.name, SymbolKind::Intermediate) else { continue };
        b.scope.rate_bases.insert(l.name.to_string(), s);
        if let Some(def) = def {
            lets.push((s, def));
        }
    }
    let mut constraints = Vec::new();
    for c in &decl.constraints {
        let (l, r) = (b.expr(&c.lhs), b.expr(&c.rhs));
        if let (Some(l), Some(r)) = (l, r) {
            let eq = b.pool.sub(l, r);
            constraints.push((eq, c.span));
        }
    }
    if decl.constraints.len() != decl.dependents.len() {
        let span = decl.dependents_span.or(decl.constraints.first().map(|c| c.span)).unwrap_or(name.span());
        b.errors.at(
            span,
            format!(
                "{} dependent coordinate(s) but {} constraint(s): each dependent coordinate needs exactly one constraint",
                decl.dependents.len(),
                decl.constraints.len()
            ),
        );
    }
    let energy = |b: &mut Builder, e: &Option<super::ast::Energy>| {
        e.as_ref().and_then(|e| b.expr(&e.expr).map(|x| (x, e.keyword)))
    };
    let kinetic = energy(&mut b, &decl.kinetic);
    let potential = energy(&mut b, &decl.potential);
    let dissipation = energy(&mut b, &decl.dissipation);
    if decl.kinetic.is_none() {
        b.errors.at(name.span(), "missing `kinetic = ...;`: the kinetic energy T is required");
    }
    let mut forces = vec![None; coords.len()];
    for f in &decl.forces {
        let e = b.expr(&f.expr);
        match decl.coordinates.iter().position(|c| *c == f.name) {
            Some(i) if i < forces.len() => forces[i] = e,
            _ => b.errors.at(f.name.span(), format!("`{}` is not a generalized coordinate", f.name)),
        }
    }
    let mut drop_velocity_products = false;
    let mut small_angle = Vec::new();
    for o in &decl.options {
        match o {
            OptionDecl::DropVelocityProducts(_) => drop_velocity_products = true,
            OptionDecl::SmallAngle(_, names) => {
                for n in names {
                    match b.scope.names.get(&n.to_string()) {
                        Some(&s) => small_angle.push(s),
                        None => b.errors.at(n.span(), format!("undeclared symbol `{n}`")),
                    }
                }
            }
        }
    }
    let mut outputs = Vec::new();
    let mut output_names: HashMap<String, Span> = HashMap::new();
    for o in &decl.outputs {
        let e = b.expr(&o.expr);
        if output_names.insert(o.name.to_string(), o.name.span()).is_some() {
            b.errors.at(o.name.span(), format!("output `{}` is declared twice", o.name));
            continue;
        }
        if let Some(e) = e {
            outputs.push(Output { name: o.name.to_string(), expr: e, doc: o.doc.clone(), span: o.name.span() });
        }
    }
    if !b.errors.is_empty() {
        b.errors.finish()?;
    }
    for (s, def) in lets {
        let name = b.pool.symbol(s).name.clone();
        b.pool.declare_intermediate(&name, def).map_err(|e| syn::Error::new(name_span(decl, &name), e))?;
    }
    let zero = b.pool.zero();
    let display_name = decl.display_name.clone().unwrap_or_else(|| name.to_string().replace('_', "-"));
    Ok(Mechanism {
        name: name.to_string(),
        name_span: name.span(),
        display_name,
        doc: decl.doc.clone(),
        time,
        coords,
        vels,
        accs,
        inputs,
        input_rates,
        params,
        dependents,
        design,
        constraints,
        pending_rates: std::mem::take(&mut b.scope.pending_rates),
        kinetic: kinetic.map(|k| k.0).unwrap_or(zero),
        kinetic_span: kinetic.map_or(name.span(), |k| k.1),
        potential: potential.map_or(zero, |p| p.0),
        dissipation: dissipation.map_or(zero, |d| d.0),
        forces: forces.into_iter().map(|f| f.unwrap_or(zero)).collect(),
        drop_velocity_products,
        small_angle,
        residual_checks: Vec::new(),
        warm: None,
        pose_trig: Vec::new(),
        outputs,
        pool: b.pool,
    })
}

fn name_span(decl: &Declaration, name: &str) -> Span {
    decl.lets.iter().find(|l| l.name == name).map_or(Span::call_site(), |l| l.name.span())
}
