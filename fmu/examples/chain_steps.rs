//! The co-simulation error of the two-stage gearbox (examples/trains/gearbox.toml) as two
//! chained GearPair stages against the monolithic train, by communication step, for held and
//! linearly extrapolated torque inputs; then the largest communication step at which the chain
//! stays stable. The train and the stages step their solvers at 1e-5 s throughout.
//!
//! `cargo run --release -p gearphase-fmu --example chain_steps`

use gearphase::params::rpm_to_rad_s;
use gearphase::train::coupling::{chain_stages, Extrapolation};
use gearphase::train::{TrainConfig, TrainSim};
use gearphase_fmu::chain::Chain;

fn stats(x: &[f64]) -> (f64, f64) {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    let v = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64;
    (v.sqrt(), m)
}

/// Worst relative AC RMS and mean differences over both meshes, or the divergence message.
fn error(
    train: &TrainConfig,
    rpm: f64,
    h: f64,
    how: Extrapolation,
) -> Result<(f64, f64), Box<dyn std::error::Error>> {
    let mut stages = chain_stages(train)?;
    for s in &mut stages {
        s.coupling.torque_extrapolation = how;
    }
    let w = rpm_to_rad_s(rpm);
    let mut chain = Chain::new(&stages, w, h)?;
    let mut mono = TrainSim::new(train)?;
    mono.set_speed_rad_s(w)?;
    let n = (h / train.solver.step_s).round() as u64;
    let (settle, record) = ((0.3 / h) as usize, (0.1 / h) as usize);
    let (mut a, mut b) = ([vec![], vec![]], [vec![], vec![]]);
    for k in 0..settle + record {
        chain.step()?;
        mono.advance_steps(n)?;
        if k >= settle {
            for g in 0..2 {
                a[g].push(chain.get(g, "dte")?);
                b[g].push(mono.dte_m(g));
            }
        }
    }
    let mut worst = (0.0f64, 0.0f64);
    for g in 0..2 {
        let ((ac, m), (ac0, m0)) = (stats(&a[g]), stats(&b[g]));
        worst.0 = worst.0.max((ac - ac0).abs() / ac0);
        worst.1 = worst.1.max((m - m0).abs() / m0.abs());
    }
    Ok(worst)
}

fn main() {
    let text = include_str!("../../examples/trains/gearbox.toml");
    let train = TrainConfig::from_toml_str(text, "gearbox.toml").expect("example train");
    println!("| rpm | step (s) | hold: AC RMS | hold: mean | linear: AC RMS | linear: mean |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for rpm in [3000.0, 10500.0] {
        for h in [1e-5, 2e-5, 5e-5, 1e-4] {
            let cell = |how| match error(&train, rpm, h, how) {
                Ok((ac, m)) => (format!("{ac:.2e}"), format!("{m:.2e}")),
                Err(e) => (format!("unstable ({e})"), String::new()),
            };
            let (h_ac, h_m) = cell(Extrapolation::Hold);
            let (l_ac, l_m) = cell(Extrapolation::Linear);
            println!("| {rpm} | {h:e} | {h_ac} | {h_m} | {l_ac} | {l_m} |");
        }
    }
    println!();
    for how in [Extrapolation::Hold, Extrapolation::Linear] {
        let mut last_ok = None;
        for k in 1..=40 {
            let h = 1e-5 * f64::from(k) * 5.0;
            match error(&train, 3000.0, h, how) {
                Ok(_) => last_ok = Some(h),
                Err(e) => {
                    println!("{how:?}: stable up to {last_ok:?} s, unstable at {h:e} s: {e}");
                    break;
                }
            }
        }
    }
}
