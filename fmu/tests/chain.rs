//! The two-stage gearbox (`examples/trains/gearbox.toml`) as two GearPair instances in the
//! flange coupling, chained by plain connections, against the core's monolithic train of the
//! same bodies, shafts and meshes (the reference; same RK5 and step). The chain differs from
//! the train only by the coupling's delay of one communication step.

use gearphase::params::rpm_to_rad_s;
use gearphase::train::coupling::{chain_stages, ChainStage};
use gearphase::train::{TrainConfig, TrainSim};
use gearphase_fmu::instance::{Instance, Status};
use gearphase_fmu::vars::{Causality, Kind, Params, Role, VARIABLES};

fn var(name: &str) -> (u32, Kind) {
    let v = VARIABLES.iter().find(|v| v.name == name).unwrap();
    (v.vr, v.kind)
}

fn set(i: &mut Instance, name: &str, x: f64) {
    let (vr, kind) = var(name);
    assert_eq!(i.set(&[vr], kind, &[x]), Status::Ok, "{name} = {x}");
}

fn get(i: &mut Instance, name: &str) -> f64 {
    let (vr, kind) = var(name);
    let mut out = [f64::NAN];
    assert_eq!(i.get(&[vr], kind, &mut out), Status::Ok, "{name}");
    out[0]
}

/// An initialised instance of `stage` at input speed `w` and angle `angle`.
fn instance(stage: &ChainStage, w: f64, angle: f64, load: f64) -> Instance {
    let mut i = Instance::new("stage", Box::new(|_, _, m| eprintln!("{m}")), false);
    assert_eq!(i.setup_experiment(0.0, None), Status::Ok);
    assert_eq!(i.enter_initialization(), Status::Ok);
    let params = Params::from_config(&stage.config, stage.coupling);
    for v in VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        if let Role::Param(p) = v.role {
            assert_eq!(
                i.set(&[v.vr], v.kind, &[params.get(p)]),
                Status::Ok,
                "{}",
                v.name
            );
        }
    }
    set(&mut i, "input_speed", w);
    set(&mut i, "input_angle", angle);
    set(&mut i, "load_torque", load);
    i
}

fn gearbox() -> TrainConfig {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/trains/gearbox.toml"
    ))
    .unwrap();
    TrainConfig::from_toml_str(&text, "gearbox.toml").unwrap()
}

/// Each mesh's DTE over `record` communication steps after `settle`, through the chain at
/// communication step `h` (a multiple of the solver step) and through the train.
fn run(
    rpm: f64,
    h: f64,
    solver_step: f64,
    settle: usize,
    record: usize,
) -> ([Vec<f64>; 2], [Vec<f64>; 2]) {
    let mut train = gearbox();
    train.solver.step_s = solver_step;
    let stages = chain_stages(&train).unwrap();
    let w = rpm_to_rad_s(rpm);
    let g1 = &stages[0].config.gear;
    let w2 = w * g1.base_radius_pinion_m / g1.base_radius_gear_m;
    let mut s1 = instance(&stages[0], w, 0.0, stages[0].config.load_torque_n_m());
    let out0 = get(&mut s1, "output_angle");
    let mut s2 = instance(&stages[1], w2, out0, stages[1].config.load_torque_n_m());
    assert_eq!(s1.exit_initialization(), Status::Ok);
    assert_eq!(s2.exit_initialization(), Status::Ok);
    let mut mono = TrainSim::new(&train).unwrap();
    mono.set_speed_rad_s(w).unwrap();
    let n = (h / train.solver.step_s).round() as u64;
    let (mut chain, mut whole) = ([vec![], vec![]], [vec![], vec![]]);
    for k in 0..settle + record {
        // Plain connections, Gauss-Seidel order: stage 2's input flange from stage 1's output,
        // then stage 1's load from stage 2's input flange torque (a direct feedthrough).
        let (a, v) = (get(&mut s1, "output_angle"), get(&mut s1, "output_speed"));
        set(&mut s2, "input_angle", a);
        set(&mut s2, "input_speed", v);
        let t = get(&mut s2, "input_flange_torque");
        set(&mut s1, "load_torque", t);
        let time = k as f64 * h;
        assert_eq!(s1.do_step(time, h), Status::Ok);
        assert_eq!(s2.do_step(time, h), Status::Ok);
        mono.advance_steps(n).unwrap();
        if k >= settle {
            chain[0].push(get(&mut s1, "dte"));
            chain[1].push(get(&mut s2, "dte"));
            whole[0].push(mono.dte_m(0));
            whole[1].push(mono.dte_m(1));
        }
    }
    (chain, whole)
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn ac_rms(x: &[f64]) -> f64 {
    let m = mean(x);
    (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64).sqrt()
}

struct Agreement {
    /// Relative AC RMS difference per mesh.
    ac: [f64; 2],
    /// Relative mean difference per mesh.
    mean: [f64; 2],
    /// Mean difference per mesh relative to the train's AC RMS.
    mean_of_ac: [f64; 2],
}

/// Chain against train at `rpm`, communication step = solver step = `h`, 0.3 s settled and
/// 0.1 s recorded.
fn agreement(rpm: f64, h: f64) -> Agreement {
    let (settle, record) = ((0.3 / h) as usize, (0.1 / h) as usize);
    let (chain, whole) = run(rpm, h, h, settle, record);
    let mut out = Agreement {
        ac: [0.0; 2],
        mean: [0.0; 2],
        mean_of_ac: [0.0; 2],
    };
    for g in 0..2 {
        let (a, b) = (ac_rms(&chain[g]), ac_rms(&whole[g]));
        let (ma, mb) = (mean(&chain[g]), mean(&whole[g]));
        out.ac[g] = (a - b).abs() / b;
        out.mean[g] = (ma - mb).abs() / mb.abs();
        out.mean_of_ac[g] = (ma - mb).abs() / b;
        eprintln!(
            "{rpm} rpm, h = {h:e} s, mesh {}: AC RMS chain {a:.6e} train {b:.6e} ({:.2e}), \
             mean {ma:.9e} {mb:.9e} ({:.2e})",
            g + 1,
            out.ac[g],
            out.mean[g]
        );
    }
    out
}

/// At a 1e-5 s communication step (one solver step), each mesh's DTE AC RMS through the chain
/// is within 1 % of the monolithic train's, off resonance and near each stage's primary
/// resonance (Campbell: the 3163 Hz mode is met by stage 1's mesh order at 9490 rpm and by
/// stage 2's at 18975 rpm; the sweep's peaks lie just above, with contact loss: 10500 and
/// 18500 rpm are on those peaks, 18975 rpm past stage 2's). The means agree within 1e-5
/// relative off resonance and 3e-4 with contact loss (measured 2.6e-7 .. 1.3e-4: the chain's
/// small change of the vibration moves the mean through the covariance of stiffness and
/// deflection).
#[test]
fn chained_flange_stages_are_the_monolithic_gearbox() {
    for (rpm, mean_tol) in [
        (3000.0, 1e-5),
        (10500.0, 3e-4),
        (18500.0, 3e-4),
        (18975.0, 3e-4),
    ] {
        let a = agreement(rpm, 1e-5);
        for g in 0..2 {
            assert!(
                a.ac[g] <= 0.01,
                "{rpm} rpm mesh {}: AC RMS off by {:e}",
                g + 1,
                a.ac[g]
            );
            assert!(
                a.mean[g] <= mean_tol,
                "{rpm} rpm mesh {}: mean off by {:e}",
                g + 1,
                a.mean[g]
            );
        }
    }
}

/// The chain's coupling is second order (linear extrapolation of the torque inputs, the input
/// angle extrapolated with its speed): off resonance, halving the step divides the AC RMS
/// difference by about four (at most 0.4 times allowed, a first-order coupling gives 0.5;
/// measured 0.16 and 0.33).
#[test]
fn chain_coupling_error_is_second_order() {
    let (a, b) = (agreement(3000.0, 1e-5), agreement(3000.0, 5e-6));
    for g in 0..2 {
        assert!(
            b.ac[g] <= 0.4 * a.ac[g],
            "mesh {}: {:e} at 1e-5 s, {:e} at 5e-6 s",
            g + 1,
            a.ac[g],
            b.ac[g]
        );
    }
}
