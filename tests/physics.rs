//! Physics checks of the core simulator against closed forms and paper identities. Each test
//! names its reference and its tolerance.

use gearphase::params::{GearKind, Method};
use gearphase::reference::{DampedOscillator, TwoGearEq3};
use gearphase::rk5::dp5_step;
use gearphase::sweep::{sweep, Direction, SpeedGrid};
use gearphase::{Config, Simulation, State};

fn constant_stiffness_config() -> Config {
    // CR = 1 normal gear with the exact sawtooth: k = k_min = k0 over the whole cycle.
    let mut cfg = Config::default();
    cfg.mesh.contact_ratio = 1.0;
    cfg.mesh.fourier_terms = 0;
    cfg
}

/// Static deflection F/k: released at rest at b + F/k0, the DTE stays there (to 1e-15 m).
#[test]
fn static_deflection_is_b_plus_f_over_k() {
    let cfg = constant_stiffness_config();
    let d = cfg.derived();
    let mut sim = Simulation::new(&cfg).unwrap();
    assert_eq!(sim.mesh_stiffness(), cfg.mesh.mean_stiffness_n_m);
    let expected = d.half_backlash_m + d.static_force_n / d.k0_n_m;
    assert!((sim.state().dte_m - expected).abs() < 1e-18);
    sim.set_speed_rad_s(300.0).unwrap();
    sim.advance(0.05).unwrap();
    assert!(
        (sim.state().dte_m - expected).abs() < 1e-15,
        "{}",
        sim.state().dte_m
    );
    // 205 µm in the reference case (MODEL.md: "at rest under load x = b + F/k").
    assert!((expected - 204.606e-6).abs() < 1e-9);
}

/// Free vibration with constant stiffness, teeth never separating: the closed-form damped
/// oscillation of m_e x'' + c x' + k0 (x - b) = F. RK5 at 1e-5 s (omega_n h = 0.17) tracks it to
/// 1e-6 of the initial amplitude over 20 ms (about 54 periods); frequency and decay follow.
#[test]
fn free_vibration_matches_closed_form() {
    let cfg = constant_stiffness_config();
    let d = cfg.derived();
    let mut sim = Simulation::new(&cfg).unwrap();
    let x_eq = sim.state().dte_m;
    let amp = 2e-6; // below F/k0 = 4.6 µm: no separation
    sim.set_state(State {
        dte_m: x_eq + amp,
        ..*sim.state()
    })
    .unwrap();
    let exact = DampedOscillator::of_config(&cfg, d.k0_n_m, x_eq + amp);
    // The system damping ratio is zeta / sqrt(2) with the paper's Eq. 5 basis.
    assert!((exact.zeta() - 0.07 / 2f64.sqrt()).abs() < 1e-12);
    assert!((exact.omega_n() / std::f64::consts::TAU - 2716.86).abs() < 0.01);
    let mut worst = 0.0f64;
    for _ in 0..2000 {
        sim.step().unwrap();
        let t = sim.state().time_s;
        worst = worst.max((sim.state().dte_m - exact.x(t)).abs());
    }
    assert!(worst < 1e-6 * amp, "worst error {worst:e} m");
}

/// Eq. 3 integrated literally as a 4-state two-gear system (theta1, theta2 and rates) with the
/// same RK5 step and stiffness agrees with the simulator's modal form: RK methods are
/// invariant under linear changes of variables, so only round-off separates them (1e-9 relative
/// over 20 ms, with stiffness switches and contact loss). The speed, 3001.7 rpm, is not
/// commensurate with the step: at 3000 rpm the stage instants land exactly on switch phases,
/// where round-off alone decides which side of the switch a stage sees.
#[test]
fn modal_form_equals_two_gear_eq3() {
    let mut cfg = Config::default();
    cfg.mesh.fourier_terms = 0;
    cfg.load.load_torque_n_m = Some(120.0); // To != (r2/r1) Ti: the rigid mode accelerates too
    let mut sim = Simulation::new(&cfg).unwrap();
    let omega = 3001.7 * std::f64::consts::TAU / 60.0;
    sim.set_speed_rad_s(omega).unwrap();
    let g = &cfg.gear;
    let model = sim.model_arc();
    let x0 = sim.state().dte_m;
    let (th1, th2) = model.thetas(x0, 0.0);
    let stiff = model.stiffness().clone();
    let fm = model.mesh_frequency_hz(omega);
    let mut eq3 = TwoGearEq3 {
        j1: g.inertia_pinion_kg_m2 + g.inertia_driver_kg_m2,
        j2: g.inertia_gear_kg_m2 + g.inertia_load_kg_m2,
        r1: g.base_radius_pinion_m,
        r2: g.base_radius_gear_m,
        c: cfg.derived().damping_n_s_m,
        b: cfg.derived().half_backlash_m,
        ti: 150.0,
        to: 120.0,
        t0: 0.0,
        k: move |t: f64| stiff.at(fm * t),
    };
    let mut y = [th1, th2, 0.0, 0.0];
    let h = cfg.solver.step_s;
    let mut worst = 0.0f64;
    for n in 0..2000 {
        eq3.t0 = n as f64 * h;
        dp5_step(&mut eq3, &mut y, h);
        sim.step().unwrap();
        let o = sim.outputs();
        let x_eq3 = eq3.r1 * y[0] - eq3.r2 * y[1];
        worst = worst.max((x_eq3 - o.dte_m).abs());
        assert!(
            (o.theta1_rad - y[0]).abs() < 1e-9 * y[0].abs().max(1e-3),
            "theta1 at step {n}"
        );
        assert!(
            (o.omega2_rad_s - y[3]).abs() < 1e-9 * y[3].abs().max(1.0),
            "omega2 at step {n}"
        );
    }
    assert!(worst < 1e-15, "worst DTE difference {worst:e} m");
}

/// Quasi-static limit f_m << f_n (20 rpm: f_m = 16.7 Hz vs f_n = 2717 Hz): in the middle of each
/// stiffness interval, after the switch transient has decayed (e^-6 or less), the DTE is
/// b + F/k(t) to 1 % of F/k.
#[test]
fn quasi_static_dte_follows_stiffness() {
    let mut cfg = Config::default();
    cfg.mesh.fourier_terms = 0;
    let d = cfg.derived();
    let mut sim = Simulation::new(&cfg).unwrap();
    sim.set_speed_rad_s(20.0 * std::f64::consts::TAU / 60.0)
        .unwrap();
    sim.advance(0.2).unwrap(); // settle
    let segments = sim.model().stiffness().segments().to_vec();
    let mut checked = 0;
    for _ in 0..12_000 {
        sim.step().unwrap();
        let phase = sim.state().mesh_phase;
        for s in &segments {
            let mid = 0.5 * (s.start + s.end);
            if (phase - mid).abs() < 0.002 {
                let expected = d.half_backlash_m + d.static_force_n / s.k_n_m;
                let err = (sim.state().dte_m - expected).abs();
                assert!(
                    err < 0.01 * d.static_force_n / s.k_n_m,
                    "phase {phase}: err {err:e}"
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 50, "checked {checked} samples");
}

/// Section 2 and Eq. 1: CR = 1.5 phasing with the exact sawtooth has constant stiffness k0,
/// so at any speed the response settles to the static deflection: no vibration (1e-13 m).
#[test]
fn cr_1_5_phasing_exact_is_static() {
    let mut cfg = Config::default();
    cfg.mesh.gear = GearKind::Phasing;
    cfg.mesh.contact_ratio = 1.5;
    cfg.mesh.fourier_terms = 0;
    cfg.sweep.discard = 2000;
    cfg.sweep.average = 2000;
    let d = cfg.derived();
    let pts = sweep(&cfg, &"1000:5000:2000".parse().unwrap(), Direction::Up).unwrap();
    for p in &pts {
        assert!(p.dte_p2p_m < 1e-13, "{} rpm: p2p {:e}", p.rpm, p.dte_p2p_m);
        assert!((p.dte_mean_m - d.half_backlash_m - d.static_deflection_m).abs() < 1e-13);
        assert!((p.mean_stiffness_n_m - d.k0_n_m).abs() < 1e-3);
    }
}

/// Primary resonance f_m = f_n at 3260 rpm (the paper: "around 3250 RPM"), seen in the time
/// domain on a nearly linear mesh: no backlash (double-sided contact, so beta(x) = x) and a
/// weak stiffness ripple (sub-pairs 1.4 + 1.6 with their own k_min: a 4.5 % step at the mesh
/// frequency). The forced response then peaks at f_m = f_n within one 20-rpm grid step, at
/// mesh order 1.
#[test]
fn primary_resonance_near_3260_rpm() {
    let mut cfg = Config::default();
    cfg.gear.backlash_m = 0.0;
    cfg.mesh.gear = GearKind::SubPairs;
    cfg.mesh.sub_pairs = vec![
        gearphase::params::SubPair {
            width_share: 0.5,
            contact_ratio: 1.4,
            phase: 0.0,
        },
        gearphase::params::SubPair {
            width_share: 0.5,
            contact_ratio: 1.6,
            phase: 0.6,
        },
    ];
    cfg.sweep.discard = 30_000;
    cfg.sweep.average = 20_000;
    let pts = sweep(&cfg, &"3000:3500:20".parse().unwrap(), Direction::Up).unwrap();
    let peak = pts
        .iter()
        .max_by(|a, b| a.dte_rms_ac_m.total_cmp(&b.dte_rms_ac_m))
        .unwrap();
    let f = cfg.derived().primary_resonance_rpm;
    assert!(
        (peak.rpm - f).abs() <= 20.0,
        "peak at {} rpm, f_n at {f:.1} rpm",
        peak.rpm
    );
    assert!(
        (peak.dominant_order.unwrap() - 1.0).abs() < 0.01,
        "order {:?}",
        peak.dominant_order
    );
}

fn one_point(cfg: &Config, rpm: f64) -> gearphase::PointResult {
    let grid = SpeedGrid::from_points(vec![rpm]).unwrap();
    sweep(cfg, &grid, Direction::Up).unwrap().remove(0)
}

/// Convergence at one speed off resonance (2000 rpm) and on it (3260 rpm). The reference mode
/// (RK5 sub-steps cut at every switch and backlash crossing) is converged: halving its step
/// changes the vibration RMS by under 1e-4. RK5 at 1e-6 s lies closer to it than RK5 at 1e-5 s,
/// and RK5 at the paper's 1e-5 s is within 5 % of it (fixed steps straddle the stiffness jumps,
/// which makes them first-order accurate).
#[test]
fn rk5_converges_to_reference() {
    for rpm in [2000.0, 3260.0] {
        let mut base = Config::default();
        base.sweep.discard = 50_000;
        base.sweep.average = 20_000;
        let mut reference = base.clone();
        reference.solver.method = Method::Reference;
        let r = one_point(&reference, rpm);
        let mut half = reference.clone();
        half.solver.step_s = 5e-6;
        half.sweep.discard *= 2;
        half.sweep.average *= 2;
        let r2 = one_point(&half, rpm);
        let rel = |a: f64, b: f64| (a - b).abs() / b;
        assert!(
            rel(r2.dte_rms_ac_m, r.dte_rms_ac_m) < 1e-4,
            "{rpm}: reference self-convergence"
        );
        let coarse = one_point(&base, rpm);
        let mut fine = base.clone();
        fine.solver.step_s = 1e-6;
        fine.sweep.discard *= 10;
        fine.sweep.average *= 10;
        let fine = one_point(&fine, rpm);
        let e_coarse = rel(coarse.dte_rms_ac_m, r.dte_rms_ac_m);
        let e_fine = rel(fine.dte_rms_ac_m, r.dte_rms_ac_m);
        assert!(
            e_fine < e_coarse,
            "{rpm}: fine {e_fine:e} vs coarse {e_coarse:e}"
        );
        assert!(
            e_coarse < 0.05,
            "{rpm}: RK5 1e-5 off the reference by {e_coarse:e}"
        );
        assert!(rel(coarse.dte_mean_m, r.dte_mean_m) < 1e-3);
    }
}

/// Mesh phase integrates the input speed: after a speed change the stiffness continues from
/// the phase reached (no jump), and the phase advanced equals the integral z1 * omega / 2 pi dt.
#[test]
fn mesh_phase_is_continuous_across_speed_changes() {
    let cfg = Config::default();
    let mut sim = Simulation::new(&cfg).unwrap();
    let mut expected_cycles = 0.0;
    for (rpm, dt) in [(1000.0, 0.0123), (2500.0, 0.0071), (700.0, 0.0208)] {
        let omega = rpm * std::f64::consts::TAU / 60.0;
        sim.set_speed_rad_s(omega).unwrap();
        let before = sim.state().mesh_cycles as f64 + sim.state().mesh_phase;
        sim.advance(dt).unwrap();
        let after = sim.state().mesh_cycles as f64 + sim.state().mesh_phase;
        let d = 50.0 * omega / std::f64::consts::TAU * dt;
        assert!(
            (after - before - d).abs() < 1e-9,
            "advanced {} vs {d}",
            after - before
        );
        expected_cycles += d;
    }
    let total = sim.state().mesh_cycles as f64 + sim.state().mesh_phase;
    assert!((total - expected_cycles).abs() < 1e-9);
    assert!((sim.state().time_s - (0.0123 + 0.0071 + 0.0208)).abs() < 1e-12);
}
