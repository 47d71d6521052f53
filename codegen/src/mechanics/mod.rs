//! Mechanics: a validated mechanism (coordinates, constraints, energies) and the derivation of its
//! equations of motion by Lagrange's equations, `d/dt(∂L/∂q̇) − ∂L/∂q + ∂D/∂q̇ = Q`, separated as
//! `M(q) q̈ + h(q, q̇, u, u̇) = 0` and solved for `q̈` without branches.
//!
//! This stage knows no syntax: it reads the front end's syntax-free tree ([`validate`]) and reports
//! [`MechError`]s at opaque locations that the pipeline maps back to the user's tokens.

mod certify;
mod choose;
mod closed;
mod combination;
mod constraints;
mod dimensions;
mod error;
mod jacobian;
mod lagrange;
mod newton;
mod pose;
mod units;
mod validate;

pub use certify::{Certificate, LINE_SAMPLES, MAX_STEPS, StartKind, TOLERANCE};
pub use dimensions::Dimensions;
pub use error::{MechError, MechErrorKind};
pub use lagrange::MAX_COUPLED;
pub use pose::WARM_ITERATIONS;
pub use units::{Dim, UnitError, parse_unit};
pub use validate::{MAX_COORDINATES, validate};

use crate::expr::{AlgebraError, ExprId, Pool, SymbolId, SymbolKind};
use crate::loc::Loc;

/// A runtime parameter.
#[derive(Clone, Debug)]
pub struct Param {
    /// Its symbol.
    pub symbol: SymbolId,
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Description.
    pub doc: String,
    /// Default value.
    pub default: f64,
    /// The values it may take.
    pub range: ParamRange,
}

/// An interval of parameter values (`(0, inf)` for a mass).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamRange {
    /// Lower bound (`-inf` for none).
    pub lo: f64,
    /// Upper bound (`inf` for none).
    pub hi: f64,
    /// Whether the bounds themselves are excluded.
    pub open: bool,
}

impl ParamRange {
    /// Every value.
    pub const ANY: ParamRange = ParamRange { lo: f64::NEG_INFINITY, hi: f64::INFINITY, open: true };
    /// The positive values.
    pub const POSITIVE: ParamRange = ParamRange { lo: 0.0, hi: f64::INFINITY, open: true };

    /// True when `v` is inside.
    pub fn contains(&self, v: f64) -> bool {
        if self.open { v > self.lo && v < self.hi } else { v >= self.lo && v <= self.hi }
    }
}

impl std::fmt::Display for ParamRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let b = |v: f64| match v {
            f64::INFINITY => "inf".to_string(),
            f64::NEG_INFINITY => "-inf".to_string(),
            v => v.to_string(),
        };
        let (l, r) = if self.open { ('(', ')') } else { ('[', ']') };
        write!(f, "{l}{}, {}{r}", b(self.lo), b(self.hi))
    }
}

/// A declared output.
#[derive(Clone, Debug)]
pub struct Output {
    /// Name.
    pub name: String,
    /// Unit as declared (empty when none).
    pub unit: String,
    /// Its dimension and where it was declared, when a unit was declared.
    pub dim: Option<(Dim, Loc)>,
    /// Expression.
    pub expr: ExprId,
    /// Description.
    pub doc: String,
    /// Where it was declared.
    pub loc: Loc,
}

/// A declared range of a linear combination of the coordinates, `lo <= coeffs . q + offset <= hi`
/// (a coordinate's own range has one coefficient 1).
#[derive(Clone, Debug)]
pub struct Domain {
    /// The combination as an expression of the coordinates.
    pub expr: ExprId,
    /// Its coefficient of each coordinate.
    pub coeffs: Vec<f64>,
    /// Its value at `q = 0`.
    pub offset: f64,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// The combination as written.
    pub text: String,
    /// Where it was declared.
    pub loc: Loc,
}

impl Domain {
    /// The combination's value at `q`.
    pub fn value(&self, q: &[f64]) -> f64 {
        self.offset + self.coeffs.iter().zip(q).map(|(c, q)| c * q).sum::<f64>()
    }

    /// True when `q` satisfies the range (NaN does not).
    pub fn contains(&self, q: &[f64]) -> bool {
        let v = self.value(q);
        v >= self.lo && v <= self.hi
    }
}

/// A validated mechanism, its symbols in `pool`.
#[derive(Clone, Debug)]
pub struct Mechanism {
    /// The expression pool.
    pub pool: Pool,
    /// Rust name (module and type).
    pub name: String,
    /// Location of the name.
    pub name_loc: Loc,
    /// The name users type (`mcpherson-paper`).
    pub display_name: String,
    /// Doc comment.
    pub doc: String,
    /// Time.
    pub time: SymbolId,
    /// Generalized coordinates.
    pub coords: Vec<SymbolId>,
    /// Their velocities.
    pub vels: Vec<SymbolId>,
    /// Their accelerations.
    pub accs: Vec<SymbolId>,
    /// Inputs.
    pub inputs: Vec<SymbolId>,
    /// Their derivatives.
    pub input_rates: Vec<SymbolId>,
    /// Parameters.
    pub params: Vec<Param>,
    /// Dependent coordinates (intermediates defined by the constraints).
    pub dependents: Vec<SymbolId>,
    /// Their design values (needed to solve nonlinear constraints).
    pub design: Vec<Option<ExprId>>,
    /// Constraint equations `lhs - rhs = 0` with the location of each.
    pub constraints: Vec<(ExprId, Loc)>,
    /// `X_dot` symbols to define as the time derivative of `X`.
    pub pending_rates: Vec<(SymbolId, SymbolId)>,
    /// Kinetic energy.
    pub kinetic: ExprId,
    /// Location of the kinetic energy's keyword.
    pub kinetic_loc: Loc,
    /// Potential energy.
    pub potential: ExprId,
    /// Rayleigh dissipation.
    pub dissipation: ExprId,
    /// Generalized forces, one per coordinate.
    pub forces: Vec<ExprId>,
    /// The paper's simplification: drop products of velocities.
    pub drop_velocity_products: bool,
    /// Symbols whose `sin`/`cos` are replaced by first-order series.
    pub small_angle: Vec<SymbolId>,
    /// Outputs.
    pub outputs: Vec<Output>,
    /// Declared ranges of coordinates and combinations: the domain the solver is certified for.
    pub domains: Vec<Domain>,
    /// Units declared for symbols.
    pub units: Vec<DeclaredUnit>,
    /// Where the statements are, for errors found after validation.
    pub places: Places,
}

/// A unit declared for a symbol (a coordinate, input, parameter, constant, dependent or `let`).
#[derive(Clone, Debug)]
pub struct DeclaredUnit {
    /// The symbol.
    pub symbol: SymbolId,
    /// Its dimension.
    pub dim: Dim,
    /// The unit as written.
    pub text: String,
    /// Where it was written.
    pub loc: Loc,
}

/// Where the statements of a mechanism are.
#[derive(Clone, Debug, Default)]
pub struct Places {
    /// The potential energy.
    pub potential: Loc,
    /// The dissipation function.
    pub dissipation: Loc,
    /// The force on each coordinate (the model's name where none is declared).
    pub forces: Vec<Loc>,
    /// Each `let` and its definition.
    pub lets: Vec<(SymbolId, Loc)>,
    /// Each constant with its definition as written (the pool keeps it folded to a number).
    pub constants: Vec<(SymbolId, ExprId, Loc)>,
    /// Each dependent's design value.
    pub design: Vec<Loc>,
}

/// The equations of motion.
#[derive(Clone, Debug)]
pub struct Derivation {
    /// `M(q)`, symmetric, by rows.
    pub mass: Vec<Vec<ExprId>>,
    /// `h(q, q̇, u, u̇)`.
    pub bias: Vec<ExprId>,
    /// The accelerations `q̈ = −M⁻¹ h`, in terms of the named entries `M_i_j` and `h_i`.
    pub accelerations: Vec<ExprId>,
    /// The exact Jacobian of the accelerations: row `i` holds `∂q̈_i` by the coordinates, the
    /// velocities, the inputs and the input rates, in that order (`2n + 2m` columns).
    pub jacobian: Vec<Vec<ExprId>>,
    /// Pivots that must stay positive (the determinant for `n ≤ 3`, the LDLᵀ pivots otherwise).
    pub pivots: Vec<ExprId>,
    /// The solved dependent coordinates.
    pub dependents: Vec<(SymbolId, ExprId)>,
    /// The shared denominator of the constraint solution, when one remains after cancellation.
    pub shared_denominator: Option<ExprId>,
    /// The pose solve of nonlinear constraints (`None` when the constraints are linear or absent).
    pub pose: Option<Pose>,
    /// Outputs after the options were applied.
    pub outputs: Vec<(String, ExprId)>,
    /// The dimensions of the coordinates, inputs and outputs, declared or inferred.
    pub dimensions: Dimensions,
}

/// The emitted pose solve of nonlinear constraints: unrolled Newton steps from a start computed at
/// generation time, and the checks that tell a pose that was not found.
#[derive(Clone, Debug)]
pub struct Pose {
    /// What certification proved of the pose solve over the declared domain.
    pub certificate: Certificate,
    /// Newton iterations of the pose solve from its start.
    pub iterations: usize,
    /// Newton iterations from a warm start (a pose given at run time).
    pub warm_iterations: usize,
    /// The symbols of the Newton start (defined as the start), which a warm start takes as inputs.
    pub starts: Vec<SymbolId>,
    /// The pose after [`Pose::warm_iterations`] Newton steps from `starts` given at run time.
    pub warm: Vec<ExprId>,
    /// Trigonometric companions of the pose: `(symbol, node)` where `node` is `sin(x)` or `cos(x)` of a
    /// dependent `x` and `symbol` is defined as its value after the Newton steps. They are Newton
    /// unknowns of the pose solve (with `sin^2 + cos^2 = 1`), and the main list reads them as pose inputs
    /// instead of calling `sin`/`cos`. The warm start takes them as part of its guess. Empty when the
    /// constraints read an angle outside its sine and cosine.
    pub trig: Vec<(SymbolId, ExprId)>,
    /// Pivots that must stay away from zero, with their tolerance (the constraint Jacobian's
    /// determinant: zero at a toggle pose).
    pub nonzero_pivots: Vec<(ExprId, f64)>,
    /// Constraint residuals at the emitted pose that must stay below their tolerance.
    pub residual_checks: Vec<(ExprId, f64)>,
}

/// An algebra failure at `loc`.
pub(crate) fn at(loc: Loc) -> impl Fn(AlgebraError) -> MechError {
    move |e| MechError::new(loc, e.into())
}

impl Mechanism {
    fn name_of(&self, s: SymbolId) -> String {
        self.pool.symbol(s).name.clone()
    }

    /// `rates` for the total time derivative: coordinates → velocities, velocities → accelerations,
    /// inputs → input derivatives.
    pub fn rates(&self) -> Vec<(SymbolId, SymbolId)> {
        let mut r: Vec<(SymbolId, SymbolId)> = self.coords.iter().copied().zip(self.vels.iter().copied()).collect();
        r.extend(self.vels.iter().copied().zip(self.accs.iter().copied()));
        r.extend(self.inputs.iter().copied().zip(self.input_rates.iter().copied()));
        r
    }

    fn simplify(&mut self, e: ExprId, loc: Loc) -> Result<ExprId, MechError> {
        let folded = self.pool.fold_constants(e).map_err(at(loc))?;
        if self.small_angle.is_empty() {
            return Ok(folded);
        }
        let angles = self.small_angle.clone();
        self.pool.small_angle(folded, &angles).map_err(at(loc))
    }

    /// Derives the equations of motion (after checking the dimensions of every statement).
    pub fn derive(&mut self) -> Result<Derivation, MechError> {
        let dimensions = self.check_dimensions()?;
        let loc = self.name_loc;
        // Intermediates: fold constants and apply the options, in declaration order.
        let lets: Vec<(SymbolId, ExprId)> = self
            .pool
            .symbols()
            .filter(|(_, s)| s.kind == SymbolKind::Intermediate)
            .filter_map(|(id, s)| s.definition.map(|d| (id, d)))
            .collect();
        for (s, def) in lets {
            let d = self.simplify(def, loc)?;
            self.pool.define(s, d);
        }
        let solved = self.solve_constraints()?;
        // Rates of dependents and intermediates, now that their definitions are known.
        let rates = self.rates();
        for (rate, base) in self.pending_rates.clone() {
            let b = self.pool.sym(base);
            let d = self.pool.time_derivative(b, &rates, Some(self.time)).map_err(at(loc))?;
            self.pool.define(rate, d);
        }
        // Derivatives written `d(e, x)`, now that implicit dependents have their partials.
        for (sym, e, x) in self.pool.take_deferred() {
            let d = self.pool.diff(e, x).map_err(at(loc))?;
            self.pool.define(sym, d);
        }
        self.check_no_accelerations()?;
        let motion = self.equations_of_motion(&rates)?;
        let jacobian = self.jacobian(&motion.accelerations)?;
        let mut outputs = Vec::new();
        for o in self.outputs.clone() {
            outputs.push((o.name.clone(), self.simplify(o.expr, o.loc)?));
        }
        Ok(Derivation {
            mass: motion.mass,
            bias: motion.bias,
            accelerations: motion.accelerations,
            jacobian,
            pivots: motion.pivots,
            dependents: solved.dependents,
            shared_denominator: solved.shared_denominator,
            pose: solved.pose,
            outputs,
            dimensions,
        })
    }

    /// Refuses an output or a force that reads an acceleration through a let or a rate (`speed_dot`
    /// with `let speed = x_dot;`); one written directly is refused at validation, at its token.
    fn check_no_accelerations(&self) -> Result<(), MechError> {
        let mut items: Vec<(String, ExprId, Loc)> =
            self.outputs.iter().map(|o| (format!("output `{}`", o.name), o.expr, o.loc)).collect();
        for (i, &f) in self.forces.iter().enumerate() {
            let loc = self.places.forces.get(i).copied().unwrap_or(self.name_loc);
            items.push((format!("the force on `{}`", self.name_of(self.coords[i])), f, loc));
        }
        for (what, e, loc) in items {
            if let Some((acc, via)) = self.acceleration_read(e) {
                let (acc, via) = (self.name_of(acc), via.map(|v| self.name_of(v)));
                return Err(MechError::new(loc, MechErrorKind::ReadsAcceleration { what, acc, via }));
            }
        }
        Ok(())
    }

    /// The first acceleration `e` reads, following the definitions of intermediates, with the symbol of
    /// `e` it is read through (`None` when `e` reads it directly).
    fn acceleration_read(&self, e: ExprId) -> Option<(SymbolId, Option<SymbolId>)> {
        let mut seen: std::collections::HashSet<SymbolId> = std::collections::HashSet::new();
        for top in self.pool.free_symbols(e) {
            let mut stack = vec![top];
            while let Some(s) = stack.pop() {
                if !seen.insert(s) {
                    continue;
                }
                let sym = self.pool.symbol(s);
                if sym.kind == SymbolKind::Acceleration {
                    return Some((s, (s != top).then_some(top)));
                }
                if let (SymbolKind::Intermediate, Some(d)) = (sym.kind, sym.definition) {
                    stack.extend(self.pool.free_symbols(d));
                }
            }
        }
        None
    }

    /// Replaces intermediates other than `keep` by their definitions.
    fn inline_except(&mut self, e: ExprId, keep: &[SymbolId]) -> Result<ExprId, AlgebraError> {
        let mut e = e;
        for _ in 0..64 {
            let map: Vec<(SymbolId, ExprId)> = self
                .pool
                .free_symbols(e)
                .into_iter()
                .filter(|s| !keep.contains(s))
                .filter_map(|s| {
                    let sym = self.pool.symbol(s);
                    match (sym.kind, sym.definition) {
                        (SymbolKind::Intermediate, Some(d)) => Some((s, d)),
                        _ => None,
                    }
                })
                .collect();
            if map.is_empty() {
                return Ok(e);
            }
            e = self.pool.subst(e, &map)?;
        }
        Err(AlgebraError::CyclicDefinition)
    }
}
