//! The FMI 3.0 Co-Simulation C ABI over the safe instance of `gearphase-fmu` (the same state
//! machine, variable table, checks and owned states as the FMI 2.0 FMU). Every function body
//! runs inside a panic boundary, checks its pointers before touching them, reads fmi3Boolean
//! arguments as bytes (any non-zero byte is true), and requires `nValues == nValueReferences`
//! (every variable is a scalar). Functions of interfaces GearPair does not offer (Model
//! Exchange, Scheduled Execution, event mode, clocks, configuration mode, derivatives) are
//! exported and return fmi3Error with a logged reason.

// The exported functions are the standard's (fmi3Functions.h documents each).
#![allow(
    missing_docs,
    non_snake_case,
    clippy::missing_safety_doc,
    clippy::too_many_arguments
)]

use std::ffi::{c_char, c_int, c_void};
use std::sync::Arc;

use crate::instance::Instance3;
use gearphase_fmu::cabi::{guard, slice, slice_mut, state, string};
use gearphase_fmu::instance::{Instance, Phase, Status};
use gearphase_fmu::spec::Spec;
use gearphase_fmu::vars::Kind;

/// fmi3Instance.
pub type Fmi3Instance = *mut c_void;
/// fmi3FMUState.
pub type Fmi3FmuState = *mut c_void;
/// fmi3Boolean, read as a byte (C `bool`).
pub type Fmi3Boolean = u8;
/// fmi3ValueReference.
pub type Fmi3ValueReference = u32;
/// fmi3Status.
pub type Fmi3Status = c_int;

/// fmi3LogMessageCallback.
pub type Fmi3LogMessageCallback =
    Option<unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char)>;

/// fmi3IntermediateUpdateCallback.
pub type Fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        *mut c_void,
        f64,
        Fmi3Boolean,
        Fmi3Boolean,
        Fmi3Boolean,
        Fmi3Boolean,
        *mut Fmi3Boolean,
        *mut f64,
    ),
>;

const ERROR: c_int = Status::Error as c_int;
const FATAL: c_int = Status::Fatal as c_int;

/// # Safety
/// `c` must be null or a pointer returned by `fmi3InstantiateCoSimulation`, not yet freed.
unsafe fn inst<'a>(c: Fmi3Instance) -> Option<&'a mut Instance3> {
    // SAFETY: by the contract above, a non-null `c` is a live Instance3 used by one thread at
    // a time (FMI forbids concurrent calls on one instance).
    unsafe { (c as *mut Instance3).as_mut() }
}

/// Runs `f` on the instance, or returns fmi3Error for a null instance.
pub(crate) unsafe fn with(c: Fmi3Instance, f: impl FnOnce(&mut Instance3) -> Status) -> c_int {
    guard(FATAL, || {
        // SAFETY: forwarded contract of `inst`.
        match unsafe { inst(c) } {
            Some(i) => f(i) as c_int,
            None => ERROR,
        }
    })
}

/// Shared body of the getters: `conv` turns the instance's f64 into the C type.
unsafe fn get_values<T>(
    c: Fmi3Instance,
    call: &str,
    ty: &str,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    out: *mut T,
    n_values: usize,
    kind: Kind,
    conv: impl Fn(f64) -> T,
) -> c_int {
    // SAFETY: `vr` and `out` point to nvr and n_values elements when non-null (FMI contract).
    unsafe {
        with(c, |i| {
            let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(out, n_values)) else {
                return i.error(&format!("{call}: null value-reference or value array"));
            };
            if !i.check_call(call, ty, vrs, n_values) {
                return Status::Error;
            }
            let mut tmp = vec![0.0; nvr];
            let s = i.inner.get(vrs, kind, &mut tmp);
            if s == Status::Ok {
                for (o, x) in out.iter_mut().zip(tmp) {
                    *o = conv(x);
                }
            }
            s
        })
    }
}

/// Shared body of the setters: `conv` turns the C value into the instance's f64, or refuses it.
unsafe fn set_values<T: Copy>(
    c: Fmi3Instance,
    call: &str,
    ty: &str,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const T,
    n_values: usize,
    kind: Kind,
    conv: impl Fn(T) -> f64,
) -> c_int {
    // SAFETY: `vr` and `values` point to nvr and n_values elements when non-null.
    unsafe {
        with(c, |i| {
            let (Some(vrs), Some(vals)) = (slice(vr, nvr), slice(values, n_values)) else {
                return i.error(&format!("{call}: null value-reference or value array"));
            };
            if !i.check_call(call, ty, vrs, n_values) || !i.check_structural(call, vrs) {
                return Status::Error;
            }
            let xs: Vec<f64> = vals.iter().map(|&v| conv(v)).collect();
            i.inner.set(vrs, kind, &xs)
        })
    }
}

#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    c: Fmi3Instance,
    logging_on: Fmi3Boolean,
    n: usize,
    categories: *const *const c_char,
) -> c_int {
    // SAFETY: `categories` points to n C strings when n > 0 (FMI contract), checked for null.
    unsafe {
        with(c, |i| {
            let Some(list) = slice(categories, n) else {
                return i.error("fmi3SetDebugLogging: categories is null");
            };
            let names: Vec<String> = list
                .iter()
                .map(|&p| string(p).unwrap_or_default())
                .collect();
            i.inner.set_debug_logging(logging_on != 0, &names)
        })
    }
}

/// The log sink of an instance: FMI 3.0's logger takes the message as it is.
fn logger(cb: Fmi3LogMessageCallback, env: *mut c_void) -> gearphase_fmu::instance::LogFn {
    Box::new(move |status: Status, category: &str, msg: &str| {
        if let Some(cb) = cb {
            // The shared instance names its calls as FMI 2.0 does; this FMU's are fmi3's.
            let text = msg
                .replace("fmi2Set*", "fmi3Set*")
                .replace("fmi2Get*", "fmi3Get*")
                .replace("fmi2", "fmi3")
                .replace('\0', "");
            let text = std::ffi::CString::new(text).unwrap_or_default();
            let cat = std::ffi::CString::new(category.replace('\0', "")).unwrap_or_default();
            // SAFETY: the callback is the master's; the strings are NUL-terminated and live
            // for the call.
            unsafe { cb(env, status as c_int, cat.as_ptr(), text.as_ptr()) };
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    instantiation_token: *const c_char,
    resource_path: *const c_char,
    _visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    event_mode_used: Fmi3Boolean,
    early_return_allowed: Fmi3Boolean,
    _required_intermediate: *const Fmi3ValueReference,
    _n_required_intermediate: usize,
    instance_environment: *mut c_void,
    log_message: Fmi3LogMessageCallback,
    intermediate_update: Fmi3IntermediateUpdateCallback,
) -> Fmi3Instance {
    guard(std::ptr::null_mut(), || {
        // SAFETY: null or NUL-terminated, per the FMI contract.
        let name = unsafe { string(instance_name) }.unwrap_or_default();
        let mut inner = Instance::new(
            &name,
            logger(log_message, instance_environment),
            logging_on != 0,
        );
        let refuse = |inner: &mut Instance, m: &str| {
            inner.log(Status::Error, "logStatusError", m);
            std::ptr::null_mut()
        };
        if name.is_empty() {
            return refuse(
                &mut inner,
                "fmi3InstantiateCoSimulation: missing instance name",
            );
        }
        if event_mode_used != 0 {
            return refuse(
                &mut inner,
                "fmi3InstantiateCoSimulation: eventModeUsed = true, but GearPair has no event \
                 mode (hasEventMode = false: it has no events for a master to handle)",
            );
        }
        // SAFETY: null or NUL-terminated, per the FMI contract.
        let given = unsafe { string(instantiation_token) }.unwrap_or_default();
        let pair = crate::xml::instantiation_token_of(&gearphase_fmu::spec::PAIR);
        let spec: Arc<Spec> = if given == pair {
            gearphase_fmu::spec::PAIR.clone()
        } else {
            // Not GearPair: a GearTrain.fmu carries its train in resources/train.toml.
            // SAFETY: null or NUL-terminated, per the FMI contract.
            let dir = unsafe { string(resource_path) };
            match dir
                .as_deref()
                .map(|d| Spec::from_resource_dir(std::path::Path::new(d)))
            {
                Some(Ok(spec)) => {
                    let expected = crate::xml::instantiation_token_of(&spec);
                    if given != expected {
                        let m = format!(
                            "fmi3InstantiateCoSimulation: instantiation token {given:?} does \
                             not match this FMU's train (from resources/train.toml): the file \
                             was changed after packaging, or the token is another FMU's"
                        );
                        return refuse(&mut inner, &m);
                    }
                    Arc::new(spec)
                }
                Some(Err(e)) if e != gearphase_fmu::spec::SpecError::NoTrain => {
                    let m = format!("fmi3InstantiateCoSimulation: {e}");
                    return refuse(&mut inner, &m);
                }
                _ => {
                    // Say why no GearTrain was found; a token to copy is never printed.
                    let why = match dir.as_deref() {
                        None => "and no resourcePath was given (a GearTrain.fmu finds its \
                                 train in resources/train.toml there)"
                            .to_string(),
                        Some(d) => format!(
                            "and the resource path {:?} holds no train.toml",
                            d.chars().take(200).collect::<String>()
                        ),
                    };
                    let m = format!(
                        "fmi3InstantiateCoSimulation: instantiation token {given:?} does not \
                         match (it is not GearPair's), {why}"
                    );
                    return refuse(&mut inner, &m);
                }
            }
        };
        let inner = if Arc::ptr_eq(&spec, &gearphase_fmu::spec::PAIR) {
            inner
        } else {
            inner.into_spec(spec)
        };
        let i = Instance3 {
            inner,
            early_return_allowed: early_return_allowed != 0,
            intermediate: intermediate_update,
            env: instance_environment,
            configuring: false,
        };
        Box::into_raw(Box::new(i)) as Fmi3Instance
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(c: Fmi3Instance) {
    guard((), || {
        if !c.is_null() {
            // SAFETY: `c` came from Box::into_raw at instantiation and is freed once.
            drop(unsafe { Box::from_raw(c as *mut Instance3) });
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    c: Fmi3Instance,
    _tolerance_defined: Fmi3Boolean,
    _tolerance: f64,
    start_time: f64,
    stop_time_defined: Fmi3Boolean,
    stop_time: f64,
) -> c_int {
    // SAFETY: `c` per the FMI contract.
    unsafe {
        with(c, |i| {
            if i.configuring {
                return i.error(
                    "fmi3EnterInitializationMode: in Configuration Mode (fmi3ExitConfigurationMode \
                     first)",
                );
            }
            let stop = (stop_time_defined != 0).then_some(stop_time);
            match i.inner.setup_experiment(start_time, stop) {
                Status::Ok | Status::Warning => i.inner.enter_initialization(),
                s => s,
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(c: Fmi3Instance) -> c_int {
    // SAFETY: `c` per the FMI contract.
    unsafe { with(c, |i| i.inner.exit_initialization()) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(c: Fmi3Instance) -> c_int {
    // SAFETY: `c` per the FMI contract.
    unsafe { with(c, |i| i.inner.terminate()) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(c: Fmi3Instance) -> c_int {
    // SAFETY: `c` per the FMI contract.
    unsafe {
        with(c, |i| {
            i.configuring = false;
            i.inner.reset()
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterConfigurationMode(c: Fmi3Instance) -> c_int {
    // SAFETY: `c` per the FMI contract.
    unsafe {
        with(c, |i| {
            if i.configuring || i.inner.phase() != Phase::Instantiated {
                let m = format!(
                    "fmi3EnterConfigurationMode is allowed in the instantiated state only (now \
                     {:?}{})",
                    i.inner.phase(),
                    if i.configuring { ", configuring" } else { "" }
                );
                return i.error(&m);
            }
            i.configuring = true;
            Status::Ok
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitConfigurationMode(c: Fmi3Instance) -> c_int {
    // SAFETY: `c` per the FMI contract.
    unsafe {
        with(c, |i| {
            if !i.configuring {
                return i.error("fmi3ExitConfigurationMode: not in Configuration Mode");
            }
            i.configuring = false;
            Status::Ok
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut f64,
    n_values: usize,
) -> c_int {
    // SAFETY: forwarded FMI contract.
    unsafe {
        get_values(
            c,
            "fmi3GetFloat64",
            "Float64",
            vr,
            nvr,
            values,
            n_values,
            Kind::Real,
            |x| x,
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const f64,
    n_values: usize,
) -> c_int {
    // SAFETY: forwarded FMI contract.
    unsafe {
        set_values(
            c,
            "fmi3SetFloat64",
            "Float64",
            vr,
            nvr,
            values,
            n_values,
            Kind::Real,
            |x| x,
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt32(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut i32,
    n_values: usize,
) -> c_int {
    // SAFETY: forwarded FMI contract.
    unsafe {
        get_values(
            c,
            "fmi3GetInt32",
            "Int32",
            vr,
            nvr,
            values,
            n_values,
            Kind::Integer,
            |x| x as i32,
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt32(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const i32,
    n_values: usize,
) -> c_int {
    // SAFETY: forwarded FMI contract.
    unsafe {
        set_values(
            c,
            "fmi3SetInt32",
            "Int32",
            vr,
            nvr,
            values,
            n_values,
            Kind::Integer,
            f64::from,
        )
    }
}

/// Enumerations are read and written as Int64 in FMI 3.0.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt64(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut i64,
    n_values: usize,
) -> c_int {
    // SAFETY: forwarded FMI contract.
    unsafe {
        get_values(
            c,
            "fmi3GetInt64",
            "Int64",
            vr,
            nvr,
            values,
            n_values,
            Kind::Integer,
            |x| x as i64,
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt64(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const i64,
    n_values: usize,
) -> c_int {
    // SAFETY: forwarded FMI contract. An item value beyond 2^53 is not exact as f64, and no
    // enumeration has one: the instance's range check refuses it.
    unsafe {
        set_values(
            c,
            "fmi3SetInt64",
            "Int64",
            vr,
            nvr,
            values,
            n_values,
            Kind::Integer,
            |x| x as f64,
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBoolean(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut Fmi3Boolean,
    n_values: usize,
) -> c_int {
    // SAFETY: forwarded FMI contract.
    unsafe {
        get_values(
            c,
            "fmi3GetBoolean",
            "Boolean",
            vr,
            nvr,
            values,
            n_values,
            Kind::Boolean,
            |x| u8::from(x != 0.0),
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const Fmi3Boolean,
    n_values: usize,
) -> c_int {
    // SAFETY: forwarded FMI contract.
    unsafe {
        set_values(
            c,
            "fmi3SetBoolean",
            "Boolean",
            vr,
            nvr,
            values,
            n_values,
            Kind::Boolean,
            |b| f64::from(u8::from(b != 0)),
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    c: Fmi3Instance,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior: Fmi3Boolean,
    event_handling_needed: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    early_return: *mut Fmi3Boolean,
    last_successful_time: *mut f64,
) -> c_int {
    // SAFETY: the four out-pointers are checked before they are written.
    unsafe {
        with(c, |i| {
            if event_handling_needed.is_null()
                || terminate_simulation.is_null()
                || early_return.is_null()
                || last_successful_time.is_null()
            {
                return i.error(
                    "fmi3DoStep: null eventHandlingNeeded, terminateSimulation, earlyReturn or \
                     lastSuccessfulTime",
                );
            }
            let (s, early) = i.step(current_communication_point, communication_step_size);
            *event_handling_needed = 0;
            *terminate_simulation = u8::from(i.inner.phase() == Phase::Error);
            *early_return = u8::from(early);
            *last_successful_time = i.inner.time();
            s
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(c: Fmi3Instance, state: *mut Fmi3FmuState) -> c_int {
    // SAFETY: the FMI contract is `cabi::state::get`'s.
    unsafe { with(c, |i| state::get(&mut i.inner, "fmi3GetFMUState", state)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(c: Fmi3Instance, state: Fmi3FmuState) -> c_int {
    // SAFETY: the FMI contract is `cabi::state::set`'s.
    unsafe { with(c, |i| state::set(&mut i.inner, "fmi3SetFMUState", state)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(c: Fmi3Instance, state: *mut Fmi3FmuState) -> c_int {
    // SAFETY: the FMI contract is `cabi::state::free`'s.
    unsafe { with(c, |_| state::free(state)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    c: Fmi3Instance,
    state: Fmi3FmuState,
    size: *mut usize,
) -> c_int {
    // SAFETY: the FMI contract is `cabi::state::size`'s.
    unsafe {
        with(c, |i| {
            state::size(&mut i.inner, "fmi3SerializedFMUStateSize", state, size)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    c: Fmi3Instance,
    state: Fmi3FmuState,
    bytes: *mut u8,
    size: usize,
) -> c_int {
    // SAFETY: the FMI contract is `cabi::state::serialize`'s.
    unsafe {
        with(c, |i| {
            state::serialize(&mut i.inner, "fmi3SerializeFMUState", state, bytes, size)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    c: Fmi3Instance,
    bytes: *const u8,
    size: usize,
    state: *mut Fmi3FmuState,
) -> c_int {
    // SAFETY: the FMI contract is `cabi::state::deserialize`'s.
    unsafe {
        with(c, |i| {
            state::deserialize(&mut i.inner, "fmi3DeserializeFMUState", bytes, size, state)
        })
    }
}

/// Model Exchange and Scheduled Execution: refused (a null instance), with the reason logged.
unsafe fn refuse_instance(
    env: *mut c_void,
    log: Fmi3LogMessageCallback,
    what: &str,
) -> Fmi3Instance {
    guard(std::ptr::null_mut(), || {
        let m = format!("{what}: GearPair is a Co-Simulation FMU only");
        logger(log, env)(Status::Error, "logStatusError", &m);
        std::ptr::null_mut()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    _name: *const c_char,
    _token: *const c_char,
    _resources: *const c_char,
    _visible: Fmi3Boolean,
    _logging_on: Fmi3Boolean,
    env: *mut c_void,
    log: Fmi3LogMessageCallback,
) -> Fmi3Instance {
    // SAFETY: the callback is the master's.
    unsafe { refuse_instance(env, log, "fmi3InstantiateModelExchange") }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _name: *const c_char,
    _token: *const c_char,
    _resources: *const c_char,
    _visible: Fmi3Boolean,
    _logging_on: Fmi3Boolean,
    env: *mut c_void,
    log: Fmi3LogMessageCallback,
    _clock_update: Option<unsafe extern "C" fn(*mut c_void)>,
    _lock: Option<unsafe extern "C" fn()>,
    _unlock: Option<unsafe extern "C" fn()>,
) -> Fmi3Instance {
    // SAFETY: the callback is the master's.
    unsafe { refuse_instance(env, log, "fmi3InstantiateScheduledExecution") }
}

#[cfg(test)]
mod tests {
    use super::*;

    static CALLS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);

    /// An intermediate update callback that never asks for an early return.
    unsafe extern "C" fn decline(
        _env: *mut c_void,
        _t: f64,
        _a: Fmi3Boolean,
        _b: Fmi3Boolean,
        _c: Fmi3Boolean,
        _can: Fmi3Boolean,
        requested: *mut Fmi3Boolean,
        _at: *mut f64,
    ) {
        CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        // SAFETY: the instance passes a live out-value.
        unsafe { *requested = 0 };
    }

    /// Past the events-per-call bound the step is finished, not refused half done: the
    /// instance stands at the step's end (t + h to round-off), the status is fmi3Warning, the
    /// callback heard exactly the bound's events, and the next step starts from the end.
    /// Reference: the pair at 2700 rpm under the exact solver loses contact every mesh
    /// cycle (the primary resonance), so a 0.01 s step holds far more than 5 events.
    #[test]
    fn past_the_event_bound_the_step_is_finished() {
        let mut inner = Instance::new("t", Box::new(|_, _, _| {}), false);
        let spec = inner.spec();
        let vr = |n: &str| spec.variables.iter().find(|v| v.name == n).unwrap().vr;
        assert_eq!(
            inner.set(&[vr("solver.method")], Kind::Integer, &[3.0]),
            Status::Ok
        );
        assert_eq!(inner.setup_experiment(0.0, None), Status::Ok);
        assert_eq!(inner.enter_initialization(), Status::Ok);
        assert_eq!(inner.exit_initialization(), Status::Ok);
        let w = gearphase::params::rpm_to_rad_s(2700.0);
        assert_eq!(
            inner.set(&[vr("input_speed")], Kind::Real, &[w]),
            Status::Ok
        );
        let mut i = Instance3 {
            inner,
            early_return_allowed: false,
            intermediate: Some(decline),
            env: std::ptr::null_mut(),
            configuring: false,
        };
        // Settle onto the resonance branch first, visiting every event.
        let (s, _) = i.step_bounded(0.0, 0.2, u32::MAX);
        assert_eq!(s, Status::Ok);
        let t = i.inner.time();
        CALLS.store(0, std::sync::atomic::Ordering::Relaxed);
        let (s, early) = i.step_bounded(t, 0.01, 5);
        assert_eq!((s, early), (Status::Warning, false));
        assert_eq!(CALLS.load(std::sync::atomic::Ordering::Relaxed), 5);
        assert!(
            (i.inner.time() - (t + 0.01)).abs() < 1e-12,
            "{}",
            i.inner.time()
        );
        let (s, _) = i.step_bounded(t + 0.01, 0.01, u32::MAX);
        assert_eq!(s, Status::Ok);
    }

    /// Structural parameters are set in the instantiated state and in Configuration Mode,
    /// not in Initialization Mode (FMI 3.0, 2.2.10); other parameters are still set there.
    #[test]
    fn structural_parameters_only_before_initialization() {
        let inner = Instance::new("t", Box::new(|_, _, _| {}), false);
        let spec = inner.spec();
        let vr = |n: &str| spec.variables.iter().find(|v| v.name == n).unwrap().vr;
        let mut i = Instance3 {
            inner,
            early_return_allowed: false,
            intermediate: None,
            env: std::ptr::null_mut(),
            configuring: false,
        };
        let structural = [vr("mesh.sub_pair_count")];
        assert!(i.check_structural("fmi3SetUInt64", &structural));
        assert_eq!(i.inner.setup_experiment(0.0, None), Status::Ok);
        assert_eq!(i.inner.enter_initialization(), Status::Ok);
        assert!(!i.check_structural("fmi3SetUInt64", &structural));
        assert!(i.check_structural("fmi3SetFloat64", &[vr("mesh.contact_ratio")]));
    }
}
