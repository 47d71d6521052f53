//! `mechgen modes` and the linear analysis behind it: the linear quarter car's modes are the roots of
//! its closed-form characteristic polynomial (and its undamped frequencies the closed-form ones); the
//! nonlinear models' modes are the eigenvalues of a state matrix built from central differences of
//! their accelerations at the equilibrium (no exact Jacobian involved); the equilibrium is one; the
//! command's table, JSON and errors.

use std::process::Command;

use mechgen::analysis::{self, Linear};
use mechgen::registry::{self, DynModel};
use mechgen::runtime::models::QuarterCar;
use nalgebra::{Complex, DMatrix};

/// The characteristic polynomial of the linear quarter car, `det(s² M + s C + K)`, highest power first.
fn characteristic(ms: f64, mu: f64, ks: f64, cs: f64, kt: f64, ct: f64) -> [f64; 5] {
    [ms * mu, ms * (cs + ct) + mu * cs, ms * (ks + kt) + mu * ks + cs * ct, cs * kt + ks * ct, ks * kt]
}

fn modes_of(model: &dyn DynModel, u: &[f64]) -> (analysis::Equilibrium, Linear) {
    let n = model.info().coordinates.len();
    let eq = analysis::equilibrium(model, u, &vec![0.0; n]).expect("an equilibrium");
    let lin = analysis::linearise(model, &eq).expect("a linearisation");
    (eq, lin)
}

#[test]
fn the_linear_quarter_car_modes_are_the_roots_of_its_characteristic_polynomial() {
    // The defaults (no tyre damping) and a set with tyre damping and other values.
    let sets: [[f64; 6]; 3] = [
        [439.4, 42.3, 38404.0, 3593.4, 310000.0, 0.0],
        [300.0, 55.0, 25000.0, 1500.0, 250000.0, 400.0],
        [500.0, 30.0, 60000.0, 9000.0, 400000.0, 2000.0],
    ];
    for set in sets {
        let mut model = registry::find("quarter-car-linear").unwrap();
        for (name, v) in ["ms", "mu", "ks", "cs", "kt", "ct"].iter().zip(set) {
            model.set_param(name, v).unwrap();
        }
        let (eq, lin) = modes_of(model.as_ref(), &[0.0]);
        assert_eq!(eq.q, vec![0.0, 0.0]);
        let p = characteristic(set[0], set[1], set[2], set[3], set[4], set[5]);
        let eig = lin.eigenvalues().unwrap();
        assert_eq!(eig.len(), 4);
        for s in &eig {
            // |p(s)| relative to the sum of the terms' sizes.
            let (mut value, mut size) = (Complex::new(0.0, 0.0), 0.0);
            for (k, c) in p.iter().enumerate() {
                let power = s.powi(4 - k as i32);
                value += power * *c;
                size += (power * *c).norm();
            }
            assert!(value.norm() <= 1e-12 * size, "p({s}) = {value} for {set:?}");
        }
        // Vieta: the product of the roots is ks kt / (ms mu), their sum -(s^3 coefficient) / (ms mu).
        let product = eig.iter().fold(Complex::new(1.0, 0.0), |a, b| a * b);
        let sum: Complex<f64> = eig.iter().sum();
        assert!((product.re - p[4] / p[0]).abs() <= 1e-9 * (p[4] / p[0]), "{product} for {set:?}");
        assert!((sum.re + p[1] / p[0]).abs() <= 1e-9 * (p[1] / p[0]).abs(), "{sum} for {set:?}");
        // One mode per complex pair and per real root; frequencies and damping follow from the
        // eigenvalues. The third set damps the wheel past critical: two real roots, two modes.
        let modes = lin.modes().unwrap();
        let reals = eig.iter().filter(|s| s.im == 0.0).count();
        assert_eq!(modes.len(), (4 - reals) / 2 + reals, "{eig:?}");
        for m in &modes {
            let wn = m.natural_frequency_hz() * 2.0 * std::f64::consts::PI;
            assert!((m.eigenvalue.re + m.damping_ratio() * wn).abs() <= 1e-9 * wn);
            assert_eq!(m.oscillatory, m.damping_ratio() < 1.0, "{m:?}");
        }
        assert_eq!(modes[0].dominant(), 0, "the slow mode is the body's");
        assert_eq!(modes.last().unwrap().dominant(), 1, "the fast mode is the wheel's");
        assert_eq!(reals, if set[3] == 9000.0 { 2 } else { 0 });
    }
}

#[test]
fn undamped_modes_match_the_closed_form_frequencies_and_shapes() {
    let mut model = registry::find("quarter-car-linear").unwrap();
    model.set_param("cs", 0.0).unwrap();
    let (_, lin) = modes_of(model.as_ref(), &[0.0]);
    let modes = lin.modes().unwrap();
    let closed = QuarterCar::<f64> { cs: 0.0, ..QuarterCar::default() }.undamped_modes();
    for (m, (omega, shape)) in modes.iter().zip(closed) {
        assert!((m.natural_frequency_hz() * 2.0 * std::f64::consts::PI - omega).abs() <= 1e-9 * omega);
        assert!(m.damping_ratio().abs() <= 1e-9);
        // The same shape up to scale: the ratio zu/zs (or zs/zu), real.
        let ours = m.shape[1] / m.shape[0];
        assert!((ours.re - shape[1] / shape[0]).abs() <= 1e-8 * (shape[1] / shape[0]).abs(), "{ours} vs {shape:?}");
        assert!(ours.im.abs() <= 1e-8 * ours.norm());
    }
}

/// The state matrix from central differences of the accelerations (step `h`), extrapolated once.
fn difference_state_matrix(model: &dyn DynModel, q: &[f64], u: &[f64]) -> DMatrix<f64> {
    let n = q.len();
    let mut x = q.to_vec();
    x.extend(vec![0.0; n]);
    let acc = |x: &[f64]| {
        let mut a = vec![0.0; n];
        assert!(model.accelerations(0.0, &x[..n], &x[n..], u, &vec![0.0; u.len()], &mut a).is_ok());
        a
    };
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
    }
    for j in 0..2 * n {
        let d = |h: f64| {
            let (mut p, mut m) = (x.clone(), x.clone());
            p[j] += h;
            m[j] -= h;
            acc(&p).iter().zip(acc(&m)).map(|(a, b)| (a - b) / (2.0 * h)).collect::<Vec<_>>()
        };
        let (d1, d2) = (d(1e-4), d(5e-5));
        for i in 0..n {
            a[(n + i, j)] = (4.0 * d2[i] - d1[i]) / 3.0;
        }
    }
    a
}

#[test]
fn nonlinear_models_modes_match_the_eigenvalues_of_a_difference_jacobian() {
    for name in ["mcpherson-exact", "mcpherson-paper", "mcpherson-variant", "double-wishbone"] {
        for zr in [0.0, 0.03, -0.04] {
            let model = registry::find(name).unwrap();
            let (eq, lin) = modes_of(model.as_ref(), &[zr]);
            // An equilibrium: at rest there, the accelerations vanish.
            let mut a = vec![0.0; 2];
            assert!(model.accelerations(0.0, &eq.q, &[0.0, 0.0], &[zr], &[0.0], &mut a).is_ok());
            assert!(a.iter().all(|a| a.abs() < 1e-8), "{name} at zr = {zr}: {a:?} at {:?}", eq.q);
            let fd = difference_state_matrix(model.as_ref(), &eq.q, &[zr]);
            let mut theirs: Vec<Complex<f64>> = fd.complex_eigenvalues().iter().copied().collect();
            let mut ours = lin.eigenvalues().unwrap();
            let key = |c: &Complex<f64>| (c.norm() * 1e6).round() as i64 * 10 + i64::from(c.im > 0.0);
            theirs.sort_by_key(key);
            ours.sort_by_key(key);
            for (a, b) in ours.iter().zip(&theirs) {
                assert!((a - b).norm() <= 1e-6 * a.norm(), "{name} at zr = {zr}: {a} vs {b} by differences");
            }
        }
    }
}

fn mechgen(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mechgen")).args(args).output().unwrap()
}

#[test]
fn the_modes_command_prints_a_table_and_json() {
    let o = mechgen(&["modes", "--model", "quarter-car-linear"]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[0].starts_with("quarter-car-linear with zr = 0 m: static equilibrium zs = 0 m, zu = 0 m"), "{text}");
    assert!(lines[1].starts_with("mode  dominant  natural [Hz]  damping ratio"), "{text}");
    assert_eq!(lines.len(), 4, "{text}");
    // The body mode's frequency, from the closed form of the linear quarter car's polynomial.
    let model = registry::find("quarter-car-linear").unwrap();
    let (_, lin) = modes_of(model.as_ref(), &[0.0]);
    let body = lin.modes().unwrap()[0].natural_frequency_hz();
    assert!(lines[2].contains(&format!("{body:.4}")), "{text}");

    let o = mechgen(&["modes", "--model", "mcpherson-exact", "--json", "--at", "zr=0.02", "--param", "ks=30000"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["model"], "mcpherson-exact");
    assert_eq!(v["inputs"]["zr"], 0.02);
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 2);
    let mut model = registry::find("mcpherson-exact").unwrap();
    model.set_param("ks", 30000.0).unwrap();
    let (eq, lin) = modes_of(model.as_ref(), &[0.02]);
    assert_eq!(v["equilibrium"]["zs"].as_f64().unwrap(), eq.q[0]);
    for (j, m) in modes.iter().zip(lin.modes().unwrap()) {
        assert_eq!(j["natural_frequency_hz"].as_f64().unwrap(), m.natural_frequency_hz());
        assert_eq!(j["damping_ratio"].as_f64().unwrap(), m.damping_ratio());
        assert!(j["shape"]["zs"]["amplitude"].as_f64().unwrap() <= 1.0);
    }
}

#[test]
fn bad_modes_arguments_are_one_line_errors_with_status_2() {
    for (args, needle) in [
        (&["modes", "--model", "nope"][..], "unknown model"),
        (&["modes", "--model", "mcpherson-exact", "--at", "zq=1"][..], "has no input `zq` (inputs: zr)"),
        (&["modes", "--model", "mcpherson-exact", "--at", "zr"][..], "is not of the form input=value"),
        (&["modes", "--model", "mcpherson-exact", "--at", "zr=x"][..], "`x` is not a number"),
        (&["modes", "--model", "mcpherson-exact", "--at", "zr=inf"][..], "must be finite"),
        (&["modes", "--model", "mcpherson-exact", "--at", "zr=0,zr=1"][..], "given twice"),
        (&["modes", "--model", "mcpherson-exact", "--param", "ms=-1"][..], "ms"),
    ] {
        let o = mechgen(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: `{needle}` not in {err}");
    }
}

#[test]
fn the_equilibrium_follows_a_raised_road_and_a_missing_one_is_reported() {
    // No gravity in the shipped models: a road held at zr lifts body and wheel together (the
    // geometry only sees zu - zs, the tyre zu - zr).
    for name in ["quarter-car-linear", "mcpherson-exact", "double-wishbone"] {
        let model = registry::find(name).unwrap();
        let (eq, _) = modes_of(model.as_ref(), &[0.05]);
        assert!(eq.q.iter().all(|q| (q - 0.05).abs() < 1e-12), "{name}: {:?}", eq.q);
    }
    // Without a suspension spring the body floats: no isolated equilibrium, exit status 1.
    let o = mechgen(&["modes", "--model", "quarter-car-linear", "--param", "ks=0"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("no static equilibrium found") && err.contains("zs = "), "{err}");
}
