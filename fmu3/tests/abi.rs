//! Drives the FMI 3.0 library through its C ABI with libloading, as a master would: the life
//! cycle, stepping against the FMI 2.0 instance's results, FMU state round trips, and bad
//! calls mirrored from the FMI 2.0 suite. Build the library first:
//! `cargo build --profile test -p gearphase-fmu3 --lib`.

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::PathBuf;
use std::sync::Mutex;

use gearphase_fmu::vars::VARIABLES;
use libloading::{Library, Symbol};

static LOG: Mutex<Vec<String>> = Mutex::new(Vec::new());

extern "C" fn log_message(
    _env: *mut c_void,
    status: c_int,
    cat: *const c_char,
    msg: *const c_char,
) {
    // SAFETY: the FMU passes NUL-terminated strings that live for the call.
    let (cat, msg) = unsafe {
        (
            CStr::from_ptr(cat).to_string_lossy(),
            CStr::from_ptr(msg).to_string_lossy(),
        )
    };
    LOG.lock().unwrap().push(format!("{status} {cat}: {msg}"));
}

fn logged(needle: &str) -> bool {
    LOG.lock().unwrap().iter().any(|l| l.contains(needle))
}

fn vr(name: &str) -> u32 {
    VARIABLES
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .vr
}

fn so_path() -> PathBuf {
    // target/<profile>/deps/abi-<hash> -> target/<profile>/libgearphase_fmu3.so
    let exe = std::env::current_exe().unwrap();
    exe.parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("libgearphase_fmu3.so")
}

type Logger = extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);
type Instantiate = unsafe extern "C" fn(
    *const c_char,
    *const c_char,
    *const c_char,
    u8,
    u8,
    u8,
    u8,
    *const u32,
    usize,
    *mut c_void,
    Option<Logger>,
    Option<Update>,
) -> *mut c_void;
type Update = extern "C" fn(*mut c_void, f64, u8, u8, u8, u8, *mut u8, *mut f64);
type Simple = unsafe extern "C" fn(*mut c_void) -> c_int;
type Free = unsafe extern "C" fn(*mut c_void);
type EnterInit = unsafe extern "C" fn(*mut c_void, u8, f64, f64, u8, f64) -> c_int;
type GetF64 = unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut f64, usize) -> c_int;
type SetF64 = unsafe extern "C" fn(*mut c_void, *const u32, usize, *const f64, usize) -> c_int;
type GetI64 = unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut i64, usize) -> c_int;
type SetI64 = unsafe extern "C" fn(*mut c_void, *const u32, usize, *const i64, usize) -> c_int;
type GetI32 = unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut i32, usize) -> c_int;
type SetBool = unsafe extern "C" fn(*mut c_void, *const u32, usize, *const u8, usize) -> c_int;
type DoStep =
    unsafe extern "C" fn(*mut c_void, f64, f64, u8, *mut u8, *mut u8, *mut u8, *mut f64) -> c_int;
type GetState = unsafe extern "C" fn(*mut c_void, *mut *mut c_void) -> c_int;
type SetState = unsafe extern "C" fn(*mut c_void, *mut c_void) -> c_int;
type StateSize = unsafe extern "C" fn(*mut c_void, *mut c_void, *mut usize) -> c_int;
type Serialize = unsafe extern "C" fn(*mut c_void, *mut c_void, *mut u8, usize) -> c_int;
type Deserialize = unsafe extern "C" fn(*mut c_void, *const u8, usize, *mut *mut c_void) -> c_int;

const OK: c_int = 0;
const ERROR: c_int = 3;

struct Fmu {
    lib: Library,
}

impl Fmu {
    fn load() -> Fmu {
        let path = so_path();
        // SAFETY: loading our own cdylib (Rust initialisers only).
        let lib = unsafe { Library::new(&path) }.unwrap_or_else(|e| {
            panic!(
                "cannot load {}: {e}; build it first: cargo build --profile test -p \
                 gearphase-fmu3 --lib",
                path.display()
            )
        });
        Fmu { lib }
    }

    fn sym<T>(&self, name: &str) -> Symbol<'_, T> {
        // SAFETY: the types above mirror fmi3FunctionTypes.h (fmi3Boolean as a byte).
        unsafe { self.lib.get(name.as_bytes()) }.unwrap_or_else(|_| panic!("symbol {name}"))
    }

    fn instantiate_with(&self, token: &str, event_mode: u8) -> *mut c_void {
        self.instantiate_full(token, event_mode, 0, None)
    }

    fn instantiate_full(
        &self,
        token: &str,
        event_mode: u8,
        early: u8,
        update: Option<Update>,
    ) -> *mut c_void {
        let name = CString::new("abi").unwrap();
        let token = CString::new(token).unwrap();
        let f: Symbol<Instantiate> = self.sym("fmi3InstantiateCoSimulation");
        // SAFETY: valid strings, callbacks that live for the process.
        unsafe {
            f(
                name.as_ptr(),
                token.as_ptr(),
                std::ptr::null(),
                0,
                0,
                event_mode,
                early,
                std::ptr::null(),
                0,
                std::ptr::null_mut(),
                Some(log_message),
                update,
            )
        }
    }

    fn instantiate(&self) -> *mut c_void {
        let token = gearphase_fmu3::xml::instantiation_token_of(&gearphase_fmu::spec::PAIR);
        let c = self.instantiate_with(&token, 0);
        assert!(!c.is_null());
        c
    }

    fn init(&self, c: *mut c_void) {
        let enter: Symbol<EnterInit> = self.sym("fmi3EnterInitializationMode");
        let exit: Symbol<Simple> = self.sym("fmi3ExitInitializationMode");
        // SAFETY: a live instance.
        unsafe {
            assert_eq!(enter(c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(exit(c), OK);
        }
    }

    fn set_f64(&self, c: *mut c_void, name: &str, x: f64) -> c_int {
        let f: Symbol<SetF64> = self.sym("fmi3SetFloat64");
        // SAFETY: one value reference, one value.
        unsafe { f(c, [vr(name)].as_ptr(), 1, [x].as_ptr(), 1) }
    }

    fn get_f64(&self, c: *mut c_void, names: &[&str]) -> Vec<f64> {
        let f: Symbol<GetF64> = self.sym("fmi3GetFloat64");
        let vrs: Vec<u32> = names.iter().map(|n| vr(n)).collect();
        let mut out = vec![0.0; vrs.len()];
        assert_eq!(
            // SAFETY: buffers of vrs.len() elements.
            unsafe { f(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr(), out.len()) },
            OK
        );
        out
    }

    fn step(&self, c: *mut c_void, t: f64, h: f64) -> (c_int, [u8; 3], f64) {
        let f: Symbol<DoStep> = self.sym("fmi3DoStep");
        let (mut a, mut b, mut e, mut last) = (9u8, 9u8, 9u8, f64::NAN);
        // SAFETY: four writable out-values.
        let s = unsafe { f(c, t, h, 1, &mut a, &mut b, &mut e, &mut last) };
        (s, [a, b, e], last)
    }

    fn free(&self, c: *mut c_void) {
        let f: Symbol<Free> = self.sym("fmi3FreeInstance");
        // SAFETY: freed once.
        unsafe { f(c) }
    }
}

const OUTPUTS: [&str; 5] = [
    "dte",
    "dte_velocity",
    "mesh_force",
    "mesh_stiffness",
    "output_angle",
];

/// Reference: the FMI 2.0 FMU's instance (the same core) driven through the same calls: 200
/// steps of 1e-4 s at 3000 rpm of the phasing gear, a torque step halfway; every output equal
/// bit for bit, and DoStep's out-values say no event, no termination, no early return, the time
/// reached.
#[test]
fn steps_equal_the_fmi2_instance() {
    let fmu = Fmu::load();
    let c = fmu.instantiate();
    let set_i64: Symbol<SetI64> = fmu.sym("fmi3SetInt64");
    assert_eq!(
        // SAFETY: one value reference, one value: mesh.gear = phasing (item 2).
        unsafe { set_i64(c, [vr("mesh.gear")].as_ptr(), 1, [2i64].as_ptr(), 1) },
        OK
    );
    fmu.init(c);
    let mut two = gearphase_fmu::instance::Instance::new("two", Box::new(|_, _, _| {}), false);
    use gearphase_fmu::instance::Status;
    use gearphase_fmu::vars::Kind;
    assert_eq!(
        two.set(&[vr("mesh.gear")], Kind::Integer, &[2.0]),
        Status::Ok
    );
    assert_eq!(two.setup_experiment(0.0, None), Status::Ok);
    assert_eq!(two.enter_initialization(), Status::Ok);
    assert_eq!(two.exit_initialization(), Status::Ok);
    let speed = gearphase::params::rpm_to_rad_s(3000.0);
    assert_eq!(fmu.set_f64(c, "input_speed", speed), OK);
    assert_eq!(
        two.set(&[vr("input_speed")], Kind::Real, &[speed]),
        Status::Ok
    );
    let (h, mut t) = (1e-4, 0.0);
    for k in 0..200 {
        if k == 100 {
            assert_eq!(fmu.set_f64(c, "input_torque", 300.0), OK);
            assert_eq!(
                two.set(&[vr("input_torque")], Kind::Real, &[300.0]),
                Status::Ok
            );
        }
        let (s, flags, last) = fmu.step(c, t, h);
        assert_eq!((s, flags), (OK, [0, 0, 0]));
        assert_eq!(two.do_step(t, h), Status::Ok);
        t += h;
        assert_eq!(last, two.time());
        let vrs: Vec<u32> = OUTPUTS.iter().map(|n| vr(n)).collect();
        let mut want = vec![0.0; vrs.len()];
        assert_eq!(two.get(&vrs, Kind::Real, &mut want), Status::Ok);
        assert_eq!(fmu.get_f64(c, &OUTPUTS), want, "step {k}");
    }
    fmu.free(c);
}

/// A saved state serialized, deserialized into a fresh instance and restored continues bit for
/// bit as the original does.
#[test]
fn serialized_state_continues_bit_identically() {
    let fmu = Fmu::load();
    let a = fmu.instantiate();
    fmu.init(a);
    assert_eq!(fmu.set_f64(a, "input_speed", 300.0), OK);
    let mut t = 0.0;
    for _ in 0..50 {
        assert_eq!(fmu.step(a, t, 1e-4).0, OK);
        t += 1e-4;
    }
    let get: Symbol<GetState> = fmu.sym("fmi3GetFMUState");
    let size: Symbol<StateSize> = fmu.sym("fmi3SerializedFMUStateSize");
    let ser: Symbol<Serialize> = fmu.sym("fmi3SerializeFMUState");
    let de: Symbol<Deserialize> = fmu.sym("fmi3DeserializeFMUState");
    let set: Symbol<SetState> = fmu.sym("fmi3SetFMUState");
    let free_state: Symbol<unsafe extern "C" fn(*mut c_void, *mut *mut c_void) -> c_int> =
        fmu.sym("fmi3FreeFMUState");
    let mut st: *mut c_void = std::ptr::null_mut();
    let mut n = 0usize;
    // SAFETY: valid out-pointers and buffers of the sizes given.
    let bytes = unsafe {
        assert_eq!(get(a, &mut st), OK);
        assert_eq!(size(a, st, &mut n), OK);
        let mut bytes = vec![0u8; n];
        assert_eq!(ser(a, st, bytes.as_mut_ptr(), n), OK);
        // A buffer of the wrong size is refused.
        assert_eq!(ser(a, st, bytes.as_mut_ptr(), n - 1), ERROR);
        assert_eq!(free_state(a, &mut st), OK);
        assert!(st.is_null());
        bytes
    };
    let b = fmu.instantiate();
    fmu.init(b);
    let mut st2: *mut c_void = std::ptr::null_mut();
    // SAFETY: as above.
    unsafe {
        assert_eq!(de(b, bytes.as_ptr(), bytes.len(), &mut st2), OK);
        assert_eq!(set(b, st2), OK);
        let mut junk = bytes.clone();
        junk[0] ^= 0xff;
        let mut st3: *mut c_void = std::ptr::null_mut();
        assert_eq!(de(b, junk.as_ptr(), junk.len(), &mut st3), ERROR);
        assert!(st3.is_null());
        assert_eq!(free_state(b, &mut st2), OK);
    }
    for _ in 0..50 {
        assert_eq!(fmu.step(a, t, 1e-4).0, OK);
        assert_eq!(fmu.step(b, t, 1e-4).0, OK);
        t += 1e-4;
        assert_eq!(fmu.get_f64(a, &OUTPUTS), fmu.get_f64(b, &OUTPUTS));
    }
    fmu.free(a);
    fmu.free(b);
}

/// Bad calls, mirrored from the FMI 2.0 suite: each is refused with fmi3Error (or a null
/// instance) and a logged reason naming it, and the instance stays usable.
#[test]
fn bad_calls_are_refused_with_a_reason() {
    let fmu = Fmu::load();
    assert!(fmu.instantiate_with("{not-the-token}", 0).is_null());
    assert!(logged(
        "instantiation token \"{not-the-token}\" does not match"
    ));
    let token = gearphase_fmu3::xml::instantiation_token_of(&gearphase_fmu::spec::PAIR);
    assert!(fmu.instantiate_with(&token, 1).is_null());
    assert!(logged("eventModeUsed = true"));
    let c = fmu.instantiate();
    // Before initialization: no step.
    assert_eq!(fmu.step(c, 0.0, 1e-4).0, ERROR);
    assert!(logged("fmi3DoStep is not allowed in state Instantiated"));
    let get_i32: Symbol<GetI32> = fmu.sym("fmi3GetInt32");
    let get_i64: Symbol<GetI64> = fmu.sym("fmi3GetInt64");
    let get_f64: Symbol<GetF64> = fmu.sym("fmi3GetFloat64");
    let set_bool: Symbol<SetBool> = fmu.sym("fmi3SetBoolean");
    let mut i32s = [0i32; 2];
    let mut i64s = [0i64; 1];
    let mut f64s = [0.0f64; 1];
    // SAFETY: buffers of the sizes given (the wrong counts are the point).
    unsafe {
        // An Enumeration is not an Int32, an Int32 is not an Int64, a Float64 is not either.
        assert_eq!(
            get_i32(c, [vr("mesh.gear")].as_ptr(), 1, i32s.as_mut_ptr(), 1),
            ERROR
        );
        assert!(logged("value reference 115 is a Int64 variable, not Int32"));
        assert_eq!(
            get_i64(c, [vr("mesh.gear")].as_ptr(), 1, i64s.as_mut_ptr(), 1),
            OK
        );
        assert_eq!(i64s[0], 1);
        assert_eq!(
            get_i64(
                c,
                [vr("gear.teeth_pinion")].as_ptr(),
                1,
                i64s.as_mut_ptr(),
                1
            ),
            ERROR
        );
        assert_eq!(
            get_f64(c, [vr("mesh.gear")].as_ptr(), 1, f64s.as_mut_ptr(), 1),
            ERROR
        );
        // One value per reference.
        assert_eq!(
            get_i32(
                c,
                [vr("gear.teeth_pinion")].as_ptr(),
                1,
                i32s.as_mut_ptr(),
                2
            ),
            ERROR
        );
        assert!(logged("2 values for 1 value references"));
        // Null arrays with a non-zero count; an unknown value reference.
        assert_eq!(get_f64(c, std::ptr::null(), 1, f64s.as_mut_ptr(), 1), ERROR);
        assert_eq!(
            get_f64(c, [77_777u32].as_ptr(), 1, f64s.as_mut_ptr(), 1),
            ERROR
        );
        assert!(logged("unknown value reference 77777"));
        // A type GearPair has none of.
        let get_f32: Symbol<
            unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut f32, usize) -> c_int,
        > = fmu.sym("fmi3GetFloat32");
        let mut f32s = [0f32; 1];
        assert_eq!(
            get_f32(c, [vr("dte")].as_ptr(), 1, f32s.as_mut_ptr(), 1),
            ERROR
        );
        assert!(logged(
            "GearPair has no Float32 variables (value reference 10 is a Float64 variable)"
        ));
        assert_eq!(get_f32(c, std::ptr::null(), 0, f32s.as_mut_ptr(), 0), OK);
        // A Boolean byte other than 0 or 1 is read as true, not as undefined behaviour; there
        // are no Boolean variables in the pair's table to take it.
        let _ = set_bool(c, [vr("dte")].as_ptr(), 1, [2u8].as_ptr(), 1);
        // A parameter out of range.
        let set_f64: Symbol<SetF64> = fmu.sym("fmi3SetFloat64");
        assert_eq!(
            set_f64(c, [vr("gear.backlash_m")].as_ptr(), 1, [-1.0].as_ptr(), 1),
            ERROR
        );
        // Null instance.
        assert_eq!(
            get_f64(
                std::ptr::null_mut(),
                [vr("dte")].as_ptr(),
                1,
                f64s.as_mut_ptr(),
                1
            ),
            ERROR
        );
    }
    fmu.init(c);
    // A parameter after initialization; a step that does not start at the FMU's time; null
    // out-pointers.
    assert_eq!(fmu.set_f64(c, "gear.backlash_m", 1e-4), ERROR);
    assert_eq!(fmu.step(c, 0.5, 1e-4).0, ERROR);
    assert!(logged(
        "fmi3DoStep: communication point 0.5 does not match the FMU time 0"
    ));
    assert_eq!(fmu.step(c, 0.0, -1e-4).0, ERROR);
    let step: Symbol<DoStep> = fmu.sym("fmi3DoStep");
    // SAFETY: null out-pointers are what is tested; the FMU checks them before writing.
    let s = unsafe {
        step(
            c,
            0.0,
            1e-4,
            1,
            std::ptr::null_mut(),
            std::ptr::null_mut(),
            std::ptr::null_mut(),
            std::ptr::null_mut(),
        )
    };
    assert_eq!(s, ERROR);
    // Interfaces GearPair does not offer.
    for name in [
        "fmi3EnterEventMode",
        "fmi3EnterStepMode",
        "fmi3EvaluateDiscreteStates",
        "fmi3EnterContinuousTimeMode",
    ] {
        let f: Symbol<Simple> = fmu.sym(name);
        // SAFETY: a live instance.
        assert_eq!(unsafe { f(c) }, ERROR, "{name}");
        assert!(
            logged(&format!("{name} is not supported by GearPair")),
            "{name}"
        );
    }
    // Still usable.
    let (s, _, last) = fmu.step(c, 0.0, 1e-4);
    assert_eq!((s, last), (OK, 1e-4));
    // Reset returns to the instantiated state: parameters can be set again.
    let reset: Symbol<Simple> = fmu.sym("fmi3Reset");
    // SAFETY: a live instance.
    assert_eq!(unsafe { reset(c) }, OK);
    assert_eq!(fmu.set_f64(c, "gear.backlash_m", 1e-4), OK);
    fmu.init(c);
    let term: Symbol<Simple> = fmu.sym("fmi3Terminate");
    // SAFETY: a live instance.
    assert_eq!(unsafe { term(c) }, OK);
    assert_eq!(fmu.step(c, 0.0, 1e-4).0, ERROR);
    fmu.free(c);
    // Model Exchange is refused with a null instance.
    type InstME = unsafe extern "C" fn(
        *const c_char,
        *const c_char,
        *const c_char,
        u8,
        u8,
        *mut c_void,
        Option<Logger>,
    ) -> *mut c_void;
    let me: Symbol<InstME> = fmu.sym("fmi3InstantiateModelExchange");
    let name = CString::new("me").unwrap();
    // SAFETY: valid strings.
    let m = unsafe {
        me(
            name.as_ptr(),
            name.as_ptr(),
            std::ptr::null(),
            0,
            0,
            std::ptr::null_mut(),
            Some(log_message),
        )
    };
    assert!(m.is_null());
    assert!(logged(
        "fmi3InstantiateModelExchange: GearPair is a Co-Simulation FMU only"
    ));
    let version: Symbol<unsafe extern "C" fn() -> *const c_char> = fmu.sym("fmi3GetVersion");
    assert_eq!(
        // SAFETY: a static NUL-terminated string.
        unsafe { CStr::from_ptr(version()) }.to_str().unwrap(),
        "3.0"
    );
}

static UPDATES: Mutex<Vec<(f64, u8)>> = Mutex::new(Vec::new());

extern "C" fn update(
    _env: *mut c_void,
    t: f64,
    _set_requested: u8,
    _get_allowed: u8,
    _finished: u8,
    can_return_early: u8,
    early_requested: *mut u8,
    _early_time: *mut f64,
) {
    UPDATES.lock().unwrap().push((t, can_return_early));
    // SAFETY: the FMU passes a writable flag.
    unsafe { *early_requested = 0 };
}

/// The normal gear at 3000 rpm with the exact solver, from rest, contact lost and regained
/// about twice a mesh cycle: 0.05 s at a 1e-4 s communication step.
fn exact_pair(fmu: &Fmu, early: u8, cb: Option<Update>) -> *mut c_void {
    let token = gearphase_fmu3::xml::instantiation_token_of(&gearphase_fmu::spec::PAIR);
    let c = fmu.instantiate_full(&token, 0, early, cb);
    assert!(!c.is_null());
    let set_i64: Symbol<SetI64> = fmu.sym("fmi3SetInt64");
    assert_eq!(
        // SAFETY: one value reference, one value: solver.method = exact (item 3).
        unsafe { set_i64(c, [vr("solver.method")].as_ptr(), 1, [3i64].as_ptr(), 1) },
        OK
    );
    fmu.init(c);
    assert_eq!(
        fmu.set_f64(c, "input_speed", gearphase::params::rpm_to_rad_s(3000.0)),
        OK
    );
    c
}

/// Reference: the core's exact solver (`Simulation::advance_to_event`, the same loop in
/// process). With early return allowed, fmi3DoStep returns at each contact loss and impact:
/// earlyReturn set, lastSuccessfulTime the event's time (equal to the core's to 1e-12 s), the
/// DTE there on the backlash boundary (|x| = b to 1e-12 of b); the master resumes from there.
/// With an intermediate update callback that requests no early return, the step runs through
/// and the callback hears of every event at the same times; without either, the results are
/// the FMI 2.0 instance's (see `steps_equal_the_fmi2_instance`).
#[test]
fn early_return_at_every_contact_event() {
    let fmu = Fmu::load();
    let mut cfg = gearphase::Config::default();
    cfg.solver.method = gearphase::params::Method::Exact;
    let b = cfg.derived().half_backlash_m;
    let mut core = gearphase::Simulation::new(&cfg).unwrap();
    core.set_speed_rad_s(gearphase::params::rpm_to_rad_s(3000.0))
        .unwrap();
    let c = exact_pair(&fmu, 1, None);
    let (h, n) = (1e-4, 500);
    let (mut fmu_events, mut core_events) = (Vec::new(), Vec::new());
    let (mut t_fmu, mut t_core) = (0.0f64, 0.0f64);
    for k in 1..=n {
        let mark = k as f64 * h;
        while t_fmu < mark - 1e-15 {
            let (s, flags, last) = fmu.step(c, t_fmu, mark - t_fmu);
            assert_eq!(s, OK);
            assert_eq!(flags[..2], [0, 0]);
            t_fmu = last;
            if flags[2] == 1 {
                let x = fmu.get_f64(c, &["dte"])[0];
                assert!((x.abs() - b).abs() < 1e-12 * b, "x {x:e} at {t_fmu}");
                fmu_events.push(t_fmu);
            } else {
                assert!((t_fmu - mark).abs() < 1e-12);
            }
        }
        while t_core < mark - 1e-15 {
            let done = core.advance_to_event(mark - t_core).unwrap();
            t_core += done;
            if t_core < mark - 1e-15 {
                core_events.push(t_core);
            }
        }
    }
    assert!(fmu_events.len() > 100, "{} events", fmu_events.len());
    assert_eq!(fmu_events.len(), core_events.len());
    for (a, e) in fmu_events.iter().zip(&core_events) {
        assert!((a - e).abs() < 1e-12, "{a} vs {e}");
    }
    fmu.free(c);
    // The callback hears of every event; it requests no early return, so none happens.
    UPDATES.lock().unwrap().clear();
    let c = exact_pair(&fmu, 1, Some(update));
    let mut t = 0.0;
    for k in 1..=n {
        let (s, flags, last) = fmu.step(c, t, h);
        assert_eq!((s, flags), (OK, [0, 0, 0]));
        t = k as f64 * h;
        assert!((last - t).abs() < 1e-12);
    }
    let heard: Vec<f64> = UPDATES.lock().unwrap().iter().map(|u| u.0).collect();
    assert_eq!(heard.len(), core_events.len());
    for (a, e) in heard.iter().zip(&core_events) {
        assert!((a - e).abs() < 1e-12, "{a} vs {e}");
    }
    assert!(UPDATES.lock().unwrap().iter().all(|u| u.1 == 1));
    fmu.free(c);
}

/// Structural parameters (coupling.mode, its Int32 twin, mesh.sub_pair_count) are set in the
/// instantiated state or in Configuration Mode, where nothing else may be set, never in
/// Initialization Mode; Configuration Mode is entered from the instantiated state and left
/// before initialization.
#[test]
fn structural_parameters_in_configuration_mode() {
    let fmu = Fmu::load();
    let c = fmu.instantiate();
    let set_i64: Symbol<SetI64> = fmu.sym("fmi3SetInt64");
    let enter: Symbol<Simple> = fmu.sym("fmi3EnterConfigurationMode");
    let exit: Symbol<Simple> = fmu.sym("fmi3ExitConfigurationMode");
    let init: Symbol<EnterInit> = fmu.sym("fmi3EnterInitializationMode");
    let mode = [vr("coupling.mode")];
    // SAFETY: a live instance; one value reference, one value.
    unsafe {
        assert_eq!(set_i64(c, mode.as_ptr(), 1, [2i64].as_ptr(), 1), OK);
        assert_eq!(exit(c), ERROR);
        assert_eq!(enter(c), OK);
        assert_eq!(enter(c), ERROR);
        assert_eq!(set_i64(c, mode.as_ptr(), 1, [3i64].as_ptr(), 1), OK);
        assert_eq!(fmu.set_f64(c, "gear.backlash_m", 1e-4), ERROR);
        assert!(logged(
            "in Configuration Mode only structural parameters may be set, not gear.backlash_m"
        ));
        assert_eq!(init(c, 0, 0.0, 0.0, 0, 0.0), ERROR);
        assert_eq!(exit(c), OK);
        let get_i64: Symbol<GetI64> = fmu.sym("fmi3GetInt64");
        let mut x = [0i64];
        assert_eq!(get_i64(c, mode.as_ptr(), 1, x.as_mut_ptr(), 1), OK);
        assert_eq!(x[0], 3);
    }
    fmu.init(c);
    // SAFETY: a live instance.
    assert_eq!(unsafe { enter(c) }, ERROR, "not after initialization");
    fmu.free(c);
    // Not in Initialization Mode either.
    let c = fmu.instantiate();
    // SAFETY: a live instance; one value reference, one value.
    unsafe {
        assert_eq!(init(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(set_i64(c, mode.as_ptr(), 1, [2i64].as_ptr(), 1), ERROR);
    }
    assert!(logged(
        "coupling.mode is a structural parameter, set only before fmi3EnterInitializationMode"
    ));
    fmu.free(c);
}

/// Every exported function is callable with its standard signature: those of interfaces and
/// capabilities GearPair does not offer answer fmi3Error and log "not supported by GearPair",
/// the getters and setters of types it has no variables of accept an empty call and refuse a
/// value reference, Scheduled Execution gives no instance; the instance stays usable.
#[test]
fn every_function_answers() {
    let fmu = Fmu::load();
    let c = fmu.instantiate();
    fmu.init(c);
    let vrs = [vr("dte")];
    let (p, n) = (vrs.as_ptr(), 1usize);
    let mut f64s = [0.0f64; 4];
    let mut u64s = [0u64; 4];
    let mut u8s = [0u8; 8];
    let mut sizes = [0usize; 4];
    let mut i32s = [0i32; 4];
    let mut u32s = [0u32; 4];
    let mut bins = [std::ptr::null::<u8>(); 4];
    macro_rules! refused {
        ($name:literal, $ty:ty, |$f:ident| $call:expr) => {{
            let $f: Symbol<$ty> = fmu.sym($name);
            // SAFETY: the standard's signature; every pointer is valid for what it says.
            let s = unsafe { $call };
            assert_eq!(s, ERROR, $name);
            assert!(
                logged(concat!($name, " is not supported by GearPair")),
                $name
            );
        }};
    }
    type P = *mut c_void;
    refused!(
        "fmi3EnterEventMode",
        unsafe extern "C" fn(P) -> c_int,
        |f| f(c)
    );
    refused!(
        "fmi3EnterStepMode",
        unsafe extern "C" fn(P) -> c_int,
        |f| f(c)
    );
    refused!(
        "fmi3EvaluateDiscreteStates",
        unsafe extern "C" fn(P) -> c_int,
        |f| f(c)
    );
    refused!(
        "fmi3EnterContinuousTimeMode",
        unsafe extern "C" fn(P) -> c_int,
        |f| f(c)
    );
    refused!(
        "fmi3UpdateDiscreteStates",
        unsafe extern "C" fn(P, *mut u8, *mut u8, *mut u8, *mut u8, *mut u8, *mut f64) -> c_int,
        |f| {
            let b = u8s.as_mut_ptr();
            f(
                c,
                b,
                b.add(1),
                b.add(2),
                b.add(3),
                b.add(4),
                f64s.as_mut_ptr(),
            )
        }
    );
    refused!(
        "fmi3GetNumberOfVariableDependencies",
        unsafe extern "C" fn(P, u32, *mut usize) -> c_int,
        |f| f(c, vrs[0], sizes.as_mut_ptr())
    );
    refused!(
        "fmi3GetVariableDependencies",
        unsafe extern "C" fn(P, u32, *mut usize, *mut u32, *mut usize, *mut c_int, usize) -> c_int,
        |f| f(
            c,
            vrs[0],
            sizes.as_mut_ptr(),
            u32s.as_mut_ptr(),
            sizes.as_mut_ptr(),
            i32s.as_mut_ptr(),
            1
        )
    );
    type Derivative = unsafe extern "C" fn(
        P,
        *const u32,
        usize,
        *const u32,
        usize,
        *const f64,
        usize,
        *mut f64,
        usize,
    ) -> c_int;
    refused!("fmi3GetDirectionalDerivative", Derivative, |f| {
        let seed = [1.0];
        f(c, p, n, p, n, seed.as_ptr(), 1, f64s.as_mut_ptr(), 1)
    });
    refused!("fmi3GetAdjointDerivative", Derivative, |f| {
        let seed = [1.0];
        f(c, p, n, p, n, seed.as_ptr(), 1, f64s.as_mut_ptr(), 1)
    });
    refused!(
        "fmi3GetOutputDerivatives",
        unsafe extern "C" fn(P, *const u32, usize, *const i32, *mut f64, usize) -> c_int,
        |f| f(c, p, n, [1i32].as_ptr(), f64s.as_mut_ptr(), 1)
    );
    refused!(
        "fmi3GetIntervalDecimal",
        unsafe extern "C" fn(P, *const u32, usize, *mut f64, *mut c_int) -> c_int,
        |f| f(c, p, n, f64s.as_mut_ptr(), i32s.as_mut_ptr())
    );
    refused!(
        "fmi3GetIntervalFraction",
        unsafe extern "C" fn(P, *const u32, usize, *mut u64, *mut u64, *mut c_int) -> c_int,
        |f| {
            let q = u64s.as_mut_ptr();
            f(c, p, n, q, q.add(1), i32s.as_mut_ptr())
        }
    );
    refused!(
        "fmi3GetShiftDecimal",
        unsafe extern "C" fn(P, *const u32, usize, *mut f64) -> c_int,
        |f| f(c, p, n, f64s.as_mut_ptr())
    );
    refused!(
        "fmi3GetShiftFraction",
        unsafe extern "C" fn(P, *const u32, usize, *mut u64, *mut u64) -> c_int,
        |f| {
            let q = u64s.as_mut_ptr();
            f(c, p, n, q, q.add(1))
        }
    );
    refused!(
        "fmi3SetIntervalDecimal",
        unsafe extern "C" fn(P, *const u32, usize, *const f64) -> c_int,
        |f| f(c, p, n, [1e-3].as_ptr())
    );
    refused!(
        "fmi3SetIntervalFraction",
        unsafe extern "C" fn(P, *const u32, usize, *const u64, *const u64) -> c_int,
        |f| f(c, p, n, [1u64].as_ptr(), [1000u64].as_ptr())
    );
    refused!(
        "fmi3SetShiftDecimal",
        unsafe extern "C" fn(P, *const u32, usize, *const f64) -> c_int,
        |f| f(c, p, n, [0.0].as_ptr())
    );
    refused!(
        "fmi3SetShiftFraction",
        unsafe extern "C" fn(P, *const u32, usize, *const u64, *const u64) -> c_int,
        |f| f(c, p, n, [0u64].as_ptr(), [1u64].as_ptr())
    );
    refused!(
        "fmi3ActivateModelPartition",
        unsafe extern "C" fn(P, u32, f64) -> c_int,
        |f| f(c, 0, 0.0)
    );
    refused!(
        "fmi3CompletedIntegratorStep",
        unsafe extern "C" fn(P, u8, *mut u8, *mut u8) -> c_int,
        |f| {
            let b = u8s.as_mut_ptr();
            f(c, 1, b, b.add(1))
        }
    );
    refused!("fmi3SetTime", unsafe extern "C" fn(P, f64) -> c_int, |f| f(
        c, 0.0
    ));
    refused!(
        "fmi3SetContinuousStates",
        unsafe extern "C" fn(P, *const f64, usize) -> c_int,
        |f| f(c, [0.0].as_ptr(), 1)
    );
    type States = unsafe extern "C" fn(P, *mut f64, usize) -> c_int;
    refused!("fmi3GetContinuousStateDerivatives", States, |f| f(
        c,
        f64s.as_mut_ptr(),
        1
    ));
    refused!("fmi3GetEventIndicators", States, |f| f(
        c,
        f64s.as_mut_ptr(),
        1
    ));
    refused!("fmi3GetContinuousStates", States, |f| f(
        c,
        f64s.as_mut_ptr(),
        1
    ));
    refused!("fmi3GetNominalsOfContinuousStates", States, |f| f(
        c,
        f64s.as_mut_ptr(),
        1
    ));
    type Count = unsafe extern "C" fn(P, *mut usize) -> c_int;
    refused!("fmi3GetNumberOfEventIndicators", Count, |f| f(
        c,
        sizes.as_mut_ptr()
    ));
    refused!("fmi3GetNumberOfContinuousStates", Count, |f| f(
        c,
        sizes.as_mut_ptr()
    ));

    // Types GearPair has no variables of: an empty call is fine, a value reference is not.
    type Typed = unsafe extern "C" fn(P, *const u32, usize, *mut c_void, usize) -> c_int;
    for name in [
        "fmi3GetFloat32",
        "fmi3SetFloat32",
        "fmi3GetInt8",
        "fmi3SetInt8",
        "fmi3GetUInt8",
        "fmi3SetUInt8",
        "fmi3GetInt16",
        "fmi3SetInt16",
        "fmi3GetUInt16",
        "fmi3SetUInt16",
        "fmi3GetUInt32",
        "fmi3SetUInt32",
        "fmi3GetUInt64",
        "fmi3SetUInt64",
        "fmi3GetString",
        "fmi3SetString",
    ] {
        let f: Symbol<Typed> = fmu.sym(name);
        let buf = u64s.as_mut_ptr() as *mut c_void;
        // SAFETY: the standard's signature (every value array is a thin pointer); the buffer
        // holds 4 elements of any of these types.
        unsafe {
            assert_eq!(f(c, p, 0, buf, 0), OK, "{name}");
            assert_eq!(f(c, p, n, buf, 1), ERROR, "{name}");
        }
        assert!(logged(&format!("{name}: GearPair has no")), "{name}");
    }
    type Binary =
        unsafe extern "C" fn(P, *const u32, usize, *mut usize, *mut *const u8, usize) -> c_int;
    for name in ["fmi3GetBinary", "fmi3SetBinary"] {
        let f: Symbol<Binary> = fmu.sym(name);
        // SAFETY: as above.
        unsafe {
            assert_eq!(
                f(c, p, n, sizes.as_mut_ptr(), bins.as_mut_ptr(), 1),
                ERROR,
                "{name}"
            );
        }
    }
    type Clock = unsafe extern "C" fn(P, *const u32, usize, *mut u8) -> c_int;
    for name in ["fmi3GetClock", "fmi3SetClock"] {
        let f: Symbol<Clock> = fmu.sym(name);
        // SAFETY: as above.
        unsafe {
            assert_eq!(f(c, p, 0, u8s.as_mut_ptr()), OK, "{name}");
            assert_eq!(f(c, p, n, u8s.as_mut_ptr()), ERROR, "{name}");
        }
    }
    // Debug logging: known categories are taken, an unknown one is refused.
    let logging: Symbol<unsafe extern "C" fn(P, u8, usize, *const *const c_char) -> c_int> =
        fmu.sym("fmi3SetDebugLogging");
    let known = CString::new("logEvents").unwrap();
    let unknown = CString::new("logEverything").unwrap();
    // SAFETY: arrays of one C string.
    unsafe {
        assert_eq!(logging(c, 1, 1, [known.as_ptr()].as_ptr()), OK);
        assert_eq!(logging(c, 1, 1, [unknown.as_ptr()].as_ptr()), ERROR);
        assert_eq!(logging(c, 0, 0, std::ptr::null()), OK);
    }
    type InstSE = unsafe extern "C" fn(
        *const c_char,
        *const c_char,
        *const c_char,
        u8,
        u8,
        P,
        Option<Logger>,
        *const c_void,
        *const c_void,
        *const c_void,
    ) -> P;
    let se: Symbol<InstSE> = fmu.sym("fmi3InstantiateScheduledExecution");
    let name = CString::new("se").unwrap();
    // SAFETY: valid strings; null callbacks are the optional ones.
    let s = unsafe {
        se(
            name.as_ptr(),
            name.as_ptr(),
            std::ptr::null(),
            0,
            0,
            std::ptr::null_mut(),
            Some(log_message),
            std::ptr::null(),
            std::ptr::null(),
            std::ptr::null(),
        )
    };
    assert!(s.is_null());
    // Still usable after all of it.
    let (st, _, last) = fmu.step(c, 0.0, 1e-4);
    assert_eq!((st, last), (OK, 1e-4));
    fmu.free(c);
}
