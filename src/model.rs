//! The equations of motion (Eq. 3 with backlash Eq. 4 and damping Eq. 5), in the coordinates
//! the simulator integrates.
//!
//! Eq. 3 for the two gears is solved exactly in modal coordinates: the dynamic transmission
//! error `x = r1 theta1 - r2 theta2` and the rigid-body coordinate
//! `q = J1 theta1 / r1 + J2 theta2 / r2` (J1 = I1 + Ii, J2 = I2 + Io). Subtracting and adding
//! the two lines of Eq. 3 gives
//!
//! ```text
//! m_e x'' + c x' + k(t) beta(x) = F,   1/m_e = r1^2/J1 + r2^2/J2,  F = m_e (r1 Ti/J1 + r2 To/J2)
//! q''                           = Ti/r1 - To/r2
//! ```
//!
//! The second line does not involve the mesh, so only `(x, x')` needs a numerical integrator;
//! `q` is integrated in closed form and `theta1, theta2` follow by inverting the linear map.
//! With the paper's `To = (r2/r1) Ti`, q'' = 0.

use std::sync::Arc;

use crate::error::ConfigError;
use crate::params::{Config, DampingWhen, Derived};
use crate::stiffness::MeshStiffness;

/// Which flank is in contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Contact {
    /// x > b: drive-side contact.
    DriveSide,
    /// |x| <= b: the teeth are separated (inside the backlash).
    Separated,
    /// x < -b: back-side contact.
    BackSide,
}

impl Contact {
    /// The FMI/ROS integer code: 1 drive side, 0 separated, -1 back side.
    pub fn code(self) -> i32 {
        match self {
            Contact::DriveSide => 1,
            Contact::Separated => 0,
            Contact::BackSide => -1,
        }
    }
}

/// The backlash function beta(x) of Eq. 4 for half backlash `b`, m: `x - b` above b, `x + b`
/// below -b, 0 between (every mesh of every model uses it).
#[inline(always)]
pub fn beta(x: f64, b: f64) -> f64 {
    if x > b {
        x - b
    } else if x < -b {
        x + b
    } else {
        0.0
    }
}

/// A validated configuration compiled into the constants the equations of motion use.
#[derive(Debug, Clone)]
pub struct Model {
    cfg: Config,
    derived: Derived,
    stiffness: Arc<MeshStiffness>,
    /// With a fault that appears later: its onset time, s, and the table before it.
    before_onset: Option<(f64, Arc<MeshStiffness>)>,
    /// Half backlash b, m.
    pub(crate) b: f64,
    /// Damping coefficient c, N s/m.
    pub(crate) c: f64,
    /// 1 / m_e, 1/kg.
    pub(crate) inv_me: f64,
    /// Whether damping acts while separated.
    pub(crate) damp_separated: bool,
    pub(crate) r1: f64,
    pub(crate) r2: f64,
    pub(crate) j1: f64,
    pub(crate) j2: f64,
    pub(crate) teeth: f64,
    /// Whether the teeth differ, are modified or change at a fault's onset: the solvers then
    /// take the per-tooth paths (the table in force, its springs); otherwise the paper's.
    pub(crate) per_tooth: bool,
    /// Whether RK5 caches maps of steps whose stages fall in different stiffness segments (the
    /// tabulated `tooth-contact` stiffness, finer than a step); the other models keep the
    /// single-segment cache only, so their results stay bit for bit.
    pub(crate) staged_maps: bool,
}

impl Model {
    /// Validates `cfg` and compiles it.
    pub fn new(cfg: &Config) -> Result<Model, ConfigError> {
        cfg.validate()?;
        let healthy = MeshStiffness::new(cfg);
        let d = crate::params::Derived::with_table(cfg, Some(&healthy));
        let before_onset = if cfg.fault.onset_s > 0.0 && !crate::teeth::Teeth::of(cfg).fault_free()
        {
            let mut no_fault = cfg.clone();
            no_fault.fault = Default::default();
            Some((
                cfg.fault.onset_s,
                Arc::new(crate::teeth::table(&no_fault, healthy.clone())?),
            ))
        } else {
            None
        };
        let stiffness = Arc::new(crate::teeth::table(cfg, healthy)?);
        let uniform = stiffness.springs().is_none();
        let g = &cfg.gear;
        Ok(Model {
            stiffness,
            b: d.half_backlash_m,
            c: d.damping_n_s_m,
            inv_me: 1.0 / d.equivalent_mass_kg,
            damp_separated: cfg.mesh.damping_when == DampingWhen::Always,
            r1: g.base_radius_pinion_m,
            r2: g.base_radius_gear_m,
            j1: g.inertia_pinion_kg_m2 + g.inertia_driver_kg_m2,
            j2: g.inertia_gear_kg_m2 + g.inertia_load_kg_m2,
            teeth: f64::from(g.teeth_pinion),
            staged_maps: uniform
                && cfg.mesh.stiffness_model == crate::params::StiffnessModel::ToothContact,
            derived: d,
            per_tooth: !uniform || before_onset.is_some(),
            before_onset,
            cfg: cfg.clone(),
        })
    }

    /// The mesh table in force at time `time_s`: the configured one, or the one without the
    /// fault before `fault.onset_s`.
    #[inline(always)]
    pub fn table_at(&self, time_s: f64) -> &MeshStiffness {
        match &self.before_onset {
            Some((onset, before)) if time_s < *onset => before,
            _ => &self.stiffness,
        }
    }

    /// Which table is in force at `time_s`: 0 before the fault's onset, 1 from it (always 1
    /// without one).
    #[inline(always)]
    pub fn table_index(&self, time_s: f64) -> u8 {
        match &self.before_onset {
            Some((onset, _)) if time_s < *onset => 0,
            _ => 1,
        }
    }

    /// The configuration this model was built from.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// Derived quantities of the configuration.
    pub fn derived(&self) -> &Derived {
        &self.derived
    }

    /// The tabulated mesh stiffness.
    pub fn stiffness(&self) -> &MeshStiffness {
        &self.stiffness
    }

    /// Half backlash b, m.
    pub fn half_backlash_m(&self) -> f64 {
        self.b
    }

    /// Backlash function beta(x) of Eq. 4, m.
    #[inline(always)]
    pub fn beta(&self, x: f64) -> f64 {
        beta(x, self.b)
    }

    /// Contact state at DTE `x`.
    pub fn contact(&self, x: f64) -> Contact {
        if x > self.b {
            Contact::DriveSide
        } else if x < -self.b {
            Contact::BackSide
        } else {
            Contact::Separated
        }
    }

    /// Damping coefficient acting at DTE `x`, N s/m.
    #[inline(always)]
    pub fn damping_at(&self, x: f64) -> f64 {
        if self.damp_separated || x.abs() > self.b {
            self.c
        } else {
            0.0
        }
    }

    /// Mesh force `k beta(x) + c x'` (the force of Eq. 3 on the teeth), N.
    pub fn mesh_force(&self, k: f64, x: f64, v: f64) -> f64 {
        k * self.beta(x) + self.damping_at(x) * v
    }

    /// Mesh force on stiffness segment `index` at DTE `x` and its rate `v`, N: `k beta(x) +
    /// c x'` with identical teeth; with teeth that differ, the pairs in contact as parallel
    /// springs, `sum_p k_p beta(x - e_p)`, damped while any pair touches.
    pub fn mesh_force_at(&self, index: usize, x: f64, v: f64) -> f64 {
        self.mesh_force_in(&self.stiffness, index, x, v)
    }

    /// [`Model::mesh_force_at`] on table `st` (one of this model's, [`Model::table_at`]).
    pub fn mesh_force_in(&self, st: &MeshStiffness, index: usize, x: f64, v: f64) -> f64 {
        let seg = &st.segments()[index];
        match st.springs() {
            None => self.mesh_force(seg.k_n_m, x, v),
            Some(sp) => {
                let (_, _, _, k, g) = sp.region(st.value_id(index), x);
                let c = if k > 0.0 || self.damp_separated {
                    self.c
                } else {
                    0.0
                };
                k * x - g + c * v
            }
        }
    }

    /// Contact state on stiffness segment `index` at DTE `x`: with teeth that differ,
    /// separated while no pair touches, else the side of the pairs' mean error `e`.
    pub fn contact_at(&self, index: usize, x: f64) -> Contact {
        self.contact_in(&self.stiffness, index, x)
    }

    /// [`Model::contact_at`] on table `st`.
    pub fn contact_in(&self, st: &MeshStiffness, index: usize, x: f64) -> Contact {
        let seg = &st.segments()[index];
        match st.springs() {
            None => self.contact(x),
            Some(sp) => {
                let (_, _, _, k, _) = sp.region(st.value_id(index), x);
                if k == 0.0 {
                    Contact::Separated
                } else if x >= seg.te_m {
                    Contact::DriveSide
                } else {
                    Contact::BackSide
                }
            }
        }
    }

    /// Static equilibrium DTE on stiffness segment `index` under force F, m.
    pub fn static_dte_at(&self, index: usize, force: f64) -> f64 {
        self.static_dte_in(&self.stiffness, index, force)
    }

    /// [`Model::static_dte_at`] on table `st`.
    pub fn static_dte_in(&self, st: &MeshStiffness, index: usize, force: f64) -> f64 {
        let seg = &st.segments()[index];
        let fallback = || self.static_dte(force, st.cycle_mean()) + seg.te_m;
        match st.springs() {
            None => self.static_dte(force, seg.k_n_m),
            Some(sp) if force == 0.0 => sp.free_point(st.value_id(index)).unwrap_or(seg.te_m),
            Some(sp) => sp
                .static_dte(st.value_id(index), force)
                .unwrap_or_else(fallback),
        }
    }

    /// Static force F on the mesh line for torques Ti and To, N.
    pub fn static_force(&self, ti: f64, to: f64) -> f64 {
        (self.r1 * ti / self.j1 + self.r2 * to / self.j2) / self.inv_me
    }

    /// Rigid-body acceleration q'' for torques Ti and To, kg m/s^2.
    pub fn rigid_acceleration(&self, ti: f64, to: f64) -> f64 {
        ti / self.r1 - to / self.r2
    }

    /// Mesh frequency (cycles per second) at input speed `omega` rad/s: z1 omega / (2 pi).
    pub fn mesh_frequency_hz(&self, omega_rad_s: f64) -> f64 {
        self.teeth * omega_rad_s / std::f64::consts::TAU
    }

    /// Gear angles (theta1, theta2) from the modal coordinates (x, q).
    #[inline]
    pub fn thetas(&self, x: f64, q: f64) -> (f64, f64) {
        let det = self.r1 * self.j2 / self.r2 + self.r2 * self.j1 / self.r1;
        (
            (x * self.j2 / self.r2 + self.r2 * q) / det,
            (self.r1 * q - x * self.j1 / self.r1) / det,
        )
    }

    /// Modal coordinates (x, q) from the gear angles (theta1, theta2).
    pub fn modal(&self, theta1: f64, theta2: f64) -> (f64, f64) {
        (
            self.r1 * theta1 - self.r2 * theta2,
            self.j1 * theta1 / self.r1 + self.j2 * theta2 / self.r2,
        )
    }

    /// Static equilibrium DTE under force F at stiffness k: b + F/k for F > 0, -b + F/k for
    /// F < 0, 0 without load, m.
    pub fn static_dte(&self, force: f64, k: f64) -> f64 {
        if force > 0.0 {
            self.b + force / k
        } else if force < 0.0 {
            -self.b + force / k
        } else {
            0.0
        }
    }
}
