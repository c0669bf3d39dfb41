//! The loaded static transmission error: the DTE less the backlash under a steady torque,
//! position by position over one tooth period (a quasi-static solve of the pairs in contact as
//! parallel springs at each), for a list of loads, with its peak-to-peak per load (the Harris
//! map: how profile modifications designed for one load flatten the curve there).

use serde::Serialize;

use crate::error::ConfigError;
use crate::model::Model;
use crate::params::Config;
use crate::schema::MAX_TORQUE_N_M;

/// Most loads of one study.
pub const MAX_LOADS: usize = 1000;

/// Most positions times loads of one study (some 50 MB of CSV at most).
pub const MAX_STE_POINTS: u64 = 1_000_000;

/// The static transmission error at one load.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SteCurve {
    /// Input torque on the pinion, N m.
    pub torque_n_m: f64,
    /// The static mesh force along the line of action, N.
    pub force_n: f64,
    /// Start of each position's interval, mesh cycles from the start of the tooth period.
    pub phase_cycles: Vec<f64>,
    /// End of each interval, mesh cycles.
    pub phase_end_cycles: Vec<f64>,
    /// The static transmission error on each interval (DTE less half the backlash), m; NaN
    /// where no pair is in contact (a missing tooth), which no static load can cross.
    pub ste_m: Vec<f64>,
    /// Its largest minus its smallest value, m.
    pub peak_to_peak_m: f64,
    /// Its mean over the tooth period (weighted by the intervals' lengths), m.
    pub mean_m: f64,
}

/// The loaded static transmission error of `cfg` under each pinion torque of `torques_n_m`
/// (positive, the load torque following as (r2 / r1) Ti), on every interval of the mesh table
/// over one tooth period (one mesh cycle with identical teeth). Refuses torques that are not
/// finite and positive, more than [`MAX_LOADS`] loads, or more than [`MAX_STE_POINTS`]
/// positions times loads.
pub fn static_transmission_error(
    cfg: &Config,
    torques_n_m: &[f64],
) -> Result<Vec<SteCurve>, ConfigError> {
    if torques_n_m.is_empty() || torques_n_m.len() > MAX_LOADS {
        return Err(ConfigError::out_of_range(
            "--torque",
            format!("{} loads", torques_n_m.len()),
            format!("1..={MAX_LOADS} loads"),
        ));
    }
    for &t in torques_n_m {
        if !(t.is_finite() && t > 0.0 && t <= MAX_TORQUE_N_M) {
            return Err(ConfigError::out_of_range(
                "--torque",
                t,
                format!("(0, {MAX_TORQUE_N_M:e}] N m (a driving torque on the pinion)"),
            ));
        }
    }
    let model = Model::new(cfg)?;
    let st = model.stiffness();
    let n = st.segments().len();
    if n as u64 * torques_n_m.len() as u64 > MAX_STE_POINTS {
        return Err(ConfigError::out_of_range(
            "--torque",
            format!("{} loads", torques_n_m.len()),
            format!(
                "at most {} loads for the {n} positions of this tooth period",
                MAX_STE_POINTS / n as u64
            ),
        ));
    }
    let per_cycle = st.segments_per_cycle();
    let b = model.half_backlash_m();
    Ok(torques_n_m
        .iter()
        .map(|&t| {
            let to = cfg.gear.base_radius_gear_m / cfg.gear.base_radius_pinion_m * t;
            let force = model.static_force(t, to);
            let (mut start, mut end, mut ste) = (Vec::new(), Vec::new(), Vec::new());
            for (i, seg) in st.segments().iter().enumerate() {
                let cycle = (i / per_cycle) as f64;
                start.push(cycle + seg.start);
                end.push(cycle + seg.end);
                // No pair in contact (a missing tooth's interval): no static solution.
                ste.push(if seg.k_n_m > 0.0 {
                    model.static_dte_at(i, force) - b
                } else {
                    f64::NAN
                });
            }
            let max = ste
                .iter()
                .copied()
                .filter(|x| !x.is_nan())
                .fold(f64::NEG_INFINITY, f64::max);
            let min = ste
                .iter()
                .copied()
                .filter(|x| !x.is_nan())
                .fold(f64::INFINITY, f64::min);
            let span = end.last().copied().unwrap_or(1.0);
            let (sum, covered) = ste
                .iter()
                .zip(start.iter().zip(&end))
                .filter(|(x, _)| !x.is_nan())
                .fold((0.0, 0.0), |(s, c), (x, (a, e))| {
                    (s + x * (e - a), c + (e - a))
                });
            let mean = if covered > 0.0 {
                sum / covered
            } else {
                f64::NAN
            };
            let _ = span;
            SteCurve {
                torque_n_m: t,
                force_n: force,
                phase_cycles: start,
                phase_end_cycles: end,
                ste_m: ste,
                peak_to_peak_m: max - min,
                mean_m: mean,
            }
        })
        .collect())
}
