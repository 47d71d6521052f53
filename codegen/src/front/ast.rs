//! The typed syntax tree of a mechanism declaration. Every item keeps the user's tokens, so later
//! phases can point errors at them.

use proc_macro2::{Span, TokenTree};
use syn::Ident;

/// The tokens of one expression, as written, with the span of the whole.
#[derive(Clone, Debug)]
pub struct ExprTokens {
    /// The tokens, in order.
    pub tokens: Vec<TokenTree>,
    /// The span of the first token (or of the statement when empty).
    pub span: Span,
}

/// A parameter: a runtime value with a default, a unit and a description.
#[derive(Clone, Debug)]
pub struct ParamDecl {
    /// Name.
    pub name: Ident,
    /// Unit as written (`"N/m"`).
    pub unit: String,
    /// Default value (a constant expression).
    pub default: ExprTokens,
    /// The doc comment.
    pub doc: String,
}

/// A named expression: a constant, an intermediate, or an output.
#[derive(Clone, Debug)]
pub struct NamedExpr {
    /// Name.
    pub name: Ident,
    /// Definition.
    pub expr: ExprTokens,
    /// The doc comment.
    pub doc: String,
}

/// A constraint `lhs = rhs` on the dependent coordinates.
#[derive(Clone, Debug)]
pub struct Constraint {
    /// Left side.
    pub lhs: ExprTokens,
    /// Right side.
    pub rhs: ExprTokens,
    /// Span of the `constraint` keyword.
    pub span: Span,
}

/// A declared option.
#[derive(Clone, Debug)]
pub enum OptionDecl {
    /// `option drop_velocity_products;`: the paper's simplification.
    DropVelocityProducts(Span),
    /// `option small_angle(beta, theta);`: first-order series of `sin`/`cos` of those symbols.
    SmallAngle(Span, Vec<Ident>),
}

/// One energy (`kinetic`, `potential`, `dissipation`).
#[derive(Clone, Debug)]
pub struct Energy {
    /// Span of the keyword.
    pub keyword: Span,
    /// The expression.
    pub expr: ExprTokens,
}

/// A whole declaration.
#[derive(Clone, Debug, Default)]
pub struct Declaration {
    /// The model's name (a module and a type).
    pub name: Option<Ident>,
    /// The name users type at the CLI (`mcpherson-paper`); defaults to the name with `-` for `_`.
    pub display_name: Option<String>,
    /// Doc comments before `model`.
    pub doc: String,
    /// Generalized coordinates.
    pub coordinates: Vec<Ident>,
    /// Time-varying inputs.
    pub inputs: Vec<Ident>,
    /// Parameters, in declaration order.
    pub params: Vec<ParamDecl>,
    /// Constants, in declaration order.
    pub constants: Vec<NamedExpr>,
    /// Dependent coordinates.
    pub dependents: Vec<Ident>,
    /// Their values at the design point (`dependent YC = YC0;`), needed for nonlinear constraints.
    pub design: Vec<Option<ExprTokens>>,
    /// Constraints defining the dependent coordinates.
    pub constraints: Vec<Constraint>,
    /// Span of the `dependent` statement.
    pub dependents_span: Option<Span>,
    /// Named intermediates, in declaration order.
    pub lets: Vec<NamedExpr>,
    /// Kinetic energy T.
    pub kinetic: Option<Energy>,
    /// Potential energy V.
    pub potential: Option<Energy>,
    /// Rayleigh dissipation function D.
    pub dissipation: Option<Energy>,
    /// Generalized forces, by coordinate.
    pub forces: Vec<NamedExpr>,
    /// Options.
    pub options: Vec<OptionDecl>,
    /// Outputs, in declaration order.
    pub outputs: Vec<NamedExpr>,
    /// Where a `geometry` statement generated items.
    pub geometry: Option<Span>,
}
