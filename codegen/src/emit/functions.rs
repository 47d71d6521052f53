//! The solver functions of an emitted module: `rhs` (with the pose solve of nonlinear constraints:
//! `solve_pose`, `solve_pose_from`, `rhs_at_pose`, `rhs_warm`), `mass_matrix`, `outputs` (and
//! `outputs_at_pose`), `dependents`, `jacobians` ([`super::linear`]) and the fused RK4 steps.

use proc_macro2::{Literal, TokenStream};
use quote::quote;

use super::EmitError;
use super::module::{Ctx, lit};
use super::statements::{emit_statements, f64_literal};
use crate::lower::{ACC, Compiled, DEP, DOMAIN, Inst, JAC, MASS, NZPIVOT, OUT, PIVOT, RESID, Ssa};

/// The list of `rhs`: accelerations, pivots, pose checks and the domain.
pub(super) fn rhs_list(c: &Compiled) -> Ssa {
    c.function(&[ACC, PIVOT, NZPIVOT, RESID, DOMAIN])
}

/// Every solver function, in the order of the module.
pub(super) fn solver_functions(cx: &Ctx<'_>, rhs: &Ssa) -> Result<TokenStream, EmitError> {
    let c = cx.c;
    let (rt, s, opts) = (cx.rt, cx.s, cx.opts);
    let (n_l, nu_l, nout_l, ndep_l) = (&cx.n_l, &cx.nu_l, &cx.nout_l, &cx.ndep_l);
    let n = cx.lay.n;
    let hot_inline = &cx.hot_inline;
    let rhs_core = rhs_core(cx, rhs)?;
    // The always-inlined twin of `rhs` and `outputs` for a model that is not fused: the same
    // statements again (a fused model's functions are always inlined already).
    let rhs_again = if cx.fused { quote!(rhs(p, t, q, qd, u, ud)) } else { rhs_core.clone() };
    let (prelude, rhs_fns) = match &c.pose {
        None => (
            quote!(),
            quote! {
                /// Accelerations `q̈ = −M(q)⁻¹ h(q, q̇, u, u̇)` and a status: `SINGULAR` when a pivot of the
                /// mass matrix is not positive, `NON_FINITE` when a result is not finite.
                #hot_inline
                pub fn rhs<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> ([#s; #n_l], #rt::Status) {
                    #rhs_core
                }

                /// `rhs`, always inlined (for `Model::accelerations_inline`).
                #[inline(always)]
                fn rhs_inline<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> ([#s; #n_l], #rt::Status) {
                    #rhs_again
                }
            },
        ),
        Some((cold, warm)) => (quote!(let pose = solve_pose(p, q);), pose_functions(cx, rhs, &rhs_core, cold, warm)?),
    };

    let mass = c.function(&[MASS]);
    let (mass_body, mass_outs) = emit_statements(&mass, &cx.bindings, opts)?;
    // The upper triangle's entries of the list, mirrored; the rest is 0.
    let mut mass_cells = Vec::with_capacity(2 * mass.outputs.len());
    for ((name, _), tokens) in mass.outputs.iter().zip(mass_outs) {
        let mut parts = name[MASS.len()..].split(':').map(|x| x.parse::<usize>().unwrap_or(0));
        let (i, j) = (parts.next().unwrap_or(0), parts.next().unwrap_or(0));
        if i != j {
            mass_cells.push((j, i, tokens.clone()));
        }
        mass_cells.push((i, j, tokens));
    }
    let mass_grid = super::linear::grid(cx, "mass", n, n, mass_cells);
    let (mass_setup, mass_value) = (&mass_grid.setup, &mass_grid.value);

    let outs = c.function(&[OUT, NZPIVOT, RESID, DOMAIN]);
    let out_core = checked_values(cx, &outs, OUT)?;
    let out_again = if cx.fused { quote!(outputs(p, t, q, qd, u, ud)) } else { out_core.clone() };
    let out_docs = output_docs(c);
    let outputs_fns = match &c.pose {
        None => quote! {
            /// The declared outputs, in the order of `OUTPUT_NAMES`, and a status: `NON_FINITE` when a
            /// value is not finite, `OUT_OF_DOMAIN` when the state is outside the declared domain.
            #(#[doc = #out_docs])*
            #hot_inline
            pub fn outputs<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> ([#s; #nout_l], #rt::Status) {
                #out_core
            }

            /// `outputs`, always inlined (for `Model::outputs_inline`).
            #[inline(always)]
            fn outputs_inline<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> ([#s; #nout_l], #rt::Status) {
                #out_again
            }
        },
        Some(_) => {
            let nd = lit(cx.lay.d);
            // With a pose solve, also at a given pose, so accelerations and outputs at one state can
            // share one pose (`Model::accelerations_and_outputs`).
            quote! {
                /// The declared outputs, in the order of `OUTPUT_NAMES`, and a status: `SINGULAR` when the
                /// pose was not found, `NON_FINITE` when a value is not finite, `OUT_OF_DOMAIN` when the
                /// state is outside the declared domain.
                #(#[doc = #out_docs])*
                #hot_inline
                pub fn outputs<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> ([#s; #nout_l], #rt::Status) {
                    let pose = solve_pose(p, q);
                    outputs_at_pose(p, t, q, qd, u, ud, &pose)
                }

                /// `outputs`, always inlined whole (for `Model::outputs_inline`).
                #[inline(always)]
                fn outputs_inline<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> ([#s; #nout_l], #rt::Status) {
                    let pose = solve_pose_inline(p, q);
                    outputs_at_pose_inline(p, t, q, qd, u, ud, &pose)
                }

                /// The declared outputs at a given pose (as `solve_pose` returns it), with their status.
                #hot_inline
                pub fn outputs_at_pose<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l], pose: &[#s; #nd]) -> ([#s; #nout_l], #rt::Status) {
                    #out_core
                }

                /// `outputs_at_pose`, always inlined.
                #[inline(always)]
                fn outputs_at_pose_inline<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l], pose: &[#s; #nd]) -> ([#s; #nout_l], #rt::Status) {
                    #out_core
                }
            }
        }
    };
    let deps = c.function(&[DEP, NZPIVOT, RESID, DOMAIN]);
    let dep_core = checked_values(cx, &deps, DEP)?;
    let steps = step_functions(cx);
    let jacobians = super::linear::jacobian_function(cx, &prelude)?;
    Ok(quote! {
        #rhs_fns

        #jacobians

        /// The mass matrix `M(q)`.
        #[inline]
        pub fn mass_matrix<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> [[#s; #n_l]; #n_l] {
            #prelude
            #mass_body
            #mass_setup
            #mass_value
        }

        #outputs_fns

        /// The dependent coordinates, in the order of `DEPENDENT_NAMES`, and a status: `SINGULAR` when
        /// the pose was not found, `NON_FINITE` when a value is not finite, `OUT_OF_DOMAIN` when the
        /// state is outside the declared domain.
        #[inline]
        pub fn dependents<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> ([#s; #ndep_l], #rt::Status) {
            #prelude
            #dep_core
        }

        #steps
    })
}

/// The lines of `outputs`' doc comment that list the outputs, each with its unit and its doc comment.
fn output_docs(c: &Compiled) -> Vec<String> {
    if c.mechanism.outputs.is_empty() {
        return Vec::new();
    }
    let mut lines = vec![String::new(), " The outputs:".to_string()];
    for (o, unit) in c.mechanism.outputs.iter().zip(super::module::output_units(c)) {
        let unit = if unit.is_empty() { String::new() } else { format!(" (`{unit}`)") };
        let doc = if o.doc.is_empty() { String::new() } else { format!(": {}", o.doc) };
        lines.push(format!(" * `{}`{unit}{doc}", o.name));
    }
    lines
}

/// The body of `rhs` (or `rhs_at_pose`): the list, the accelerations and the status.
fn rhs_core(cx: &Ctx<'_>, rhs: &Ssa) -> Result<TokenStream, EmitError> {
    let (body, values, status) = checked(cx, rhs, &cx.bindings, ACC)?;
    Ok(quote! {
        #body
        let qdd = [#(#values),*];
        let status = #status;
        (qdd, status)
    })
}

/// The body of `outputs` or `dependents` (values with `prefix`): the values and their status.
fn checked_values(cx: &Ctx<'_>, list: &Ssa, prefix: &str) -> Result<TokenStream, EmitError> {
    let (body, values, status) = checked(cx, list, &cx.bindings, prefix)?;
    Ok(quote! {
        #body
        let values = [#(#values),*];
        let status = #status;
        (values, status)
    })
}

/// The statements of a list whose outputs are values (names starting with `prefix`) and checks, the
/// values, and the status expression: mass-matrix pivots positive (for `rhs` and the Jacobians), pose pivots and residuals within
/// their tolerances, the state inside the declared domain, the values finite. The values must be bound
/// to `qdd` (for `rhs`) or `values` before the status expression.
pub(super) fn checked(
    cx: &Ctx<'_>,
    list: &Ssa,
    bindings: &[TokenStream],
    prefix: &str,
) -> Result<(TokenStream, Vec<TokenStream>, TokenStream), EmitError> {
    let rt = cx.rt;
    let (body, outs) = emit_statements(list, bindings, cx.opts)?;
    let no_checks = Vec::new();
    let (nonzero, residual) = match &cx.c.derivation.pose {
        Some(p) => (&p.nonzero_pivots, &p.residual_checks),
        None => (&no_checks, &no_checks),
    };
    let mut values: Vec<TokenStream> = Vec::new();
    let mut pivot_outs: Vec<TokenStream> = Vec::new();
    let mut checks: Vec<TokenStream> = Vec::new();
    for ((name, _), t) in list.outputs.iter().zip(outs) {
        let index = |k: &str| k.parse::<usize>().unwrap_or(0);
        if name.starts_with(prefix) {
            values.push(t);
        } else if let Some(k) = name.strip_prefix(NZPIVOT) {
            let tol = f64_literal(nonzero.get(index(k)).map_or(0.0, |p| p.1))?;
            checks.push(quote!(.union(#rt::Status::pivot(#t, #tol))));
        } else if let Some(k) = name.strip_prefix(RESID) {
            let tol = f64_literal(residual.get(index(k)).map_or(0.0, |p| p.1))?;
            checks.push(quote!(.union(#rt::Status::small(#t, #tol))));
        } else if let Some(k) = name.strip_prefix(DOMAIN) {
            let (lo, hi) = cx.c.mechanism.domains.get(index(k)).map_or((0.0, 0.0), |d| (d.lo, d.hi));
            let (lo, hi) = (f64_literal(lo)?, f64_literal(hi)?);
            checks.push(quote!(.union(#rt::Status::within(#t, #lo, #hi))));
        } else if name.starts_with(PIVOT) {
            pivot_outs.push(t);
        }
    }
    let bound = if prefix == ACC { quote!(qdd) } else { quote!(values) };
    let status = if prefix == ACC || prefix == JAC {
        quote!(#rt::Status::positive(&[#(#pivot_outs),*]) #(#checks)* .union(#rt::Status::finite(&#bound)))
    } else {
        quote!(#rt::Status::finite(&#bound) #(#checks)*)
    };
    Ok((body, values, status))
}

/// The functions of a pose solve: cold and warm poses, `rhs` at a pose, `rhs` and `rhs_warm`.
fn pose_functions(
    cx: &Ctx<'_>,
    rhs: &Ssa,
    rhs_core: &TokenStream,
    cold: &Ssa,
    warm: &Ssa,
) -> Result<TokenStream, EmitError> {
    let (c, lay) = (cx.c, cx.lay);
    let (rt, s, opts) = (cx.rt, cx.s, cx.opts);
    let (n_l, nu_l) = (&cx.n_l, &cx.nu_l);
    let hot_inline = &cx.hot_inline;
    let nd = lit(lay.d);
    let mut cold_bind: Vec<TokenStream> = cx.qi.clone();
    cold_bind.extend(cx.pnames.iter().map(|p| quote!(p.#p)));
    let (cold_body, cold_outs) = emit_statements(cold, &cold_bind, opts)?;
    // The pose entries the accelerations read (an angle whose sine and cosine ride along may be read
    // by the outputs only): `rhs` solves just those, so it skips, say, an `atan2`.
    let used: Vec<bool> = (0..lay.d)
        .map(|k| rhs.insts.iter().any(|i| matches!(i, Inst::Input(slot) if *slot as usize == lay.pose(k))))
        .collect();
    let cold_names: Vec<String> = cold.outputs.iter().map(|(n, _)| n.clone()).collect();
    let cold_rhs = cold.restricted(|name| cold_names.iter().position(|n| n == name).is_some_and(|k| used[k]));
    let (cold_rhs_body, cold_rhs_outs) = emit_statements(&cold_rhs, &cold_bind, opts)?;
    let mut kept = cold_rhs_outs.into_iter();
    let pose_rhs_vals: Vec<TokenStream> = used
        .iter()
        .map(|&u| {
            if u {
                kept.next().expect("one output per used entry")
            } else {
                quote!(#rt::Scalar::splat_like(q[0], 0.0f64))
            }
        })
        .collect();
    let mut warm_bind: Vec<TokenStream> = cx.qi.clone();
    warm_bind.extend((0..lay.d).map(|k| {
        let k = lit(k);
        quote!(guess[#k])
    }));
    warm_bind.extend(cx.pnames.iter().map(|p| quote!(p.#p)));
    let (warm_body, warm_outs) = emit_statements(warm, &warm_bind, opts)?;
    let pose = c.derivation.pose.as_ref();
    let warm_iters = pose.map_or(0, |p| p.warm_iterations);
    let trig: Vec<String> =
        pose.map_or(&[][..], |p| &p.trig).iter().map(|t| format!("`{}`", c.mechanism.pool.symbol(t.0).name)).collect();
    let layout_doc = if trig.is_empty() {
        " The pose holds the dependents (`DEPENDENT_NAMES`).".to_string()
    } else {
        format!(
            " The pose holds the dependents (`DEPENDENT_NAMES`), then {}: Newton unknowns of the pose solve (with sin^2 + cos^2 = 1), they spare it and the accelerations their trigonometric calls.",
            trig.join(", ")
        )
    };
    let cold_doc = match pose {
        Some(p) => {
            let c = &p.certificate;
            format!(
                " The pose: {} then {} Newton step(s), certified at generation time over {} ({} points) to {:.1e} relative to each entry's range.{layout_doc}",
                c.start, c.steps, c.region, c.points, c.worst
            )
        }
        None => format!(" The pose.{layout_doc}"),
    };
    let rhs_doc = match pose {
        Some(p) => format!(
            " Accelerations `q̈ = −M(q)⁻¹ h(q, q̇, u, u̇)`, the pose solved as `solve_pose` solves it ({} then {} Newton step(s)).",
            p.certificate.start, p.certificate.steps
        ),
        None => " Accelerations `q̈ = −M(q)⁻¹ h(q, q̇, u, u̇)`, the pose solved as `solve_pose` solves it.".to_string(),
    };
    let warm_doc = format!(
        " The pose after {warm_iters} Newton steps from `guess` (a warm start: the pose of a nearby state, with its companions, as `solve_pose` returns it).{layout_doc}"
    );
    Ok(quote! {
        #[doc = #cold_doc]
        #hot_inline
        pub fn solve_pose<#s: #rt::Scalar>(p: &Params<#s>, q: &[#s; #n_l]) -> [#s; #nd] {
            #cold_body
            [#(#cold_outs),*]
        }

        /// `solve_pose`, always inlined (the same statements: the plain function keeps the compiler's
        /// choice of inlining for the scalar and portable paths).
        #[inline(always)]
        fn solve_pose_inline<#s: #rt::Scalar>(p: &Params<#s>, q: &[#s; #n_l]) -> [#s; #nd] {
            #cold_body
            [#(#cold_outs),*]
        }

        #[doc = #warm_doc]
        #[inline]
        pub fn solve_pose_from<#s: #rt::Scalar>(p: &Params<#s>, q: &[#s; #n_l], guess: &[#s; #nd]) -> [#s; #nd] {
            #warm_body
            [#(#warm_outs),*]
        }

        /// Accelerations at a given pose, with a status: `SINGULAR` when the pose does not satisfy
        /// the constraints or is singular, or a mass-matrix pivot is not positive; `NON_FINITE` when
        /// a result is not finite.
        #hot_inline
        pub fn rhs_at_pose<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l], pose: &[#s; #nd]) -> ([#s; #n_l], #rt::Status) {
            #rhs_core
        }

        /// `rhs_at_pose`, always inlined.
        #[inline(always)]
        fn rhs_at_pose_inline<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l], pose: &[#s; #nd]) -> ([#s; #n_l], #rt::Status) {
            #rhs_core
        }

        #[doc = #rhs_doc]
        #hot_inline
        pub fn rhs<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> ([#s; #n_l], #rt::Status) {
            let pose = pose_for_rhs(p, q);
            rhs_at_pose(p, t, q, qd, u, ud, &pose)
        }

        /// `rhs`, always inlined whole (for `Model::accelerations_inline`).
        #[inline(always)]
        fn rhs_inline<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> ([#s; #n_l], #rt::Status) {
            let pose = pose_for_rhs_inline(p, q);
            rhs_at_pose_inline(p, t, q, qd, u, ud, &pose)
        }

        /// `solve_pose` restricted to the entries the accelerations read (the others are 0).
        #hot_inline
        fn pose_for_rhs<#s: #rt::Scalar>(p: &Params<#s>, q: &[#s; #n_l]) -> [#s; #nd] {
            #cold_rhs_body
            [#(#pose_rhs_vals),*]
        }

        /// `pose_for_rhs`, always inlined.
        #[inline(always)]
        fn pose_for_rhs_inline<#s: #rt::Scalar>(p: &Params<#s>, q: &[#s; #n_l]) -> [#s; #nd] {
            #cold_rhs_body
            [#(#pose_rhs_vals),*]
        }

        /// Accelerations with a warm-started pose: `pose` holds the previous pose and receives the
        /// new one. Newton converges quadratically, so the guess must be close (a previous stage or
        /// step, within about 0.1 mm of travel) for the fewer steps to reach full precision; the
        /// status reports a pose the warm start did not find.
        #[inline]
        pub fn rhs_warm<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l], pose: &mut [#s; #nd]) -> ([#s; #n_l], #rt::Status) {
            *pose = solve_pose_from(p, q, pose);
            rhs_at_pose(p, t, q, qd, u, ud, pose)
        }
    })
}

/// The fused RK4 step and its variant with the first stage given.
fn step_functions(cx: &Ctx<'_>) -> TokenStream {
    let (rt, s) = (cx.rt, cx.s);
    let n_l = &cx.n_l;
    // Each stage's arrays entry by entry, as literals: `core::array::from_fn` calls its closure
    // through `try_from_fn`, which the compiler leaves out of line in a long function, so that the
    // entries of a wide lane type were computed by a call each in the baseline instruction set.
    let each = |f: &dyn Fn(&Literal) -> TokenStream| {
        let items = (0..cx.lay.n).map(|i| f(&lit(i)));
        quote!([#(#items),*])
    };
    let q2 = each(&|i| quote!(q0[#i] + half * v0[#i]));
    let v2 = each(&|i| quote!(v0[#i] + half * a1[#i]));
    let q3 = each(&|i| quote!(q0[#i] + half * v2[#i]));
    let v3 = each(&|i| quote!(v0[#i] + half * a2[#i]));
    let q4 = each(&|i| quote!(q0[#i] + dt * v3[#i]));
    let v4 = each(&|i| quote!(v0[#i] + dt * a3[#i]));
    let q_end = each(&|i| quote!(q0[#i] + sixth * (v0[#i] + two * (v2[#i] + v3[#i]) + v4[#i])));
    let v_end = each(&|i| quote!(v0[#i] + sixth * (a1[#i] + two * (a2[#i] + a3[#i]) + a4[#i])));
    quote! {
        /// One classic Runge–Kutta step of size `dt` from `t`, in place, with the inputs at `t`,
        /// `t + dt/2` and `t + dt`. Flat and branch-free; the status is the union of the four stages'.
        #[inline(always)]
        pub fn step_rk4<#s: #rt::Scalar>(p: &Params<#s>, t: #s, dt: #s, x: &mut State<#s>, u0: &Input<#s>, u_half: &Input<#s>, u1: &Input<#s>) -> #rt::Status {
            let (a1, s1) = rhs(p, t, &x.q, &x.qd, &u0.u, &u0.ud);
            step_rk4_from(p, t, dt, x, u0, u_half, u1, &a1).union(s1)
        }

        /// `step_rk4` with the first stage given: `a1` must be `rhs` at `(t, x, u0)` (the
        /// accelerations a driver evaluated at the end of the previous step). Bit for bit the same
        /// result, one `rhs` cheaper; the status is the union of the three stages computed.
        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        pub fn step_rk4_from<#s: #rt::Scalar>(p: &Params<#s>, t: #s, dt: #s, x: &mut State<#s>, u0: &Input<#s>, u_half: &Input<#s>, u1: &Input<#s>, a1: &[#s; #n_l]) -> #rt::Status {
            let half = dt * #rt::Scalar::splat_like(dt, 0.5f64);
            let sixth = dt * #rt::Scalar::splat_like(dt, 1.0f64 / 6.0f64);
            let q0 = x.q;
            let v0 = x.qd;
            let a1 = *a1;
            let q2: [#s; #n_l] = #q2;
            let v2: [#s; #n_l] = #v2;
            let (a2, s2) = rhs(p, t + half, &q2, &v2, &u_half.u, &u_half.ud);
            let q3: [#s; #n_l] = #q3;
            let v3: [#s; #n_l] = #v3;
            let (a3, s3) = rhs(p, t + half, &q3, &v3, &u_half.u, &u_half.ud);
            let q4: [#s; #n_l] = #q4;
            let v4: [#s; #n_l] = #v4;
            let (a4, s4) = rhs(p, t + dt, &q4, &v4, &u1.u, &u1.ud);
            let two = #rt::Scalar::splat_like(dt, 2.0f64);
            x.q = #q_end;
            x.qd = #v_end;
            s2.union(s3).union(s4)
        }
    }
}
