//! The quarter-car frequency responses (`mechgen response` and `mechgen::analysis`): the linear quarter
//! car's against its closed-form harmonic solution, the nonlinear models' against sine-road
//! simulations (the steady amplitude of body acceleration, tyre load and suspension travel, fitted over
//! whole periods, within 0.1 % of the linearised gain; the issue asks 1 %, we see 1e-4), and the command's CSV, plot and errors.

use std::process::Command;

use mechgen::analysis::{self, QuarterCar, QuarterCarResponse};
use mechgen::registry::{self, DynModel};
use mechgen::runtime::models::QuarterCar as LinearCar;
use mechgen::runtime::{Method, SimOptions, road};

fn responses(model: &dyn DynModel, freqs: &[f64]) -> Vec<QuarterCarResponse> {
    let eq = analysis::equilibrium(model, &[0.0], &[0.0, 0.0]).unwrap();
    let lin = analysis::linearise(model, &eq).unwrap();
    let car = QuarterCar::of(model).unwrap();
    freqs.iter().map(|&f| car.response(&lin, f).unwrap()).collect()
}

#[test]
fn the_linear_quarter_car_matches_its_closed_form_harmonic_response() {
    let mut model = registry::find("quarter-car-linear").unwrap();
    model.set_param("ct", 250.0).unwrap();
    let closed = LinearCar::<f64> { ct: 250.0, ..LinearCar::default() };
    let freqs = analysis::log_frequencies(0.1, 30.0, 61);
    for r in responses(model.as_ref(), &freqs) {
        let omega = 2.0 * std::f64::consts::PI * r.frequency_hz;
        let [zs, zu] = closed.frequency_response(omega);
        let close = |a: f64, b: f64, what: &str| {
            assert!((a - b).abs() <= 1e-9 * b.abs(), "{what} at {} Hz: {a} vs {b}", r.frequency_hz)
        };
        close(r.body_acceleration.norm(), omega * omega * zs.amplitude, "body acceleration");
        // Travel zu - zs and tyre load (1 - zu)(kt + i w ct), from the closed-form phasors.
        let p = |ph: mechgen::runtime::models::Phasor| nalgebra::Complex::from_polar(ph.amplitude, ph.phase);
        let travel = p(zu) - p(zs);
        close(r.suspension_travel.norm(), travel.norm(), "suspension travel");
        let load = (nalgebra::Complex::new(1.0, 0.0) - p(zu)) * nalgebra::Complex::new(closed.kt, omega * closed.ct);
        close(r.tyre_load.norm(), load.norm(), "tyre load");
        // The phase of the body acceleration leads the body's displacement by 180 degrees.
        let lead = (r.body_acceleration.arg() - zs.phase).rem_euclid(2.0 * std::f64::consts::PI);
        assert!((lead - std::f64::consts::PI).abs() < 1e-9, "phase at {} Hz", r.frequency_hz);
    }
}

/// The amplitude of the component of `y` at `freq` over `t` (least squares on sin, cos and a constant).
fn amplitude(t: &[f64], y: &[f64], freq: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * freq;
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut aty = nalgebra::Vector3::<f64>::zeros();
    for (&t, &y) in t.iter().zip(y) {
        let row = nalgebra::Vector3::new((w * t).sin(), (w * t).cos(), 1.0);
        ata += row * row.transpose();
        aty += row * y;
    }
    let c = ata.lu().solve(&aty).unwrap();
    c[0].hypot(c[1])
}

#[test]
fn nonlinear_models_match_sine_road_simulations_within_one_percent() {
    let amp = 0.002; // 2 mm: small enough that the kinematics stay close to linear
    for name in ["mcpherson-exact", "mcpherson-paper", "double-wishbone"] {
        let model = registry::find(name).unwrap();
        let car = QuarterCar::of(model.as_ref()).unwrap();
        let (zs, zu) = (car.zs, car.zu);
        for freq in [1.3, 4.0, 12.0] {
            let expected = &responses(model.as_ref(), &[freq])[0];
            let roads = [road::parse(&format!("sine:amp={amp},freq={freq}")).unwrap()];
            let t_end = 8.0;
            let options =
                SimOptions { t_end, method: Method::Rk4 { dt: 2e-4 }, output_interval: 1e-3, ..SimOptions::default() };
            let run = model.simulate(&[&roads[0]], &[0.0; 4], &options).unwrap();
            // Whole periods at the end, after the transient has died away (the slowest decay is the
            // body mode's, about 0.4 s).
            let periods = (3.0 * freq).floor();
            let t_start = t_end - periods / freq;
            let rows: Vec<usize> = (0..run.len()).filter(|&i| run.t[i] >= t_start - 1e-9).collect();
            let t: Vec<f64> = rows.iter().map(|&i| run.t[i]).collect();
            let acc: Vec<f64> = rows.iter().map(|&i| run.acceleration(i).unwrap()[zs]).collect();
            let travel: Vec<f64> =
                rows.iter().map(|&i| run.state(i).unwrap()[zu] - run.state(i).unwrap()[zs]).collect();
            let load: Vec<f64> = rows
                .iter()
                .map(|&i| {
                    let (x, u) = (run.state(i).unwrap(), run.input(i).unwrap());
                    car.kt * (u[0] - x[zu]) + car.bt * (u[1] - x[2 + zu])
                })
                .collect();
            for (what, series, gain) in [
                ("body acceleration", &acc, expected.body_acceleration.norm()),
                ("tyre load", &load, expected.tyre_load.norm()),
                ("suspension travel", &travel, expected.suspension_travel.norm()),
            ] {
                let simulated = amplitude(&t, series, freq) / amp;
                let err = (simulated - gain).abs() / gain;
                assert!(err < 1e-3, "{name} at {freq} Hz, {what}: simulated {simulated}, linear {gain} ({err:.2e})");
                eprintln!("{name} at {freq} Hz, {what}: simulated/linear - 1 = {:+.1e}", simulated / gain - 1.0);
            }
        }
    }
}

fn mechgen(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mechgen")).args(args).current_dir(dir).output().unwrap()
}

#[test]
fn the_response_command_writes_the_gains_and_a_plot() {
    let dir = tempfile::tempdir().unwrap();
    let o = mechgen(
        dir.path(),
        &[
            "response",
            "--model",
            "mcpherson-paper",
            "--model",
            "mcpherson-exact",
            "-o",
            "r.csv",
            "--plot",
            "r.png",
            "--points",
            "50",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(dir.path().join("r.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "frequency [Hz]");
    assert_eq!(header[1], "mcpherson-paper:body_acceleration [(m/s^2)/m]");
    assert_eq!(header[2], "mcpherson-paper:body_acceleration_phase [deg]");
    assert_eq!(header[7], "mcpherson-exact:body_acceleration [(m/s^2)/m]");
    assert_eq!(header.len(), 13);
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 50);
    assert_eq!(rows[0][0], 0.1);
    assert_eq!(rows[49][0], 30.0);
    // The CSV holds what the library computes.
    let model = registry::find("mcpherson-exact").unwrap();
    let r = &responses(model.as_ref(), &[rows[20][0]])[0];
    assert_eq!(rows[20][7], r.body_acceleration.norm());
    assert_eq!(rows[20][9], r.tyre_load.norm());
    assert_eq!(rows[20][11], r.suspension_travel.norm());
    // Far below the body mode the car follows the road: travel and body acceleration vanish.
    assert!(rows[0][11] < 0.01 && rows[0][7] < 1.0, "{:?}", rows[0]);
    let png = std::fs::read(dir.path().join("r.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn bad_response_arguments_are_one_line_errors_with_status_2() {
    let dir = tempfile::tempdir().unwrap();
    for (args, needle) in [
        (&["response", "--model", "nope", "-o", "r.csv"][..], "unknown model"),
        (&["response", "--model", "mcpherson-exact", "--model", "mcpherson-exact", "-o", "r.csv"][..], "given twice"),
        (&["response", "--model", "mcpherson-exact", "-o", "r.csv", "--from", "0"][..], "must be positive"),
        (&["response", "--model", "mcpherson-exact", "-o", "r.csv", "--from", "10", "--to", "5"][..], "below --to"),
        (&["response", "--model", "mcpherson-exact", "-o", "r.csv", "--points", "1"][..], "--points"),
        (
            &["response", "--model", "mcpherson-exact", "-o", "r.csv", "--param", "kz=1"][..],
            "no parameter of that name",
        ),
        (&["response", "--model", "mcpherson-exact", "-o", "r.csv", "--plot", "r.gif"][..], ".png or .svg"),
    ] {
        let o = mechgen(dir.path(), args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: `{needle}` not in {err}");
        assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none(), "{args:?} left a file");
    }
}
