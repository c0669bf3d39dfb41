//! Gear trains against the pair, against energy conservation and against their limits.

use gearphase::params::Method;
use gearphase::train::sim::TrainSim;
use gearphase::train::sweep::sweep as train_sweep;
use gearphase::train::{Body, Boundary, Law, Shaft, Train, TrainConfig};
use gearphase::{sweep::sweep, Config, Direction, PointResult, SpeedGrid};

/// Largest relative difference over every metric of two points. The peak-to-peak DTE and the
/// AC RMS are differences of DTE samples near the backlash offset b, so their round-off is that
/// of the samples: they are compared relative to the DTE's scale (its largest magnitude), the
/// other metrics relative to themselves.
fn worst(a: &PointResult, b: &PointResult) -> (f64, &'static str) {
    let scale = a.dte_max_m.abs().max(a.dte_min_m.abs());
    let rel = |x: f64, y: f64| (x - y).abs() / x.abs().max(y.abs()).max(1e-300);
    let mut w = (0.0, "");
    for (name, x, y) in [
        ("rdte_m", a.rdte_m, b.rdte_m),
        ("odte_m", a.odte_m, b.odte_m),
        ("dte_rms_ac_m", a.dte_rms_ac_m, b.dte_rms_ac_m),
        ("dte_p2p_m", a.dte_p2p_m, b.dte_p2p_m),
        ("dte_min_m", a.dte_min_m, b.dte_min_m),
        ("dte_max_m", a.dte_max_m, b.dte_max_m),
        ("dte_mean_m", a.dte_mean_m, b.dte_mean_m),
        (
            "mean_stiffness_n_m",
            a.mean_stiffness_n_m,
            b.mean_stiffness_n_m,
        ),
        (
            "contact_mean_stiffness_n_m",
            a.contact_mean_stiffness_n_m,
            b.contact_mean_stiffness_n_m,
        ),
        (
            "separated_fraction",
            a.separated_fraction,
            b.separated_fraction,
        ),
        (
            "back_side_fraction",
            a.back_side_fraction,
            b.back_side_fraction,
        ),
        (
            "dominant_order",
            a.dominant_order.unwrap_or(0.0),
            b.dominant_order.unwrap_or(0.0),
        ),
    ] {
        let r = if x == y {
            0.0
        } else if name == "dte_p2p_m" || name == "dte_rms_ac_m" {
            (x - y).abs() / scale
        } else {
            rel(x, y)
        };
        if r > w.0 {
            w = (r, name);
        }
    }
    w
}

/// A sweep of `cfg` on the generic kernel, also where the pair kernel would take it (a train
/// that is the pair runs on the pair's solvers otherwise: see `tests/pair_kernel.rs`).
fn generic_sweep(
    cfg: &TrainConfig,
    grid: &SpeedGrid,
    direction: Direction,
) -> Vec<gearphase::train::sweep::TrainPoint> {
    let model = std::sync::Arc::new(gearphase::train::TrainModel::new(cfg).unwrap());
    let mut sim = TrainSim::generic(model);
    assert_eq!(sim.kernel(), gearphase::train::sim::Kernel::Generic);
    let mut out = Vec::new();
    gearphase::train::sweep::sweep_with(&mut sim, grid, direction, |p| {
        out.push(p);
        Ok::<(), gearphase::SimError>(())
    })
    .unwrap();
    out
}

/// The paper's pair described as a train reproduces the pair's up-and-down sweep, every metric,
/// under `method`, on the generic kernel (a separate implementation: bodies' deviations, n-body
/// maps and closed forms). Reference: the pair's own solver on the same grid.
fn pair_as_train(method: Method, grid: &str, tol: f64) {
    let mut cfg = Config::default();
    cfg.solver.method = method;
    let grid: SpeedGrid = grid.parse().unwrap();
    // The pair's exact solver skips settled periods by default (leaving the state to 1e-14 of
    // its size, more near a bifurcation); the train's propagates every step: compare step by
    // step.
    let mut sim = gearphase::Simulation::new(&cfg).unwrap();
    sim.set_steady_skip(false);
    let mut pair = Vec::new();
    gearphase::sweep::sweep_with(&mut sim, &grid, Direction::Both, |p| {
        pair.push(p);
        Ok::<(), gearphase::SimError>(())
    })
    .unwrap();
    let train = generic_sweep(&TrainConfig::from_pair(&cfg), &grid, Direction::Both);
    assert_eq!(pair.len(), train.len());
    let mut w = (0.0, "", 0.0);
    for (p, t) in pair.iter().zip(&train) {
        assert_eq!((p.direction, p.rpm), (t.direction, t.rpm));
        let (r, name) = worst(p, &t.meshes[0]);
        if r > w.0 {
            w = (r, name, p.rpm);
        }
    }
    println!(
        "{method:?}: worst relative difference {:.3e} ({} at {} rpm)",
        w.0, w.1, w.2
    );
    assert!(
        w.0 <= tol,
        "{method:?}: {:.3e} in {} at {} rpm",
        w.0,
        w.1,
        w.2
    );
}

/// The reference up-and-down sweep (500..6500 rpm by 50, paper settings) under RK5.
#[test]
fn the_pair_as_a_train_is_the_pair_rk5() {
    pair_as_train(Method::Rk5, "500:6500:50", 1e-12);
}

/// The pair's other branches as a train: the phasing gear, Eq. 5 on the system inertias (the
/// train takes the two bodies' inertias), damping only in contact. (Torques that do not
/// balance make the whole train drift from the nominal rotation; the pair integrates that
/// drift apart from x, a train's DTE becomes a difference of growing angles: not compared.)
#[test]
fn the_pair_as_a_train_is_the_pair_in_its_other_branches() {
    let mut cfg = Config::default();
    cfg.mesh.gear = gearphase::params::GearKind::Phasing;
    cfg.mesh.contact_ratio = 1.25;
    cfg.mesh.damping_basis = gearphase::params::DampingBasis::SystemInertias;
    cfg.mesh.damping_when = gearphase::params::DampingWhen::InContact;
    cfg.sweep.discard = 20_000;
    cfg.sweep.average = 10_000;
    let grid: SpeedGrid = "500:6500:1000".parse().unwrap();
    let pair = sweep(&cfg, &grid, Direction::Both).unwrap();
    let train = generic_sweep(&TrainConfig::from_pair(&cfg), &grid, Direction::Both);
    for (p, t) in pair.iter().zip(&train) {
        let (r, name) = worst(p, &t.meshes[0]);
        assert!(r <= 1e-12, "{:.3e} in {name} at {} rpm", r, p.rpm);
    }
}

/// The exact solver of trains against the pair's exact solver (closed-form pieces, a separate
/// implementation, its steady-state skip off), the reference sweep on a 250-rpm grid: every
/// metric to 1e-12 (measured 7.0e-13; with the pair's skip on, 4.9e-12).
#[test]
fn the_pair_as_a_train_is_the_pair_exact() {
    pair_as_train(Method::Exact, "500:6500:250", 1e-12);
}

/// The same, in the reference mode (every switch and crossing located), on a coarser grid.
#[test]
fn the_pair_as_a_train_is_the_pair_reference() {
    pair_as_train(Method::Reference, "500:6500:500", 1e-12);
}

fn body(name: &str, j: f64, boundary: Option<Boundary>) -> Body {
    Body {
        name: name.into(),
        inertia_kg_m2: j,
        boundary,
    }
}

fn shaft(from: &str, to: &str, k: f64, zeta: f64) -> Shaft {
    Shaft {
        name: None,
        from: from.into(),
        to: to.into(),
        stiffness_n_m_rad: k,
        damping_n_m_s_rad: None,
        damping_ratio: Some(zeta),
    }
}

/// Motor - shaft - pinion - mesh - gear - shaft - fan load, balanced at 300 rad/s: the motor's
/// T0 (1 - w / w0) = 400 (1 - 300 / 400) = 100 N m equals the fan's c w^2 = 100 N m.
fn motor_line() -> TrainConfig {
    let pair = Config::default();
    let mut t = TrainConfig::from_pair(&pair);
    let stage = t.train.mesh[0].clone();
    t.train = Train {
        input: Some("motor".into()),
        body: vec![
            body(
                "motor",
                0.05,
                Some(Boundary {
                    law: Law::Motor,
                    stall_torque_n_m: Some(400.0),
                    no_load_speed_rad_s: Some(400.0),
                    ..Boundary::default()
                }),
            ),
            body("pinion", 7.875e-3, None),
            body("gear", 7.875e-3, None),
            body(
                "fan",
                0.2,
                Some(Boundary {
                    law: Law::Quadratic,
                    coefficient_n_m_s2: Some(100.0 / 300.0_f64.powi(2)),
                    ..Boundary::default()
                }),
            ),
        ],
        shaft: vec![
            shaft("motor", "pinion", 2.0e4, 0.05),
            shaft("gear", "fan", 2.0e4, 0.05),
        ],
        mesh: vec![stage],
    };
    t
}

/// Runs `cfg` at 300 rad/s for 5000 steps and returns the ledger's imbalance (change of stored
/// energy against work in minus dissipation) as a fraction of the energy that flowed, and the
/// switch work and dissipation over the run, J.
fn imbalance(cfg: &TrainConfig) -> (f64, f64, f64) {
    let mut sim = TrainSim::new(cfg).unwrap();
    sim.set_speed_rad_s(300.0).unwrap();
    assert!(sim.ledger().is_none());
    sim.track_energy().unwrap();
    let (e0, l0) = (sim.stored_energy_j(), sim.ledger().unwrap());
    sim.advance_steps(5_000).unwrap();
    let l = sim.ledger().unwrap();
    let de = sim.stored_energy_j() - e0;
    let net = l.net_j() - l0.net_j();
    let switch = l.switch_work_j - l0.switch_work_j;
    let dissipated = l.dissipated_j - l0.dissipated_j;
    let flow = (l.boundary_work_j - l0.boundary_work_j).abs() + dissipated + switch.abs();
    assert!(dissipated > 0.0 && flow > 0.0);
    ((de - net).abs() / flow, switch, dissipated)
}

/// Energy balance over a trace (reference: conservation of energy). The stored energy's change
/// (kinetic energy of the absolute motion, shafts, meshes) equals the work of the motor and the
/// fan, plus the work of the stiffness switches, minus what the dampers dissipate. In the
/// reference mode, which cuts its sub-steps at every switch and crossing, to 1e-9 of the energy
/// that flowed (measured 4e-11); fixed-step RK5 straddles the switches and only estimates their
/// work (printed, about 1e-2).
#[test]
fn energy_balances_over_a_trace() {
    for (method, tol) in [(Method::Reference, 1e-9), (Method::Rk5, f64::INFINITY)] {
        let mut cfg = motor_line();
        cfg.solver.method = method;
        let (err, switch, dissipated) = imbalance(&cfg);
        println!(
            "{method:?}: imbalance {err:.3e} of the flow (switch work {switch:.3e} J, \
             dissipated {dissipated:.3e} J)"
        );
        assert!(err <= tol, "{method:?}: imbalance {err:.3e}");
    }
}

/// The ledger counts the reaction that holds a body at prescribed speed: the two-stage reducer
/// (motor held at the commanded speed, a torque load, three damped shafts, two meshes)
/// balances in the reference mode to the same 1e-9.
#[test]
fn energy_balances_with_a_prescribed_speed() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/trains/two-stage.toml"
    );
    let mut cfg =
        TrainConfig::from_toml_str(&std::fs::read_to_string(path).unwrap(), path).unwrap();
    cfg.solver.method = Method::Reference;
    let (err, switch, dissipated) = imbalance(&cfg);
    println!("prescribed speed: imbalance {err:.3e} (switch work {switch:.3e} J, dissipated {dissipated:.3e} J)");
    assert!(err <= 1e-9, "imbalance {err:.3e}");
}

/// With the mesh phase following the driving gear's actual angle (switches located by
/// bisection on the state), the reference mode's ledger balances too, to the same 1e-9.
#[test]
fn energy_balances_with_the_phase_on_the_driver_angle() {
    let mut cfg = motor_line();
    cfg.solver.method = Method::Reference;
    cfg.train.mesh[0].phase = gearphase::train::PhaseSource::DriverAngle;
    let (err, switch, _) = imbalance(&cfg);
    println!("driver angle: imbalance {err:.3e} of the flow, switch work {switch:.3e} J");
    assert!(switch != 0.0);
    assert!(err <= 1e-9, "imbalance {err:.3e}");
}

/// The motor curve and the fan law with their signs: commanded at 250 rad/s, the motor line
/// speeds up to where T0 (1 - w/w0) = c w^2, 300 rad/s (closed form), within 1e-4 after 2 s
/// (mean speeds; every body's ratio is 1)
/// (the slowest rigid-mode time constant is J / (T0/w0 + 2 c w) = 0.27 / 1.67 = 0.16 s).
#[test]
fn the_motor_line_settles_at_its_balance_speed() {
    let mut sim = TrainSim::new(&motor_line()).unwrap();
    sim.set_speed_rad_s(250.0).unwrap();
    sim.advance_steps(200_000).unwrap();
    // Mean speeds over the last 0.1 s: the angle gained over the time (the bodies vibrate).
    let (t0, a0) = (sim.state().time_s, sim.state().angle_rad.clone());
    sim.advance_steps(10_000).unwrap();
    let dt = sim.state().time_s - t0;
    for (i, a) in a0.iter().enumerate() {
        let w = 250.0 + (sim.state().angle_rad[i] - a) / dt;
        assert!((w - 300.0).abs() < 3e-2, "body {i}: {w} rad/s");
    }
}

/// The shaft's damping ratio and a torque schedule: two inertias on a shaft, twisted statically
/// by +-1 N m that a schedule releases at 1e-6 s, ring down with the logarithmic decrement of
/// zeta (closed form: successive torque peaks fall by exp(-2 pi zeta / sqrt(1 - zeta^2))), to 1%.
#[test]
fn a_shaft_rings_down_at_its_damping_ratio() {
    let zeta = 0.05;
    let release = |sign: f64| Boundary {
        law: Law::Schedule,
        schedule: vec![[0.0, sign], [1e-6, 0.0]],
        ..Boundary::default()
    };
    let cfg = TrainConfig {
        train: Train {
            body: vec![
                body("a", 0.02, Some(release(1.0))),
                body("b", 0.05, Some(release(-1.0))),
            ],
            shaft: vec![shaft("a", "b", 1.0e4, zeta)],
            ..Train::default()
        },
        ..TrainConfig::default()
    };
    let mut sim = TrainSim::new(&cfg).unwrap();
    assert!((sim.shaft_torque_n_m(0) - 1.0).abs() < 1e-9, "static twist");
    let mut peaks = Vec::new();
    let (mut prev2, mut prev) = (0.0, sim.shaft_torque_n_m(0));
    for _ in 0..20_000 {
        sim.step().unwrap();
        let t = sim.shaft_torque_n_m(0);
        if prev > prev2 && prev >= t && prev > 0.0 {
            peaks.push(prev);
        }
        (prev2, prev) = (prev, t);
    }
    assert!(peaks.len() >= 4, "{peaks:?}");
    let want = (-2.0 * std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
    for w in peaks.windows(2).take(3) {
        let ratio = w[1] / w[0];
        assert!((ratio - want).abs() < 0.01 * want, "{ratio} vs {want}");
    }
}

/// AC RMS DTE of mesh 1 at one speed after a transient.
fn ac_rms(cfg: &TrainConfig, rpm: f64) -> f64 {
    let grid = SpeedGrid::from_points(vec![rpm]).unwrap();
    train_sweep(cfg, &grid, Direction::Up).unwrap()[0].meshes[0].dte_rms_ac_m
}

/// The paper pair with its pinion split into the driver (Ii, carrying Ti) and the pinion
/// proper (I1), joined by a shaft of stiffness `k`; `None` is the pair itself.
fn split_pinion(k: Option<f64>) -> TrainConfig {
    let pair = Config::default();
    let mut t = TrainConfig::from_pair(&pair);
    t.solver.step_s = 1e-6;
    t.sweep.discard = 40_000;
    t.sweep.average = 20_000;
    if let Some(k) = k {
        let g = &pair.gear;
        t.train.input = Some("driver".into());
        t.train.body[0].inertia_kg_m2 = g.inertia_pinion_kg_m2;
        let ti = t.train.body[0].boundary.take();
        t.train
            .body
            .insert(0, body("driver", g.inertia_driver_kg_m2, ti));
        t.train.shaft.push(shaft("driver", "pinion", k, 0.05));
    }
    t
}

/// A very stiff shaft merges its two bodies: the DTE of the split pinion converges to the
/// merged pair's (reference: the pair), the gap shrinking about tenfold per decade of shaft
/// stiffness (the shaft's compliance enters at first order) and below 1.5e-3 at 1e9 N m/rad (measured 9.1e-4).
#[test]
fn a_stiff_shaft_merges_its_bodies() {
    let rpm = 2000.0;
    let merged = ac_rms(&split_pinion(None), rpm);
    let gaps: Vec<f64> = [1e7, 1e8, 1e9]
        .iter()
        .map(|&k| (ac_rms(&split_pinion(Some(k)), rpm) - merged).abs() / merged)
        .collect();
    println!("stiff shaft: relative gaps {gaps:?} at 1e7, 1e8, 1e9 N m/rad");
    assert!(
        gaps[1] < gaps[0] / 5.0 && gaps[2] < gaps[1] / 5.0,
        "{gaps:?}"
    );
    assert!(gaps[2] < 1.5e-3, "{gaps:?}");
}

/// A very soft shaft decouples the stages: pinion - mesh - gear - soft shaft - far body.
/// Reference: the pair of pinion and gear alone (itself a two-body train) with the shaft's
/// static torque as its load. Linearly, the train's mesh mode converges to the pair's f_n,
/// its gap shrinking tenfold per decade of shaft stiffness; dynamically, at 1000 rpm and
/// 1e3 N m/rad (shaft mode near 57 Hz, damped out within the discarded transient) the AC RMS
/// DTE is the pair's to 1e-3. (Softer shafts have slower modes whose transients outlast the
/// paper's discard window, so the dynamic check stays at one stiffness.)
#[test]
fn a_soft_shaft_decouples_the_stages() {
    let pair = Config::default();
    let alone = TrainConfig::from_pair(&pair);
    let to = pair.load_torque_n_m();
    let coupled = |k: f64| {
        let mut t = alone.clone();
        t.train.body[1].boundary = None;
        t.train
            .body
            .push(body("far", 0.5, Some(Boundary::torque(-to))));
        t.train.shaft.push(shaft("gear", "far", k, 0.05));
        t
    };
    let f_n = pair.derived().natural_frequency_hz;
    let gaps: Vec<f64> = [1e3, 1e2, 1e1]
        .iter()
        .map(|&k| {
            let top = coupled(k)
                .train
                .modes()
                .unwrap()
                .last()
                .unwrap()
                .frequency_hz;
            (top - f_n).abs() / f_n
        })
        .collect();
    println!("soft shaft: mesh-mode gaps {gaps:?} at 1e3, 1e2, 1e1 N m/rad");
    assert!(
        gaps[1] < gaps[0] / 5.0 && gaps[2] < gaps[1] / 5.0,
        "{gaps:?}"
    );
    let a = ac_rms(&alone, 1000.0);
    let gap = (ac_rms(&coupled(1e3), 1000.0) - a).abs() / a;
    println!("soft shaft: AC RMS DTE gap {gap:.3e} at 1e3 N m/rad, 1000 rpm");
    assert!(gap < 1e-3, "{gap:e}");
}

/// The Campbell diagram of the paper pair predicts its primary resonance at f_m = f_n, the
/// known 3260 rpm (reference: `Derived::primary_resonance_rpm`, to 1e-12).
#[test]
fn campbell_of_the_pair_is_3260_rpm() {
    let cfg = Config::default();
    let c = gearphase::train::campbell::campbell(&TrainConfig::from_pair(&cfg), 6500.0, 3).unwrap();
    let primary: Vec<_> = c
        .crossings
        .iter()
        .filter(|x| x.kind == gearphase::train::campbell::CrossingKind::Primary)
        .collect();
    assert_eq!(primary.len(), 1);
    let want = cfg.derived().primary_resonance_rpm;
    assert!(
        (primary[0].rpm - want).abs() < 1e-12 * want,
        "{}",
        primary[0].rpm
    );
    assert!((want - 3260.0).abs() < 1.0);
}

/// Campbell predictions against sweeps (examples/trains/two-stage.toml): every predicted
/// primary resonance between 1000 and 7000 rpm has a local maximum of some mesh's AC RMS DTE
/// in the up sweep within 5% of its speed.
#[test]
fn campbell_predicts_the_two_stage_peaks() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/trains/two-stage.toml"
    );
    let cfg = TrainConfig::from_toml_str(&std::fs::read_to_string(path).unwrap(), path).unwrap();
    let c = gearphase::train::campbell::campbell(&cfg, 7000.0, 1).unwrap();
    let grid: SpeedGrid = "1000:7000:50".parse().unwrap();
    let pts = train_sweep(&cfg, &grid, Direction::Up).unwrap();
    let mut checked = 0;
    for x in c
        .crossings
        .iter()
        .filter(|x| x.kind == gearphase::train::campbell::CrossingKind::Primary && x.rpm >= 1000.0)
    {
        let near: Vec<usize> = (1..pts.len() - 1)
            .filter(|&i| (pts[i].rpm - x.rpm).abs() <= 0.05 * x.rpm)
            .collect();
        let peak = near.iter().any(|&i| {
            (0..pts[i].meshes.len()).any(|g| {
                let v = |j: usize| pts[j].meshes[g].dte_rms_ac_m;
                v(i) > v(i - 1) && v(i) >= v(i + 1)
            })
        });
        println!(
            "crossing {:.0} rpm ({}, mode {}): peak within 5%: {peak}",
            x.rpm,
            x.mesh_name,
            x.mode + 1
        );
        assert!(
            peak,
            "no sweep peak within 5% of the {:.0} rpm crossing",
            x.rpm
        );
        checked += 1;
    }
    assert!(checked >= 3, "{checked}");
}

/// The RK5 step by cached affine maps is the six-stage step (reference: the same train with
/// the energy ledger kept, which takes six stages every step), to 1e-9 of the DTE over 0.2 s of
/// the two-stage reducer at 3000 rpm (contact, switches, every cell), and the steps across a
/// stiffness switch take their cell's staged map.
#[test]
fn cached_steps_are_the_six_stage_steps() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/trains/two-stage.toml"
    );
    let cfg = TrainConfig::from_toml_str(&std::fs::read_to_string(path).unwrap(), path).unwrap();
    let mut fast = TrainSim::new(&cfg).unwrap();
    fast.set_speed_rad_s(3000.0 * std::f64::consts::TAU / 60.0)
        .unwrap();
    let mut slow = fast.clone();
    slow.track_energy().unwrap();
    let region = |sim: &TrainSim, g: usize| {
        let (x, b) = (sim.dte_m(g), sim.model().half_backlash_m(g));
        (x > b) as i8 - (x < -b) as i8
    };
    let mut worst = 0.0_f64;
    // Steps across a stiffness switch, steps where a contact changes, and steps by six stages
    // where no contact changes (of those across a switch).
    let (mut switched, mut contact, mut six_switch, mut six_other) = (0, 0, 0, 0);
    for _ in 0..20_000 {
        let k0: Vec<f64> = (0..2).map(|g| fast.mesh_stiffness_n_m(g)).collect();
        let r0: Vec<i8> = (0..2).map(|g| region(&fast, g)).collect();
        let six0 = fast.six_stage_steps();
        fast.step().unwrap();
        slow.step().unwrap();
        let switch = (0..2).any(|g| fast.mesh_stiffness_n_m(g) != k0[g]);
        let change = (0..2).any(|g| region(&fast, g) != r0[g]);
        let six = fast.six_stage_steps() > six0;
        switched += usize::from(switch);
        contact += usize::from(change);
        six_switch += usize::from(six && switch && !change);
        six_other += usize::from(six && !switch && !change);
        for g in 0..2 {
            let (a, b) = (fast.dte_m(g), slow.dte_m(g));
            worst = worst.max((a - b).abs() / b.abs());
        }
    }
    println!(
        "cached vs six-stage steps: worst relative DTE difference {worst:.3e}; of 20000 steps \
         {} by six stages, {switched} across a switch, {contact} with a contact change; by six \
         stages with no contact change: {six_switch} across a switch, {six_other} not",
        fast.six_stage_steps()
    );
    assert!(worst < 1e-9, "{worst:e}");
    assert_eq!(slow.six_stage_steps(), 20_000);
    // Steps across a switch take their staged maps, but for the first two uses of each such
    // cell (it is built on its third); other six-stage steps are contact changes (measured: 500
    // steps across a switch, 238 with a contact change, 256 by six stages, 20 of them across a
    // switch with no contact change).
    assert!(switched >= 400 && contact > 0, "{switched} {contact}");
    assert!(six_switch * 10 <= switched, "{six_switch} of {switched}");
    assert_eq!(six_other, 0);
}

/// The exact solver on a train of several meshes, shafts and a prescribed speed (the two-stage
/// reducer) against the reference mode at 1e-7 s sub-steps (an independent integration of the
/// same equations): AC RMS DTE and separated fraction of both meshes at 6000 rpm, where both
/// lose contact, to 1e-9 (measured 1.3e-11 and 2.1e-12).
#[test]
fn exact_trains_match_the_reference_mode() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/trains/two-stage.toml"
    );
    let mut cfg =
        TrainConfig::from_toml_str(&std::fs::read_to_string(path).unwrap(), path).unwrap();
    cfg.sweep.discard = 20_000;
    cfg.sweep.average = 5_000;
    let grid = SpeedGrid::from_points(vec![6000.0]).unwrap();
    let mut ex = cfg.clone();
    ex.solver.method = Method::Exact;
    let mut reference = cfg;
    reference.solver.method = Method::Reference;
    reference.solver.reference_substeps = 100;
    let e = &train_sweep(&ex, &grid, Direction::Up).unwrap()[0];
    let r = &train_sweep(&reference, &grid, Direction::Up).unwrap()[0];
    for g in 0..2 {
        let (a, b) = (&e.meshes[g], &r.meshes[g]);
        let rel = (a.dte_rms_ac_m - b.dte_rms_ac_m).abs() / b.dte_rms_ac_m;
        println!(
            "mesh {g}: exact vs reference AC RMS {rel:.3e}, separated {} vs {}",
            a.separated_fraction, b.separated_fraction
        );
        assert!(rel < 1e-9, "mesh {g}: {rel:e}");
        assert!(b.separated_fraction > 0.0, "the point should lose contact");
        assert!((a.separated_fraction - b.separated_fraction).abs() <= 1e-3);
    }
}

/// A train starts in static equilibrium under its torques (reference: the pair's closed form
/// x = b + F / k(0), F = Ti / r1 for balanced torques), to 1e-12, with no motion: the generic
/// kernel's least-squares solve.
#[test]
fn a_train_starts_in_static_equilibrium() {
    let cfg = Config::default();
    let model = gearphase::train::TrainModel::new(&TrainConfig::from_pair(&cfg)).unwrap();
    let sim = TrainSim::generic(std::sync::Arc::new(model));
    let d = cfg.derived();
    let k0 = gearphase::stiffness::MeshStiffness::new(&cfg).at(0.0);
    let want = d.half_backlash_m + d.static_force_n / k0;
    assert!(
        (sim.dte_m(0) - want).abs() < 1e-12 * want,
        "{} vs {want}",
        sim.dte_m(0)
    );
    assert!(sim.state().rate_rad_s.iter().all(|&w| w == 0.0));
}

fn gearbox() -> TrainConfig {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/trains/gearbox.toml"
    ))
    .unwrap();
    TrainConfig::from_toml_str(&text, "gearbox.toml").unwrap()
}

/// Driving the input kinematically along the motion it has at prescribed speed changes
/// nothing: `set_input_motion` at the held speed and the integrated angle every step equals
/// the plain run to round-off (1e-12 relative; the driven run takes the six-stage path, the
/// plain one the cached maps: the same formula). A refused input changes nothing.
#[test]
fn input_motion_along_the_prescribed_one_is_the_prescribed_run() {
    let cfg = gearbox();
    let w = 400.0;
    let (mut a, mut b) = (TrainSim::new(&cfg).unwrap(), TrainSim::new(&cfg).unwrap());
    a.set_speed_rad_s(w).unwrap();
    b.set_speed_rad_s(w).unwrap();
    for k in 0..5000 {
        let angle = b.body_angle_rad(0);
        b.set_input_motion(angle, w).unwrap();
        a.step().unwrap();
        b.step().unwrap();
        if k % 500 == 0 {
            for g in 0..2 {
                let (x, y) = (a.dte_m(g), b.dte_m(g));
                assert!(
                    (x - y).abs() <= 1e-12 * x.abs(),
                    "step {k} mesh {g}: {x} vs {y}"
                );
            }
        }
    }
    let before = b.state().clone();
    for (angle, speed) in [(f64::NAN, w), (0.0, f64::INFINITY), (2e12, w), (0.0, 2e5)] {
        assert!(b.set_input_motion(angle, speed).is_err());
        assert_eq!(b.state(), &before);
    }
    // A train whose input is free has no kinematic input.
    let mut m = TrainSim::new(&motor_line()).unwrap();
    assert!(m.set_input_motion(0.0, 10.0).is_err());
}

/// Reference: the same run without re-centring. `recentre` moves the coordinates, not the
/// bodies: every DTE, total speed and mesh phase agrees to round-off (1e-9 relative on the
/// DTE, whose digits the deviations' size limits) after a run-up of a free train.
#[test]
fn recentring_changes_nothing_physical() {
    let mut cfg = motor_line();
    cfg.train.mesh[0].phase = gearphase::train::PhaseSource::DriverAngle;
    let (mut a, mut b) = (TrainSim::new(&cfg).unwrap(), TrainSim::new(&cfg).unwrap());
    for k in 0..20_000 {
        if k % 100 == 0 {
            assert!(b.recentre());
        }
        a.step().unwrap();
        b.step().unwrap();
    }
    let (x, y) = (a.dte_m(0), b.dte_m(0));
    assert!((x - y).abs() <= 1e-9 * x.abs(), "{x} vs {y}");
    for i in 0..cfg.train.body.len() {
        let (u, v) = (a.body_speed_rad_s(i), b.body_speed_rad_s(i));
        assert!(
            (u - v).abs() <= 1e-9 * u.abs().max(1.0),
            "body {i}: {u} vs {v}"
        );
    }
    assert!((a.state().mesh_phase[0] - b.state().mesh_phase[0]).abs() < 1e-9);
    // With a body at prescribed speed the coordinates stay on it.
    assert!(!TrainSim::new(&gearbox()).unwrap().recentre());
}

/// `set_state` takes a state of the same train and refuses, changing nothing, one of the wrong
/// size, with a NaN, a phase outside [0, 1), or a deviation on a body at prescribed speed.
#[test]
fn set_state_refuses_what_does_not_fit() {
    let cfg = gearbox();
    let mut s = TrainSim::new(&cfg).unwrap();
    s.set_speed_rad_s(300.0).unwrap();
    s.advance(1e-3).unwrap();
    let good = s.state().clone();
    let mut bads = Vec::new();
    let mut v = good.clone();
    v.angle_rad.pop();
    bads.push(v);
    let mut v = good.clone();
    v.rate_rad_s[2] = f64::NAN;
    bads.push(v);
    let mut v = good.clone();
    v.mesh_phase[1] = 1.0;
    bads.push(v);
    let mut v = good.clone();
    v.angle_rad[0] = 1e-3;
    bads.push(v);
    let mut v = good.clone();
    v.angle_rad[1] = 1e3;
    bads.push(v);
    for bad in bads {
        assert!(s.set_state(bad).is_err());
        assert_eq!(s.state(), &good);
    }
    let mut t = TrainSim::new(&cfg).unwrap();
    t.set_speed_rad_s(300.0).unwrap();
    t.set_state(good.clone()).unwrap();
    s.advance(1e-3).unwrap();
    t.advance(1e-3).unwrap();
    assert_eq!(s.state(), t.state());
}

/// A chain of `pairs` paper stages joined by shafts (`train_bench`'s chains), the paper's
/// torques on its ends.
fn chain(pairs: usize) -> TrainConfig {
    let mut c = TrainConfig::from_pair(&Config::default());
    let stage = c.train.mesh[0].clone();
    let (ti, to) = (
        c.train.body[0].boundary.clone(),
        c.train.body[1].boundary.clone(),
    );
    c.train.body.clear();
    c.train.mesh.clear();
    for p in 0..pairs {
        for side in ["a", "b"] {
            c.train
                .body
                .push(body(&format!("{side}{p}"), 0.01575, None));
        }
        let mut m = stage.clone();
        m.driver = format!("a{p}");
        m.driven = format!("b{p}");
        m.name = None;
        c.train.mesh.push(m);
        if p > 0 {
            c.train
                .shaft
                .push(shaft(&format!("b{}", p - 1), &format!("a{p}"), 1e5, 0.02));
        }
    }
    c.train.input = Some("a0".into());
    c.train.body[0].boundary = ti;
    let last = c.train.body.len() - 1;
    c.train.body[last].boundary = to;
    c
}

/// RK5 steps a train by cached maps while a map costs less than the six stages, by the six
/// stages beyond (about 28 bodies of such a chain): 24 bodies by maps (some six-stage steps at
/// contact changes), 32 by six stages every step.
#[test]
fn large_trains_step_by_six_stages() {
    for (pairs, by_maps) in [(12, true), (16, false)] {
        let mut sim = TrainSim::new(&chain(pairs)).unwrap();
        sim.set_speed_rad_s(300.0).unwrap();
        sim.advance_steps(2000).unwrap();
        let six = sim.six_stage_steps();
        assert_eq!(six < 1000, by_maps, "{} bodies: {six} of 2000", 2 * pairs);
    }
}
