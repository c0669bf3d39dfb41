//! Speed sweeps of gear trains: the pair's protocol (set the input speed, discard, average;
//! the state carries over from point to point) with the pair's metrics for every mesh
//! ([`PointResult`], each mesh's dominant order in its own mesh orders) and the torque of
//! every shaft.

use serde::Serialize;

use super::sim::TrainSim;
use crate::error::{ConfigError, SimError};
use crate::params::rpm_to_rad_s;
use crate::spectrum::SpectrumWorkspace;
use crate::sweep::{
    finish_point, Direction, OrderAxis, PointResult, RawPoint, SpeedGrid, MIN_STEPS_PER_MESH_PERIOD,
};

/// Torque statistics of one shaft over the averaging window, N m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ShaftResult {
    /// Mean torque.
    pub mean_n_m: f64,
    /// RMS of the torque about its mean.
    pub rms_ac_n_m: f64,
    /// Largest torque magnitude.
    pub max_abs_n_m: f64,
}

/// One speed of a train sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrainPoint {
    /// `up` or `down`.
    pub direction: Direction,
    /// Input body speed, rpm.
    pub rpm: f64,
    /// Every mesh's metrics, in the train's mesh order.
    pub meshes: Vec<PointResult>,
    /// Every shaft's torque, in the train's shaft order.
    pub shafts: Vec<ShaftResult>,
    /// Every mesh's DTE spectrum on the asked order axis (empty when none was asked for).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub spectra: Vec<Vec<f64>>,
}

/// Checks that the solver step resolves every mesh's period at `max_rpm`.
pub fn check_step_for_speed(sim: &TrainSim, max_rpm: f64) -> Result<(), ConfigError> {
    let h = sim.step_s();
    let m = sim.model();
    for g in 0..m.meshes() {
        let fm = m.mesh_frequency_hz(g, rpm_to_rad_s(max_rpm)).abs();
        if fm * h * MIN_STEPS_PER_MESH_PERIOD > 1.0 {
            return Err(ConfigError::out_of_range(
                "solver.step_s",
                h,
                format!(
                    "at most {:.3e} s: {MIN_STEPS_PER_MESH_PERIOD} steps per period of {} at \
                     {max_rpm} rpm (f_m = {fm:.1} Hz)",
                    1.0 / (fm * MIN_STEPS_PER_MESH_PERIOD),
                    m.config().train.mesh_name(g)
                ),
            ));
        }
    }
    Ok(())
}

/// Most work one study (a sweep, a trace and its approach) may take, in the units of
/// [`crate::train::TrainModel::step_work`]: about an hour of computing (a two-stage
/// reducer's 121-point sweep is some 1e8).
pub const MAX_STUDY_WORK: f64 = 1.0e12;

/// Refuses, before any work, a study of `steps` solver steps of `sim`'s train whose work
/// would pass [`MAX_STUDY_WORK`]; the error gives the estimate and what lowers it.
pub fn check_study_work(sim: &TrainSim, steps: f64) -> Result<(), ConfigError> {
    let per = sim.model().step_work();
    let work = steps * per;
    if work > MAX_STUDY_WORK {
        let c = sim.model().config();
        return Err(ConfigError::out_of_range(
            "sweep.discard",
            c.sweep.discard,
            format!(
                "a study of at most {MAX_STUDY_WORK:e} units of work: this one takes {steps:.3e} \
                 solver steps of {per:.0} units ({} bodies, {} meshes, solver {:?}), {work:.3e} \
                 in all; fewer speeds, a shorter sweep.discard or sweep.average, or another \
                 solver",
                c.train.body.len(),
                c.train.mesh.len(),
                c.solver.method
            ),
        ));
    }
    Ok(())
}

/// Sweeps `sim` over `grid` in `direction`, calling `on_point` with each point as soon as it is
/// done; `on_point` may stop the sweep by returning an error.
pub fn sweep_with<E: From<SimError>>(
    sim: &mut TrainSim,
    grid: &SpeedGrid,
    direction: Direction,
    on_point: impl FnMut(TrainPoint) -> Result<(), E>,
) -> Result<(), E> {
    sweep_with_spectra(sim, grid, direction, None, on_point)
}

/// As [`sweep_with`], also keeping every mesh's DTE spectrum on `axis` (for waterfall maps).
pub fn sweep_with_spectra<E: From<SimError>>(
    sim: &mut TrainSim,
    grid: &SpeedGrid,
    direction: Direction,
    axis: Option<OrderAxis>,
    mut on_point: impl FnMut(TrainPoint) -> Result<(), E>,
) -> Result<(), E> {
    check_step_for_speed(sim, grid.max_rpm()).map_err(SimError::from)?;
    // The pair kernel sweeps as the pair does, bit for bit and on as many threads.
    if let Some(done) = sim.pair_sweep(grid, direction, axis, &mut on_point) {
        return done;
    }
    let cfg = sim.model().config().sweep.clone();
    let (nm, ns) = (sim.model().meshes(), sim.model().shafts());
    let mut spectrum = SpectrumWorkspace::default();
    let mut samples: Vec<Vec<f64>> = vec![Vec::with_capacity(cfg.average as usize); nm];
    let mut torques: Vec<Vec<f64>> = vec![Vec::with_capacity(cfg.average as usize); ns];
    for (dir, rpm) in grid.schedule(direction) {
        sim.set_speed_rad_s(rpm_to_rad_s(rpm))?;
        sim.advance_steps_in_calls(cfg.discard)?;
        let before: Vec<f64> = (0..nm).map(|g| sim.dte_m(g)).collect();
        let mut sum_k = vec![0.0; nm];
        let mut sum_kc = vec![0.0; nm];
        let mut n_sep = vec![0usize; nm];
        let mut n_back = vec![0usize; nm];
        samples.iter_mut().for_each(Vec::clear);
        torques.iter_mut().for_each(Vec::clear);
        for _ in 0..cfg.average {
            sim.step()?;
            for g in 0..nm {
                let (x, k) = (sim.dte_m(g), sim.mesh_stiffness_n_m(g));
                let b = sim.model().half_backlash_m(g);
                let sep = x.abs() <= b;
                samples[g].push(x);
                sum_k[g] += k;
                if !sep {
                    sum_kc[g] += k;
                }
                n_sep[g] += usize::from(sep);
                n_back[g] += usize::from(x < -b);
            }
            for (s, t) in torques.iter_mut().enumerate() {
                t.push(sim.shaft_torque_n_m(s));
            }
        }
        let mut meshes = Vec::with_capacity(nm);
        let mut spectra = Vec::new();
        for g in 0..nm {
            if let Some(axis) = axis {
                let fm = sim.mesh_frequency_hz(g).abs();
                spectra.push(axis.bin(&mut spectrum, &samples[g], sim.step_s(), fm));
            }
            let raw = RawPoint {
                direction: dir,
                rpm,
                fm: sim.mesh_frequency_hz(g),
                h: sim.step_s(),
                x_before: before[g],
                sum_k: sum_k[g],
                sum_kc: sum_kc[g],
                n_sep: n_sep[g],
                n_back: n_back[g],
                samples: std::mem::take(&mut samples[g]),
            };
            meshes.push(finish_point(&raw, &mut spectrum));
            samples[g] = raw.samples;
        }
        let shafts = torques
            .iter()
            .map(|t| {
                let n = t.len().max(1) as f64;
                let mean = t.iter().sum::<f64>() / n;
                let var = t.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
                ShaftResult {
                    mean_n_m: mean,
                    rms_ac_n_m: var.sqrt(),
                    max_abs_n_m: t.iter().fold(0.0_f64, |a, x| a.max(x.abs())),
                }
            })
            .collect();
        on_point(TrainPoint {
            direction: dir,
            rpm,
            meshes,
            shafts,
            spectra,
        })?;
    }
    Ok(())
}

/// Sweeps a fresh simulation of `cfg` (from static equilibrium) and collects the points.
pub fn sweep(
    cfg: &super::TrainConfig,
    grid: &SpeedGrid,
    direction: Direction,
) -> Result<Vec<TrainPoint>, SimError> {
    let mut sim = TrainSim::new(cfg)?;
    let mut out = Vec::new();
    sweep_with(&mut sim, grid, direction, |p| {
        out.push(p);
        Ok::<(), SimError>(())
    })?;
    Ok(out)
}
