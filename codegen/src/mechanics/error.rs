//! Errors of validation and derivation: data with the [`Loc`] of the user's tokens they concern, which
//! the pipeline maps back to spans. The messages are the ones the user reads.

use thiserror::Error;

use crate::expr::{AlgebraError, ParseErrorKind};
use crate::loc::Loc;

/// A failure of validation or derivation, at a location of the declaration.
#[derive(Clone, Debug, PartialEq, Error)]
#[error("{kind}")]
pub struct MechError {
    /// Where.
    pub loc: Loc,
    /// What.
    pub kind: MechErrorKind,
}

impl MechError {
    /// An error of `kind` at `loc`.
    pub fn new(loc: Loc, kind: MechErrorKind) -> MechError {
        MechError { loc, kind }
    }
}

/// What went wrong.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum MechErrorKind {
    /// A name of other characters than ASCII letters, digits and `_` (`θ`, a raw identifier).
    #[error("`{0}` cannot be a name: names are ASCII letters, digits and `_`, not starting with a digit")]
    NotAName(String),
    /// A name that starts with `__`.
    #[error("`{0}`: names starting with `__` are reserved for generated code")]
    ReservedName(String),
    /// A declaration of `t`.
    #[error("`t` is time and cannot be redeclared")]
    TimeRedeclared,
    /// A name declared twice.
    #[error("`{0}` is declared twice")]
    DeclaredTwice(String),
    /// A parameter named like a method of the emitted `Params`.
    #[error(
        "`{0}` cannot name a parameter: the emitted `Params` has methods `values`, `from_values`, `groupings` and `default` of its own"
    )]
    ParamNameTaken(String),
    /// A parameter named like an accessor of another parameter.
    #[error("`{name}` cannot name a parameter beside `{other}`: `Params::{name}` {role} `{other}`")]
    AccessorClash {
        /// The parameter.
        name: String,
        /// The other parameter.
        other: String,
        /// What the accessor of the other one does.
        role: &'static str,
    },
    /// A name implied by a declaration (`x_dot` by `x`) that is already declared.
    #[error("`{0}` is declared twice (it is implied by this declaration)")]
    ImpliedTwice(String),
    /// A declaration of the implied rate of a dependent or let.
    #[error("`{rate}` cannot be declared: it is the implied rate of `{base}` (its time derivative)")]
    RateDeclared {
        /// The rate (`s_dot`).
        rate: String,
        /// The dependent or let (`s`).
        base: String,
    },
    /// An output declared twice.
    #[error("output `{0}` is declared twice")]
    OutputTwice(String),
    /// A name that is not declared.
    #[error("undeclared symbol `{0}`")]
    Undeclared(String),
    /// A name in an expression that is not declared, with the likely intended one.
    #[error("undeclared symbol `{name}`{}", suggestion.as_ref().map_or_else(String::new, |s| format!(" (did you mean `{s}`?)")))]
    UndeclaredSymbol {
        /// The name written.
        name: String,
        /// A declared name within a small edit distance, if exactly one is.
        suggestion: Option<String>,
    },
    /// A bracket or brace group in an expression.
    #[error("{}", crate::front::BRACKETS)]
    Brackets,
    /// An expression that does not parse.
    #[error("{}", parse_message(.0))]
    Parse(ParseErrorKind),
    /// An algebraic failure (division by an exact zero, a constant that is not finite, ...).
    #[error("{0}")]
    Algebra(#[from] AlgebraError),
    /// A unit string that is not a unit.
    #[error("{0}")]
    Unit(#[from] super::units::UnitError),
    /// Quantities of different dimensions where one is needed; the message names both.
    #[error("{0}")]
    Dimension(String),
    /// A declaration of `pi`.
    #[error("`pi` is the built-in constant π and cannot be redeclared")]
    PiRedeclared,
    /// A domain of something that is not a linear combination of the coordinates.
    #[error(
        "a domain bounds a coordinate or a linear combination of the coordinates with constant coefficients (`domain zu - zs in -0.1..0.1;`); `{0}` is not one"
    )]
    DomainNotLinear(String),
    /// A range bound that is not a finite constant.
    #[error("a range bound must be a finite constant expression")]
    BoundNotConstant,
    /// A range whose lower bound is not below its upper bound.
    #[error("the range of `{text}` is empty: the lower bound {lo} is not below the upper bound {hi}")]
    EmptyRange {
        /// The bounded combination.
        text: String,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// A nonlinear pose whose domain is not bounded.
    #[error(
        "the pose of these nonlinear constraints is certified over a declared domain: bound `{0}` (`coordinates q in LO..HI;` for a coordinate, `domain {0} in LO..HI;` for a combination)"
    )]
    NoDomain(String),
    /// The declared ranges leave nothing of the pose's combination.
    #[error("the declared ranges leave no values of `{0}`")]
    EmptyDomain(String),
    /// A pose of too many independent coordinates.
    #[error("the pose depends on {0} coordinates independently; certification supports at most 3")]
    TooManyDimensions(usize),
    /// No pose at a point of the domain.
    #[error(
        "the pose is not certified over the declared domain: at {at} no pose connected to the design pose exists (Newton's method stops at a constraint residual of {residual:.1e}): the mechanism cannot reach that state, or passes a toggle on the way; narrow the domain or change the design values"
    )]
    NoPose {
        /// The point.
        at: String,
        /// The constraint residual where Newton's method stops.
        residual: f64,
    },
    /// A toggle point in the domain.
    #[error(
        "the declared domain contains a toggle point near {at}: the constraint Jacobian's determinant falls to {ratio:.1e} of its design value, so the pose is not unique there; narrow the domain"
    )]
    Toggle {
        /// The point.
        at: String,
        /// `det Phi_x` there over its design value.
        ratio: f64,
    },
    /// No candidate start reaches the converged pose everywhere.
    #[error(
        "the pose is not certified over the declared domain: the best start misses the converged pose by {error:.1e} (relative) at {at} after {steps} Newton steps; narrow the domain"
    )]
    NotCertified {
        /// The worst point of the best candidate.
        at: String,
        /// Its error.
        error: f64,
        /// The steps tried.
        steps: usize,
    },
    /// Nonlinear constraints that read an input.
    #[error("the nonlinear constraints read the input `{0}`: a pose solve depends on the coordinates only")]
    ConstraintsReadInput(String),
    /// Nonlinear constraints that read the time, a velocity or an acceleration.
    #[error("the nonlinear constraints read {0}: a pose solve depends on the coordinates only")]
    ConstraintsRead(String),
    /// No `model NAME;`.
    #[error("missing `model NAME;`: every mechanism needs a name")]
    MissingName,
    /// More coordinates than a declaration may have.
    #[error("{0} generalized coordinates: at most {max} are supported", max = super::validate::MAX_COORDINATES)]
    TooManyCoordinates(usize),
    /// A mass matrix that couples too many coordinates into one group.
    #[error(
        "the kinetic energy couples {coupled} coordinates (`{first}` and those joined to it through the mass matrix): at most {max} may be coupled",
        max = super::lagrange::MAX_COUPLED
    )]
    TooManyCoupled {
        /// The size of the group.
        coupled: usize,
        /// Its first coordinate.
        first: String,
    },
    /// No coordinates.
    #[error("declare at least one generalized coordinate (`coordinates q1, q2;`)")]
    NoCoordinates,
    /// No kinetic energy.
    #[error("missing `kinetic = ...;`: the kinetic energy T is required")]
    MissingKinetic,
    /// A parameter default outside its declared range.
    #[error("the default {value} of `{name}` is outside its range {range}")]
    DefaultOutsideRange {
        /// The parameter.
        name: String,
        /// Its default.
        value: f64,
        /// Its range, as text.
        range: String,
    },
    /// An empty parameter range.
    #[error("the range {0} is empty: the lower bound must be below the upper bound")]
    EmptyParamRange(String),
    /// A kinetic energy that is not positive definite at the design pose.
    #[error(
        "the kinetic energy is not positive definite at the design pose: the mass matrix has pivot {pivot} for `{coordinate}` (every coordinate needs a positive inertia; check the signs and the masses)"
    )]
    KineticNotPositive {
        /// The coordinate whose pivot failed.
        coordinate: String,
        /// The pivot.
        pivot: f64,
    },
    /// Equations of motion that are not finite at the design state.
    #[error(
        "the equations of motion are not finite at the design state (every coordinate, velocity and input 0, the parameters at their defaults): {what} is {value}"
    )]
    NotFiniteAtDesign {
        /// Which entry.
        what: String,
        /// Its value there.
        value: f64,
    },
    /// A parameter default that is not a finite number.
    #[error("default of `{0}` is not a finite number")]
    DefaultNotFinite(String),
    /// A parameter default that is not a constant expression.
    #[error("default of `{0}` must be a constant expression")]
    DefaultNotConstant(String),
    /// An output or a force that reads an acceleration, directly or through a let or rate (`via`).
    #[error(
        "{what} reads the acceleration `{acc}`{}: outputs and forces are functions of the time, the state and the inputs, not of the accelerations",
        via.as_ref().map_or_else(String::new, |v| format!(" (through `{v}`)"))
    )]
    ReadsAcceleration {
        /// The output or force (`output `o``, `the force on `x``).
        what: String,
        /// The acceleration.
        acc: String,
        /// The let or rate it is read through, if not written directly.
        via: Option<String>,
    },
    /// A second `force` on one coordinate.
    #[error("the force on `{0}` is declared twice: sum its terms in one `force {0} = ...;`")]
    ForceTwice(String),
    /// Where the first `force` on a coordinate declared twice is (reported beside [`Self::ForceTwice`]).
    #[error("the first `force {0}` is here")]
    FirstForce(String),
    /// A force on something that is not a coordinate.
    #[error("`{0}` is not a generalized coordinate")]
    NotACoordinate(String),
    /// Dependents and constraints do not pair up.
    #[error(
        "{dependents} dependent coordinate(s) but {constraints} constraint(s): each dependent coordinate needs exactly one constraint"
    )]
    ConstraintCount {
        /// Dependent coordinates declared.
        dependents: usize,
        /// Constraints declared.
        constraints: usize,
    },
    /// A nonlinear constraint without design values for the dependents.
    #[error(
        "this constraint is nonlinear in the dependent coordinates: give each dependent its design value (`dependent y = ...;`) so the pose can be solved by Newton's method"
    )]
    NonlinearWithoutDesign,
    /// Linear constraints that do not determine a dependent.
    #[error("the constraints are singular: they do not determine `{0}`")]
    SingularConstraints(String),
    /// Linear constraints of too low a rank.
    #[error("the constraints determine only {rank} of {unknowns} dependent coordinates")]
    Underdetermined {
        /// Rank of the constraints.
        rank: usize,
        /// Dependent coordinates.
        unknowns: usize,
    },
    /// A constraint that contradicts the others.
    #[error("this constraint contradicts the others")]
    Inconsistent,
    /// More dependents of nonlinear constraints than the pose solve supports.
    #[error("at most 3 dependent coordinates of nonlinear constraints are supported")]
    TooManyNonlinear,
    /// The design point cannot be evaluated.
    #[error("cannot evaluate at the design point: {0}")]
    DesignEvaluation(String),
    /// The design values do not satisfy a constraint.
    #[error("the design values do not satisfy this constraint (residual {0:e})")]
    DesignResidual(f64),
    /// The constraint Jacobian is singular at the design point.
    #[error("the constraints are singular at the design point")]
    SingularAtDesign,
    /// A kinetic energy that couples a coordinate's velocity with an input's rate.
    #[error(
        "the kinetic energy couples `{coordinate}_dot` with the input rate `{rate}`: the Lagrange equation of `{coordinate}` would need the input's second derivative, which inputs do not have (write T with the coordinates' velocities only, or make the input a coordinate)"
    )]
    MomentumReadsInputRate {
        /// The coordinate whose momentum reads the rate.
        coordinate: String,
        /// The input's rate.
        rate: String,
    },
    /// T is not a quadratic form in the velocities.
    #[error("the kinetic energy must be quadratic in the velocities: T(q, 0) = 0 and T(q, 2v) = 4 T(q, v)")]
    KineticNotQuadratic,
    /// The mass matrix is singular for every state.
    #[error("the mass matrix is singular for every state ({0})")]
    SingularMass(String),
}

/// The message of an expression parse error, naming non-scalar syntax as such.
fn parse_message(kind: &ParseErrorKind) -> String {
    match kind {
        ParseErrorKind::UnexpectedToken(t) if t == "," => "not a scalar expression: unexpected `,`".to_string(),
        ParseErrorKind::UnexpectedChar(c) if "[]{}".contains(*c) => {
            format!("not a scalar expression: unexpected `{c}`")
        }
        kind => kind.to_string(),
    }
}

/// Errors collected in one pass (serde's `Ctxt`): report them all, not just the first.
#[derive(Debug, Default)]
pub(crate) struct Errors(Vec<MechError>);

impl Errors {
    pub(crate) fn at(&mut self, loc: Loc, kind: impl Into<MechErrorKind>) {
        self.0.push(MechError::new(loc, kind.into()));
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    pub(crate) fn finish(self) -> Result<(), Vec<MechError>> {
        if self.0.is_empty() { Ok(()) } else { Err(self.0) }
    }
}
