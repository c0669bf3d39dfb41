//! Time traces at one speed (Figs. 11 and 12): the DTE time series, phase-plane data and the
//! amplitude spectrum on a mesh-order axis, optionally after reaching the speed by a sweep.

use serde::Serialize;

use crate::error::SimError;
use crate::params::{rpm_to_rad_s, Config};
use crate::sim::Simulation;
use crate::spectrum::{amplitude_spectrum, Spectrum, Window};
use crate::sweep::{check_step_for_speed, sweep_with, Direction, SpeedGrid};

/// How the trace speed is reached.
#[derive(Debug, Clone, PartialEq)]
pub enum Approach {
    /// Start at the speed from static equilibrium.
    Direct,
    /// Sweep up through the points of the grid below the speed first (the paper's "during an
    /// increase in speed").
    Up(SpeedGrid),
    /// Sweep down through the points of the grid above the speed first.
    Down(SpeedGrid),
}

/// One recorded sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TraceSample {
    /// Time since the start of the record, s.
    pub t_s: f64,
    /// DTE x, m.
    pub dte_m: f64,
    /// x', m/s.
    pub dte_velocity_m_s: f64,
    /// Mesh force, N.
    pub mesh_force_n: f64,
    /// Mesh stiffness, N/m.
    pub mesh_stiffness_n_m: f64,
    /// Contact state code: 1 drive side, 0 separated, -1 back side.
    pub contact_state: i32,
    /// Mesh phase, cycles since the start of the record.
    pub mesh_phase: f64,
}

/// Column names of the CSV form of [`TraceSample`].
pub const TRACE_COLUMNS: &[&str] = &[
    "t_s",
    "dte_m",
    "dte_velocity_m_s",
    "mesh_force_n",
    "mesh_stiffness_n_m",
    "contact_state",
    "mesh_phase",
];

/// A recorded trace.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trace {
    /// Input speed, rpm.
    pub rpm: f64,
    /// Mesh frequency, Hz.
    pub mesh_frequency_hz: f64,
    /// Sample interval, s.
    pub dt_s: f64,
    /// The samples.
    pub samples: Vec<TraceSample>,
}

impl Trace {
    /// Amplitude spectrum of the DTE.
    pub fn spectrum(&self, window: Window) -> Spectrum {
        let x: Vec<f64> = self.samples.iter().map(|s| s.dte_m).collect();
        amplitude_spectrum(&x, self.dt_s, window)
    }
}

/// Records `samples` samples at `rpm` after reaching it by `approach` and discarding
/// `cfg.sweep.discard` steps at the speed itself.
pub fn trace(
    cfg: &Config,
    rpm: f64,
    approach: &Approach,
    samples: usize,
) -> Result<Trace, SimError> {
    let target = SpeedGrid::from_points(vec![rpm])?;
    let mut sim = Simulation::new(cfg)?;
    let (grid, dir) = match approach {
        Approach::Direct => (None, Direction::Up),
        Approach::Up(g) => (
            SpeedGrid::from_points(g.rpm().iter().copied().filter(|&r| r < rpm).collect()).ok(),
            Direction::Up,
        ),
        Approach::Down(g) => (
            SpeedGrid::from_points(g.rpm().iter().copied().filter(|&r| r > rpm).collect()).ok(),
            Direction::Down,
        ),
    };
    if let Some(g) = grid {
        sweep_with(&mut sim, &g, dir, |_| Ok::<(), SimError>(()))?;
    }
    check_step_for_speed(cfg, target.max_rpm())?;
    let before = grid_points(approach, rpm) as f64 * (cfg.sweep.discard + cfg.sweep.average) as f64;
    let run_s = (before + (cfg.sweep.discard + samples as u64) as f64) * cfg.solver.step_s;
    crate::teeth::check_onset(cfg, run_s)?;
    sim.set_speed_rad_s(rpm_to_rad_s(rpm))?;
    sim.advance_steps(cfg.sweep.discard)?;
    record(&mut sim, rpm, samples)
}

/// How many speeds `approach` visits before `rpm`.
fn grid_points(approach: &Approach, rpm: f64) -> usize {
    match approach {
        Approach::Direct => 0,
        Approach::Up(g) => g.rpm().iter().filter(|&&r| r < rpm).count(),
        Approach::Down(g) => g.rpm().iter().filter(|&&r| r > rpm).count(),
    }
}

/// Records `samples` samples from `sim` as it is.
pub fn record(sim: &mut Simulation, rpm: f64, samples: usize) -> Result<Trace, SimError> {
    let h = sim.step_s();
    let t0 = sim.state().time_s;
    let c0 = sim.state().mesh_cycles as f64 + sim.state().mesh_phase;
    let mut out = Vec::with_capacity(samples);
    for _ in 0..samples {
        sim.step()?;
        let o = sim.outputs();
        let s = sim.state();
        out.push(TraceSample {
            t_s: o.time_s - t0,
            dte_m: o.dte_m,
            dte_velocity_m_s: o.dte_velocity_m_s,
            mesh_force_n: o.mesh_force_n,
            mesh_stiffness_n_m: o.mesh_stiffness_n_m,
            contact_state: o.contact.code(),
            mesh_phase: s.mesh_cycles as f64 + s.mesh_phase - c0,
        });
    }
    Ok(Trace {
        rpm,
        mesh_frequency_hz: sim.mesh_frequency_hz(),
        dt_s: h,
        samples: out,
    })
}
