//! profiling scratch
use mechgen_codegen::lower::lower;
use mechgen_codegen::testing::{SplitMix, random_expr};
use mechgen_codegen::*;
fn main() {
    let mut pool = Pool::new();
    let vars: Vec<SymbolId> =
        ["x", "y", "z"].iter().map(|n| pool.declare(n, SymbolKind::Coordinate).unwrap()).collect();
    let mut terms = Vec::new();
    let mut seed = 1;
    let mut e = pool.zero();
    while pool.dag_size(e) < 10000 {
        let mut rng = SplitMix(seed);
        terms.push(random_expr(&mut pool, &mut rng, &vars, 7));
        e = pool.add(&terms);
        seed += 1;
    }
    let t = std::time::Instant::now();
    for _ in 0..20 {
        let mut p = pool.clone();
        let d = p.diff(e, vars[0]).unwrap();
        let t1 = std::time::Instant::now();
        let ssa = lower(&p, &vars, &[("f".into(), e), ("df".into(), d)]).unwrap();
        std::hint::black_box(ssa.insts.len());
        eprintln!("lower {:?}", t1.elapsed());
    }
    eprintln!("{:?} per iteration", t.elapsed() / 20);
}
