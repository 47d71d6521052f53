//! The driver: checks the options, picks the method and its stops, steps, and records on the output
//! grid.

use super::error::SimError;
use super::trajectory::Trajectory;
use crate::integrate::{Dopri5, Dopri5Options, Rk4, SecondOrderSystem, SemiImplicitEuler, Stepper};
use crate::model::{Model, Status};
use crate::road::Road;
use crate::scalar::Scalar;
use crate::system::{ModelSystem, SystemError};

/// Most records one run may hold.
const MAX_RECORDS: f64 = 5e7;

/// How to integrate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// Classic RK4 with a fixed step (s). The grid `t0 + k dt` is kept; roads' breakpoints are not
    /// stops (real-time semantics).
    Rk4 {
        /// Step size (s).
        dt: f64,
    },
    /// Semi-implicit Euler with a fixed step (s), as in a real-time loop.
    Euler {
        /// Step size (s).
        dt: f64,
    },
    /// Dormand–Prince 5(4), adaptive, stopping exactly at every road breakpoint.
    Dopri5(Dopri5Options),
}

/// What to simulate and record.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimOptions {
    /// Start time (s).
    pub t0: f64,
    /// End time (s).
    pub t_end: f64,
    /// The integration method.
    pub method: Method,
    /// Spacing of the recorded points (s): `t0 + k * output_interval`, and `t_end` at the end. Points
    /// between steps come from the method's interpolant (DOPRI5's dense output, RK4's cubic Hermite,
    /// a straight line for Euler).
    pub output_interval: f64,
    /// Most steps before giving up with [`SimError::TooManySteps`].
    pub max_steps: u64,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            t0: 0.0,
            t_end: 1.0,
            method: Method::Dopri5(Dopri5Options::default()),
            output_interval: 1e-3,
            max_steps: 10_000_000,
        }
    }
}

/// Flattens a state for an error report: component-major, lanes contiguous.
fn flatten<S: Scalar>(x: &[S]) -> Vec<f64> {
    x.iter().flat_map(|v| (0..S::LANES).map(move |lane| v.lane(lane))).collect()
}

/// Integrates `model` driven by `roads` (one per model input) from `x0 = [q0, q0_dot]` and records the
/// run on the output grid of `options`.
///
/// The adaptive method stops exactly at every breakpoint of every road in `(t0, t_end)`; the
/// fixed-step methods keep their grid. The run ends with a [`SimError`] carrying the time and state of
/// the last accepted step when the model reports a failure, the state becomes non-finite or the step
/// size collapses.
pub fn simulate<S, M, R>(model: &M, roads: &[R], x0: &[S], options: &SimOptions) -> Result<Trajectory<S>, SimError>
where
    S: Scalar,
    M: Model<S>,
    R: Road,
{
    let o = options;
    let bad = |name, value, requirement| Err(SimError::InvalidOption { name, value, requirement });
    if !o.t0.is_finite() {
        return bad("t0", o.t0, "must be finite");
    }
    if !(o.t_end.is_finite() && o.t_end >= o.t0) {
        return bad("t_end", o.t_end, "must be finite and not before t0");
    }
    if !(o.output_interval > 0.0 && o.output_interval.is_finite()) {
        return bad("output_interval", o.output_interval, "must be positive and finite");
    }
    let records = ((o.t_end - o.t0) / o.output_interval).floor() + 2.0;
    if records > MAX_RECORDS {
        return bad("output_interval", o.output_interval, "gives more than 5e7 recorded points");
    }
    let system = ModelSystem::<S, M, R>::new(model, roads).map_err(|e| match e {
        SystemError::InputCount { expected, found } => SimError::InputCount { expected, found },
        SystemError::TooManyInputs { inputs } => SimError::TooManyInputs { inputs },
    })?;
    let n = model.info().coordinates.len();
    if x0.len() != 2 * n {
        return Err(SimError::StateLength { expected: 2 * n, found: x0.len() });
    }
    let mut rec = Recorder::new(system, o, records as usize);
    let mut run = Run { t0: o.t0, x0, max_steps: o.max_steps };
    match o.method {
        Method::Rk4 { dt } | Method::Euler { dt } => {
            if !(dt > 0.0 && dt.is_finite()) {
                return bad("dt", dt, "must be positive and finite");
            }
            let steps = ((o.t_end - o.t0) / dt - 1e-9).ceil().max(0.0);
            let grid = (1..=steps as u64).map(|k| if k == steps as u64 { o.t_end } else { o.t0 + k as f64 * dt });
            if let Method::Rk4 { .. } = o.method {
                let mut integ = Rk4::new(2 * n, dt).map_err(|e| SimError::Integrate { t: o.t0, source: e })?;
                run.go(&mut integ, &system, grid, &mut rec)?;
            } else {
                let mut integ =
                    SemiImplicitEuler::new(n, dt).map_err(|e| SimError::Integrate { t: o.t0, source: e })?;
                run.go(&mut integ, &system, grid, &mut rec)?;
            }
        }
        Method::Dopri5(opts) => {
            let mut stops: Vec<f64> =
                roads.iter().flat_map(|r| r.breakpoints(o.t0, o.t_end)).filter(|&b| b > o.t0 && b < o.t_end).collect();
            stops.sort_by(f64::total_cmp);
            stops.dedup();
            rec.trajectory.stops = stops.clone();
            stops.push(o.t_end);
            let mut integ = Dopri5::new(2 * n, opts).map_err(|e| SimError::Integrate { t: o.t0, source: e })?;
            run.go(&mut integ, &system, stops.into_iter(), &mut rec)?;
        }
    }
    Ok(rec.trajectory)
}

/// Fills the trajectory at the output times.
struct Recorder<'a, S, M, R> {
    system: ModelSystem<'a, S, M, R>,
    trajectory: Trajectory<S>,
    t0: f64,
    t_end: f64,
    interval: f64,
    /// Index of the next output time `t0 + next * interval`.
    next: u64,
    finished: bool,
    /// Buffers of one record, allocated once: recording allocates nothing per point.
    qdd: Vec<S>,
    out: Vec<S>,
    u: Vec<f64>,
}

impl<'a, S: Scalar, M: Model<S>, R: Road> Recorder<'a, S, M, R> {
    fn new(system: ModelSystem<'a, S, M, R>, o: &SimOptions, capacity: usize) -> Self {
        let info = system.model().info();
        Self {
            system,
            trajectory: Trajectory::new(info, capacity),
            t0: o.t0,
            t_end: o.t_end,
            interval: o.output_interval,
            next: 0,
            finished: false,
            qdd: vec![S::splat(0.0); info.coordinates.len()],
            out: vec![S::splat(0.0); info.outputs.len()],
            u: vec![0.0; 2 * info.inputs.len()],
        }
    }

    /// The next time to record, if any: the grid, then `t_end` unless the grid already hit it.
    fn next_time(&self) -> Option<f64> {
        if self.finished {
            return None;
        }
        let t = self.t0 + self.next as f64 * self.interval;
        // Grid points within a millionth of an interval of the end count as the end.
        if t >= self.t_end - 1e-6 * self.interval { Some(self.t_end) } else { Some(t) }
    }

    fn advance(&mut self, t: f64) {
        if t >= self.t_end {
            self.finished = true;
        }
        self.next += 1;
    }

    /// Records `x` at `t`; on failure, the error names the last accepted step `(t_ok, x_ok)`.
    fn record(&mut self, t: f64, x: &[S], t_ok: f64, x_ok: &[S]) -> Result<(), SimError> {
        let n = self.system.model().info().coordinates.len();
        let fail = |status: Status| SimError::ModelFailure { t: t_ok, state: flatten(x_ok), t_eval: t, status };
        let status = SecondOrderSystem::accelerations(&self.system, t, &x[..n], &x[n..], &mut self.qdd);
        if !status.is_ok() {
            return Err(fail(status));
        }
        let status = self.system.outputs(t, x, &mut self.out);
        if !status.is_ok() {
            return Err(fail(status));
        }
        let m = self.system.model().info().inputs.len();
        let (heights, slopes) = self.u.split_at_mut(m);
        self.system.inputs(t, heights, slopes);
        self.trajectory.push(t, x, &self.qdd, &self.out, &self.u);
        self.advance(t);
        Ok(())
    }
}

struct Run<'x, S> {
    t0: f64,
    x0: &'x [S],
    max_steps: u64,
}

impl<S: Scalar> Run<'_, S> {
    /// Steps through `stops` (ascending, ending at `t_end`), recording on the way.
    fn go<'a, I, M, R>(
        &mut self,
        integ: &mut I,
        system: &ModelSystem<'a, S, M, R>,
        stops: impl Iterator<Item = f64>,
        rec: &mut Recorder<'a, S, M, R>,
    ) -> Result<(), SimError>
    where
        I: Stepper<S, ModelSystem<'a, S, M, R>>,
        M: Model<S>,
        R: Road,
    {
        let fail = |integ: &I, e| SimError::from_integrate(e, integ.t(), flatten(integ.state()));
        integ.reset(system, self.t0, self.x0).map_err(|e| SimError::Integrate { t: self.t0, source: e })?;
        let mut buf = self.x0.to_vec();
        while let Some(t) = rec.next_time() {
            if t > self.t0 {
                break;
            }
            rec.record(t, self.x0, self.t0, self.x0)?;
        }
        for stop in stops {
            while integ.t() < stop {
                if integ.stats().steps >= self.max_steps {
                    return Err(SimError::TooManySteps {
                        t: integ.t(),
                        state: flatten(integ.state()),
                        max_steps: self.max_steps,
                    });
                }
                integ.step(system, stop).map_err(|e| fail(integ, e))?;
                while let Some(t) = rec.next_time() {
                    if t > integ.t() {
                        break;
                    }
                    integ.interpolate(t, &mut buf).map_err(|e| fail(integ, e))?;
                    rec.record(t, &buf, integ.t(), integ.state())?;
                }
            }
        }
        rec.trajectory.stats = integ.stats();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelInfo;
    use crate::models::QuarterCar;
    use crate::road::{Constant, Sine, Step, paper};
    use core::f64::consts::PI;

    fn dopri(rtol: f64, atol: f64) -> Method {
        Method::Dopri5(Dopri5Options::with_tolerances(rtol, atol))
    }

    #[test]
    fn undamped_quarter_car_follows_its_modes() {
        let car = QuarterCar { cs: 0.0, ..QuarterCar::<f64>::default() };
        let x0 = [0.02, -0.01, 0.0, 0.5];
        let road = [Constant { height: 0.0 }];
        for method in [Method::Rk4 { dt: 1e-4 }, dopri(1e-10, 1e-12)] {
            let opts = SimOptions { t_end: 2.0, method, output_interval: 0.01, ..SimOptions::default() };
            let tr = simulate(&car, &road, &x0, &opts).unwrap();
            assert_eq!(tr.len(), 201);
            let mut worst: f64 = 0.0;
            for i in 0..tr.len() {
                let exact = car.free_undamped_response(tr.t[i], x0);
                for (a, b) in tr.state(i).unwrap().iter().zip(exact) {
                    worst = worst.max((a - b).abs());
                }
            }
            // RK4 at dt = 1e-4 against a 90 rad/s wheel-hop mode: (w dt)^4 * w t / 120 per unit of
            // amplitude ~ 6e-9 m/s; DOPRI5 at rtol 1e-10 is below that.
            assert!(worst < 1e-7, "{method:?}: worst state error {worst}");
        }
    }

    #[test]
    fn quarter_car_reaches_the_analytic_harmonic_response() {
        let car = QuarterCar::<f64> { ct: 3100.0, ..QuarterCar::default() };
        let (amp, freq) = (0.01, 1.5);
        let road = [Sine::new(amp, freq, 0.0).unwrap()];
        let opts =
            SimOptions { t_end: 12.0, method: dopri(1e-10, 1e-13), output_interval: 0.005, ..Default::default() };
        let tr = simulate(&car, &road, &[0.0; 4], &opts).unwrap();
        let w = 2.0 * PI * freq;
        let [zs, zu] = car.frequency_response(w);
        // After 10 s the transients (slowest decay rate ~ 3.8 1/s) are below e^-38 of their start.
        let mut worst: f64 = 0.0;
        for i in 0..tr.len() {
            let t = tr.t[i];
            if t < 10.0 {
                continue;
            }
            let x = tr.state(i).unwrap();
            let es = amp * zs.amplitude * (w * t + zs.phase).sin();
            let eu = amp * zu.amplitude * (w * t + zu.phase).sin();
            worst = worst.max((x[0] - es).abs()).max((x[1] - eu).abs());
        }
        assert!(worst < 1e-8, "steady-state error {worst} m");
        // The tyre-force output equals kt (zr - zu) + ct (zr' - zu') from the recorded columns.
        let zr = tr.column("zr", 0).unwrap();
        let zr_dot = tr.column("zr_dot", 0).unwrap();
        let zu_c = tr.column("zu", 0).unwrap();
        let zu_dot = tr.column("zu_dot", 0).unwrap();
        let force = tr.column("tyre_force", 0).unwrap();
        for i in 0..tr.len() {
            let f = car.kt * (zr[i] - zu_c[i]) + car.ct * (zr_dot[i] - zu_dot[i]);
            assert!((f - force[i]).abs() < 1e-9 * car.kt);
        }
    }

    #[test]
    fn paper_road_steps_are_stops_and_the_car_settles_on_the_step() {
        let car = QuarterCar::<f64>::default();
        let road = [paper()];
        let opts = SimOptions { t_end: 30.0, method: dopri(1e-8, 1e-11), output_interval: 0.01, ..Default::default() };
        let tr = simulate(&car, &road, &[0.0; 4], &opts).unwrap();
        assert_eq!(tr.stops, vec![15.0, 15.01]);
        // Before the step nothing moves; 15 s later both masses sit on the 50 mm step (the slowest
        // mode decays like e^{-3.8 t}).
        let before = tr.t.iter().position(|&t| t >= 14.99).unwrap();
        assert!(tr.state(before).unwrap().iter().all(|v| v.abs() < 1e-12));
        let last = tr.state(tr.len() - 1).unwrap();
        let steady = car.steady_state(0.05);
        for (a, b) in last.iter().zip(steady) {
            assert!((a - b).abs() < 1e-9, "{last:?}");
        }
        assert_eq!(*tr.t.last().unwrap(), 30.0);
        // The road under the wheel was recorded too.
        assert_eq!(tr.input(tr.len() - 1).unwrap(), &[0.05, 0.0]);
    }

    #[test]
    fn fixed_step_methods_agree_with_the_adaptive_one() {
        let car = QuarterCar::<f64>::default();
        let road = [Step::cubic(0.1, 0.0, 0.2, 0.03).unwrap()];
        let base = SimOptions { t_end: 1.0, output_interval: 0.05, ..Default::default() };
        let reference = simulate(&car, &road, &[0.0; 4], &SimOptions { method: dopri(1e-11, 1e-14), ..base }).unwrap();
        let rk4 = simulate(&car, &road, &[0.0; 4], &SimOptions { method: Method::Rk4 { dt: 1e-4 }, ..base }).unwrap();
        let euler =
            simulate(&car, &road, &[0.0; 4], &SimOptions { method: Method::Euler { dt: 1e-5 }, ..base }).unwrap();
        assert_eq!(rk4.len(), 21);
        assert_eq!(euler.len(), 21);
        let diff = |a: &Trajectory<f64>| {
            (0..a.len())
                .flat_map(|i| a.state(i).unwrap().iter().zip(reference.state(i).unwrap()).map(|(x, y)| (x - y).abs()))
                .fold(0.0, f64::max)
        };
        // RK4 at 1e-4 s: well below a micrometre; Euler is first order, ~ dt * |x''| ~ 1e-5 * 30.
        assert!(diff(&rk4) < 1e-7, "rk4 {}", diff(&rk4));
        assert!(diff(&euler) < 1e-3, "euler {}", diff(&euler));
        assert_eq!(rk4.stats.steps, 10_000);
    }

    #[test]
    fn output_grid_ends_at_t_end_and_interpolates_between_steps() {
        let car = QuarterCar::<f64>::default();
        let road = [Constant { height: 0.0 }];
        let x0 = [0.01, 0.0, 0.0, 0.0];
        // Output every 0.3 s with steps of 0.001 s: points fall between steps (Hermite interpolation);
        // the last point is t_end = 1.0 even though it is off the output grid.
        let opts =
            SimOptions { t_end: 1.0, method: Method::Rk4 { dt: 1e-3 }, output_interval: 0.3, ..Default::default() };
        let tr = simulate(&car, &road, &x0, &opts).unwrap();
        assert_eq!(tr.t.len(), 5);
        for (a, b) in tr.t.iter().zip([0.0, 0.3, 0.6, 0.9, 1.0]) {
            assert!((a - b).abs() < 1e-12, "{:?}", tr.t);
        }
        let fine = simulate(&car, &road, &x0, &SimOptions { output_interval: 0.1, ..opts }).unwrap();
        let i = fine.t.iter().position(|&t| (t - 0.3).abs() < 1e-12).unwrap();
        for (a, b) in tr.state(1).unwrap().iter().zip(fine.state(i).unwrap()) {
            assert!((a - b).abs() < 1e-9);
        }
        let mut csv = Vec::new();
        tr.write_csv(&mut csv, 0).unwrap();
        let text = String::from_utf8(csv).unwrap();
        assert_eq!(
            text.lines().next().unwrap(),
            "t,zs,zu,zs_dot,zu_dot,zs_ddot,zu_ddot,suspension_deflection,tyre_deflection,tyre_force,zr,zr_dot"
        );
        assert_eq!(text.lines().count(), 6);
    }

    #[test]
    fn simd_lanes_are_the_scalar_runs_bit_for_bit_with_fixed_steps() {
        use wide::f64x4;
        let ks = [20000.0, 30000.0, 38404.0, 50000.0];
        let car4 = QuarterCar::<f64x4> { ks: f64x4::from(ks), ..QuarterCar::default() };
        let road = [paper()];
        let opts = SimOptions {
            t0: 14.9,
            t_end: 15.5,
            method: Method::Rk4 { dt: 1e-3 },
            output_interval: 0.01,
            ..Default::default()
        };
        let tr4 = simulate(&car4, &road, &[f64x4::splat(0.0); 4], &opts).unwrap();
        for (lane, &k) in ks.iter().enumerate() {
            let car = QuarterCar::<f64> { ks: k, ..QuarterCar::default() };
            let tr = simulate(&car, &road, &[0.0; 4], &opts).unwrap();
            for i in 0..tr.len() {
                assert_eq!(tr4.row(i, lane).unwrap(), tr.row(i, 0).unwrap(), "lane {lane}, row {i}");
            }
        }
        assert!(tr4.row(0, 4).is_none());
    }

    /// Fails (singular) once the sprung mass rises above 1 cm.
    struct Fragile(QuarterCar<f64>);
    impl Model<f64> for Fragile {
        const INFO: &'static ModelInfo = <QuarterCar<f64> as Model<f64>>::INFO;
        fn accelerations(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], qdd: &mut [f64]) -> Status {
            let s = self.0.accelerations(t, q, qd, u, ud, qdd);
            if q[0] > 0.01 { Status::SINGULAR } else { s }
        }
        fn outputs(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], out: &mut [f64]) -> Status {
            self.0.outputs(t, q, qd, u, ud, out)
        }
        fn param(&self, index: usize) -> f64 {
            self.0.param(index)
        }
        fn set_param(&mut self, index: usize, value: f64) {
            self.0.set_param(index, value)
        }
    }

    #[test]
    fn model_failures_stop_the_run_with_time_and_state() {
        let model = Fragile(QuarterCar::default());
        let road = [paper()];
        for method in [Method::Rk4 { dt: 1e-3 }, Method::Euler { dt: 1e-3 }, dopri(1e-8, 1e-11)] {
            let opts = SimOptions { t_end: 20.0, method, output_interval: 0.01, ..Default::default() };
            let err = simulate(&model, &road, &[0.0; 4], &opts).unwrap_err();
            let SimError::ModelFailure { t, ref state, t_eval, status } = err else {
                panic!("{method:?}: unexpected {err:?}");
            };
            assert_eq!(status, Status::SINGULAR);
            assert!(t > 15.0 && t < 16.0 && t_eval >= t, "{method:?}: t = {t}, t_eval = {t_eval}");
            assert_eq!(state.len(), 4);
            if t_eval == t {
                // Semi-implicit Euler evaluates only at the start of a step: the failing evaluation is
                // of the last accepted state itself.
                assert!(matches!(method, Method::Euler { .. }) && state[0] > 0.01, "{method:?}");
            } else {
                // The Runge-Kutta methods evaluate before accepting: the state kept is still valid.
                assert!(state[0] <= 0.01 && state[0] > 0.009, "{method:?}: zs = {}", state[0]);
            }
            assert!(err.to_string().contains("singular"));
        }
    }

    #[test]
    fn bad_arguments_are_errors() {
        let car = QuarterCar::<f64>::default();
        let road = [Constant { height: 0.0 }];
        let opts = SimOptions::default();
        assert_eq!(
            simulate(&car, &road, &[0.0; 3], &opts).unwrap_err(),
            SimError::StateLength { expected: 4, found: 3 }
        );
        let none: [Constant; 0] = [];
        assert_eq!(
            simulate(&car, &none, &[0.0; 4], &opts).unwrap_err(),
            SimError::InputCount { expected: 1, found: 0 }
        );
        let e = simulate(&car, &road, &[0.0; 4], &SimOptions { t_end: -1.0, ..opts }).unwrap_err();
        assert!(matches!(e, SimError::InvalidOption { name: "t_end", .. }));
        let e =
            simulate(&car, &road, &[0.0; 4], &SimOptions { method: Method::Euler { dt: 0.0 }, ..opts }).unwrap_err();
        assert!(matches!(e, SimError::InvalidOption { name: "dt", .. }));
        let e =
            simulate(&car, &road, &[0.0; 4], &SimOptions { output_interval: 1e-12, t_end: 1e3, ..opts }).unwrap_err();
        assert!(matches!(e, SimError::InvalidOption { name: "output_interval", .. }));
        let e = simulate(&car, &road, &[f64::NAN; 4], &SimOptions { method: Method::Rk4 { dt: 0.01 }, ..opts })
            .unwrap_err();
        assert!(matches!(e, SimError::ModelFailure { .. } | SimError::NonFinite { .. }), "{e:?}");
        let e = simulate(
            &car,
            &road,
            &[0.01, 0.0, 0.0, 0.0],
            &SimOptions { max_steps: 10, method: Method::Rk4 { dt: 0.01 }, ..opts },
        )
        .unwrap_err();
        assert!(matches!(e, SimError::TooManySteps { max_steps: 10, .. }), "{e:?}");
    }

    #[test]
    fn an_unstable_step_size_is_reported_as_non_finite_with_the_last_finite_state() {
        // Euler at 0.1 s is far beyond the stability limit of the 90 rad/s wheel hop (2 / w = 0.022 s).
        let car = QuarterCar::<f64>::default();
        let road = [Constant { height: 0.0 }];
        let opts =
            SimOptions { t_end: 1e4, method: Method::Euler { dt: 0.1 }, output_interval: 1.0, ..Default::default() };
        let e = simulate(&car, &road, &[0.01, 0.0, 0.0, 0.0], &opts).unwrap_err();
        let (t, state) = (e.t().unwrap(), e.state().unwrap().to_vec());
        assert!(matches!(e, SimError::NonFinite { .. } | SimError::ModelFailure { .. }), "{e:?}");
        assert!(t < 1e4 && state.iter().all(|v| v.is_finite()), "{t} {state:?}");
    }
}
