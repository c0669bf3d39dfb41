//! Every tooth its own: tooth bookkeeping, seeded faults, pitch errors and runout
//! (`docs/MODEL.md`, "Every tooth its own"). Each check names its reference and tolerance.

use gearphase::params::{FaultGear, FaultKind};
use gearphase::spectrum::{amplitude_spectrum, Window};
use gearphase::stiffness::MeshStiffness;
use gearphase::teeth::{draw_pitch_deviations_m, iso1328_pitch_tolerances_m, Teeth};
use gearphase::{Config, Model, Simulation};

mod support;
use support::{pair, refused};

fn with_fault(
    mut c: Config,
    gear: FaultGear,
    kind: FaultKind,
    tooth: u32,
    severity: f64,
) -> Config {
    c.fault.gear = gear;
    c.fault.kind = kind;
    c.fault.tooth = tooth;
    c.fault.severity = severity;
    c
}

fn table(c: &Config) -> MeshStiffness {
    Model::new(c).unwrap().stiffness().clone()
}

/// Stiffness and error at mesh cycle `cycle`, phase `phase`.
fn at(st: &MeshStiffness, cycle: i64, phase: f64) -> (f64, f64) {
    let mut hint = 0;
    let s = st.locate(cycle, phase, &mut hint);
    (s.k_n_m, s.te_m)
}

/// DTE samples of `c` at the pinion speed giving a mesh cycle of `cycle_steps` solver steps,
/// started at mesh phase 0.3, after `settle` steps. With 100.4 steps a cycle (or 131101 steps
/// over 1311 cycles) no stiffness switch falls on a step boundary, where the fixed-step RK5
/// would take it in one step or the next by round-off: the discrete motion is then exactly
/// periodic with the excitation.
fn dte_at(c: &Config, cycle_steps: f64, settle: u64, n: u64) -> Vec<f64> {
    let mut sim = Simulation::new(c).unwrap();
    let mut st = *sim.state();
    st.mesh_phase = 0.3;
    sim.set_state(st).unwrap();
    let fm = 1.0 / (cycle_steps * c.solver.step_s);
    let w = std::f64::consts::TAU * fm / f64::from(c.gear.teeth_pinion);
    sim.set_speed_rad_s(w).unwrap();
    sim.advance_steps(settle).unwrap();
    let mut out = Vec::with_capacity(n as usize);
    sim.sample_steps(n, |x, _| out.push(x)).unwrap();
    out
}

/// As [`dte_at`] with 100 steps a cycle, from phase 0.
fn dte(c: &Config, settle: u64, n: u64) -> Vec<f64> {
    let mut sim = Simulation::new(c).unwrap();
    let w = std::f64::consts::TAU * 1000.0 / f64::from(c.gear.teeth_pinion);
    sim.set_speed_rad_s(w).unwrap();
    sim.advance_steps(settle).unwrap();
    let mut out = Vec::with_capacity(n as usize);
    sim.sample_steps(n, |x, _| out.push(x)).unwrap();
    out
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

fn peak_to_peak(a: &[f64]) -> f64 {
    a.iter().fold(f64::NEG_INFINITY, |m, &x| m.max(x))
        - a.iter().fold(f64::INFINITY, |m, &x| m.min(x))
}

#[test]
fn zero_severity_and_no_errors_are_the_healthy_gear_bit_for_bit() {
    // Reference: the healthy model itself; tolerance 0 (bit for bit).
    let healthy = pair(25, 50);
    let mut zero = with_fault(healthy.clone(), FaultGear::Pinion, FaultKind::Crack, 3, 0.0);
    zero.teeth.pitch_seed = 99;
    assert_eq!(table(&zero).period_cycles(), 1);
    let a = dte(&healthy, 0, 20_000);
    let b = dte(&zero, 0, 20_000);
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
}

#[test]
fn teeth_without_stiffness_faults_keep_the_healthy_stiffness_exactly() {
    // Pitch errors and runout change only the error e: every interval of every cycle has the
    // healthy table's stiffness bit for bit (the ratio construction), for the paper's ringing
    // s(t) and for tooth contact.
    for mut c in [Config::default(), pair(23, 57)] {
        c.teeth.pitch_grade_pinion = 7;
        c.teeth.pitch_grade_gear = 5;
        c.teeth.runout_gear_m = 10e-6;
        let healthy = MeshStiffness::new(&c);
        let st = table(&c);
        assert!(st.period_cycles() > 1);
        for cycle in [0, 1, 7, 300] {
            for i in 0..200 {
                let phase = (i as f64 + 0.37) / 200.0;
                assert_eq!(
                    at(&st, cycle, phase).0.to_bits(),
                    healthy.at(phase).to_bits()
                );
            }
        }
    }
}

#[test]
fn a_cracked_tooth_scales_its_pairs_stiffness() {
    // Closed form (rectangular wave, CR 1.75, exact sawtooth): pair N is in contact in cycles
    // N (as the newer pair, with N - 1 while phase < 0.75) and N + 1 (as the older one while
    // phase < 0.75); each pair carries k_min = k0 / CR. Pinion tooth 3 is pair 2 (mod 25).
    // Tolerance 1e-12 relative.
    let sev = 0.4;
    let c = with_fault(pair(25, 50), FaultGear::Pinion, FaultKind::Crack, 3, sev);
    let st = table(&c);
    assert_eq!(st.period_cycles(), 25);
    let kmin = c.mesh.mean_stiffness_n_m / c.mesh.contact_ratio;
    let f = 1.0 - sev;
    let expect = [
        // (cycle, phase, k / k_min)
        (1, 0.3, 2.0),
        (1, 0.9, 1.0),
        (2, 0.3, 1.0 + f),
        (2, 0.9, f),
        (3, 0.3, 1.0 + f),
        (3, 0.9, 1.0),
        (4, 0.3, 2.0),
        (27, 0.3, 1.0 + f),
        (27, 0.9, f),
        (-23, 0.9, f),
    ];
    for (cycle, phase, ratio) in expect {
        let (k, e) = at(&st, cycle, phase);
        assert!(
            (k / kmin - ratio).abs() < 1e-12,
            "cycle {cycle} phase {phase}: {} vs {ratio}",
            k / kmin
        );
        assert_eq!(e, 0.0);
    }
}

#[test]
fn a_missing_tooth_is_the_limit_of_a_growing_crack() {
    // Reference: the missing tooth's table; a crack of severity 1 equals it bit for bit, and
    // a crack of severity s differs from it by (1 - s) k_min at most.
    let base = pair(25, 50);
    let missing = table(&with_fault(
        base.clone(),
        FaultGear::Gear,
        FaultKind::Missing,
        7,
        0.0,
    ));
    assert_eq!(missing.period_cycles(), 50);
    let kmin = base.mesh.mean_stiffness_n_m / base.mesh.contact_ratio;
    for sev in [0.9, 0.99, 1.0] {
        let crack = table(&with_fault(
            base.clone(),
            FaultGear::Gear,
            FaultKind::Crack,
            7,
            sev,
        ));
        let worst = missing
            .segments()
            .iter()
            .zip(crack.segments())
            .fold(0.0f64, |m, (a, b)| m.max((a.k_n_m - b.k_n_m).abs()));
        assert!(
            worst <= (1.0 - sev) * kmin * (1.0 + 1e-12),
            "severity {sev}: {worst}"
        );
        if sev == 1.0 {
            assert_eq!(worst, 0.0);
        }
    }
    // With CR 1.75 the missing tooth leaves a quarter cycle without contact: zero stiffness,
    // and the simulation crosses it (free flight) without trouble.
    assert_eq!(at(&missing, 6, 0.9).0, 0.0);
    let mut c = with_fault(base, FaultGear::Gear, FaultKind::Missing, 7, 0.0);
    c.load.input_torque_n_m = 150.0;
    let x = dte(&c, 0, 50_000);
    assert!(x.iter().all(|v| v.is_finite()));
}

#[test]
fn the_tooth_period_is_the_hunting_period_of_the_teeth_that_differ() {
    // Closed form: H = lcm(P1, P2), P_i = z_i when gear i has a tooth unlike the others.
    let cases = [
        (
            with_fault(pair(25, 50), FaultGear::Pinion, FaultKind::Crack, 1, 0.5),
            25,
        ),
        (
            with_fault(pair(25, 50), FaultGear::Gear, FaultKind::Crack, 1, 0.5),
            50,
        ),
        (
            {
                let mut c = pair(23, 57);
                c.teeth.pitch_grade_pinion = 6;
                c.teeth.pitch_grade_gear = 6;
                c
            },
            1311,
        ),
        (
            {
                let mut c = pair(23, 57);
                c.teeth.runout_pinion_m = 5e-6;
                c
            },
            23,
        ),
    ];
    for (c, h) in cases {
        assert_eq!(Teeth::of(&c).period, h);
        assert_eq!(table(&c).period_cycles(), h);
    }
}

#[test]
fn the_response_repeats_over_the_tooth_period_and_not_sooner() {
    // Reference: the steady periodic response itself. A mesh cycle of 100.4 steps makes the
    // tooth period a whole number of steps (25 cycles: 2510): after the transient (0.3 s,
    // some 350 decay times of the damped mesh mode) DTE(t + H T_m) = DTE(t) to 1e-9 of its
    // peak-to-peak, while five mesh cycles (502 steps) on, it differs by more than 1 %.
    let mut c = with_fault(pair(25, 50), FaultGear::Pinion, FaultKind::Crack, 3, 0.5);
    c.load.input_torque_n_m = 500.0;
    let x = dte_at(&c, 100.4, 30_000, 2 * 2510);
    let pp = peak_to_peak(&x);
    assert!(max_diff(&x[..2510], &x[2510..]) < 1e-9 * pp);
    assert!(max_diff(&x[..2510], &x[502..3012]) > 1e-2 * pp);
    // 23/57 with pitch errors on both gears (class 3, a few µm against 15 µm of mesh
    // deflection): 1311 cycles of 131101 / 1311 steps each.
    let mut c = pair(23, 57);
    c.load.input_torque_n_m = 500.0;
    c.teeth.pitch_grade_pinion = 3;
    c.teeth.pitch_grade_gear = 3;
    let h: usize = 131_101;
    let x = dte_at(&c, h as f64 / 1311.0, 30_000, 2 * h as u64);
    let pp = peak_to_peak(&x);
    assert!(max_diff(&x[..h], &x[h..]) < 1e-9 * pp);
    for cycles in [23.0, 57.0] {
        let sub = (cycles * h as f64 / 1311.0).round() as usize;
        assert!(
            max_diff(&x[..h], &x[sub..sub + h]) > 1e-2 * pp,
            "{cycles} cycles"
        );
    }
}

/// A spectrum of 40 tooth periods of a 25/50 pair (100 400 steps, 1.004 s) at 100.4 steps a
/// mesh cycle, rectangular window: bin 1000 is the mesh frequency, bin 40 the pinion's shaft,
/// bin 20 the gear's, and components periodic in the record do not leak.
fn spectrum_25_50(c: &Config) -> Vec<f64> {
    amplitude_spectrum(
        &dte_at(c, 100.4, 30_000, 100_400),
        1e-5,
        Window::Rectangular,
    )
    .amplitude
}

#[test]
fn a_faulty_tooth_gives_sidebands_of_its_own_shafts_orders_only() {
    // Closed-form frequencies (bins of 1 / 1.004 s): mesh 1000, pinion shaft 40, gear shaft
    // 20. A cracked pinion tooth gives lines at the mesh line +- k 40 and at k 40 (above 1e-3
    // of the mesh line) and none at the gear's odd orders, mesh +- 20, 20, 60 (below 1e-9 of
    // it); a cracked gear tooth gives those too.
    let faulty = |gear| {
        let mut c = with_fault(pair(25, 50), gear, FaultKind::Crack, 3, 0.5);
        c.load.input_torque_n_m = 500.0;
        spectrum_25_50(&c)
    };
    let s = faulty(FaultGear::Pinion);
    let mesh = s[1000];
    for k in 1..=3 {
        for bin in [1000 - 40 * k, 1000 + 40 * k, 40 * k] {
            assert!(s[bin] > 1e-3 * mesh, "pinion fault, bin {bin}: {}", s[bin]);
        }
    }
    for bin in [980, 1020, 20, 60] {
        assert!(s[bin] < 1e-9 * mesh, "pinion fault, bin {bin}: {}", s[bin]);
    }
    let s = faulty(FaultGear::Gear);
    let mesh = s[1000];
    for bin in [980, 1020, 20, 960] {
        assert!(s[bin] > 1e-3 * mesh, "gear fault, bin {bin}: {}", s[bin]);
    }
}

#[test]
fn pitch_errors_give_shaft_order_lines_and_runout_its_shaft_order_line() {
    // Pitch errors on the pinion only (class 3): lines at its shaft orders (bins 40, 80) and
    // sidebands of the mesh line (960, 1040), above 1e-3 of the mesh line, and none at the
    // gear's odd orders (20, 980), below 1e-9 of it.
    let mut c = pair(25, 50);
    c.load.input_torque_n_m = 500.0;
    c.teeth.pitch_grade_pinion = 3;
    let s = spectrum_25_50(&c);
    let mesh = s[1000];
    for bin in [40, 80, 960, 1040] {
        assert!(s[bin] > 1e-3 * mesh, "bin {bin}: {}", s[bin]);
    }
    for bin in [20, 980] {
        assert!(s[bin] < 1e-9 * mesh, "bin {bin}: {}", s[bin]);
    }
    // Runout of gear 2 (5 µm): far below the mesh resonance (about 2.7 kHz) the DTE follows
    // the error quasi-statically, so its line at the gear's shaft order is the eccentricity
    // to 1 % (closed form e_r; the dynamic amplification at 20 Hz is 1 + O((20 / 2700)^2)),
    // with no second order (below 1e-3 of it). In this torsional model the error adds to the
    // DTE rather than modulating the mesh (y = x - e(t) obeys the healthy equation, forced by
    // m_e e'' + c e'), so its sidebands of the mesh line stay below 1e-3 of that line (what
    // is left comes from the error's piecewise-constant cells); a real eccentric gear also
    // moves its centre distance, which is not modelled.
    let mut c = pair(25, 50);
    c.load.input_torque_n_m = 500.0;
    c.teeth.runout_gear_m = 5e-6;
    let s = spectrum_25_50(&c);
    assert!((s[20] / 5e-6 - 1.0).abs() < 0.01, "bin 20: {}", s[20]);
    assert!(s[40] < 1e-3 * s[20]);
    for bin in [980, 1020] {
        assert!(s[bin] < 1e-3 * s[1000], "bin {bin}: {}", s[bin]);
    }
}

/// The rectangular pair's spring force at absolute mesh phase `u` from the teeth directly
/// (independent of the table): pairs N = floor(u) and, while frac(u) < CR - 1, N - 1, each of
/// stiffness k0 / CR, touching at their teeth's position deviations plus the runout.
fn pair_force(c: &Config, teeth: &Teeth, u: f64, x: f64) -> (f64, bool) {
    let kmin = c.mesh.mean_stiffness_n_m / c.mesh.contact_ratio;
    let b = c.gear.backlash_m / 2.0;
    let (z1, z2) = (
        teeth.pinion.position_m.len() as i64,
        teeth.gear.position_m.len() as i64,
    );
    let n = u.floor() as i64;
    let mut pairs = vec![n];
    if u - u.floor() < c.mesh.contact_ratio - 1.0 {
        pairs.push(n - 1);
    }
    let mut f = 0.0;
    let mut touching = false;
    for p in pairs {
        let mut e = teeth.pinion.position_m[p.rem_euclid(z1) as usize]
            + teeth.gear.position_m[p.rem_euclid(z2) as usize];
        for (g, z) in [(&teeth.pinion, z1), (&teeth.gear, z2)] {
            e += g.runout.0 * (std::f64::consts::TAU * u / z as f64 + g.runout.1).sin();
        }
        let y = x - e;
        if y > b {
            f += kmin * (y - b);
            touching = true;
        } else if y < -b {
            f += kmin * (y + b);
            touching = true;
        }
    }
    (f, touching)
}

#[test]
fn each_pair_touches_at_its_own_error() {
    // Independent solver: classical RK4 at a tenth of the step on m_e x'' + c x' +
    // sum_p k_p beta(x - e_p) = F, the pairs and their errors taken from the teeth directly
    // (pitch errors of class 8 on both gears, 3 µm of pinion runout, under 150 N m: errors
    // larger than the mesh deflection, so that single pairs unload and the teeth rattle). At
    // a step of 1e-6 s (1004 a mesh cycle) RK5, by its cached maps of the parallel springs,
    // agrees with it to 1e-2 of the DTE's peak-to-peak over 0.05 s, as the healthy pair does
    // (3.7e-3, the errors 1.1e-3: both fixed-step integrators are first order across a
    // stiffness switch). The
    // damping ratio is 0.2: at the paper's 0.07 this rattling is so sensitive that any two
    // integrators part ways within the record (RK5 at h and h/2 stay within 0.2 % of each
    // other without runout, but a piecewise-constant and a continuous runout do not).
    for errors in [false, true] {
        let mut c = pair(25, 50);
        c.solver.step_s = 1e-6;
        c.mesh.damping_ratio = 0.2;
        if errors {
            c.teeth.pitch_grade_pinion = 8;
            c.teeth.pitch_grade_gear = 8;
            c.teeth.runout_pinion_m = 3e-6;
        }
        let teeth = Teeth::of(&c);
        let x_rk5 = dte_at(&c, 1004.0, 0, 50_000);
        let d = c.derived();
        let me = d.equivalent_mass_kg;
        let cdamp = d.damping_n_s_m;
        let sim = Simulation::new(&c).unwrap();
        let model = sim.model();
        let force = model.static_force(sim.inputs().input_torque_n_m, sim.inputs().load_torque_n_m);
        let fm = 1.0 / 1004e-6;
        // Damping acts always (Eq. 3 as printed, the default).
        let rhs = |t: f64, y: [f64; 2]| -> [f64; 2] {
            let (f, _) = pair_force(&c, &teeth, 0.3 + fm * t, y[0]);
            [y[1], (force - f - cdamp * y[1]) / me]
        };
        let mut y = [sim.state().dte_m, 0.0];
        let h = 1e-7;
        let mut x_rk4 = Vec::new();
        for i in 0..500_000 {
            let t = i as f64 * h;
            let k1 = rhs(t, y);
            let k2 = rhs(
                t + h / 2.0,
                [y[0] + h / 2.0 * k1[0], y[1] + h / 2.0 * k1[1]],
            );
            let k3 = rhs(
                t + h / 2.0,
                [y[0] + h / 2.0 * k2[0], y[1] + h / 2.0 * k2[1]],
            );
            let k4 = rhs(t + h, [y[0] + h * k3[0], y[1] + h * k3[1]]);
            for j in 0..2 {
                y[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
            if (i + 1) % 10 == 0 {
                x_rk4.push(y[0]);
            }
        }
        let pp = peak_to_peak(&x_rk5);
        let diff = max_diff(&x_rk5, &x_rk4);
        eprintln!("errors {errors}: {:.2e} of the peak-to-peak", diff / pp);
        assert!(diff < 1e-2 * pp, "errors {errors}: {diff} of {pp}");
    }
}

#[test]
fn a_late_pair_carries_nothing_until_the_mesh_deflects_to_it() {
    // Closed form: two pairs of stiffness k touching at e1 < e2 carry F at
    // x = b + e1 + F / k while F / k <= e2 - e1 (the late pair unloaded), else at
    // x = b + (e1 + e2 + F / k) / 2. The model's static DTE (from its springs) and its spring
    // force at that DTE are checked on every double-contact interval of a tooth period, to
    // 1e-12 relative.
    let mut c = pair(25, 50);
    c.teeth.pitch_grade_pinion = 7;
    c.teeth.pitch_grade_gear = 7;
    let model = Model::new(&c).unwrap();
    let teeth = Teeth::of(&c);
    let st = model.stiffness();
    let kmin = c.mesh.mean_stiffness_n_m / c.mesh.contact_ratio;
    let b = model.half_backlash_m();
    let mut unloaded = 0;
    for force in [100.0, 2000.0, 20_000.0] {
        for cycle in 0..50i64 {
            let u = cycle as f64 + 0.3; // two pairs in contact
            let e = |n: i64| {
                teeth.pinion.position_m[n.rem_euclid(25) as usize]
                    + teeth.gear.position_m[n.rem_euclid(50) as usize]
            };
            let (e1, e2) = {
                let (a, b) = (e(cycle), e(cycle - 1));
                (a.min(b), a.max(b))
            };
            let expect = if force / kmin <= e2 - e1 {
                unloaded += 1;
                b + e1 + force / kmin
            } else {
                b + 0.5 * (e1 + e2 + force / kmin)
            };
            let mut hint = 0;
            st.locate(cycle, 0.3, &mut hint);
            let x = model.static_dte_at(hint, force);
            assert!(
                (x - expect).abs() < 1e-12 * expect.abs(),
                "cycle {cycle}, F {force}: {x} vs {expect}"
            );
            let (f, touching) = pair_force(&c, &teeth, u, x);
            assert!(touching && (f - force).abs() < 1e-9 * force);
            assert!((model.mesh_force_at(hint, x, 0.0) - force).abs() < 1e-9 * force);
        }
    }
    assert!(
        unloaded > 0,
        "no interval with an unloaded pair: the check would not bite"
    );
}

#[test]
fn drawn_pitch_deviations_close_and_stay_within_their_class() {
    // ISO 1328-1: single pitch deviations within f_pT, their positions' spread within F_pT,
    // and they sum to zero (the pitches close the circle); the same seed, the same teeth.
    let (d, mn) = (0.15, 3e-3);
    for grade in [1, 5, 8, 11] {
        let (f_pt, f_p) = iso1328_pitch_tolerances_m(grade, d, mn);
        let v = draw_pitch_deviations_m(50, grade, d, mn, 7, 0);
        assert!(v.iter().all(|x| x.abs() <= f_pt * (1.0 + 1e-12)));
        assert!(v.iter().sum::<f64>().abs() < 1e-12 * f_pt * 50.0);
        let mut at = 0.0;
        let (mut lo, mut hi) = (0.0f64, 0.0f64);
        for x in &v {
            at += x;
            lo = lo.min(at);
            hi = hi.max(at);
        }
        assert!(hi - lo <= f_p * (1.0 + 1e-12));
        assert_eq!(v, draw_pitch_deviations_m(50, grade, d, mn, 7, 0));
        assert_ne!(v, draw_pitch_deviations_m(50, grade, d, mn, 8, 0));
    }
    // Class 5 at d = 150 mm, m_n = 3 mm: f_pT = 0.15 + 1.2 + 5 = 6.35 µm.
    let (f_pt, _) = iso1328_pitch_tolerances_m(5, d, mn);
    assert!((f_pt - 6.35e-6).abs() < 1e-15);
}

#[test]
fn bad_teeth_are_refused_naming_the_field_and_its_range() {
    let c = with_fault(pair(25, 50), FaultGear::Pinion, FaultKind::Crack, 26, 0.5);
    let e = refused(&c);
    assert_eq!(e.field(), Some("fault.tooth"));
    assert!(e.to_string().contains("[1, 25]"), "{e}");
    // The gear has 50: tooth 26 is fine there.
    assert!(Model::new(&with_fault(
        pair(25, 50),
        FaultGear::Gear,
        FaultKind::Crack,
        26,
        0.5
    ))
    .is_ok());
    let mut c = with_fault(pair(25, 50), FaultGear::Pinion, FaultKind::Spall, 2, 0.5);
    c.fault.path_start = 0.7;
    c.fault.path_end = 0.7;
    assert_eq!(refused(&c).field(), Some("fault.path_end"));
    let mut c = with_fault(pair(25, 50), FaultGear::Pinion, FaultKind::Crack, 2, 0.5);
    c.solver.method = gearphase::params::Method::Exact;
    let e = refused(&c);
    assert_eq!(e.field(), Some("solver.method"));
    assert!(e.to_string().contains("fault.gear"), "{e}");
    let mut c = Config::default();
    assert_eq!(
        c.set("fault.severity", &gearphase::schema::Value::Real(1.5))
            .unwrap_err()
            .field(),
        Some("fault.severity")
    );
    assert!(c
        .set(
            "fault.kind",
            &gearphase::schema::Value::Choice("dented".into())
        )
        .is_err());
    let toml =
        "[fault]\ngear = \"pinion\"\nkind = \"crack\"\ntooth = 2\nseverity = 0.3\nonset = 1\n";
    assert!(gearphase::params::Config::from_toml_str(toml, "<test>").is_err());
    // A coupling whose train has identical teeth refuses a faulty pair, naming the mode.
    let faulty = with_fault(pair(25, 50), FaultGear::Pinion, FaultKind::Crack, 2, 0.5);
    let coupling = gearphase::train::coupling::Coupling {
        mode: gearphase::train::coupling::CouplingMode::Flange,
        ..Default::default()
    };
    assert_eq!(
        coupling.stage(&faulty).unwrap_err().field(),
        Some("coupling.mode")
    );
}

#[test]
fn the_shipped_fault_example_is_valid() {
    // examples/faults/cracked-pinion.toml: the paper's 50/50 pair, a cracked pinion tooth and
    // pitch errors on both gears repeat every 50 mesh cycles.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/faults/cracked-pinion.toml"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let c = Config::from_toml_str(&text, path).unwrap();
    assert_eq!(table(&c).period_cycles(), 50);
    assert_eq!(c.fault.gear, FaultGear::Pinion);
}

#[test]
fn a_fault_appears_at_its_onset() {
    // Reference: the healthy pair before the onset (bit for bit, the same table and cache),
    // and after it the faulty pair continued from the same state (to 1e-9 of the DTE's
    // peak-to-peak: the two caches build their maps in another order, a cached step being the
    // six-stage step to round-off).
    let mut healthy = pair(25, 50);
    healthy.load.input_torque_n_m = 500.0;
    let mut late = with_fault(healthy.clone(), FaultGear::Pinion, FaultKind::Crack, 3, 0.5);
    late.fault.onset_s = 0.05;
    let mut faulty = late.clone();
    faulty.fault.onset_s = 0.0;
    let w = std::f64::consts::TAU * 1000.0 / 25.0;
    let run = |c: &Config, n: u64| {
        let mut sim = Simulation::new(c).unwrap();
        sim.set_speed_rad_s(w).unwrap();
        let mut x = Vec::new();
        sim.sample_steps(n, |v, _| x.push(v)).unwrap();
        (x, sim)
    };
    let (x_late, _) = run(&late, 10_000);
    let (x_healthy, _) = run(&healthy, 10_000);
    assert!(x_late[..4999]
        .iter()
        .zip(&x_healthy)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    let pp = peak_to_peak(&x_healthy);
    assert!(max_diff(&x_late[5001..], &x_healthy[5001..]) > 1e-2 * pp);
    let (_, mut late_sim) = run(&late, 6000);
    let mut from = Simulation::new(&faulty).unwrap();
    from.set_speed_rad_s(w).unwrap();
    from.set_state(*late_sim.state()).unwrap();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    late_sim.sample_steps(4000, |v, _| a.push(v)).unwrap();
    from.sample_steps(4000, |v, _| b.push(v)).unwrap();
    assert!(max_diff(&a, &b) < 1e-9 * pp, "{}", max_diff(&a, &b));
    // A fault that would appear after the run is refused, naming the field.
    let mut never = late.clone();
    never.fault.onset_s = 100.0;
    let e = gearphase::trace::trace(&never, 1200.0, &gearphase::trace::Approach::Direct, 1000)
        .unwrap_err();
    assert!(e.to_string().contains("fault.onset_s"), "{e}");
}

#[test]
fn a_pair_that_comes_and_goes_where_the_healthy_stiffness_is_flat_still_counts() {
    // The phasing gear of contact ratio 1.5 has a constant healthy stiffness k0 (one segment a
    // cycle), yet its pairs enter and leave every half cycle. Closed form with pinion tooth 3
    // (pair 2) missing, each half-width pair k0 / 3: cycle 2 has k0 / 3 throughout, cycle 3
    // and the second half of cycle 1 have 2 k0 / 3, cycle 5 k0; for the exact sawtooth to
    // 1e-12 and for the paper's 30-term s(t), away from its ringing at the cycle starts, to
    // 1e-9 (relative).
    for terms in [0, 30] {
        let mut c = with_fault(pair(25, 50), FaultGear::Pinion, FaultKind::Missing, 3, 0.0);
        c.mesh.gear = gearphase::params::GearKind::Phasing;
        c.mesh.contact_ratio = 1.5;
        c.mesh.fourier_terms = terms;
        let st = table(&c);
        let k0 = c.mesh.mean_stiffness_n_m;
        let tol = if terms == 0 { 1e-12 } else { 1e-9 };
        for (cycle, phase, share) in [
            (2, 0.25, 1.0 / 3.0),
            (2, 0.75, 1.0 / 3.0),
            (3, 0.25, 2.0 / 3.0),
            (1, 0.75, 2.0 / 3.0),
            (5, 0.3, 1.0),
        ] {
            let k = at(&st, cycle, phase).0;
            assert!(
                (k / k0 - share).abs() < tol,
                "L {terms}, cycle {cycle} phase {phase}: {}",
                k / k0
            );
        }
    }
}

#[test]
fn contact_is_the_pairs_and_studies_over_one_cycle_refuse_teeth_that_differ() {
    // A gear turning 0.3 mm off centre under 500 N m stays in drive contact while its DTE
    // swings by +-0.3 mm, more than the half backlash: the sweep counts no back-side or
    // separated samples.
    let mut c = pair(25, 50);
    c.load.input_torque_n_m = 500.0;
    c.teeth.runout_gear_m = 0.3e-3;
    c.sweep.discard = 20_000;
    c.sweep.average = 20_000;
    let grid = gearphase::sweep::SpeedGrid::from_points(vec![1000.0]).unwrap();
    let p = &gearphase::sweep::sweep(&c, &grid, gearphase::sweep::Direction::Up).unwrap()[0];
    assert_eq!((p.separated_fraction, p.back_side_fraction), (0.0, 0.0));
    assert!(p.dte_rms_ac_m > 0.1e-3, "{}", p.dte_rms_ac_m);
    // Stability charts and periodic orbits take one mesh cycle of identical teeth.
    let e = gearphase::periodic::linear_multipliers(&c, 3000.0).unwrap_err();
    assert_eq!(e.field(), Some("teeth.runout_gear_m"));
    let e = gearphase::periodic::Shooter::new(&c).err().unwrap();
    assert_eq!(e.field(), Some("teeth.runout_gear_m"));
    // Without load, the start is at rest: no pair pressed, even with pitch errors wider than
    // the backlash.
    let mut c = pair(25, 50);
    c.gear.backlash_m = 2e-6;
    c.load.input_torque_n_m = 0.0;
    c.teeth.pitch_grade_pinion = 9;
    let sim = Simulation::new(&c).unwrap();
    assert_eq!(sim.outputs().mesh_force_n, 0.0);
    // A relief of no extent modifies nothing: the paper's table.
    let mut c = pair(25, 50);
    c.teeth.tip_relief_pinion_m = 20e-6;
    c.teeth.tip_relief_extent_pinion = 0.0;
    assert!(table(&c).springs().is_none());
}
