//! The paper model: macro expansion time, and ns per `rhs` call of the generated solver against the
//! hand-derived Eq. (37)/(40) and the interpreter, over one fixed set of 4096 states.

use std::hint::black_box;
use std::str::FromStr;

use criterion::{Criterion, criterion_group, criterion_main};
use mechgen::models::mcpherson_exact as exact;
use mechgen::models::mcpherson_paper as paper;

#[allow(dead_code, clippy::all)]
#[path = "../tests/common/paper_hand.rs"]
mod paper_hand;

const DECLARATION: &str = include_str!("../generated/models/mcpherson_paper.mech");

/// 4096 seeded states with 0.001 <= |zs| <= 0.08 (where the printed formulas are finite).
fn states() -> Vec<[f64; 6]> {
    let mut s = 0x5eed_u64;
    let mut next = move || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..4096)
        .map(|_| {
            let zs = 0.001 + 0.079 * next();
            let sign = if next() < 0.5 { -1.0 } else { 1.0 };
            [
                sign * zs,
                0.16 * next() - 0.08,
                2.0 * next() - 1.0,
                2.0 * next() - 1.0,
                0.1 * next() - 0.05,
                2.0 * next() - 1.0,
            ]
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let tokens = proc_macro2::TokenStream::from_str(DECLARATION).unwrap();
    c.bench_function("paper/macro_expansion", |b| {
        b.iter(|| black_box(mechgen::codegen::expand(black_box(tokens.clone()))))
    });

    let xs = states();
    let p = paper::Params::<f64>::default();
    c.bench_function("paper/rhs_generated_4096", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for s in black_box(&xs) {
                let (qdd, _) = paper::rhs(&p, 0.0, &[s[0], s[1]], &[s[2], s[3]], &[s[4]], &[s[5]]);
                acc += qdd[0] + qdd[1];
            }
            black_box(acc)
        })
    });
    let pe = exact::Params::<f64>::default();
    c.bench_function("exact/rhs_generated_4096", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for s in black_box(&xs) {
                let (qdd, _) = exact::rhs(&pe, 0.0, &[s[0], s[1]], &[s[2], s[3]], &[s[4]], &[s[5]]);
                acc += qdd[0] + qdd[1];
            }
            black_box(acc)
        })
    });
    // Warm start from the pose of a state 0.1 mm of travel away (a previous RK stage).
    let guesses: Vec<[f64; 4]> = xs.iter().map(|s| exact::solve_pose(&pe, &[s[0] + 5e-5, s[1] - 1e-4])).collect();
    c.bench_function("exact/rhs_warm_4096", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for (s, g) in black_box(&xs).iter().zip(&guesses) {
                let mut pose = *g;
                let (qdd, _) = exact::rhs_warm(&pe, 0.0, &[s[0], s[1]], &[s[2], s[3]], &[s[4]], &[s[5]], &mut pose);
                acc += qdd[0] + qdd[1];
            }
            black_box(acc)
        })
    });
    c.bench_function("exact/step_rk4_4096", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for s in black_box(&xs) {
                let mut x = exact::State { q: [s[0], s[1]], qd: [s[2], s[3]] };
                let u = exact::Input { u: [s[4]], ud: [s[5]] };
                let _ = exact::step_rk4(&pe, 0.0, 1e-3, &mut x, &u, &u, &u);
                acc += x.q[0] + x.qd[1];
            }
            black_box(acc)
        })
    });
    c.bench_function("paper/step_rk4_4096", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for s in black_box(&xs) {
                let mut x = paper::State { q: [s[0], s[1]], qd: [s[2], s[3]] };
                let u = paper::Input { u: [s[4]], ud: [s[5]] };
                let _ = paper::step_rk4(&p, 0.0, 1e-3, &mut x, &u, &u, &u);
                acc += x.q[0] + x.qd[1];
            }
            black_box(acc)
        })
    });
    let hp = paper_hand::PaperParams::default();
    c.bench_function("paper/rhs_hand_derived_4096", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for s in black_box(&xs) {
                let qdd = paper_hand::accelerations(&hp, s[0], s[1], s[2], s[3], s[4], s[5]);
                acc += qdd[0] + qdd[1];
            }
            black_box(acc)
        })
    });
    let compiled = mechgen::codegen::compile_file(DECLARATION, "paper").unwrap();
    let params: Vec<f64> = compiled.mechanism.params.iter().map(|p| p.default).collect();
    let g = compiled.groupings_of(&params);
    let rhs = compiled.function(&["acc:", "pivot:"]);
    c.bench_function("paper/rhs_interpreted_4096", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            let mut x = vec![0.0; rhs.inputs.len().max(7 + g.len())];
            for s in black_box(&xs) {
                x[1..7].copy_from_slice(s);
                x[7..7 + g.len()].copy_from_slice(&g);
                let out = rhs.eval(&x);
                acc += out[0] + out[1];
            }
            black_box(acc)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
