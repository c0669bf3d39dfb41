//! The two-stage gearbox (`examples/trains/gearbox.toml`) as two GearPair instances in the
//! flange coupling, chained by plain connections ([`Chain`]), against the core's monolithic train of the
//! same bodies, shafts and meshes (the reference; same RK5 and step). The chain differs from
//! the train only by the coupling's delay of one communication step.

use gearphase::params::rpm_to_rad_s;
use gearphase::train::coupling::chain_stages;
use gearphase::train::{TrainConfig, TrainSim};
use gearphase_fmu::chain::Chain;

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
    let mut chain = Chain::new(&stages, w, h).unwrap();
    let mut mono = TrainSim::new(&train).unwrap();
    mono.set_speed_rad_s(w).unwrap();
    let n = (h / train.solver.step_s).round() as u64;
    let (mut a, mut b) = ([vec![], vec![]], [vec![], vec![]]);
    for k in 0..settle + record {
        chain.step().unwrap();
        mono.advance_steps(n).unwrap();
        if k >= settle {
            for g in 0..2 {
                a[g].push(chain.get(g, "dte").unwrap());
                b[g].push(mono.dte_m(g));
            }
        }
    }
    (a, b)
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

/// Up-sweeps through stage 1's primary resonance (9000 to 10500 rpm in 250 rpm steps, the
/// train file's discard and average per speed): the chain's jump in stage 1's DTE AC RMS (the
/// largest rise between neighbouring speeds) lies within one speed step of the monolithic
/// sweep's (`gearphase::train::sweep::sweep`, the reference), and the upper branch agrees
/// within 3 % from the jump on. The chain's head changes speed alone (its input flange jumps,
/// the bodies follow through the shaft) where the train's sweep moves every body at once.
/// Measured: both jump at 9500 -> 9750 rpm; 2.8 % apart at 9750 rpm, at most 0.6 % above.
/// (Started at 8000 rpm, the chain jumps one step earlier than the train: the speed steps'
/// transients differ, and near a fold that decides the branch.)
#[test]
fn chained_sweep_jumps_where_the_train_does() {
    use gearphase::sweep::{Direction, SpeedGrid};
    let train = gearbox();
    let grid = SpeedGrid::range(9000.0, 10500.0, 250.0).unwrap();
    let mono: Vec<f64> = gearphase::train::sweep::sweep(&train, &grid, Direction::Up)
        .unwrap()
        .iter()
        .map(|p| p.meshes[0].dte_rms_ac_m)
        .collect();
    let stages = chain_stages(&train).unwrap();
    let mut chain = Chain::new(&stages, rpm_to_rad_s(9000.0), train.solver.step_s).unwrap();
    let mut ours = Vec::new();
    for rpm in grid.rpm() {
        chain.set_speed(rpm_to_rad_s(*rpm)).unwrap();
        for _ in 0..train.sweep.discard {
            chain.step().unwrap();
        }
        let mut x = Vec::new();
        for _ in 0..train.sweep.average {
            chain.step().unwrap();
            x.push(chain.get(0, "dte").unwrap());
        }
        ours.push(ac_rms(&x));
    }
    let jump = |v: &[f64]| {
        (1..v.len())
            .max_by(|&i, &j| (v[i] - v[i - 1]).total_cmp(&(v[j] - v[j - 1])))
            .unwrap()
    };
    let (a, b) = (jump(&ours), jump(&mono));
    eprintln!("chain {ours:?}\ntrain {mono:?}\njumps at index {a} and {b}");
    assert!(a.abs_diff(b) <= 1, "chain jumps at {a}, train at {b}");
    for i in a.max(b)..mono.len() {
        assert!(
            (ours[i] - mono[i]).abs() <= 0.03 * mono[i],
            "{i}: {} vs {}",
            ours[i],
            mono[i]
        );
    }
}
