//! What the node simulates: the paper's pair at prescribed speed ([`Plant`]), or a train
//! ([`TrainPlant`]): a train file, one flange stage of a chain train, or the pair in the
//! flange coupling. [`Model::build`] chooses from the settings; the loop drives either through
//! the same calls.

use gearphase::train::coupling::{chain_stages, CouplingMode};

use crate::params::Settings;
use crate::plant::{Limits, Plant, Rejected, Reset};
use crate::train_plant::TrainPlant;

/// The simulated model.
pub enum Model {
    /// The pair at prescribed speed.
    Pair(Box<Plant>),
    /// A train or a flange stage.
    Train(Box<TrainPlant>),
}

impl Model {
    /// The model the settings describe: `config_file` a train file (its stage `chain_stage` as
    /// a flange stage when that is not 0), else the pair, in the flange coupling when
    /// `coupling.mode` says so. Errors name the setting.
    pub fn build(s: &Settings, limits: Limits) -> Result<Model, String> {
        let flange = s.node.coupling.mode == CouplingMode::Flange;
        let k = s.node.chain_stage;
        if s.train.is_some() && s.config != gearphase::Config::default() {
            return Err(
                "the model's parameters (-p gear..., mesh..., solver..., load...) do not apply \
                 with a train file as config_file: the file is the model"
                    .into(),
            );
        }
        match &s.train {
            Some(t) if k > 0 => {
                let stages = chain_stages(t).map_err(|e| format!("chain_stage {k}: {e}"))?;
                let Some(st) = stages.get(k as usize - 1) else {
                    return Err(format!(
                        "chain_stage {k}: the train has {} stages",
                        stages.len()
                    ));
                };
                let tc = st
                    .coupling
                    .stage(&st.config)
                    .map_err(|e| format!("chain_stage {k}: {e}"))?
                    .ok_or_else(|| format!("chain_stage {k}: not a flange stage"))?;
                TrainPlant::new(&tc, true, limits).map(|p| Model::Train(Box::new(p)))
            }
            Some(t) => TrainPlant::new(t, flange, limits)
                .map(|p| Model::Train(Box::new(p)))
                .map_err(|e| format!("config_file: {e}")),
            None if k > 0 => Err(format!(
                "chain_stage {k} needs a chain train file as config_file"
            )),
            None if flange => {
                let tc = s
                    .node
                    .coupling
                    .stage(&s.config)
                    .map_err(|e| e.to_string())?
                    .ok_or("coupling.mode = flange gave no stage")?;
                TrainPlant::new(&tc, true, limits).map(|p| Model::Train(Box::new(p)))
            }
            None => Plant::new(&s.config, limits).map(|p| Model::Pair(Box::new(p))),
        }
    }

    /// Whether this is a train (model parameters fixed at start-up).
    pub fn is_train(&self) -> bool {
        matches!(self, Model::Train(_))
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        match self {
            Model::Pair(p) => p.time_s(),
            Model::Train(p) => p.time_s(),
        }
    }

    /// The internal step, s.
    pub fn step_s(&self) -> f64 {
        match self {
            Model::Pair(p) => p.step_s(),
            Model::Train(p) => p.step_s(),
        }
    }

    /// Steps to `t_s` (see [`Plant::advance_to`]).
    pub fn advance_to(&mut self, t_s: f64) -> Result<(), Reset> {
        match self {
            Model::Pair(p) => p.advance_to(t_s),
            Model::Train(p) => p.advance_to(t_s),
        }
    }

    /// ResetSimulation of time and/or state.
    pub fn reset(&mut self, time: bool, state: bool) {
        match self {
            Model::Pair(p) => p.reset(time, state),
            Model::Train(p) => p.reset(time, state),
        }
    }

    /// New command limits.
    pub fn set_limits(&mut self, l: Limits) {
        match self {
            Model::Pair(p) => p.set_limits(l),
            Model::Train(p) => p.set_limits(l),
        }
    }

    /// Sample collection for `~/dte_batch` on or off.
    pub fn set_batch(&mut self, on: bool) {
        match self {
            Model::Pair(p) => p.set_batch(on),
            Model::Train(p) => p.set_batch(on),
        }
    }

    /// Samples dropped from `~/dte_batch`.
    pub fn batch_dropped(&self) -> u64 {
        match self {
            Model::Pair(p) => p.batch_dropped(),
            Model::Train(p) => p.batch_dropped(),
        }
    }

    /// `~/cmd_speed`.
    pub fn command_speed(&mut self, v: f64) -> Result<(), Rejected> {
        match self {
            Model::Pair(p) => p.command_speed(v),
            Model::Train(p) => p.command_speed(v),
        }
    }

    /// `~/cmd_torque`.
    pub fn command_torque(&mut self, v: f64) -> Result<(), Rejected> {
        match self {
            Model::Pair(p) => p.command_torque(v),
            Model::Train(p) => p.command_torque(v),
        }
    }

    /// `~/cmd_load_torque`.
    pub fn command_load_torque(&mut self, v: f64) -> Result<(), Rejected> {
        match self {
            Model::Pair(p) => p.command_load_torque(v),
            Model::Train(p) => p.command_load_torque(v),
        }
    }

    /// The commanded input speed, rad/s.
    pub fn speed_rad_s(&self) -> f64 {
        match self {
            Model::Pair(p) => p.commands().speed_rad_s,
            Model::Train(p) => p.speed_rad_s(),
        }
    }

    /// The input torque in force (NaN for a train: its input is at prescribed speed).
    pub fn input_torque_n_m(&self) -> f64 {
        match self {
            Model::Pair(p) => p.commands().input_torque_n_m,
            Model::Train(_) => f64::NAN,
        }
    }
}
