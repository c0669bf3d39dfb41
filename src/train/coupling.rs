//! How one gear stage couples to its neighbours in a co-simulation (the FMU's and the node's
//! `coupling.*` parameters), and the train each coupling makes of the paper's pair.
//!
//! - `prescribed-speed` (default): the paper's model itself, speed commanded and torques in;
//!   it runs on the pair's own [`crate::Simulation`], so nothing changes for it.
//! - `flange`: bodies `input` (kinematic: angle and speed from upstream, at prescribed speed),
//!   `pinion` (I1 + Ii) and `gear` (I2 + Io, the load torque against it); an input shaft
//!   (stiffness, damping) from `input` to `pinion`; the mesh's phase follows the pinion's
//!   actual angle. The torque the input shaft draws is the input flange's torque.
//! - `torque-driven`: bodies `pinion` (input torque Ti) and `gear` (load torque To against
//!   it), free; the mesh's phase follows the pinion's actual angle.
//!
//! Stages chain by plain connections with alternating causality: stage k's output angle and
//! speed drive stage k+1's input flange, and stage k+1's input flange torque is stage k's load
//! torque. A chain of flange stages is the monolithic train with the same bodies, shafts and
//! meshes, up to the coupling's one-step delay.

use serde::{Deserialize, Serialize};

use super::{Body, Boundary, Law, Mesh, PhaseSource, Shaft, Train, TrainConfig};
use crate::error::ConfigError;
use crate::params::{Config, Method};
use crate::schema::train::{check_rows, COUPLING};

/// The coupling mode of a stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum CouplingMode {
    /// Input speed commanded, torques in: the paper's model.
    #[default]
    PrescribedSpeed,
    /// Input flange kinematic (angle, speed in; torque out) through an input shaft, output
    /// flange torque-driven (load torque in; angle, speed out).
    Flange,
    /// Torque in at both flanges, angles and speeds out.
    TorqueDriven,
}

/// How a stage's torque inputs vary within a communication step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Extrapolation {
    /// Held at the value set at the step's start (FMI's convention for inputs).
    #[default]
    Hold,
    /// Extrapolated linearly from the last two communication points: second-order coupling,
    /// so a chain's error falls with the step squared instead of the step (the first step,
    /// and any step after the input's time went back, holds).
    Linear,
}

/// A stage's coupling parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Coupling {
    /// The mode.
    pub mode: CouplingMode,
    /// Input shaft stiffness (flange mode), N m/rad.
    pub shaft_stiffness_n_m_rad: f64,
    /// Input shaft damping (flange mode), N m s/rad.
    pub shaft_damping_n_m_s_rad: f64,
    /// How the torque inputs vary within a step (flange and torque-driven modes).
    #[serde(default)]
    pub torque_extrapolation: Extrapolation,
}

impl Default for Coupling {
    /// Prescribed speed; for the flange mode an input shaft of 1e5 N m/rad and 5 N m s/rad
    /// (about 6 % of critical damping on the paper's pinion with the driver's inertia).
    fn default() -> Self {
        Coupling {
            mode: CouplingMode::PrescribedSpeed,
            shaft_stiffness_n_m_rad: 1e5,
            shaft_damping_n_m_s_rad: 5.0,
            torque_extrapolation: Extrapolation::Hold,
        }
    }
}

/// Where the stage's parts are among its train's bodies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StageBodies {
    /// The kinematic input flange (flange mode).
    pub input: Option<usize>,
    /// The pinion.
    pub pinion: usize,
    /// The gear (the output flange).
    pub gear: usize,
}

impl Coupling {
    /// Checks the coupling's rows (`coupling.*`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_rows(COUPLING, "coupling", self)
    }

    /// The bodies of the stage's train.
    pub fn bodies(&self) -> StageBodies {
        match self.mode {
            CouplingMode::Flange => StageBodies {
                input: Some(0),
                pinion: 1,
                gear: 2,
            },
            _ => StageBodies {
                input: None,
                pinion: 0,
                gear: 1,
            },
        }
    }

    /// The train of the pair `cfg` under this coupling, validated; `None` for
    /// `prescribed-speed`, which is the pair itself. The torques are `cfg`'s (Ti on the pinion
    /// when torque-driven, To against the gear). Errors name the coupling field, or the
    /// pair's field with its own path.
    pub fn stage(&self, cfg: &Config) -> Result<Option<TrainConfig>, ConfigError> {
        self.validate()?;
        cfg.validate()?;
        if self.mode == CouplingMode::PrescribedSpeed {
            return Ok(None);
        }
        if cfg.solver.method == Method::Exact {
            return Err(ConfigError::out_of_range(
                "solver.method",
                "\"exact\"",
                format!(
                    "rk5 or reference with coupling.mode = {:?} (the mesh phase follows the \
                     pinion's actual angle, so switch times depend on the motion)",
                    crate::schema::Choice::name(self.mode)
                ),
            ));
        }
        let teeth = crate::teeth::Teeth::of(cfg);
        if !teeth.uniform() {
            return Err(ConfigError::out_of_range(
                "coupling.mode",
                format!("\"{}\"", crate::schema::Choice::name(self.mode)),
                format!(
                    "prescribed-speed with teeth that differ or are modified (a fault, pitch \
                     errors, runout, relief or wear; the tooth period is {} mesh cycles): the \
                     stage's train models identical, unmodified teeth only",
                    teeth.period
                ),
            ));
        }
        let g = &cfg.gear;
        let body = |name: &str, inertia: f64, boundary: Option<Boundary>| Body {
            name: name.into(),
            inertia_kg_m2: inertia,
            boundary,
        };
        let pinion_j = g.inertia_pinion_kg_m2 + g.inertia_driver_kg_m2;
        let gear = body(
            "gear",
            g.inertia_gear_kg_m2 + g.inertia_load_kg_m2,
            Some(Boundary::torque(-cfg.load_torque_n_m())),
        );
        let (input, bodies, shafts) = match self.mode {
            CouplingMode::Flange => (
                "input",
                vec![
                    body(
                        "input",
                        pinion_j,
                        Some(Boundary {
                            law: Law::Speed,
                            ..Boundary::default()
                        }),
                    ),
                    body("pinion", pinion_j, None),
                    gear,
                ],
                vec![Shaft {
                    name: Some("input_shaft".into()),
                    from: "input".into(),
                    to: "pinion".into(),
                    stiffness_n_m_rad: self.shaft_stiffness_n_m_rad,
                    damping_n_m_s_rad: Some(self.shaft_damping_n_m_s_rad),
                    damping_ratio: None,
                }],
            ),
            _ => (
                "pinion",
                vec![
                    body(
                        "pinion",
                        pinion_j,
                        Some(Boundary::torque(cfg.load.input_torque_n_m)),
                    ),
                    gear,
                ],
                Vec::new(),
            ),
        };
        let t = TrainConfig {
            train: Train {
                input: Some(input.into()),
                body: bodies,
                shaft: shafts,
                mesh: vec![Mesh {
                    name: Some("mesh".into()),
                    driver: "pinion".into(),
                    driven: "gear".into(),
                    phase: PhaseSource::DriverAngle,
                    gear: g.clone(),
                    mesh: cfg.mesh.clone(),
                }],
            },
            solver: cfg.solver.clone(),
            sweep: cfg.sweep.clone(),
        };
        t.validate()?;
        Ok(Some(t))
    }
}

/// One flange stage of a chain ([`chain_stages`]): the pair's configuration and its coupling
/// (torque inputs extrapolated linearly, the chain's second-order coupling).
#[derive(Debug, Clone, PartialEq)]
pub struct ChainStage {
    /// The stage's pair: the mesh's `gear` and `mesh` tables, the driver's and load's lumped
    /// inertias making up the bodies' inertias, the train's solver, and torques in static
    /// balance with the chain's load.
    pub config: Config,
    /// Flange coupling with the shaft ahead of the stage.
    pub coupling: Coupling,
}

fn not_a_chain(why: String) -> ConfigError {
    ConfigError::out_of_range(
        "train",
        "(this train)",
        format!(
            "a chain of flange stages: input body at prescribed speed, then per mesh k a shaft \
             to pinion k, mesh k from pinion k to gear k, the last gear the only other \
             boundary (a constant torque); {why}"
        ),
    )
}

/// The flange stages a chain train is made of, in order: the input body (law `speed`), then
/// for every mesh a shaft from the previous stage's gear (the input for the first) to the
/// mesh's driver, the mesh to its driven gear, and a constant torque on the last gear only.
/// Chained by plain connections (stage k's output angle and speed into stage k+1's input
/// flange, stage k+1's input flange torque into stage k's load torque), the stages simulate
/// this train. Each stage's lumped inertias are the body's inertia less the mesh table's gear
/// inertia (so a table's inertias must not exceed its bodies'), its shaft damping the
/// train's coefficient (a damping ratio converted as the train does), and its load torque
/// the static one from downstream. Errors say which part of the chain is missing.
pub fn chain_stages(t: &TrainConfig) -> Result<Vec<ChainStage>, ConfigError> {
    t.validate()?;
    let tr = &t.train;
    let idx = |name: &str| tr.body_index(name).unwrap_or(usize::MAX);
    let input = tr.input_index();
    if tr.body[input].boundary.as_ref().map(|b| b.law) != Some(Law::Speed) {
        return Err(not_a_chain(
            "the input body is not at prescribed speed".into(),
        ));
    }
    if tr.mesh.is_empty()
        || tr.shaft.len() != tr.mesh.len()
        || tr.body.len() != 1 + 2 * tr.mesh.len()
    {
        return Err(not_a_chain(format!(
            "it has {} bodies, {} shafts and {} meshes",
            tr.body.len(),
            tr.shaft.len(),
            tr.mesh.len()
        )));
    }
    let mut upstream = input;
    let mut stages = Vec::new();
    for (k, m) in tr.mesh.iter().enumerate() {
        let (p, g) = (idx(&m.driver), idx(&m.driven));
        let s = &tr.shaft[k];
        let (a, b) = (idx(&s.from), idx(&s.to));
        if !((a == upstream && b == p) || (b == upstream && a == p)) {
            return Err(not_a_chain(format!(
                "shaft {} does not join {:?} to mesh {}'s driver {:?}",
                k + 1,
                tr.body[upstream].name,
                k + 1,
                m.driver
            )));
        }
        let last = k + 1 == tr.mesh.len();
        let law = tr.body[g].boundary.as_ref().map(|b| b.law);
        let ok = tr.body[p].boundary.is_none()
            && if last {
                law == Some(Law::Torque)
            } else {
                law.is_none()
            };
        if !ok {
            return Err(not_a_chain(format!(
                "mesh {}'s bodies have the wrong boundaries",
                k + 1
            )));
        }
        let (jp, jg) = (tr.body[p].inertia_kg_m2, tr.body[g].inertia_kg_m2);
        let mut gear = m.gear.clone();
        gear.inertia_driver_kg_m2 = jp - gear.inertia_pinion_kg_m2;
        gear.inertia_load_kg_m2 = jg - gear.inertia_gear_kg_m2;
        if gear.inertia_driver_kg_m2 < 0.0 || gear.inertia_load_kg_m2 < 0.0 {
            return Err(not_a_chain(format!(
                "mesh {}'s gear table inertias exceed its bodies' inertias",
                k + 1
            )));
        }
        let c = s.damping_coefficient(tr.body[a].inertia_kg_m2, tr.body[b].inertia_kg_m2);
        let config = Config {
            gear,
            mesh: m.mesh.clone(),
            solver: t.solver.clone(),
            sweep: t.sweep.clone(),
            ..Config::default()
        };
        stages.push(ChainStage {
            config,
            coupling: Coupling {
                mode: CouplingMode::Flange,
                shaft_stiffness_n_m_rad: s.stiffness_n_m_rad,
                shaft_damping_n_m_s_rad: c,
                torque_extrapolation: Extrapolation::Linear,
            },
        });
        upstream = g;
    }
    // Torques from downstream: the last gear's load, then through each stage's ratio.
    let last = tr.body[upstream]
        .boundary
        .as_ref()
        .and_then(|b| b.torque_n_m)
        .unwrap_or(0.0);
    let mut load = -last;
    for st in stages.iter_mut().rev() {
        let g = &st.config.gear;
        let input = load * g.base_radius_pinion_m / g.base_radius_gear_m;
        st.config.load.load_torque_n_m = Some(load);
        st.config.load.input_torque_n_m = input;
        load = input;
    }
    for (k, st) in stages.iter().enumerate() {
        st.coupling
            .stage(&st.config)
            .map_err(|e| e.prefixed(&format!("stage {}", k + 1)))?;
    }
    Ok(stages)
}
