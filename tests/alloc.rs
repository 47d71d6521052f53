//! No heap allocation per step: a counting global allocator shows that a Monte-Carlo batch and the
//! single-run `simulate` driver allocate exactly as often for a 2 s run as for a 4 s run (setup
//! allocates, steps do not).
//!
//! The allocator counts the allocations of each thread, and the runs are on the test's thread: a
//! batch with one thread runs on its caller's thread (no pool), so nothing else in the process (the
//! harness, other threads) can change a count.

// A global allocator is an `unsafe impl GlobalAlloc`, which the workspace's `unsafe_code = "deny"`
// forbids; this test file allows it for the one impl below, which only counts and forwards to the
// system allocator.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use mechgen::models::mcpherson_paper;
use mechgen_runtime::batch::{self, BatchOptions, Distribution, Iso8608Roads, MetricSet, Variation};
use mechgen_runtime::road::{Iso8608, Iso8608Class, Iso8608Options};
use mechgen_runtime::{Method, SimOptions, simulate};
use wide::f64x4;

struct Counting;

thread_local! {
    /// Allocations made by this thread (a `const` thread-local: reading it does not allocate).
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    // `try_with`: during thread teardown the counter may be gone; those allocations are not ours.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every method forwards its arguments unchanged to `System`, which upholds the contract.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: forwarded as received.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: forwarded as received.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: forwarded as received.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded as received.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations(f: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

#[test]
fn steps_allocate_nothing_in_batches_and_in_the_simulate_driver() {
    // The simulate driver with RK4, recording every step.
    let car = mcpherson_paper::Params::<f64>::default();
    let mut options = Iso8608Options::new(Iso8608Class::C, 20.0);
    options.seed = 3;
    let road = [Iso8608::new(options).unwrap()];
    let run_of = |t_end: f64, method: Method| {
        let o = SimOptions { t_end, method, output_interval: 1e-3, ..SimOptions::default() };
        allocations(|| drop(simulate(&car, &road, &[0.0; 4], &o).unwrap()))
    };
    for method in [Method::Rk4 { dt: 1e-3 }, Method::Euler { dt: 1e-4 }] {
        run_of(0.5, method);
        let (short, long) = (run_of(2.0, method), run_of(4.0, method));
        assert_eq!(short, long, "{method:?}: a 4 s run allocated {long} times, a 2 s run {short} times");
    }

    // A batch of the paper model in four lanes, every metric, each sample on its own ISO 8608 road,
    // with one sample that fails at the start (a negative sprung mass), so the failure path is
    // exercised too.
    let ms = mcpherson_paper::INFO.param_index("ms").unwrap();
    let vary = [Variation { param: ms, distribution: Distribution::Uniform { lo: 400.0, hi: 480.0 } }];
    let params = |i: usize, v: &mut [f64]| {
        Variation::apply(&vary, 1, i, v);
        if i == 5 {
            v[ms] = -1.0;
        }
    };
    let roads = Iso8608Roads { options: Iso8608Options::new(Iso8608Class::C, 20.0), seed: 1 };
    let model = mcpherson_paper::Params::<f64x4>::default();
    let batch_of = |t_end: f64| {
        let o = BatchOptions {
            samples: 10,
            t_end,
            dt: 1e-3,
            metrics: MetricSet::ALL,
            threads: 1,
            chunk: 8,
            ..BatchOptions::default()
        };
        allocations(|| {
            let out = batch::run(&model, &params, &roads, &o, None).unwrap();
            assert_eq!((out.failure_count(), out.threads), (1, 1));
            drop(out);
        })
    };
    // The first run also pays for lazily initialised process state.
    batch_of(0.5);
    let (short, long) = (batch_of(2.0), batch_of(4.0));
    assert!(short > 0);
    assert_eq!(short, long, "a 4 s batch allocated {long} times, a 2 s batch {short} times");
}
