//! The loaded static transmission error and profile modifications (`gearphase::ste`,
//! `docs/MODEL.md`, "Every tooth its own"): each check names its reference and tolerance.

use gearphase::Config;

mod support;
use support::{pair, refused};

/// The paper's pair with linear tip relief on both gears designed for pinion torque
/// `design_n_m`: amount the single pair's deflection there, F_d / k_min (k_min = k0 / CR the
/// pair stiffness), over the double-contact share (CR - 1) / CR of the path from each tip.
fn relieved(design_n_m: f64) -> Config {
    let mut c = Config::default();
    c.mesh.fourier_terms = 0;
    let kmin = c.mesh.mean_stiffness_n_m / c.mesh.contact_ratio;
    let relief = design_n_m / c.gear.base_radius_pinion_m / kmin;
    let extent = (c.mesh.contact_ratio - 1.0) / c.mesh.contact_ratio;
    c.teeth.tip_relief_pinion_m = relief;
    c.teeth.tip_relief_gear_m = relief;
    c.teeth.tip_relief_extent_pinion = extent;
    c.teeth.tip_relief_extent_gear = extent;
    c
}

#[test]
fn the_healthy_static_transmission_error_is_the_closed_form() {
    // Rectangular stiffness, exact sawtooth: F / (2 k_min) over the double-contact share of
    // the cycle, F / k_min over the rest, so a peak-to-peak of F / (2 k_min); 1e-12 relative.
    let c = pair(50, 50);
    let kmin = c.mesh.mean_stiffness_n_m / c.mesh.contact_ratio;
    let curves = gearphase::ste::static_transmission_error(&c, &[100.0, 300.0]).unwrap();
    for curve in &curves {
        let f = curve.torque_n_m / c.gear.base_radius_pinion_m;
        assert!((curve.force_n - f).abs() < 1e-9 * f);
        assert!((curve.peak_to_peak_m - f / (2.0 * kmin)).abs() < 1e-12 * f / kmin);
        for (i, x) in curve.ste_m.iter().enumerate() {
            let mid = 0.5 * (curve.phase_cycles[i] + curve.phase_end_cycles[i]);
            let expect = if mid < 0.75 {
                f / (2.0 * kmin)
            } else {
                f / kmin
            };
            assert!(
                (x - expect).abs() < 1e-12 * expect,
                "{mid}: {x} vs {expect}"
            );
        }
    }
}

#[test]
fn tip_relief_designed_for_a_load_flattens_the_ste_there() {
    // The Harris map (Harris 1958; closed form for the rectangular pair): with both tips
    // relieved linearly by the single pair's deflection at the design load over the
    // double-contact zone, the two pairs' errors sum to the relief at every position, so at
    // the design load the STE is F / k_min everywhere (peak-to-peak below 1e-9 of it); away
    // from it the curve is |F - F_d| / (2 k_min) from flat once both pairs carry load. The map
    // falls to its minimum at the design load and rises after it.
    let design = 300.0;
    let c = relieved(design);
    let kmin = c.mesh.mean_stiffness_n_m / c.mesh.contact_ratio;
    let loads: Vec<f64> = (2..=20).map(|i| 25.0 * i as f64).collect();
    let curves = gearphase::ste::static_transmission_error(&c, &loads).unwrap();
    let pp: Vec<f64> = curves.iter().map(|c| c.peak_to_peak_m).collect();
    let at = loads.iter().position(|&t| t == design).unwrap();
    let fd = design / c.gear.base_radius_pinion_m;
    assert!(pp[at] < 1e-9 * fd / kmin, "{}", pp[at]);
    for i in 1..pp.len() {
        if i <= at {
            assert!(pp[i] < pp[i - 1], "not falling at {} N m", loads[i]);
        } else {
            assert!(pp[i] > pp[i - 1], "not rising at {} N m", loads[i]);
        }
    }
    for (t, curve) in loads.iter().zip(&curves).filter(|(&t, _)| t > design) {
        let f = t / c.gear.base_radius_pinion_m;
        let expect = (f - fd) / (2.0 * kmin);
        assert!(
            (curve.peak_to_peak_m - expect).abs() < 1e-9 * f / kmin,
            "{t} N m"
        );
    }
    // The same relief without load on one flank: the unrelieved pair alone at light load.
    let light = &curves[0];
    assert!(light.peak_to_peak_m > 0.5 * (fd - 50.0 / c.gear.base_radius_pinion_m) / (2.0 * kmin));
}

#[test]
fn tip_relief_lowers_the_response_near_the_primary_resonance_at_its_load() {
    // Measured (reference: the same pair without relief): sweeping up through the primary
    // resonance (about 2717 Hz of mesh frequency, 3260 rpm for 50 teeth) at the design load
    // 300 N m, relief designed for that load takes the largest AC RMS DTE down to under half.
    let mut grid_cfg = relieved(300.0);
    grid_cfg.load.input_torque_n_m = 300.0;
    grid_cfg.sweep.discard = 20_000;
    grid_cfg.sweep.average = 5_000;
    let mut plain = grid_cfg.clone();
    plain.teeth = Default::default();
    let grid = gearphase::sweep::SpeedGrid::range(2800.0, 3800.0, 50.0).unwrap();
    let peak = |c: &Config| {
        gearphase::sweep::sweep(c, &grid, gearphase::sweep::Direction::Up)
            .unwrap()
            .iter()
            .map(|p| p.dte_rms_ac_m)
            .fold(0.0, f64::max)
    };
    let (with, without) = (peak(&grid_cfg), peak(&plain));
    eprintln!("peak AC RMS DTE: relieved {with:.4e} m, plain {without:.4e} m");
    assert!(with < 0.5 * without, "{with} vs {without}");
}

#[test]
fn bad_relief_is_refused_naming_the_field() {
    let mut c = Config::default();
    c.teeth.tip_relief_pinion_m = 0.2e-3; // 6.7 % of the 3 mm module
    let e = refused(&c);
    assert_eq!(e.field(), Some("teeth.tip_relief_pinion_m"));
    assert!(e.to_string().contains("5 %"), "{e}");
    let mut c = Config::default();
    c.teeth.tip_relief_gear_m = 20e-6;
    c.teeth.root_relief_gear_m = 10e-6;
    c.teeth.tip_relief_extent_gear = 0.7;
    c.teeth.root_relief_extent_gear = 0.5;
    assert_eq!(refused(&c).field(), Some("teeth.root_relief_extent_gear"));
    let mut c = relieved(300.0);
    c.solver.method = gearphase::params::Method::Exact;
    let e = refused(&c);
    assert_eq!(e.field(), Some("solver.method"));
    assert!(e.to_string().contains("teeth.tip_relief_pinion_m"), "{e}");
    for bad in [vec![], vec![-1.0], vec![f64::NAN], vec![0.0]] {
        let e = gearphase::ste::static_transmission_error(&Config::default(), &bad).unwrap_err();
        assert_eq!(e.field(), Some("--torque"));
    }
}

#[test]
fn lead_crowning_lifts_the_ste_by_its_mean_over_the_face_and_refuses_the_rectangle() {
    // Closed form (tooth-contact spur pair, the face in n = 16 equal slices, slice s at
    // w_s = (s + 1/2) / n crowned by C (2 w_s - 1)^2): under a load that presses every slice,
    // each slice carries 1/n of the stiffness, so the STE is the uncrowned one plus the mean
    // crown C (1/3 - 1/(3 n^2)), on average over the cycle to 1e-9 relative; under a
    // vanishing load only the two middle slices touch, at C / n^2 (to 1e-3 of it).
    let mut c = Config::default();
    c.mesh.stiffness_model = gearphase::params::StiffnessModel::ToothContact;
    c.mesh.helix_slices = 16;
    let plain = gearphase::ste::static_transmission_error(&c, &[500.0]).unwrap();
    let crown = 5e-6;
    c.teeth.crowning_pinion_m = crown;
    let n = 16.0;
    let crowned = gearphase::ste::static_transmission_error(&c, &[500.0, 1e-6]).unwrap();
    let shift = crown * (1.0 / 3.0 - 1.0 / (3.0 * n * n));
    assert!(
        (crowned[0].mean_m - plain[0].mean_m - shift).abs() < 1e-9 * plain[0].mean_m,
        "{} vs {shift}",
        crowned[0].mean_m - plain[0].mean_m
    );
    let light = crowned[1]
        .ste_m
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert!((light / (crown / (n * n)) - 1.0).abs() < 1e-3, "{light}");
    // The rectangular models have no face to crown.
    let mut c = Config::default();
    c.teeth.crowning_gear_m = 5e-6;
    assert_eq!(refused(&c).field(), Some("teeth.crowning_gear_m"));
}
