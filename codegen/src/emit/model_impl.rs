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
    let ndep_l = &cx.ndep_l;
    let pnames = &cx.pnames;
    let setters: Vec<proc_macro2::Ident> =
        cx.c.mechanism.params.iter().map(|p| quote::format_ident!("set_{}", p.name)).collect();
    let indices: Vec<Literal> = (0..pnames.len()).map(lit).collect();
    let jacobian_impl = jacobian_impl(cx);
    let evaluation = evaluation_impl(cx);
    let acc_out_impl = match &cx.c.pose {
        None => quote!(),
        Some(_) => quote! {
            /// One pose solve for both (slices shorter than the model's dimensions give
            /// `NON_FINITE`).
            #[inline]
            fn accelerations_and_outputs(&self, t: #s, q: &[#s], qd: &[#s], u: &[#s], ud: &[#s], qdd: &mut [#s], out: &mut [#s]) -> #rt::Status {
                self.accelerations_and_outputs_inline(t, q, qd, u, ud, qdd, out)
            }

            #[inline(always)]
            fn accelerations_and_outputs_inline(&self, t: #s, q: &[#s], qd: &[#s], u: &[#s], ud: &[#s], qdd: &mut [#s], out: &mut [#s]) -> #rt::Status {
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
                let pose = solve_pose_inline(self, q);
                let (a, status) = rhs_at_pose_inline(self, t, q, qd, u, ud, &pose);
                *qdd = a;
                let (o, out_status) = outputs_at_pose_inline(self, t, q, qd, u, ud, &pose);
                *out = o;
                status.union(out_status)
            }
        },
    };
    let fused = cx.fused;
    Ok(quote! {
        const INFO: &'static #rt::ModelInfo = &INFO;
        const INLINE_STEP: bool = #fused;
        const STEP_BY_STAGES: bool = true;

        #evaluation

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

/// `accelerations`, the two fused steps and `outputs`, each a plain method delegating to its
/// always-inlined `*_inline` twin, which checks the slices once and calls the array functions.
fn evaluation_impl(cx: &Ctx<'_>) -> TokenStream {
    let (rt, s) = (cx.rt, cx.s);
    let (n_l, nu_l, nout_l) = (&cx.n_l, &cx.nu_l, &cx.nout_l);
    quote! {

        /// Slices shorter than the model's dimensions give `NON_FINITE` (one length check per
        /// slice; no panic).
        #[inline]
        fn accelerations(&self, t: #s, q: &[#s], qd: &[#s], u: &[#s], ud: &[#s], qdd: &mut [#s]) -> #rt::Status {
            self.accelerations_inline(t, q, qd, u, ud, qdd)
        }

        #[inline(always)]
        fn accelerations_inline(&self, t: #s, q: &[#s], qd: &[#s], u: &[#s], ud: &[#s], qdd: &mut [#s]) -> #rt::Status {
            let (Some(q), Some(qd), Some(u), Some(ud), Some(qdd)) = (
                q.first_chunk::<#n_l>(),
                qd.first_chunk::<#n_l>(),
                u.first_chunk::<#nu_l>(),
                ud.first_chunk::<#nu_l>(),
                qdd.first_chunk_mut::<#n_l>(),
            ) else {
                return #rt::Status::NON_FINITE;
            };
            let (a, status) = rhs_inline(self, t, q, qd, u, ud);
            *qdd = a;
            status
        }

        /// Slices shorter than the model's dimensions give `NON_FINITE` and leave the state as it is
        /// (no panic).
        #[inline]
        fn step_rk4(&self, t: #s, dt: #s, q: &mut [#s], qd: &mut [#s], u: [&[#s]; 3], ud: [&[#s]; 3]) -> #rt::Status {
            self.step_rk4_inline(t, dt, q, qd, u, ud)
        }

        #[inline(always)]
        fn step_rk4_inline(&self, t: #s, dt: #s, q: &mut [#s], qd: &mut [#s], u: [&[#s]; 3], ud: [&[#s]; 3]) -> #rt::Status {
            let input = |u: &[#s], ud: &[#s]| Some(Input { u: *u.first_chunk::<#nu_l>()?, ud: *ud.first_chunk::<#nu_l>()? });
            let (Some(q), Some(qd), Some(i0), Some(i_half), Some(i1)) = (
                q.first_chunk_mut::<#n_l>(),
                qd.first_chunk_mut::<#n_l>(),
                input(u[0], ud[0]),
                input(u[1], ud[1]),
                input(u[2], ud[2]),
            ) else {
                return #rt::Status::NON_FINITE;
            };
            let mut x = State { q: *q, qd: *qd };
            let status = step_rk4(self, t, dt, &mut x, &i0, &i_half, &i1);
            *q = x.q;
            *qd = x.qd;
            status
        }

        /// Slices shorter than the model's dimensions give `NON_FINITE` and leave the state as it is
        /// (no panic).
        #[inline]
        fn step_rk4_from(&self, t: #s, dt: #s, q: &mut [#s], qd: &mut [#s], u: [&[#s]; 3], ud: [&[#s]; 3], a0: &[#s]) -> #rt::Status {
            self.step_rk4_from_inline(t, dt, q, qd, u, ud, a0)
        }

        #[inline(always)]
        fn step_rk4_from_inline(&self, t: #s, dt: #s, q: &mut [#s], qd: &mut [#s], u: [&[#s]; 3], ud: [&[#s]; 3], a0: &[#s]) -> #rt::Status {
            let input = |u: &[#s], ud: &[#s]| Some(Input { u: *u.first_chunk::<#nu_l>()?, ud: *ud.first_chunk::<#nu_l>()? });
            let (Some(q), Some(qd), Some(i0), Some(i_half), Some(i1), Some(a1)) = (
                q.first_chunk_mut::<#n_l>(),
                qd.first_chunk_mut::<#n_l>(),
                input(u[0], ud[0]),
                input(u[1], ud[1]),
                input(u[2], ud[2]),
                a0.first_chunk::<#n_l>(),
            ) else {
                return #rt::Status::NON_FINITE;
            };
            let mut x = State { q: *q, qd: *qd };
            let status = step_rk4_from(self, t, dt, &mut x, &i0, &i_half, &i1, a1);
            *q = x.q;
            *qd = x.qd;
            status
        }

        /// Slices shorter than the model's dimensions give `NON_FINITE` (no panic).
        #[inline]
        fn outputs(&self, t: #s, q: &[#s], qd: &[#s], u: &[#s], ud: &[#s], out: &mut [#s]) -> #rt::Status {
            self.outputs_inline(t, q, qd, u, ud, out)
        }

        #[inline(always)]
        fn outputs_inline(&self, t: #s, q: &[#s], qd: &[#s], u: &[#s], ud: &[#s], out: &mut [#s]) -> #rt::Status {
            let (Some(q), Some(qd), Some(u), Some(ud), Some(out)) = (
                q.first_chunk::<#n_l>(),
                qd.first_chunk::<#n_l>(),
                u.first_chunk::<#nu_l>(),
                ud.first_chunk::<#nu_l>(),
                out.first_chunk_mut::<#nout_l>(),
            ) else {
                return #rt::Status::NON_FINITE;
            };
            let (o, status) = outputs_inline(self, t, q, qd, u, ud);
            *out = o;
            status
        }

    }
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
