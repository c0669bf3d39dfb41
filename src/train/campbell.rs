//! The Campbell diagram of a train: its natural frequencies at mean mesh stiffness (flat in
//! speed: the lumped torsional model has no gyroscopic or centrifugal terms) against every
//! mesh's excitation, `h z_a n_a Omega / 2 pi` for harmonics h = 1, 2, ... of its mesh
//! frequency. Where a line crosses a mode, the train is predicted to resonate: h = 1 is the
//! primary resonance (for the paper's pair, 3260 rpm), h >= 2 a superharmonic one. The
//! principal parametric resonance of each mesh, `f_m = 2 f_n`, is listed too.

use serde::Serialize;

use super::{Mode, TrainConfig};
use crate::error::ConfigError;

/// Which kind of crossing a predicted resonance is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CrossingKind {
    /// `h f_m = f_n`, h = 1.
    Primary,
    /// `h f_m = f_n`, h >= 2.
    Superharmonic,
    /// `f_m = 2 f_n`.
    Parametric,
}

/// A predicted resonance: an excitation line crossing a mode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Crossing {
    /// Index of the elastic mode among the train's modes (lowest first, rigid ones included).
    pub mode: usize,
    /// Its natural frequency, Hz.
    pub frequency_hz: f64,
    /// Index of the mesh (0-based).
    pub mesh: usize,
    /// The mesh's name.
    pub mesh_name: String,
    /// Harmonic h of the mesh frequency (1 for parametric, whose excitation is `2 f_n`).
    pub harmonic: u32,
    /// Kind of resonance.
    pub kind: CrossingKind,
    /// Input speed of the crossing, rpm.
    pub rpm: f64,
}

/// The Campbell diagram of a train up to a speed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Campbell {
    /// The modes (frequencies flat in speed).
    pub modes: Vec<Mode>,
    /// Every mesh's mesh frequency per input rpm, Hz/rpm.
    pub mesh_hz_per_rpm: Vec<f64>,
    /// Harmonics drawn, 1..=this.
    pub harmonics: u32,
    /// Highest input speed, rpm.
    pub max_rpm: f64,
    /// Predicted resonances up to `max_rpm`, by speed.
    pub crossings: Vec<Crossing>,
}

/// Most harmonics a diagram takes.
pub const MAX_HARMONICS: u32 = 64;

/// The Campbell diagram of `cfg` up to `max_rpm` with harmonics `1..=harmonics`.
pub fn campbell(cfg: &TrainConfig, max_rpm: f64, harmonics: u32) -> Result<Campbell, ConfigError> {
    if !(max_rpm.is_finite() && max_rpm > 0.0 && max_rpm <= crate::sweep::MAX_RPM) {
        return Err(ConfigError::out_of_range(
            "max_rpm",
            max_rpm,
            format!("(0, {}] rpm", crate::sweep::MAX_RPM),
        ));
    }
    if !(1..=MAX_HARMONICS).contains(&harmonics) {
        return Err(ConfigError::out_of_range(
            "harmonics",
            harmonics,
            format!("1..={MAX_HARMONICS}"),
        ));
    }
    let t = &cfg.train;
    let modes = t.modes()?;
    let ratio = t.ratios()?;
    let mesh_hz_per_rpm: Vec<f64> = t
        .mesh
        .iter()
        .map(|m| {
            let a = t.body_index(&m.driver).unwrap_or(0);
            f64::from(m.gear.teeth_pinion) * ratio[a] / 60.0
        })
        .collect();
    let mut crossings = Vec::new();
    for (mi, mode) in modes.iter().enumerate().filter(|(_, m)| !m.rigid) {
        for (g, &per_rpm) in mesh_hz_per_rpm.iter().enumerate() {
            if per_rpm == 0.0 {
                continue;
            }
            let mut push = |harmonic: u32, kind, excitation_per_rpm: f64| {
                let rpm = mode.frequency_hz / excitation_per_rpm.abs();
                if rpm <= max_rpm {
                    crossings.push(Crossing {
                        mode: mi,
                        frequency_hz: mode.frequency_hz,
                        mesh: g,
                        mesh_name: t.mesh_name(g),
                        harmonic,
                        kind,
                        rpm,
                    });
                }
            };
            for h in 1..=harmonics {
                let kind = if h == 1 {
                    CrossingKind::Primary
                } else {
                    CrossingKind::Superharmonic
                };
                push(h, kind, f64::from(h) * per_rpm);
            }
            push(1, CrossingKind::Parametric, 0.5 * per_rpm);
        }
    }
    crossings.sort_by(|a, b| a.rpm.total_cmp(&b.rpm));
    Ok(Campbell {
        modes,
        mesh_hz_per_rpm,
        harmonics,
        max_rpm,
        crossings,
    })
}
