//! Drives the built shared library through its C ABI with libloading, as a master would:
//! life cycle, stepping, FMU state round trips and every kind of bad call.

use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::path::PathBuf;
use std::sync::Mutex;

use gearphase_fmi2::{Fmi2CallbackFunctions, Fmi2CallbackLogger};
use libloading::{Library, Symbol};

static LOG: Mutex<Vec<String>> = Mutex::new(Vec::new());

extern "C" fn logger(
    _env: *mut c_void,
    _name: *const c_char,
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

/// The value reference of variable `name` in the FMU's table.
fn vr(name: &str) -> c_uint {
    gearphase_fmu::vars::VARIABLES
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .vr
}

fn last_log() -> String {
    LOG.lock().unwrap().last().cloned().unwrap_or_default()
}

fn so_path() -> PathBuf {
    // target/<profile>/deps/abi-<hash> -> target/<profile>/libgearphase_fmu.so
    let exe = std::env::current_exe().unwrap();
    exe.parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("libgearphase_fmu.so")
}

// The standard's function types, defined once (gearphase-fmi2), under short names.
use gearphase_fmi2::{
    Fmi2DeSerializeFmuState as Deserialize, Fmi2DoStep as DoStep, Fmi2FreeInstance as Free,
    Fmi2GetFmuState as GetState, Fmi2GetInteger as GetInt, Fmi2GetReal as GetReal,
    Fmi2Instantiate as Instantiate, Fmi2SerializeFmuState as Serialize,
    Fmi2SerializedFmuStateSize as StateSize, Fmi2SetFmuState as SetState, Fmi2SetInteger as SetInt,
    Fmi2SetReal as SetReal, Fmi2SetupExperiment as Setup, Fmi2Simple as Simple,
};

struct Fmu {
    lib: Library,
    callbacks: Box<Fmi2CallbackFunctions>,
}

const OK: c_int = 0;
const ERROR: c_int = 3;

impl Fmu {
    fn load() -> Fmu {
        let path = so_path();
        // SAFETY: loading our own cdylib, whose initialisers are Rust's (none of ours).
        let lib = unsafe { Library::new(&path) }.unwrap_or_else(|e| {
            panic!("cannot load {}: {e}; build it first: cargo build --profile test -p gearphase-fmu --lib", path.display())
        });
        // SAFETY: x86-64 and aarch64 SysV pass the fixed arguments of a variadic call exactly
        // as for a non-variadic one; the FMU never passes variadic arguments.
        let logger: Fmi2CallbackLogger = Some(unsafe {
            std::mem::transmute::<
                *const (),
                unsafe extern "C" fn(
                    *mut c_void,
                    *const c_char,
                    c_int,
                    *const c_char,
                    *const c_char,
                    ...
                ),
            >(logger as *const ())
        });
        let callbacks = Box::new(Fmi2CallbackFunctions {
            logger,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        });
        Fmu { lib, callbacks }
    }

    fn sym<T>(&self, name: &str) -> Symbol<'_, T> {
        // SAFETY: the types above mirror fmi2FunctionTypes.h.
        unsafe { self.lib.get(name.as_bytes()) }.unwrap_or_else(|_| panic!("symbol {name}"))
    }

    fn instantiate_at(&self, guid: &str, resources: &str) -> *mut c_void {
        let name = CString::new("train").unwrap();
        let guid = CString::new(guid).unwrap();
        let res = CString::new(resources).unwrap();
        let f: Symbol<Instantiate> = self.sym("fmi2Instantiate");
        // SAFETY: valid strings and callbacks that outlive the instance.
        unsafe {
            f(
                name.as_ptr(),
                1,
                guid.as_ptr(),
                res.as_ptr(),
                &*self.callbacks,
                0,
                0,
            )
        }
    }

    fn instantiate_with(&self, guid: &str) -> *mut c_void {
        let name = CString::new("gear").unwrap();
        let guid = CString::new(guid).unwrap();
        let f: Symbol<Instantiate> = self.sym("fmi2Instantiate");
        // SAFETY: valid strings and callbacks that outlive the instance.
        unsafe {
            f(
                name.as_ptr(),
                1,
                guid.as_ptr(),
                std::ptr::null(),
                &*self.callbacks,
                0,
                0,
            )
        }
    }

    fn instantiate(&self) -> *mut c_void {
        let c = self.instantiate_with(&gearphase_fmu::xml::guid());
        assert!(!c.is_null());
        c
    }

    fn call(&self, name: &str, c: *mut c_void) -> c_int {
        let f: Symbol<Simple> = self.sym(name);
        // SAFETY: c is a live instance or null (tested on purpose).
        unsafe { f(c) }
    }

    fn init(&self, c: *mut c_void) {
        let f: Symbol<Setup> = self.sym("fmi2SetupExperiment");
        // SAFETY: live instance.
        assert_eq!(unsafe { f(c, 0, 0.0, 0.0, 0, 0.0) }, OK);
        assert_eq!(self.call("fmi2EnterInitializationMode", c), OK);
        assert_eq!(self.call("fmi2ExitInitializationMode", c), OK);
    }

    fn get(&self, c: *mut c_void, vrs: &[u32]) -> (c_int, Vec<f64>) {
        let f: Symbol<GetReal> = self.sym("fmi2GetReal");
        let mut out = vec![0.0; vrs.len()];
        // SAFETY: arrays of matching length.
        let s = unsafe { f(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (s, out)
    }

    fn set(&self, c: *mut c_void, vrs: &[u32], vals: &[f64]) -> c_int {
        let f: Symbol<SetReal> = self.sym("fmi2SetReal");
        // SAFETY: arrays of matching length.
        unsafe { f(c, vrs.as_ptr(), vrs.len(), vals.as_ptr()) }
    }

    fn step(&self, c: *mut c_void, t: f64, h: f64) -> c_int {
        let f: Symbol<DoStep> = self.sym("fmi2DoStep");
        // SAFETY: live instance.
        unsafe { f(c, t, h, 1) }
    }

    fn free(&self, c: *mut c_void) {
        let f: Symbol<Free> = self.sym("fmi2FreeInstance");
        // SAFETY: instance from instantiate, freed once.
        unsafe { f(c) }
    }
}

const SPEED: u32 = 1;
const DTE: u32 = 10;
const OUTPUTS: [u32; 9] = [10, 11, 12, 13, 15, 16, 17, 18, 19];

/// Stepping at 3000 rpm through the ABI gives exactly what the core's pair simulator gives for
/// the same intervals, every output bit for bit (the FMU adds nothing to the physics; it runs
/// the pair as a two-body train on the pair kernel, which is the pair's own solver).
#[test]
fn steps_match_the_core_simulator() {
    let fmu = Fmu::load();
    let c = fmu.instantiate();
    fmu.init(c);
    let omega = 3000.0 * std::f64::consts::TAU / 60.0;
    assert_eq!(fmu.set(c, &[SPEED], &[omega]), OK);
    let mut sim = gearphase::Simulation::new(&gearphase::Config::default()).unwrap();
    sim.set_speed_rad_s(omega).unwrap();
    let mut t = 0.0;
    for _ in 0..200 {
        assert_eq!(fmu.step(c, t, 1e-3), OK);
        sim.advance(1e-3).unwrap();
        t += 1e-3;
        let (s, v) = fmu.get(c, &OUTPUTS);
        assert_eq!(s, OK);
        let o = sim.outputs();
        let want = [
            o.dte_m,
            o.dte_velocity_m_s,
            o.mesh_force_n,
            o.mesh_stiffness_n_m,
            o.theta1_rad,
            o.theta2_rad,
            o.omega1_rad_s,
            o.omega2_rad_s,
            o.mesh_phase,
        ];
        assert_eq!(v, want);
    }
    let (_, time) = fmu.get(c, &[0]);
    assert!((time[0] - 0.2).abs() < 1e-12);
    assert_eq!(fmu.call("fmi2Terminate", c), OK);
    fmu.free(c);
}

/// A seeded tooth fault and pitch errors reach GearPair.fmu as its parameters (enumerations
/// from 1, integers, reals), and its outputs are the core simulator's of the same
/// configuration, bit for bit (reference: `gearphase::Simulation`), and not the healthy ones.
#[test]
fn a_faulty_pair_steps_as_the_core_does() {
    use gearphase_fmu::vars::VARIABLES;
    let fmu = Fmu::load();
    let seti: Symbol<SetInt> = fmu.sym("fmi2SetInteger");
    let vr = |name: &str| VARIABLES.iter().find(|v| v.name == name).unwrap().vr;
    let c = fmu.instantiate();
    for (name, x) in [
        ("fault.gear", 2), // pinion: the second of none, pinion, gear
        ("fault.kind", 1), // crack
        ("fault.tooth", 7),
        ("teeth.pitch_grade_gear", 5),
    ] {
        assert_eq!(
            // SAFETY: one value for one value reference.
            unsafe { seti(c, [vr(name)].as_ptr(), 1, [x].as_ptr()) },
            OK,
            "{name}"
        );
    }
    assert_eq!(fmu.set(c, &[vr("fault.severity")], &[0.6]), OK);
    fmu.init(c);
    let omega = 3000.0 * std::f64::consts::TAU / 60.0;
    assert_eq!(fmu.set(c, &[SPEED], &[omega]), OK);
    let mut cfg = gearphase::Config::default();
    cfg.fault.gear = gearphase::params::FaultGear::Pinion;
    cfg.fault.tooth = 7;
    cfg.fault.severity = 0.6;
    cfg.teeth.pitch_grade_gear = 5;
    let mut sim = gearphase::Simulation::new(&cfg).unwrap();
    sim.set_speed_rad_s(omega).unwrap();
    let mut healthy = gearphase::Simulation::new(&gearphase::Config::default()).unwrap();
    healthy.set_speed_rad_s(omega).unwrap();
    let mut t = 0.0;
    let mut apart = 0.0f64;
    for _ in 0..200 {
        assert_eq!(fmu.step(c, t, 1e-3), OK);
        sim.advance(1e-3).unwrap();
        healthy.advance(1e-3).unwrap();
        t += 1e-3;
        let (s, v) = fmu.get(c, &OUTPUTS[..4]);
        assert_eq!(s, OK);
        let o = sim.outputs();
        assert_eq!(
            v,
            [
                o.dte_m,
                o.dte_velocity_m_s,
                o.mesh_force_n,
                o.mesh_stiffness_n_m
            ]
        );
        apart = apart.max((o.dte_m - healthy.outputs().dte_m).abs());
    }
    assert!(apart > 1e-7, "the fault changed nothing: {apart}");
    assert_eq!(fmu.call("fmi2Terminate", c), OK);
    fmu.free(c);
}

/// Get/Set FMU state and the serialized form continue bit-identically, in the same instance and
/// in a fresh one; corrupt bytes are refused with fmi2Error.
#[test]
fn fmu_state_round_trips() {
    let fmu = Fmu::load();
    let c = fmu.instantiate();
    fmu.init(c);
    fmu.set(c, &[SPEED], &[320.0]);
    let mut t = 0.0;
    for _ in 0..50 {
        fmu.step(c, t, 1e-3);
        t += 1e-3;
    }
    let get_state: Symbol<GetState> = fmu.sym("fmi2GetFMUstate");
    let set_state: Symbol<SetState> = fmu.sym("fmi2SetFMUstate");
    let size: Symbol<StateSize> = fmu.sym("fmi2SerializedFMUstateSize");
    let ser: Symbol<Serialize> = fmu.sym("fmi2SerializeFMUstate");
    let de: Symbol<Deserialize> = fmu.sym("fmi2DeSerializeFMUstate");
    let mut st: *mut c_void = std::ptr::null_mut();
    // SAFETY: live instance, state pointer owned by this test.
    unsafe {
        assert_eq!(get_state(c, &mut st), OK);
        let mut n = 0usize;
        assert_eq!(size(c, st, &mut n), OK);
        let mut bytes = vec![0 as c_char; n];
        assert_eq!(ser(c, st, bytes.as_mut_ptr(), n), OK);
        let t0 = t;
        let run = |from: f64| {
            let mut t = from;
            let mut out = Vec::new();
            for _ in 0..50 {
                assert_eq!(fmu.step(c, t, 1e-3), OK);
                t += 1e-3;
                out.push(fmu.get(c, &OUTPUTS).1);
            }
            out
        };
        let first = run(t0);
        assert_eq!(set_state(c, st), OK);
        assert_eq!(run(t0), first, "restore in the same instance");
        // A fresh instance from the serialized bytes.
        let c2 = fmu.instantiate();
        let mut st2: *mut c_void = std::ptr::null_mut();
        assert_eq!(de(c2, bytes.as_ptr(), n, &mut st2), OK);
        assert_eq!(set_state(c2, st2), OK);
        let mut t = t0;
        for row in &first {
            assert_eq!(fmu.step(c2, t, 1e-3), OK);
            t += 1e-3;
            assert_eq!(&fmu.get(c2, &OUTPUTS).1, row, "restore in a fresh instance");
        }
        // Corrupt bytes.
        let mut bad = bytes.clone();
        bad[0] = b'X' as c_char;
        let mut st3: *mut c_void = std::ptr::null_mut();
        assert_eq!(de(c2, bad.as_ptr(), n, &mut st3), ERROR);
        assert!(last_log().contains("bad magic"), "{}", last_log());
        let cut = n / 2;
        assert_eq!(de(c2, bytes.as_ptr(), cut, &mut st3), ERROR);
        assert!(st3.is_null());
        let free_state: Symbol<unsafe extern "C" fn(*mut c_void, *mut *mut c_void) -> c_int> =
            fmu.sym("fmi2FreeFMUstate");
        assert_eq!(free_state(c, &mut st), OK);
        assert_eq!(free_state(c2, &mut st2), OK);
        assert!(st.is_null());
        fmu.free(c2);
    }
    fmu.free(c);
}

/// Every misuse gives fmi2Error (or fmi2Discard) and a logged message naming the problem;
/// nothing crashes and the instance stays usable.
#[test]
fn bad_calls_are_refused_with_a_message() {
    let fmu = Fmu::load();
    assert!(fmu.instantiate_with("{wrong-guid}").is_null());
    assert!(last_log().contains("GUID"), "{}", last_log());

    assert_eq!(
        fmu.call("fmi2EnterInitializationMode", std::ptr::null_mut()),
        ERROR
    );
    fmu.free(std::ptr::null_mut());

    let c = fmu.instantiate();
    assert_eq!(fmu.step(c, 0.0, 1e-3), ERROR);
    assert!(
        last_log().contains("fmi2DoStep is not allowed in state Instantiated"),
        "{}",
        last_log()
    );
    let getr: Symbol<GetReal> = fmu.sym("fmi2GetReal");
    assert_eq!(
        // SAFETY: deliberately null arrays with n > 0.
        unsafe { getr(c, std::ptr::null(), 1, std::ptr::null_mut()) },
        ERROR
    );
    assert!(last_log().contains("null"));
    assert_eq!(fmu.get(c, &[999]).0, ERROR);
    assert!(last_log().contains("unknown value reference 999"));
    let geti: Symbol<GetInt> = fmu.sym("fmi2GetInteger");
    let mut iv = [0 as c_int];
    assert_eq!(
        // SAFETY: valid arrays.
        unsafe { geti(c, [DTE].as_ptr(), 1, iv.as_mut_ptr()) },
        ERROR
    );
    assert!(
        last_log().contains("is Real, not Integer"),
        "{}",
        last_log()
    );
    assert_eq!(fmu.set(c, &[DTE], &[1.0]), ERROR);
    assert!(last_log().contains("cannot be set"));
    assert_eq!(fmu.set(c, &[vr("mesh.contact_ratio")], &[2.5]), ERROR);
    assert!(
        last_log().contains("mesh.contact_ratio = 2.5: allowed [1, 2]; refused"),
        "{}",
        last_log()
    );
    assert_eq!(fmu.set(c, &[vr("mesh.contact_ratio")], &[1.5]), OK);

    fmu.init(c);
    assert_eq!(fmu.set(c, &[vr("mesh.contact_ratio")], &[1.6]), ERROR);
    assert!(last_log().contains("cannot be set after initialization"));
    assert_eq!(fmu.set(c, &[SPEED], &[f64::NAN]), ERROR);
    assert!(
        last_log().contains("input_speed = NaN: allowed [-1e5, 1e5]; refused"),
        "{}",
        last_log()
    );
    assert_eq!(fmu.get(c, &[SPEED]).1[0], 0.0, "the last good input stays");
    assert_eq!(fmu.step(c, 0.5, 1e-3), ERROR);
    assert!(last_log().contains("does not match the FMU time"));
    assert_eq!(fmu.step(c, 0.0, 0.0), ERROR);
    assert_eq!(fmu.step(c, 0.0, -1e-3), ERROR);
    assert_eq!(fmu.step(c, 0.0, f64::NAN), ERROR);
    assert_eq!(fmu.step(c, 0.0, 1e-3), OK, "still usable");
    assert_eq!(fmu.call("fmi2CancelStep", c), ERROR);
    let setint: Symbol<SetInt> = fmu.sym("fmi2SetInteger");
    assert_eq!(
        // SAFETY: valid arrays.
        unsafe { setint(c, [vr("mesh.fourier_terms")].as_ptr(), 1, [10].as_ptr()) },
        ERROR
    );
    // Messages reach printf-style loggers with every % escaped.
    let dbg: Symbol<
        unsafe extern "C" fn(*mut c_void, c_int, usize, *const *const c_char) -> c_int,
    > = fmu.sym("fmi2SetDebugLogging");
    let cat = CString::new("a%s").unwrap();
    // SAFETY: one valid category string.
    assert_eq!(unsafe { dbg(c, 1, 1, [cat.as_ptr()].as_ptr()) }, ERROR);
    assert!(last_log().contains("\"a%%s\""), "{}", last_log());
    assert_eq!(fmu.call("fmi2Reset", c), OK);
    assert_eq!(
        fmu.get(c, &[vr("mesh.contact_ratio")]).1[0],
        1.75,
        "reset restores defaults"
    );
    fmu.free(c);

    // A diverging state: no backlash inside the parametric instability tongue.
    let c = fmu.instantiate();
    assert_eq!(fmu.set(c, &[vr("gear.backlash_m")], &[0.0]), OK);
    fmu.init(c);
    fmu.set(c, &[SPEED], &[3250.0 * std::f64::consts::TAU / 60.0]);
    let mut status = OK;
    let mut t = 0.0;
    for _ in 0..100 {
        status = fmu.step(c, t, 0.1);
        if status != OK {
            break;
        }
        t += 0.1;
    }
    assert_eq!(status, ERROR);
    assert!(last_log().contains("diverged"), "{}", last_log());
    assert_eq!(fmu.step(c, t, 0.1), ERROR, "no stepping after an error");
    assert_eq!(fmu.call("fmi2Reset", c), OK);
    fmu.free(c);
}

/// A thousand instances live at once, independently.
fn rss_kb() -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

/// A thousand instances live at once, independently, each well under 1 MB.
#[test]
fn a_thousand_instances() {
    let fmu = Fmu::load();
    let before = rss_kb();
    let cs: Vec<*mut c_void> = (0..1000).map(|_| fmu.instantiate()).collect();
    for (i, &c) in cs.iter().enumerate() {
        fmu.init(c);
        fmu.set(c, &[SPEED], &[10.0 * i as f64]);
        assert_eq!(fmu.step(c, 0.0, 1e-4), OK);
    }
    let (_, a) = fmu.get(cs[0], &[DTE]);
    let (_, b) = fmu.get(cs[999], &[SPEED]);
    assert!(a[0] > 2e-4);
    assert_eq!(b[0], 9990.0);
    let per_instance_kb = (rss_kb().saturating_sub(before)) / 1000;
    assert!(per_instance_kb < 1024, "{per_instance_kb} kB per instance");
    for c in cs {
        fmu.free(c);
    }
}

/// The FMU's parameters are the core schema's rows: each has the row's range as min/max, and
/// through the C ABI each bound is taken and read back, one step beyond each is refused with the
/// value unchanged (FMI Real, Integer and Enumeration alike), exactly as the core's own check
/// decides (`Field::check`, the reference).
#[test]
fn schema_bounds_through_the_abi() {
    use gearphase::schema::{self, Kind as SchemaKind, Scope, Value};
    use gearphase_fmu::vars::{Param, Role, VARIABLES};
    let fmu = Fmu::load();
    let seti: Symbol<SetInt> = fmu.sym("fmi2SetInteger");
    let geti: Symbol<GetInt> = fmu.sym("fmi2GetInteger");
    let mut checked = 0;
    for f in schema::FIELDS.iter().filter(|f| f.scope == Scope::Model) {
        let var = VARIABLES
            .iter()
            .find(|v| v.name == f.name)
            .unwrap_or_else(|| panic!("schema row {} is not an FMU variable", f.name));
        assert!(matches!(var.role, Role::Param(Param::Field(g)) if g.name == f.name));
        let c = fmu.instantiate();
        let (probes, beyond): (Vec<f64>, Vec<f64>) = match f.kind {
            SchemaKind::Choice(names) => {
                assert_eq!((var.min, var.max), (Some(1.0), Some(names.len() as f64)));
                (
                    (1..=names.len()).map(|i| i as f64).collect(),
                    vec![0.0, names.len() as f64 + 1.0],
                )
            }
            SchemaKind::Integer => {
                assert_eq!((var.min, var.max), (Some(f.min), Some(f.max)), "{}", f.name);
                (vec![f.min, f.max], vec![f.min - 1.0, f.max + 1.0])
            }
            _ => {
                assert_eq!((var.min, var.max), (Some(f.min), Some(f.max)), "{}", f.name);
                let d = |x: f64| x.abs().max(1e-300) * 1e-9;
                (vec![f.min, f.max], vec![f.min - d(f.min), f.max + d(f.max)])
            }
        };
        let integer = var.kind == gearphase_fmu::vars::Kind::Integer;
        let set = |x: f64| -> c_int {
            if integer {
                // SAFETY: one value for one value reference.
                unsafe { seti(c, [var.vr].as_ptr(), 1, [x as c_int].as_ptr()) }
            } else {
                fmu.set(c, &[var.vr], &[x])
            }
        };
        let get = || -> f64 {
            if integer {
                let mut out = [0 as c_int];
                assert_eq!(
                    // SAFETY: one value for one value reference.
                    unsafe { geti(c, [var.vr].as_ptr(), 1, out.as_mut_ptr()) },
                    OK
                );
                f64::from(out[0])
            } else {
                fmu.get(c, &[var.vr]).1[0]
            }
        };
        for x in probes {
            assert_eq!(set(x), OK, "{} = {x}: {}", f.name, last_log());
            assert_eq!(get(), x, "{}", f.name);
        }
        let before = get();
        for x in beyond {
            let core = match f.kind {
                SchemaKind::Choice(_) => Value::Choice(format!("item {x}")),
                SchemaKind::Integer => Value::Integer(x as i64),
                _ => Value::Real(x),
            };
            assert!(
                f.check(f.name, &core).is_err(),
                "the core takes {} = {x}",
                f.name
            );
            assert_eq!(set(x), ERROR, "{} = {x} accepted", f.name);
            assert!(last_log().contains(f.name), "{}", last_log());
            assert_eq!(get(), before, "{}: a refused value changed it", f.name);
        }
        fmu.free(c);
        checked += 1;
    }
    // The sub-pair slots take the element rows' ranges.
    let list = &schema::SUB_PAIRS;
    for (j, f) in list.fields.iter().enumerate() {
        for i in [0, list.max_len - 1] {
            let name = list.path(i, f);
            let var = VARIABLES.iter().find(|v| v.name == name).unwrap();
            assert_eq!((var.min, var.max), (Some(f.min), Some(f.max)), "{name}");
            assert_eq!(
                var.vr,
                gearphase_fmu::vars::VR_SUB_PAIRS + 10 * i as u32 + j as u32
            );
            let c = fmu.instantiate();
            assert_eq!(fmu.set(c, &[var.vr], &[f.max]), OK);
            assert_eq!(fmu.set(c, &[var.vr], &[f.max * (1.0 + 1e-9) + 1e-9]), ERROR);
            assert!(last_log().contains(&name), "{}", last_log());
            assert_eq!(fmu.get(c, &[var.vr]).1[0], f.max);
            fmu.free(c);
        }
    }
    assert!(checked >= 20, "{checked} rows checked");
}

fn logged(text: &str) -> bool {
    LOG.lock().unwrap().iter().any(|m| m.contains(text))
}

/// The library is also a GearTrain.fmu when its resources hold a train: instantiated through
/// the C ABI with the train's GUID and a `file:` URI (percent-escaped), it steps; a broken
/// train file, a GUID of another train, and resource locations that are not usable file URIs
/// are refused with a null component and a message.
#[test]
fn the_library_is_a_gear_train_fmu_from_its_resources() {
    let fmu = Fmu::load();
    let text = include_str!("../../examples/trains/gearbox.toml");
    let dir = std::env::temp_dir().join(format!("gear train {}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("train.toml"), text).unwrap();
    std::fs::write(dir.join("model_identifier.txt"), "GearTrain").unwrap();
    let uri = format!("file://{}", dir.display()).replace(' ', "%20");
    let spec = gearphase_fmu::spec::Spec::train(text, "GearTrain").unwrap();
    let guid = gearphase_fmu::xml::guid_of(&spec);
    let c = fmu.instantiate_at(&guid, &uri);
    assert!(!c.is_null(), "{:?}", LOG.lock().unwrap());
    let setup: Symbol<Setup> = fmu.sym("fmi2SetupExperiment");
    let step: Symbol<DoStep> = fmu.sym("fmi2DoStep");
    let get: Symbol<GetReal> = fmu.sym("fmi2GetReal");
    let set: Symbol<SetReal> = fmu.sym("fmi2SetReal");
    let dte = spec
        .variables
        .iter()
        .find(|v| v.name == "stage_2.dte")
        .unwrap()
        .vr;
    let speed = spec
        .variables
        .iter()
        .find(|v| v.name == "input_speed")
        .unwrap()
        .vr;
    // SAFETY: a live component; arrays of the lengths passed.
    unsafe {
        assert_eq!(setup(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmu.call("fmi2EnterInitializationMode", c), OK);
        assert_eq!(set(c, &speed, 1, &300.0), OK);
        assert_eq!(fmu.call("fmi2ExitInitializationMode", c), OK);
        for k in 0..100 {
            assert_eq!(step(c, k as f64 * 1e-5, 1e-5, 1), OK);
        }
        let mut x = f64::NAN;
        assert_eq!(get(c, &dte, 1, &mut x), OK);
        assert!(x > 1e-5 && x < 1e-4, "stage 2 DTE {x}");
        // A GearPair value reference the train does not have.
        assert_eq!(get(c, &vr("theta1"), 1, &mut x), ERROR);
    }
    let free: Symbol<Free> = fmu.sym("fmi2FreeInstance");
    // SAFETY: freed once.
    unsafe { free(c) };
    // Another train's GUID.
    assert!(fmu
        .instantiate_at("{00000000-0000-0000-0000-000000000000}", &uri)
        .is_null());
    assert!(logged("from resources/train.toml"));
    // The refusal names the cause, never the GUID an edited train would need.
    assert!(!LOG
        .lock()
        .unwrap()
        .iter()
        .any(|m| m.contains("{00000000-0000") && m.contains(&guid)));
    // A broken train file.
    std::fs::write(dir.join("train.toml"), "[train]\ninput = 3\n").unwrap();
    assert!(fmu.instantiate_at(&guid, &uri).is_null());
    assert!(logged("resources/train.toml:"));
    // Resource locations that lead nowhere: the GUID is then GearPair's or nothing.
    for bad in [
        "http://example.com/r",
        "file:///nonexistent/dir",
        "file:///tmp/%zz",
        "",
        "file:",
    ] {
        assert!(fmu.instantiate_at(&guid, bad).is_null(), "{bad}");
    }
    assert!(logged("does not match this FMU"));
    assert!(logged(
        "holds no resources/train.toml this library can read"
    ));
    std::fs::remove_dir_all(&dir).ok();
}

/// The derived geometry is readable as calculated parameters: before initialization it follows
/// the parameters as set (the reference: the core's `geometry::REPORTED` for the same
/// configuration, bit for bit), it cannot be set, and a combination of parameters the model
/// refuses makes it an error naming the reason instead of a number.
#[test]
fn derived_geometry_is_read_as_calculated_parameters() {
    let fmu = Fmu::load();
    let c = fmu.instantiate();
    let derived: Vec<u32> = gearphase::geometry::REPORTED
        .iter()
        .map(|r| vr(r.name))
        .collect();
    let mut cfg = gearphase::Config::default();
    cfg.mesh.stiffness_model = gearphase::params::StiffnessModel::Iso6336;
    cfg.gear.centre_distance_m = 0.1503;
    cfg.gear.thickness_allowance_gear_m = 40e-6;
    cfg.gear.backlash_from = gearphase::params::BacklashFrom::Geometry;
    assert_eq!(fmu.call("fmi2EnterInitializationMode", c), OK);
    let codes = [
        ("mesh.stiffness_model_code", 2.0),
        ("gear.backlash_from_code", 2.0),
    ];
    let set_int: Symbol<SetInt> = fmu.sym("fmi2SetInteger");
    for (name, code) in codes {
        let v = [code as c_int];
        // SAFETY: arrays of length one.
        let status = unsafe { set_int(c, &vr(name), 1, v.as_ptr()) };
        assert_eq!(status, OK, "{name}");
    }
    let reals = [
        vr("gear.centre_distance_m"),
        vr("gear.thickness_allowance_gear_m"),
    ];
    assert_eq!(fmu.set(c, &reals, &[0.1503, 40e-6]), OK);
    let (s, got) = fmu.get(c, &derived);
    assert_eq!(s, OK, "{}", last_log());
    for (r, x) in gearphase::geometry::REPORTED.iter().zip(&got) {
        assert_eq!(x.to_bits(), (r.value)(&cfg).to_bits(), "{}", r.name);
    }
    let j = gearphase::geometry::REPORTED
        .iter()
        .position(|r| r.name == "derived.backlash_m")
        .unwrap();
    assert!((got[j] - cfg.geometry().backlash_m).abs() < 1e-15 && got[j] > 100e-6);
    // Read only.
    assert_eq!(fmu.set(c, &derived[..1], &[0.1]), ERROR);
    assert!(
        last_log().contains("calculated parameter"),
        "{}",
        last_log()
    );
    // Closer than the teeth fit: no geometry to report.
    assert_eq!(fmu.set(c, &reals[..1], &[0.1499]), OK);
    assert_eq!(fmu.get(c, &derived).0, ERROR);
    assert!(
        last_log().contains("gear.centre_distance_m"),
        "{}",
        last_log()
    );
    fmu.free(c);
    // Under the rectangular model, a pinion tip inside its base circle: the rows the geometry
    // cannot give are an error naming the row and the reason, not NaN; the others numbers,
    // also when one call names a row a thousand times.
    let c = fmu.instantiate();
    assert_eq!(fmu.call("fmi2EnterInitializationMode", c), OK);
    let v = [10 as c_int];
    // SAFETY: arrays of length one.
    let status = unsafe { set_int(c, &vr("gear.teeth_pinion"), 1, v.as_ptr()) };
    assert_eq!(status, OK);
    let odd = [vr("gear.profile_shift_pinion"), vr("gear.addendum_factor")];
    assert_eq!(fmu.set(c, &odd, &[-1.0, 0.5]), OK);
    assert_eq!(fmu.get(c, &[vr("derived.path_e_m")]).0, ERROR);
    let log = last_log();
    assert!(
        log.contains("derived.path_e_m is not defined") && log.contains("tip diameter"),
        "{log}"
    );
    let (s, r) = fmu.get(c, &[vr("derived.reference_radius_pinion_m"); 1000]);
    assert_eq!(s, OK, "{}", last_log());
    assert!(r.iter().all(|&x| x == 0.015), "{:?}", &r[..3]);
    fmu.free(c);
}
