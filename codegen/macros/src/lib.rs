//! The `mechanism!` procedural macro: a shim over `mechgen_codegen`, where all the logic lives (and is
//! unit-tested without a compiler in the loop).

/// Declares a mechanism and expands to its generated solver module.
///
/// The declaration language is described statement by statement, with a worked example per feature,
/// in `docs/language.md` of the mechgen repository (every example there is compiled by its tests):
/// `model`, `coordinates` (with `in lo..hi` ranges), `inputs`, `parameter` (unit, default, `in` range),
/// `constant`, `dependent` and `constraint`, `domain`, `let`, `kinetic`, `potential`, `dissipation`,
/// `force`, `output`, `option`, `template`, `geometry` and `use`; the functions `sin`, `cos`, `tan`,
/// `exp`, `ln`, `sqrt`, `atan2` and `d(e, x)`; the implied names `x_dot` and `x_ddot`. The expansion is a
/// module named after the model with `Params`, `State`, `Input`, `rhs`, `mass_matrix`, `outputs`,
/// `dependents`, `jacobians`, the fused `step_rk4` and an implementation of the runtime's `Model`
/// trait; an error points at the declaration's own tokens. The `mechgen` crate docs hold an example.
#[proc_macro]
pub fn mechanism(input: proc_macro::TokenStream) -> proc_macro::TokenStream {
    mechgen_codegen::expand(input.into()).into()
}
