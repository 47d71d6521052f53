//! Opaque locations in a declaration. The front end gives every name and expression token a [`Loc`]
//! and keeps the table that maps it back to the user's tokens; the later stages (validation,
//! derivation, lowering) carry locations in their errors without knowing anything about syntax.

/// A location in the user's declaration: an index into the front end's span table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct Loc(pub u32);

impl Loc {
    /// The location of the declaration as a whole (the macro call, or the start of the file), for
    /// errors that concern no token in particular.
    pub const WHOLE: Loc = Loc(0);
}
