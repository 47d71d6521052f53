//! One FMU instance in safe Rust: the FMI 2.0 state machine, the variables, the Co-Simulation step
//! (fixed-step RK4 with the model's fused step) and the Model Exchange state and derivatives. The C
//! functions of [`crate::ffi`] only check pointers and call these methods.
//!
//! Every method either does what was asked or returns a [`Failure`] and leaves the instance as it was
//! (a Co-Simulation step that fails part-way keeps the state of its last successful sub-step, reported
//! by `fmi2LastSuccessfulTime`).

use mechgen_runtime::Model;

use crate::description::Config;
use crate::types::{EventInfo, Status};
use crate::variables::{Layout, Var};

/// The interface an instance was created for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `fmi2ModelExchange`.
    ModelExchange,
    /// `fmi2CoSimulation`.
    CoSimulation,
}

/// The states of the FMI 2.0 state machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// After `fmi2Instantiate` or `fmi2Reset`.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    Initialization,
    /// Co-Simulation: ready for `fmi2DoStep`.
    StepComplete,
    /// Co-Simulation: the last step failed (`fmi2Discard`); only inspection, `fmi2Terminate`,
    /// `fmi2Reset` and `fmi2SetFMUstate` remain.
    StepFailed,
    /// Model Exchange: event mode.
    Event,
    /// Model Exchange: continuous-time mode.
    ContinuousTime,
    /// After `fmi2Terminate`.
    Terminated,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Instantiated => "instantiated",
            Mode::Initialization => "initialization mode",
            Mode::StepComplete => "step complete",
            Mode::StepFailed => "step failed",
            Mode::Event => "event mode",
            Mode::ContinuousTime => "continuous-time mode",
            Mode::Terminated => "terminated",
        }
    }
}

/// A refused or failed call: the status to return and the message for the logger.
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    /// `fmi2Error` (a wrong call), `fmi2Discard` (a model evaluation that failed) or `fmi2Fatal`.
    pub status: Status,
    /// One line.
    pub message: String,
}

impl Failure {
    /// An `fmi2Error`.
    pub fn error(message: impl Into<String>) -> Failure {
        Failure { status: Status::Error, message: message.into() }
    }
    /// An `fmi2Discard`.
    pub fn discard(message: impl Into<String>) -> Failure {
        Failure { status: Status::Discard, message: message.into() }
    }
}

/// What a call returns: a value or a failure.
pub type FmiResult<T = ()> = Result<T, Failure>;

/// Everything an FMU state (`fmi2GetFMUstate`) saves: the instance's values, not its configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot<M> {
    model: M,
    mode: Mode,
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    /// The input variables: the inputs then their rates (value references `U(0)..`, `Ud(0)..`).
    inputs: Vec<f64>,
    /// First derivatives given by `fmi2SetRealInputDerivatives` for the next step, per input variable.
    input_slopes: Vec<Option<f64>>,
    /// Model Exchange: the time at which each input's value holds (it follows its rate from there).
    input_times: Vec<f64>,
    last_successful_time: f64,
    terminated: bool,
}

/// Accelerations and outputs at the current values, computed on demand.
#[derive(Clone, Debug)]
struct Evaluated {
    qdd: Vec<f64>,
    out: Vec<f64>,
}

/// An FMU instance of the model `M`.
#[derive(Clone, Debug)]
pub struct Instance<M> {
    kind: Kind,
    config: Config,
    layout: Layout,
    defaults: M,
    now: Snapshot<M>,
    cache: Option<Evaluated>,
}

impl<M: Model<f64> + Clone + Default> Instance<M> {
    /// A new instance at the declared defaults, at rest at zero, in [`Mode::Instantiated`].
    pub fn new(kind: Kind, config: Config) -> Instance<M> {
        let defaults = M::default();
        let layout = Layout::of(M::INFO);
        Instance { kind, config, layout, now: Self::initial(&defaults, &layout), defaults, cache: None }
    }

    fn initial(defaults: &M, layout: &Layout) -> Snapshot<M> {
        Snapshot {
            model: defaults.clone(),
            mode: Mode::Instantiated,
            t: 0.0,
            q: vec![0.0; layout.n],
            qd: vec![0.0; layout.n],
            inputs: vec![0.0; 2 * layout.m],
            input_slopes: vec![None; 2 * layout.m],
            input_times: vec![0.0; layout.m],
            last_successful_time: 0.0,
            terminated: false,
        }
    }

    /// The interface.
    pub fn kind(&self) -> Kind {
        self.kind
    }

    /// The state of the state machine.
    pub fn mode(&self) -> Mode {
        self.now.mode
    }

    /// The current time.
    pub fn time(&self) -> f64 {
        self.now.t
    }

    /// The model with its current parameters.
    pub fn model(&self) -> &M {
        &self.now.model
    }

    fn require(&self, call: &str, allowed: &[Mode]) -> FmiResult {
        if allowed.contains(&self.now.mode) {
            return Ok(());
        }
        let list: Vec<&str> = allowed.iter().map(|m| m.name()).collect();
        Err(Failure::error(format!("{call} is not allowed in {} (only in {})", self.now.mode.name(), list.join(", "))))
    }

    fn require_kind(&self, call: &str, kind: Kind) -> FmiResult {
        if self.kind == kind {
            return Ok(());
        }
        let name = |k: Kind| match k {
            Kind::ModelExchange => "Model Exchange",
            Kind::CoSimulation => "Co-Simulation",
        };
        Err(Failure::error(format!("{call} is a {} function; this instance is {}", name(kind), name(self.kind))))
    }

    fn variable(&self, vr: u32) -> FmiResult<Var> {
        self.layout.var(vr).ok_or_else(|| {
            Failure::error(format!(
                "unknown value reference {vr} (this model's Real variables are 0..={})",
                self.layout.count().saturating_sub(1)
            ))
        })
    }

    /// `fmi2SetupExperiment`: the start time (the tolerance and stop time are not used: RK4 has a fixed
    /// step, and Model Exchange leaves tolerances to the importer's solver).
    pub fn setup_experiment(&mut self, start_time: f64) -> FmiResult {
        self.require("fmi2SetupExperiment", &[Mode::Instantiated])?;
        if !start_time.is_finite() {
            return Err(Failure::error(format!("the start time {start_time} is not finite")));
        }
        self.now.t = start_time;
        self.now.input_times.fill(start_time);
        self.now.last_successful_time = start_time;
        self.cache = None;
        Ok(())
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> FmiResult {
        self.require("fmi2EnterInitializationMode", &[Mode::Instantiated])?;
        self.now.mode = Mode::Initialization;
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: into step complete (Co-Simulation) or event mode (Model
    /// Exchange). Refused with `fmi2Discard` when the model cannot be evaluated at the initial state
    /// (a pose that fails there).
    pub fn exit_initialization_mode(&mut self) -> FmiResult {
        self.require("fmi2ExitInitializationMode", &[Mode::Initialization])?;
        self.evaluate()?;
        self.now.mode = match self.kind {
            Kind::CoSimulation => Mode::StepComplete,
            Kind::ModelExchange => Mode::Event,
        };
        self.now.last_successful_time = self.now.t;
        Ok(())
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> FmiResult {
        self.require("fmi2Terminate", &[Mode::StepComplete, Mode::StepFailed, Mode::Event, Mode::ContinuousTime])?;
        self.now.mode = Mode::Terminated;
        Ok(())
    }

    /// `fmi2Reset`: back to the state after `fmi2Instantiate` (declared defaults, at rest at zero).
    pub fn reset(&mut self) {
        self.now = Self::initial(&self.defaults, &self.layout);
        self.cache = None;
    }

    /// The inputs and their rates that the model sees at time `t`: [`Self::cs_inputs_at`] or
    /// [`Self::me_inputs_at`].
    fn inputs_now(&self, t: f64, u: &mut [f64], ud: &mut [f64]) {
        match self.kind {
            Kind::CoSimulation => self.cs_inputs_at(t, t, u, ud),
            Kind::ModelExchange => self.me_inputs_at(t, u, ud),
        }
    }

    /// Model Exchange: each input follows its rate variable from the time its value was set (a
    /// first-order hold; with the value set at the current time, it is that value), and its rate is
    /// the rate variable.
    fn me_inputs_at(&self, t: f64, u: &mut [f64], ud: &mut [f64]) {
        let m = self.layout.m;
        let s = &self.now;
        for j in 0..m {
            let rate = s.inputs[m + j];
            u[j] = s.inputs[j] + rate * (t - s.input_times[j]);
            ud[j] = rate;
        }
    }

    /// The inputs and their rates at time `t` inside a Co-Simulation step that started at `t0`: each
    /// input goes along its given first derivative; an input's rate is that derivative when one was
    /// given, else the rate variable (itself along its derivative).
    fn cs_inputs_at(&self, t0: f64, t: f64, u: &mut [f64], ud: &mut [f64]) {
        let m = self.layout.m;
        let s = &self.now;
        for j in 0..m {
            let slope = s.input_slopes[j];
            u[j] = s.inputs[j] + slope.unwrap_or(0.0) * (t - t0);
            ud[j] = match slope {
                Some(d) => d,
                None => s.inputs[m + j] + s.input_slopes[m + j].unwrap_or(0.0) * (t - t0),
            };
        }
    }

    /// Accelerations and outputs at the current time, state and inputs (cached until something
    /// changes); `fmi2Discard` when the model fails there.
    fn evaluate(&mut self) -> FmiResult<&Evaluated> {
        if self.cache.is_none() {
            let Layout { n, m, k, .. } = self.layout;
            let (mut u, mut ud) = (vec![0.0; m], vec![0.0; m]);
            let t = self.now.t;
            self.inputs_now(t, &mut u, &mut ud);
            let mut qdd = vec![0.0; n];
            let mut out = vec![0.0; k];
            let s = &self.now;
            let status = s.model.accelerations_and_outputs(t, &s.q, &s.qd, &u, &ud, &mut qdd, &mut out);
            if !status.is_ok() || !qdd.iter().chain(&out).all(|v| v.is_finite()) {
                let what = if status.is_ok() { "non-finite result" } else { status.name() };
                return Err(Failure::discard(format!(
                    "the model cannot be evaluated at t = {t}: {what} (state q = {:?}, q_dot = {:?})",
                    s.q, s.qd
                )));
            }
            self.cache = Some(Evaluated { qdd, out });
        }
        self.cache.as_ref().ok_or_else(|| Failure::error("internal: evaluation cache is empty"))
    }

    /// `fmi2GetReal`: every value reference, in order, into `values` (same length).
    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> FmiResult {
        let vars = vrs.iter().map(|&vr| self.variable(vr)).collect::<FmiResult<Vec<Var>>>()?;
        let needs_model = vars.iter().any(|v| matches!(v, Var::Qdd(_) | Var::Out(_)));
        let evaluated = if needs_model { Some(self.evaluate()?.clone()) } else { None };
        let s = &self.now;
        for (slot, var) in values.iter_mut().zip(vars) {
            *slot = match var {
                Var::Time => s.t,
                Var::Q(i) => s.q[i],
                Var::Qd(i) => s.qd[i],
                Var::U(j) => s.inputs[j],
                Var::Ud(j) => s.inputs[self.layout.m + j],
                Var::Param(l) => s.model.param(l),
                Var::Qdd(i) => evaluated.as_ref().map_or(f64::NAN, |e| e.qdd[i]),
                Var::Out(o) => evaluated.as_ref().map_or(f64::NAN, |e| e.out[o]),
            };
        }
        Ok(())
    }

    /// `fmi2SetReal`: all or nothing (every value reference and value is checked first).
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> FmiResult {
        let mode = self.now.mode;
        let name = |var: Var| crate::variables::name(M::INFO, var);
        let mut checked = Vec::with_capacity(vrs.len());
        for (&vr, &value) in vrs.iter().zip(values) {
            let var = self.variable(vr)?;
            if !value.is_finite() {
                return Err(Failure::error(format!("{} = {value} is refused: values must be finite", name(var))));
            }
            let allowed: &[Mode] = match var {
                Var::Q(_) | Var::Qd(_) => &[Mode::Instantiated, Mode::Initialization],
                Var::U(_) | Var::Ud(_) => {
                    &[Mode::Instantiated, Mode::Initialization, Mode::StepComplete, Mode::Event, Mode::ContinuousTime]
                }
                Var::Param(_) => &[Mode::Instantiated, Mode::Initialization, Mode::StepComplete, Mode::Event],
                Var::Time | Var::Qdd(_) | Var::Out(_) => {
                    return Err(Failure::error(format!("{} is computed by the FMU and cannot be set", name(var))));
                }
            };
            if !allowed.contains(&mode) {
                return Err(Failure::error(format!("{} cannot be set in {}", name(var), mode.name())));
            }
            if let Var::Param(l) = var
                && let Some(p) = M::INFO.parameters.get(l)
            {
                p.check(value).map_err(|e| Failure::error(e.to_string()))?;
            }
            checked.push((var, value));
        }
        let m = self.layout.m;
        let s = &mut self.now;
        for (var, value) in checked {
            match var {
                Var::Q(i) => s.q[i] = value,
                Var::Qd(i) => s.qd[i] = value,
                Var::U(j) => {
                    s.inputs[j] = value;
                    s.input_slopes[j] = None;
                    s.input_times[j] = s.t;
                }
                Var::Ud(j) => {
                    // The input keeps the value it has reached along the old rate.
                    s.inputs[j] += s.inputs[m + j] * (s.t - s.input_times[j]);
                    s.input_times[j] = s.t;
                    s.inputs[m + j] = value;
                    s.input_slopes[m + j] = None;
                }
                Var::Param(l) => s.model.set_param(l, value),
                Var::Time | Var::Qdd(_) | Var::Out(_) => {}
            }
        }
        self.cache = None;
        Ok(())
    }

    /// `fmi2SetRealInputDerivatives` (Co-Simulation): first derivatives of inputs for the next step
    /// (order 1 only; the derivatives hold for one `fmi2DoStep`, and setting the input's value clears
    /// its derivative).
    pub fn set_real_input_derivatives(&mut self, vrs: &[u32], orders: &[i32], values: &[f64]) -> FmiResult {
        self.require_kind("fmi2SetRealInputDerivatives", Kind::CoSimulation)?;
        self.require("fmi2SetRealInputDerivatives", &[Mode::Instantiated, Mode::Initialization, Mode::StepComplete])?;
        let m = self.layout.m;
        let mut checked = Vec::with_capacity(vrs.len());
        for ((&vr, &order), &value) in vrs.iter().zip(orders).zip(values) {
            let slot = match self.variable(vr)? {
                Var::U(j) => j,
                Var::Ud(j) => m + j,
                other => {
                    let name = crate::variables::name(M::INFO, other);
                    return Err(Failure::error(format!("{name} is not an input; only inputs take derivatives")));
                }
            };
            if order != 1 {
                return Err(Failure::error(format!(
                    "derivative order {order} is refused: the FMU interpolates inputs linearly (order 1 only)"
                )));
            }
            if !value.is_finite() {
                return Err(Failure::error(format!("the input derivative {value} is refused: values must be finite")));
            }
            checked.push((slot, value));
        }
        for (slot, value) in checked {
            self.now.input_slopes[slot] = Some(value);
        }
        Ok(())
    }

    /// `fmi2DoStep`: from `t = tc` to `tc + h` in `ceil(h / step)` equal RK4 sub-steps, the inputs
    /// going along their given derivatives. A sub-step at which the model fails ends the step with
    /// `fmi2Discard`, the state left at the last successful sub-step (`fmi2LastSuccessfulTime`) and
    /// `fmi2Terminated` true.
    pub fn do_step(&mut self, tc: f64, h: f64) -> FmiResult {
        self.require_kind("fmi2DoStep", Kind::CoSimulation)?;
        self.require("fmi2DoStep", &[Mode::StepComplete])?;
        if !(tc.is_finite() && h.is_finite() && h > 0.0) {
            return Err(Failure::error(format!(
                "fmi2DoStep needs a finite communication point and a positive finite step, not {tc} and {h}"
            )));
        }
        let t = self.now.t;
        if (tc - t).abs() > 1e-9 * t.abs().max(h).max(1.0) {
            return Err(Failure::error(format!(
                "the communication point {tc} is not the FMU's time {t} (use fmi2SetFMUstate to go back)"
            )));
        }
        // The slack keeps a step of k sub-steps from becoming k + 1 by rounding: a communication step
        // between two times near 15 s carries an absolute error of a few 1e-15 s, so `h / step` can
        // exceed k by some 1e-12 (the runtime's fixed-step driver allows the same 1e-9).
        let count = (h / self.config.step - 1e-9).ceil().clamp(1.0, 1e9) as u64;
        let dt = h / count as f64;
        let m = self.layout.m;
        let mut u = [vec![0.0; m], vec![0.0; m], vec![0.0; m]];
        let mut ud = [vec![0.0; m], vec![0.0; m], vec![0.0; m]];
        let mut q = self.now.q.clone();
        let mut qd = self.now.qd.clone();
        let mut result = Ok(());
        let mut reached = tc;
        for i in 0..count {
            let t0 = tc + dt * i as f64;
            let t1 = if i + 1 == count { tc + h } else { tc + dt * (i + 1) as f64 };
            let step = t1 - t0;
            for (k, at) in [t0, t0 + 0.5 * step, t1].into_iter().enumerate() {
                self.cs_inputs_at(tc, at, &mut u[k], &mut ud[k]);
            }
            let (q0, qd0) = (q.clone(), qd.clone());
            let status =
                self.now.model.step_rk4(t0, step, &mut q, &mut qd, [&u[0], &u[1], &u[2]], [&ud[0], &ud[1], &ud[2]]);
            if !status.is_ok() || !q.iter().chain(&qd).all(|v| v.is_finite()) {
                let what = if status.is_ok() { "non-finite state" } else { status.name() };
                (q, qd) = (q0, qd0);
                result = Err(Failure::discard(format!(
                    "the RK4 sub-step from t = {t0} to {t1} failed: {what}; the FMU stays at t = {t0}"
                )));
                break;
            }
            reached = t1;
        }
        let s = &mut self.now;
        s.q = q;
        s.qd = qd;
        s.t = reached;
        s.last_successful_time = reached;
        s.input_slopes.iter_mut().for_each(|d| *d = None);
        self.cache = None;
        if result.is_err() {
            s.mode = Mode::StepFailed;
            s.terminated = true;
            // Inputs are held at their step-start values; the importer sets new ones for a later step.
        }
        result
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`.
    pub fn last_successful_time(&self) -> FmiResult<f64> {
        self.require_kind("fmi2GetRealStatus", Kind::CoSimulation)?;
        Ok(self.now.last_successful_time)
    }

    /// `fmi2GetBooleanStatus(fmi2Terminated)`: true after a step that failed.
    pub fn terminated(&self) -> FmiResult<bool> {
        self.require_kind("fmi2GetBooleanStatus", Kind::CoSimulation)?;
        Ok(self.now.terminated)
    }

    /// `fmi2SetTime` (Model Exchange).
    pub fn set_time(&mut self, t: f64) -> FmiResult {
        self.require_kind("fmi2SetTime", Kind::ModelExchange)?;
        self.require("fmi2SetTime", &[Mode::Event, Mode::ContinuousTime])?;
        if !t.is_finite() {
            return Err(Failure::error(format!("the time {t} is not finite")));
        }
        self.now.t = t;
        self.cache = None;
        Ok(())
    }

    fn check_states(&self, call: &str, nx: usize) -> FmiResult {
        self.require_kind(call, Kind::ModelExchange)?;
        if nx != 2 * self.layout.n {
            return Err(Failure::error(format!("{call} with nx = {nx}; this model has {} states", 2 * self.layout.n)));
        }
        Ok(())
    }

    /// `fmi2SetContinuousStates`: `x = [q, q_dot]`.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> FmiResult {
        self.check_states("fmi2SetContinuousStates", x.len())?;
        self.require("fmi2SetContinuousStates", &[Mode::Event, Mode::ContinuousTime])?;
        if let Some(v) = x.iter().find(|v| !v.is_finite()) {
            return Err(Failure::error(format!("the continuous state {v} is refused: states must be finite")));
        }
        let n = self.layout.n;
        self.now.q.copy_from_slice(&x[..n]);
        self.now.qd.copy_from_slice(&x[n..]);
        self.cache = None;
        Ok(())
    }

    const STATE_MODES: [Mode; 4] = [Mode::Initialization, Mode::Event, Mode::ContinuousTime, Mode::Terminated];

    /// `fmi2GetContinuousStates`.
    pub fn get_continuous_states(&self, x: &mut [f64]) -> FmiResult {
        self.check_states("fmi2GetContinuousStates", x.len())?;
        self.require("fmi2GetContinuousStates", &Self::STATE_MODES)?;
        let n = self.layout.n;
        x[..n].copy_from_slice(&self.now.q);
        x[n..].copy_from_slice(&self.now.qd);
        Ok(())
    }

    /// `fmi2GetNominalsOfContinuousStates`: 1 for every state.
    pub fn get_nominals(&self, x: &mut [f64]) -> FmiResult {
        self.check_states("fmi2GetNominalsOfContinuousStates", x.len())?;
        x.fill(1.0);
        Ok(())
    }

    /// `fmi2GetDerivatives`: `[q_dot, q_ddot]`; `fmi2Discard` when the model fails at the state.
    pub fn get_derivatives(&mut self, dx: &mut [f64]) -> FmiResult {
        self.check_states("fmi2GetDerivatives", dx.len())?;
        self.require("fmi2GetDerivatives", &Self::STATE_MODES)?;
        let n = self.layout.n;
        let qdd = self.evaluate()?.qdd.clone();
        dx[..n].copy_from_slice(&self.now.qd);
        dx[n..].copy_from_slice(&qdd);
        Ok(())
    }

    /// `fmi2GetEventIndicators`: the model has none.
    pub fn get_event_indicators(&self, ni: usize) -> FmiResult {
        self.require_kind("fmi2GetEventIndicators", Kind::ModelExchange)?;
        if ni != 0 {
            return Err(Failure::error(format!("fmi2GetEventIndicators with ni = {ni}; this model has none")));
        }
        Ok(())
    }

    /// `fmi2EnterEventMode`.
    pub fn enter_event_mode(&mut self) -> FmiResult {
        self.require_kind("fmi2EnterEventMode", Kind::ModelExchange)?;
        self.require("fmi2EnterEventMode", &[Mode::Event, Mode::ContinuousTime])?;
        self.now.mode = Mode::Event;
        Ok(())
    }

    /// `fmi2NewDiscreteStates`: nothing discrete, no time events.
    pub fn new_discrete_states(&mut self) -> FmiResult<EventInfo> {
        self.require_kind("fmi2NewDiscreteStates", Kind::ModelExchange)?;
        self.require("fmi2NewDiscreteStates", &[Mode::Event])?;
        Ok(EventInfo::default())
    }

    /// `fmi2EnterContinuousTimeMode`.
    pub fn enter_continuous_time_mode(&mut self) -> FmiResult {
        self.require_kind("fmi2EnterContinuousTimeMode", Kind::ModelExchange)?;
        self.require("fmi2EnterContinuousTimeMode", &[Mode::Event])?;
        self.now.mode = Mode::ContinuousTime;
        Ok(())
    }

    /// `fmi2CompletedIntegratorStep`: never asks for an event or the end.
    pub fn completed_integrator_step(&mut self) -> FmiResult {
        self.require_kind("fmi2CompletedIntegratorStep", Kind::ModelExchange)?;
        self.require("fmi2CompletedIntegratorStep", &[Mode::ContinuousTime])?;
        Ok(())
    }

    /// `fmi2GetFMUstate`: a copy of the instance's values.
    pub fn snapshot(&self) -> Snapshot<M> {
        self.now.clone()
    }

    /// `fmi2SetFMUstate`: back to a copy taken from an instance of the same model.
    pub fn restore(&mut self, snapshot: &Snapshot<M>) -> FmiResult {
        let l = self.layout;
        if snapshot.q.len() != l.n || snapshot.inputs.len() != 2 * l.m || snapshot.input_times.len() != l.m {
            return Err(Failure::error("the FMU state does not belong to this model"));
        }
        self.now = snapshot.clone();
        self.cache = None;
        Ok(())
    }
}
