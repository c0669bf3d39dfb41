//! A small in-process master for a chain of GearPair instances in the flange coupling (the
//! stages of [`gearphase::train::coupling::chain_stages`]): the same plain connections a
//! master that connects FMUs makes, exchanged in Gauss-Seidel order (stage k+1's input flange
//! from stage k's output, then stage k's load from stage k+1's input flange torque, a direct
//! feedthrough), then every stage steps. For tests, benchmarks and Rust users who want the
//! chained stages without an external master.

use gearphase::train::coupling::ChainStage;

use crate::instance::{Instance, Status};
use crate::vars::{Causality, Params, Role, VARIABLES};

/// Why a chain could not be built or stepped: the stage and time where it happened, and the
/// call or variable that failed with its status.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainError {
    /// The stage, from 1, when one stage failed.
    pub stage: Option<usize>,
    /// The communication time, s, when a step failed.
    pub time_s: Option<f64>,
    /// What failed and how (the call or variable and the instance's status).
    pub what: String,
}

impl ChainError {
    fn at_stage(mut self, k: usize) -> ChainError {
        self.stage = Some(k + 1);
        self
    }
}

impl From<String> for ChainError {
    fn from(what: String) -> ChainError {
        ChainError {
            stage: None,
            time_s: None,
            what,
        }
    }
}

impl std::fmt::Display for ChainError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(k) = self.stage {
            write!(f, "stage {k}")?;
            if let Some(t) = self.time_s {
                write!(f, " at t = {t}")?;
            }
            write!(f, ": ")?;
        }
        write!(f, "{}", self.what)
    }
}

impl std::error::Error for ChainError {}

/// Chained stages and their communication step.
pub struct Chain {
    stages: Vec<Instance>,
    h: f64,
    time: f64,
    /// The exchanged variables, looked up once: output angle, output speed, input angle,
    /// input speed, load torque, input flange torque.
    vrs: [(u32, crate::vars::Kind); 6],
}

/// The variables the exchange moves, in [`Chain`]'s `vrs` order.
const EXCHANGED: [&str; 6] = [
    "output_angle",
    "output_speed",
    "input_angle",
    "input_speed",
    "load_torque",
    "input_flange_torque",
];

fn set_vr(i: &mut Instance, (vr, kind): (u32, crate::vars::Kind), x: f64) -> Result<(), String> {
    check(
        i.set(&[vr], kind, &[x]),
        &format!("setting value reference {vr} = {x}"),
    )
}

fn get_vr(i: &mut Instance, (vr, kind): (u32, crate::vars::Kind)) -> Result<f64, String> {
    let mut out = [f64::NAN];
    check(
        i.get(&[vr], kind, &mut out),
        &format!("reading value reference {vr}"),
    )?;
    Ok(out[0])
}

fn var(name: &str) -> Result<(u32, crate::vars::Kind), String> {
    VARIABLES
        .iter()
        .find(|v| v.name == name)
        .map(|v| (v.vr, v.kind))
        .ok_or_else(|| format!("no variable {name}"))
}

fn check(s: Status, what: &str) -> Result<(), String> {
    if s == Status::Ok {
        Ok(())
    } else {
        Err(format!("{what}: {s:?}"))
    }
}

/// Sets variable `name` of `i`.
fn set(i: &mut Instance, name: &str, x: f64) -> Result<(), String> {
    set_vr(i, var(name)?, x).map_err(|e| format!("{name}: {e}"))
}

/// Reads variable `name` of `i`.
fn get(i: &mut Instance, name: &str) -> Result<f64, String> {
    get_vr(i, var(name)?).map_err(|e| format!("{name}: {e}"))
}

impl Chain {
    /// Initialised instances of `stages`, the head at input speed `speed` rad/s (each stage at
    /// its ratio of it, every input flange where its upstream output is), communicating every
    /// `h` s. Errors name the stage and the call that failed.
    pub fn new(stages: &[ChainStage], speed: f64, h: f64) -> Result<Chain, ChainError> {
        let mut out: Vec<Instance> = Vec::new();
        let (mut w, mut angle) = (speed, 0.0);
        for (k, st) in stages.iter().enumerate() {
            let at = |e: String| ChainError::from(e).at_stage(k);
            let mut i = Instance::new(&format!("stage{}", k + 1), Box::new(|_, _, _| {}), false);
            check(i.setup_experiment(0.0, None), "setup").map_err(at)?;
            check(i.enter_initialization(), "initialization").map_err(at)?;
            let params = Params::from_config(&st.config, st.coupling);
            for v in VARIABLES.iter() {
                if let (Causality::Parameter, Role::Param(p)) = (v.causality, v.role) {
                    check(i.set(&[v.vr], v.kind, &[params.get(p)]), &v.name).map_err(at)?;
                }
            }
            set(&mut i, "input_speed", w).map_err(at)?;
            set(&mut i, "input_angle", angle).map_err(at)?;
            set(&mut i, "load_torque", st.config.load_torque_n_m()).map_err(at)?;
            angle = get(&mut i, "output_angle").map_err(at)?;
            let g = &st.config.gear;
            w *= g.base_radius_pinion_m / g.base_radius_gear_m;
            out.push(i);
        }
        for (k, i) in out.iter_mut().enumerate() {
            check(i.exit_initialization(), "exit initialization")
                .map_err(|e| ChainError::from(e).at_stage(k))?;
        }
        let mut vrs = [(0, crate::vars::Kind::Real); 6];
        for (v, name) in vrs.iter_mut().zip(EXCHANGED) {
            *v = var(name)?;
        }
        Ok(Chain {
            stages: out,
            h,
            time: 0.0,
            vrs,
        })
    }

    /// One communication step: the exchange, then every stage steps. An error names the stage
    /// (a diverged stage reports fmi2Error).
    pub fn step(&mut self) -> Result<(), ChainError> {
        for k in 1..self.stages.len() {
            let (up, down) = self.stages.split_at_mut(k);
            let (s1, s2) = (&mut up[k - 1], &mut down[0]);
            let [out_angle, out_speed, in_angle, in_speed, load, flange] = self.vrs;
            set_vr(s2, in_angle, get_vr(s1, out_angle)?)?;
            set_vr(s2, in_speed, get_vr(s1, out_speed)?)?;
            set_vr(s1, load, get_vr(s2, flange)?)?;
        }
        for (k, s) in self.stages.iter_mut().enumerate() {
            check(s.do_step(self.time, self.h), "doStep").map_err(|e| ChainError {
                stage: Some(k + 1),
                time_s: Some(self.time),
                what: e,
            })?;
        }
        self.time += self.h;
        Ok(())
    }

    /// Sets the head's input speed, rad/s (held from the next step on; its angle integrates it).
    pub fn set_speed(&mut self, speed: f64) -> Result<(), ChainError> {
        let head = self.stages.first_mut().ok_or("no stages".to_string())?;
        Ok(set(head, "input_speed", speed)?)
    }

    /// Variable `name` of stage `k` (from 0).
    pub fn get(&mut self, k: usize, name: &str) -> Result<f64, ChainError> {
        let i = self
            .stages
            .get_mut(k)
            .ok_or_else(|| format!("no stage {}", k + 1))?;
        get(i, name).map_err(|e| ChainError::from(e).at_stage(k))
    }

    /// Communication time now, s.
    pub fn time(&self) -> f64 {
        self.time
    }
}
