//! The syntax tree of a mechanism declaration, free of any parser type: names and expression texts
//! with the [`Loc`] of every user token, so that validation and derivation can point errors at them
//! while the span table stays in the front end.

use std::ops::Range;

use crate::loc::Loc;

/// A name as written, with its location.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Name {
    /// The name.
    pub text: String,
    /// Where it was written.
    pub loc: Loc,
}

impl PartialEq<str> for Name {
    fn eq(&self, other: &str) -> bool {
        self.text == other
    }
}

impl std::fmt::Display for Name {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

/// The text of one expression for the expression parser, and where each piece of it was written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Source {
    /// The expression text, tokens separated by spaces.
    pub text: String,
    /// The byte range of each token in `text` and its location.
    pub pieces: Vec<(Range<usize>, Loc)>,
    /// The location of the whole (its first token, or the statement when it is empty).
    pub loc: Loc,
    /// A bracket or brace group inside the expression (not a scalar expression), if any.
    pub bracket: Option<Loc>,
    /// A group nested more deeply than the expression parser allows, if any (its text stops there).
    pub too_deep: Option<Loc>,
}

impl Source {
    /// The location of the token covering byte `at` of the text (or the last token before it).
    pub fn loc_at(&self, at: usize) -> Loc {
        self.pieces
            .iter()
            .find(|(r, _)| r.start <= at && at < r.end.max(r.start + 1))
            .or_else(|| self.pieces.iter().rev().find(|(r, _)| r.start <= at))
            .map_or(self.loc, |(_, l)| *l)
    }
}

/// A declared unit (`"N*s/m"`) and where it was written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnitDecl {
    /// The unit as written.
    pub text: String,
    /// Where.
    pub loc: Loc,
}

/// A parameter: a runtime value with a default, a unit and a description.
#[derive(Clone, Debug)]
pub struct ParamDecl {
    /// Name.
    pub name: Name,
    /// Unit as written (`"N/m"`).
    pub unit: Option<UnitDecl>,
    /// Default value (a constant expression).
    pub default: Source,
    /// Its declared range, `in (lo, hi)` (open) or `in [lo, hi]` (closed).
    pub range: Option<RangeDecl>,
    /// The doc comment.
    pub doc: String,
}

/// A declared interval of parameter values.
#[derive(Clone, Debug)]
pub struct RangeDecl {
    /// Lower bound (a constant expression, or `-inf`).
    pub lo: Source,
    /// Upper bound (a constant expression, or `inf`).
    pub hi: Source,
    /// Parentheses (bounds excluded) or brackets (bounds included).
    pub open: bool,
    /// Where it was written.
    pub loc: Loc,
}

/// A named expression: a constant, an intermediate, a force or an output.
#[derive(Clone, Debug)]
pub struct NamedExpr {
    /// Name.
    pub name: Name,
    /// Unit as written (`output l: "m" = ...`), if given.
    pub unit: Option<UnitDecl>,
    /// Definition.
    pub expr: Source,
    /// The doc comment.
    pub doc: String,
}

/// A constraint `lhs = rhs` on the dependent coordinates.
#[derive(Clone, Debug)]
pub struct Constraint {
    /// Left side.
    pub lhs: Source,
    /// Right side.
    pub rhs: Source,
    /// Location of the `constraint` keyword.
    pub loc: Loc,
}

/// A declared range: `coordinates phi in -pi..pi;` (the expression is the coordinate) or
/// `domain zu - zs in -0.12..0.12;` (a linear combination of the coordinates).
#[derive(Clone, Debug)]
pub struct DomainDecl {
    /// The bounded expression.
    pub expr: Source,
    /// Lower bound (a constant expression).
    pub lo: Source,
    /// Upper bound (a constant expression).
    pub hi: Source,
    /// Location of the statement (the coordinate's name, or the `domain` keyword).
    pub loc: Loc,
}

/// A declared option.
#[derive(Clone, Debug)]
pub enum OptionDecl {
    /// `option drop_velocity_products;`: the paper's simplification.
    DropVelocityProducts,
    /// `option small_angle(beta, theta);`: first-order series of `sin`/`cos` of those symbols.
    SmallAngle(Vec<Name>),
}

/// One energy (`kinetic`, `potential`, `dissipation`).
#[derive(Clone, Debug)]
pub struct Energy {
    /// Location of the keyword.
    pub keyword: Loc,
    /// The expression.
    pub expr: Source,
}

/// A whole declaration.
#[derive(Clone, Debug, Default)]
pub struct Declaration {
    /// The model's name (a module and a type).
    pub name: Option<Name>,
    /// The name users type at the CLI (`mcpherson-paper`); defaults to the name with `-` for `_`.
    pub display_name: Option<String>,
    /// Doc comments before `model`.
    pub doc: String,
    /// Generalized coordinates.
    pub coordinates: Vec<Name>,
    /// Their declared units (`coordinates zs: "m";`), in the same order.
    pub coordinate_units: Vec<Option<UnitDecl>>,
    /// Time-varying inputs.
    pub inputs: Vec<Name>,
    /// Their declared units, in the same order.
    pub input_units: Vec<Option<UnitDecl>>,
    /// Parameters, in declaration order.
    pub params: Vec<ParamDecl>,
    /// Constants, in declaration order.
    pub constants: Vec<NamedExpr>,
    /// Dependent coordinates.
    pub dependents: Vec<Name>,
    /// Their declared units, in the same order.
    pub dependent_units: Vec<Option<UnitDecl>>,
    /// Their values at the design point (`dependent YC = YC0;`), needed for nonlinear constraints.
    pub design: Vec<Option<Source>>,
    /// Constraints defining the dependent coordinates.
    pub constraints: Vec<Constraint>,
    /// Location of the `dependent` statement.
    pub dependents_loc: Option<Loc>,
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
    /// Declared ranges of coordinates and of combinations of them, in declaration order.
    pub domains: Vec<DomainDecl>,
    /// Ranges a `geometry` statement supplies, used when the declaration states none of its own.
    pub geometry_domains: Vec<DomainDecl>,
    /// Where a `geometry` statement generated items.
    pub geometry: Option<Loc>,
}

impl Declaration {
    /// Adds the items of a generated declaration (a geometry) to this one; `Err` when both declare an
    /// energy.
    pub fn merge(&mut self, g: Declaration) -> Result<(), &'static str> {
        self.coordinates.extend(g.coordinates);
        self.coordinate_units.extend(g.coordinate_units);
        self.inputs.extend(g.inputs);
        self.input_units.extend(g.input_units);
        self.params.extend(g.params);
        self.constants.extend(g.constants);
        self.dependents.extend(g.dependents);
        self.dependent_units.extend(g.dependent_units);
        self.design.extend(g.design);
        self.dependents_loc = self.dependents_loc.or(g.dependents_loc);
        self.constraints.extend(g.constraints);
        self.lets.extend(g.lets);
        for (slot, e) in
            [(&mut self.kinetic, g.kinetic), (&mut self.potential, g.potential), (&mut self.dissipation, g.dissipation)]
        {
            if e.is_some() {
                if slot.is_some() {
                    return Err("the geometry declares the energies; do not declare them again");
                }
                *slot = e;
            }
        }
        self.forces.extend(g.forces);
        self.options.extend(g.options);
        self.outputs.extend(g.outputs);
        self.geometry_domains.extend(g.domains);
        Ok(())
    }
}
