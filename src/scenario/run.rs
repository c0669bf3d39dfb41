//! Running a case: a [`Target`] (the core's pair or train here; an FMU or the ROS node in the
//! front ends) driven from static equilibrium, inputs applied at every `step_s` from their
//! timelines (held in between), samples taken at the same instants, then the verdicts.
//! Every target goes through [`run_on`], so the sampling, the timelines and the judging are
//! one code for all of them.

use crate::scenario::{Case, Verdict};
use crate::train::{Law, TrainSim};

/// A case's run: the recorded signals and the verdicts.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseRun {
    /// Column names: `time`, the recorded and asserted signals, the driven inputs, and
    /// `input_speed` when the target has it.
    pub columns: Vec<String>,
    /// One row per sample (time 0 included), in column order.
    pub rows: Vec<Vec<f64>>,
    /// The verdicts, in the case's order.
    pub verdicts: Vec<Verdict>,
    /// Why the run stopped early (divergence, a refused input or call), if it did.
    pub error: Option<String>,
}

impl CaseRun {
    /// Every assertion passed and the run completed.
    pub fn passed(&self) -> bool {
        self.error.is_none() && self.verdicts.iter().all(|v| v.pass)
    }
}

/// Why a target refused a call of a case's run; the case's error is its `Display`.
#[derive(Debug)]
pub enum TargetError {
    /// A bound name that is not one of the target's inputs (`as_input`) or signals.
    Unknown {
        /// The name.
        name: String,
        /// Whether it was bound as a driven input.
        as_input: bool,
    },
    /// The core's model refused an input, or diverged.
    Sim(crate::SimError),
    /// An external target's own error (an FMU call's status, a node that did not answer),
    /// kept as it is.
    External(Box<dyn std::error::Error + Send + Sync>),
    /// The error at time `t_s` of the run.
    At {
        /// The sample instant, s.
        t_s: f64,
        /// What went wrong there.
        error: Box<TargetError>,
    },
}

impl TargetError {
    /// An external target's error.
    pub fn external(e: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> TargetError {
        TargetError::External(e.into())
    }

    /// This error at time `t_s`.
    pub fn at(self, t_s: f64) -> TargetError {
        TargetError::At {
            t_s,
            error: Box::new(self),
        }
    }
}

impl std::fmt::Display for TargetError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TargetError::Unknown {
                name,
                as_input: true,
            } => write!(f, "{name} is not an input"),
            TargetError::Unknown { name, .. } => write!(f, "unknown signal {name}"),
            TargetError::Sim(e) => write!(f, "{e}"),
            TargetError::External(e) => write!(f, "{e}"),
            TargetError::At { t_s, error } => write!(f, "t = {t_s} s: {error}"),
        }
    }
}

impl std::error::Error for TargetError {}

impl From<crate::SimError> for TargetError {
    fn from(e: crate::SimError) -> TargetError {
        TargetError::Sim(e)
    }
}

/// A system a case drives. [`run_on`] calls [`Target::bind`] once, then at every sample
/// instant `t = k step_s`: [`Target::set_inputs`] (at `t = 0`, and whenever a driven input
/// changes), [`Target::read`], and [`Target::advance`] to the next instant. An error ends the
/// run; its `Display` is the case's error.
pub trait Target {
    /// Binds the driven inputs and the signals to read, by name (names the scenario was
    /// validated against).
    fn bind(&mut self, inputs: &[String], signals: &[String]) -> Result<(), TargetError>;
    /// Sets the driven inputs (in bind order) at time `t`.
    fn set_inputs(&mut self, t: f64, values: &[f64]) -> Result<(), TargetError>;
    /// Reads the bound signals (in bind order) now.
    fn read(&mut self, out: &mut [f64]) -> Result<(), TargetError>;
    /// Advances from `t` by `dt` (a whole number of the model's solver steps).
    fn advance(&mut self, t: f64, dt: f64) -> Result<(), TargetError>;
    /// Whether the target has signal `name` (to record `input_speed` for orders).
    fn has(&self, name: &str) -> bool;
    /// The driving gear's tooth count, for orders (NaN when unknown).
    fn teeth(&self) -> f64;
}

/// What a signal of the core's target reads (or an input sets).
#[derive(Debug, Clone, Copy)]
enum CoreSignal {
    Speed,
    BodyTorque(usize),
    /// The pair's load torque To: the gear's torque with its sign turned (the load acts
    /// against the rotation).
    LoadTorque,
    /// Mesh `g`'s field `f` of [`super::MESH_SIGNALS`].
    Mesh(usize, usize),
    Phase(usize),
    Shaft(usize),
    Angle(usize),
    BodySpeed(usize),
}

/// The core's model, a train (the paper's pair is a two-body train on the pair kernel), with
/// its names as the FMU of its kind gives them: GearPair.fmu's for the pair, GearTrain.fmu's
/// for a train. Every torque input is set at each input change, the speed when it changed.
struct CoreTarget {
    sim: TrainSim,
    /// GearPair.fmu's names (`dte`, `input_torque`, `load_torque`, ...) rather than the
    /// train's (`<mesh>.dte`, `<body>.torque`, ...).
    pair_names: bool,
    /// Inputs in force: the input speed, then every body's constant torque (NaN for a body
    /// without a torque law).
    speed: f64,
    torques: Vec<f64>,
    driven: Vec<CoreSignal>,
    signals: Vec<CoreSignal>,
    teeth: f64,
    /// Whether the torques have been set once.
    applied: bool,
    /// The last interval advanced and its number of solver steps.
    per: (f64, u64),
}

impl CoreTarget {
    fn new(sim: TrainSim, pair_names: bool) -> CoreTarget {
        let tr = &sim.model().config().train;
        let torques = tr
            .body
            .iter()
            .map(|b| match &b.boundary {
                Some(bc) if bc.law == Law::Torque => bc.torque_n_m.unwrap_or(0.0),
                _ => f64::NAN,
            })
            .collect();
        let teeth = tr
            .mesh
            .first()
            .map_or(f64::NAN, |m| m.gear.teeth_pinion as f64);
        CoreTarget {
            sim,
            pair_names,
            speed: 0.0,
            torques,
            driven: Vec::new(),
            signals: Vec::new(),
            teeth,
            applied: false,
            per: (f64::NAN, 0),
        }
    }

    fn resolve(&self, name: &str) -> Option<CoreSignal> {
        use crate::train::identifier as id;
        if name == "input_speed" {
            return Some(CoreSignal::Speed);
        }
        if self.pair_names {
            return match name {
                "input_torque" => Some(CoreSignal::BodyTorque(0)),
                "load_torque" => Some(CoreSignal::LoadTorque),
                "mesh_phase" => Some(CoreSignal::Phase(0)),
                _ => super::MESH_SIGNALS
                    .iter()
                    .position(|f| *f == name)
                    .map(|f| CoreSignal::Mesh(0, f)),
            };
        }
        let t = &self.sim.model().config().train;
        let (head, field) = name.rsplit_once('.')?;
        for (i, b) in t.body.iter().enumerate() {
            if id(&b.name) == head {
                match field {
                    "torque" if !self.torques[i].is_nan() => {
                        return Some(CoreSignal::BodyTorque(i))
                    }
                    "angle" => return Some(CoreSignal::Angle(i)),
                    "speed" => return Some(CoreSignal::BodySpeed(i)),
                    _ => {}
                }
            }
        }
        for g in 0..t.mesh.len() {
            if id(&t.mesh_name(g)) == head {
                if let Some(f) = super::MESH_SIGNALS.iter().position(|f| *f == field) {
                    return Some(CoreSignal::Mesh(g, f));
                }
            }
        }
        (0..t.shaft.len())
            .find(|&s| field == "torque" && id(&t.shaft_name(s)) == head)
            .map(CoreSignal::Shaft)
    }
}

impl Target for CoreTarget {
    fn bind(&mut self, inputs: &[String], signals: &[String]) -> Result<(), TargetError> {
        let r = |n: &String, as_input: bool| {
            self.resolve(n)
                .filter(|s| {
                    !as_input
                        || matches!(
                            s,
                            CoreSignal::Speed | CoreSignal::BodyTorque(_) | CoreSignal::LoadTorque
                        )
                })
                .ok_or_else(|| TargetError::Unknown {
                    name: n.clone(),
                    as_input,
                })
        };
        let driven = inputs
            .iter()
            .map(|n| r(n, true))
            .collect::<Result<_, _>>()?;
        let read = signals
            .iter()
            .map(|n| r(n, false))
            .collect::<Result<_, _>>()?;
        (self.driven, self.signals) = (driven, read);
        Ok(())
    }
    fn set_inputs(&mut self, t: f64, values: &[f64]) -> Result<(), TargetError> {
        // Validate every value, then apply: a refused one leaves every input as it was.
        let sim = &self.sim;
        let r = (|| {
            for (d, &v) in self.driven.iter().zip(values) {
                match *d {
                    CoreSignal::Speed => crate::sim::check_speed(v)?,
                    CoreSignal::BodyTorque(i) => sim.check_body_torque_n_m(i, v)?,
                    CoreSignal::LoadTorque => sim.check_body_torque_n_m(1, -v)?,
                    // bind admits only the input kinds
                    _ => {}
                }
            }
            Ok::<(), crate::SimError>(())
        })();
        r.map_err(|e| TargetError::Sim(e).at(t))?;
        for (d, &v) in self.driven.iter().zip(values) {
            let (i, x) = match *d {
                CoreSignal::Speed => {
                    self.speed = v;
                    continue;
                }
                CoreSignal::BodyTorque(i) => (i, v),
                CoreSignal::LoadTorque => (1, -v),
                _ => continue,
            };
            self.torques[i] = x;
        }
        if !self.applied {
            // The first call sets every torque of the model's, as the FMU's first step does.
            for (i, &x) in self.torques.iter().enumerate() {
                if !x.is_nan() {
                    self.sim.set_body_torque_n_m(i, x)?;
                }
            }
            self.applied = true;
        } else {
            for d in &self.driven {
                if let CoreSignal::BodyTorque(i) = *d {
                    self.sim.set_body_torque_n_m(i, self.torques[i])?;
                } else if let CoreSignal::LoadTorque = *d {
                    self.sim.set_body_torque_n_m(1, self.torques[1])?;
                }
            }
        }
        if self.speed != self.sim.speed_rad_s() {
            self.sim.set_speed_rad_s(self.speed)?;
        }
        Ok(())
    }
    fn read(&mut self, out: &mut [f64]) -> Result<(), TargetError> {
        // Each mesh's outputs once per read.
        let mut now: Option<(usize, crate::train::sim::MeshOutputs)> = None;
        let mut mesh = |g: usize| match now {
            Some((h, m)) if h == g => m,
            _ => {
                let m = self.sim.mesh(g);
                now = Some((g, m));
                m
            }
        };
        for (v, s) in out.iter_mut().zip(&self.signals) {
            *v = match *s {
                CoreSignal::Speed => self.speed,
                CoreSignal::BodyTorque(i) => self.torques[i],
                CoreSignal::LoadTorque => -self.torques[1],
                CoreSignal::Mesh(g, f) => {
                    let m = mesh(g);
                    [
                        m.dte_m,
                        m.dte_velocity_m_s,
                        m.force_n,
                        m.stiffness_n_m,
                        m.contact.code() as f64,
                    ][f]
                }
                CoreSignal::Phase(g) => mesh(g).phase,
                CoreSignal::Shaft(k) => self.sim.shaft_torque_n_m(k),
                CoreSignal::Angle(i) => self.sim.body_angle_rad(i),
                CoreSignal::BodySpeed(i) => self.sim.body_speed_rad_s(i),
            };
        }
        Ok(())
    }
    fn advance(&mut self, _t: f64, dt: f64) -> Result<(), TargetError> {
        // `dt` is a whole number of solver steps (the case's `step_s`, the same every call).
        if dt != self.per.0 {
            self.per = (dt, (dt / self.sim.step_s()).round().max(1.0) as u64);
        }
        Ok(self.sim.advance_steps(self.per.1)?)
    }
    fn has(&self, name: &str) -> bool {
        name == "input_speed"
    }
    fn teeth(&self) -> f64 {
        self.teeth
    }
}

/// Runs `case` on the core (its train when it has one, the paper's pair as a two-body train
/// otherwise) and judges its assertions. A run that diverges or meets a refused input stops
/// there; its error is reported and the assertions judge what was recorded.
pub fn run(case: &Case) -> CaseRun {
    let target = match &case.train {
        Some(t) => TrainSim::new(t).map(|sim| CoreTarget::new(sim, false)),
        None => crate::train::TrainModel::from_pair(&case.config)
            .map(|m| CoreTarget::new(TrainSim::from_model(std::sync::Arc::new(m)), true)),
    };
    match target {
        Ok(mut t) => run_on(case, &mut t),
        Err(e) => failed(case, e.to_string()),
    }
}

/// A case that could not start (its target refused to be built): no samples, the error, and
/// the verdicts on nothing.
pub fn failed(case: &Case, error: String) -> CaseRun {
    let columns = vec!["time".to_string()];
    let verdicts = case
        .asserts
        .iter()
        .map(|a| a.judge(&[], &[], &[], f64::NAN, true))
        .collect();
    CaseRun {
        columns,
        rows: Vec::new(),
        verdicts,
        error: Some(error),
    }
}

/// Runs `case` on `target` and judges its assertions (see [`Target`] for the calls made).
pub fn run_on(case: &Case, target: &mut dyn Target) -> CaseRun {
    // The signals needed: recorded ones, asserted ones, the driven inputs, the speed for
    // dominant orders.
    let mut columns = vec!["time".to_string()];
    let speed_name = "input_speed".to_string();
    let speed_col = target.has(&speed_name).then_some(&speed_name);
    for s in case
        .record
        .iter()
        .chain(case.asserts.iter().map(|a| &a.signal))
        .chain(case.inputs.iter().map(|(n, _)| n))
        .chain(speed_col)
    {
        if !columns.contains(s) {
            columns.push(s.clone());
        }
    }
    let inputs: Vec<String> = case.inputs.iter().map(|(n, _)| n.clone()).collect();
    let mut rows = Vec::new();
    let mut error = target
        .bind(&inputs, &columns[1..])
        .err()
        .map(|e| e.to_string());
    let n = (case.duration_s / case.step_s).round() as u64;
    let mut applied: Option<Vec<f64>> = None;
    let mut x = vec![0.0; inputs.len()];
    for k in 0..=n {
        if error.is_some() {
            break;
        }
        let t = k as f64 * case.step_s;
        for (v, (_, tl)) in x.iter_mut().zip(&case.inputs) {
            *v = tl.at(t);
        }
        if applied.as_ref() != Some(&x) {
            if let Err(e) = target.set_inputs(t, &x) {
                error = Some(e.to_string());
                break;
            }
            applied = Some(x.clone());
        }
        let mut row = vec![0.0; columns.len()];
        row[0] = t;
        if let Err(e) = target.read(&mut row[1..]) {
            error = Some(e.at(t).to_string());
            break;
        }
        rows.push(row);
        if k == n {
            break;
        }
        if let Err(e) = target.advance(t, case.step_s) {
            error = Some(e.to_string());
        }
    }
    let col = |name: &str| -> Vec<f64> {
        match columns.iter().position(|c| c == name) {
            Some(i) => rows.iter().map(|r| r[i]).collect(),
            None => vec![f64::NAN; rows.len()],
        }
    };
    let time = col("time");
    let speed = col("input_speed");
    let teeth = target.teeth();
    let verdicts = case
        .asserts
        .iter()
        .map(|a| a.judge(&time, &col(&a.signal), &speed, teeth, error.is_some()))
        .collect();
    CaseRun {
        columns,
        rows,
        verdicts,
        error,
    }
}
