//! The C types of the FMI 2.0 interface (fmi2TypesPlatform.h and fmi2FunctionTypes.h), as Rust
//! declares them: the status and kind enumerations as `c_int` constants, the callbacks and the event
//! information structure with the C layout.

use core::ffi::{c_char, c_int, c_uint, c_void};

/// `fmi2Component`: the instance handle the importer passes back on every call.
pub type Component = *mut c_void;
/// `fmi2ComponentEnvironment`: the importer's pointer handed back to its logger.
pub type ComponentEnvironment = *mut c_void;
/// `fmi2FMUstate`: a saved instance state.
pub type FmuState = *mut c_void;
/// `fmi2ValueReference`.
pub type ValueReference = c_uint;
/// `fmi2Boolean` (`fmi2True` = 1, `fmi2False` = 0).
pub type Boolean = c_int;
/// `fmi2String`.
pub type FmiString = *const c_char;

/// `fmi2Status`: the result of a call.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[repr(i32)]
pub enum Status {
    /// `fmi2OK`: all well.
    Ok = 0,
    /// `fmi2Warning`: things are not quite right, the computation can continue.
    Warning = 1,
    /// `fmi2Discard`: the call could not be carried out for this state or step (a model evaluation
    /// failed); the instance is unchanged by it and usable.
    Discard = 2,
    /// `fmi2Error`: the call was wrong (a NULL pointer, an unknown value reference, a call in the wrong
    /// state, a non-finite value); it had no effect.
    Error = 3,
    /// `fmi2Fatal`: the instance can no longer be used (an internal error was caught at the boundary).
    Fatal = 4,
    /// `fmi2Pending`: never returned (no asynchronous steps).
    Pending = 5,
}

impl Status {
    /// The C value.
    pub fn code(self) -> c_int {
        self as c_int
    }
    /// The log category of messages sent with this status (declared in modelDescription.xml).
    pub fn category(self) -> &'static str {
        match self {
            Status::Ok | Status::Pending => "logAll",
            Status::Warning => "logStatusWarning",
            Status::Discard => "logStatusDiscard",
            Status::Error => "logStatusError",
            Status::Fatal => "logStatusFatal",
        }
    }
}

/// `fmi2Type` value `fmi2ModelExchange`.
pub const MODEL_EXCHANGE: c_int = 0;
/// `fmi2Type` value `fmi2CoSimulation`.
pub const CO_SIMULATION: c_int = 1;

/// `fmi2StatusKind` value `fmi2DoStepStatus`.
pub const DO_STEP_STATUS: c_int = 0;
/// `fmi2StatusKind` value `fmi2PendingStatus`.
pub const PENDING_STATUS: c_int = 1;
/// `fmi2StatusKind` value `fmi2LastSuccessfulTime`.
pub const LAST_SUCCESSFUL_TIME: c_int = 2;
/// `fmi2StatusKind` value `fmi2Terminated`.
pub const TERMINATED: c_int = 3;

/// `fmi2CallbackLogger`: `(environment, instanceName, status, category, message, ...)`; the message
/// is a printf format (this crate escapes every `%` of its messages, so no argument follows).
pub type Logger = Option<
    unsafe extern "C" fn(
        env: ComponentEnvironment,
        instance_name: FmiString,
        status: c_int,
        category: FmiString,
        message: FmiString,
        ...
    ),
>;

/// `fmi2CallbackFunctions`, as the importer passes it to `fmi2Instantiate`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct CallbackFunctions {
    /// The logger (may be NULL: messages are then dropped).
    pub logger: Logger,
    /// `allocateMemory` (not used: the instance allocates with Rust's allocator).
    pub allocate_memory: Option<unsafe extern "C" fn(n: usize, size: usize) -> *mut c_void>,
    /// `freeMemory` (not used).
    pub free_memory: Option<unsafe extern "C" fn(p: *mut c_void)>,
    /// `stepFinished` (not used: steps are never asynchronous).
    pub step_finished: Option<unsafe extern "C" fn(env: ComponentEnvironment, status: c_int)>,
    /// The importer's pointer handed back to the logger.
    pub component_environment: ComponentEnvironment,
}

/// `fmi2EventInfo`, filled by `fmi2NewDiscreteStates`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventInfo {
    /// `newDiscreteStatesNeeded`.
    pub new_discrete_states_needed: Boolean,
    /// `terminateSimulation`.
    pub terminate_simulation: Boolean,
    /// `nominalsOfContinuousStatesChanged`.
    pub nominals_of_continuous_states_changed: Boolean,
    /// `valuesOfContinuousStatesChanged`.
    pub values_of_continuous_states_changed: Boolean,
    /// `nextEventTimeDefined`.
    pub next_event_time_defined: Boolean,
    /// `nextEventTime`.
    pub next_event_time: f64,
}
