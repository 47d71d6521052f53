//! Emission: SSA lists as straight-line Rust with `quote!` (no branches, no allocation, no panics, no
//! `std`; all math through the runtime's `Scalar` trait, so one function serves `f64` and SIMD lanes),
//! and the whole solver module of a compiled mechanism.

mod functions;
mod linear;
mod model_impl;
mod module;
mod statements;

use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};
use thiserror::Error;

pub use module::emit_module;
pub use statements::{emit_array_fn, emit_statements};

/// A failure of emission.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
pub enum EmitError {
    /// A constant that is not finite (emission would otherwise panic in `Literal::f64_suffixed`).
    #[error("constant {0} is not finite")]
    NonFiniteConstant(String),
    /// A name that is not a valid Rust identifier.
    #[error("`{0}` is not a valid identifier")]
    BadIdent(String),
}

/// How emitted code refers to its surroundings.
#[derive(Clone, Debug)]
pub struct EmitOptions {
    /// Path of the runtime crate (`::mechgen_runtime`, or `::mechgen::runtime` from the facade).
    pub runtime: TokenStream,
    /// Name of the generic scalar type parameter.
    pub scalar: Ident,
}

impl Default for EmitOptions {
    fn default() -> Self {
        EmitOptions { runtime: quote!(::mechgen_runtime), scalar: format_ident!("S") }
    }
}

/// Pretty-prints emitted items as a Rust file.
pub fn pretty(tokens: &TokenStream) -> Result<String, syn::Error> {
    let file: syn::File = syn::parse2(tokens.clone())?;
    Ok(prettyplease::unparse(&file))
}
