//! Throughput of the batch driver (`mechgen_runtime::batch`): the same study in 1, 4 and 8 SIMD lanes
//! on one thread, and on one thread against all threads. A study is 32 or 64 samples of a McPherson
//! model, each with its own spring rate and its own ISO 8608 class C road at 20 m/s, 10 s at
//! dt = 1 ms, with every metric of the Monte-Carlo command (the road synthesis included); and the
//! synthesis of one such road alone.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use mechgen::models::mcpherson_exact as exact;
use mechgen::models::mcpherson_paper as paper;
use mechgen_runtime::batch::{self, BatchOptions, Iso8608Roads, MetricSet};
use mechgen_runtime::road::{Iso8608Class, Iso8608Options};
use mechgen_runtime::{Model, Scalar};
use wide::{f64x4, f64x8};

const SEED: u64 = 2012;

fn roads() -> Iso8608Roads {
    Iso8608Roads { options: Iso8608Options::new(Iso8608Class::C, 20.0), seed: SEED }
}

/// Steps per sample: 10 s at 1 ms, long enough that the per-sample road synthesis is a small part.
const STEPS: usize = 10_000;

fn options(samples: usize, threads: usize) -> BatchOptions {
    BatchOptions { samples, t_end: 10.0, dt: 1e-3, metrics: MetricSet::ALL, threads, ..BatchOptions::default() }
}

/// Sample `i` gets a spring rate spread over +-10 % (a deterministic sweep, so every run is the same).
fn vary(i: usize, values: &mut [f64]) {
    values[2] *= 0.9 + 0.2 * ((i * 37) % 101) as f64 / 100.0;
}

fn study<S, M>(model: &M, samples: usize, threads: usize) -> usize
where
    S: Scalar + Send + Sync,
    M: Model<S> + Clone + Sync,
{
    let options = BatchOptions { chunk: 16, ..options(samples, threads) };
    let out = batch::run(model, &vary, &roads(), &options, None).expect("the study runs");
    assert_eq!(out.failure_count(), 0);
    out.samples.len()
}

/// One group: the same study in 1, 4 and 8 lanes on one thread, for the model module `$m`.
macro_rules! lane_group {
    ($c:expr, $name:literal, $m:ident, $samples:expr) => {{
        let mut g = $c.benchmark_group($name);
        g.sample_size(10);
        g.throughput(Throughput::Elements(($samples * STEPS) as u64)); // sample-steps
        g.bench_function(BenchmarkId::from_parameter(1), |b| {
            b.iter(|| black_box(study(&$m::Params::<f64>::default(), $samples, 1)))
        });
        g.bench_function(BenchmarkId::from_parameter(4), |b| {
            b.iter(|| black_box(study(&$m::Params::<f64x4>::default(), $samples, 1)))
        });
        g.bench_function(BenchmarkId::from_parameter(8), |b| {
            b.iter(|| black_box(study(&$m::Params::<f64x8>::default(), $samples, 1)))
        });
        g.finish();
    }};
}

fn lanes(c: &mut Criterion) {
    lane_group!(c, "batch_lanes_exact", exact, 32);
    lane_group!(c, "batch_lanes_paper", paper, 64);
}

fn threads(c: &mut Criterion) {
    // 128 samples in chunks of 16: eight work items, so two threads have four each.
    let samples = 128;
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut g = c.benchmark_group("montecarlo_threads_exact_f64x4");
    g.sample_size(10);
    g.throughput(Throughput::Elements((samples * STEPS) as u64));
    for t in [1, all] {
        g.bench_function(BenchmarkId::from_parameter(t), |b| {
            b.iter(|| black_box(study(&exact::Params::<f64x4>::default(), samples, t)))
        });
    }
    g.finish();
}

/// The cold path of every Monte-Carlo sample: synthesising its ISO 8608 road (class C at 20 m/s, the
/// 200 m a 10 s sample needs, as `montecarlo` makes it).
fn road_synthesis(c: &mut Criterion) {
    let mut g = c.benchmark_group("iso8608_synthesis_200m");
    let mut seed = 0u64;
    g.bench_function("class_c", |b| {
        b.iter(|| {
            seed += 1;
            let options = Iso8608Options { seed, ..Iso8608Options::new(Iso8608Class::C, 20.0) };
            black_box(mechgen_runtime::road::Iso8608::new(options).expect("the road"))
        })
    });
    g.finish();
}

criterion_group!(benches, lanes, threads, road_synthesis);
criterion_main!(benches);
