//! FMI 2.0 for mechgen solvers: any [`mechgen_runtime::Model<f64>`] becomes a Functional Mock-up Unit
//! for Co-Simulation (fixed-step RK4 with the model's fused step) and Model Exchange (the coordinates
//! and velocities as continuous states).
//!
//! - [`export_fmi2!`] emits the `fmi2…` C functions, with the exact FMI 2.0 signatures, into the
//!   `cdylib` crate that invokes it (one model per library):
//!   `mechgen_fmi::export_fmi2!(mechgen_generated::mcpherson_paper::Params<f64>, mechgen_fmi::Config {
//!   kinds: mechgen_fmi::Kinds::Both, step: 1e-3 });`
//! - [`model_description_xml`] writes the matching `modelDescription.xml`, [`guid`] its GUID (a hash of
//!   the description), [`model_identifier`] the library's name.
//! - [`fmu_archive`] (feature `package`) zips the description and the library into the `.fmu`.
//!
//! The variables and their value references are listed in [`variables`]; `docs/fmu.md` describes the
//! inputs, their derivatives, the Co-Simulation step and the errors.

pub mod description;
pub mod ffi;
pub mod instance;
#[cfg(feature = "package")]
pub mod package;
pub mod types;
pub mod units;
pub mod variables;

pub use description::{Config, DescriptionError, Kinds, guid, model_description_xml, model_identifier};
pub use instance::{Failure, Instance, Kind, Mode};
#[cfg(feature = "package")]
pub use package::{FmuSources, fmu_archive};

/// Emits the FMI 2.0 functions (`fmi2Instantiate`, `fmi2DoStep`, `fmi2GetDerivatives`, … all of
/// fmi2Functions.h) for the model type `$model` (a `Model<f64> + Clone + Default`) with the
/// [`Config`] `$config`, as `#[no_mangle] extern "C"` functions of the invoking crate. Invoke it once,
/// in a `cdylib` crate.
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty, $config:expr $(,)?) => {
        #[allow(unsafe_code, non_snake_case, clippy::missing_safety_doc)]
        const _: () = {
            use ::core::ffi::{c_char, c_int, c_void};
            use $crate::ffi;
            use $crate::types::{
                Boolean, CallbackFunctions, Component, EventInfo, FmiString, FmuState, ValueReference,
            };
            type Model = $model;
            const CONFIG: $crate::Config = $config;

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                ffi::types_platform()
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetVersion() -> *const c_char {
                ffi::version()
            }
            // SAFETY (every function below): the importer's pointers are forwarded to `ffi`, whose
            // functions check NULL and rely on the FMI 2.0 contract for the rest.
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: Component,
                logging_on: Boolean,
                n_categories: usize,
                categories: *const FmiString,
            ) -> c_int {
                unsafe { ffi::set_debug_logging::<Model>(c, logging_on, n_categories, categories) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Instantiate(
                instance_name: FmiString,
                fmu_type: c_int,
                fmu_guid: FmiString,
                fmu_resource_location: FmiString,
                functions: *const CallbackFunctions,
                visible: Boolean,
                logging_on: Boolean,
            ) -> Component {
                unsafe {
                    ffi::instantiate::<Model>(
                        &CONFIG,
                        instance_name,
                        fmu_type,
                        fmu_guid,
                        fmu_resource_location,
                        functions,
                        visible,
                        logging_on,
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
                unsafe { ffi::free_instance::<Model>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: Component,
                tolerance_defined: Boolean,
                tolerance: f64,
                start_time: f64,
                stop_time_defined: Boolean,
                stop_time: f64,
            ) -> c_int {
                unsafe {
                    ffi::setup_experiment::<Model>(
                        c,
                        tolerance_defined,
                        tolerance,
                        start_time,
                        stop_time_defined,
                        stop_time,
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Component) -> c_int {
                unsafe { ffi::enter_initialization_mode::<Model>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Component) -> c_int {
                unsafe { ffi::exit_initialization_mode::<Model>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Terminate(c: Component) -> c_int {
                unsafe { ffi::terminate::<Model>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Reset(c: Component) -> c_int {
                unsafe { ffi::reset::<Model>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetReal(
                c: Component,
                vr: *const ValueReference,
                nvr: usize,
                value: *mut f64,
            ) -> c_int {
                unsafe { ffi::get_real::<Model>(c, vr, nvr, value) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: Component,
                vr: *const ValueReference,
                nvr: usize,
                value: *mut c_int,
            ) -> c_int {
                unsafe { ffi::no_variables::<Model>(c, vr, nvr, value.cast::<c_void>()) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: Component,
                vr: *const ValueReference,
                nvr: usize,
                value: *mut Boolean,
            ) -> c_int {
                unsafe { ffi::no_variables::<Model>(c, vr, nvr, value.cast::<c_void>()) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetString(
                c: Component,
                vr: *const ValueReference,
                nvr: usize,
                value: *mut FmiString,
            ) -> c_int {
                unsafe { ffi::no_variables::<Model>(c, vr, nvr, value.cast::<c_void>()) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetReal(
                c: Component,
                vr: *const ValueReference,
                nvr: usize,
                value: *const f64,
            ) -> c_int {
                unsafe { ffi::set_real::<Model>(c, vr, nvr, value) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: Component,
                vr: *const ValueReference,
                nvr: usize,
                value: *const c_int,
            ) -> c_int {
                unsafe { ffi::no_variables::<Model>(c, vr, nvr, value.cast::<c_void>()) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: Component,
                vr: *const ValueReference,
                nvr: usize,
                value: *const Boolean,
            ) -> c_int {
                unsafe { ffi::no_variables::<Model>(c, vr, nvr, value.cast::<c_void>()) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetString(
                c: Component,
                vr: *const ValueReference,
                nvr: usize,
                value: *const FmiString,
            ) -> c_int {
                unsafe { ffi::no_variables::<Model>(c, vr, nvr, value.cast::<c_void>()) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, state: *mut FmuState) -> c_int {
                unsafe { ffi::get_fmu_state::<Model>(c, state) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: Component, state: FmuState) -> c_int {
                unsafe { ffi::set_fmu_state::<Model>(c, state) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, state: *mut FmuState) -> c_int {
                unsafe { ffi::free_fmu_state::<Model>(c, state) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: Component,
                _state: FmuState,
                _size: *mut usize,
            ) -> c_int {
                unsafe { ffi::no_serialization::<Model>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: Component,
                _state: FmuState,
                _bytes: *mut c_char,
                _size: usize,
            ) -> c_int {
                unsafe { ffi::no_serialization::<Model>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: Component,
                _bytes: *const c_char,
                _size: usize,
                _state: *mut FmuState,
            ) -> c_int {
                unsafe { ffi::no_serialization::<Model>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: Component,
                _unknown: *const ValueReference,
                _n_unknown: usize,
                _known: *const ValueReference,
                _n_known: usize,
                _dv_known: *const f64,
                _dv_unknown: *mut f64,
            ) -> c_int {
                unsafe { ffi::no_directional_derivative::<Model>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterEventMode(c: Component) -> c_int {
                unsafe { ffi::enter_event_mode::<Model>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2NewDiscreteStates(c: Component, info: *mut EventInfo) -> c_int {
                unsafe { ffi::new_discrete_states::<Model>(c, info) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: Component) -> c_int {
                unsafe { ffi::enter_continuous_time_mode::<Model>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
                c: Component,
                no_set_prior: Boolean,
                enter_event_mode: *mut Boolean,
                terminate_simulation: *mut Boolean,
            ) -> c_int {
                unsafe {
                    ffi::completed_integrator_step::<Model>(c, no_set_prior, enter_event_mode, terminate_simulation)
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetTime(c: Component, time: f64) -> c_int {
                unsafe { ffi::set_time::<Model>(c, time) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetContinuousStates(c: Component, x: *const f64, nx: usize) -> c_int {
                unsafe { ffi::set_continuous_states::<Model>(c, x, nx) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetDerivatives(c: Component, derivatives: *mut f64, nx: usize) -> c_int {
                unsafe { ffi::get_derivatives::<Model>(c, derivatives, nx) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetEventIndicators(c: Component, indicators: *mut f64, ni: usize) -> c_int {
                unsafe { ffi::get_event_indicators::<Model>(c, indicators, ni) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetContinuousStates(c: Component, x: *mut f64, nx: usize) -> c_int {
                unsafe { ffi::get_continuous_states::<Model>(c, x, nx) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
                c: Component,
                x_nominal: *mut f64,
                nx: usize,
            ) -> c_int {
                unsafe { ffi::get_nominals::<Model>(c, x_nominal, nx) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: Component,
                vr: *const ValueReference,
                nvr: usize,
                order: *const c_int,
                value: *const f64,
            ) -> c_int {
                unsafe { ffi::set_real_input_derivatives::<Model>(c, vr, nvr, order, value) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: Component,
                vr: *const ValueReference,
                nvr: usize,
                order: *const c_int,
                value: *mut f64,
            ) -> c_int {
                unsafe { ffi::get_real_output_derivatives::<Model>(c, vr, nvr, order, value) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DoStep(
                c: Component,
                current_communication_point: f64,
                communication_step_size: f64,
                no_set_prior: Boolean,
            ) -> c_int {
                unsafe { ffi::do_step::<Model>(c, current_communication_point, communication_step_size, no_set_prior) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2CancelStep(c: Component) -> c_int {
                unsafe { ffi::cancel_step::<Model>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStatus(c: Component, kind: c_int, value: *mut c_int) -> c_int {
                unsafe { ffi::no_status::<Model>(c, kind, value.cast::<c_void>()) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealStatus(c: Component, kind: c_int, value: *mut f64) -> c_int {
                unsafe { ffi::get_real_status::<Model>(c, kind, value) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Component, kind: c_int, value: *mut c_int) -> c_int {
                unsafe { ffi::no_status::<Model>(c, kind, value.cast::<c_void>()) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Component, kind: c_int, value: *mut Boolean) -> c_int {
                unsafe { ffi::get_boolean_status::<Model>(c, kind, value) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStringStatus(c: Component, kind: c_int, value: *mut FmiString) -> c_int {
                unsafe { ffi::no_status::<Model>(c, kind, value.cast::<c_void>()) }
            }
        };
    };
}
