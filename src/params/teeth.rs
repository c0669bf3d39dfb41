//! The teeth's manufacturing errors, profile modifications and seeded fault (`[teeth]`,
//! `[fault]`).

use serde::{Deserialize, Serialize};

/// Which gear a seeded fault is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FaultGear {
    /// No seeded fault: every tooth healthy.
    #[default]
    None,
    /// A tooth of the pinion (gear 1).
    Pinion,
    /// A tooth of gear 2.
    Gear,
}

/// What is wrong with the faulty tooth (`docs/MODEL.md`, "Every tooth its own").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    /// A root crack: the tooth's stiffness times `1 - severity` along its whole engagement.
    #[default]
    Crack,
    /// A spall or pit: the contact width times `1 - severity` over the part
    /// [`FaultParams::path_start`, `FaultParams::path_end`] of the path of contact.
    Spall,
    /// A chipped tip: the share `severity` of the path of contact at the tooth's tip end lost.
    Chip,
    /// No tooth at all (severity ignored): the limit of a crack of severity 1.
    Missing,
}

/// The shape of a profile relief along its extent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ReliefShape {
    /// Growing linearly from the relief's start to its amount at the tip (or root).
    #[default]
    Linear,
    /// Growing with the square of the distance from the relief's start.
    Parabolic,
}

/// Manufacturing errors and profile modifications of every tooth: pitch deviations, runout,
/// tip and root relief, uniform wear (`[teeth]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TeethParams {
    /// ISO 1328-1 flank tolerance class of the pinion's single pitch deviations (0: none).
    pub pitch_grade_pinion: u32,
    /// ISO 1328-1 flank tolerance class of gear 2's single pitch deviations (0: none).
    pub pitch_grade_gear: u32,
    /// Seed of the random pitch deviations (the same seed gives the same teeth everywhere).
    pub pitch_seed: u64,
    /// Eccentricity of the pinion, m: the amplitude of its shaft-order transmission error.
    pub runout_pinion_m: f64,
    /// Eccentricity of gear 2, m.
    pub runout_gear_m: f64,
    /// Angle of the pinion's eccentricity from its tooth 1, deg.
    pub runout_phase_pinion_deg: f64,
    /// Angle of gear 2's eccentricity from its tooth 1, deg.
    pub runout_phase_gear_deg: f64,
    /// Tip relief of every pinion tooth at its tip, m (along the line of action).
    pub tip_relief_pinion_m: f64,
    /// Tip relief of every tooth of gear 2, m.
    pub tip_relief_gear_m: f64,
    /// Share of the path of contact the pinion's tip relief covers, from its tip end.
    pub tip_relief_extent_pinion: f64,
    /// Share of the path of contact gear 2's tip relief covers, from its tip end.
    pub tip_relief_extent_gear: f64,
    /// Root relief of every pinion tooth at its root end of the path, m.
    pub root_relief_pinion_m: f64,
    /// Root relief of every tooth of gear 2, m.
    pub root_relief_gear_m: f64,
    /// Share of the path the pinion's root relief covers, from its root end.
    pub root_relief_extent_pinion: f64,
    /// Share of the path gear 2's root relief covers, from its root end.
    pub root_relief_extent_gear: f64,
    /// How every relief grows along its extent.
    pub relief_shape: ReliefShape,
    /// Uniform wear of every pinion tooth: the depth at the end of the path farthest from the
    /// pitch point, m (none at the pitch point, growing with the square of the distance).
    pub wear_pinion_m: f64,
    /// Uniform wear of every tooth of gear 2, m.
    pub wear_gear_m: f64,
    /// Lead crowning of every pinion tooth: material removed at each end of the face width,
    /// m, growing with the square of the distance from the middle (`tooth-contact`).
    pub crowning_pinion_m: f64,
    /// Lead crowning of every tooth of gear 2, m.
    pub crowning_gear_m: f64,
}

impl Default for TeethParams {
    fn default() -> Self {
        TeethParams {
            pitch_grade_pinion: 0,
            pitch_grade_gear: 0,
            pitch_seed: 1,
            runout_pinion_m: 0.0,
            runout_gear_m: 0.0,
            runout_phase_pinion_deg: 0.0,
            runout_phase_gear_deg: 0.0,
            tip_relief_pinion_m: 0.0,
            tip_relief_gear_m: 0.0,
            tip_relief_extent_pinion: 0.25,
            tip_relief_extent_gear: 0.25,
            root_relief_pinion_m: 0.0,
            root_relief_gear_m: 0.0,
            root_relief_extent_pinion: 0.2,
            root_relief_extent_gear: 0.2,
            relief_shape: ReliefShape::Linear,
            wear_pinion_m: 0.0,
            wear_gear_m: 0.0,
            crowning_pinion_m: 0.0,
            crowning_gear_m: 0.0,
        }
    }
}

/// One seeded tooth fault (`[fault]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultParams {
    /// The gear the faulty tooth is on (`none`: no fault).
    pub gear: FaultGear,
    /// What is wrong with it.
    pub kind: FaultKind,
    /// The faulty tooth, counted from 1: tooth 1 of each gear meet in the first mesh cycle.
    pub tooth: u32,
    /// How bad, in [0, 1]: 0 is the healthy tooth.
    pub severity: f64,
    /// Where a spall starts on the path of contact, as a share of it from its start A.
    pub path_start: f64,
    /// Where a spall ends on the path of contact, as a share of it from A.
    pub path_end: f64,
    /// When the fault appears, s (0: from the start); the tooth is healthy before.
    pub onset_s: f64,
}

impl Default for FaultParams {
    fn default() -> Self {
        FaultParams {
            gear: FaultGear::None,
            kind: FaultKind::Crack,
            tooth: 1,
            severity: 0.0,
            path_start: 0.4,
            path_end: 0.6,
            onset_s: 0.0,
        }
    }
}
