//! The exact event-driven solver: closed forms, agreement with RK5, and self-consistency.

use gearphase::params::{GearKind, Method};
use gearphase::reference::DampedOscillator;
use gearphase::sweep::{sweep, Direction, SpeedGrid};
use gearphase::{Config, PointResult, Simulation, State};

fn exact(mut cfg: Config) -> Config {
    cfg.solver.method = Method::Exact;
    cfg
}

/// Constant stiffness, no separation: the exact solver reproduces the closed-form damped
/// oscillation to round-off (1e-12 of the amplitude) over 20 ms, at samples and in one jump.
#[test]
fn exact_equals_closed_form_for_constant_stiffness() {
    let mut cfg = exact(Config::default());
    cfg.mesh.contact_ratio = 1.0; // k = k0 everywhere
    cfg.mesh.fourier_terms = 0;
    let d = cfg.derived();
    let mut sim = Simulation::new(&cfg).unwrap();
    sim.set_speed_rad_s(200.0).unwrap();
    let x_eq = sim.state().dte_m;
    let amp = 3e-6;
    sim.set_state(State {
        dte_m: x_eq + amp,
        ..*sim.state()
    })
    .unwrap();
    let reference = DampedOscillator::of_config(&cfg, d.k0_n_m, x_eq + amp);
    let mut jump = sim.clone();
    let mut worst = 0.0f64;
    for _ in 0..2000 {
        sim.step().unwrap();
        worst = worst.max((sim.state().dte_m - reference.x(sim.state().time_s)).abs());
    }
    assert!(worst < 1e-12 * amp, "worst {worst:e}");
    jump.advance(0.02).unwrap();
    assert!((jump.state().dte_m - reference.x(0.02)).abs() < 1e-12 * amp);
}

fn point(cfg: &Config, rpm: f64) -> PointResult {
    sweep(
        cfg,
        &SpeedGrid::from_points(vec![rpm]).unwrap(),
        Direction::Up,
    )
    .unwrap()
    .remove(0)
}

/// On the reference cases (normal gear off and on resonance, with contact loss, and the
/// phasing gear), exact and RK5 at 1e-6 s agree better than RK5 at 1e-5 s does with either
/// (AC RMS and peak-to-peak DTE); exact and the reference mode agree to 1e-4.
#[test]
fn exact_and_fine_rk5_agree_better_than_paper_rk5() {
    for (gear, rpm) in [
        (GearKind::Normal, 2000.0),
        (GearKind::Normal, 3260.0),
        (GearKind::Phasing, 1565.0),
    ] {
        let mut base = Config::default();
        base.mesh.gear = gear;
        base.sweep.discard = 50_000;
        base.sweep.average = 20_000;
        let e = point(&exact(base.clone()), rpm);
        let coarse = point(&base, rpm);
        let mut fine = base.clone();
        fine.solver.step_s = 1e-6;
        fine.sweep.discard *= 10;
        fine.sweep.average *= 10;
        let fine = point(&fine, rpm);
        let mut r = base.clone();
        r.solver.method = Method::Reference;
        let r = point(&r, rpm);
        for (name, f) in [
            (
                "AC RMS",
                (|p: &PointResult| p.dte_rms_ac_m) as fn(&PointResult) -> f64,
            ),
            ("p2p", |p: &PointResult| p.dte_p2p_m),
        ] {
            let d_ef = (f(&e) - f(&fine)).abs();
            let d_ce = (f(&coarse) - f(&e)).abs();
            let d_cf = (f(&coarse) - f(&fine)).abs();
            assert!(d_ef < d_ce && d_ef < d_cf, "{gear:?} {rpm} {name}: exact-fine {d_ef:e}, coarse-exact {d_ce:e}, coarse-fine {d_cf:e}");
        }
        let rel = (e.dte_rms_ac_m - r.dte_rms_ac_m).abs() / e.dte_rms_ac_m;
        assert!(rel < 1e-4, "{gear:?} {rpm}: exact vs reference {rel:e}");
        assert!((e.separated_fraction - r.separated_fraction).abs() < 0.01);
    }
}

/// Sampling a window step by step and in one `sample_steps` call (the fast path that carries
/// provably-in-contact pieces by a cached product) gives the same trajectory to round-off;
/// jumping over a transient with `advance` lands on the same state as stepping through it.
#[test]
fn exact_paths_agree() {
    for rpm in [1000.0, 3100.0] {
        let mut a = Simulation::new(&exact(Config::default())).unwrap();
        a.set_speed_rad_s(rpm * std::f64::consts::TAU / 60.0)
            .unwrap();
        let mut b = a.clone();
        let mut c = a.clone();
        let mut xs = Vec::new();
        for _ in 0..5000 {
            a.step().unwrap();
            xs.push(a.state().dte_m);
        }
        let mut i = 0;
        let mut worst = 0.0f64;
        b.sample_steps(5000, |x, _| {
            worst = worst.max((x - xs[i]).abs());
            i += 1;
        })
        .unwrap();
        assert!(worst < 1e-15, "{rpm}: sample_steps differs by {worst:e}");
        c.advance(5000.0 * 1e-5).unwrap();
        assert!(
            (c.state().dte_m - a.state().dte_m).abs() < 1e-13,
            "{rpm}: jump {:e}",
            c.state().dte_m - a.state().dte_m
        );
        // 5000 additions of the step against one: round-off of the time sum.
        assert!((c.state().time_s - a.state().time_s).abs() < 1e-12);
    }
}

/// CR 1.5 phasing with the exact sawtooth has constant stiffness: the exact solver keeps the
/// static deflection to 1e-15 m at any speed.
#[test]
fn exact_cr_1_5_phasing_is_static() {
    let mut cfg = exact(Config::default());
    cfg.mesh.gear = GearKind::Phasing;
    cfg.mesh.contact_ratio = 1.5;
    cfg.mesh.fourier_terms = 0;
    cfg.sweep.discard = 1000;
    cfg.sweep.average = 1000;
    for p in sweep(&cfg, &"1000:5000:2000".parse().unwrap(), Direction::Up).unwrap() {
        assert!(p.dte_p2p_m < 1e-15, "{}: {:e}", p.rpm, p.dte_p2p_m);
    }
}
