//! Emission of an SSA list as straight-line Rust with `quote!`: no branches, no allocation, no panics,
//! no `std`. All math goes through the runtime's `Scalar` trait, so one emitted function serves `f64`
//! and SIMD lanes.

use std::collections::{HashMap, HashSet};

use super::{EmitError, EmitOptions};
use crate::lower::{Inst, Ssa, Value};
use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::quote;

fn is_keyword(s: &str) -> bool {
    matches!(
        s,
        "as" | "break"
            | "const"
            | "continue"
            | "crate"
            | "else"
            | "enum"
            | "extern"
            | "false"
            | "fn"
            | "for"
            | "if"
            | "impl"
            | "in"
            | "let"
            | "loop"
            | "match"
            | "mod"
            | "move"
            | "mut"
            | "pub"
            | "ref"
            | "return"
            | "self"
            | "Self"
            | "static"
            | "struct"
            | "super"
            | "trait"
            | "true"
            | "type"
            | "unsafe"
            | "use"
            | "where"
            | "while"
            | "async"
            | "await"
            | "dyn"
            | "abstract"
            | "become"
            | "box"
            | "do"
            | "final"
            | "macro"
            | "override"
            | "priv"
            | "typeof"
            | "unsized"
            | "virtual"
            | "yield"
            | "try"
            | "gen"
            | "_"
    )
}

/// The names of the emitted functions' arguments (`p`, `q`, `qd`, `u`, `ud`, `pose`, `guess`, `__x`)
/// and of the results bound after the statements (`qdd`, `values`, `status`): no statement's value
/// takes one. (`t`, the time argument, is the name of the time symbol itself, which nothing else can
/// take.)
const RESERVED_LOCALS: [&str; 11] = ["p", "q", "qd", "u", "ud", "pose", "guess", "__x", "qdd", "values", "status"];

/// A valid identifier for `name`, or an error.
pub fn ident(name: &str) -> Result<Ident, EmitError> {
    let ok = !name.is_empty()
        && name.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !ok || is_keyword(name) {
        return Err(EmitError::BadIdent(name.to_string()));
    }
    Ok(Ident::new(name, Span::call_site()))
}

/// A finite `f64` literal.
pub fn f64_literal(c: f64) -> Result<Literal, EmitError> {
    if !c.is_finite() {
        return Err(EmitError::NonFiniteConstant(format!("{c}")));
    }
    Ok(Literal::f64_suffixed(c))
}

/// The statements that compute `ssa`, given an expression for each input slot. Returns the
/// statements and, for each output, the identifier that holds it. Each input must be a value of the
/// scalar type without side effects (a place such as `t`, `q[0]`, `p.ms`): the first is repeated
/// beside every constant (`Scalar::splat_like`).
pub fn emit_statements(
    ssa: &Ssa,
    inputs: &[TokenStream],
    opts: &EmitOptions,
) -> Result<(TokenStream, Vec<TokenStream>), EmitError> {
    let rt = &opts.runtime;
    let s = &opts.scalar;
    // Value identifiers: user names where given and unique, `t<k>` otherwise. A name the emitted
    // functions use for their arguments and results is taken from the start, so a value named `q` or
    // `p` (a coordinate, a parameter) becomes `q_1`, `p_1` and does not shadow them.
    let mut used: HashSet<String> = RESERVED_LOCALS.iter().map(|s| s.to_string()).collect();
    let mut names: Vec<Ident> = Vec::with_capacity(ssa.insts.len());
    for (k, n) in ssa.names.iter().enumerate() {
        let base = match n {
            Some(n) if ident(n).is_ok() => n.clone(),
            _ => format!("t{k}"),
        };
        let mut name = base.clone();
        let mut j = 1;
        while !used.insert(name.clone()) {
            name = format!("{base}_{j}");
            j += 1;
        }
        names.push(Ident::new(&name, Span::call_site()));
    }
    // Uses of each value, to inline constants and to pair sin/cos of one argument.
    let mut cos_of: HashMap<Value, usize> = HashMap::new();
    let mut sin_of: HashMap<Value, usize> = HashMap::new();
    for (k, inst) in ssa.insts.iter().enumerate() {
        match inst {
            Inst::Sin(a) => {
                sin_of.insert(*a, k);
            }
            Inst::Cos(a) => {
                cos_of.insert(*a, k);
            }
            _ => {}
        }
    }
    // Constants are made beside the first input (`Scalar::splat_like`): for the AVX lane types that
    // spares each constant the CPU check that `splat` makes.
    let anchor = inputs.first();
    let operand = |v: Value| -> Result<TokenStream, EmitError> {
        match ssa.insts[v.index()] {
            Inst::Const(c) => {
                let lit = f64_literal(c)?;
                Ok(match anchor {
                    Some(a) => quote!(#rt::Scalar::splat_like(#a, #lit)),
                    None => quote!(<#s as #rt::Scalar>::splat(#lit)),
                })
            }
            _ => {
                let n = &names[v.index()];
                Ok(quote!(#n))
            }
        }
    };
    let mut body = TokenStream::new();
    for (k, inst) in ssa.insts.iter().enumerate() {
        let lhs = &names[k];
        let rhs = match *inst {
            Inst::Const(_) => continue,
            Inst::Input(i) => inputs[i as usize].clone(),
            Inst::Add(a, b) => {
                let (a, b) = (operand(a)?, operand(b)?);
                quote!(#a + #b)
            }
            Inst::Sub(a, b) => {
                let (a, b) = (operand(a)?, operand(b)?);
                quote!(#a - #b)
            }
            Inst::Mul(a, b) => {
                let (a, b) = (operand(a)?, operand(b)?);
                quote!(#a * #b)
            }
            Inst::Div(a, b) => {
                let (a, b) = (operand(a)?, operand(b)?);
                quote!(#a / #b)
            }
            Inst::Neg(a) => {
                let a = operand(a)?;
                quote!(-#a)
            }
            Inst::Recip(a) => {
                let a = operand(a)?;
                quote!(#rt::Scalar::recip(#a))
            }
            Inst::Sqrt(a) => {
                let a = operand(a)?;
                quote!(#rt::Scalar::sqrt(#a))
            }
            Inst::Sin(a) if cos_of.contains_key(&a) => {
                let c = cos_of[&a];
                if c < k {
                    continue;
                }
                let cn = &names[c];
                let a = operand(a)?;
                body.extend(quote!(let (#lhs, #cn) = #rt::Scalar::sin_cos(#a);));
                continue;
            }
            Inst::Cos(a) if sin_of.contains_key(&a) => {
                let sn = sin_of[&a];
                if sn < k {
                    continue;
                }
                let snn = &names[sn];
                let a = operand(a)?;
                body.extend(quote!(let (#snn, #lhs) = #rt::Scalar::sin_cos(#a);));
                continue;
            }
            Inst::Sin(a) => {
                let a = operand(a)?;
                quote!(#rt::Scalar::sin(#a))
            }
            Inst::Cos(a) => {
                let a = operand(a)?;
                quote!(#rt::Scalar::cos(#a))
            }
            Inst::Tan(a) => {
                let a = operand(a)?;
                quote!(#rt::Scalar::tan(#a))
            }
            Inst::Exp(a) => {
                let a = operand(a)?;
                quote!(#rt::Scalar::exp(#a))
            }
            Inst::Ln(a) => {
                let a = operand(a)?;
                quote!(#rt::Scalar::ln(#a))
            }
            Inst::Atan2(a, b) => {
                let (a, b) = (operand(a)?, operand(b)?);
                quote!(#rt::Scalar::atan2(#a, #b))
            }
            Inst::Powf(a, p) => {
                let a = operand(a)?;
                let p = f64_literal(p)?;
                quote!(#rt::Scalar::powf(#a, #p))
            }
        };
        body.extend(quote!(let #lhs: #s = #rhs;));
    }
    let outs = ssa.outputs.iter().map(|(_, v)| operand(*v)).collect::<Result<Vec<_>, _>>()?;
    Ok((body, outs))
}

/// A function `pub fn name<S: Scalar>(__x: &[S; N]) -> [S; M]` computing `ssa`, with inputs in slot
/// order and outputs in output order. (`__x` cannot clash with a declared name.)
pub fn emit_array_fn(ssa: &Ssa, name: &str, opts: &EmitOptions) -> Result<TokenStream, EmitError> {
    let rt = &opts.runtime;
    let s = &opts.scalar;
    let fname = ident(name)?;
    let n_in = ssa.inputs.len();
    let n_out = ssa.outputs.len();
    let inputs: Vec<TokenStream> = (0..n_in)
        .map(|i| {
            let i = Literal::usize_unsuffixed(i);
            quote!(__x[#i])
        })
        .collect();
    let (body, outs) = emit_statements(ssa, &inputs, opts)?;
    let doc = format!(" Computes {} output(s) from {} input(s): {}.", n_out, n_in, ssa.op_count());
    Ok(quote! {
        #[doc = #doc]
        #[inline]
        #[allow(clippy::all, unused_variables, unused_parens, non_snake_case)]
        pub fn #fname<#s: #rt::Scalar>(__x: &[#s; #n_in]) -> [#s; #n_out] {
            #body
            [#(#outs),*]
        }
    })
}
