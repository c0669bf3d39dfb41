//! An up-sweep of the two-stage gearbox (examples/trains/gearbox.toml) through two chained
//! GearPair stages, printed as CSV (rpm, each mesh's DTE AC RMS), to set beside
//! `gearphase sweep --train examples/trains/gearbox.toml --direction up`.
//!
//! `cargo run --release -p gearphase-fmu --example chain_sweep -- FROM TO STEP` (rpm)

use gearphase::params::rpm_to_rad_s;
use gearphase::train::coupling::chain_stages;
use gearphase::train::TrainConfig;
use gearphase_fmu::chain::Chain;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse())
        .collect::<Result<_, _>>()?;
    let (from, to, step) = match a[..] {
        [f, t, s] => (f, t, s),
        _ => (8000.0, 12000.0, 250.0),
    };
    let train = TrainConfig::from_toml_str(
        include_str!("../../examples/trains/gearbox.toml"),
        "gearbox.toml",
    )?;
    let stages = chain_stages(&train)?;
    let (discard, average) = (train.sweep.discard, train.sweep.average);
    let mut chain = Chain::new(&stages, rpm_to_rad_s(from), train.solver.step_s)?;
    println!("rpm,mesh1_ac_rms_m,mesh2_ac_rms_m");
    let mut rpm = from;
    while rpm <= to + 1e-9 {
        chain.set_speed(rpm_to_rad_s(rpm))?;
        for _ in 0..discard {
            chain.step()?;
        }
        let mut x = [Vec::new(), Vec::new()];
        for _ in 0..average {
            chain.step()?;
            for (g, v) in x.iter_mut().enumerate() {
                v.push(chain.get(g, "dte")?);
            }
        }
        let ac = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            (v.iter().map(|y| (y - m) * (y - m)).sum::<f64>() / v.len() as f64).sqrt()
        };
        println!("{rpm},{:e},{:e}", ac(&x[0]), ac(&x[1]));
        rpm += step;
    }
    Ok(())
}
