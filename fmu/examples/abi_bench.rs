//! Cost of the C ABI: the core simulator stepped directly vs GearPair's fmi2DoStep + fmi2GetReal
//! through the shared library, at several communication steps.
//!
//!     cargo xtask fmu && cargo run --release -p gearphase-fmu --example abi_bench

use std::ffi::CString;
use std::time::Instant;

use gearphase_fmi2::Fmi2CallbackFunctions;
use libloading::Library;

use gearphase_fmi2::{
    Fmi2DoStep as DoStep, Fmi2GetReal as GetReal, Fmi2Instantiate as Instantiate,
    Fmi2SetReal as SetReal, Fmi2SetupExperiment as Setup, Fmi2Simple as Simple,
};

fn main() {
    let so = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "target/fmu/libgearphase_fmu.so".into());
    // SAFETY: our own library; the symbol types are fmi2FunctionTypes.h's (gearphase-fmi2).
    unsafe {
        let lib = Library::new(&so).expect("cargo xtask fmu first");
        let inst: libloading::Symbol<Instantiate> = lib.get(b"fmi2Instantiate").unwrap();
        let setup: libloading::Symbol<Setup> = lib.get(b"fmi2SetupExperiment").unwrap();
        let enter: libloading::Symbol<Simple> = lib.get(b"fmi2EnterInitializationMode").unwrap();
        let exit: libloading::Symbol<Simple> = lib.get(b"fmi2ExitInitializationMode").unwrap();
        let set: libloading::Symbol<SetReal> = lib.get(b"fmi2SetReal").unwrap();
        let get: libloading::Symbol<GetReal> = lib.get(b"fmi2GetReal").unwrap();
        let step: libloading::Symbol<DoStep> = lib.get(b"fmi2DoStep").unwrap();
        let cb = Fmi2CallbackFunctions {
            logger: None,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        };
        let name = CString::new("bench").unwrap();
        let guid = CString::new(gearphase_fmu::xml::guid()).unwrap();
        let omega = 3000.0 * std::f64::consts::TAU / 60.0;
        println!(
            "{:>10} {:>14} {:>14} {:>12} {:>12}",
            "comm step", "core s/sim-s", "ABI s/sim-s", "overhead", "per call"
        );
        for &h in &[1e-5, 1e-4, 1e-3] {
            let sim_time = 2.0;
            let n = (sim_time / h) as usize;
            let mut sim = gearphase::Simulation::new(&gearphase::Config::default()).unwrap();
            sim.set_speed_rad_s(omega).unwrap();
            let t = Instant::now();
            let mut acc = 0.0;
            for _ in 0..n {
                sim.advance(h).unwrap();
                acc += sim.outputs().dte_m;
            }
            let core = t.elapsed().as_secs_f64();
            let c = inst(name.as_ptr(), 1, guid.as_ptr(), std::ptr::null(), &cb, 0, 0);
            setup(c, 0, 0.0, 0.0, 0, 0.0);
            enter(c);
            exit(c);
            set(c, [1u32].as_ptr(), 1, [omega].as_ptr());
            let vrs = [10u32, 11, 12, 13];
            let mut out = [0.0; 4];
            let t = Instant::now();
            let mut time = 0.0;
            for _ in 0..n {
                step(c, time, h, 1);
                time += h;
                get(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr());
                acc += out[0];
            }
            let abi = t.elapsed().as_secs_f64();
            println!(
                "{h:>10.0e} {:>14.4} {:>14.4} {:>11.1}% {:>9.0} ns   (checksum {acc:.3e})",
                core / sim_time,
                abi / sim_time,
                (abi / core - 1.0) * 100.0,
                (abi - core) / n as f64 * 1e9
            );
        }
    }
}
