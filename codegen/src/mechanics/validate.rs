//! Validation: from the syntax tree to a [`Mechanism`] in a pool, with every error at the location of
//! the user's tokens. Several errors are collected in one pass and reported together.

use std::collections::HashMap;

use super::error::{Errors, MechError, MechErrorKind};
use super::units::{Dim, parse_unit};
use super::{DeclaredUnit, Domain, Mechanism, Output, Param, ParamRange, Places};
use crate::expr::{ExprId, ParseErrorKind, Pool, SymbolId, SymbolKind};
use crate::front::ast::{Declaration, Energy, Name, OptionDecl, RangeDecl, Source, UnitDecl};
use crate::loc::Loc;

/// The most generalized coordinates a declaration may have, a bound on the work it can ask for.
/// Generation time grows about linearly with the coordinates of a sparse system (a ring of 400 masses
/// and springs takes well under a second); how many of them the mass matrix may couple is bounded
/// separately ([`MAX_COUPLED`](super::MAX_COUPLED)), since a coupled group costs a high power
/// of its size.
pub const MAX_COORDINATES: usize = 512;

/// π to 50 decimal places, the value of the built-in constant `pi`.
const PI_DIGITS: &str = "3.14159265358979323846264338327950288419716939937511";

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
    declared: HashMap<String, Loc>,
    units: Vec<DeclaredUnit>,
    places: Places,
}

impl Builder {
    /// Declares a name, reporting a duplicate or a reserved name.
    fn claim(&mut self, name: &Name) -> bool {
        let s = &name.text;
        let letters = |c: char| c.is_ascii_alphanumeric() || c == '_';
        if !s.chars().all(letters) || s.starts_with(|c: char| c.is_ascii_digit()) {
            self.errors.at(name.loc, MechErrorKind::NotAName(s.clone()));
            return false;
        }
        if s.starts_with("__") {
            self.errors.at(name.loc, MechErrorKind::ReservedName(s.clone()));
            return false;
        }
        if s == "t" {
            self.errors.at(name.loc, MechErrorKind::TimeRedeclared);
            return false;
        }
        if s == "pi" {
            self.errors.at(name.loc, MechErrorKind::PiRedeclared);
            return false;
        }
        if self.declared.contains_key(s) {
            self.errors.at(name.loc, MechErrorKind::DeclaredTwice(s.clone()));
            return false;
        }
        self.declared.insert(s.clone(), name.loc);
        true
    }

    fn declare(&mut self, name: &Name, kind: SymbolKind) -> Option<SymbolId> {
        if !self.claim(name) {
            return None;
        }
        self.pool_declare(&name.text, name.loc, kind)
    }

    /// Declares a name implied by another (`zs_dot` by `zs`).
    fn declare_implied(&mut self, name: &str, loc: Loc, kind: SymbolKind) -> Option<SymbolId> {
        if self.declared.contains_key(name) {
            self.errors.at(loc, MechErrorKind::ImpliedTwice(name.to_string()));
            return None;
        }
        self.declared.insert(name.to_string(), loc);
        self.pool_declare(name, loc, kind)
    }

    fn pool_declare(&mut self, name: &str, loc: Loc, kind: SymbolKind) -> Option<SymbolId> {
        match self.pool.declare(name, kind) {
            Ok(id) => {
                self.scope.names.insert(name.to_string(), id);
                Some(id)
            }
            Err(e) => {
                self.errors.at(loc, e);
                None
            }
        }
    }

    /// Parses an expression, resolving names in scope.
    fn expr(&mut self, e: &Source) -> Option<ExprId> {
        if let Some(loc) = e.bracket {
            self.errors.at(loc, MechErrorKind::Brackets);
            return None;
        }
        if let Some(loc) = e.too_deep {
            self.errors.at(loc, MechErrorKind::Parse(ParseErrorKind::TooDeep));
            return None;
        }
        let scope = &mut self.scope;
        let result = self.pool.parse_with(&e.text, &mut |pool, name| {
            if let Some(&id) = scope.names.get(name) {
                return Some(id);
            }
            if name == "pi" {
                // The built-in constant, declared on first use (50 digits: exact to far below f64).
                let digits = pool.parse(PI_DIGITS).ok()?;
                let id = pool.declare_constant("pi", digits).ok()?;
                scope.names.insert(name.to_string(), id);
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
                let kind = match err.kind {
                    ParseErrorKind::UnknownSymbol(name) => {
                        let suggestion = closest(&name, self.scope.names.keys().map(String::as_str).chain(["pi", "t"]));
                        MechErrorKind::UndeclaredSymbol { name, suggestion }
                    }
                    kind => MechErrorKind::Parse(kind),
                };
                self.errors.at(e.loc_at(err.span.start), kind);
                None
            }
        }
    }

    /// Records the declared unit of `symbol`, refusing a malformed one.
    fn unit(&mut self, unit: &Option<UnitDecl>, symbol: SymbolId) {
        let Some(u) = unit else { return };
        match parse_unit(&u.text) {
            Ok(dim) => self.units.push(DeclaredUnit { symbol, dim, text: u.text.clone(), loc: u.loc }),
            Err(e) => self.errors.at(u.loc, MechErrorKind::Unit(e)),
        }
    }

    /// Refuses an acceleration written in `e` (an output or a force, `what`), at its token.
    fn no_accelerations(&mut self, e: &Source, what: &str) {
        for (range, loc) in &e.pieces {
            let Some(token) = e.text.get(range.clone()) else { continue };
            let Some(&s) = self.scope.names.get(token) else { continue };
            if self.pool.symbol(s).kind == SymbolKind::Acceleration {
                let kind =
                    MechErrorKind::ReadsAcceleration { what: what.to_string(), acc: token.to_string(), via: None };
                self.errors.at(*loc, kind);
            }
        }
    }

    fn energy(&mut self, e: &Option<Energy>) -> Option<(ExprId, Loc)> {
        e.as_ref().and_then(|e| self.expr(&e.expr).map(|x| (x, e.keyword)))
    }
}

/// The name closest to `name` by edit distance, if one is close enough to be a likely misspelling (at
/// most a third of its letters changed, at least one, and fewer than it has: a one-letter name gets no
/// suggestion, as every other one-letter name is as close) and no other is as close.
fn closest<'a>(name: &str, names: impl Iterator<Item = &'a str>) -> Option<String> {
    let length = name.chars().count();
    let limit = (length / 3).max(1).min(length.saturating_sub(1));
    if limit == 0 {
        return None;
    }
    let mut best: Option<(usize, &str, bool)> = None;
    for candidate in names.filter(|c| !c.starts_with("__")) {
        let d = edit_distance(name, candidate);
        if d > limit {
            continue;
        }
        best = match best {
            Some(b) if d > b.0 => Some(b),
            Some((bd, bc, _)) if d == bd && bc != candidate => Some((bd, bc.min(candidate), true)),
            _ => Some((d, candidate, false)),
        };
    }
    best.filter(|b| !b.2).map(|b| b.1.to_string())
}

/// The Levenshtein distance between two names.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut row = vec![i + 1];
        for (j, &cb) in b.iter().enumerate() {
            let cost = usize::from(ca != cb);
            row.push((prev[j] + cost).min(prev[j + 1] + 1).min(row[j] + 1));
        }
        prev = row;
    }
    prev[b.len()]
}

/// The symbols of the coordinates (with their implied velocities and accelerations) and inputs.
struct Variables {
    coords: Vec<SymbolId>,
    vels: Vec<SymbolId>,
    accs: Vec<SymbolId>,
    inputs: Vec<SymbolId>,
    input_rates: Vec<SymbolId>,
}

fn variables(b: &mut Builder, decl: &Declaration, model: &Name) -> Variables {
    let mut v = Variables { coords: vec![], vels: vec![], accs: vec![], inputs: vec![], input_rates: vec![] };
    for (c, unit) in decl.coordinates.iter().zip(&decl.coordinate_units) {
        let Some(q) = b.declare(c, SymbolKind::Coordinate) else { continue };
        b.unit(unit, q);
        let vel = b.declare_implied(&format!("{c}_dot"), c.loc, SymbolKind::Velocity);
        let acc = b.declare_implied(&format!("{c}_ddot"), c.loc, SymbolKind::Acceleration);
        if let (Some(vel), Some(acc)) = (vel, acc) {
            v.coords.push(q);
            v.vels.push(vel);
            v.accs.push(acc);
        }
    }
    if decl.coordinates.is_empty() {
        b.errors.at(model.loc, MechErrorKind::NoCoordinates);
    }
    if let Some(extra) = decl.coordinates.get(MAX_COORDINATES) {
        b.errors.at(extra.loc, MechErrorKind::TooManyCoordinates(decl.coordinates.len()));
    }
    for (u, unit) in decl.inputs.iter().zip(&decl.input_units) {
        let Some(s) = b.declare(u, SymbolKind::Input) else { continue };
        b.unit(unit, s);
        if let Some(r) = b.declare_implied(&format!("{u}_dot"), u.loc, SymbolKind::InputDerivative) {
            v.inputs.push(s);
            v.input_rates.push(r);
        }
    }
    v
}

/// The methods the emitted `Params` has of its own, which no parameter's getter may take.
const PARAMS_METHODS: [&str; 4] = ["values", "from_values", "groupings", "default"];

/// Refuses a parameter whose accessors would clash with those of `Params` or of another parameter
/// (`set_k` beside `k`).
fn parameter_names(b: &mut Builder, decl: &Declaration) {
    for p in &decl.params {
        let name = &p.name.text;
        if PARAMS_METHODS.contains(&name.as_str()) {
            b.errors.at(p.name.loc, MechErrorKind::ParamNameTaken(name.clone()));
        }
        for (prefix, role) in [("set_", "sets"), ("with_", "is the copy with another")] {
            let Some(base) = name.strip_prefix(prefix) else { continue };
            if decl.params.iter().any(|q| q.name.text == base) {
                b.errors
                    .at(p.name.loc, MechErrorKind::AccessorClash { name: name.clone(), other: base.to_string(), role });
            }
        }
    }
}

/// The parameters with their defaults and ranges, and the constants. The parameters' names are
/// declared first (so a constant defined by one is refused as such), then the constants, then the
/// defaults and ranges, which may use the constants.
fn parameters(b: &mut Builder, decl: &Declaration) -> Vec<Param> {
    parameter_names(b, decl);
    let mut symbols = Vec::with_capacity(decl.params.len());
    for p in &decl.params {
        let s = b.declare(&p.name, SymbolKind::Parameter);
        if let Some(s) = s {
            b.unit(&p.unit, s);
        }
        symbols.push(s);
    }
    for c in &decl.constants {
        let value = b.expr(&c.expr);
        if !b.claim(&c.name) {
            continue;
        }
        let Some(value) = value else { continue };
        match b.pool.declare_constant(&c.name.text, value) {
            Ok(id) => {
                b.scope.names.insert(c.name.text.clone(), id);
                b.unit(&c.unit, id);
                b.places.constants.push((id, value, c.expr.loc));
            }
            Err(e) => b.errors.at(c.expr.loc, e),
        }
    }
    let mut params = Vec::new();
    for (p, s) in decl.params.iter().zip(symbols) {
        let Some(s) = s else { continue };
        let Some(default) = b.expr(&p.default) else { continue };
        let value = b.pool.fold_constants(default).ok().and_then(|v| b.pool.eval_exact_f64(v));
        let range = match &p.range {
            Some(r) => param_range(b, r),
            None => Some(default_range(p.unit.as_ref())),
        };
        let Some(range) = range else { continue };
        match value {
            Some(v) if v.is_finite() && !range.contains(v) => b.errors.at(
                p.default.loc,
                MechErrorKind::DefaultOutsideRange { name: p.name.text.clone(), value: v, range: range.to_string() },
            ),
            Some(v) if v.is_finite() => params.push(Param {
                symbol: s,
                name: p.name.text.clone(),
                unit: p.unit.as_ref().map_or_else(String::new, |u| u.text.clone()),
                doc: p.doc.clone(),
                default: v,
                range,
            }),
            Some(_) => b.errors.at(p.default.loc, MechErrorKind::DefaultNotFinite(p.name.text.clone())),
            None => b.errors.at(p.default.loc, MechErrorKind::DefaultNotConstant(p.name.text.clone())),
        }
    }
    params
}

/// Dependents with their design values, intermediates, and the constraints `lhs - rhs`.
struct Geometry {
    dependents: Vec<SymbolId>,
    design: Vec<Option<ExprId>>,
    lets: Vec<(SymbolId, ExprId)>,
    constraints: Vec<(ExprId, Loc)>,
}

fn geometry(b: &mut Builder, decl: &Declaration, model: &Name) -> Geometry {
    let mut g = Geometry { dependents: vec![], design: vec![], lets: vec![], constraints: vec![] };
    for ((d, value), unit) in decl.dependents.iter().zip(&decl.design).zip(&decl.dependent_units) {
        let v = value.as_ref().and_then(|v| b.expr(v));
        if let Some(s) = b.declare(d, SymbolKind::Intermediate) {
            b.scope.rate_bases.insert(d.text.clone(), s);
            b.unit(unit, s);
            b.places.design.push(value.as_ref().map_or(d.loc, |v| v.loc));
            g.dependents.push(s);
            g.design.push(v);
        }
    }
    // Intermediates may use dependents and each other, in declaration order.
    for l in &decl.lets {
        let def = b.expr(&l.expr);
        let Some(s) = b.declare(&l.name, SymbolKind::Intermediate) else { continue };
        b.scope.rate_bases.insert(l.name.text.clone(), s);
        b.unit(&l.unit, s);
        if let Some(def) = def {
            g.lets.push((s, def));
            b.places.lets.push((s, l.expr.loc));
        }
    }
    // `X_dot` of a dependent or let `X` is its implied rate: it cannot be declared as well.
    for base in decl.dependents.iter().chain(decl.lets.iter().map(|l| &l.name)) {
        let rate = format!("{}_dot", base.text);
        if let Some(&loc) = b.declared.get(&rate) {
            b.errors.at(loc, MechErrorKind::RateDeclared { rate, base: base.text.clone() });
        }
    }
    for c in &decl.constraints {
        let (l, r) = (b.expr(&c.lhs), b.expr(&c.rhs));
        if let (Some(l), Some(r)) = (l, r) {
            let eq = b.pool.sub(l, r);
            g.constraints.push((eq, c.loc));
        }
    }
    if decl.constraints.len() != decl.dependents.len() {
        let loc = decl.dependents_loc.or(decl.constraints.first().map(|c| c.loc)).unwrap_or(model.loc);
        b.errors.at(
            loc,
            MechErrorKind::ConstraintCount { dependents: decl.dependents.len(), constraints: decl.constraints.len() },
        );
    }
    g
}

fn forces(b: &mut Builder, decl: &Declaration, n: usize) -> Vec<Option<ExprId>> {
    let mut forces = vec![None; n];
    b.places.forces = vec![Loc::WHOLE; n];
    let mut first: Vec<Option<Loc>> = vec![None; n];
    for f in &decl.forces {
        let e = b.expr(&f.expr);
        b.no_accelerations(&f.expr, &format!("the force on `{}`", f.name.text));
        match decl.coordinates.iter().position(|c| c.text == f.name.text) {
            Some(i) if i < forces.len() => {
                if let Some(at) = first[i] {
                    b.errors.at(f.name.loc, MechErrorKind::ForceTwice(f.name.text.clone()));
                    b.errors.at(at, MechErrorKind::FirstForce(f.name.text.clone()));
                    continue;
                }
                first[i] = Some(f.name.loc);
                forces[i] = e;
                b.places.forces[i] = f.expr.loc;
            }
            _ => b.errors.at(f.name.loc, MechErrorKind::NotACoordinate(f.name.text.clone())),
        }
    }
    forces
}

fn options(b: &mut Builder, decl: &Declaration) -> (bool, Vec<SymbolId>) {
    let mut drop_velocity_products = false;
    let mut small_angle = Vec::new();
    for o in &decl.options {
        match o {
            OptionDecl::DropVelocityProducts => drop_velocity_products = true,
            OptionDecl::SmallAngle(names) => {
                for n in names {
                    match b.scope.names.get(&n.text) {
                        Some(&s) => small_angle.push(s),
                        None => b.errors.at(n.loc, MechErrorKind::Undeclared(n.text.clone())),
                    }
                }
            }
        }
    }
    (drop_velocity_products, small_angle)
}

/// The range of a parameter without a declared one: masses and moments of inertia (a unit of the
/// dimension of `kg` or `kg*m^2`, however it is written) are positive, everything else may take any
/// finite value.
fn default_range(unit: Option<&UnitDecl>) -> ParamRange {
    match unit.map(|u| parse_unit(&u.text)) {
        Some(Ok(dim)) if dim == Dim::MASS || dim == Dim::INERTIA => ParamRange::POSITIVE,
        _ => ParamRange::ANY,
    }
}

/// A declared parameter range: bounds are constant expressions or `inf`, `-inf`.
fn param_range(b: &mut Builder, r: &RangeDecl) -> Option<ParamRange> {
    let mut value_of = |s: &Source| match s.text.replace(' ', "").as_str() {
        "inf" | "+inf" => Some(f64::INFINITY),
        "-inf" => Some(f64::NEG_INFINITY),
        _ => bound(b, s),
    };
    let (lo, hi) = (value_of(&r.lo)?, value_of(&r.hi)?);
    let range = ParamRange { lo, hi, open: r.open };
    if !(lo < hi || (!r.open && lo == hi)) {
        b.errors.at(r.loc, MechErrorKind::EmptyParamRange(range.to_string()));
        return None;
    }
    Some(range)
}

/// A constant bound of a range, as `f64`.
fn bound(b: &mut Builder, e: &Source) -> Option<f64> {
    let v = b.expr(e)?;
    let value = b.pool.fold_constants(v).ok().and_then(|v| b.pool.eval_exact_f64(v));
    match value {
        Some(v) if v.is_finite() => Some(v),
        _ => {
            b.errors.at(e.loc, MechErrorKind::BoundNotConstant);
            None
        }
    }
}

/// The declared ranges: each a linear combination of the coordinates with constant coefficients.
fn domains(b: &mut Builder, decl: &Declaration, coords: &[SymbolId]) -> Vec<Domain> {
    let mut out = Vec::new();
    for d in &decl.domains {
        let (e, lo, hi) = (b.expr(&d.expr), bound(b, &d.lo), bound(b, &d.hi));
        let (Some(e), Some(lo), Some(hi)) = (e, lo, hi) else { continue };
        let text = d.expr.text.clone();
        let Some((coeffs, offset)) = linear_in(&mut b.pool, e, coords) else {
            b.errors.at(d.expr.loc, MechErrorKind::DomainNotLinear(text));
            continue;
        };
        if lo >= hi {
            b.errors.at(d.lo.loc, MechErrorKind::EmptyRange { text, lo, hi });
            continue;
        }
        out.push(Domain { expr: e, coeffs, offset, lo, hi, text, loc: d.loc });
    }
    out
}

/// `e` as `coeffs . q + offset` with numeric coefficients, if it is linear in `coords` and reads
/// nothing else.
fn linear_in(pool: &mut Pool, e: ExprId, coords: &[SymbolId]) -> Option<(Vec<f64>, f64)> {
    let e = pool.fold_constants(e).ok()?;
    if pool.free_symbols(e).iter().any(|s| !coords.contains(s)) {
        return None;
    }
    let mut coeffs = Vec::with_capacity(coords.len());
    let mut rest = e;
    for &q in coords {
        let c = pool.diff(e, q).ok()?;
        let value = pool.eval_exact_f64(c)?;
        let qe = pool.sym(q);
        let term = pool.mul2(c, qe);
        rest = pool.sub(rest, term);
        coeffs.push(value);
    }
    let rest = pool.expand(rest).ok()?;
    let offset = pool.eval_exact_f64(rest)?;
    Some((coeffs, offset))
}

fn outputs(b: &mut Builder, decl: &Declaration) -> Vec<Output> {
    let mut outputs = Vec::new();
    let mut output_names: HashMap<String, Loc> = HashMap::new();
    for o in &decl.outputs {
        let e = b.expr(&o.expr);
        b.no_accelerations(&o.expr, &format!("output `{}`", o.name.text));
        if output_names.insert(o.name.text.clone(), o.name.loc).is_some() {
            b.errors.at(o.name.loc, MechErrorKind::OutputTwice(o.name.text.clone()));
            continue;
        }
        if let Some(e) = e {
            let unit = match o.unit.as_ref().map(|u| (u, parse_unit(&u.text))) {
                Some((u, Ok(dim))) => Some((dim, u.loc)),
                Some((u, Err(e))) => {
                    b.errors.at(u.loc, MechErrorKind::Unit(e));
                    None
                }
                None => None,
            };
            outputs.push(Output {
                name: o.name.text.clone(),
                unit: o.unit.as_ref().map_or_else(String::new, |u| u.text.clone()),
                dim: unit,
                expr: e,
                doc: o.doc.clone(),
                loc: o.name.loc,
            });
        }
    }
    outputs
}

/// Validates a declaration and builds its mechanism.
pub fn validate(decl: &Declaration) -> Result<Mechanism, Vec<MechError>> {
    let mut b = Builder {
        pool: Pool::new(),
        scope: Scope { names: HashMap::new(), rate_bases: HashMap::new(), pending_rates: Vec::new() },
        errors: Errors::default(),
        declared: HashMap::new(),
        units: Vec::new(),
        places: Places::default(),
    };
    let Some(name) = decl.name.clone() else {
        return Err(vec![MechError::new(Loc::WHOLE, MechErrorKind::MissingName)]);
    };
    b.pool.defer_derivatives();
    let time = b.pool.declare("t", SymbolKind::Time).expect("fresh pool");
    b.scope.names.insert("t".into(), time);
    b.declared.insert("t".into(), Loc::WHOLE);

    let vars = variables(&mut b, decl, &name);
    let params = parameters(&mut b, decl);
    let geo = geometry(&mut b, decl, &name);
    let kinetic = b.energy(&decl.kinetic);
    let potential = b.energy(&decl.potential);
    let dissipation = b.energy(&decl.dissipation);
    b.places.potential = potential.map_or(name.loc, |p| p.1);
    b.places.dissipation = dissipation.map_or(name.loc, |d| d.1);
    if decl.kinetic.is_none() {
        b.errors.at(name.loc, MechErrorKind::MissingKinetic);
    }
    let forces = forces(&mut b, decl, vars.coords.len());
    let (drop_velocity_products, small_angle) = options(&mut b, decl);
    let outputs = outputs(&mut b, decl);
    let domains = domains(&mut b, decl, &vars.coords);
    if !b.errors.is_empty() {
        b.errors.finish()?;
    }
    for (s, def) in geo.lets {
        b.pool.define(s, def);
    }
    let zero = b.pool.zero();
    let display_name = decl.display_name.clone().unwrap_or_else(|| name.text.replace('_', "-"));
    Ok(Mechanism {
        name: name.text.clone(),
        name_loc: name.loc,
        display_name,
        doc: decl.doc.clone(),
        time,
        coords: vars.coords,
        vels: vars.vels,
        accs: vars.accs,
        inputs: vars.inputs,
        input_rates: vars.input_rates,
        params,
        dependents: geo.dependents,
        design: geo.design,
        constraints: geo.constraints,
        pending_rates: std::mem::take(&mut b.scope.pending_rates),
        kinetic: kinetic.map(|k| k.0).unwrap_or(zero),
        kinetic_loc: kinetic.map_or(name.loc, |k| k.1),
        potential: potential.map_or(zero, |p| p.0),
        dissipation: dissipation.map_or(zero, |d| d.0),
        forces: forces.into_iter().map(|f| f.unwrap_or(zero)).collect(),
        drop_velocity_products,
        small_angle,
        outputs,
        domains,
        units: b.units,
        places: b.places,
        pool: b.pool,
    })
}
