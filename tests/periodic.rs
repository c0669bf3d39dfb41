//! Periodic orbits, Floquet multipliers, continuation and the stability chart, checked against
//! closed forms (Meissner's rectangular Mathieu equation, the constant-stiffness oscillator) and
//! against up/down sweeps of the paper's reference case.

use gearphase::params::{Derived, GearKind};
use gearphase::periodic::{
    continue_branch, linear_multipliers, switch_at_period_doubling, BifurcationKind, Branch,
    ContinuationOptions, Shooter,
};
use gearphase::sweep::{sweep, Direction, SpeedGrid};
use gearphase::{Config, Model};

fn radius(mu: [(f64, f64); 2]) -> f64 {
    mu.iter().map(|&(re, im)| re.hypot(im)).fold(0.0, f64::max)
}

/// Reference: Meissner's equation x'' + w(t)^2 x = 0 with w = w1 for t1 and w2 for t2 per
/// period has the monodromy trace 2 cos(a) cos(b) - (w1/w2 + w2/w1) sin(a) sin(b), a = w1 t1,
/// b = w2 t2; the multipliers solve mu^2 - tr mu + 1 = 0, unstable iff |tr| > 2. The chart's
/// product of segment propagators (normal gear, exact sawtooth: two stiffness levels, zeta = 0)
/// must give the same spectral radius at every speed, to 1e-9.
#[test]
fn stability_chart_reproduces_meissner() {
    let mut cfg = Config::default();
    cfg.mesh.damping_ratio = 0.0;
    cfg.mesh.fourier_terms = 0;
    for cr in [1.2, 1.45, 1.75] {
        cfg.mesh.contact_ratio = cr;
        let model = Model::new(&cfg).unwrap();
        let segs = model.stiffness().segments();
        let levels: Vec<f64> = segs.iter().map(|s| s.k_n_m).collect();
        let (k_hi, k_lo) = (
            levels.iter().copied().fold(0.0, f64::max),
            levels.iter().copied().fold(f64::INFINITY, f64::min),
        );
        let hi_frac: f64 = segs
            .iter()
            .filter(|s| s.k_n_m == k_hi)
            .map(|s| s.end - s.start)
            .sum();
        // Double contact lasts CR - 1 of the mesh cycle.
        assert!((hi_frac - (cr - 1.0)).abs() < 1e-9, "cr {cr}: {hi_frac}");
        let me = Derived::of(&cfg).equivalent_mass_kg;
        let (w1, w2) = ((k_hi / me).sqrt(), (k_lo / me).sqrt());
        let mut unstable = 0;
        for i in 0..3000 {
            let rpm = 500.0 + 10.0 * i as f64;
            let t = 60.0 / (rpm * 50.0);
            let (a, b) = (w1 * hi_frac * t, w2 * (1.0 - hi_frac) * t);
            let tr = 2.0 * a.cos() * b.cos() - (w1 / w2 + w2 / w1) * a.sin() * b.sin();
            let want = if tr.abs() > 2.0 {
                0.5 * tr.abs() + (0.25 * tr * tr - 1.0).sqrt()
            } else {
                1.0
            };
            let got = radius(linear_multipliers(&cfg, rpm).unwrap());
            assert!(
                (got - want).abs() < 1e-9 * want.max(1.0),
                "cr {cr}, {rpm} rpm: {got} vs {want}"
            );
            unstable += usize::from(tr.abs() > 2.0 + 1e-9);
        }
        assert!(unstable > 10, "cr {cr}: no tongue crossed");
    }
}

/// The phasing gear's stiffness varies at twice the mesh frequency, so the tongue at
/// f_m = 2 f_n (the first, widest one of the normal gear) is gone: at its centre the normal gear
/// is unstable and the phasing gear stable (paper defaults, zeta = 0.07, CR 1.4).
#[test]
fn phasing_removes_the_first_tongue() {
    let mut cfg = Config::default();
    cfg.mesh.contact_ratio = 1.4;
    let d = Derived::of(&cfg);
    let rpm = d.parametric_resonance_rpm;
    assert!(radius(linear_multipliers(&cfg, rpm).unwrap()) > 1.0);
    cfg.mesh.gear = GearKind::Phasing;
    assert!(radius(linear_multipliers(&cfg, rpm).unwrap()) < 1.0);
}

/// Reference: with constant mesh stiffness (the phasing gear at CR 1.5, where Eq. 1's two
/// halves interleave exactly) the steady state is the static equilibrium x = b + F/k and the
/// multipliers are exp((-alpha +- i w_d) T) of the damped oscillator over one mesh period.
/// Shooting must find both: x0 to 1e-12 relative, p2p below 1e-15 m, multipliers to 1e-7.
#[test]
fn constant_stiffness_orbit_is_the_closed_form() {
    let mut cfg = Config::default();
    cfg.mesh.gear = GearKind::Phasing;
    cfg.mesh.contact_ratio = 1.5;
    cfg.mesh.fourier_terms = 0;
    let model = Model::new(&cfg).unwrap();
    let (lo, hi) = (model.stiffness().min(), model.stiffness().max());
    assert!(
        (hi - lo) < 1e-9 * hi,
        "stiffness not constant: {lo} .. {hi}"
    );
    let d = Derived::of(&cfg);
    let branch = continue_branch(
        &cfg,
        &ContinuationOptions {
            rpm_from: 1000.0,
            rpm_to: 3000.0,
            ..Default::default()
        },
    )
    .unwrap();
    let me = d.equivalent_mass_kg;
    let alpha = d.damping_n_s_m / (2.0 * me);
    let wd = (hi / me - alpha * alpha).sqrt();
    for o in branch.points.iter().step_by(7) {
        let x_static = d.half_backlash_m + d.static_force_n / hi;
        assert!((o.x0_m - x_static).abs() < 1e-12 * x_static, "{o:?}");
        assert!(o.p2p_m < 1e-15, "{o:?}");
        let t = 60.0 / (o.rpm * 50.0);
        let (mre, mim) = (
            (-alpha * t).exp() * (wd * t).cos(),
            (-alpha * t).exp() * (wd * t).sin(),
        );
        let mut got = o.multipliers;
        got.sort_by(|a, b| b.1.total_cmp(&a.1));
        let want = if mim.abs() > 1e-6 {
            [(mre, mim.abs()), (mre, -mim.abs())]
        } else {
            got
        };
        for (g, w) in got.iter().zip(want) {
            assert!(
                (g.0 - w.0).abs() < 1e-7 && (g.1 - w.1).abs() < 1e-7,
                "{} rpm: {got:?} vs {want:?}",
                o.rpm
            );
        }
        assert!(o.stable());
    }
    assert!(branch.bifurcations.is_empty());
}

fn reference_branch() -> (Config, Branch) {
    let cfg = Config::default();
    let b = continue_branch(&cfg, &ContinuationOptions::default()).unwrap();
    (cfg, b)
}

/// The speed at which a sweep leaves its branch: the first point whose peak-to-peak DTE differs
/// from the previous one by more than a factor 1.5.
fn jump(points: &[gearphase::PointResult]) -> Option<(f64, f64)> {
    points.windows(2).find_map(|w| {
        let r = w[1].dte_p2p_m / w[0].dte_p2p_m;
        (!(1.0 / 1.5..=1.5).contains(&r)).then_some((w[0].rpm, w[1].rpm))
    })
}

/// The folds of the primary resonance bracket the jumps of up/down sweeps (normal gear, paper
/// defaults): the up sweep leaves the lower branch at the upper fold, the down sweep leaves the
/// upper branch at the lower fold. Sweeps refined to 5 rpm place each jump within one step of
/// its fold (plus 5 rpm for the slow drift near a fold within the 1 s dwell).
#[test]
fn folds_bracket_the_sweep_jumps() {
    let (mut cfg, b) = reference_branch();
    // The shooting uses the exact solver; so do these sweeps (RK5 at 1e-5 s moves the folds by
    // its discretisation error, a few rpm).
    cfg.solver.method = gearphase::params::Method::Exact;
    let folds: Vec<f64> = b
        .bifurcations
        .iter()
        .filter(|f| f.kind == BifurcationKind::Fold)
        .map(|f| f.rpm)
        .collect();
    let near = |r: f64| {
        folds
            .iter()
            .copied()
            .min_by(|a, b| (a - r).abs().total_cmp(&(b - r).abs()))
            .unwrap()
    };
    let up_fold = near(2700.0);
    let down_fold = near(1500.0);
    assert!(
        (2600.0..2750.0).contains(&up_fold) && (1400.0..1600.0).contains(&down_fold),
        "{folds:?}"
    );

    // From 1450 rpm, below the upper branch, up: the sweep rides the lower branch to its fold.
    let up = sweep(
        &cfg,
        &"1450:2800:5".parse::<SpeedGrid>().unwrap(),
        Direction::Up,
    )
    .unwrap();
    let (last_low, first_high) = jump(&up).expect("the up sweep jumps");
    eprintln!("up: fold {up_fold:.2} rpm, sweep jumps between {last_low} and {first_high}");
    assert!(
        last_low <= up_fold + 5.0 && first_high >= up_fold && first_high <= up_fold + 10.0,
        "up jump {last_low}..{first_high} vs fold {up_fold}"
    );

    // From 3500 rpm, where the upper branch is the only stable orbit, down.
    let down = sweep(
        &cfg,
        &"1400:3500:5".parse::<SpeedGrid>().unwrap(),
        Direction::Down,
    )
    .unwrap();
    let (last_high, first_low) = jump(&down).expect("the down sweep jumps");
    eprintln!("down: fold {down_fold:.2} rpm, sweep jumps between {last_high} and {first_low}");
    assert!(
        last_high >= down_fold - 5.0 && first_low <= down_fold && first_low >= down_fold - 10.0,
        "down jump {last_high}..{first_low} vs fold {down_fold}"
    );
}

/// Branch switching at the period doubling near f_m = 2 f_n reaches the order-1/2 branch the
/// paper's down sweep rides; its fold is where that sweep drops off it (between 3700 and 3750
/// rpm on the 50 rpm grid, README figure), and its orbits are stable where the sweep follows it.
#[test]
fn period_two_branch_from_the_period_doubling() {
    let (cfg, b) = reference_branch();
    let pd = b
        .bifurcations
        .iter()
        .find(|f| f.kind == BifurcationKind::PeriodDoubling && f.rpm > 5000.0)
        .expect("a period doubling near the parametric resonance");
    let opts = ContinuationOptions::default();
    let b2 = switch_at_period_doubling(&cfg, &b, pd, &opts)
        .unwrap()
        .expect("period-two branch");
    assert!(b2.points.iter().all(|p| p.period == 2));
    let fold = b2
        .bifurcations
        .iter()
        .filter(|f| f.kind == BifurcationKind::Fold)
        .map(|f| f.rpm)
        .fold(f64::INFINITY, f64::min);
    assert!(
        (3600.0..3750.0).contains(&fold),
        "period-two fold at {fold}"
    );
    // At 5000 rpm the stable period-two orbit carries the down sweep's amplitude.
    let down = sweep(
        &cfg,
        &"4900:6500:100".parse::<SpeedGrid>().unwrap(),
        Direction::Down,
    )
    .unwrap();
    let at = down.iter().find(|p| p.rpm == 5000.0).unwrap();
    let orbit = b2
        .points
        .iter()
        .filter(|p| p.stable())
        .min_by(|a, b| (a.rpm - 5000.0).abs().total_cmp(&(b.rpm - 5000.0).abs()))
        .unwrap();
    assert!((orbit.rpm - 5000.0).abs() < 30.0);
    assert!(
        (orbit.p2p_m / at.dte_p2p_m - 1.0).abs() < 0.05,
        "{} vs {}",
        orbit.p2p_m,
        at.dte_p2p_m
    );
}

/// A converged orbit is a fixed point of the exact one-period map, and a stable one attracts: a
/// long simulation from rest at a speed with a unique stable orbit ends on it.
#[test]
fn orbit_is_a_fixed_point_and_attracts() {
    let cfg = Config::default();
    let mut sh = Shooter::new(&cfg).unwrap();
    let rpm = 4000.0;
    let guess = [0.0, 0.0];
    let y = sh.solve_at(rpm, 1, guess).unwrap().expect("converges");
    let p = sh.map(y, rpm, 1).unwrap();
    assert!((p[0] - y[0]).abs() < 1e-9 && (p[1] - y[1]).abs() < 1e-9);
    let settled = sh.settle(rpm, 3000).unwrap();
    assert!(
        (settled[0] - y[0]).abs() < 1e-6 && (settled[1] - y[1]).abs() < 1e-6,
        "{settled:?} vs {y:?}"
    );
    assert!(sh.orbit(rpm, 1, y).unwrap().stable());
}

/// Reference: with CR1 = 1 and CR2 = 2 each half-width sub-pair has constant stiffness (one
/// pair and two pairs always in contact), so their sum is constant and no orbit vibrates; at
/// 1.5 + 1.5 with half a pitch of offset (Eq. 1's interleaving) the same. Elsewhere it does.
/// (Exact sawtooth: the L = 30 Fourier series rings at the switches and breaks the constancy.)
#[test]
fn design_map_is_zero_where_the_stiffness_is_constant() {
    let mut cfg = Config::default();
    cfg.mesh.fourier_terms = 0;
    let cells = gearphase::periodic::design_map(
        &cfg,
        &[0.0, 0.25, 0.5],
        &[1.0, 1.3, 1.5],
        3.0,
        (1000.0, 3000.0),
    )
    .unwrap();
    let at = |cr1: f64, off: f64| {
        cells
            .iter()
            .find(|c| c.cr1 == cr1 && c.offset == off)
            .unwrap()
    };
    for off in [0.0, 0.25, 0.5] {
        assert!(at(1.0, off).peak_p2p_m < 1e-12, "{:?}", at(1.0, off));
    }
    assert!(at(1.5, 0.5).peak_p2p_m < 1e-12, "{:?}", at(1.5, 0.5));
    assert!(at(1.5, 0.0).peak_p2p_m > 1e-6, "{:?}", at(1.5, 0.0));
    assert!(at(1.3, 0.25).peak_p2p_m > 1e-7, "{:?}", at(1.3, 0.25));
}
