//! scratch
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let t0 = std::time::Instant::now();
    let c = match mechgen_codegen::compile_file(&text, &path) {
        Ok(c) => c,
        Err(es) => {
            for e in es {
                eprintln!("{e}");
            }
            return;
        }
    };
    eprintln!("compiled in {:?}", t0.elapsed());
    println!("{}", c.summary());
    let params: Vec<f64> = c.mechanism.params.iter().map(|p| p.default).collect();
    let g = c.groupings_of(&params);
    let csv = std::fs::read_to_string("tests/data/reference_states.csv").unwrap();
    for line in csv.lines().skip(1).filter(|l| l.starts_with("mcpherson-paper")) {
        let v: Vec<f64> = line.split(',').skip(1).map(|x| x.parse().unwrap()).collect();
        let out = c.eval(&g, 0.0, &v[0..2], &v[2..4], &v[4..5], &v[5..6]);
        let get = |n: &str| out.iter().find(|(k, _)| k == n).map(|x| x.1).unwrap_or(f64::NAN);
        println!(
            "acc {:e} {:e} (ref {:e} {:e}) yc {} beta {} theta {} l {} ytl {}",
            get("acc:zs"),
            get("acc:zu"),
            v[6],
            v[7],
            get("out:yc") - v[8],
            get("out:beta") - v[9],
            get("out:theta") - v[10],
            get("out:l") - v[11],
            get("out:ytl") - v[12]
        );
    }
}
