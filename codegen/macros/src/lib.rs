//! The `mechanism!` procedural macro: a shim over `mechgen_codegen`, where all the logic lives (and is
//! unit-tested without a compiler in the loop).

/// Declares a mechanism and expands to its generated solver module. See the `mechgen` crate docs for
/// the declaration language.
#[proc_macro]
pub fn mechanism(input: proc_macro::TokenStream) -> proc_macro::TokenStream {
    mechgen_codegen::expand(input.into()).into()
}
