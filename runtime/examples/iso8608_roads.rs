//! Synthesises ISO 8608 roads and evaluates them, for instruction counts of the synthesis and of
//! `Road::eval` under callgrind (run twice with different counts and take the difference, so that
//! the start-up and the first road's FFT plan cancel):
//!
//! ```text
//! cargo build --release -p mechgen-runtime --example iso8608_roads
//! valgrind --tool=callgrind target/release/examples/iso8608_roads 20 0
//! valgrind --tool=callgrind target/release/examples/iso8608_roads 40 0
//! ```
//!
//! The arguments are the number of roads (200 m of class C at 20 m/s, as a 10 s Monte-Carlo sample
//! makes them, one seed each) and the number of `eval` calls on the last one (1 ms apart, wrapping
//! every 10 s).

use std::hint::black_box;

use mechgen_runtime::road::{Iso8608, Iso8608Class, Iso8608Options, Road};

fn main() {
    let mut args = std::env::args().skip(1).map(|a| a.parse::<usize>());
    let (Some(Ok(roads)), Some(Ok(evals)), None) = (args.next(), args.next(), args.next()) else {
        eprintln!("usage: iso8608_roads <roads> <evals>");
        std::process::exit(2);
    };
    let mut last = None;
    for seed in 0..roads as u64 {
        let options = Iso8608Options { seed, ..Iso8608Options::new(Iso8608Class::C, 20.0) };
        match Iso8608::new(options) {
            Ok(road) => last = Some(black_box(road)),
            Err(e) => {
                eprintln!("error: {e}");
                std::process::exit(2);
            }
        }
    }
    let Some(road) = last else { return };
    let mut sum = 0.0;
    for i in 0..evals {
        let t = black_box((i % 10_000) as f64 * 1e-3);
        let (z, dz) = road.eval(t);
        sum += z + dz;
    }
    println!("{sum}");
}
