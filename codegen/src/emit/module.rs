//! Emission of a whole solver module for a compiled mechanism: the model description, `Params` (with
//! the parameter groupings computed once per parameter set), `State` and `Input`, the solver functions
//! ([`super::functions`]) and the runtime's `Model` trait ([`super::model_impl`]).

use proc_macro2::{Ident, Literal, TokenStream};
use quote::{format_ident, quote};

use super::statements::{emit_statements, f64_literal, ident};
use super::{EmitError, EmitOptions, functions, model_impl};
use crate::lower::{Compiled, Layout};

/// A literal index.
pub(super) fn lit(i: usize) -> Literal {
    Literal::usize_unsuffixed(i)
}

/// `name[0], name[1], ...`: the entries of an array argument.
fn entries(name: &str, n: usize) -> Vec<TokenStream> {
    let name = format_ident!("{name}");
    (0..n)
        .map(|i| {
            let i = lit(i);
            quote!(#name[#i])
        })
        .collect()
}

/// What every emitted item of one module needs.
pub(super) struct Ctx<'c> {
    /// The compiled mechanism.
    pub c: &'c Compiled,
    /// Emission options.
    pub opts: &'c EmitOptions,
    /// The runtime's path.
    pub rt: &'c TokenStream,
    /// The scalar type parameter.
    pub s: &'c Ident,
    /// The input layout of the main list.
    pub lay: Layout,
    /// Coordinates, inputs, outputs and dependents as literals.
    pub n_l: Literal,
    pub nu_l: Literal,
    pub nout_l: Literal,
    pub ndep_l: Literal,
    /// Input bindings of the main list (`t`, `q[i]`, ..., `pose[k]`, `p.groupings[k]`).
    pub bindings: Vec<TokenStream>,
    /// `q[i]`, `qd[i]`, `u[i]`, `ud[i]`.
    pub qi: Vec<TokenStream>,
    pub qdi: Vec<TokenStream>,
    pub ui: Vec<TokenStream>,
    pub udi: Vec<TokenStream>,
    /// The parameters' field names.
    pub pnames: Vec<Ident>,
}

impl<'c> Ctx<'c> {
    fn new(c: &'c Compiled, opts: &'c EmitOptions) -> Result<Ctx<'c>, EmitError> {
        let lay = c.layout();
        let (n, nu) = (lay.n, lay.m);
        let mut bindings: Vec<TokenStream> = Vec::with_capacity(c.main.inputs.len());
        bindings.push(quote!(t));
        bindings.extend(entries("q", n));
        bindings.extend(entries("qd", n));
        bindings.extend(entries("u", nu));
        bindings.extend(entries("ud", nu));
        bindings.extend(entries("pose", lay.d));
        for k in 0..lay.g {
            let k = lit(k);
            bindings.push(quote!(p.groupings[#k]));
        }
        let pnames = c.mechanism.params.iter().map(|p| ident(&p.name)).collect::<Result<_, _>>()?;
        Ok(Ctx {
            c,
            opts,
            rt: &opts.runtime,
            s: &opts.scalar,
            lay,
            n_l: lit(n),
            nu_l: lit(nu),
            nout_l: lit(c.derivation.outputs.len()),
            ndep_l: lit(c.derivation.dependents.len()),
            bindings,
            qi: entries("q", n),
            qdi: entries("qd", n),
            ui: entries("u", nu),
            udi: entries("ud", nu),
            pnames,
        })
    }
}

/// The module of a compiled mechanism.
pub fn emit_module(c: &Compiled, opts: &EmitOptions) -> Result<TokenStream, EmitError> {
    let cx = Ctx::new(c, opts)?;
    let module = ident(&c.mechanism.name)?;
    let rhs = functions::rhs_list(c);
    let doc = module_doc(&cx, &rhs.op_count().to_string());
    let doc_lines: Vec<&str> = doc.split('\n').collect();
    let header = header(&cx, &rhs.op_count())?;
    let params = params(&cx)?;
    let (n_l, nu_l, s, rt) = (&cx.n_l, &cx.nu_l, cx.s, cx.rt);
    let solver = functions::solver_functions(&cx, &rhs)?;
    let model = model_impl::model_impl(&cx)?;
    Ok(quote! {
        #(#[doc = #doc_lines])*
        #[allow(clippy::all, clippy::pedantic, unused_variables, unused_parens, non_snake_case, dead_code)]
        pub mod #module {
            #header

            #params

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

            #solver

            impl<#s: #rt::Scalar> #rt::Model<#s> for Params<#s> {
                #model
            }
        }
    })
}

/// The doc comment of the module.
fn module_doc(cx: &Ctx<'_>, rhs_ops: &str) -> String {
    let m = &cx.c.mechanism;
    let pool = &m.pool;
    let coord_names: Vec<String> = m.coords.iter().map(|&x| pool.symbol(x).name.clone()).collect();
    let input_names: Vec<String> = m.inputs.iter().map(|&x| pool.symbol(x).name.clone()).collect();
    format!(
        " {}\n\n Generated by mechgen from the declaration of `{}`: {} coordinate(s) ({}), {} input(s) ({}), {} parameter(s).\n `rhs` costs {}.",
        if m.doc.is_empty() { "A mechanism solver." } else { m.doc.as_str() },
        m.display_name,
        cx.lay.n,
        coord_names.join(", "),
        cx.lay.m,
        input_names.join(", "),
        m.params.len(),
        rhs_ops
    )
}

/// The constants of the module: name, dimensions, operation counts, names and `INFO`.
fn header(cx: &Ctx<'_>, rhs_ops: &crate::lower::OpCount) -> Result<TokenStream, EmitError> {
    let c = cx.c;
    let m = &c.mechanism;
    let pool = &m.pool;
    let rt = cx.rt;
    let coord_names: Vec<String> = m.coords.iter().map(|&x| pool.symbol(x).name.clone()).collect();
    let input_names: Vec<String> = m.inputs.iter().map(|&x| pool.symbol(x).name.clone()).collect();
    let output_names: Vec<String> = c.derivation.outputs.iter().map(|(o, _)| o.clone()).collect();
    let dep_names: Vec<String> = c.derivation.dependents.iter().map(|&(d, _)| pool.symbol(d).name.clone()).collect();
    let defaults: Vec<Literal> = m.params.iter().map(|p| f64_literal(p.default)).collect::<Result<_, _>>()?;
    let pinfo: Vec<TokenStream> = m
        .params
        .iter()
        .zip(&defaults)
        .map(|(p, d)| {
            let (name, unit, doc) = (&p.name, &p.unit, &p.doc);
            quote!(#rt::ParamInfo { name: #name, unit: #unit, doc: #doc, default: #d })
        })
        .collect();
    let display = &m.display_name;
    let rhs_ops_text = rhs_ops.to_string();
    let (adds, muls, divs, sqrts, trigs) = (rhs_ops.add, rhs_ops.mul, rhs_ops.div, rhs_ops.sqrt, rhs_ops.trig);
    let (n_l, nu_l, nout_l, ndep_l) = (&cx.n_l, &cx.nu_l, &cx.nout_l, &cx.ndep_l);
    let np_l = lit(m.params.len());
    let g_l = lit(cx.lay.g);
    Ok(quote! {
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
    })
}

/// `Params`: one parameter set, its accessors and the groupings' update.
fn params(cx: &Ctx<'_>) -> Result<TokenStream, EmitError> {
    let c = cx.c;
    let m = &c.mechanism;
    let (rt, s) = (cx.rt, cx.s);
    let np = m.params.len();
    let pnames = &cx.pnames;
    let setters: Vec<Ident> = m.params.iter().map(|p| format_ident!("set_{}", p.name)).collect();
    let withs: Vec<Ident> = m.params.iter().map(|p| format_ident!("with_{}", p.name)).collect();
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
    let gbindings: Vec<TokenStream> = pnames.iter().map(|p| quote!(self.#p)).collect();
    let (g_body, g_outs) = emit_statements(&c.groupings, &gbindings, cx.opts)?;
    let gnames: Vec<String> = c.groupings.outputs.iter().map(|(n, _)| n.clone()).collect();
    let gdoc = format!(
        " Parameter groupings, computed once per parameter set by `update`: {}.",
        if gnames.is_empty() { "none".to_string() } else { gnames.join(", ") }
    );
    let indices: Vec<Literal> = (0..np).map(lit).collect();
    let np_l = lit(np);
    let g_l = lit(cx.lay.g);
    Ok(quote! {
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
    })
}
