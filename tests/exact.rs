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
        println!("{gear:?} {rpm}: exact vs reference AC RMS {rel:.3e}");
        // The reference mode holds each sub-step to one stiffness segment, so the two solvers
        // of the same equations agree to round-off (measured: 6e-13, 3e-13, 3e-12).
        assert!(rel < 1e-10, "{gear:?} {rpm}: exact vs reference {rel:e}");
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
        let a0 = a.clone();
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
        // The same samples appended to a buffer, runs and all.
        let mut d = a0.clone();
        let mut out = vec![-1.0];
        let mut seen = 0;
        d.sample_into(5000, &mut out, |run, _| seen += run.len())
            .unwrap();
        assert_eq!((out.len(), seen), (5001, 5000), "{rpm}: sample_into");
        assert_eq!(out[0], -1.0);
        let worst = out[1..]
            .iter()
            .zip(&xs)
            .fold(0.0f64, |w, (x, y)| w.max((x - y).abs()));
        assert!(worst < 1e-15, "{rpm}: sample_into differs by {worst:e}");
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

/// The steady-state skip (whole periods of a settled orbit jumped over, the averaging window
/// evaluated on the orbit's recorded pieces) against propagating every event: a sweep up and
/// down through contact loss, the jumps, the period-two branch and contact-only speeds gives
/// the same metrics to 1e-9 (relative; the skip starts once a cycle repeats to 1e-14, and
/// near a bifurcation the distance to the orbit can be 1 / (1 - |rho|) times that), and the
/// skip really carries most of the transient.
#[test]
fn steady_skip_agrees_with_every_event() {
    use gearphase::sweep::sweep_with;
    let cfg = exact(Config::default());
    let grid = SpeedGrid::from_points(vec![
        900.0, 1400.0, 2600.0, 2700.0, 2800.0, 3600.0, 3800.0, 5000.0, 6300.0,
    ])
    .unwrap();
    let run = |skip: bool| {
        let mut sim = Simulation::new(&cfg).unwrap();
        sim.set_steady_skip(skip);
        let mut points = Vec::new();
        sweep_with(&mut sim, &grid, Direction::Both, |p| {
            points.push(p);
            Ok::<(), gearphase::SimError>(())
        })
        .unwrap();
        (points, sim.skipped_cycles())
    };
    let (fast, skipped) = run(true);
    let (slow, none) = run(false);
    assert_eq!(none, 0);
    // 1 s of transient per point, at 50 rpm / 60 mesh cycles per second.
    let cycles: f64 = grid
        .schedule(Direction::Both)
        .iter()
        .map(|(_, r)| 50.0 * r / 60.0)
        .sum();
    assert!(
        skipped as f64 > 0.5 * cycles,
        "skipped {skipped} of {cycles} cycles"
    );
    type Metric = (&'static str, fn(&PointResult) -> f64);
    let metrics: [Metric; 7] = [
        ("RDTE", |p| p.rdte_m),
        ("ODTE", |p| p.odte_m),
        ("AC RMS", |p| p.dte_rms_ac_m),
        ("p2p", |p| p.dte_p2p_m),
        ("mean", |p| p.dte_mean_m),
        ("contact stiffness", |p| p.contact_mean_stiffness_n_m),
        ("order", |p| p.dominant_order.unwrap_or(0.0)),
    ];
    for (a, b) in fast.iter().zip(&slow) {
        for (name, m) in metrics {
            let (x, y) = (m(a), m(b));
            assert!(
                (x - y).abs() <= 1e-9 * y.abs().max(1e-30),
                "{:?} {} rpm {name}: skip {x:e}, every event {y:e}",
                a.direction,
                a.rpm
            );
        }
        assert!((a.separated_fraction - b.separated_fraction).abs() <= 2.0 / 20_000.0);
    }
}

/// Further transients and windows at the same speed continue on the settled orbit: whole
/// periods, a remainder and then samples agree with propagating every event (1e-8 of the
/// DTE's range, the round-off of the event-by-event time base), for a speed with contact loss
/// and one without.
#[test]
fn settled_orbit_carries_on() {
    for rpm in [2800.0, 4000.0] {
        let mut fast = Simulation::new(&exact(Config::default())).unwrap();
        fast.set_speed_rad_s(rpm * std::f64::consts::TAU / 60.0)
            .unwrap();
        let mut slow = fast.clone();
        slow.set_steady_skip(false);
        let mut windows = [Vec::new(), Vec::new()];
        for (sim, xs) in [&mut fast, &mut slow].into_iter().zip(&mut windows) {
            sim.advance_steps(100_000).unwrap();
            sim.advance_steps(12_345).unwrap();
            sim.sample_steps(3_000, |x, _| xs.push(x)).unwrap();
            sim.advance_steps(777).unwrap();
            sim.sample_steps(3_000, |x, _| xs.push(x)).unwrap();
        }
        // Settled, a further transient jumps whole orbits at once (the watch would propagate
        // at least three cycles first).
        let mut again = fast.clone();
        let before = again.skipped_cycles();
        again.advance_steps(12_345).unwrap();
        let cycles = (0.12345 * 50.0 * rpm / 60.0_f64).floor() as u64;
        assert!(
            again.skipped_cycles() - before >= cycles - 1,
            "{rpm}: not carried on"
        );
        let [a, b] = &windows;
        let range =
            b.iter().fold(0.0f64, |m, x| m.max(*x)) - b.iter().fold(1.0f64, |m, x| m.min(*x));
        let worst = a
            .iter()
            .zip(b)
            .fold(0.0f64, |w, (x, y)| w.max((x - y).abs()));
        // Event by event, the mesh phase gathers round-off from some 1e5 pieces: the two time
        // bases end up to 1e-9 cycles apart (measured 2e-10 to 5e-10), which moves a sample
        // by up to pi * range * 1e-9 on the mesh harmonic.
        let (sa, sb) = (fast.state(), slow.state());
        assert_eq!(sa.mesh_cycles, sb.mesh_cycles);
        assert!((sa.mesh_phase - sb.mesh_phase).abs() < 1e-9, "{rpm}: phase");
        assert!((sa.time_s - sb.time_s).abs() < 1e-12, "{rpm}: time");
        assert!(worst < 1e-8 * range, "{rpm}: {worst:e} of {range:e}");
    }
}

/// A sample that falls on a stiffness switch takes the stiffness that starts there, as a step
/// that lands on the switch phase does, whatever the round-off in the two times. With 50 teeth
/// at 1200 rpm and h = 1e-5 s, f_m h = 1/100: every 100th sample sits on the switch at phase 0,
/// so of each 100 samples exactly 26 (phases 0.00 to 0.25) lie in the double-contact segment
/// [0, 0.255) of CR 1.255: 2600 of 10 000, from rest and on the settled orbit (replayed).
#[test]
fn samples_on_switches_take_the_new_stiffness() {
    let mut cfg = exact(Config::default());
    cfg.mesh.contact_ratio = 1.255;
    cfg.mesh.fourier_terms = 0;
    for settle in [false, true] {
        let mut sim = Simulation::new(&cfg).unwrap();
        let segs = sim.model().stiffness().segments().to_vec();
        assert_eq!((segs.len(), segs[0].start), (2, 0.0));
        let k_double = segs[0].k_n_m;
        sim.set_speed_rad_s(1200.0 * std::f64::consts::TAU / 60.0)
            .unwrap();
        if settle {
            // 1000 whole cycles: back at phase 0 (to round-off), on the settled orbit.
            sim.advance_steps(100_000).unwrap();
            assert!(sim.skipped_cycles() > 900);
        }
        let mut double = 0;
        sim.sample_steps(10_000, |_, k| double += usize::from(k == k_double))
            .unwrap();
        assert_eq!(double, 2600, "settled: {settle}");
    }
}

/// The time base: event by event over a 1 s transient (some 1e4 pieces with contact loss at
/// 2800 rpm), the mesh phase lands on f_m t to 1e-12 cycles (it is counted, not summed from
/// piece durations), with and without the steady-state skip.
#[test]
fn mesh_phase_does_not_drift() {
    for skip in [false, true] {
        let mut sim = Simulation::new(&exact(Config::default())).unwrap();
        sim.set_steady_skip(skip);
        // 50 teeth at 2880 rpm: f_m = 2400 Hz, 2400 whole cycles in 1 s.
        sim.set_speed_rad_s(2880.0 * std::f64::consts::TAU / 60.0)
            .unwrap();
        sim.advance_steps(100_000).unwrap();
        let s = sim.state();
        let off = (s.mesh_cycles as f64 - 2400.0) + s.mesh_phase;
        assert!(off.abs() < 1e-12, "skip {skip}: {off:e} cycles");
    }
}

/// `advance_to_event` stops at every contact loss and impact of the normal gear at 3000 rpm
/// (backlash-limited contact, separated a quarter of the time or so). Closed forms: at each stop
/// the DTE is on the backlash boundary, |x| = b, to 1e-12 of b; between stops the contact
/// state does not change: every change seen in a run sampled every 1e-6 s by the same solver
/// lies within 1e-6 s after a stop. Without events, it is `advance`: the two runs agree to
/// 1e-9 of b at every 1e-4 s mark (pieces split at the marks differ by round-off only).
#[test]
fn advance_to_event_stops_at_every_contact_change() {
    let cfg = exact(Config::default());
    let b = cfg.derived().half_backlash_m;
    let speed = gearphase::params::rpm_to_rad_s(3000.0);
    let mut a = Simulation::new(&cfg).unwrap();
    a.set_speed_rad_s(speed).unwrap();
    let mut fine = a.clone();
    let mut plain = a.clone();
    let (h, mut t, mut events) = (1e-4, 0.0, Vec::new());
    while t < 0.05 - 1e-12 {
        let target = t + h;
        let mut now = t;
        while now < target - 1e-15 {
            let done = a.advance_to_event(target - now).unwrap();
            now += done;
            if now < target - 1e-15 {
                let x = a.state().dte_m;
                assert!(
                    (x.abs() - b).abs() < 1e-12 * b,
                    "at {now}: x {x:e}, b {b:e}"
                );
                events.push(now);
            }
        }
        t = target;
        plain.advance(h).unwrap();
        assert!(
            (plain.state().dte_m - a.state().dte_m).abs() < 1e-9 * b,
            "t {t}"
        );
    }
    assert!(events.len() > 20, "{} events", events.len());
    let mut last = fine.outputs().contact;
    for k in 1..=50_000 {
        fine.advance(1e-6).unwrap();
        let c = fine.outputs().contact;
        if c != last {
            let tc = k as f64 * 1e-6;
            assert!(
                events
                    .iter()
                    .any(|&e| e <= tc + 1e-12 && tc - e < 1e-6 + 1e-12),
                "contact change at {tc} s without an event before it"
            );
            last = c;
        }
    }
}
