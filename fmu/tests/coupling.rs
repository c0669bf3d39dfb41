//! GearPair's coupling modes in-process: hostile inputs per mode, the torque-driven stage
//! against the pair, and FMU states that continue exactly in the flange mode.

use gearphase::params::Config;
use gearphase::Simulation;
use gearphase_fmu::instance::{Instance, Saved, Status};
use gearphase_fmu::vars::{Kind, VARIABLES};

fn vr(name: &str) -> (u32, Kind) {
    let v = VARIABLES.iter().find(|v| v.name == name).unwrap();
    (v.vr, v.kind)
}

fn set(i: &mut Instance, name: &str, x: f64) -> Status {
    let (r, k) = vr(name);
    i.set(&[r], k, &[x])
}

fn get(i: &mut Instance, name: &str) -> f64 {
    let (r, k) = vr(name);
    let mut out = [f64::NAN];
    assert_eq!(i.get(&[r], k, &mut out), Status::Ok, "{name}");
    out[0]
}

fn started(mode: f64, speed: f64, extra: &[(&str, f64)]) -> Instance {
    let mut i = Instance::new("t", Box::new(|_, _, _| {}), false);
    assert_eq!(i.setup_experiment(0.0, None), Status::Ok);
    assert_eq!(i.enter_initialization(), Status::Ok);
    assert_eq!(set(&mut i, "coupling.mode", mode), Status::Ok);
    assert_eq!(set(&mut i, "input_speed", speed), Status::Ok);
    for (n, x) in extra {
        assert_eq!(set(&mut i, n, *x), Status::Ok, "{n}");
    }
    assert_eq!(i.exit_initialization(), Status::Ok);
    i
}

fn outputs(i: &mut Instance) -> Vec<f64> {
    [
        "dte",
        "output_angle",
        "output_speed",
        "input_shaft_angle",
        "input_flange_torque",
        "input_angle",
        "input_torque",
        "load_torque",
        "input_speed",
    ]
    .iter()
    .map(|n| get(i, n))
    .collect()
}

/// Each mode refuses, with fmi2Error and every value kept, the inputs it does not read when
/// set to a new value (the value it holds is accepted), and NaN, infinite and out-of-range
/// flange inputs; the exact solver is refused for the stage modes at initialization.
#[test]
fn wrong_or_bad_inputs_are_refused_and_change_nothing() {
    for (mode, foreign) in [
        (1.0, &[("input_angle", 1.0)][..]),
        (2.0, &[("input_torque", 10.0)][..]),
        (3.0, &[("input_speed", 50.0), ("input_angle", 1.0)][..]),
    ] {
        let mut i = started(mode, 100.0, &[]);
        assert_eq!(i.do_step(0.0, 1e-4), Status::Ok);
        let before = outputs(&mut i);
        for (n, x) in foreign {
            assert_eq!(set(&mut i, n, *x), Status::Error, "mode {mode}: {n}");
            assert_eq!(outputs(&mut i), before, "mode {mode}: {n}");
            let held = get(&mut i, n);
            assert_eq!(set(&mut i, n, held), Status::Ok, "mode {mode}: {n} re-sent");
        }
        for (n, x) in [
            ("input_angle", f64::NAN),
            ("input_speed", f64::INFINITY),
            ("load_torque", 2e9),
            ("input_angle", 2e12),
        ] {
            assert_eq!(set(&mut i, n, x), Status::Error, "mode {mode}: {n} = {x}");
            assert_eq!(outputs(&mut i), before, "mode {mode}: {n} = {x}");
        }
        assert_eq!(i.do_step(1e-4, 1e-4), Status::Ok);
    }
    for mode in [2.0, 3.0] {
        let mut i = Instance::new("t", Box::new(|_, _, _| {}), false);
        assert_eq!(i.setup_experiment(0.0, None), Status::Ok);
        assert_eq!(i.enter_initialization(), Status::Ok);
        assert_eq!(set(&mut i, "coupling.mode", mode), Status::Ok);
        assert_eq!(set(&mut i, "solver.method_code", 3.0), Status::Ok);
        assert_eq!(
            i.exit_initialization(),
            Status::Error,
            "mode {mode} with exact"
        );
    }
}

/// Reference: the pair's own simulation (prescribed speed, the paper's model). A torque-driven
/// stage with balanced torques (To = r2/r1 Ti, the defaults) keeps its speed and, off
/// resonance (1500 rpm), vibrates like the pair: DTE AC RMS within 1 %, mean within 1e-4
/// relative (its mesh phase follows the pinion's actual angle, not the nominal one, so the
/// two are close, not equal). Its speed stays within 1 % of the start (measured 0.4 % lower:
/// the start transient's impulse on the free rigid mode, which nothing restores; a 1 % torque
/// imbalance would have changed it by 20 % in the same time).
#[test]
fn torque_driven_stage_is_the_pair_at_balanced_torques() {
    let w = 1500.0 * std::f64::consts::TAU / 60.0;
    let mut i = started(3.0, w, &[]);
    let mut pair = Simulation::new(&Config::default()).unwrap();
    pair.set_speed_rad_s(w).unwrap();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for k in 0..60_000 {
        assert_eq!(i.do_step(k as f64 * 1e-5, 1e-5), Status::Ok);
        pair.advance(1e-5).unwrap();
        if k >= 40_000 {
            a.push(get(&mut i, "dte"));
            b.push(pair.outputs().dte_m);
        }
    }
    let stats = |x: &[f64]| {
        let m = x.iter().sum::<f64>() / x.len() as f64;
        let v = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64;
        (v.sqrt(), m)
    };
    let ((ac, m), (ac0, m0)) = (stats(&a), stats(&b));
    assert!((ac - ac0).abs() <= 0.01 * ac0, "AC RMS {ac} vs {ac0}");
    assert!((m - m0).abs() <= 1e-4 * m0, "mean {m} vs {m0}");
    let ws = get(&mut i, "output_speed");
    assert!((ws - w).abs() <= 1e-2 * w, "output speed {ws} vs {w}");
}

/// A flange stage driven by a moving input angle and load, saved, serialized and restored
/// into a fresh instance, continues bit for bit.
#[test]
fn flange_state_continues_exactly() {
    let drive = |i: &mut Instance, k: usize| {
        let t = k as f64 * 1e-5;
        assert_eq!(
            set(i, "input_angle", 200.0 * t + 1e-4 * (t * 3e3).sin()),
            Status::Ok
        );
        assert_eq!(
            set(i, "input_speed", 200.0 + 0.3 * (t * 3e3).cos()),
            Status::Ok
        );
        assert_eq!(
            set(i, "load_torque", 150.0 + 5.0 * (t * 1e3).sin()),
            Status::Ok
        );
        assert_eq!(i.do_step(t, 1e-5), Status::Ok);
    };
    let mut a = started(2.0, 200.0, &[("coupling.torque_extrapolation", 2.0)]);
    for k in 0..400 {
        drive(&mut a, k);
    }
    let saved = Saved::from_bytes(&a.save().to_bytes()).unwrap();
    let mut b = Instance::new("u", Box::new(|_, _, _| {}), false);
    assert_eq!(b.restore(&saved), Status::Ok);
    for k in 400..700 {
        drive(&mut a, k);
        drive(&mut b, k);
        assert_eq!(outputs(&mut a), outputs(&mut b), "step {k}");
    }
}
