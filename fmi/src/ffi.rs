//! The FMI 2.0 functions at the C boundary, generic over the model: each checks its pointers, turns
//! them into references and slices, calls [`Instance`] inside `catch_unwind` and turns the result into
//! an `fmi2Status`, sending every failure's message to the importer's logger. [`crate::export_fmi2!`]
//! emits the `#[no_mangle]` functions that call these.
//!
//! Every function here is `unsafe`: its pointers come from the importer, who promises what FMI 2.0
//! asks (a component returned by `fmi2Instantiate` and not freed, arrays of the stated length). NULL
//! pointers are checked and refused; a panic never crosses the boundary (it becomes `fmi2Fatal`, and
//! the instance refuses every later call but `fmi2FreeInstance`).

// This module is the C boundary: reading the importer's pointers needs `unsafe`. Each block is one
// pointer operation with the contract it relies on.
#![allow(unsafe_code)]

use core::ffi::{CStr, c_char, c_int};
use std::ffi::CString;
use std::panic::{AssertUnwindSafe, catch_unwind};

use mechgen_runtime::Model;

use crate::description::{self, Config, LOG_CATEGORIES};
use crate::instance::{Failure, FmiResult, Instance, Kind, Snapshot};
use crate::types::{
    Boolean, CO_SIMULATION, CallbackFunctions, Component, ComponentEnvironment, EventInfo, FmiString, FmuState,
    LAST_SUCCESSFUL_TIME, Logger, MODEL_EXCHANGE, Status, TERMINATED, ValueReference,
};

/// What `fmi2Instantiate` allocates: the instance and what it needs to talk to its importer.
struct Handle<M> {
    instance: Instance<M>,
    name: CString,
    logger: Logger,
    env: ComponentEnvironment,
    logging_on: bool,
    /// Set when a panic was caught: the instance may be half-updated and is not used again.
    broken: bool,
}

/// Sends a message to the importer's logger, `%` escaped (the message is a printf format).
fn log_with(logger: Logger, env: ComponentEnvironment, name: &CStr, status: Status, message: &str) {
    let Some(logger) = logger else { return };
    let text = message.replace('%', "%%").replace('\0', " ");
    let (Ok(text), Ok(category)) = (CString::new(text), CString::new(status.category())) else { return };
    // SAFETY: the importer's logger (FMI 2.0 `fmi2CallbackLogger`), called with its environment and
    // NUL-terminated strings that outlive the call; the format has no conversion, so no argument follows.
    unsafe { logger(env, name.as_ptr(), status.code(), category.as_ptr(), text.as_ptr()) }
}

impl<M> Handle<M> {
    fn log(&self, status: Status, message: &str) {
        if status != Status::Ok || self.logging_on {
            log_with(self.logger, self.env, &self.name, status, message);
        }
    }
}

/// Runs `f` on the instance behind `c`: NULL is `fmi2Error` (nothing to log to), a failure is logged
/// and returned, a panic becomes `fmi2Fatal`.
///
/// # Safety
/// `c` is NULL or a component returned by `fmi2Instantiate` of this library for model `M`, not freed.
unsafe fn call<M>(c: Component, f: impl FnOnce(&mut Instance<M>) -> FmiResult) -> c_int {
    if c.is_null() {
        return Status::Error.code();
    }
    // SAFETY: non-NULL, so by the contract above a live `Handle<M>` from `instantiate::<M>`; the
    // importer calls one instance from one thread at a time (FMI 2.0), so the borrow is unique.
    let handle = unsafe { &mut *c.cast::<Handle<M>>() };
    if handle.broken {
        handle.log(Status::Fatal, "the instance was stopped by an earlier internal error; free it");
        return Status::Fatal.code();
    }
    let result = catch_unwind(AssertUnwindSafe(|| f(&mut handle.instance)));
    match result {
        Ok(Ok(())) => Status::Ok.code(),
        Ok(Err(failure)) => {
            handle.log(failure.status, &failure.message);
            failure.status.code()
        }
        Err(_) => {
            handle.broken = true;
            handle.log(Status::Fatal, "internal error: a panic was caught at the FMI boundary");
            Status::Fatal.code()
        }
    }
}

/// A read-only array of `n` entries; NULL is refused unless `n` is 0.
///
/// # Safety
/// `p` is NULL or points to `n` initialised values that stay valid and unchanged during the call.
unsafe fn array<'a, T>(p: *const T, n: usize, what: &str) -> FmiResult<&'a [T]> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(Failure::error(format!("{what} is NULL but {n} entries were announced")));
    }
    if n.checked_mul(size_of::<T>()).is_none_or(|b| b > isize::MAX as usize) {
        return Err(Failure::error(format!("{what}: {n} entries cannot be an array")));
    }
    // SAFETY: non-NULL and `n` entries long by the contract; the size fits in `isize`.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// A writable array of `n` entries; NULL is refused unless `n` is 0.
///
/// # Safety
/// `p` is NULL or points to `n` values writable during the call and not otherwise accessed.
unsafe fn array_mut<'a, T>(p: *mut T, n: usize, what: &str) -> FmiResult<&'a mut [T]> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(Failure::error(format!("{what} is NULL but {n} entries were announced")));
    }
    if n.checked_mul(size_of::<T>()).is_none_or(|b| b > isize::MAX as usize) {
        return Err(Failure::error(format!("{what}: {n} entries cannot be an array")));
    }
    // SAFETY: non-NULL, `n` entries long and exclusively ours during the call by the contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// A C string, or `None` for NULL or text that is not UTF-8.
///
/// # Safety
/// `p` is NULL or a NUL-terminated string valid during the call.
unsafe fn text(p: FmiString) -> Option<String> {
    if p.is_null() {
        return None;
    }
    // SAFETY: non-NULL and NUL-terminated by the contract.
    unsafe { CStr::from_ptr(p) }.to_str().ok().map(str::to_owned)
}

/// `fmi2GetTypesPlatform`.
pub fn types_platform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
pub fn version() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: NULL (with a message to the logger when there is one) for a NULL callback
/// structure or name, a kind this FMU does not provide, or a GUID that is not this FMU's.
///
/// # Safety
/// The strings are NULL or NUL-terminated; `functions` is NULL or points to an
/// `fmi2CallbackFunctions` (copied: it need not outlive the call).
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate<M: Model<f64> + Clone + Default>(
    config: &Config,
    instance_name: FmiString,
    fmu_type: c_int,
    fmu_guid: FmiString,
    _fmu_resource_location: FmiString,
    functions: *const CallbackFunctions,
    _visible: Boolean,
    logging_on: Boolean,
) -> Component {
    if functions.is_null() {
        return core::ptr::null_mut();
    }
    // SAFETY: non-NULL and pointing to the importer's callback structure by the contract; read by copy.
    let callbacks = unsafe { functions.read() };
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: the strings are NULL or NUL-terminated by the contract.
        let (name, guid) = unsafe { (text(instance_name), text(fmu_guid)) };
        let fail = |message: String| {
            let shown = CString::new(name.clone().unwrap_or_default()).unwrap_or_default();
            log_with(callbacks.logger, callbacks.component_environment, &shown, Status::Error, &message);
            core::ptr::null_mut()
        };
        let Some(name) = name.clone() else {
            return fail("fmi2Instantiate: the instance name is NULL or not UTF-8".into());
        };
        let kind = match fmu_type {
            MODEL_EXCHANGE if config.kinds.model_exchange() => Kind::ModelExchange,
            CO_SIMULATION if config.kinds.co_simulation() => Kind::CoSimulation,
            MODEL_EXCHANGE | CO_SIMULATION => {
                return fail(format!("fmi2Instantiate: this FMU does not provide fmi2Type {fmu_type}"));
            }
            other => return fail(format!("fmi2Instantiate: unknown fmi2Type {other}")),
        };
        let expected = match description::guid(M::INFO, config) {
            Ok(g) => g,
            Err(e) => return fail(format!("fmi2Instantiate: {e}")),
        };
        if guid.as_deref() != Some(expected.as_str()) {
            return fail(format!(
                "fmi2Instantiate: GUID {} is not this FMU's {expected} (a modelDescription.xml of another build?)",
                guid.as_deref().unwrap_or("(NULL)")
            ));
        }
        let Ok(c_name) = CString::new(name) else {
            return fail("fmi2Instantiate: the instance name holds a NUL".into());
        };
        let handle = Handle {
            instance: Instance::<M>::new(kind, *config),
            name: c_name,
            logger: callbacks.logger,
            env: callbacks.component_environment,
            logging_on: logging_on != 0,
            broken: false,
        };
        Box::into_raw(Box::new(handle)).cast::<core::ffi::c_void>()
    }));
    result.unwrap_or(core::ptr::null_mut())
}

/// `fmi2FreeInstance`.
///
/// # Safety
/// `c` is NULL or a component of this library for model `M` not yet freed; it is not used again.
pub unsafe fn free_instance<M>(c: Component) {
    if c.is_null() {
        return;
    }
    // SAFETY: by the contract `c` came from `Box::into_raw` in `instantiate::<M>` and is freed once.
    let handle = unsafe { Box::from_raw(c.cast::<Handle<M>>()) };
    // Dropping plain data cannot unwind; the result is ignored on that ground.
    let _ = catch_unwind(AssertUnwindSafe(move || drop(handle)));
}

/// `fmi2SetDebugLogging`: on or off, for the categories named (all when none is).
///
/// # Safety
/// `c` is NULL or a live component of this library for model `M`; `categories` is NULL or `n` strings.
pub unsafe fn set_debug_logging<M>(c: Component, logging_on: Boolean, n: usize, categories: *const FmiString) -> c_int {
    if c.is_null() {
        return Status::Error.code();
    }
    // SAFETY: `categories` is NULL or `n` entries by the contract.
    let names = match unsafe { array(categories, n, "categories") } {
        Ok(names) => names.to_vec(),
        Err(f) => return log_failure::<M>(c, &f),
    };
    for p in names {
        // SAFETY: each entry is NULL or NUL-terminated by the contract.
        let name = unsafe { text(p) };
        if !name.as_deref().is_some_and(|n| LOG_CATEGORIES.iter().any(|(c, _)| *c == n)) {
            let known: Vec<&str> = LOG_CATEGORIES.iter().map(|(c, _)| *c).collect();
            let message =
                format!("unknown log category {} (known: {})", name.as_deref().unwrap_or("(NULL)"), known.join(", "));
            return log_failure::<M>(c, &Failure::error(message));
        }
    }
    // SAFETY: non-NULL component by the contract of `call`.
    let handle = unsafe { &mut *c.cast::<Handle<M>>() };
    handle.logging_on = logging_on != 0;
    Status::Ok.code()
}

/// Logs a failure found before the instance was reached.
fn log_failure<M>(c: Component, failure: &Failure) -> c_int {
    // SAFETY: callers pass a non-NULL component of this library (the contract of `call`).
    let handle = unsafe { &*c.cast::<Handle<M>>() };
    handle.log(failure.status, &failure.message);
    failure.status.code()
}

macro_rules! forward {
    ($(#[$doc:meta])* $name:ident ( $($arg:ident : $ty:ty),* ) => |$inst:ident| $body:expr) => {
        $(#[$doc])*
        ///
        /// # Safety
        /// `c` is NULL or a live component of this library for model `M`; array arguments point to
        /// as many entries as their lengths say (NULL allowed for length 0).
        pub unsafe fn $name<M: Model<f64> + Clone + Default>(c: Component, $($arg: $ty),*) -> c_int {
            let body = |$inst: &mut Instance<M>| -> FmiResult { $body };
            // SAFETY: forwarded contract of this function.
            unsafe { call::<M>(c, body) }
        }
    };
}

forward!(
    /// `fmi2SetupExperiment`.
    setup_experiment(_tolerance_defined: Boolean, _tolerance: f64, start_time: f64, _stop_time_defined: Boolean, _stop_time: f64)
        => |i| i.setup_experiment(start_time)
);
forward!(
    /// `fmi2EnterInitializationMode`.
    enter_initialization_mode() => |i| i.enter_initialization_mode()
);
forward!(
    /// `fmi2ExitInitializationMode`.
    exit_initialization_mode() => |i| i.exit_initialization_mode()
);
forward!(
    /// `fmi2Terminate`.
    terminate() => |i| i.terminate()
);
forward!(
    /// `fmi2Reset`.
    reset() => |i| {
        i.reset();
        Ok(())
    }
);
forward!(
    /// `fmi2GetReal`.
    get_real(vr: *const ValueReference, nvr: usize, value: *mut f64) => |i| {
        // SAFETY: the arrays' contract is this function's.
        let (vrs, values) = unsafe { (array(vr, nvr, "vr")?, array_mut(value, nvr, "value")?) };
        i.get_real(vrs, values)
    }
);
forward!(
    /// `fmi2SetReal`.
    set_real(vr: *const ValueReference, nvr: usize, value: *const f64) => |i| {
        // SAFETY: the arrays' contract is this function's.
        let (vrs, values) = unsafe { (array(vr, nvr, "vr")?, array(value, nvr, "value")?) };
        i.set_real(vrs, values)
    }
);
forward!(
    /// `fmi2GetInteger`, `fmi2GetBoolean`, `fmi2SetInteger`, `fmi2SetBoolean`, `fmi2GetString`,
    /// `fmi2SetString`: the model has only Real variables, so any value reference is unknown.
    no_variables(vr: *const ValueReference, nvr: usize, value: *const core::ffi::c_void) => |_i| {
        // SAFETY: the arrays' contract is this function's.
        let vrs = unsafe { array(vr, nvr, "vr")? };
        if !vrs.is_empty() && value.is_null() {
            return Err(Failure::error(format!("value is NULL but {nvr} entries were announced")));
        }
        match vrs.first() {
            Some(v) => Err(Failure::error(format!("unknown value reference {v}: this model has only Real variables"))),
            None => Ok(()),
        }
    }
);
forward!(
    /// `fmi2SetRealInputDerivatives`.
    set_real_input_derivatives(vr: *const ValueReference, nvr: usize, order: *const c_int, value: *const f64) => |i| {
        // SAFETY: the arrays' contract is this function's.
        let (vrs, orders, values) =
            unsafe { (array(vr, nvr, "vr")?, array(order, nvr, "order")?, array(value, nvr, "value")?) };
        i.set_real_input_derivatives(vrs, orders, values)
    }
);
forward!(
    /// `fmi2GetRealOutputDerivatives`: not provided (`maxOutputDerivativeOrder` is 0).
    get_real_output_derivatives(_vr: *const ValueReference, _nvr: usize, _order: *const c_int, _value: *mut f64) => |_i| {
        Err(Failure::error("fmi2GetRealOutputDerivatives: this FMU provides no output derivatives (maxOutputDerivativeOrder = 0)"))
    }
);
forward!(
    /// `fmi2DoStep`.
    do_step(current_communication_point: f64, communication_step_size: f64, _no_set_prior: Boolean) => |i| {
        i.do_step(current_communication_point, communication_step_size)
    }
);
forward!(
    /// `fmi2CancelStep`: steps are never asynchronous, so there is nothing to cancel.
    cancel_step() => |_i| Err(Failure::error("fmi2CancelStep: steps are never pending in this FMU"))
);
forward!(
    /// `fmi2GetStatus`, `fmi2GetIntegerStatus`, `fmi2GetStringStatus`: no status of these kinds.
    no_status(kind: c_int, value: *mut core::ffi::c_void) => |_i| {
        if value.is_null() {
            return Err(Failure::error("value is NULL"));
        }
        Err(Failure::discard(format!("status kind {kind} is not provided: steps are never asynchronous")))
    }
);
forward!(
    /// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime`.
    get_real_status(kind: c_int, value: *mut f64) => |i| {
        // SAFETY: one writable entry by this function's contract.
        let value = unsafe { array_mut(value, 1, "value")? };
        match kind {
            LAST_SUCCESSFUL_TIME => {
                value[0] = i.last_successful_time()?;
                Ok(())
            }
            other => Err(Failure::discard(format!("Real status kind {other} is not provided"))),
        }
    }
);
forward!(
    /// `fmi2GetBooleanStatus`: `fmi2Terminated`.
    get_boolean_status(kind: c_int, value: *mut Boolean) => |i| {
        // SAFETY: one writable entry by this function's contract.
        let value = unsafe { array_mut(value, 1, "value")? };
        match kind {
            TERMINATED => {
                value[0] = Boolean::from(i.terminated()?);
                Ok(())
            }
            other => Err(Failure::discard(format!("Boolean status kind {other} is not provided"))),
        }
    }
);
forward!(
    /// `fmi2SetTime`.
    set_time(time: f64) => |i| i.set_time(time)
);
forward!(
    /// `fmi2SetContinuousStates`.
    set_continuous_states(x: *const f64, nx: usize) => |i| {
        // SAFETY: the array's contract is this function's.
        let x = unsafe { array(x, nx, "x")? };
        i.set_continuous_states(x)
    }
);
forward!(
    /// `fmi2GetContinuousStates`.
    get_continuous_states(x: *mut f64, nx: usize) => |i| {
        // SAFETY: the array's contract is this function's.
        let x = unsafe { array_mut(x, nx, "x")? };
        i.get_continuous_states(x)
    }
);
forward!(
    /// `fmi2GetNominalsOfContinuousStates`.
    get_nominals(x: *mut f64, nx: usize) => |i| {
        // SAFETY: the array's contract is this function's.
        let x = unsafe { array_mut(x, nx, "x_nominal")? };
        i.get_nominals(x)
    }
);
forward!(
    /// `fmi2GetDerivatives`.
    get_derivatives(dx: *mut f64, nx: usize) => |i| {
        // SAFETY: the array's contract is this function's.
        let dx = unsafe { array_mut(dx, nx, "derivatives")? };
        i.get_derivatives(dx)
    }
);
forward!(
    /// `fmi2GetEventIndicators`.
    get_event_indicators(_indicators: *mut f64, ni: usize) => |i| i.get_event_indicators(ni)
);
forward!(
    /// `fmi2EnterEventMode`.
    enter_event_mode() => |i| i.enter_event_mode()
);
forward!(
    /// `fmi2NewDiscreteStates`.
    new_discrete_states(info: *mut EventInfo) => |i| {
        // SAFETY: one writable entry by this function's contract.
        let info = unsafe { array_mut(info, 1, "fmi2EventInfo")? };
        info[0] = i.new_discrete_states()?;
        Ok(())
    }
);
forward!(
    /// `fmi2EnterContinuousTimeMode`.
    enter_continuous_time_mode() => |i| i.enter_continuous_time_mode()
);
forward!(
    /// `fmi2CompletedIntegratorStep`.
    completed_integrator_step(_no_set_prior: Boolean, enter_event_mode: *mut Boolean, terminate_simulation: *mut Boolean) => |i| {
        // SAFETY: one writable entry each by this function's contract.
        let (event, end) =
            unsafe { (array_mut(enter_event_mode, 1, "enterEventMode")?, array_mut(terminate_simulation, 1, "terminateSimulation")?) };
        i.completed_integrator_step()?;
        event[0] = 0;
        end[0] = 0;
        Ok(())
    }
);
forward!(
    /// `fmi2GetFMUstate`: a new state, or the one `*state` already holds overwritten.
    get_fmu_state(state: *mut FmuState) => |i| {
        // SAFETY: one writable entry by this function's contract.
        let slot = unsafe { array_mut(state, 1, "FMUstate")? };
        let snapshot = i.snapshot();
        if slot[0].is_null() {
            slot[0] = Box::into_raw(Box::new(snapshot)).cast();
        } else {
            // SAFETY: a non-NULL `*state` is one this function returned for this model (FMI 2.0).
            unsafe { *slot[0].cast::<Snapshot<M>>() = snapshot };
        }
        Ok(())
    }
);
forward!(
    /// `fmi2SetFMUstate`.
    set_fmu_state(state: FmuState) => |i| {
        if state.is_null() {
            return Err(Failure::error("fmi2SetFMUstate: the FMU state is NULL"));
        }
        // SAFETY: a non-NULL state is one `get_fmu_state` returned for this model and not yet freed.
        let snapshot = unsafe { &*state.cast::<Snapshot<M>>() };
        i.restore(snapshot)
    }
);
forward!(
    /// `fmi2FreeFMUstate`: frees `*state` and sets it to NULL.
    free_fmu_state(state: *mut FmuState) => |_i| {
        // SAFETY: one writable entry by this function's contract.
        let slot = unsafe { array_mut(state, 1, "FMUstate")? };
        if !slot[0].is_null() {
            // SAFETY: a non-NULL state is one `get_fmu_state` returned for this model, freed once.
            drop(unsafe { Box::from_raw(slot[0].cast::<Snapshot<M>>()) });
            slot[0] = core::ptr::null_mut();
        }
        Ok(())
    }
);
forward!(
    /// `fmi2SerializedFMUstateSize`, `fmi2SerializeFMUstate`, `fmi2DeSerializeFMUstate`: not provided
    /// (`canSerializeFMUstate` is false).
    no_serialization() => |_i| Err(Failure::error("this FMU cannot serialize its state (canSerializeFMUstate = false)"))
);
forward!(
    /// `fmi2GetDirectionalDerivative`: not provided (`providesDirectionalDerivative` is false).
    no_directional_derivative() => |_i| {
        Err(Failure::error("this FMU provides no directional derivatives (providesDirectionalDerivative = false)"))
    }
);
