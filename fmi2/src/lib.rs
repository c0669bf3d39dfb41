//! The FMI 2.0 C types (`fmi2TypesPlatform.h`, platform "default") and the function types of
//! the Co-Simulation interface (`fmi2FunctionTypes.h`), defined once: gearphase-fmu exports
//! functions of exactly these types (checked at compile time in its `ffi` module),
//! gearphase-master and the ABI tests load symbols as these types.
//!
//! Names follow the standard's: `fmi2Component` is [`Fmi2Component`], the function type
//! `fmi2DoStepTYPE` is [`Fmi2DoStep`]. Status and enumeration values are the C enums' values.

#![no_std]
#![forbid(unsafe_code)]

use core::ffi::{c_char, c_int, c_uint, c_void};

/// fmi2Component: an instance, opaque to the master.
pub type Fmi2Component = *mut c_void;
/// fmi2ComponentEnvironment: the master's pointer handed back to its callbacks.
pub type Fmi2ComponentEnvironment = *mut c_void;
/// fmi2FMUstate: a saved instance state, opaque to the master.
pub type Fmi2FmuState = *mut c_void;
/// fmi2ValueReference.
pub type Fmi2ValueReference = c_uint;
/// fmi2Boolean (`fmi2True` 1, `fmi2False` 0).
pub type Fmi2Boolean = c_int;
/// fmi2Status: fmi2OK 0, fmi2Warning 1, fmi2Discard 2, fmi2Error 3, fmi2Fatal 4, fmi2Pending 5.
pub type Fmi2Status = c_int;
/// fmi2Type: fmi2ModelExchange 0 or fmi2CoSimulation 1.
pub type Fmi2Type = c_int;
/// fmi2StatusKind (`fmi2DoStepStatus` 0 ... `fmi2Terminated` 3).
pub type Fmi2StatusKind = c_int;

/// fmi2OK.
pub const STATUS_OK: Fmi2Status = 0;
/// fmi2Warning.
pub const STATUS_WARNING: Fmi2Status = 1;
/// fmi2Discard.
pub const STATUS_DISCARD: Fmi2Status = 2;
/// fmi2Error.
pub const STATUS_ERROR: Fmi2Status = 3;
/// fmi2Fatal.
pub const STATUS_FATAL: Fmi2Status = 4;
/// fmi2Pending.
pub const STATUS_PENDING: Fmi2Status = 5;
/// fmi2ModelExchange.
pub const MODEL_EXCHANGE: Fmi2Type = 0;
/// fmi2CoSimulation.
pub const CO_SIMULATION: Fmi2Type = 1;

/// fmi2CallbackLogger: environment, instance name, status, category, printf format, arguments.
pub type Fmi2CallbackLogger = Option<
    unsafe extern "C" fn(
        Fmi2ComponentEnvironment,
        *const c_char,
        Fmi2Status,
        *const c_char,
        *const c_char,
        ...
    ),
>;

/// fmi2CallbackFunctions.
#[repr(C)]
pub struct Fmi2CallbackFunctions {
    /// Logger.
    pub logger: Fmi2CallbackLogger,
    /// allocateMemory (calloc's contract).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// freeMemory.
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// stepFinished (asynchronous doStep only).
    pub step_finished: Option<unsafe extern "C" fn(Fmi2ComponentEnvironment, Fmi2Status)>,
    /// Passed back to the callbacks.
    pub component_environment: Fmi2ComponentEnvironment,
}

/// fmi2GetTypesPlatformTYPE and fmi2GetVersionTYPE.
pub type Fmi2GetString = unsafe extern "C" fn() -> *const c_char;
/// fmi2InstantiateTYPE: instance name, type, GUID, resource location URI, callbacks, visible,
/// logging on.
pub type Fmi2Instantiate = unsafe extern "C" fn(
    *const c_char,
    Fmi2Type,
    *const c_char,
    *const c_char,
    *const Fmi2CallbackFunctions,
    Fmi2Boolean,
    Fmi2Boolean,
) -> Fmi2Component;
/// fmi2FreeInstanceTYPE.
pub type Fmi2FreeInstance = unsafe extern "C" fn(Fmi2Component);
/// fmi2SetDebugLoggingTYPE: logging on, number of categories, categories.
pub type Fmi2SetDebugLogging =
    unsafe extern "C" fn(Fmi2Component, Fmi2Boolean, usize, *const *const c_char) -> Fmi2Status;
/// fmi2SetupExperimentTYPE: tolerance defined, tolerance, start time, stop time defined, stop
/// time.
pub type Fmi2SetupExperiment =
    unsafe extern "C" fn(Fmi2Component, Fmi2Boolean, f64, f64, Fmi2Boolean, f64) -> Fmi2Status;
/// fmi2EnterInitializationModeTYPE, fmi2ExitInitializationModeTYPE, fmi2TerminateTYPE,
/// fmi2ResetTYPE and fmi2CancelStepTYPE: calls on the instance alone.
pub type Fmi2Simple = unsafe extern "C" fn(Fmi2Component) -> Fmi2Status;
/// fmi2GetRealTYPE.
pub type Fmi2GetReal =
    unsafe extern "C" fn(Fmi2Component, *const Fmi2ValueReference, usize, *mut f64) -> Fmi2Status;
/// fmi2GetIntegerTYPE and fmi2GetBooleanTYPE.
pub type Fmi2GetInteger =
    unsafe extern "C" fn(Fmi2Component, *const Fmi2ValueReference, usize, *mut c_int) -> Fmi2Status;
/// fmi2GetStringTYPE.
pub type Fmi2GetStringValues = unsafe extern "C" fn(
    Fmi2Component,
    *const Fmi2ValueReference,
    usize,
    *mut *const c_char,
) -> Fmi2Status;
/// fmi2SetRealTYPE.
pub type Fmi2SetReal =
    unsafe extern "C" fn(Fmi2Component, *const Fmi2ValueReference, usize, *const f64) -> Fmi2Status;
/// fmi2SetIntegerTYPE and fmi2SetBooleanTYPE.
pub type Fmi2SetInteger = unsafe extern "C" fn(
    Fmi2Component,
    *const Fmi2ValueReference,
    usize,
    *const c_int,
) -> Fmi2Status;
/// fmi2SetStringTYPE.
pub type Fmi2SetString = unsafe extern "C" fn(
    Fmi2Component,
    *const Fmi2ValueReference,
    usize,
    *const *const c_char,
) -> Fmi2Status;
/// fmi2GetFMUstateTYPE.
pub type Fmi2GetFmuState = unsafe extern "C" fn(Fmi2Component, *mut Fmi2FmuState) -> Fmi2Status;
/// fmi2SetFMUstateTYPE.
pub type Fmi2SetFmuState = unsafe extern "C" fn(Fmi2Component, Fmi2FmuState) -> Fmi2Status;
/// fmi2FreeFMUstateTYPE.
pub type Fmi2FreeFmuState = unsafe extern "C" fn(Fmi2Component, *mut Fmi2FmuState) -> Fmi2Status;
/// fmi2SerializedFMUstateSizeTYPE.
pub type Fmi2SerializedFmuStateSize =
    unsafe extern "C" fn(Fmi2Component, Fmi2FmuState, *mut usize) -> Fmi2Status;
/// fmi2SerializeFMUstateTYPE.
pub type Fmi2SerializeFmuState =
    unsafe extern "C" fn(Fmi2Component, Fmi2FmuState, *mut c_char, usize) -> Fmi2Status;
/// fmi2DeSerializeFMUstateTYPE.
pub type Fmi2DeSerializeFmuState =
    unsafe extern "C" fn(Fmi2Component, *const c_char, usize, *mut Fmi2FmuState) -> Fmi2Status;
/// fmi2DoStepTYPE: current communication point, step size, no set FMU state prior.
pub type Fmi2DoStep = unsafe extern "C" fn(Fmi2Component, f64, f64, Fmi2Boolean) -> Fmi2Status;
/// fmi2GetStatusTYPE and fmi2GetBooleanStatusTYPE / fmi2GetIntegerStatusTYPE.
pub type Fmi2GetStatus =
    unsafe extern "C" fn(Fmi2Component, Fmi2StatusKind, *mut c_int) -> Fmi2Status;
/// fmi2GetRealStatusTYPE.
pub type Fmi2GetRealStatus =
    unsafe extern "C" fn(Fmi2Component, Fmi2StatusKind, *mut f64) -> Fmi2Status;
/// fmi2GetStringStatusTYPE.
pub type Fmi2GetStringStatus =
    unsafe extern "C" fn(Fmi2Component, Fmi2StatusKind, *mut *const c_char) -> Fmi2Status;
/// fmi2GetDirectionalDerivativeTYPE: unknowns' references and count, knowns' references and
/// count, the knowns' seed, the unknowns' sensitivity (out).
pub type Fmi2GetDirectionalDerivative = unsafe extern "C" fn(
    Fmi2Component,
    *const Fmi2ValueReference,
    usize,
    *const Fmi2ValueReference,
    usize,
    *const f64,
    *mut f64,
) -> Fmi2Status;
/// fmi2SetRealInputDerivativesTYPE: references, count, derivative orders, values.
pub type Fmi2SetRealInputDerivatives = unsafe extern "C" fn(
    Fmi2Component,
    *const Fmi2ValueReference,
    usize,
    *const c_int,
    *const f64,
) -> Fmi2Status;
/// fmi2GetRealOutputDerivativesTYPE: references, count, derivative orders, values (out).
pub type Fmi2GetRealOutputDerivatives = unsafe extern "C" fn(
    Fmi2Component,
    *const Fmi2ValueReference,
    usize,
    *const c_int,
    *mut f64,
) -> Fmi2Status;
