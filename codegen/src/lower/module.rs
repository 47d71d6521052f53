//! Emission of a whole solver module for a compiled mechanism: `Params` (with the parameter groupings
//! computed once per parameter set), `rhs`, `mass_matrix`, `outputs`, `dependents`, a fused
//! `step_rk4`, the static model description and an impl of the runtime's `Model` trait.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use super::Inst;
use super::emit::{EmitError, EmitOptions, emit_statements, f64_literal, ident};
use crate::mechanics::compile::{ACC, Compiled, DEP, MASS, NZPIVOT, OUT, PIVOT, RESID};

fn lit(i: usize) -> Literal {
    Literal::usize_unsuffixed(i)
}

/// The module of a compiled mechanism.
pub fn emit_module(c: &Compiled, opts: &EmitOptions) -> Result<TokenStream, EmitError> {
    let rt = &opts.runtime;
    let s = &opts.scalar;
    let m = &c.mechanism;
    let pool = &m.pool;
    let lay = c.layout();
    let n = lay.n;
    let nu = lay.m;
    let g = lay.g;
    let np = m.params.len();
    let module = ident(&m.name)?;
    let coord_names: Vec<String> = m.coords.iter().map(|&x| pool.symbol(x).name.clone()).collect();
    let input_names: Vec<String> = m.inputs.iter().map(|&x| pool.symbol(x).name.clone()).collect();
    let output_names: Vec<String> = c.derivation.outputs.iter().map(|(o, _)| o.clone()).collect();
    let dep_names: Vec<String> = c.derivation.dependents.iter().map(|&(d, _)| pool.symbol(d).name.clone()).collect();
    let n_out = output_names.len();
    let n_dep = dep_names.len();
    let display = &m.display_name;

    // Input bindings of the main list.
    let mut bindings: Vec<TokenStream> = Vec::with_capacity(c.main.inputs.len());
    bindings.push(quote!(t));
    for i in 0..n {
        let i = lit(i);
        bindings.push(quote!(q[#i]));
    }
    for i in 0..n {
        let i = lit(i);
        bindings.push(quote!(qd[#i]));
    }
    for i in 0..nu {
        let i = lit(i);
        bindings.push(quote!(u[#i]));
    }
    for i in 0..nu {
        let i = lit(i);
        bindings.push(quote!(ud[#i]));
    }
    for k in 0..lay.d {
        let k = lit(k);
        bindings.push(quote!(pose[#k]));
    }
    for k in 0..g {
        let k = lit(k);
        bindings.push(quote!(p.groupings[#k]));
    }

    // rhs: accelerations and pivots.
    let rhs = c.function(&[ACC, PIVOT, NZPIVOT, RESID]);
    let (rhs_body, rhs_outs) = emit_statements(&rhs, &bindings, opts)?;
    let mut acc_outs: Vec<TokenStream> = Vec::new();
    let mut pivot_outs: Vec<TokenStream> = Vec::new();
    let mut nz_checks: Vec<TokenStream> = Vec::new();
    for ((name, _), t) in rhs.outputs.iter().zip(rhs_outs) {
        if name.starts_with(ACC) {
            acc_outs.push(t);
        } else if let Some(k) = name.strip_prefix(NZPIVOT) {
            let k: usize = k.parse().unwrap_or(0);
            let tol = f64_literal(c.derivation.nonzero_pivots.get(k).map_or(0.0, |p| p.1))?;
            nz_checks.push(quote!(.union(#rt::Status::pivot(#t, #tol))));
        } else if let Some(k) = name.strip_prefix(RESID) {
            let k: usize = k.parse().unwrap_or(0);
            let tol = f64_literal(c.derivation.residual_checks.get(k).map_or(0.0, |p| p.1))?;
            nz_checks.push(quote!(.union(#rt::Status::small(#t, #tol))));
        } else {
            pivot_outs.push(t);
        }
    }
    let rhs_ops = rhs.op_count();
    let rhs_ops_text = rhs_ops.to_string();
    let (adds, muls, divs, sqrts, trigs) = (rhs_ops.add, rhs_ops.mul, rhs_ops.div, rhs_ops.sqrt, rhs_ops.trig);

    // mass_matrix.
    let mass = c.function(&[MASS]);
    let (mass_body, mass_outs) = emit_statements(&mass, &bindings, opts)?;
    let mut mass_entries = vec![vec![quote!(<#s as #rt::Scalar>::splat(0.0f64)); n]; n];
    for ((name, _), tokens) in mass.outputs.iter().zip(mass_outs) {
        let mut parts = name[MASS.len()..].split(':').map(|x| x.parse::<usize>().unwrap_or(0));
        let (i, j) = (parts.next().unwrap_or(0), parts.next().unwrap_or(0));
        mass_entries[i][j] = tokens.clone();
        mass_entries[j][i] = tokens;
    }
    let mass_rows: Vec<TokenStream> = mass_entries.iter().map(|row| quote!([#(#row),*])).collect();

    // outputs and dependents, in declaration order.
    let outs = c.function(&[OUT]);
    let (out_body, out_vals) = emit_statements(&outs, &bindings, opts)?;
    let deps = c.function(&[DEP]);
    let (dep_body, dep_vals) = emit_statements(&deps, &bindings, opts)?;

    // Parameters and groupings.
    let pnames: Vec<proc_macro2::Ident> = m.params.iter().map(|p| ident(&p.name)).collect::<Result<_, _>>()?;
    let setters: Vec<proc_macro2::Ident> = m.params.iter().map(|p| format_ident!("set_{}", p.name)).collect();
    let withs: Vec<proc_macro2::Ident> = m.params.iter().map(|p| format_ident!("with_{}", p.name)).collect();
    let defaults: Vec<Literal> = m.params.iter().map(|p| f64_literal(p.default)).collect::<Result<_, _>>()?;
    let pdocs: Vec<String> = m
        .params
        .iter()
        .map(|p| {
            let unit = if p.unit.is_empty() { String::new() } else { format!(" [{}]", p.unit) };
            format!(
                " {}{} (default {}).",
                if p.doc.is_empty() { p.name.as_str() } else { p.doc.as_str() },
                unit,
                p.default
            )
        })
        .collect();
    let pinfo: Vec<TokenStream> = m
        .params
        .iter()
        .zip(&defaults)
        .map(|(p, d)| {
            let (name, unit, doc) = (&p.name, &p.unit, &p.doc);
            quote!(#rt::ParamInfo { name: #name, unit: #unit, doc: #doc, default: #d })
        })
        .collect();
    let gbindings: Vec<TokenStream> = pnames.iter().map(|p| quote!(self.#p)).collect();
    let (g_body, g_outs) = emit_statements(&c.groupings, &gbindings, opts)?;
    let gnames: Vec<String> = c.groupings.outputs.iter().map(|(n, _)| n.clone()).collect();
    let gdoc = format!(
        " Parameter groupings, computed once per parameter set by `update`: {}.",
        if gnames.is_empty() { "none".to_string() } else { gnames.join(", ") }
    );
    let indices: Vec<Literal> = (0..np).map(lit).collect();

    let doc = format!(
        " {}\n\n Generated by mechgen from the declaration of `{}`: {} coordinate(s) ({}), {} input(s) ({}), {} parameter(s).\n `rhs` costs {}.",
        if m.doc.is_empty() { "A mechanism solver." } else { m.doc.as_str() },
        display,
        n,
        coord_names.join(", "),
        nu,
        input_names.join(", "),
        np,
        rhs_ops_text
    );
    let n_l = lit(n);
    let nu_l = lit(nu);
    let np_l = lit(np);
    let g_l = lit(g);
    let nout_l = lit(n_out);
    let ndep_l = lit(n_dep);
    let qi: Vec<TokenStream> = (0..n)
        .map(|i| {
            let i = lit(i);
            quote!(q[#i])
        })
        .collect();
    let qdi: Vec<TokenStream> = (0..n)
        .map(|i| {
            let i = lit(i);
            quote!(qd[#i])
        })
        .collect();
    let ui: Vec<TokenStream> = (0..nu)
        .map(|i| {
            let i = lit(i);
            quote!(u[#i])
        })
        .collect();
    let udi: Vec<TokenStream> = (0..nu)
        .map(|i| {
            let i = lit(i);
            quote!(ud[#i])
        })
        .collect();
    let out_idx: Vec<Literal> = (0..n_out).map(lit).collect();
    let acc_idx: Vec<Literal> = (0..n).map(lit).collect();
    let in_idx: Vec<Literal> = (0..nu).map(lit).collect();
    let dep_idx: Vec<Literal> = (0..n_dep).map(lit).collect();

    let doc_lines: Vec<&str> = doc.split('\n').collect();
    let rhs_core = quote! {
        #rhs_body
        let qdd = [#(#acc_outs),*];
        let status = #rt::Status::positive(&[#(#pivot_outs),*]) #(#nz_checks)* .union(#rt::Status::finite(&qdd));
        (qdd, status)
    };
    let (prelude, rhs_fns) = match &c.pose {
        None => (
            quote!(),
            quote! {
                /// Accelerations `q̈ = −M(q)⁻¹ h(q, q̇, u, u̇)` and a status: `SINGULAR` when a pivot of the
                /// mass matrix is not positive, `NON_FINITE` when a result is not finite.
                #[inline]
                pub fn rhs<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> ([#s; #n_l], #rt::Status) {
                    #rhs_core
                }
            },
        ),
        Some((cold, warm)) => {
            let nd = lit(lay.d);
            let mut cold_bind: Vec<TokenStream> = qi.clone();
            cold_bind.extend(pnames.iter().map(|p| quote!(p.#p)));
            let (cold_body, cold_outs) = emit_statements(cold, &cold_bind, opts)?;
            // The pose entries the accelerations read (an angle whose sine and cosine ride along may be
            // read by the outputs only): `rhs` solves just those, so it skips, say, an `atan2`.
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
                        quote!(<#s as #rt::Scalar>::splat(0.0f64))
                    }
                })
                .collect();
            let mut warm_bind: Vec<TokenStream> = qi.clone();
            warm_bind.extend((0..lay.d).map(|k| {
                let k = lit(k);
                quote!(guess[#k])
            }));
            warm_bind.extend(pnames.iter().map(|p| quote!(p.#p)));
            let (warm_body, warm_outs) = emit_statements(warm, &warm_bind, opts)?;
            let iters = c.derivation.newton_iterations;
            let warm_iters = crate::mechanics::WARM_ITERATIONS;
            let trig: Vec<String> =
                c.derivation.pose_trig.iter().map(|t| format!("`{}`", c.mechanism.pool.symbol(t.0).name)).collect();
            let layout_doc = if trig.is_empty() {
                " The pose holds the dependents (`DEPENDENT_NAMES`).".to_string()
            } else {
                format!(
                    " The pose holds the dependents (`DEPENDENT_NAMES`), then {}: Newton unknowns of the pose solve (with sin^2 + cos^2 = 1), they spare it and the accelerations their trigonometric calls.",
                    trig.join(", ")
                )
            };
            let cold_doc = format!(
                " The pose: {iters} Newton steps from a start computed at generation time (a polynomial fitted to the exact pose over the travel range where one exists, else the Taylor polynomial).{layout_doc}"
            );
            let warm_doc = format!(
                " The pose after {warm_iters} Newton steps from `guess` (a warm start: the pose of a nearby state, with its companions, as `solve_pose` returns it).{layout_doc}"
            );
            (
                quote!(let pose = solve_pose(p, q);),
                quote! {
                    #[doc = #cold_doc]
                    #[inline]
                    pub fn solve_pose<#s: #rt::Scalar>(p: &Params<#s>, q: &[#s; #n_l]) -> [#s; #nd] {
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
                    #[inline]
                    pub fn rhs_at_pose<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l], pose: &[#s; #nd]) -> ([#s; #n_l], #rt::Status) {
                        #rhs_core
                    }

                    /// Accelerations `q̈ = −M(q)⁻¹ h(q, q̇, u, u̇)`, the pose solved from the Taylor start.
                    #[inline]
                    pub fn rhs<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> ([#s; #n_l], #rt::Status) {
                        let pose = pose_for_rhs(p, q);
                        rhs_at_pose(p, t, q, qd, u, ud, &pose)
                    }

                    /// `solve_pose` restricted to the entries the accelerations read (the others are 0).
                    #[inline]
                    fn pose_for_rhs<#s: #rt::Scalar>(p: &Params<#s>, q: &[#s; #n_l]) -> [#s; #nd] {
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
                },
            )
        }
    };
    // Outputs: with a pose solve, also at a given pose, so accelerations and outputs at one state can
    // share one pose (`Model::accelerations_and_outputs`).
    let (outputs_fns, acc_out_impl) = match &c.pose {
        None => (
            quote! {
                /// The declared outputs, in the order of `OUTPUT_NAMES`.
                #[inline]
                pub fn outputs<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> [#s; #nout_l] {
                    #out_body
                    [#(#out_vals),*]
                }
            },
            quote!(),
        ),
        Some(_) => {
            let nd = lit(lay.d);
            (
                quote! {
                    /// The declared outputs, in the order of `OUTPUT_NAMES`.
                    #[inline]
                    pub fn outputs<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> [#s; #nout_l] {
                        let pose = solve_pose(p, q);
                        outputs_at_pose(p, t, q, qd, u, ud, &pose)
                    }

                    /// The declared outputs at a given pose (as `solve_pose` returns it).
                    #[inline]
                    pub fn outputs_at_pose<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l], pose: &[#s; #nd]) -> [#s; #nout_l] {
                        #out_body
                        [#(#out_vals),*]
                    }
                },
                quote! {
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
                        *out = outputs_at_pose(self, t, q, qd, u, ud, &pose);
                        status.union(#rt::Status::finite(out))
                    }
                },
            )
        }
    };
    Ok(quote! {
        #(#[doc = #doc_lines])*
        #[allow(clippy::all, clippy::pedantic, unused_variables, unused_parens, non_snake_case, dead_code)]
        pub mod #module {
            /// The model's name at the command line.
            pub const NAME: &str = #display;
            /// Number of generalized coordinates.
            pub const N: usize = #n_l;
            /// Number of inputs.
            pub const INPUTS: usize = #nu_l;
            /// Number of parameters.
            pub const PARAMS: usize = #np_l;
            /// Number of parameter groupings.
            pub const GROUPINGS: usize = #g_l;
            /// Operation counts of `rhs`.
            pub const RHS_OPS: &str = #rhs_ops_text;
            /// Additions, subtractions and negations in `rhs`.
            pub const RHS_ADDS: usize = #adds;
            /// Multiplications in `rhs`.
            pub const RHS_MULS: usize = #muls;
            /// Divisions and reciprocals in `rhs`.
            pub const RHS_DIVS: usize = #divs;
            /// Square roots in `rhs`.
            pub const RHS_SQRTS: usize = #sqrts;
            /// Trigonometric calls in `rhs` (a sin/cos pair counts once).
            pub const RHS_TRIG: usize = #trigs;
            /// Names of the generalized coordinates.
            pub const COORDINATE_NAMES: [&str; #n_l] = [#(#coord_names),*];
            /// Names of the inputs.
            pub const INPUT_NAMES: [&str; #nu_l] = [#(#input_names),*];
            /// Names of the outputs.
            pub const OUTPUT_NAMES: [&str; #nout_l] = [#(#output_names),*];
            /// Names of the dependent coordinates.
            pub const DEPENDENT_NAMES: [&str; #ndep_l] = [#(#dep_names),*];
            /// The parameters.
            pub const PARAMETERS: [#rt::ParamInfo; #np_l] = [#(#pinfo),*];
            /// What the runtime needs to know.
            pub const INFO: #rt::ModelInfo = #rt::ModelInfo {
                name: NAME,
                coordinates: &COORDINATE_NAMES,
                inputs: &INPUT_NAMES,
                outputs: &OUTPUT_NAMES,
                parameters: &PARAMETERS,
            };

            /// One parameter set (one per lane for SIMD scalars). `Default` is the declared defaults.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct Params<#s = f64> {
                #(#[doc = #pdocs] #pnames: #s,)*
                #[doc = #gdoc]
                groupings: [#s; #g_l],
            }

            impl<#s: #rt::Scalar> Default for Params<#s> {
                fn default() -> Self {
                    Self::from_values([#(<#s as #rt::Scalar>::splat(#defaults)),*])
                }
            }

            impl<#s: #rt::Scalar> Params<#s> {
                /// A parameter set from values in declaration order.
                pub fn from_values(values: [#s; #np_l]) -> Self {
                    let mut p = Params { #(#pnames: values[#indices],)* groupings: [<#s as #rt::Scalar>::splat(0.0f64); #g_l] };
                    p.update();
                    p
                }
                /// The values in declaration order.
                pub fn values(&self) -> [#s; #np_l] {
                    [#(self.#pnames),*]
                }
                /// The parameter groupings (see the module summary).
                pub fn groupings(&self) -> &[#s; #g_l] {
                    &self.groupings
                }
                #(
                    #[doc = #pdocs]
                    pub fn #pnames(&self) -> #s { self.#pnames }
                    /// Sets the parameter and recomputes the groupings.
                    pub fn #setters(&mut self, value: #s) { self.#pnames = value; self.update(); }
                    /// The parameter set with this parameter changed.
                    pub fn #withs(mut self, value: #s) -> Self { self.#setters(value); self }
                )*
                fn update(&mut self) {
                    #g_body
                    self.groupings = [#(#g_outs),*];
                }
            }

            /// The state: coordinates and velocities.
            #[derive(Clone, Copy, Debug, PartialEq, Default)]
            pub struct State<#s = f64> {
                /// Generalized coordinates.
                pub q: [#s; #n_l],
                /// Their velocities.
                pub qd: [#s; #n_l],
            }

            /// The inputs at one time: values and first derivatives.
            #[derive(Clone, Copy, Debug, PartialEq, Default)]
            pub struct Input<#s = f64> {
                /// Input values.
                pub u: [#s; #nu_l],
                /// Their time derivatives.
                pub ud: [#s; #nu_l],
            }

            #rhs_fns

            /// The mass matrix `M(q)`.
            #[inline]
            pub fn mass_matrix<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> [[#s; #n_l]; #n_l] {
                #prelude
                #mass_body
                [#(#mass_rows),*]
            }

            #outputs_fns

            /// The dependent coordinates, in the order of `DEPENDENT_NAMES`.
            #[inline]
            pub fn dependents<#s: #rt::Scalar>(p: &Params<#s>, t: #s, q: &[#s; #n_l], qd: &[#s; #n_l], u: &[#s; #nu_l], ud: &[#s; #nu_l]) -> [#s; #ndep_l] {
                #prelude
                #dep_body
                [#(#dep_vals),*]
            }

            /// One classic Runge–Kutta step of size `dt` from `t`, in place, with the inputs at `t`,
            /// `t + dt/2` and `t + dt`. Flat and branch-free; the status is the union of the four stages'.
            #[inline]
            pub fn step_rk4<#s: #rt::Scalar>(p: &Params<#s>, t: #s, dt: #s, x: &mut State<#s>, u0: &Input<#s>, u_half: &Input<#s>, u1: &Input<#s>) -> #rt::Status {
                let (a1, s1) = rhs(p, t, &x.q, &x.qd, &u0.u, &u0.ud);
                step_rk4_from(p, t, dt, x, u0, u_half, u1, &a1).union(s1)
            }

            /// `step_rk4` with the first stage given: `a1` must be `rhs` at `(t, x, u0)` (the
            /// accelerations a driver evaluated at the end of the previous step). Bit for bit the same
            /// result, one `rhs` cheaper; the status is the union of the three stages computed.
            #[inline]
            #[allow(clippy::too_many_arguments)]
            pub fn step_rk4_from<#s: #rt::Scalar>(p: &Params<#s>, t: #s, dt: #s, x: &mut State<#s>, u0: &Input<#s>, u_half: &Input<#s>, u1: &Input<#s>, a1: &[#s; #n_l]) -> #rt::Status {
                let half = dt * <#s as #rt::Scalar>::splat(0.5f64);
                let sixth = dt * <#s as #rt::Scalar>::splat(1.0f64 / 6.0f64);
                let q0 = x.q;
                let v0 = x.qd;
                let a1 = *a1;
                let q2: [#s; #n_l] = ::core::array::from_fn(|i| q0[i] + half * v0[i]);
                let v2: [#s; #n_l] = ::core::array::from_fn(|i| v0[i] + half * a1[i]);
                let (a2, s2) = rhs(p, t + half, &q2, &v2, &u_half.u, &u_half.ud);
                let q3: [#s; #n_l] = ::core::array::from_fn(|i| q0[i] + half * v2[i]);
                let v3: [#s; #n_l] = ::core::array::from_fn(|i| v0[i] + half * a2[i]);
                let (a3, s3) = rhs(p, t + half, &q3, &v3, &u_half.u, &u_half.ud);
                let q4: [#s; #n_l] = ::core::array::from_fn(|i| q0[i] + dt * v3[i]);
                let v4: [#s; #n_l] = ::core::array::from_fn(|i| v0[i] + dt * a3[i]);
                let (a4, s4) = rhs(p, t + dt, &q4, &v4, &u1.u, &u1.ud);
                let two = <#s as #rt::Scalar>::splat(2.0f64);
                x.q = ::core::array::from_fn(|i| q0[i] + sixth * (v0[i] + two * (v2[i] + v3[i]) + v4[i]));
                x.qd = ::core::array::from_fn(|i| v0[i] + sixth * (a1[i] + two * (a2[i] + a3[i]) + a4[i]));
                s2.union(s3).union(s4)
            }

            impl<#s: #rt::Scalar> #rt::Model<#s> for Params<#s> {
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

                fn outputs(&self, t: #s, q: &[#s], qd: &[#s], u: &[#s], ud: &[#s], out: &mut [#s]) -> #rt::Status {
                    let o = outputs(self, t, &[#(#qi),*], &[#(#qdi),*], &[#(#ui),*], &[#(#udi),*]);
                    #(out[#out_idx] = o[#out_idx];)*
                    #rt::Status::finite(&o)
                }

                #acc_out_impl

                fn dependent_names(&self) -> &'static [&'static str] {
                    &DEPENDENT_NAMES
                }

                fn dependents(&self, t: #s, q: &[#s], qd: &[#s], u: &[#s], ud: &[#s], out: &mut [#s]) -> #rt::Status {
                    let d = dependents(self, t, &[#(#qi),*], &[#(#qdi),*], &[#(#ui),*], &[#(#udi),*]);
                    #(out[#dep_idx] = d[#dep_idx];)*
                    #rt::Status::finite(&d)
                }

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
            }
        }
    })
}
