//! Monte-Carlo batches (`mechgen_runtime::batch`): the same bits for any thread count, chunk size and
//! lane width; a batch sample against a hand-written scalar run and against the `simulate` driver;
//! the metrics of the linear quarter car on a sine road against its transfer function; and failures
//! that name the sample, the time and the state without disturbing the other lanes.

use core::f64::consts::{PI, SQRT_2};
use std::sync::atomic::{AtomicUsize, Ordering};

use mechgen::models::{mcpherson_exact, mcpherson_paper};
use mechgen_runtime::batch::{
    self, BatchError, BatchOptions, BatchOutput, Distribution, Iso8608Roads, Metric, MetricSet, SameRoad, SampleRoads,
    Shifted, SimdPath, Variation,
};
use mechgen_runtime::metrics::{MaxAbs, Rms, WkFilter};
use mechgen_runtime::models::QuarterCar;
use mechgen_runtime::road::{Iso8608, Iso8608Class, Iso8608Options, Road, Sine};
use mechgen_runtime::{Lanes4, Lanes8, Method, Model, Scalar, SimOptions, Status, simulate};
use wide::{f64x4, f64x8};

const SEED: u64 = 2026;

/// The study of most tests: `ks` normal with a 10 % standard deviation and `ms` uniform, each sample on
/// its own class C road at 20 m/s.
fn variations<M: Model<f64>>() -> Vec<Variation> {
    let info = M::INFO;
    let ks = info.param_index("ks").unwrap();
    let ms = info.param_index("ms").unwrap();
    vec![
        Variation { param: ks, distribution: Distribution::Normal { mean: 38404.0, sd: 3840.4 } },
        Variation { param: ms, distribution: Distribution::Uniform { lo: 400.0, hi: 480.0 } },
    ]
}

fn roads() -> Iso8608Roads {
    Iso8608Roads { options: Iso8608Options::new(Iso8608Class::C, 20.0), seed: SEED }
}

fn options(samples: usize, t_end: f64, metrics: MetricSet) -> BatchOptions {
    BatchOptions { samples, t_end, dt: 1e-3, metrics, threads: 1, ..BatchOptions::default() }
}

/// A batch of the default `M` (in scalar `S`) with the study's variations.
fn study<S, M>(o: &BatchOptions, vary: &[Variation]) -> BatchOutput
where
    S: Scalar + Send + Sync,
    M: Model<S> + Clone + Default + Sync,
{
    let apply = |i: usize, v: &mut [f64]| Variation::apply(vary, SEED, i, v);
    batch::run(&M::default(), &apply, &roads(), o, None).unwrap()
}

/// Every sample's metrics as bits (failures as their debug text), for exact comparisons.
fn bits(out: &BatchOutput) -> Vec<Result<Vec<u64>, String>> {
    out.samples
        .iter()
        .map(|s| match s {
            Ok(m) => Ok(Metric::ALL.iter().map(|&k| m.get(k).map_or(u64::MAX, f64::to_bits)).collect()),
            Err(f) => Err(format!("{f:?}")),
        })
        .collect()
}

#[test]
fn threads_chunks_and_lanes_give_the_same_bits() {
    // 21 samples: not a multiple of any lane width, so every configuration has padding lanes.
    let metrics = MetricSet::ALL;
    let base = options(21, 0.4, metrics);
    let vary = variations::<mcpherson_paper::Params>();
    let reference = study::<f64, mcpherson_paper::Params<f64>>(&base, &vary);
    assert_eq!(reference.failure_count(), 0);
    assert_eq!((reference.steps, reference.lanes, reference.threads), (400, 1, 1));
    let expected = bits(&reference);
    let configurations = [(1, 2, 3), (4, 2, 5), (4, 1, 64), (8, 2, 8), (8, 1, 21), (1, 2, 1)];
    for (lanes, threads, chunk) in configurations {
        let o = BatchOptions { threads, chunk, ..base };
        let out = match lanes {
            1 => study::<f64, mcpherson_paper::Params<f64>>(&o, &vary),
            4 => study::<f64x4, mcpherson_paper::Params<f64x4>>(&o, &vary),
            _ => study::<f64x8, mcpherson_paper::Params<f64x8>>(&o, &vary),
        };
        assert_eq!((out.lanes, out.threads), (lanes, threads));
        assert_eq!(bits(&out), expected, "{lanes} lanes, {threads} threads, chunks of {chunk}");
    }
    // The exact model: Newton steps, trigonometry through libm per lane, outputs for the camber.
    let vary = variations::<mcpherson_exact::Params>();
    let base = options(11, 0.2, metrics);
    let expected = bits(&study::<f64, mcpherson_exact::Params<f64>>(&base, &vary));
    let o = BatchOptions { threads: 2, chunk: 3, ..base };
    assert_eq!(bits(&study::<f64x4, mcpherson_exact::Params<f64x4>>(&o, &vary)), expected);
    assert_eq!(bits(&study::<f64x8, mcpherson_exact::Params<f64x8>>(&o, &vary)), expected);
}

#[test]
fn samples_differ_and_a_seed_reproduces_them() {
    let o = options(8, 0.3, MetricSet::of(&[Metric::BodyAccelRms, Metric::CamberRms]));
    let vary = variations::<mcpherson_paper::Params>();
    let a = study::<f64x4, mcpherson_paper::Params<f64x4>>(&o, &vary);
    let values = a.values(Metric::BodyAccelRms);
    assert_eq!(values.len(), 8);
    for i in 1..values.len() {
        assert!(values[..i].iter().all(|&v| v != values[i]), "sample {i} repeats an earlier one: {values:?}");
    }
    assert!(a.values(Metric::TyreLoadRms).is_empty(), "a metric not asked for has no values");
    assert!(a.samples[0].as_ref().unwrap().get(Metric::TyreLoadRms).is_none());
    // Sample i's road and draws depend on (seed, i) only: a bigger study starts with the same samples.
    let bigger = study::<f64, mcpherson_paper::Params<f64>>(&BatchOptions { samples: 20, ..o }, &vary);
    assert_eq!(bits(&a)[..], bits(&bigger)[..8]);
    let r = roads();
    let heights = |road: Shifted<Iso8608>| road.inner().grid_heights().collect::<Vec<_>>();
    assert_ne!(heights(r.road(0, 0).unwrap()), heights(r.road(1, 0).unwrap()));
    assert_eq!(heights(r.road(3, 0).unwrap()), heights(roads().road(3, 0).unwrap()));
    let other = Iso8608Roads { seed: SEED + 1, ..r };
    assert_ne!(heights(r.road(3, 0).unwrap()), heights(other.road(3, 0).unwrap()));
    // Each realisation is shifted to start at height 0, where the run starts at rest.
    let road = r.road(3, 0).unwrap();
    assert!(road.offset().abs() > 1e-4 && road.eval(0.0).0 == 0.0, "offset {}", road.offset());
    assert_eq!(road.eval(0.7).0, road.inner().eval(0.7).0 - road.offset());
}

/// What the batch computes for one sample, written out by hand in `f64`: fused steps with the road at
/// `t`, `t + dt/2` and `t + dt`, the accelerations and outputs at each accepted state, the metrics.
fn scalar_run<M: Model<f64>>(model: &M, road: &impl Road, t_end: f64, dt: f64) -> [f64; 5] {
    let info = M::INFO;
    let (zs, zu) = (0, 1);
    let kt = model.param(info.param_index("kt").unwrap());
    let bt = model.param(info.param_index("bt").unwrap());
    let beta = info.output_index("beta").unwrap();
    let mut q = [0.0; 2];
    let mut qd = [0.0; 2];
    let mut qdd = [0.0; 2];
    let mut out = vec![0.0; info.outputs.len()];
    let ev = |t: f64| {
        let (z, d) = road.eval(t);
        ([z], [d])
    };
    let (mut u_end, mut ud_end) = ev(0.0);
    assert!(model.outputs(0.0, &q, &qd, &u_end, &ud_end, &mut out).is_ok());
    let deflection0 = q[zu] - u_end[0];
    let beta0 = out[beta];
    let (mut body, mut weighted, mut tyre, mut camber) = (Rms::new(), Rms::new(), Rms::new(), Rms::new());
    let mut travel = MaxAbs::new();
    let mut wk = WkFilter::new(dt).unwrap();
    let steps = (t_end / dt - 1e-9).ceil() as u64;
    for k in 0..steps {
        let t = k as f64 * dt;
        let t1 = (k + 1) as f64 * dt;
        let (u0, ud0) = (u_end, ud_end);
        let (uh, udh) = ev(t + 0.5 * dt);
        (u_end, ud_end) = ev(t1);
        let s = model.step_rk4(t, dt, &mut q, &mut qd, [&u0, &uh, &u_end], [&ud0, &udh, &ud_end]);
        assert!(s.is_ok());
        assert!(model.accelerations(t1, &q, &qd, &u_end, &ud_end, &mut qdd).is_ok());
        assert!(model.outputs(t1, &q, &qd, &u_end, &ud_end, &mut out).is_ok());
        body.push(qdd[zs]);
        weighted.push(wk.push(qdd[zs]));
        tyre.push(kt * (q[zu] - u_end[0] - deflection0) + bt * (qd[zu] - ud_end[0]));
        travel.push(q[zs] - q[zu]);
        camber.push(out[beta] - beta0);
    }
    [body.value(), weighted.value(), tyre.value(), travel.value(), camber.value()]
}

#[test]
fn a_batch_sample_is_the_scalar_run_bit_for_bit_and_the_simulate_driver_to_1e12() {
    let (t_end, dt) = (2.0, 1e-3);
    let vary = variations::<mcpherson_paper::Params>();
    let o = options(6, t_end, MetricSet::ALL);
    let out = study::<f64x4, mcpherson_paper::Params<f64x4>>(&o, &vary);
    let sample = 5;
    let mut values = mcpherson_paper::Params::<f64>::default().values();
    Variation::apply(&vary, SEED, sample, &mut values);
    let model = mcpherson_paper::Params::from_values(values);
    let road = roads().road(sample, 0).unwrap();
    let by_hand = scalar_run(&model, &road, t_end, dt);
    let got = out.samples[sample].as_ref().unwrap();
    for (metric, expected) in Metric::ALL.into_iter().zip(by_hand) {
        assert_eq!(got.get(metric).unwrap().to_bits(), expected.to_bits(), "{metric}");
    }
    // The simulate driver steps the same grid with the runtime's tableau RK4, whose sums are grouped
    // differently from the fused step, and whose last step to each grid point is `t_k - t_(k-1)`
    // rather than `dt`: rounding differences only. Its recorded zs_ddot and zs - zu give the metrics
    // to well within 1e-12 relative (measured: 5e-16 for the acceleration, equal for the travel).
    let options = SimOptions { t_end, method: Method::Rk4 { dt }, output_interval: dt, ..SimOptions::default() };
    let run = simulate(&model, &[&road], &[0.0; 4], &options).unwrap();
    let (zs, zu, acc) = (run.column("zs", 0).unwrap(), run.column("zu", 0).unwrap(), run.column("zs_ddot", 0).unwrap());
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let body = rms(&acc[1..]);
    let travel = zs.iter().zip(&zu).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(rel(body, by_hand[0]) < 1e-12, "body acceleration {body} vs {}", by_hand[0]);
    assert!(rel(travel, by_hand[3]) < 1e-12, "travel {travel} vs {}", by_hand[3]);
}

#[test]
fn quarter_car_metrics_match_the_transfer_function() {
    // zr = A sin(w t) at 2 Hz. After 5 s the transient has decayed (body mode: zeta w = 3.9 /s, so
    // e^-19.5); the window (5, 15] s holds 20 whole periods, over which the mean of sin^2 at 500
    // equally spaced samples per period is exactly 1/2. What is left is RK4's error, (w dt)^4 ~ 3e-8
    // (measured: 9e-9 for the body acceleration, 5e-9 for the tyre load).
    let (amp, freq) = (0.01, 2.0);
    let w = 2.0 * PI * freq;
    let car = QuarterCar::<f64> { ct: 2000.0, ..QuarterCar::default() };
    let road = SameRoad(Sine::new(amp, freq, 0.0).unwrap());
    let metrics = MetricSet::available(&mechgen_runtime::models::QUARTER_CAR_INFO);
    assert!(!metrics.contains(Metric::CamberRms), "the linear quarter car has no camber output");
    assert_eq!(metrics.len(), 4);
    let o = BatchOptions { metrics_from: 5.0, ..options(1, 15.0, metrics) };
    let out = batch::run(&car, &|_: usize, _: &mut [f64]| {}, &road, &o, None).unwrap();
    let m = out.samples[0].as_ref().unwrap();
    let [zs, zu] = car.frequency_response(w);
    let (zs_c, zu_c) = (zs.phasor_complex(), zu.phasor_complex());
    let body = w * w * zs.amplitude * amp / SQRT_2;
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(rel(m.get(Metric::BodyAccelRms).unwrap(), body) < 1e-6, "{m:?} vs {body}");
    // Tyre load kt (zu - zr) + ct (zu' - zr') = A |(kt + i w ct) (H_zu - 1)| sin(...), the static
    // deflection being zero; the damper force at the start (ct zr'(0) = -251 N) is dynamic, not static.
    let tyre = amp
        * ((car.kt * (zu_c.0 - 1.0) - w * car.ct * zu_c.1).hypot(car.kt * zu_c.1 + w * car.ct * (zu_c.0 - 1.0)))
        / SQRT_2;
    assert!(rel(m.get(Metric::TyreLoadRms).unwrap(), tyre) < 1e-6, "{m:?} vs {tyre}");
    // The largest |zs - zu| of the sampled sinusoid is within 1 - cos(w dt / 2) = 2e-5 of its peak.
    let travel = amp * (zs_c.0 - zu_c.0).hypot(zs_c.1 - zu_c.1);
    let got = m.get(Metric::SuspensionTravelMax).unwrap();
    assert!(got <= travel * (1.0 + 1e-6) && got > travel * (1.0 - 3e-5), "{got} vs {travel}");
    // Wk at 2 Hz: the digital filter's own gain, its start-up long gone by 5 s (measured: 1e-8).
    let gain = WkFilter::<f64>::new(1e-3).unwrap().gain(freq);
    let weighted = m.get(Metric::BodyAccelWkRms).unwrap();
    assert!(rel(weighted, gain * body) < 1e-6, "{weighted} vs {} (gain {gain})", gain * body);
}

/// `[re, im]` of a phasor.
trait Complex {
    fn phasor_complex(&self) -> (f64, f64);
}

impl Complex for mechgen_runtime::models::Phasor {
    fn phasor_complex(&self) -> (f64, f64) {
        (self.amplitude * self.phase.cos(), self.amplitude * self.phase.sin())
    }
}

#[test]
fn every_simd_path_gives_the_same_bits() {
    // Each path this CPU has, forced, in both lane types (`wide`'s and `Lanes`, which the AVX copies
    // widen to 256- and 512-bit registers), against the portable f64 run. Sample 4 of the paper study
    // gets a tyre stiffness of -3.1e9 N/m, which makes its wheel diverge at sqrt(3.1e9 / 42.3) = 8600 /s
    // and its state leave the model's domain within a few tenths of a second, so the per-lane diagnosis
    // and the parking of its lane run on every path too.
    let kt = mcpherson_paper::INFO.param_index("kt").unwrap();
    let vary = variations::<mcpherson_paper::Params>();
    let apply = |i: usize, v: &mut [f64]| {
        Variation::apply(&vary, SEED, i, v);
        if i == 4 {
            v[kt] = -3.1e9;
        }
    };
    let paper = |o: &BatchOptions, lanes: usize, plain: bool| -> BatchOutput {
        let r = roads();
        match (lanes, plain) {
            (4, false) => batch::run(&mcpherson_paper::Params::<f64x4>::default(), &apply, &r, o, None),
            (4, true) => batch::run(&mcpherson_paper::Params::<Lanes4>::default(), &apply, &r, o, None),
            (8, false) => batch::run(&mcpherson_paper::Params::<f64x8>::default(), &apply, &r, o, None),
            (8, true) => batch::run(&mcpherson_paper::Params::<Lanes8>::default(), &apply, &r, o, None),
            _ => batch::run(&mcpherson_paper::Params::<f64>::default(), &apply, &r, o, None),
        }
        .unwrap()
    };
    let base = BatchOptions { simd: Some(SimdPath::Portable), chunk: 13, ..options(21, 0.6, MetricSet::ALL) };
    let reference = paper(&base, 1, false);
    let failed: Vec<_> = reference.failures().map(|f| (f.sample, f.parameter.is_none(), f.t > 0.0)).collect();
    assert_eq!(failed, vec![(4, true, true)], "sample 4 fails in its run, not at its start");
    let expected = bits(&reference);
    let exact_vary = variations::<mcpherson_exact::Params>();
    let exact_base = BatchOptions { simd: Some(SimdPath::Portable), ..options(11, 0.2, MetricSet::ALL) };
    let exact_expected = bits(&study::<f64, mcpherson_exact::Params<f64>>(&exact_base, &exact_vary));
    // The exact model again with one metric that needs neither accelerations nor outputs (the step
    // computes its first stage: the path without `a0`), and sample 2 diverging as the paper's sample
    // 4 does, so that its lane is diagnosed and parked in the AVX loops' kernel too.
    let exact_kt = mcpherson_exact::INFO.param_index("kt").unwrap();
    let exact_apply = |i: usize, v: &mut [f64]| {
        Variation::apply(&exact_vary, SEED, i, v);
        if i == 2 {
            v[exact_kt] = -3.1e9;
        }
    };
    let travel = MetricSet::of(&[Metric::SuspensionTravelMax]);
    let exact_travel = BatchOptions { simd: Some(SimdPath::Portable), chunk: 5, ..options(11, 0.4, travel) };
    let exact_failing = |o: &BatchOptions, lanes: usize| -> BatchOutput {
        let r = roads();
        match lanes {
            4 => batch::run(&mcpherson_exact::Params::<Lanes4>::default(), &exact_apply, &r, o, None),
            8 => batch::run(&mcpherson_exact::Params::<Lanes8>::default(), &exact_apply, &r, o, None),
            _ => batch::run(&mcpherson_exact::Params::<f64>::default(), &exact_apply, &r, o, None),
        }
        .unwrap()
    };
    let exact_failing_reference = exact_failing(&exact_travel, 1);
    let failed: Vec<_> = exact_failing_reference.failures().map(|f| (f.sample, f.t > 0.0)).collect();
    assert_eq!(failed, vec![(2, true)], "sample 2 of the exact study fails in its run");
    let exact_failing_expected = bits(&exact_failing_reference);
    let mut ran = Vec::new();
    for path in SimdPath::ALL {
        let o = BatchOptions { simd: Some(path), ..base };
        if !path.is_available() {
            let e = batch::run(&mcpherson_paper::Params::<f64x4>::default(), &apply, &roads(), &o, None).unwrap_err();
            assert!(matches!(e, BatchError::SimdUnavailable { path: p, .. } if p == path), "{e}");
            continue;
        }
        ran.push(path);
        for (lanes, plain) in [(1, false), (4, false), (4, true), (8, false), (8, true)] {
            let out = paper(&o, lanes, plain);
            assert_eq!((out.lanes, out.simd), (lanes, path));
            assert_eq!(bits(&out), expected, "paper, {path}, {lanes} lanes (plain arrays: {plain})");
        }
        let o = BatchOptions { simd: Some(path), threads: 2, chunk: 3, ..exact_base };
        assert_eq!(bits(&study::<Lanes4, mcpherson_exact::Params<Lanes4>>(&o, &exact_vary)), exact_expected);
        assert_eq!(bits(&study::<Lanes8, mcpherson_exact::Params<Lanes8>>(&o, &exact_vary)), exact_expected);
        assert_eq!(bits(&study::<f64x8, mcpherson_exact::Params<f64x8>>(&o, &exact_vary)), exact_expected);
        for lanes in [4, 8] {
            let out = exact_failing(&BatchOptions { simd: Some(path), ..exact_travel }, lanes);
            assert_eq!(
                bits(&out),
                exact_failing_expected,
                "exact, one metric, a failing sample: {path}, {lanes} lanes"
            );
        }
    }
    // Which paths this machine checked (visible with --nocapture).
    println!("SIMD paths checked: {ran:?}");
    assert_eq!(ran[0], SimdPath::Portable);
}

#[test]
fn a_failing_sample_is_reported_with_its_index_and_time_and_leaves_the_others_alone() {
    let vary = variations::<mcpherson_paper::Params>();
    let ms = mcpherson_paper::INFO.param_index("ms").unwrap();
    let o = BatchOptions { chunk: 8, threads: 2, ..options(12, 0.3, MetricSet::ALL) };
    let good = |i: usize, v: &mut [f64]| Variation::apply(&vary, SEED, i, v);
    // Sample 6 gets a negative sprung mass: outside the range of a mass, so it does not run.
    let bad = |i: usize, v: &mut [f64]| {
        Variation::apply(&vary, SEED, i, v);
        if i == 6 {
            v[ms] = -400.0;
        }
    };
    let model = mcpherson_paper::Params::<f64x4>::default();
    let reference = batch::run(&model, &good, &roads(), &o, None).unwrap();
    let out = batch::run(&model, &bad, &roads(), &o, None).unwrap();
    let failures: Vec<_> = out.failures().collect();
    assert_eq!(failures.len(), 1);
    let f = failures[0];
    assert_eq!((f.sample, f.t), (6, 0.0));
    assert_eq!(f.parameter.map(|p| (p.name, p.value)), Some(("ms", -400.0)));
    assert_eq!(f.state, vec![0.0; 4]);
    assert_eq!(f.to_string(), "sample 6 did not run: parameter `ms` = -400 is outside its range (0, inf)");
    let (mut a, mut b) = (bits(&reference), bits(&out));
    drop((a.remove(6), b.remove(6)));
    assert_eq!(a, b, "the other samples are the same bits with and without the failure");

    // A failure in the middle of a run: a negative tyre stiffness makes the wheel diverge at
    // sqrt(310000 / 42.3) = 86 /s, until the state overflows after about 8 s.
    let road = SameRoad(Sine::new(0.01, 1.5, 0.0).unwrap());
    let kt = mechgen_runtime::models::QUARTER_CAR_INFO.param_index("kt").unwrap();
    let unstable = |i: usize, v: &mut [f64]| {
        v[2] = 30000.0 + 1000.0 * i as f64;
        if i == 2 {
            v[kt] = -310000.0;
        }
    };
    let stable = |i: usize, v: &mut [f64]| v[2] = 30000.0 + 1000.0 * i as f64;
    let car = QuarterCar::<f64x8>::default();
    let o = BatchOptions {
        metrics: MetricSet::of(&[Metric::BodyAccelRms, Metric::TyreLoadRms]),
        ..options(5, 20.0, MetricSet::EMPTY)
    };
    let out = batch::run(&car, &unstable, &road, &o, None).unwrap();
    let reference = batch::run(&car, &stable, &road, &o, None).unwrap();
    let f = out.failures().next().unwrap();
    assert_eq!(out.failure_count(), 1);
    assert_eq!(f.sample, 2);
    assert!(f.t > 5.0 && f.t < 20.0, "failed at {}", f.t);
    assert!(f.status.contains(Status::NON_FINITE), "{f}");
    assert!(f.state.iter().all(|v| v.is_finite()) && f.state[1].abs() > 1e100, "{f}");
    let (mut a, mut b) = (bits(&reference), bits(&out));
    drop((a.remove(2), b.remove(2)));
    assert_eq!(a, b);
}

#[test]
fn setup_errors_are_reported_before_the_run() {
    let car = QuarterCar::<f64>::default();
    let none = |_: usize, _: &mut [f64]| {};
    let road = SameRoad(Sine::new(0.01, 1.5, 0.0).unwrap());
    let run = |o: &BatchOptions| batch::run(&car, &none, &road, o, None).unwrap_err();
    let e = run(&options(4, 1.0, MetricSet::of(&[Metric::CamberRms])));
    assert_eq!(
        e.to_string(),
        "metric `camber_rms` needs an output `beta`, which model `quarter-car-linear` does not have"
    );
    let e = run(&options(4, 1.0, MetricSet::of(&[Metric::BodyAccelWkRms])).with_dt(0.01));
    assert!(matches!(e, BatchError::Weighting(_)), "{e}");
    assert!(matches!(
        run(&options(4, 1.0, MetricSet::EMPTY).with_dt(-1.0)),
        BatchError::InvalidOption { name: "dt", .. }
    ));
    let e = run(&BatchOptions { metrics_from: 2.0, ..options(4, 1.0, MetricSet::EMPTY) });
    assert!(matches!(e, BatchError::InvalidOption { name: "metrics_from", .. }), "{e}");
    let bad_road = Iso8608Roads { options: Iso8608Options::new(Iso8608Class::C, -1.0), seed: 0 };
    let e = batch::run(&car, &none, &bad_road, &options(4, 1.0, MetricSet::EMPTY), None).unwrap_err();
    assert!(matches!(e, BatchError::Road { sample: 0, .. }), "{e}");
}

trait WithDt {
    fn with_dt(self, dt: f64) -> Self;
}

impl WithDt for BatchOptions {
    fn with_dt(self, dt: f64) -> Self {
        BatchOptions { dt, ..self }
    }
}

#[test]
fn progress_counts_every_sample_once() {
    let finished = AtomicUsize::new(0);
    let calls = AtomicUsize::new(0);
    let report = |n: usize| {
        finished.fetch_max(n, Ordering::Relaxed);
        calls.fetch_add(1, Ordering::Relaxed);
    };
    let car = QuarterCar::<f64x4>::default();
    let road = SameRoad(Sine::new(0.01, 1.5, 0.0).unwrap());
    let o = BatchOptions { chunk: 4, threads: 2, ..options(10, 0.1, MetricSet::of(&[Metric::BodyAccelRms])) };
    let out = batch::run(&car, &|_: usize, _: &mut [f64]| {}, &road, &o, Some(&report)).unwrap();
    assert_eq!(out.samples.len(), 10);
    assert_eq!(finished.load(Ordering::Relaxed), 10);
    assert_eq!(calls.load(Ordering::Relaxed), 3, "one call per chunk of 4");
}

#[test]
fn distributions_have_their_moments_and_seeds_are_independent() {
    let n = 20_000;
    let draw = |d: Distribution| -> Vec<f64> {
        (0..n).map(|i| d.sample(&mut batch::SampleRng::new(7, i as u64, 1))).collect()
    };
    let moments = |v: &[f64]| {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (v.len() - 1) as f64;
        (mean, var.sqrt())
    };
    // Standard errors at n = 20000: 0.7 % of sd for the mean, 0.5 % for the sd; allow 4.
    let (m, s) = moments(&draw(Distribution::Normal { mean: 10.0, sd: 2.0 }));
    assert!((m - 10.0).abs() < 0.06 && (s - 2.0).abs() < 0.04, "{m} {s}");
    let (m, s) = moments(&draw(Distribution::Uniform { lo: 1.0, hi: 3.0 }));
    assert!((m - 2.0).abs() < 0.02 && (s - 1.0 / 3f64.sqrt()).abs() < 0.01, "{m} {s}");
    let v = draw(Distribution::LogNormal { mean: 5.0, sd: 1.0 });
    let (m, s) = moments(&v);
    assert!(v.iter().all(|&x| x > 0.0) && (m - 5.0).abs() < 0.03 && (s - 1.0).abs() < 0.03, "{m} {s}");
    assert!(Distribution::Uniform { lo: 2.0, hi: 1.0 }.check().is_err());
    assert!(Distribution::LogNormal { mean: -1.0, sd: 1.0 }.check().is_err());
    let seeds: Vec<u64> = (0..1000).map(|i| batch::sample_seed(1, i, 0)).collect();
    let mut sorted = seeds.clone();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), seeds.len());
    assert_ne!(batch::sample_seed(1, 0, 0), batch::sample_seed(1, 0, 1));
    assert_ne!(batch::sample_seed(1, 0, 0), batch::sample_seed(2, 0, 0));
}
