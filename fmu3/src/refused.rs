//! The FMI 3.0 functions of interfaces and capabilities GearPair does not offer (Model
//! Exchange's continuous states and event indicators, event mode, clocks, configuration of
//! derivatives) and the getters and setters of variable types it has none of: each exported
//! with the standard's signature and returning fmi3Error with a logged reason.

// The exported functions are the standard's (fmi3Functions.h documents each).
#![allow(
    missing_docs,
    non_snake_case,
    clippy::missing_safety_doc,
    clippy::too_many_arguments
)]

use std::ffi::{c_char, c_int};

use crate::ffi::{with, Fmi3Boolean, Fmi3Instance, Fmi3ValueReference};
use gearphase_fmu::cabi::slice;
use gearphase_fmu::instance::Status;

/// The body of a function of an interface or capability GearPair does not offer: fmi3Error,
/// with `$why` logged (a null instance gets fmi3Error and no log).
macro_rules! refuse {
    ($c:expr, $name:literal, $why:expr) => {
        // SAFETY: the function's FMI contract: `$c` is null or a live instance.
        unsafe { unsupported($c, $name, $why) }
    };
}

/// The body of a getter or setter of a variable type GearPair has none of: fmi3Error naming
/// the first value reference (none is of that type).
macro_rules! no_variables {
    ($c:expr, $name:literal, $ty:literal, $vr:expr, $nvr:expr) => {
        // SAFETY: the function's FMI contract: `$c` is null or a live instance, `$vr` null or
        // `$nvr` readable value references.
        unsafe { no_variables_of($c, $name, $ty, $vr, $nvr) }
    };
}

/// A function of an interface or capability GearPair does not offer.
unsafe fn unsupported(c: Fmi3Instance, what: &str, why: &str) -> c_int {
    // SAFETY: `c` per the FMI contract.
    unsafe {
        with(c, |i| {
            i.error(&format!("{what} is not supported by GearPair: {why}"))
        })
    }
}

/// A getter or setter of a type GearPair has no variables of: fine for no value references,
/// an error naming the first one otherwise.
unsafe fn no_variables_of(
    c: Fmi3Instance,
    call: &str,
    ty: &str,
    vr: *const Fmi3ValueReference,
    nvr: usize,
) -> c_int {
    // SAFETY: `vr` points to nvr elements when non-null.
    unsafe {
        with(c, |i| match slice(vr, nvr) {
            Some([]) => Status::Ok,
            Some([first, ..]) => {
                let what = i
                    .type_of(*first)
                    .map_or("unknown".to_string(), |t| format!("a {t} variable"));
                i.error(&format!(
                    "{call}: GearPair has no {ty} variables (value reference {first} is {what})"
                ))
            }
            None => i.error(&format!("{call}: null value-reference array")),
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat32(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *mut f32,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3GetFloat32", "Float32", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat32(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *const f32,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3SetFloat32", "Float32", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt8(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *mut i8,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3GetInt8", "Int8", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt8(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *const i8,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3SetInt8", "Int8", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetUInt8(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *mut u8,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3GetUInt8", "UInt8", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetUInt8(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *const u8,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3SetUInt8", "UInt8", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt16(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *mut i16,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3GetInt16", "Int16", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt16(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *const i16,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3SetInt16", "Int16", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetUInt16(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *mut u16,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3GetUInt16", "UInt16", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetUInt16(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *const u16,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3SetUInt16", "UInt16", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetUInt32(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *mut u32,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3GetUInt32", "UInt32", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetUInt32(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *const u32,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3SetUInt32", "UInt32", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetUInt64(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *mut u64,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3GetUInt64", "UInt64", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetUInt64(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *const u64,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3SetUInt64", "UInt64", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetString(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *mut *const c_char,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3GetString", "String", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetString(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *const *const c_char,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3SetString", "String", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _sizes: *mut usize,
    _values: *mut *const u8,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3GetBinary", "Binary", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _sizes: *const usize,
    _values: *const *const u8,
    _n_values: usize,
) -> c_int {
    no_variables!(c, "fmi3SetBinary", "Binary", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetClock(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *mut Fmi3Boolean,
) -> c_int {
    no_variables!(c, "fmi3GetClock", "Clock", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetClock(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    _values: *const Fmi3Boolean,
) -> c_int {
    no_variables!(c, "fmi3SetClock", "Clock", vr, nvr)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterEventMode(c: Fmi3Instance) -> c_int {
    refuse!(
        c,
        "fmi3EnterEventMode",
        "it has no event mode (hasEventMode = false)"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterStepMode(c: Fmi3Instance) -> c_int {
    refuse!(
        c,
        "fmi3EnterStepMode",
        "it has no event mode: after fmi3ExitInitializationMode the instance is in Step Mode"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(c: Fmi3Instance) -> c_int {
    refuse!(
        c,
        "fmi3EvaluateDiscreteStates",
        "it has no event mode (hasEventMode = false)"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    c: Fmi3Instance,
    _a: *mut Fmi3Boolean,
    _b: *mut Fmi3Boolean,
    _d: *mut Fmi3Boolean,
    _e: *mut Fmi3Boolean,
    _f: *mut Fmi3Boolean,
    _g: *mut f64,
) -> c_int {
    refuse!(
        c,
        "fmi3UpdateDiscreteStates",
        "it has no event mode (hasEventMode = false)"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    c: Fmi3Instance,
    _vr: Fmi3ValueReference,
    _n: *mut usize,
) -> c_int {
    refuse!(
        c,
        "fmi3GetNumberOfVariableDependencies",
        "providesPerElementDependencies = false (modelDescription.xml's ModelStructure lists them)"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetVariableDependencies(
    c: Fmi3Instance,
    _vr: Fmi3ValueReference,
    _a: *mut usize,
    _b: *mut Fmi3ValueReference,
    _d: *mut usize,
    _e: *mut c_int,
    _n: usize,
) -> c_int {
    refuse!(
        c,
        "fmi3GetVariableDependencies",
        "providesPerElementDependencies = false (modelDescription.xml's ModelStructure lists them)"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
    c: Fmi3Instance,
    _a: *const Fmi3ValueReference,
    _b: usize,
    _d: *const Fmi3ValueReference,
    _e: usize,
    _f: *const f64,
    _g: usize,
    _h: *mut f64,
    _k: usize,
) -> c_int {
    refuse!(
        c,
        "fmi3GetDirectionalDerivative",
        "providesDirectionalDerivatives and providesAdjointDerivatives are false"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetAdjointDerivative(
    c: Fmi3Instance,
    _a: *const Fmi3ValueReference,
    _b: usize,
    _d: *const Fmi3ValueReference,
    _e: usize,
    _f: *const f64,
    _g: usize,
    _h: *mut f64,
    _k: usize,
) -> c_int {
    refuse!(
        c,
        "fmi3GetAdjointDerivative",
        "providesDirectionalDerivatives and providesAdjointDerivatives are false"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetOutputDerivatives(
    c: Fmi3Instance,
    _a: *const Fmi3ValueReference,
    _b: usize,
    _d: *const i32,
    _e: *mut f64,
    _f: usize,
) -> c_int {
    refuse!(
        c,
        "fmi3GetOutputDerivatives",
        "maxOutputDerivativeOrder = 0"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetIntervalDecimal(
    c: Fmi3Instance,
    _a: *const Fmi3ValueReference,
    _b: usize,
    _d: *mut f64,
    _e: *mut c_int,
) -> c_int {
    refuse!(c, "fmi3GetIntervalDecimal", "it has no clocks")
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetIntervalFraction(
    c: Fmi3Instance,
    _a: *const Fmi3ValueReference,
    _b: usize,
    _d: *mut u64,
    _e: *mut u64,
    _f: *mut c_int,
) -> c_int {
    refuse!(c, "fmi3GetIntervalFraction", "it has no clocks")
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetShiftDecimal(
    c: Fmi3Instance,
    _a: *const Fmi3ValueReference,
    _b: usize,
    _d: *mut f64,
) -> c_int {
    refuse!(c, "fmi3GetShiftDecimal", "it has no clocks")
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetShiftFraction(
    c: Fmi3Instance,
    _a: *const Fmi3ValueReference,
    _b: usize,
    _d: *mut u64,
    _e: *mut u64,
) -> c_int {
    refuse!(c, "fmi3GetShiftFraction", "it has no clocks")
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetIntervalDecimal(
    c: Fmi3Instance,
    _a: *const Fmi3ValueReference,
    _b: usize,
    _d: *const f64,
) -> c_int {
    refuse!(c, "fmi3SetIntervalDecimal", "it has no clocks")
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetIntervalFraction(
    c: Fmi3Instance,
    _a: *const Fmi3ValueReference,
    _b: usize,
    _d: *const u64,
    _e: *const u64,
) -> c_int {
    refuse!(c, "fmi3SetIntervalFraction", "it has no clocks")
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetShiftDecimal(
    c: Fmi3Instance,
    _a: *const Fmi3ValueReference,
    _b: usize,
    _d: *const f64,
) -> c_int {
    refuse!(c, "fmi3SetShiftDecimal", "it has no clocks")
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetShiftFraction(
    c: Fmi3Instance,
    _a: *const Fmi3ValueReference,
    _b: usize,
    _d: *const u64,
    _e: *const u64,
) -> c_int {
    refuse!(c, "fmi3SetShiftFraction", "it has no clocks")
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ActivateModelPartition(
    c: Fmi3Instance,
    _clock: Fmi3ValueReference,
    _t: f64,
) -> c_int {
    refuse!(
        c,
        "fmi3ActivateModelPartition",
        "it is a Co-Simulation FMU only"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(c: Fmi3Instance) -> c_int {
    refuse!(
        c,
        "fmi3EnterContinuousTimeMode",
        "it is a Co-Simulation FMU only"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
    c: Fmi3Instance,
    _a: Fmi3Boolean,
    _b: *mut Fmi3Boolean,
    _d: *mut Fmi3Boolean,
) -> c_int {
    refuse!(
        c,
        "fmi3CompletedIntegratorStep",
        "it is a Co-Simulation FMU only"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetTime(c: Fmi3Instance, _t: f64) -> c_int {
    refuse!(c, "fmi3SetTime", "it is a Co-Simulation FMU only")
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetContinuousStates(
    c: Fmi3Instance,
    _x: *const f64,
    _n: usize,
) -> c_int {
    refuse!(
        c,
        "fmi3SetContinuousStates",
        "it is a Co-Simulation FMU only"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
    c: Fmi3Instance,
    _x: *mut f64,
    _n: usize,
) -> c_int {
    refuse!(
        c,
        "fmi3GetContinuousStateDerivatives",
        "it is a Co-Simulation FMU only"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetEventIndicators(c: Fmi3Instance, _x: *mut f64, _n: usize) -> c_int {
    refuse!(
        c,
        "fmi3GetEventIndicators",
        "it is a Co-Simulation FMU only"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStates(
    c: Fmi3Instance,
    _x: *mut f64,
    _n: usize,
) -> c_int {
    refuse!(
        c,
        "fmi3GetContinuousStates",
        "it is a Co-Simulation FMU only"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
    c: Fmi3Instance,
    _x: *mut f64,
    _n: usize,
) -> c_int {
    refuse!(
        c,
        "fmi3GetNominalsOfContinuousStates",
        "it is a Co-Simulation FMU only"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(c: Fmi3Instance, _n: *mut usize) -> c_int {
    refuse!(
        c,
        "fmi3GetNumberOfEventIndicators",
        "it is a Co-Simulation FMU only"
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(c: Fmi3Instance, _n: *mut usize) -> c_int {
    refuse!(
        c,
        "fmi3GetNumberOfContinuousStates",
        "it is a Co-Simulation FMU only"
    )
}
