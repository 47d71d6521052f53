//! Dimensional analysis of a declaration: every symbol has a dimension, declared (`parameter k: "N/m"`)
//! or inferred, and every statement constrains them — the terms of a sum agree, functions take
//! dimensionless arguments, `T` and `V` are energies, `D` a power, a force is an energy per unit of its
//! coordinate, a declared unit is the unit of its expression. Unknown dimensions are unknowns of a
//! linear system (a product adds dimensions, a power scales them), solved exactly as the statements
//! come; the first statement that contradicts the others is the error, naming both dimensions.

use std::collections::HashMap;

use num_rational::Rational64;
use num_traits::{ToPrimitive, Zero};

use super::Mechanism;
use super::error::{MechError, MechErrorKind};
use super::units::Dim;
use crate::expr::{ExprId, Node, SymbolId, SymbolKind};
use crate::loc::Loc;

type R = Rational64;

/// A dimension as an affine form of the unknown dimensions: `sum c_i X_i + constant`, with real (not
/// doubled) exponents.
#[derive(Clone, Debug, PartialEq)]
struct Affine {
    vars: Vec<(usize, R)>,
    constant: [R; 7],
}

impl Affine {
    fn known(d: Dim) -> Affine {
        Affine { vars: Vec::new(), constant: std::array::from_fn(|i| R::new(i64::from(d.0[i]), 2)) }
    }

    fn var(v: usize) -> Affine {
        Affine { vars: vec![(v, R::from_integer(1))], constant: [R::zero(); 7] }
    }

    fn scaled(&self, k: R) -> Affine {
        Affine { vars: self.vars.iter().map(|&(v, c)| (v, c * k)).collect(), constant: self.constant.map(|c| c * k) }
    }

    fn plus(&self, o: &Affine) -> Affine {
        let mut vars = self.vars.clone();
        for &(v, c) in &o.vars {
            match vars.iter_mut().find(|x| x.0 == v) {
                Some(x) => x.1 += c,
                None => vars.push((v, c)),
            }
        }
        vars.retain(|x| !x.1.is_zero());
        vars.sort_by_key(|x| x.0);
        Affine { vars, constant: std::array::from_fn(|i| self.constant[i] + o.constant[i]) }
    }

    fn minus(&self, o: &Affine) -> Affine {
        self.plus(&o.scaled(R::from_integer(-1)))
    }

    /// The dimension as text (`` `N/m` ``, `` `m^(2/3)*s^(1/3)` ``), when no unknown remains.
    fn text(&self) -> Option<String> {
        if let Some(d) = self.dim() {
            return Some(format!("`{d}`"));
        }
        if !self.vars.is_empty() {
            return None;
        }
        let base = ["m", "kg", "s", "A", "K", "mol", "cd"];
        let parts: Vec<String> = super::units::SHOWN
            .iter()
            .map(|&i| (base[i], &self.constant[i]))
            .filter(|(_, e)| !e.is_zero())
            .map(|(b, e)| if e.is_integer() { format!("{b}^{e}") } else { format!("{b}^({e})") })
            .collect();
        Some(format!("`{}`", parts.join("*")))
    }

    /// The dimension, when no unknown remains (exponents that are multiples of 1/2).
    fn dim(&self) -> Option<Dim> {
        if !self.vars.is_empty() {
            return None;
        }
        let mut out = [0i32; 7];
        for (o, c) in out.iter_mut().zip(&self.constant) {
            let doubled = *c * R::from_integer(2);
            if !doubled.is_integer() {
                return None;
            }
            *o = doubled.to_integer().to_i32()?;
        }
        Some(Dim(out))
    }
}

/// What an equation says, for its message.
#[derive(Clone, Debug)]
enum Claim {
    /// Two terms of a sum.
    Sum,
    /// The argument of a function must be dimensionless.
    Argument(&'static str),
    /// The two arguments of `atan2`.
    Atan2,
    /// A statement must have a dimension, described (`an energy`).
    Must(String),
    /// A declared unit of a symbol.
    DeclaredSymbol(String),
    /// A declared unit of an expression (an output).
    DeclaredExpr(String),
}

/// The linear system of the unknown dimensions, in reduced row echelon form: each row expresses its
/// pivot unknown by the others (none of them a pivot) and a constant.
#[derive(Default)]
struct System {
    rows: Vec<(usize, Affine)>,
    /// The row of each pivot unknown.
    row_of: HashMap<usize, usize>,
}

impl System {
    /// `e` with every pivot unknown replaced by its row (rows hold no pivots, so one pass does).
    fn reduce(&self, e: &Affine) -> Affine {
        let mut out = Affine { vars: Vec::new(), constant: e.constant };
        let mut parts = Vec::new();
        for &(v, c) in &e.vars {
            match self.row_of.get(&v) {
                Some(&r) => parts.push(self.rows[r].1.scaled(c)),
                None => out.vars.push((v, c)),
            }
        }
        for p in &parts {
            out = out.plus(p);
        }
        out
    }

    /// Adds `e = 0`; `false` when it contradicts the system.
    fn add(&mut self, e: &Affine) -> bool {
        let e = self.reduce(e);
        // The newest unknown becomes the pivot: a statement usually relates a new unknown to those
        // before it (`x1 - x0`, `x2 - x1`, ... along a chain), so earlier rows need no update.
        let Some(&(pivot, c)) = e.vars.last() else {
            return e.constant.iter().all(Zero::is_zero);
        };
        // pivot = -(rest) / c
        let row = e.minus(&Affine::var(pivot).scaled(c)).scaled(-c.recip());
        for (_, r) in &mut self.rows {
            if let Some(&(_, k)) = r.vars.iter().find(|x| x.0 == pivot) {
                *r = r.minus(&Affine::var(pivot).scaled(k)).plus(&row.scaled(k));
            }
        }
        self.row_of.insert(pivot, self.rows.len());
        self.rows.push((pivot, row));
        true
    }
}

/// The dimensions a checked declaration resolved (`None` where they stay undetermined).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Dimensions {
    /// Of each coordinate.
    pub coordinates: Vec<Option<Dim>>,
    /// Of each input.
    pub inputs: Vec<Option<Dim>>,
    /// Of each output.
    pub outputs: Vec<Option<Dim>>,
}

/// The checker: the unknowns, the symbols' dimensions and the system.
struct Checker<'m> {
    m: &'m Mechanism,
    unknowns: HashMap<SymbolId, usize>,
    symbols: HashMap<SymbolId, Affine>,
    nodes: HashMap<ExprId, Affine>,
    system: System,
    /// The statement being checked, for errors.
    here: (Loc, String),
}

impl Checker<'_> {
    fn unknown(&mut self, s: SymbolId) -> Affine {
        let n = self.unknowns.len();
        Affine::var(*self.unknowns.entry(s).or_insert(n))
    }

    /// The dimension of a symbol.
    fn symbol(&mut self, s: SymbolId) -> Result<Affine, MechError> {
        if let Some(a) = self.symbols.get(&s) {
            return Ok(a.clone());
        }
        let m = self.m;
        let t = Affine::known(Dim::TIME);
        let index = |v: &[SymbolId]| v.iter().position(|&x| x == s);
        let sym = m.pool.symbol(s);
        let a = if s == m.time {
            t
        } else if let Some(i) = index(&m.vels) {
            self.symbol(m.coords[i])?.minus(&t)
        } else if let Some(i) = index(&m.accs) {
            self.symbol(m.coords[i])?.minus(&t.scaled(R::from_integer(2)))
        } else if let Some(i) = index(&m.input_rates) {
            self.symbol(m.inputs[i])?.minus(&t)
        } else if let Some(&(_, base)) = m.pending_rates.iter().find(|r| r.0 == s) {
            self.symbol(base)?.minus(&t)
        } else if let Some(&(_, e, x)) = m.pool.deferred.as_deref().unwrap_or(&[]).iter().find(|d| d.0 == s) {
            let (de, dx) = (self.expr(e)?, self.symbol(x)?);
            de.minus(&dx)
        } else if let Some(def) = sym.definition.filter(|_| !m.dependents.contains(&s)) {
            let written = m.places.constants.iter().find(|c| c.0 == s).map(|c| c.1);
            match (sym.kind, written) {
                (SymbolKind::Intermediate, _) => self.expr(def)?,
                // A constant defined by others has their dimension; one given as a number is a
                // quantity of some unit, inferred from where it is used (unless declared); `pi` is a
                // number.
                (SymbolKind::Constant, _) if sym.name == "pi" => Affine::known(Dim::ONE),
                (SymbolKind::Constant, Some(w)) if !matches!(m.pool.node(w), Node::Num(_)) => self.expr(w)?,
                _ => self.unknown(s),
            }
        } else {
            self.unknown(s)
        };
        self.symbols.insert(s, a.clone());
        Ok(a)
    }

    /// The dimension of an expression, adding the equations its sums and functions imply.
    fn expr(&mut self, e: ExprId) -> Result<Affine, MechError> {
        for id in self.m.pool.reachable(&[e]) {
            if self.nodes.contains_key(&id) {
                continue;
            }
            let a = self.node(id)?;
            self.nodes.insert(id, a);
        }
        Ok(self.nodes[&e].clone())
    }

    fn node(&mut self, id: ExprId) -> Result<Affine, MechError> {
        let pool = &self.m.pool;
        let one = Affine::known(Dim::ONE);
        Ok(match pool.node(id).clone() {
            Node::Num(_) => one,
            Node::Sym(s) => self.symbol(s)?,
            Node::Add(terms) => {
                let first = self.nodes[&terms[0]].clone();
                for t in terms.iter().skip(1) {
                    let other = self.nodes[t].clone();
                    self.claim(&first, &other, Claim::Sum)?;
                }
                first
            }
            Node::Mul(factors) => factors.iter().fold(one, |acc, f| acc.plus(&self.nodes[f])),
            Node::Pow(b, x) => {
                let (p, q) = (x.numer().to_i64(), x.denom().to_i64());
                match (p, q) {
                    (Some(p), Some(q)) => self.nodes[&b].scaled(R::new(p, q)),
                    _ => {
                        self.claim(&self.nodes[&b].clone(), &one, Claim::Argument("a huge power"))?;
                        one
                    }
                }
            }
            Node::Call(f, a) => {
                self.claim(&self.nodes[&a].clone(), &one, Claim::Argument(f.name()))?;
                one
            }
            Node::Atan2([y, x]) => {
                let (ya, xa) = (self.nodes[&y].clone(), self.nodes[&x].clone());
                self.claim(&ya, &xa, Claim::Atan2)?;
                one
            }
        })
    }

    /// Adds `left = right`, or the error naming both (as far as they are known).
    fn claim(&mut self, left: &Affine, right: &Affine, claim: Claim) -> Result<(), MechError> {
        if self.system.add(&left.minus(right)) {
            return Ok(());
        }
        let show = |a: &Affine| self.system.reduce(a).text().unwrap_or_else(|| "of an undetermined dimension".into());
        let (l, r) = (show(left), show(right));
        let what = &self.here.1;
        let message = match claim {
            Claim::Sum => format!("{what}: a sum adds {l} and {r}, which have different dimensions"),
            Claim::Argument(f) => {
                format!("{what}: the argument of `{f}` must be dimensionless (an angle or a ratio), but it is {l}")
            }
            Claim::Atan2 => {
                format!("{what}: the arguments of `atan2` must have one dimension, but they are {l} and {r}")
            }
            Claim::Must(need) => format!("{what} must be {r} ({need}), but it is {l}"),
            Claim::DeclaredSymbol(unit) => {
                format!("{what} is declared in \"{unit}\" ({r}), but the declaration uses it as {l}")
            }
            Claim::DeclaredExpr(unit) => format!("{what} is declared in \"{unit}\" ({r}), but its expression is {l}"),
        };
        let kind = MechErrorKind::Dimension(message);
        Err(MechError::new(self.here.0, kind))
    }

    fn at(&mut self, loc: Loc, what: impl Into<String>) {
        self.here = (loc, what.into());
    }
}

impl Mechanism {
    /// Checks the dimensions of every statement and resolves those of the coordinates, inputs and
    /// outputs.
    pub(super) fn check_dimensions(&self) -> Result<Dimensions, MechError> {
        let mut c = Checker {
            m: self,
            unknowns: HashMap::new(),
            symbols: HashMap::new(),
            nodes: HashMap::new(),
            system: System::default(),
            here: (self.name_loc, String::new()),
        };
        for u in &self.units {
            let name = self.name_of(u.symbol);
            c.at(u.loc, format!("`{name}`"));
            let a = c.symbol(u.symbol)?;
            c.claim(&a, &Affine::known(u.dim), Claim::DeclaredSymbol(u.text.clone()))?;
        }
        let statements =
            self.places.constants.iter().map(|&(s, _, loc)| (s, loc)).chain(self.places.lets.iter().copied());
        for (s, loc) in statements {
            c.at(loc, format!("`{}`", self.name_of(s)));
            c.symbol(s)?;
        }
        for (k, ((&d, design), &loc)) in self.dependents.iter().zip(&self.design).zip(&self.places.design).enumerate() {
            c.at(loc, format!("the design value of `{}`", self.name_of(d)));
            if let Some(v) = design.filter(|&v| !matches!(self.pool.node(v), Node::Num(_))) {
                let (dv, vv) = (c.symbol(d)?, c.expr(v)?);
                c.claim(&vv, &dv, Claim::Must(format!("in the unit of `{}`", self.name_of(d))))?;
            }
            let _ = k;
        }
        for (k, &(eq, loc)) in self.constraints.iter().enumerate() {
            c.at(loc, format!("constraint {}", k + 1));
            c.expr(eq)?;
        }
        let energy = Affine::known(Dim::ENERGY);
        let zero = self.pool.zero();
        for (e, loc, what, need) in [
            (self.kinetic, self.kinetic_loc, "the kinetic energy T", (Dim::ENERGY, "an energy")),
            (self.potential, self.places.potential, "the potential energy V", (Dim::ENERGY, "an energy")),
            (self.dissipation, self.places.dissipation, "the dissipation function D", (Dim::POWER, "a power, J/s")),
        ] {
            if e == zero {
                continue;
            }
            c.at(loc, what);
            let a = c.expr(e)?;
            c.claim(&a, &Affine::known(need.0), Claim::Must(need.1.into()))?;
        }
        for (i, &f) in self.forces.iter().enumerate() {
            if f == zero {
                continue;
            }
            let q = self.name_of(self.coords[i]);
            c.at(self.places.forces.get(i).copied().unwrap_or(self.name_loc), format!("the force on `{q}`"));
            let (fa, qa) = (c.expr(f)?, c.symbol(self.coords[i])?);
            c.claim(&fa, &energy.minus(&qa), Claim::Must(format!("an energy per unit of `{q}`")))?;
        }
        let mut outputs = Vec::with_capacity(self.outputs.len());
        for o in &self.outputs {
            c.at(o.loc, format!("output `{}`", o.name));
            let a = c.expr(o.expr)?;
            if let Some((dim, loc)) = o.dim {
                c.at(loc, format!("output `{}`", o.name));
                c.claim(&a, &Affine::known(dim), Claim::DeclaredExpr(o.unit.clone()))?;
            }
            outputs.push(a);
        }
        for d in &self.domains {
            c.at(d.loc, format!("the domain `{}`", d.text));
            c.expr(d.expr)?;
        }
        let resolve = |c: &mut Checker<'_>, s: SymbolId| c.symbol(s).ok().and_then(|a| c.system.reduce(&a).dim());
        Ok(Dimensions {
            coordinates: self.coords.iter().map(|&q| resolve(&mut c, q)).collect(),
            inputs: self.inputs.iter().map(|&u| resolve(&mut c, u)).collect(),
            outputs: outputs.iter().map(|a| c.system.reduce(a).dim()).collect(),
        })
    }
}
