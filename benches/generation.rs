//! Generation time against the size of a declaration, for the two families of
//! `mechgen::codegen::testing::families`: the ring of N masses and springs (sparse: a constant,
//! diagonal mass matrix) and the N-link pendulum in absolute angles (dense), each from its text to
//! the pretty-printed solver module (`generate_file`, what `mechgen generate` does).
//!
//! `MECHGEN_WRITE_DECLARATIONS=DIR cargo bench --bench generation` writes the declarations
//! (`ringN.mech`, `pendulumN.mech`) to `DIR` and exits instead, so that `benches/generation.sh` can
//! measure `mechgen generate` on them, peak memory included.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group};
use mechgen::codegen::generate_file;
use mechgen::codegen::testing::families::{pendulum, ring};

/// The sizes of the rings and of the pendulums.
const RINGS: [usize; 6] = [10, 25, 50, 100, 200, 400];
const PENDULUMS: [usize; 10] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10];

fn generate(text: &str) -> usize {
    generate_file(text, "bench.mech", "mechgen generate", "mechgen::runtime").expect("the family generates").len()
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("generation_ring");
    group.sample_size(10).measurement_time(Duration::from_secs(3));
    for n in RINGS {
        let text = ring(n);
        group.bench_with_input(BenchmarkId::from_parameter(n), &text, |b, text| b.iter(|| generate(black_box(text))));
    }
    group.finish();
    let mut group = c.benchmark_group("generation_pendulum");
    group.sample_size(10).measurement_time(Duration::from_secs(3));
    for n in PENDULUMS {
        let text = pendulum(n);
        group.bench_with_input(BenchmarkId::from_parameter(n), &text, |b, text| b.iter(|| generate(black_box(text))));
    }
    group.finish();
}

criterion_group!(benches, bench);

fn main() {
    if let Some(dir) = std::env::var_os("MECHGEN_WRITE_DECLARATIONS") {
        let dir = std::path::PathBuf::from(dir);
        std::fs::create_dir_all(&dir).expect("the directory for the declarations");
        for n in RINGS {
            std::fs::write(dir.join(format!("ring{n}.mech")), ring(n)).expect("a declaration written");
        }
        for n in PENDULUMS {
            std::fs::write(dir.join(format!("pendulum{n}.mech")), pendulum(n)).expect("a declaration written");
        }
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
