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
    /// `q[i]`.
    pub qi: Vec<TokenStream>,
    /// The parameters' field names.
    pub pnames: Vec<Ident>,
    /// Whether the model is small enough for the batch engine's AVX loops to inline its whole step
    /// (see [`FUSE_LIMIT`]).
    pub fused: bool,
    /// The inline attribute of the functions on the step's path: `#[inline(always)]` for a fused
    /// model, `#[inline]` otherwise.
    pub hot_inline: TokenStream,
}

/// The most operations (`rhs`, counted as [`Ssa::op_count`] does) of a model whose step the batch
/// engine inlines whole into its AVX2 and AVX-512 time loops. A model without a pose solve and at most
/// this many operations is "fused": its step's functions are always inlined, so that a loop compiled
/// for wider registers compiles the model for them too. A larger model keeps its functions out of line:
/// inlined four times into one loop, the McPherson model with the exact kinematics (about 300
/// operations and a pose solve) took rustc 9 minutes for one instance and overflowed its stack for
/// the sixteen a registry has, where compiled as a function of its own it takes seconds. Its AVX
/// loops call each evaluation compiled once more for AVX2 instead, through always-inlined twins of
/// `rhs` and `outputs` (`rhs_inline`, `outputs_inline`: the same statements) that the runtime's
/// `batch::kernel` inlines into a function of its own.
pub const FUSE_LIMIT: usize = 300;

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
        let ops = functions::rhs_list(c).op_count();
        let fused = c.pose.is_none() && ops.add + ops.mul + ops.div + ops.sqrt + ops.trig + ops.other <= FUSE_LIMIT;
        let hot_inline = if fused { quote!(#[inline(always)]) } else { quote!(#[inline]) };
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
            pnames,
            fused,
            hot_inline,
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

/// A unit as declared, else as inferred from its dimension (empty where it stays undetermined).
fn shown(declared: &str, inferred: Option<crate::mechanics::Dim>) -> String {
    if declared.is_empty() { inferred.map_or_else(String::new, |d| d.to_string()) } else { declared.to_string() }
}

/// The units of the outputs, as `OUTPUT_UNITS` gives them.
pub(super) fn output_units(c: &Compiled) -> Vec<String> {
    c.mechanism.outputs.iter().zip(&c.derivation.dimensions.outputs).map(|(o, &d)| shown(&o.unit, d)).collect()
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
    let dims = &c.derivation.dimensions;
    let output_units = output_units(c);
    let coordinate_units: Vec<String> = dims.coordinates.iter().map(|&d| shown("", d)).collect();
    let input_units: Vec<String> = dims.inputs.iter().map(|&d| shown("", d)).collect();
    let dep_names: Vec<String> = c.derivation.dependents.iter().map(|&(d, _)| pool.symbol(d).name.clone()).collect();
    let defaults: Vec<Literal> = m.params.iter().map(|p| f64_literal(p.default)).collect::<Result<_, _>>()?;
    let bound = |v: f64| -> Result<TokenStream, EmitError> {
        Ok(match v {
            f64::INFINITY => quote!(f64::INFINITY),
            f64::NEG_INFINITY => quote!(f64::NEG_INFINITY),
            v => {
                let l = f64_literal(v)?;
                quote!(#l)
            }
        })
    };
    let mut pinfo: Vec<TokenStream> = Vec::with_capacity(m.params.len());
    for (p, d) in m.params.iter().zip(&defaults) {
        let (name, unit, doc) = (&p.name, &p.unit, &p.doc);
        let (lo, hi, open) = (bound(p.range.lo)?, bound(p.range.hi)?, p.range.open);
        pinfo.push(quote!(#rt::ParamInfo {
            name: #name, unit: #unit, doc: #doc, default: #d,
            range: #rt::ParamRange { lo: #lo, hi: #hi, lo_open: #open, hi_open: #open },
        }));
    }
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
        /// Units of the generalized coordinates (declared or inferred; empty where undetermined).
        pub const COORDINATE_UNITS: [&str; #n_l] = [#(#coordinate_units),*];
        /// Names of the inputs.
        pub const INPUT_NAMES: [&str; #nu_l] = [#(#input_names),*];
        /// Units of the inputs (declared or inferred; empty where undetermined).
        pub const INPUT_UNITS: [&str; #nu_l] = [#(#input_units),*];
        /// Names of the outputs.
        pub const OUTPUT_NAMES: [&str; #nout_l] = [#(#output_names),*];
        /// Units of the outputs (declared or inferred; empty where undetermined).
        pub const OUTPUT_UNITS: [&str; #nout_l] = [#(#output_units),*];
        /// Names of the dependent coordinates.
        pub const DEPENDENT_NAMES: [&str; #ndep_l] = [#(#dep_names),*];
        /// The parameters.
        pub const PARAMETERS: [#rt::ParamInfo; #np_l] = [#(#pinfo),*];
        /// What the runtime needs to know.
        pub const INFO: #rt::ModelInfo = #rt::ModelInfo {
            name: NAME,
            coordinates: &COORDINATE_NAMES,
            coordinate_units: &COORDINATE_UNITS,
            inputs: &INPUT_NAMES,
            input_units: &INPUT_UNITS,
            outputs: &OUTPUT_NAMES,
            output_units: &OUTPUT_UNITS,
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
    // The private method that recomputes the groupings is `update`, unless an accessor takes the name.
    let taken = |n: &str| pnames.iter().chain(&setters).chain(&withs).any(|i| i == n);
    let update = if taken("update") { format_ident!("__update") } else { format_ident!("update") };
    let defaults: Vec<Literal> = m.params.iter().map(|p| f64_literal(p.default)).collect::<Result<_, _>>()?;
    let pdocs: Vec<String> = m
        .params
        .iter()
        .map(|p| {
            let doc = if p.doc.is_empty() { p.name.as_str() } else { p.doc.trim_end_matches('.') };
            let unit = if p.unit.is_empty() { String::new() } else { format!(", in `{}`", p.unit) };
            format!(" {doc}{unit} (default {}).", p.default)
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
                p.#update();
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
                pub fn #setters(&mut self, value: #s) { self.#pnames = value; self.#update(); }
                /// The parameter set with this parameter changed.
                pub fn #withs(mut self, value: #s) -> Self { self.#setters(value); self }
            )*
            fn #update(&mut self) {
                #g_body
                self.groupings = [#(#g_outs),*];
            }
        }
    })
}
