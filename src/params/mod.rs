//! Model parameters (Table 1 and section 4 of the paper), their validation and the derived
//! quantities.
//!
//! Every quantity is in SI units and the unit is part of the field name. [`Config::default`]
//! holds the paper's reference parameters; [`Config::from_toml_str`] reads a TOML document whose
//! tables and keys mirror the structs below (unknown keys are errors), and
//! [`Config::validate`] range-checks every field with a message naming field, value and range.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use crate::error::ConfigError;
use crate::schema;

mod gears;
mod teeth;

pub use teeth::{FaultGear, FaultKind, FaultParams, ReliefShape, TeethParams};

/// Geometry, inertias and backlash of the gear pair (Table 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GearParams {
    /// Number of teeth of the pinion (gear 1); sets the tooth mesh frequency `z n / 60`.
    pub teeth_pinion: u32,
    /// Number of teeth of gear 2 (the paper's pair is identical: 50 and 50).
    pub teeth_gear: u32,
    /// Module, m.
    pub module_m: f64,
    /// Pressure angle, degrees (the only non-SI field: gear drawings give it in degrees).
    pub pressure_angle_deg: f64,
    /// Face width of the normal gear, m (a phasing gear is two pairs of half this width).
    pub face_width_m: f64,
    /// Helix angle at the reference circle, degrees (0: spur). The module and the pressure
    /// angle are the normal ones.
    pub helix_angle_deg: f64,
    /// Profile shift coefficient of the pinion x1.
    pub profile_shift_pinion: f64,
    /// Profile shift coefficient of gear 2 x2.
    pub profile_shift_gear: f64,
    /// Addendum of the basic rack per module h_aP / m_n (sets the tip radii).
    pub addendum_factor: f64,
    /// Dedendum of the basic rack per module h_fP / m_n (root radii, ISO 6336's C_B).
    pub dedendum_factor: f64,
    /// Tip (fillet) radius of the basic rack per module rho_fP / m_n (the undercut limit).
    pub root_radius_factor: f64,
    /// Tip diameter of the pinion as made, m (0: the basic rack's, `d + 2 m_n (h_aP* + x)`).
    pub tip_diameter_pinion_m: f64,
    /// Tip diameter of gear 2 as made, m (0: the basic rack's).
    pub tip_diameter_gear_m: f64,
    /// Working centre distance a_w, m (0: the zero-backlash distance of the profile shifts).
    pub centre_distance_m: f64,
    /// Normal tooth thickness allowance of the pinion at its reference circle, m: how much
    /// thinner than nominal its teeth are made (opens backlash).
    pub thickness_allowance_pinion_m: f64,
    /// Normal tooth thickness allowance of gear 2 at its reference circle, m.
    pub thickness_allowance_gear_m: f64,
    /// Young's modulus, Pa.
    pub youngs_modulus_pa: f64,
    /// Poisson's ratio (the `tooth-contact` model's shear and Hertzian terms).
    pub poisson_ratio: f64,
    /// Radius of the pinion's bore, m (the `tooth-contact` model's fillet foundation).
    pub bore_radius_pinion_m: f64,
    /// Radius of gear 2's bore, m (the `tooth-contact` model's fillet foundation).
    pub bore_radius_gear_m: f64,
    /// Density, kg/m^3.
    pub density_kg_m3: f64,
    /// Gear mass, kg (informative: the inertias below are what the model uses).
    pub gear_mass_kg: f64,
    /// Base radius of the pinion r1, m.
    pub base_radius_pinion_m: f64,
    /// Base radius of gear 2 r2, m.
    pub base_radius_gear_m: f64,
    /// Mass moment of inertia of the pinion I1, kg m^2.
    pub inertia_pinion_kg_m2: f64,
    /// Mass moment of inertia of gear 2 I2, kg m^2.
    pub inertia_gear_kg_m2: f64,
    /// Inertia of the driver lumped on the input shaft Ii, kg m^2.
    pub inertia_driver_kg_m2: f64,
    /// Inertia of the load lumped on the output shaft Io, kg m^2.
    pub inertia_load_kg_m2: f64,
    /// Total backlash 2b, m (Eq. 4 uses b, half of it).
    pub backlash_m: f64,
    /// Where the backlash comes from: `backlash_m` as given, or the geometry (centre distance
    /// and tooth thickness allowances; `iso6336` and `tooth-contact` only).
    pub backlash_from: BacklashFrom,
}

impl Default for GearParams {
    fn default() -> Self {
        GearParams {
            teeth_pinion: 50,
            teeth_gear: 50,
            module_m: 0.003,
            pressure_angle_deg: 20.0,
            face_width_m: 0.02,
            helix_angle_deg: 0.0,
            profile_shift_pinion: 0.0,
            profile_shift_gear: 0.0,
            addendum_factor: 1.0,
            dedendum_factor: 1.25,
            root_radius_factor: 0.38,
            tip_diameter_pinion_m: 0.0,
            tip_diameter_gear_m: 0.0,
            centre_distance_m: 0.0,
            thickness_allowance_pinion_m: 0.0,
            thickness_allowance_gear_m: 0.0,
            youngs_modulus_pa: 207e9,
            poisson_ratio: 0.3,
            bore_radius_pinion_m: 0.025,
            bore_radius_gear_m: 0.025,
            density_kg_m3: 7600.0,
            gear_mass_kg: 2.8,
            base_radius_pinion_m: 0.07047,
            base_radius_gear_m: 0.07047,
            inertia_pinion_kg_m2: 7.875e-3,
            inertia_gear_kg_m2: 7.875e-3,
            inertia_driver_kg_m2: 7.875e-3,
            inertia_load_kg_m2: 7.875e-3,
            backlash_m: 400e-6,
            backlash_from: BacklashFrom::Given,
        }
    }
}

/// Where the backlash 2b comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum BacklashFrom {
    /// `gear.backlash_m` as given (the paper's 400 um).
    #[default]
    Given,
    /// The geometry: the transverse backlash along the line of action that the working centre
    /// distance and the tooth thickness allowances leave ([`crate::geometry::Geometry`]'s
    /// `backlash_m`).
    Geometry,
}

/// Where the mesh stiffness comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum StiffnessModel {
    /// The paper's: the mean stiffness `mesh.mean_stiffness_n_m` and the contact ratio
    /// `mesh.contact_ratio` as given, a rectangular wave.
    #[default]
    Rectangular,
    /// From the gears' geometry: the mean stiffness `c_gamma_alpha b` of ISO 6336-1:2006
    /// method B and the rectangular wave at the geometric transverse contact ratio
    /// ([`crate::geometry`]).
    Iso6336,
    /// From the gears' geometry: the stiffness of each tooth pair along the path of contact by
    /// the potential energy method, summed over the pairs in contact and over slices of the
    /// face width ([`crate::tooth_contact`]).
    ToothContact,
}

/// Which mesh-stiffness function the pair has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum GearKind {
    /// One full-width pair: rectangular stiffness, `k_max` while two tooth pairs mesh.
    #[default]
    Normal,
    /// Two half-width pairs phased by half a base pitch: Eq. 1 applied to s(t), as printed.
    Phasing,
    /// Any number of sub-pairs with their own width share, contact ratio and phase offset
    /// (see [`MeshParams::sub_pairs`]).
    SubPairs,
}

/// One sub-pair of a generalised phasing gear.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubPair {
    /// Share of the total face width (the shares of all sub-pairs sum to 1).
    pub width_share: f64,
    /// Contact ratio of this sub-pair, in [1, 2].
    pub contact_ratio: f64,
    /// Phase offset as a fraction of the base pitch: this pair's contact point is `phase p_b`
    /// ahead of the reference pair's. Half-pitch phasing is 0 and 0.5.
    pub phase: f64,
}

/// How the single-tooth-pair stiffness of each sub-pair is set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ToothStiffnessBasis {
    /// Each sub-pair keeps its share of the mean stiffness: `k_min,i = w_i k0 / CR_i`
    /// (the paper's convention, Eq. 2, applied per sub-pair).
    #[default]
    MeanPerSubPair,
    /// All teeth have the same stiffness per unit width: `k_min,i = w_i k0 / CR_avg`
    /// with `CR_avg = sum w_i CR_i`. The total mean is still k0.
    EqualToothStiffness,
}

/// Which inertias Eq. 5 uses to turn the damping ratio into a damping coefficient.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DampingBasis {
    /// Eq. 5 as printed: gear inertias I1, I2 only (paper-faithful default).
    #[default]
    GearInertias,
    /// The inertias the equations of motion carry, I1 + Ii and I2 + Io, so that zeta is the
    /// damping ratio of the coupled system.
    SystemInertias,
}

/// When the mesh damping force acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DampingWhen {
    /// Always, as Eq. 3 is printed (paper-faithful default).
    #[default]
    Always,
    /// Only while the teeth are in contact (|x| > b).
    InContact,
}

/// Mesh stiffness and damping (section 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeshParams {
    /// Normal gear, half-pitch phasing gear, or general sub-pairs.
    pub gear: GearKind,
    /// Where k0 and the contact ratio come from: as given, or from the geometry by ISO 6336.
    pub stiffness_model: StiffnessModel,
    /// The unit load F_t K_A / b at which ISO 6336-1 evaluates the single stiffness, N/m
    /// (its load correction applies below 1e5 N/m, 100 N/mm; `iso6336` only).
    pub unit_load_n_per_m: f64,
    /// Mean mesh stiffness over a mesh cycle k0, N/m.
    pub mean_stiffness_n_m: f64,
    /// Contact ratio CR, in [1, 2] (used by `normal` and `phasing`).
    pub contact_ratio: f64,
    /// Mesh damping ratio zeta.
    pub damping_ratio: f64,
    /// Inertias used by Eq. 5.
    pub damping_basis: DampingBasis,
    /// When the damping force acts.
    pub damping_when: DampingWhen,
    /// Number of Fourier terms L of s(t) in Eq. 6; 0 means the exact sawtooth.
    pub fourier_terms: u32,
    /// Cells per base pitch of the `tooth-contact` stiffness table (cut also where a pair
    /// enters or leaves contact).
    pub stiffness_cells: u32,
    /// Slices of the face width of a helical gear with `tooth-contact` (a spur gear is one).
    pub helix_slices: u32,
    /// Sub-pairs of a `sub-pairs` gear (ignored otherwise).
    pub sub_pairs: Vec<SubPair>,
    /// How sub-pair tooth stiffnesses are set (`sub-pairs` only).
    pub tooth_stiffness_basis: ToothStiffnessBasis,
}

impl Default for MeshParams {
    fn default() -> Self {
        MeshParams {
            gear: GearKind::Normal,
            stiffness_model: StiffnessModel::Rectangular,
            unit_load_n_per_m: 1.0e5,
            mean_stiffness_n_m: 462.1e6,
            contact_ratio: 1.75,
            damping_ratio: 0.07,
            damping_basis: DampingBasis::GearInertias,
            damping_when: DampingWhen::Always,
            fourier_terms: 30,
            stiffness_cells: 128,
            helix_slices: 16,
            sub_pairs: Vec::new(),
            tooth_stiffness_basis: ToothStiffnessBasis::MeanPerSubPair,
        }
    }
}

/// Static torques (section 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoadParams {
    /// Input torque Ti on the pinion, N m.
    pub input_torque_n_m: f64,
    /// Load torque To on gear 2, N m; `None` means `To = (r2 / r1) Ti` (the paper's choice).
    pub load_torque_n_m: Option<f64>,
}

impl Default for LoadParams {
    fn default() -> Self {
        LoadParams {
            input_torque_n_m: 150.0,
            load_torque_n_m: None,
        }
    }
}

/// Integration method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Fixed-step fifth-order Dormand-Prince Runge-Kutta at `step_s` (the paper's method).
    #[default]
    Rk5,
    /// Reference mode for checking: RK5 sub-steps of `step_s / reference_substeps`, cut
    /// exactly at every stiffness switch and at every backlash boundary crossing, so that no
    /// step straddles a discontinuity. Samples stay at `step_s`.
    Reference,
    /// Exact piecewise-analytic propagation: closed-form solutions between stiffness switches
    /// and backlash crossings, every event located to round-off. Samples stay at `step_s`.
    /// Discarded transients that settle on a periodic orbit skip whole periods of it (see
    /// [`crate::Simulation::set_steady_skip`]).
    Exact,
}

/// Integrator settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverParams {
    /// Integration method.
    pub method: Method,
    /// Time step, s: the RK5 step and the sample interval of every metric (paper: 1e-5 s).
    pub step_s: f64,
    /// Sub-steps per sample in reference mode.
    pub reference_substeps: u32,
}

impl Default for SolverParams {
    fn default() -> Self {
        SolverParams {
            method: Method::Rk5,
            step_s: 1e-5,
            reference_substeps: 8,
        }
    }
}

/// Sample counts of the sweep protocol (section 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SweepParams {
    /// Samples (time steps) discarded after each speed change (paper: 1e5).
    pub discard: u64,
    /// Samples averaged at each speed (paper: 2e4).
    pub average: u64,
}

impl Default for SweepParams {
    fn default() -> Self {
        SweepParams {
            discard: 100_000,
            average: 20_000,
        }
    }
}

/// The whole configuration of a run: the paper's reference case by default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Geometry and inertias.
    pub gear: GearParams,
    /// Mesh stiffness and damping.
    pub mesh: MeshParams,
    /// Torques.
    pub load: LoadParams,
    /// Integrator.
    pub solver: SolverParams,
    /// Sweep sample counts.
    pub sweep: SweepParams,
    /// Manufacturing errors of the teeth.
    pub teeth: TeethParams,
    /// A seeded tooth fault.
    pub fault: FaultParams,
}

pub use crate::schema::{MAX_FOURIER_TERMS, MAX_SUB_PAIRS};

/// Longest line of quoted input in a message, characters.
pub const MAX_QUOTED_CHARS: usize = 200;

/// `line` cut to [`MAX_QUOTED_CHARS`] characters, with the number of characters left out.
pub fn clip(line: &str) -> String {
    let n = line.chars().count();
    if n <= MAX_QUOTED_CHARS {
        line.to_string()
    } else {
        let head: String = line.chars().take(MAX_QUOTED_CHARS).collect();
        format!("{head}... ({} more characters)", n - MAX_QUOTED_CHARS)
    }
}

/// Deserialises a TOML document (unknown keys are errors where the types say so), the parser's
/// message clipped line by line and `origin` naming the source; no validation.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    origin: &str,
) -> Result<T, ConfigError> {
    crate::files::check_toml_budget(text, origin)?;
    toml::from_str(text).map_err(|e| ConfigError::Parse {
        origin: clip(origin),
        message: e
            .to_string()
            .trim_end()
            .lines()
            .map(clip)
            .collect::<Vec<_>>()
            .join("\n"),
    })
}

impl Config {
    /// Parses a TOML document (tables `gear`, `mesh`, `load`, `solver`, `sweep`; every key
    /// optional, defaults are the paper's) and validates it.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Config, ConfigError> {
        let cfg: Config = parse_toml(text, origin)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// The configuration as a TOML document (round-trips through [`Config::from_toml_str`]).
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_default()
    }

    /// Checks every field against its allowed range (the rows of [`crate::schema`]), then
    /// the rules that tie fields together: a `sub-pairs` gear has 1 to
    /// [`MAX_SUB_PAIRS`] sub-pairs whose width shares sum to one, and the step resolves the
    /// stiffest mode (`omega_max h <= 1`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        for f in schema::FIELDS {
            f.check(f.name, &f.get(self))?;
        }
        self.validate_sub_pairs()?;
        self.validate_geometry()?;
        self.validate_step()?;
        crate::teeth::check(self)
    }

    /// Checks what describes one gear stage: the `gear.*` and `mesh.*` rows and the sub-pair
    /// rule (not the torques, the solver or the sweep). A stage of a gear train is validated
    /// so ([`crate::train`]).
    pub fn validate_stage(&self) -> Result<(), ConfigError> {
        for f in schema::FIELDS {
            if f.name.starts_with("gear.") || f.name.starts_with("mesh.") {
                f.check(f.name, &f.get(self))?;
            }
        }
        self.validate_sub_pairs()?;
        self.validate_geometry()
    }

    fn validate_sub_pairs(&self) -> Result<(), ConfigError> {
        let m = &self.mesh;
        if m.gear == GearKind::SubPairs {
            let n = m.sub_pairs.len();
            if n == 0 || n > MAX_SUB_PAIRS {
                return Err(ConfigError::out_of_range(
                    "mesh.sub_pairs",
                    format!("{n} sub-pairs"),
                    format!("1..={MAX_SUB_PAIRS} sub-pairs when mesh.gear = \"sub-pairs\""),
                ));
            }
            schema::SUB_PAIRS.check_all(self)?;
            let total: f64 = m.sub_pairs.iter().map(|p| p.width_share).sum();
            if (total - 1.0).abs() > 1e-9 {
                return Err(ConfigError::out_of_range(
                    "mesh.sub_pairs[*].width_share (sum)",
                    total,
                    "1 (the shares must sum to one)",
                ));
            }
        }
        Ok(())
    }

    fn validate_step(&self) -> Result<(), ConfigError> {
        // Stability and resolution of the fastest mode: omega_max h <= 1 keeps RK5 accurate.
        let d = self.derived();
        let omega_max = (d.k_max_n_m / d.equivalent_mass_kg).sqrt();
        if omega_max * self.solver.step_s > 1.0 {
            return Err(ConfigError::out_of_range(
                "solver.step_s",
                self.solver.step_s,
                format!(
                    "[{}, {:.3e}] (at most 1/omega_max; omega_max = sqrt(k_max/m_e) = {omega_max:.4e} rad/s)",
                    schema::fmt_number(schema::MIN_STEP_S),
                    1.0 / omega_max
                ),
            ));
        }
        Ok(())
    }

    /// The sub-pairs this configuration describes, for every gear kind: one full-width pair for
    /// `normal`, two half-width pairs half a pitch apart for `phasing`.
    pub fn effective_sub_pairs(&self) -> Vec<SubPair> {
        let cr = self.contact_ratio();
        match self.mesh.gear {
            GearKind::Normal => vec![SubPair {
                width_share: 1.0,
                contact_ratio: cr,
                phase: 0.0,
            }],
            GearKind::Phasing => vec![
                SubPair {
                    width_share: 0.5,
                    contact_ratio: cr,
                    phase: 0.0,
                },
                SubPair {
                    width_share: 0.5,
                    contact_ratio: cr,
                    phase: 0.5,
                },
            ],
            GearKind::SubPairs => self.mesh.sub_pairs.clone(),
        }
    }

    /// Load torque To, N m: the configured one, or `(r2 / r1) Ti`.
    pub fn load_torque_n_m(&self) -> f64 {
        self.load.load_torque_n_m.unwrap_or(
            self.gear.base_radius_gear_m / self.gear.base_radius_pinion_m
                * self.load.input_torque_n_m,
        )
    }

    /// Derived quantities of this configuration.
    pub fn derived(&self) -> Derived {
        Derived::of(self)
    }
}

/// Quantities derived from a [`Config`] (section 2 to 4 and `docs/MODEL.md`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Derived {
    /// Transverse base pitch p_b = pi m cos(alpha), m.
    pub base_pitch_m: f64,
    /// Base pitch from the base radius, 2 pi r1 / z1, m (a consistency check of Table 1).
    pub base_pitch_from_radius_m: f64,
    /// s1 = (CR - 1) p_b: start of the mesh cycle to the lowest point of single-tooth contact, m.
    pub s1_m: f64,
    /// s2 = p_b: to the highest point of single-tooth contact, m.
    pub s2_m: f64,
    /// s_b = s2 / 2, m.
    pub sb_m: f64,
    /// s_c = s1 - s2 / 2, m.
    pub sc_m: f64,
    /// s_d = s1 + s2 / 2, m.
    pub sd_m: f64,
    /// Single-pair stiffness k_min = k0 / CR (Eq. 2), N/m; with `tooth-contact` the smallest
    /// value of the stiffness table.
    pub k_min_n_m: f64,
    /// Two-pair stiffness k_max = 2 k_min, N/m; with `tooth-contact` the largest value of the
    /// stiffness table.
    pub k_max_n_m: f64,
    /// k_m = (k_max + k_min) / 2, N/m.
    pub k_m_n_m: f64,
    /// Mean mesh stiffness k0, N/m.
    pub k0_n_m: f64,
    /// Mesh damping coefficient c (Eq. 5 on the configured basis), N s/m.
    pub damping_n_s_m: f64,
    /// Damping ratio of the coupled system, c / (2 sqrt(k0 m_e)).
    pub effective_damping_ratio: f64,
    /// Equivalent mass m_e, 1/m_e = r1^2/(I1+Ii) + r2^2/(I2+Io), kg.
    pub equivalent_mass_kg: f64,
    /// Static transmitted force F = m_e (r1 Ti/(I1+Ii) + r2 To/(I2+Io)), N.
    pub static_force_n: f64,
    /// Static deflection of the mesh F / k0, m.
    pub static_deflection_m: f64,
    /// Half backlash b, m.
    pub half_backlash_m: f64,
    /// Linear natural frequency f_n = sqrt(k0/m_e) / (2 pi), Hz.
    pub natural_frequency_hz: f64,
    /// Input speed whose mesh frequency equals f_n (primary resonance), rpm.
    pub primary_resonance_rpm: f64,
    /// Input speed with 2 f_m = f_n (first superharmonic), rpm.
    pub superharmonic_resonance_rpm: f64,
    /// Input speed with f_m = 2 f_n (principal parametric resonance), rpm.
    pub parametric_resonance_rpm: f64,
    /// Load torque To, N m.
    pub load_torque_n_m: f64,
}

impl Derived {
    /// Computes the derived quantities.
    pub fn of(cfg: &Config) -> Derived {
        Derived::with_table(cfg, None)
    }

    /// As [`Derived::of`], taking the `tooth-contact` table's extremes from `table` (the
    /// configuration's own, already built) instead of building it again.
    pub(crate) fn with_table(
        cfg: &Config,
        table: Option<&crate::stiffness::MeshStiffness>,
    ) -> Derived {
        let g = &cfg.gear;
        let m = &cfg.mesh;
        let pb = cfg.base_pitch_m();
        let cr = cfg.contact_ratio();
        let s1 = (cr - 1.0) * pb;
        let s2 = pb;
        let k0 = cfg.mean_stiffness_n_m();
        let (k_min, k_max) = if m.stiffness_model == StiffnessModel::ToothContact {
            match table {
                Some(st) => (st.min(), st.max()),
                None => {
                    let st = cfg.tooth_contact_stiffness();
                    (st.min(), st.max())
                }
            }
        } else {
            let k_min = k0 / cr;
            (k_min, 2.0 * k_min)
        };
        let (r1, r2) = (g.base_radius_pinion_m, g.base_radius_gear_m);
        let j1 = g.inertia_pinion_kg_m2 + g.inertia_driver_kg_m2;
        let j2 = g.inertia_gear_kg_m2 + g.inertia_load_kg_m2;
        let me = 1.0 / (r1 * r1 / j1 + r2 * r2 / j2);
        let basis_mass = match m.damping_basis {
            DampingBasis::GearInertias => {
                1.0 / (r1 * r1 / g.inertia_pinion_kg_m2 + r2 * r2 / g.inertia_gear_kg_m2)
            }
            DampingBasis::SystemInertias => me,
        };
        let c = 2.0 * m.damping_ratio * (k0 * basis_mass).sqrt();
        let to = cfg.load_torque_n_m();
        let f = me * (r1 * cfg.load.input_torque_n_m / j1 + r2 * to / j2);
        let fnat = (k0 / me).sqrt() / (2.0 * PI);
        let z = f64::from(g.teeth_pinion);
        let rpm_of_fm = |fm: f64| fm * 60.0 / z;
        Derived {
            base_pitch_m: pb,
            base_pitch_from_radius_m: 2.0 * PI * r1 / z,
            s1_m: s1,
            s2_m: s2,
            sb_m: s2 / 2.0,
            sc_m: s1 - s2 / 2.0,
            sd_m: s1 + s2 / 2.0,
            k_min_n_m: k_min,
            k_max_n_m: k_max,
            k_m_n_m: 0.5 * (k_max + k_min),
            k0_n_m: k0,
            damping_n_s_m: c,
            effective_damping_ratio: c / (2.0 * (k0 * me).sqrt()),
            equivalent_mass_kg: me,
            static_force_n: f,
            static_deflection_m: f / k0,
            half_backlash_m: 0.5 * cfg.backlash_m(),
            natural_frequency_hz: fnat,
            primary_resonance_rpm: rpm_of_fm(fnat),
            superharmonic_resonance_rpm: rpm_of_fm(fnat / 2.0),
            parametric_resonance_rpm: rpm_of_fm(2.0 * fnat),
            load_torque_n_m: to,
        }
    }
}

/// Input speed in rpm to rad/s.
pub fn rpm_to_rad_s(rpm: f64) -> f64 {
    rpm * 2.0 * PI / 60.0
}

/// Input speed in rad/s to rpm.
pub fn rad_s_to_rpm(rad_s: f64) -> f64 {
    rad_s * 60.0 / (2.0 * PI)
}

#[cfg(test)]
mod tests;
