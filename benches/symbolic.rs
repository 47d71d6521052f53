//! Benchmarks of the symbolic core: differentiating and lowering an expression of about 10^4 nodes.

use std::hint::black_box;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use mechgen::codegen::lower;
use mechgen::codegen::testing::{SplitMix, random_expr};
use mechgen::codegen::{ExprId, Pool, SymbolId, SymbolKind};

/// A sum of seeded random trees with at least `nodes` distinct nodes.
fn large(nodes: usize) -> (Pool, Vec<SymbolId>, ExprId) {
    let mut pool = Pool::new();
    let vars: Vec<SymbolId> =
        ["x", "y", "z"].iter().map(|n| pool.declare(n, SymbolKind::Coordinate).unwrap()).collect();
    let mut terms = Vec::new();
    let mut seed = 1;
    let mut e = pool.zero();
    while pool.dag_size(e) < nodes {
        let mut rng = SplitMix(seed);
        terms.push(random_expr(&mut pool, &mut rng, &vars, 7));
        e = pool.add(&terms);
        seed += 1;
    }
    (pool, vars, e)
}

fn bench(c: &mut Criterion) {
    let (pool, vars, e) = large(10_000);
    eprintln!("expression: {} nodes", pool.dag_size(e));
    c.bench_function("diff_and_lower_10k_nodes", |b| {
        b.iter_batched(
            || pool.clone(),
            |mut p| {
                let d = p.diff(black_box(e), vars[0]).unwrap();
                let ssa = lower(&p, &vars, &[("f".into(), e), ("df".into(), d)]).unwrap();
                black_box(ssa.insts.len())
            },
            BatchSize::LargeInput,
        )
    });
    c.bench_function("diff_10k_nodes", |b| {
        b.iter_batched(
            || pool.clone(),
            |mut p| black_box(p.diff(black_box(e), vars[0]).unwrap()),
            BatchSize::LargeInput,
        )
    });
    c.bench_function("lower_10k_nodes", |b| {
        b.iter(|| black_box(lower(&pool, &vars, &[("f".into(), black_box(e))]).unwrap().insts.len()))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
