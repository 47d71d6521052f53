//! The emitted linearisation: `Jacobians` (the exact partial derivatives of the accelerations by
//! the coordinates, velocities, inputs and input rates) and the `jacobians` function.

use proc_macro2::TokenStream;
use quote::quote;

use super::EmitError;
use super::functions::checked;
use super::module::{Ctx, lit};
use crate::lower::{JAC, jacobian_cell};

/// A matrix value of type `[[S; cols]; rows]`: the statements that build it (none for a literal) and
/// the expression.
pub(super) struct Grid {
    pub setup: TokenStream,
    pub value: TokenStream,
}

/// The matrix `name` of `rows` rows and `cols` columns whose nonzero entries are `cells`
/// (`(i, j, tokens)`). A matrix of mostly nonzero entries is a literal; a sparse one (a chain of
/// springs) starts at 0 and assigns its nonzero entries, so its code grows with them, not with
/// `rows × cols`.
pub(super) fn grid(
    cx: &Ctx<'_>,
    name: &str,
    rows: usize,
    cols: usize,
    cells: Vec<(usize, usize, TokenStream)>,
) -> Grid {
    let (rt, s) = (cx.rt, cx.s);
    let zero = quote!(<#s as #rt::Scalar>::splat(0.0f64));
    if 2 * cells.len() >= rows * cols && cols > 0 {
        let mut full = vec![vec![zero; cols]; rows];
        for (i, j, t) in cells {
            full[i][j] = t;
        }
        let rows = full.iter().map(|row| quote!([#(#row),*]));
        return Grid { setup: quote!(), value: quote!([#(#rows),*]) };
    }
    let (rows_l, cols_l) = (lit(rows), lit(cols));
    if cells.is_empty() {
        return Grid { setup: quote!(), value: quote!([[#zero; #cols_l]; #rows_l]) };
    }
    let name = quote::format_ident!("{name}");
    let sets = cells.into_iter().map(|(i, j, t)| {
        let (i, j) = (lit(i), lit(j));
        quote!(#name[#i][#j] = #t;)
    });
    Grid { setup: quote!(let mut #name = [[#zero; #cols_l]; #rows_l]; #(#sets)*), value: quote!(#name) }
}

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
    // The blocks by their first column and width; `values[k]` is the `k`-th `jac:i:j` of the list (an
    // entry the list lacks is 0).
    let blocks = [(0, n), (n, n), (2 * n, m), (2 * n + m, m)];
    let mut cells: [Vec<(usize, usize, TokenStream)>; 4] = Default::default();
    let jac_names = list.outputs.iter().map(|(name, _)| name).filter(|name| name.starts_with(JAC));
    for (k, name) in jac_names.enumerate() {
        let Some((i, j)) = jacobian_cell(name) else { continue };
        if let Some(b) = blocks.iter().position(|&(from, len)| i < n && (from..from + len).contains(&j)) {
            let k = lit(k);
            cells[b].push((i, j - blocks[b].0, quote!(values[#k])));
        }
    }
    let [dq, dqd, du, dud] = cells;
    let names = ["dq", "dqd", "du", "dud"];
    let grids: Vec<Grid> = [dq, dqd, du, dud]
        .into_iter()
        .zip(blocks)
        .zip(names)
        .map(|((c, (_, len)), name)| grid(cx, name, n, len, c))
        .collect();
    let setup = grids.iter().map(|g| &g.setup);
    let [dq, dqd, du, dud] = [0, 1, 2, 3].map(|b| &grids[b].value);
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
            #(#setup)*
            (Jacobians { dq: #dq, dqd: #dqd, du: #du, dud: #dud }, status)
        }
    })
}
