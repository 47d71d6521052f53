//! Emits seeded random expressions and their derivatives as Rust functions into `OUT_DIR`, so the
//! tests can compare the compiled code with the interpreter.

use mechgen_codegen::testing::{SplitMix, random_expr};
use mechgen_codegen::{EmitOptions, emit_array_fn, lower};
use mechgen_codegen::{Pool, SymbolKind};
use quote::{format_ident, quote};

/// Number of random functions; keep in step with `tests/emitted.rs`.
const COUNT: u64 = 120;
/// Seed of the first function; function `k` uses `SEED + k`.
const SEED: u64 = 0x6d65_6368_6765_6e00;

fn main() {
    println!("cargo::rerun-if-changed=build.rs");
    let mut pool = Pool::new();
    let vars: Vec<_> = ["x", "y", "z"].iter().map(|n| pool.declare(n, SymbolKind::Coordinate).unwrap()).collect();
    let opts = EmitOptions::default();
    let mut items = proc_macro2::TokenStream::new();
    let mut names = Vec::new();
    for k in 0..COUNT {
        let mut rng = SplitMix(SEED + k);
        let e = random_expr(&mut pool, &mut rng, &vars, 5);
        let d = pool.diff(e, vars[0]).unwrap();
        let ssa = lower(&pool, &vars, &[("f".into(), e), ("df".into(), d)]).unwrap();
        let name = format!("f{k}");
        items.extend(emit_array_fn(&ssa, &name, &opts).unwrap());
        names.push(format_ident!("{}", name));
    }
    let n = COUNT as usize;
    items.extend(quote! {
        /// Every emitted function, instantiated for `f64`.
        pub const FUNCTIONS: [fn(&[f64; 3]) -> [f64; 2]; #n] = [#(#names::<f64>),*];
        /// Every emitted function, instantiated for four SIMD lanes.
        pub const FUNCTIONS_X4: [fn(&[::wide::f64x4; 3]) -> [::wide::f64x4; 2]; #n] = [#(#names::<::wide::f64x4>),*];
    });
    let file: syn::File = syn::parse2(items).unwrap();
    let text = prettyplease::unparse(&file);
    let out = std::path::Path::new(&std::env::var("OUT_DIR").unwrap()).join("emitted.rs");
    std::fs::write(out, text).unwrap();
}
