//! The emitted linearisation: `Jacobians` (the exact partial derivatives of the accelerations by
//! the coordinates, velocities, inputs and input rates) and the `jacobians` function.

use proc_macro2::TokenStream;
use quote::quote;

use super::EmitError;
use super::functions::checked;
use super::module::{Ctx, lit};
use crate::lower::JAC;

/// The `Jacobians` struct and `jacobians`; `prelude` solves the pose when the model has one.
pub(super) fn jacobian_function(cx: &Ctx<'_>, prelude: &TokenStream) -> Result<TokenStream, EmitError> {
    let (rt, s) = (cx.rt, cx.s);
    let (n, m) = (cx.lay.n, cx.lay.m);
    let (n_l, nu_l) = (&cx.n_l, &cx.nu_l);
    let list = &cx.c.linear;
    // The main list's bindings up to the pose, then the parameters (the list has no groupings).
    let mut bindings: Vec<TokenStream> = cx.bindings[..cx.lay.grouping(0)].to_vec();
    bindings.extend(cx.pnames.iter().map(|p| quote!(p.#p)));
    let (body, values, status) = checked(cx, list, &bindings, JAC)?;
    let zero = quote!(<#s as #rt::Scalar>::splat(0.0f64));
    let cols = 2 * n + 2 * m;
    // By position `i * cols + j` of `jac:i:j`, so an entry the list lacks stays 0.
    let mut grid = vec![vec![zero.clone(); cols]; n];
    let jac_names = list.outputs.iter().map(|(name, _)| name).filter(|name| name.starts_with(JAC));
    for (k, name) in jac_names.enumerate() {
        let mut parts = name[JAC.len()..].split(':').map(|x| x.parse::<usize>().unwrap_or(usize::MAX));
        let (i, j) = (parts.next().unwrap_or(usize::MAX), parts.next().unwrap_or(usize::MAX));
        if let Some(cell) = grid.get_mut(i).and_then(|row| row.get_mut(j)) {
            let k = lit(k);
            *cell = quote!(values[#k]);
        }
    }
    let block = |from: usize, len: usize| -> Vec<TokenStream> {
        grid.iter()
            .map(|row| {
                let r = &row[from..from + len];
                quote!([#(#r),*])
            })
            .collect()
    };
    let (dq, dqd, du, dud) = (block(0, n), block(n, n), block(2 * n, m), block(2 * n + m, m));
    Ok(quote! {
        /// The exact Jacobians of the accelerations at one state, derived symbolically when the
        /// solver was generated (through the constraints' implicit partials, not by finite
        /// differences). Row `i` of each block is `q̈_i`; columns follow `COORDINATE_NAMES` (for
        /// `dq`, `dqd`) or `INPUT_NAMES` (for `du`, `dud`).
        #[derive(Clone, Copy, Debug, PartialEq, Default)]
        pub struct Jacobians<#s = f64> {
            /// `∂q̈/∂q`.
            pub dq: [[#s; #n_l]; #n_l],
            /// `∂q̈/∂q̇`.
            pub dqd: [[#s; #n_l]; #n_l],
            /// `∂q̈/∂u`.
            pub du: [[#s; #nu_l]; #n_l],
            /// `∂q̈/∂u̇`.
            pub dud: [[#s; #nu_l]; #n_l],
        }

        /// The exact Jacobians of `rhs` at a state, with the status of `rhs` there (`SINGULAR`,
        /// `NON_FINITE`, `OUT_OF_DOMAIN`).
        #[inline]
        pub fn jacobians<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> (Jacobians<#s>, #rt::Status) {
            #prelude
            #body
            let values = [#(#values),*];
            let status = #status;
            (Jacobians { dq: [#(#dq),*], dqd: [#(#dqd),*], du: [#(#du),*], dud: [#(#dud),*] }, status)
        }
    })
}
