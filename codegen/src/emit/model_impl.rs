//! The emitted module's implementation of the runtime's `Model` trait: slices checked once and handed
//! to the array functions, the fused steps, parameters by index.

use proc_macro2::{Literal, TokenStream};
use quote::quote;

use super::EmitError;
use super::module::{Ctx, lit};

/// The items of `impl Model<S> for Params<S>`.
pub(super) fn model_impl(cx: &Ctx<'_>) -> Result<TokenStream, EmitError> {
    let (rt, s) = (cx.rt, cx.s);
    let (n_l, nu_l, nout_l) = (&cx.n_l, &cx.nu_l, &cx.nout_l);
    let (qi, qdi) = (&cx.qi, &cx.qdi);
    let ndep_l = &cx.ndep_l;
    let pnames = &cx.pnames;
    let setters: Vec<proc_macro2::Ident> =
        cx.c.mechanism.params.iter().map(|p| quote::format_ident!("set_{}", p.name)).collect();
    let indices: Vec<Literal> = (0..pnames.len()).map(lit).collect();
    let acc_idx: Vec<Literal> = (0..cx.lay.n).map(lit).collect();
    let in_idx: Vec<Literal> = (0..cx.lay.m).map(lit).collect();
    let jacobian_impl = jacobian_impl(cx);
    let acc_out_impl = match &cx.c.pose {
        None => quote!(),
        Some(_) => quote! {
            /// One pose solve for both (slices shorter than the model's dimensions give
            /// `NON_FINITE`).
            fn accelerations_and_outputs(&self, t: #s, q: &[#s], qd: &[#s], u: &[#s], ud: &[#s], qdd: &mut [#s], out: &mut [#s]) -> #rt::Status {
                let (Some(q), Some(qd), Some(u), Some(ud), Some(qdd), Some(out)) = (
                    q.first_chunk::<#n_l>(),
                    qd.first_chunk::<#n_l>(),
                    u.first_chunk::<#nu_l>(),
                    ud.first_chunk::<#nu_l>(),
                    qdd.first_chunk_mut::<#n_l>(),
                    out.first_chunk_mut::<#nout_l>(),
                ) else {
                    return #rt::Status::NON_FINITE;
                };
                let pose = solve_pose(self, q);
                let (a, status) = rhs_at_pose(self, t, q, qd, u, ud, &pose);
                *qdd = a;
                let (o, out_status) = outputs_at_pose(self, t, q, qd, u, ud, &pose);
                *out = o;
                status.union(out_status)
            }
        },
    };
    Ok(quote! {
        const INFO: &'static #rt::ModelInfo = &INFO;

        /// Slices shorter than the model's dimensions give `NON_FINITE` (one length check per
        /// slice; no panic).
        fn accelerations(&self, t: #s, q: &[#s], qd: &[#s], u: &[#s], ud: &[#s], qdd: &mut [#s]) -> #rt::Status {
            let (Some(q), Some(qd), Some(u), Some(ud), Some(qdd)) = (
                q.first_chunk::<#n_l>(),
                qd.first_chunk::<#n_l>(),
                u.first_chunk::<#nu_l>(),
                ud.first_chunk::<#nu_l>(),
                qdd.first_chunk_mut::<#n_l>(),
            ) else {
                return #rt::Status::NON_FINITE;
            };
            let (a, status) = rhs(self, t, q, qd, u, ud);
            *qdd = a;
            status
        }

        #[allow(unused_variables)]
        fn step_rk4(&self, t: #s, dt: #s, q: &mut [#s], qd: &mut [#s], u: [&[#s]; 3], ud: [&[#s]; 3]) -> #rt::Status {
            let mut x = State { q: [#(#qi),*], qd: [#(#qdi),*] };
            let [u0, u_half, u1] = u;
            let [ud0, ud_half, ud1] = ud;
            let i0 = Input { u: [#(u0[#in_idx]),*], ud: [#(ud0[#in_idx]),*] };
            let i_half = Input { u: [#(u_half[#in_idx]),*], ud: [#(ud_half[#in_idx]),*] };
            let i1 = Input { u: [#(u1[#in_idx]),*], ud: [#(ud1[#in_idx]),*] };
            let status = step_rk4(self, t, dt, &mut x, &i0, &i_half, &i1);
            #(q[#acc_idx] = x.q[#acc_idx];)*
            #(qd[#acc_idx] = x.qd[#acc_idx];)*
            status
        }

        #[allow(unused_variables)]
        fn step_rk4_from(&self, t: #s, dt: #s, q: &mut [#s], qd: &mut [#s], u: [&[#s]; 3], ud: [&[#s]; 3], a0: &[#s]) -> #rt::Status {
            let Some(a1) = a0.first_chunk::<#n_l>() else {
                return #rt::Status::NON_FINITE;
            };
            let mut x = State { q: [#(#qi),*], qd: [#(#qdi),*] };
            let [u0, u_half, u1] = u;
            let [ud0, ud_half, ud1] = ud;
            let i0 = Input { u: [#(u0[#in_idx]),*], ud: [#(ud0[#in_idx]),*] };
            let i_half = Input { u: [#(u_half[#in_idx]),*], ud: [#(ud_half[#in_idx]),*] };
            let i1 = Input { u: [#(u1[#in_idx]),*], ud: [#(ud1[#in_idx]),*] };
            let status = step_rk4_from(self, t, dt, &mut x, &i0, &i_half, &i1, a1);
            #(q[#acc_idx] = x.q[#acc_idx];)*
            #(qd[#acc_idx] = x.qd[#acc_idx];)*
            status
        }

        /// Slices shorter than the model's dimensions give `NON_FINITE` (no panic).
        fn outputs(&self, t: #s, q: &[#s], qd: &[#s], u: &[#s], ud: &[#s], out: &mut [#s]) -> #rt::Status {
            let (Some(q), Some(qd), Some(u), Some(ud), Some(out)) = (
                q.first_chunk::<#n_l>(),
                qd.first_chunk::<#n_l>(),
                u.first_chunk::<#nu_l>(),
                ud.first_chunk::<#nu_l>(),
                out.first_chunk_mut::<#nout_l>(),
            ) else {
                return #rt::Status::NON_FINITE;
            };
            let (o, status) = outputs(self, t, q, qd, u, ud);
            *out = o;
            status
        }

        #acc_out_impl

        fn dependent_names(&self) -> &'static [&'static str] {
            &DEPENDENT_NAMES
        }

        /// Slices shorter than the model's dimensions give `NON_FINITE` (no panic).
        fn dependents(&self, t: #s, q: &[#s], qd: &[#s], u: &[#s], ud: &[#s], out: &mut [#s]) -> #rt::Status {
            let (Some(q), Some(qd), Some(u), Some(ud), Some(out)) = (
                q.first_chunk::<#n_l>(),
                qd.first_chunk::<#n_l>(),
                u.first_chunk::<#nu_l>(),
                ud.first_chunk::<#nu_l>(),
                out.first_chunk_mut::<#ndep_l>(),
            ) else {
                return #rt::Status::NON_FINITE;
            };
            let (d, status) = dependents(self, t, q, qd, u, ud);
            *out = d;
            status
        }

        #jacobian_impl

        fn param(&self, index: usize) -> #s {
            match index {
                #(#indices => self.#pnames,)*
                _ => <#s as #rt::Scalar>::splat(f64::NAN),
            }
        }

        fn set_param(&mut self, index: usize, value: #s) {
            match index {
                #(#indices => self.#setters(value),)*
                _ => {}
            }
        }
    })
}

/// `Model::jacobian` through the emitted `jacobians`, row-major.
fn jacobian_impl(cx: &Ctx<'_>) -> TokenStream {
    let (rt, s) = (cx.rt, cx.s);
    let (n_l, nu_l) = (&cx.n_l, &cx.nu_l);
    let cols = 2 * cx.lay.n + 2 * cx.lay.m;
    let (cols_l, njac_l) = (lit(cols), lit(cols * cx.lay.n));
    quote! {
        /// Slices shorter than the model's dimensions give `NON_FINITE` (no panic).
        fn jacobian(&self, t: #s, q: &[#s], qd: &[#s], u: &[#s], ud: &[#s], jac: &mut [#s]) -> #rt::Status {
            let (Some(q), Some(qd), Some(u), Some(ud), Some(jac)) = (
                q.first_chunk::<#n_l>(),
                qd.first_chunk::<#n_l>(),
                u.first_chunk::<#nu_l>(),
                ud.first_chunk::<#nu_l>(),
                jac.first_chunk_mut::<#njac_l>(),
            ) else {
                return #rt::Status::NON_FINITE;
            };
            let (j, status) = jacobians(self, t, q, qd, u, ud);
            for i in 0..#n_l {
                let row = &mut jac[i * #cols_l..(i + 1) * #cols_l];
                row[..#n_l].copy_from_slice(&j.dq[i]);
                row[#n_l..2 * #n_l].copy_from_slice(&j.dqd[i]);
                row[2 * #n_l..2 * #n_l + #nu_l].copy_from_slice(&j.du[i]);
                row[2 * #n_l + #nu_l..].copy_from_slice(&j.dud[i]);
            }
            status
        }

        fn has_jacobian(&self) -> bool {
            true
        }
    }
}
