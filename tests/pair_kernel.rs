//! The pair kernel: a train that is the paper's pair runs on the pair's own solvers, and gives
//! the pair's results bit for bit (reference: `gearphase::Simulation` and `sweep::sweep`, the
//! pair's own stack); where it hands over to the generic kernel, the generic kernel (a
//! separate implementation) is the reference, to the tolerances `tests/train.rs` measures
//! between the two.

use std::sync::Arc;

use gearphase::params::Method;
use gearphase::train::sim::{Kernel, TrainSim};
use gearphase::train::sweep::sweep as train_sweep;
use gearphase::train::{Body, Boundary, Law, PhaseSource, Shaft, TrainConfig, TrainModel};
use gearphase::{sweep::sweep, Config, Direction, Simulation, SpeedGrid};

fn pair_cfg(method: Method) -> Config {
    let mut cfg = Config::default();
    cfg.solver.method = method;
    cfg.sweep.discard = 6_000;
    cfg.sweep.average = 3_000;
    cfg
}

/// Every metric of every point of an up-and-down sweep, bit for bit, under each solver.
#[test]
fn the_pair_as_a_train_sweeps_as_the_pair_bit_for_bit() {
    for (method, grid) in [
        (Method::Rk5, "500:6500:250"),
        (Method::Exact, "500:6500:250"),
        (Method::Reference, "500:6500:1500"),
    ] {
        let cfg = pair_cfg(method);
        let grid: SpeedGrid = grid.parse().unwrap();
        let train = TrainConfig::from_pair(&cfg);
        assert_eq!(TrainSim::new(&train).unwrap().kernel(), Kernel::Pair);
        let pair = sweep(&cfg, &grid, Direction::Both).unwrap();
        let as_train = train_sweep(&train, &grid, Direction::Both).unwrap();
        assert_eq!(pair.len(), as_train.len());
        for (p, t) in pair.iter().zip(&as_train) {
            assert_eq!(t.meshes.len(), 1);
            assert!(t.shafts.is_empty());
            assert_eq!(
                *p, t.meshes[0],
                "{method:?} at {} rpm {:?}",
                p.rpm, p.direction
            );
        }
    }
}

/// `examples/trains/paper-pair.toml` is the default pair: it runs on the pair kernel, and the
/// pair it names is the paper's, field for field but the explicit load torque.
#[test]
fn the_shipped_paper_pair_file_is_the_pair() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/trains/paper-pair.toml"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let t = TrainConfig::from_toml_str(&text, path).unwrap();
    let model = TrainModel::new(&t).unwrap();
    let mut want = Config::default();
    want.load.load_torque_n_m = Some(want.load_torque_n_m());
    assert_eq!(model.as_pair(), Some(&want));
    assert_eq!(TrainSim::new(&t).unwrap().kernel(), Kernel::Pair);
}

/// Step by step, through speed and torque commands, whole and partial steps: the train's mesh
/// outputs are the pair's outputs, its bodies the pair's gears (deviation and absolute speed).
#[test]
fn the_pair_as_a_train_traces_as_the_pair_bit_for_bit() {
    for method in [Method::Rk5, Method::Exact, Method::Reference] {
        let cfg = pair_cfg(method);
        let mut pair = Simulation::new(&cfg).unwrap();
        let mut train = TrainSim::new(&TrainConfig::from_pair(&cfg)).unwrap();
        let same = |pair: &Simulation, train: &TrainSim, at: &str| {
            let (o, m) = (pair.outputs(), train.mesh(0));
            assert_eq!(
                (
                    o.dte_m,
                    o.dte_velocity_m_s,
                    o.mesh_force_n,
                    o.mesh_stiffness_n_m
                ),
                (m.dte_m, m.dte_velocity_m_s, m.force_n, m.stiffness_n_m),
                "{method:?} {at}"
            );
            assert_eq!((o.contact, o.mesh_phase), (m.contact, m.phase));
            assert_eq!(o.time_s, train.state().time_s);
            assert_eq!(
                [o.theta1_rad, o.theta2_rad],
                train.state().angle_rad[..],
                "{method:?} {at}"
            );
            let w = pair.inputs().speed_rad_s;
            assert_eq!(train.body_speed_rad_s(0), w + o.omega1_rad_s);
        };
        same(&pair, &train, "at the start");
        for (k, rpm) in [(0, 1500.0), (1, 4100.0), (2, 6200.0)] {
            let w = gearphase::params::rpm_to_rad_s(rpm);
            pair.set_speed_rad_s(w).unwrap();
            train.set_speed_rad_s(w).unwrap();
            pair.advance_steps(700).unwrap();
            train.advance_steps(700).unwrap();
            same(&pair, &train, &format!("after the steps at {rpm} rpm"));
            pair.advance(3.3e-5).unwrap();
            train.advance(3.3e-5).unwrap();
            same(&pair, &train, "after a partial step");
            for _ in 0..50 {
                pair.step().unwrap();
                train.step().unwrap();
            }
            same(&pair, &train, "after single steps");
            // Torques: the pinion's is the pair's input, the gear's the load against it.
            let (ti, to) = (150.0 + 40.0 * f64::from(k), 150.0 - 20.0 * f64::from(k));
            pair.set_torques(ti, to).unwrap();
            train.set_body_torque_n_m(0, ti).unwrap();
            train.set_body_torque_n_m(1, -to).unwrap();
            assert_eq!(train.kernel(), Kernel::Pair);
            pair.advance_steps(300).unwrap();
            train.advance_steps(300).unwrap();
            same(&pair, &train, "after the torques");
        }
    }
}

/// Which trains are the pair: renamed bodies and mesh, unbalanced torques, a file's gear table
/// with other split inertias are; a shaft, a third body, a speed law, a driver-angle phase, a
/// body lighter than its gear's own inertia are not (the generic kernel runs them).
#[test]
fn the_pair_kernel_takes_exactly_the_trains_that_are_the_pair() {
    let base = TrainConfig::from_pair(&Config::default());
    let kernel = |t: &TrainConfig| TrainSim::new(t).unwrap().kernel();
    let mut renamed = base.clone();
    renamed.train.body[0].name = "motor pinion".into();
    renamed.train.body[1].name = "wheel".into();
    renamed.train.input = Some("motor pinion".into());
    renamed.train.mesh[0].driver = "motor pinion".into();
    renamed.train.mesh[0].driven = "wheel".into();
    renamed.train.mesh[0].name = None;
    let mut unbalanced = base.clone();
    unbalanced.train.body[1].boundary = Some(Boundary::torque(-90.0));
    let mut split = base.clone();
    split.train.mesh[0].gear.inertia_driver_kg_m2 = 0.0;
    split.train.mesh[0].gear.inertia_load_kg_m2 = 0.0;
    for (name, t) in [
        ("paper", &base),
        ("renamed", &renamed),
        ("unbalanced", &unbalanced),
        ("split", &split),
    ] {
        assert_eq!(kernel(t), Kernel::Pair, "{name}");
    }
    let mut shafted = base.clone();
    shafted.train.body.push(Body {
        name: "load".into(),
        inertia_kg_m2: 0.5,
        boundary: None,
    });
    shafted.train.shaft.push(Shaft {
        name: None,
        from: "gear".into(),
        to: "load".into(),
        stiffness_n_m_rad: 1e5,
        damping_n_m_s_rad: None,
        damping_ratio: Some(0.05),
    });
    let mut speed = base.clone();
    speed.train.body[0].boundary = Some(Boundary {
        law: Law::Speed,
        ..Boundary::default()
    });
    let mut driver_angle = base.clone();
    driver_angle.train.mesh[0].phase = PhaseSource::DriverAngle;
    let mut light = base.clone();
    light.train.body[0].inertia_kg_m2 = 1e-3;
    let mut input_gear = base.clone();
    input_gear.train.input = Some("gear".into());
    for (name, t) in [
        ("shaft", &shafted),
        ("speed law", &speed),
        ("driver angle", &driver_angle),
        ("light pinion", &light),
        ("input on the gear", &input_gear),
    ] {
        assert_eq!(kernel(t), Kernel::Generic, "{name}");
        assert!(TrainModel::new(t).unwrap().as_pair().is_none(), "{name}");
    }
}

/// A saved state continues bit for bit; a state whose angles were changed is taken by its
/// angles (the DTE r1 theta1 - r2 theta2 to round-off); a refused one changes nothing.
#[test]
fn a_saved_state_continues_bit_for_bit() {
    let cfg = pair_cfg(Method::Rk5);
    let t = TrainConfig::from_pair(&cfg);
    let mut a = TrainSim::new(&t).unwrap();
    a.set_speed_rad_s(400.0).unwrap();
    a.advance_steps(1234).unwrap();
    let saved = a.state().clone();
    a.advance_steps(2000).unwrap();
    let mut b = TrainSim::new(&t).unwrap();
    b.set_speed_rad_s(400.0).unwrap();
    b.set_state(saved.clone()).unwrap();
    assert_eq!(b.kernel(), Kernel::Pair);
    b.advance_steps(2000).unwrap();
    assert_eq!(a.state(), b.state());
    assert_eq!(a.mesh(0), b.mesh(0));

    let mut moved = saved;
    moved.angle_rad[0] += 1e-6;
    let g = &cfg.gear;
    let want =
        g.base_radius_pinion_m * moved.angle_rad[0] - g.base_radius_gear_m * moved.angle_rad[1];
    b.set_state(moved).unwrap();
    assert!(
        (b.dte_m(0) - want).abs() <= 1e-15 * want.abs(),
        "{} vs {want}",
        b.dte_m(0)
    );
    let before = b.state().clone();
    let mut bad = before.clone();
    bad.angle_rad[0] = 2.0 / g.base_radius_pinion_m;
    assert!(b.set_state(bad).is_err());
    assert_eq!(*b.state(), before);
}

/// The energy ledger and a torque ramp hand the run over to the generic kernel, which goes on
/// from where the pair had brought it: the DTE stays the pair's to 1e-9 of its size over 2000
/// more RK5 steps (reference: the pair's own solver continuing; the two implementations agree
/// to about 1e-12 on a sweep, `tests/train.rs`); in the reference mode the ledger kept from
/// the hand-over balances to 1e-9 of the energy that flowed (reference: conservation of
/// energy, as `tests/train.rs` checks it).
#[test]
fn the_ledger_and_ramps_hand_over_to_the_generic_kernel() {
    for method in [Method::Rk5, Method::Reference] {
        let cfg = pair_cfg(method);
        let mut pair = Simulation::new(&cfg).unwrap();
        let mut train = TrainSim::new(&TrainConfig::from_pair(&cfg)).unwrap();
        train.set_speed_rad_s(350.0).unwrap();
        train.advance_steps(1500).unwrap();
        pair.set_speed_rad_s(350.0).unwrap();
        pair.advance_steps(1500).unwrap();
        train.track_energy().unwrap();
        assert_eq!(train.kernel(), Kernel::Generic);
        let e0 = train.stored_energy_j();
        let mut worst: f64 = 0.0;
        for _ in 0..2000 {
            pair.step().unwrap();
            train.step().unwrap();
            worst = worst.max((pair.state().dte_m - train.dte_m(0)).abs());
        }
        let scale = pair.state().dte_m.abs();
        assert!(worst <= 1e-9 * scale, "{method:?}: {worst:e} vs {scale:e}");
        if method == Method::Reference {
            let l = train.ledger().unwrap();
            let gained = train.stored_energy_j() - e0;
            let flow = l.boundary_work_j.abs() + l.dissipated_j + l.switch_work_j.abs();
            let err = (gained - l.net_j()).abs() / flow;
            println!("after the hand-over: imbalance {err:.3e} of {flow:.3e} J");
            assert!(err <= 1e-9, "imbalance {err:e}");
        }
    }

    let t = TrainConfig::from_pair(&pair_cfg(Method::Rk5));
    let mut ramped = TrainSim::new(&t).unwrap();
    ramped.set_body_torque_ramp(0, 150.0, 10.0).unwrap();
    assert_eq!(ramped.kernel(), Kernel::Generic);
    // The exact solver refuses a ramp before anything changes, the kernel included.
    let mut exact = TrainSim::new(&TrainConfig::from_pair(&pair_cfg(Method::Exact))).unwrap();
    assert!(exact.set_body_torque_ramp(0, 150.0, 10.0).is_err());
    assert_eq!(exact.kernel(), Kernel::Pair);
}

/// A torque-driven run-up re-centred every 200 steps: the pair kernel against the generic one
/// from the same state (the pair's start), the input's speed and the DTE to 1e-9 after 0.1 s
/// of unbalanced torques (the speed grows to some 600 rad/s).
#[test]
fn a_recentred_run_up_matches_the_generic_kernel() {
    let mut t = TrainConfig::from_pair(&pair_cfg(Method::Rk5));
    t.train.body[1].boundary = Some(Boundary::torque(-100.0));
    let model = Arc::new(TrainModel::new(&t).unwrap());
    let mut pair = TrainSim::from_model(Arc::clone(&model));
    let mut generic = TrainSim::generic(model);
    let mut start = pair.state().clone();
    start.pair = None;
    generic.set_state(start).unwrap();
    for _ in 0..50 {
        for sim in [&mut pair, &mut generic] {
            sim.advance_steps(200).unwrap();
            assert!(sim.recentre());
        }
    }
    assert_eq!(pair.kernel(), Kernel::Pair);
    let (wp, wg) = (pair.body_speed_rad_s(0), generic.body_speed_rad_s(0));
    assert!(wp > 100.0, "{wp}");
    assert!((wp - wg).abs() <= 1e-9 * wg.abs(), "{wp} vs {wg}");
    let (xp, xg) = (pair.dte_m(0), generic.dte_m(0));
    assert!((xp - xg).abs() <= 1e-9 * xg.abs(), "{xp} vs {xg}");
    assert!(
        pair.state().angle_rad[0].abs() < 1e-9,
        "{:?}",
        pair.state().angle_rad
    );
}

/// Sampled stepping hands over the pair's own samples (reference: `Simulation::sample_steps`),
/// bit for bit, under each solver; on the generic kernel each step's DTE. The pair's own state
/// carries to another simulation and continues bit for bit.
#[test]
fn samples_and_the_pairs_own_state_are_the_pairs() {
    for method in [Method::Rk5, Method::Exact, Method::Reference] {
        let cfg = pair_cfg(method);
        let mut pair = Simulation::new(&cfg).unwrap();
        let model = Arc::new(TrainModel::from_pair(&cfg).unwrap());
        let mut train = TrainSim::from_model(Arc::clone(&model));
        assert_eq!(train.kernel(), Kernel::Pair);
        pair.set_speed_rad_s(420.0).unwrap();
        train.set_speed_rad_s(420.0).unwrap();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        pair.sample_steps(2500, |x, k| a.push((x, k))).unwrap();
        train.sample_steps(2500, |x, k| b.push((x, k))).unwrap();
        assert_eq!(a, b, "{method:?}");
        assert_eq!(train.pair_outputs(), Some(pair.outputs()));

        let mut other = TrainSim::from_model(model);
        other.set_speed_rad_s(420.0).unwrap();
        other.set_pair_state(train.pair_state().unwrap()).unwrap();
        train.advance_steps(900).unwrap();
        other.advance_steps(900).unwrap();
        assert_eq!(train.pair_state(), other.pair_state(), "{method:?}");
        // A state the pair refuses changes nothing.
        let mut bad = other.pair_state().unwrap();
        bad.mesh_phase = 1.5;
        assert!(other.set_pair_state(bad).is_err());
        assert_eq!(train.pair_state(), other.pair_state());
    }
    let cfg = pair_cfg(Method::Rk5);
    let mut generic = TrainSim::generic(Arc::new(TrainModel::from_pair(&cfg).unwrap()));
    generic.set_speed_rad_s(420.0).unwrap();
    let mut xs = Vec::new();
    generic.sample_steps(10, |x, _| xs.push(x)).unwrap();
    let mut again = TrainSim::generic(Arc::new(TrainModel::from_pair(&cfg).unwrap()));
    again.set_speed_rad_s(420.0).unwrap();
    for x in xs {
        again.step().unwrap();
        assert_eq!(again.dte_m(0), x);
    }
    let o = generic.pair_outputs().unwrap();
    assert_eq!(o.dte_m, generic.dte_m(0));
    assert_eq!(o.theta1_rad, generic.state().angle_rad[0]);
}

/// The pair's torques as the pair takes them (reference: `Simulation::set_torques`), bit for
/// bit; a refused pair of torques (either one) changes neither.
#[test]
fn the_pairs_torques_are_set_whole() {
    let cfg = pair_cfg(Method::Rk5);
    let mut pair = Simulation::new(&cfg).unwrap();
    let mut train = TrainSim::from_model(Arc::new(TrainModel::from_pair(&cfg).unwrap()));
    pair.set_torques(210.0, 180.0).unwrap();
    train.set_pair_torques(210.0, 180.0).unwrap();
    for (ti, to) in [
        (f64::NAN, 100.0),
        (100.0, f64::INFINITY),
        (2e9, 1.0),
        (1.0, -2e9),
    ] {
        assert!(train.set_pair_torques(ti, to).is_err(), "{ti} {to}");
    }
    assert_eq!(train.boundary_torque_n_m(0), 210.0);
    assert_eq!(train.boundary_torque_n_m(1), -180.0);
    pair.advance_steps(500).unwrap();
    train.advance_steps(500).unwrap();
    assert_eq!(train.pair_outputs(), Some(pair.outputs()));
}
