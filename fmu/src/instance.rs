//! One FMU instance in safe Rust: the FMI 2.0 co-simulation state machine, value access through
//! the variable table, and owned, pointer-free FMU states. The C ABI in `ffi` only converts
//! pointers and calls these methods.

use serde::{Deserialize, Serialize};

use std::sync::Arc;

use crate::plant::{Inputs, Plant, PlantState};
use crate::spec::Spec;
use crate::vars::{Causality, Kind, Params, Role};
use gearphase::schema::{Choice, MAX_SPEED_RAD_S, MAX_TORQUE_N_M};
use gearphase::train::coupling::CouplingMode;

/// Status codes, as fmi2Status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
#[repr(C)]
pub enum Status {
    /// fmi2OK.
    Ok = 0,
    /// fmi2Warning.
    Warning = 1,
    /// fmi2Discard.
    Discard = 2,
    /// fmi2Error.
    Error = 3,
    /// fmi2Fatal.
    Fatal = 4,
    /// fmi2Pending.
    Pending = 5,
}

/// Where an instance is in its life cycle (FMI 2.0 CS state machine).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// After instantiate or reset.
    Instantiated,
    /// Between enter and exit of initialization mode.
    InitializationMode,
    /// Ready for doStep.
    StepComplete,
    /// After terminate.
    Terminated,
    /// After an error: only reset, free or get-state calls make sense.
    Error,
}

/// Log categories declared in modelDescription.xml.
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    (
        "logStatusError",
        "Errors: bad calls, bad values, divergence",
    ),
    ("logStatusWarning", "Warnings"),
    (
        "logEvents",
        "Life-cycle events: initialization, reset, state restore",
    ),
    ("logCalls", "Every call, when debug logging is on"),
];

/// A log sink: (status, category, message).
pub type LogFn = Box<dyn FnMut(Status, &str, &str)>;

/// Magic and version at the start of a serialized FMU state.
pub const STATE_MAGIC: &[u8; 8] = b"GEARPAIR";
/// Version of the serialized state format (3: the coupling, the input angle and the plant of
/// the coupling mode; 4: a CRC-32 of the JSON after the version).
pub const STATE_VERSION: u32 = 4;

/// Largest start, stop and current time of an instance, s (about 116 days): an f64 time
/// there still resolves 2e-9 s, so the communication points of the finest step stay exact to
/// 1e-4 of it. Past it the FMU's time would drift from the simulation's.
pub const MAX_TIME_S: f64 = 1.0e7;

/// Largest body rate in a restored state, rad/s (ten times the input speed bound).
const MAX_STATE_RATE_RAD_S: f64 = 10.0 * MAX_SPEED_RAD_S;

/// An FMU state: everything needed to continue, as owned data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Saved {
    phase: Phase,
    params: Params,
    inputs: Inputs,
    /// A train FMU's torque inputs, per body (0 for a body without a torque law).
    #[serde(default)]
    torques: Vec<f64>,
    angle_fresh: bool,
    start_time: f64,
    time: f64,
    sim: Option<PlantState>,
}

/// One instance.
pub struct Instance {
    /// Instance name from instantiate.
    pub name: String,
    log: LogFn,
    logging_on: bool,
    categories: Vec<bool>,
    phase: Phase,
    params: Params,
    /// input_speed, input_torque, load_torque, input_angle.
    inputs: Inputs,
    /// A train FMU's torque inputs, per body (0 for a body without a torque law).
    torques: Vec<f64>,
    /// Whether input_angle was set to a new value since the last step (a flange stage's input
    /// then starts the next step there; otherwise it continues from where input_speed took it).
    angle_fresh: bool,
    /// What this FMU is (GearPair or a GearTrain).
    spec: Arc<Spec>,
    start_time: f64,
    time: f64,
    sim: Option<Plant>,
}

impl Instance {
    /// A new GearPair instance with the paper's defaults.
    pub fn new(name: &str, log: LogFn, logging_on: bool) -> Instance {
        Self::of(crate::spec::PAIR.clone(), name, log, logging_on)
    }

    /// A new instance of `spec` with its defaults.
    pub fn of(spec: Arc<Spec>, name: &str, log: LogFn, logging_on: bool) -> Instance {
        let params = Params::default();
        let inputs = default_inputs(&params);
        Instance {
            torques: default_torques(&spec),
            spec,
            name: name.to_string(),
            log,
            logging_on,
            categories: vec![true; LOG_CATEGORIES.len()],
            phase: Phase::Instantiated,
            params,
            inputs,
            angle_fresh: false,
            start_time: 0.0,
            time: 0.0,
            sim: None,
        }
    }

    /// The instance, just instantiated, as one of `spec` (its defaults).
    pub fn into_spec(mut self, spec: Arc<Spec>) -> Instance {
        self.torques = default_torques(&spec);
        self.spec = spec;
        self
    }

    /// What this FMU is.
    pub fn spec(&self) -> Arc<Spec> {
        Arc::clone(&self.spec)
    }

    /// Current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Logs `msg` in `category` (errors and warnings always; others only with debug logging on
    /// for that category).
    pub fn log(&mut self, status: Status, category: &str, msg: &str) {
        let idx = LOG_CATEGORIES.iter().position(|c| c.0 == category);
        let always = status >= Status::Warning;
        let enabled = self.logging_on && idx.is_none_or(|i| self.categories[i]);
        if always || enabled {
            (self.log)(status, category, msg);
        }
    }

    fn error(&mut self, msg: &str) -> Status {
        self.log(Status::Error, "logStatusError", msg);
        Status::Error
    }

    /// fmi2SetDebugLogging.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status {
        self.logging_on = on;
        if categories.is_empty() {
            self.categories.iter_mut().for_each(|c| *c = true);
            return Status::Ok;
        }
        self.categories.iter_mut().for_each(|c| *c = false);
        for c in categories {
            match LOG_CATEGORIES.iter().position(|k| k.0 == c) {
                Some(i) => self.categories[i] = true,
                None => {
                    let m = format!("fmi2SetDebugLogging: unknown log category {c:?}");
                    return self.error(&m);
                }
            }
        }
        Status::Ok
    }

    fn require(&mut self, call: &str, allowed: &[Phase]) -> Result<(), Status> {
        if allowed.contains(&self.phase) {
            Ok(())
        } else {
            let m = format!("{call} is not allowed in state {:?}", self.phase);
            Err(self.error(&m))
        }
    }

    /// fmi2SetupExperiment.
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Status {
        if let Err(s) = self.require("fmi2SetupExperiment", &[Phase::Instantiated]) {
            return s;
        }
        let ok = |t: f64| t.is_finite() && t.abs() <= MAX_TIME_S;
        if !ok(start) || stop.is_some_and(|t| !ok(t) || t < start) {
            let m = format!(
                "fmi2SetupExperiment: start time {} and stop time {} must be finite, in [{:e}, \
                 {MAX_TIME_S:e}] s, the stop not before the start",
                gearphase::schema::fmt_number(start),
                stop.map_or("(none)".into(), gearphase::schema::fmt_number),
                -MAX_TIME_S
            );
            return self.error(&m);
        }
        self.start_time = start;
        self.time = start;
        Status::Ok
    }

    fn build_sim(&mut self) -> Result<(), Status> {
        match Plant::new(&self.spec, &self.params, self.inputs, &self.torques) {
            Ok(sim) => {
                self.sim = Some(sim);
                Ok(())
            }
            Err(m) => Err(self.error(&m.to_string())),
        }
    }

    /// fmi2EnterInitializationMode.
    pub fn enter_initialization(&mut self) -> Status {
        if let Err(s) = self.require("fmi2EnterInitializationMode", &[Phase::Instantiated]) {
            return s;
        }
        self.phase = Phase::InitializationMode;
        self.log(Status::Ok, "logEvents", "entered initialization mode");
        Status::Ok
    }

    /// fmi2ExitInitializationMode: the parameters are fixed and the simulation starts in
    /// static equilibrium under the input torques.
    pub fn exit_initialization(&mut self) -> Status {
        if let Err(s) = self.require("fmi2ExitInitializationMode", &[Phase::InitializationMode]) {
            return s;
        }
        if let Err(s) = self.build_sim() {
            return s;
        }
        self.phase = Phase::StepComplete;
        self.log(Status::Ok, "logEvents", "initialized");
        Status::Ok
    }

    /// fmi2Terminate.
    pub fn terminate(&mut self) -> Status {
        if let Err(s) = self.require("fmi2Terminate", &[Phase::StepComplete, Phase::Error]) {
            return s;
        }
        self.phase = Phase::Terminated;
        Status::Ok
    }

    /// fmi2Reset: back to the state after instantiate, defaults restored.
    pub fn reset(&mut self) -> Status {
        self.params = Params::default();
        self.inputs = default_inputs(&self.params);
        self.torques = default_torques(&self.spec);
        self.angle_fresh = false;
        self.sim = None;
        self.start_time = 0.0;
        self.time = 0.0;
        self.phase = Phase::Instantiated;
        self.log(Status::Ok, "logEvents", "reset");
        Status::Ok
    }

    fn value(
        &mut self,
        spec: &Spec,
        vr: u32,
        kind: Kind,
        cache: &mut Option<gearphase::Outputs>,
    ) -> Result<f64, Status> {
        let Some(var) = spec.by_vr(vr) else {
            return Err(self.error(&format!("unknown value reference {vr}")));
        };
        if var.kind != kind {
            let m = format!(
                "value reference {vr} ({}) is {:?}, not {kind:?}",
                var.name, var.kind
            );
            return Err(self.error(&m));
        }
        if matches!(var.causality, Causality::Output)
            && self.sim.is_none()
            && self.phase != Phase::Instantiated
        {
            self.build_sim()?;
        }
        Ok(match var.role {
            Role::Time => self.time,
            Role::InputSpeed => self.inputs[0],
            Role::InputTorque => self.inputs[1],
            Role::LoadTorque => self.inputs[2],
            Role::InputAngle => self.inputs[3],
            Role::BodyTorque(i) => self.torques.get(i).copied().unwrap_or(f64::NAN),
            Role::Param(p) => self.params.get(p),
            role => {
                let Some(plant) = self.sim.as_ref() else {
                    let m = format!("{} is not available before initialization mode", var.name);
                    return Err(self.error(&m));
                };
                plant.output_cached(role, &self.params, self.inputs, self.angle_fresh, cache)
            }
        })
    }

    /// fmi2GetReal / GetInteger / GetBoolean: values as f64 (converted by the caller).
    pub fn get(&mut self, vrs: &[u32], kind: Kind, out: &mut [f64]) -> Status {
        if let Err(s) = self.require(
            "fmi2Get*",
            &[
                Phase::Instantiated,
                Phase::InitializationMode,
                Phase::StepComplete,
                Phase::Terminated,
                Phase::Error,
            ],
        ) {
            return s;
        }
        let spec = Arc::clone(&self.spec);
        let mut cache = None;
        for (vr, o) in vrs.iter().zip(out.iter_mut()) {
            match self.value(&spec, *vr, kind, &mut cache) {
                Ok(x) => *o = x,
                Err(s) => return s,
            }
        }
        Status::Ok
    }

    /// fmi2SetReal / SetInteger / SetBoolean, values as f64. Nothing is changed unless every
    /// value is acceptable.
    pub fn set(&mut self, vrs: &[u32], kind: Kind, values: &[f64]) -> Status {
        if let Err(s) = self.require(
            "fmi2Set*",
            &[
                Phase::Instantiated,
                Phase::InitializationMode,
                Phase::StepComplete,
            ],
        ) {
            return s;
        }
        // Check everything first.
        let spec = Arc::clone(&self.spec);
        let by_vr = |vr: u32| spec.by_vr(vr);
        for (vr, x) in vrs.iter().zip(values) {
            let Some(var) = by_vr(*vr) else {
                return self.error(&format!("unknown value reference {vr}"));
            };
            if var.kind != kind {
                let m = format!(
                    "value reference {vr} ({}) is {:?}, not {kind:?}",
                    var.name, var.kind
                );
                return self.error(&m);
            }
            match var.causality {
                Causality::Independent | Causality::Output => {
                    let m = format!("{} is an {:?} and cannot be set", var.name, var.causality);
                    return self.error(&m);
                }
                Causality::Parameter if self.phase == Phase::StepComplete => {
                    let m = format!("parameter {} cannot be set after initialization", var.name);
                    return self.error(&m);
                }
                _ => {}
            }
            let checked = match var.role {
                Role::Param(p) => Params::check(p, &var.name, *x).map_err(|e| e.to_string()),
                _ => {
                    let lo = var.min.unwrap_or(f64::NEG_INFINITY);
                    let hi = var.max.unwrap_or(f64::INFINITY);
                    if x.is_finite() && *x >= lo && *x <= hi {
                        Ok(())
                    } else {
                        Err(format!(
                            "invalid {} = {x}: allowed [{}, {}]",
                            var.name,
                            gearphase::schema::fmt_number(lo),
                            gearphase::schema::fmt_number(hi)
                        ))
                    }
                }
            };
            if let Err(e) = checked {
                let m = format!(
                    "{e}; refused at t = {}, the previous value stays",
                    self.time
                );
                return self.error(&m);
            }
            if self.phase == Phase::StepComplete {
                if let Some(why) = self.not_an_input(var.role, *x) {
                    let m = format!(
                        "{} = {x} refused at t = {}, the previous value stays: {why}",
                        var.name, self.time
                    );
                    return self.error(&m);
                }
            }
        }
        // Then apply, on a copy, so that nothing is half-applied (the parameters and the
        // body torques are copied only when the call sets some: inputs are set every step).
        let role = |vr: &u32| by_vr(*vr).map(|v| v.role);
        let mut params = vrs
            .iter()
            .any(|vr| matches!(role(vr), Some(Role::Param(_))))
            .then(|| self.params.clone());
        let mut torques = vrs
            .iter()
            .any(|vr| matches!(role(vr), Some(Role::BodyTorque(_))))
            .then(|| self.torques.clone());
        let mut inputs = self.inputs;
        for (vr, x) in vrs.iter().zip(values) {
            let Some(var) = by_vr(*vr) else { continue };
            match var.role {
                Role::InputSpeed => inputs[0] = *x,
                Role::InputTorque => inputs[1] = *x,
                Role::LoadTorque => inputs[2] = *x,
                Role::InputAngle => inputs[3] = *x,
                Role::BodyTorque(i) => {
                    if let Some(t) = torques.as_mut().and_then(|t| t.get_mut(i)) {
                        *t = *x;
                    }
                }
                Role::Param(p) => {
                    if let Some(Err(e)) = params.as_mut().map(|ps| ps.set(p, &var.name, *x)) {
                        let m = format!("{e}; refused, the previous value stays");
                        return self.error(&m);
                    }
                }
                _ => {}
            }
        }
        // A GearTrain's coupling mode must fit its train: refused when set, not only when
        // initialisation ends (which would leave the instance in Initialization Mode).
        if let Some(p) = &params {
            if let Err(e) = Plant::check_params(&spec, p) {
                let m = format!("{e}; refused, the previous value stays");
                return self.error(&m);
            }
        }
        let fresh =
            self.angle_fresh || (self.phase == Phase::StepComplete && inputs[3] != self.inputs[3]);
        if let Some(sim) = self.sim.as_mut() {
            // Every value was checked above against the ranges the plant checks, so this
            // cannot fail half-way; a failure would be an internal error.
            let t = torques.as_deref().unwrap_or(&self.torques);
            if let Err(m) = sim.set_inputs(inputs, t, fresh) {
                let m = m.to_string();
                return self.error(&m);
            }
        }
        // A new input angle: the next step starts the input flange there.
        self.angle_fresh = fresh;
        if let Some(t) = torques {
            self.torques = t;
        }
        if let Some(p) = params {
            self.params = p;
        }
        self.inputs = inputs;
        if self.phase == Phase::InitializationMode
            && vrs
                .iter()
                .any(|vr| matches!(by_vr(*vr).map(|v| v.causality), Some(Causality::Parameter)))
        {
            self.sim = None; // rebuilt with the new parameters when next needed
        }
        Status::Ok
    }

    /// Why `role` takes no value `x` after initialization in this coupling mode (`None` when
    /// it does). Setting an input to the value it holds is always accepted, since masters
    /// re-send start values; a different value of an input the mode does not read would be
    /// silently ignored, so it is refused.
    fn not_an_input(&self, role: Role, x: f64) -> Option<String> {
        let mode = self.params.coupling.mode;
        let (idx, ok) = match role {
            Role::InputSpeed => (0, mode != CouplingMode::TorqueDriven),
            Role::InputTorque => (1, mode != CouplingMode::Flange),
            Role::InputAngle => (3, mode == CouplingMode::Flange),
            _ => return None,
        };
        if ok || self.inputs[idx] == x {
            return None;
        }
        Some(format!(
            "it is not an input with coupling.mode = {:?} ({})",
            mode.name(),
            match mode {
                CouplingMode::PrescribedSpeed =>
                    "the input speed is commanded; the input angle is its integral",
                CouplingMode::Flange =>
                    "the input flange's torque is computed: read input_flange_torque",
                CouplingMode::TorqueDriven =>
                    "the speed follows from the torques; input_speed is only the initial speed",
            }
        ))
    }

    /// fmi2DoStep.
    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        self.step_impl(t, h, false).0
    }

    /// fmi3DoStep with early return allowed: as [`Instance::do_step`], but a pair simulated by
    /// the exact solver returns at the first contact loss or impact within the step (the FMU's
    /// time is then that instant). Returns the status and whether it returned early.
    pub fn do_step_early(&mut self, t: f64, h: f64) -> (Status, bool) {
        self.step_impl(t, h, true)
    }

    fn step_impl(&mut self, t: f64, h: f64, early: bool) -> (Status, bool) {
        let call = "fmi2DoStep";
        if let Err(s) = self.require(call, &[Phase::StepComplete]) {
            return (s, false);
        }
        if !(h.is_finite() && h > 0.0) {
            return (
                self.error(&format!(
                    "{call}: communication step {h} must be finite and > 0"
                )),
                false,
            );
        }
        if t + h > MAX_TIME_S {
            let m = format!(
                "{call}: communication step {} refused: it would take the FMU's time to {} s, \
                 past its bound ({MAX_TIME_S:e} s); the instance is unchanged",
                gearphase::schema::fmt_number(h),
                gearphase::schema::fmt_number(t + h)
            );
            return (self.error(&m), false);
        }
        let tol = 1e-9 * self.time.abs().max(1.0);
        if !t.is_finite() || (t - self.time).abs() > tol {
            let m = format!(
                "{call}: communication point {t} does not match the FMU time {}",
                self.time
            );
            return (self.error(&m), false);
        }
        let Some(sim) = self.sim.as_mut() else {
            return (
                self.error(&format!("{call}: no simulation (internal)")),
                false,
            );
        };
        let res = if early {
            sim.advance_to_event(
                &self.params,
                h,
                self.inputs,
                &self.torques,
                self.angle_fresh,
            )
        } else {
            sim.advance(
                &self.params,
                h,
                self.inputs,
                &self.torques,
                self.angle_fresh,
            )
            .map(|()| h)
        };
        match res {
            Ok(done) => {
                let returned_early = done < h;
                self.time = if returned_early { t + done } else { t + h };
                self.angle_fresh = false;
                (Status::Ok, returned_early)
            }
            // A step refused before any work (more solver steps than one call may take):
            // nothing changed, the instance stays usable.
            Err(e @ gearphase::SimError::BadInput { .. }) => {
                let m = format!(
                    "{call}: communication step {h} refused: {e}; the instance is unchanged"
                );
                (self.error(&m), false)
            }
            Err(e) => {
                self.phase = Phase::Error;
                let m = format!("{call}: {e}");
                (self.error(&m), false)
            }
        }
    }

    /// Simulation time of the FMU.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// fmi2GetFMUstate.
    pub fn save(&self) -> Saved {
        Saved {
            phase: self.phase,
            params: self.params.clone(),
            inputs: self.inputs,
            torques: self.torques.clone(),
            angle_fresh: self.angle_fresh,
            start_time: self.start_time,
            time: self.time,
            sim: self.sim.as_ref().map(Plant::save),
        }
    }

    /// fmi2SetFMUstate: the whole state is checked first (parameters, inputs, times, phase,
    /// simulation state); a refused state leaves the instance exactly as it was.
    pub fn restore(&mut self, saved: &Saved) -> Status {
        match saved.check(&self.spec) {
            Ok(sim) => {
                self.phase = saved.phase;
                self.params = saved.params.clone();
                self.inputs = saved.inputs;
                self.torques = saved.torques.clone();
                self.angle_fresh = saved.angle_fresh;
                self.start_time = saved.start_time;
                self.time = saved.time;
                self.sim = sim;
                self.log(Status::Ok, "logEvents", "FMU state restored");
                Status::Ok
            }
            Err(e) => {
                let m = format!("FMU state rejected, the instance is unchanged: {e}");
                self.error(&m)
            }
        }
    }
}

/// Why a serialized FMU state was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum SavedError {
    /// Not this FMU's state format (the magic bytes).
    BadMagic,
    /// Another version of the format.
    Version(u32),
    /// Too short to hold its checksum.
    NoChecksum,
    /// The contents do not match their checksum.
    Checksum,
    /// The contents are not a state (the JSON reader's reason).
    Json(String),
    /// A part of the state does not fit this FMU or is out of range (which, and why).
    Invalid(String),
}

impl std::fmt::Display for SavedError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SavedError::BadMagic => write!(f, "not a GearPair FMU state (bad magic)"),
            SavedError::Version(v) => {
                write!(
                    f,
                    "FMU state format version {v}, this FMU reads {STATE_VERSION}"
                )
            }
            SavedError::NoChecksum => write!(f, "corrupt FMU state: no checksum"),
            SavedError::Checksum => write!(
                f,
                "corrupt FMU state: its checksum does not match its contents"
            ),
            SavedError::Json(e) => write!(f, "corrupt FMU state: {e}"),
            SavedError::Invalid(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SavedError {}

impl Saved {
    /// The serialized form: magic, version (u32 LE), CRC-32 (IEEE, u32 LE) of the JSON, JSON.
    pub fn to_bytes(&self) -> Vec<u8> {
        let json = serde_json::to_vec(self).unwrap_or_default();
        let mut out = STATE_MAGIC.to_vec();
        out.extend_from_slice(&STATE_VERSION.to_le_bytes());
        out.extend_from_slice(&crc32fast::hash(&json).to_le_bytes());
        out.extend(json);
        out
    }

    /// Parses and checks a serialized state of GearPair.fmu.
    pub fn from_bytes(bytes: &[u8]) -> Result<Saved, SavedError> {
        Self::from_bytes_for(bytes, &crate::spec::PAIR)
    }

    /// Parses and checks a serialized state of the FMU `spec`.
    pub fn from_bytes_for(bytes: &[u8], spec: &Spec) -> Result<Saved, SavedError> {
        if bytes.len() < 12 || &bytes[..8] != STATE_MAGIC {
            return Err(SavedError::BadMagic);
        }
        let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
        if version != STATE_VERSION {
            return Err(SavedError::Version(version));
        }
        if bytes.len() < 16 {
            return Err(SavedError::NoChecksum);
        }
        let crc = u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]);
        if crc32fast::hash(&bytes[16..]) != crc {
            return Err(SavedError::Checksum);
        }
        let saved: Saved =
            serde_json::from_slice(&bytes[16..]).map_err(|e| SavedError::Json(e.to_string()))?;
        saved.check(spec).map_err(SavedError::Invalid)?;
        Ok(saved)
    }

    /// Checks every part of the state and builds the simulation it describes (`None` where
    /// the phase has none).
    fn check(&self, spec: &Spec) -> Result<Option<Plant>, String> {
        if self.torques.len() != default_torques(spec).len()
            || self
                .torques
                .iter()
                .any(|x| !(x.is_finite() && x.abs() <= MAX_TORQUE_N_M))
        {
            return Err("the body torque inputs do not fit this FMU or are out of range".into());
        }
        if !self.params.well_formed() {
            return Err("the sub-pair slots are malformed".into());
        }
        self.params
            .config()
            .map_err(|e| format!("invalid parameters: {e}"))?;
        for (name, x, lim) in [
            ("input_speed", self.inputs[0], MAX_SPEED_RAD_S),
            ("input_torque", self.inputs[1], MAX_TORQUE_N_M),
            ("load_torque", self.inputs[2], MAX_TORQUE_N_M),
            (
                "input_angle",
                self.inputs[3],
                gearphase::schema::MAX_ANGLE_RAD,
            ),
        ] {
            if !(x.is_finite() && x.abs() <= lim) {
                return Err(format!("{name} = {x}: allowed [{:e}, {lim:e}]", -lim));
            }
        }
        let ok = |t: f64| t.is_finite() && t.abs() <= MAX_TIME_S;
        if !(ok(self.start_time) && ok(self.time) && self.time >= self.start_time) {
            return Err(format!(
                "times: start {} and current {} must be finite, in [{:e}, {MAX_TIME_S:e}] s, \
                 current not before start",
                gearphase::schema::fmt_number(self.start_time),
                gearphase::schema::fmt_number(self.time),
                -MAX_TIME_S
            ));
        }
        if let Some(st) = &self.sim {
            // The simulation's own time is the FMU's since the start, to round-off.
            // Beyond these no run of this FMU goes: a DTE of a metre, a DTE rate of 1e4 m/s
            // (the pitch-line speed of a 0.1 m radius at the speed bound), body rates ten
            // times the speed bound.
            let (sim_t, beyond) = match st {
                PlantState::Pair { state, .. } => (
                    state.time_s,
                    state
                        .pair
                        .iter()
                        .flat_map(|p| [(p.dte_m, 1.0), (p.dte_velocity_m_s, 1e4)])
                        .chain(state.rate_rad_s.iter().map(|x| (*x, MAX_STATE_RATE_RAD_S)))
                        .find(|(x, lim)| x.abs() > *lim),
                ),
                PlantState::Stage { state, .. } | PlantState::Train { state, .. } => (
                    state.time_s,
                    state
                        .rate_rad_s
                        .iter()
                        .map(|x| (*x, MAX_STATE_RATE_RAD_S))
                        .find(|(x, lim)| x.abs() > *lim),
                ),
            };
            if let Some((x, lim)) = beyond {
                return Err(format!(
                    "a value of the simulation state ({}) is beyond {lim:e}, more than any run \
                     of this FMU reaches",
                    gearphase::schema::fmt_number(x)
                ));
            }
            // Both are sums of steps (the master's and the solver's), so they part by round-off
            // that grows with the step count: 1e-6 of the time holds any run of fewer than some
            // 1e10 steps, and still tells a state whose times do not belong together.
            let want = self.time - self.start_time;
            if (sim_t - want).abs() > 1e-6 * want.abs().max(1e-3) {
                return Err(format!(
                    "the simulation's time {} s is not the FMU's time since the start ({} s)",
                    gearphase::schema::fmt_number(sim_t),
                    gearphase::schema::fmt_number(want)
                ));
            }
        }
        let needs_sim = matches!(self.phase, Phase::StepComplete | Phase::Terminated);
        match (&self.sim, needs_sim) {
            (None, true) => Err(format!(
                "phase {:?} needs a simulation state and the FMU state has none",
                self.phase
            )),
            (None, false) => Ok(None),
            (Some(st), _) => Ok(Some(
                Plant::restore(spec, &self.params, self.inputs, &self.torques, st)
                    .map_err(|e| e.to_string())?,
            )),
        }
    }
}

/// A train FMU's default torque inputs: the file's constant torques (empty for GearPair).
fn default_torques(spec: &Spec) -> Vec<f64> {
    spec.train.as_ref().map_or_else(Vec::new, |(t, _)| {
        t.train
            .body
            .iter()
            .map(|b| {
                b.boundary
                    .as_ref()
                    .filter(|bc| bc.law == gearphase::train::Law::Torque)
                    .and_then(|bc| bc.torque_n_m)
                    .unwrap_or(0.0)
            })
            .collect()
    })
}

/// The default inputs of `params`: at rest under the configured torques, input angle 0.
fn default_inputs(params: &Params) -> Inputs {
    [
        0.0,
        params.cfg.load.input_torque_n_m,
        params.cfg.load_torque_n_m(),
        0.0,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet() -> LogFn {
        Box::new(|_, _, _| {})
    }

    /// The serialized state reproduces every float exactly (JSON with round-trip parsing) and
    /// refuses wrong magic, wrong version, truncated or invalid content.
    #[test]
    fn serialized_state_round_trips_exactly() {
        let mut i = Instance::new("t", quiet(), false);
        assert_eq!(i.setup_experiment(0.0, None), Status::Ok);
        assert_eq!(i.enter_initialization(), Status::Ok);
        assert_eq!(
            i.set(&[1], Kind::Real, &[123.456_789_012_345_67]),
            Status::Ok
        );
        assert_eq!(i.exit_initialization(), Status::Ok);
        for k in 0..37 {
            assert_eq!(i.do_step(k as f64 * 1.3e-4, 1.3e-4), Status::Ok);
        }
        let saved = i.save();
        let bytes = saved.to_bytes();
        assert_eq!(Saved::from_bytes(&bytes).unwrap(), saved);
        let mut v = bytes.clone();
        v[8] = 9;
        assert_eq!(Saved::from_bytes(&v), Err(SavedError::Version(9)));
        assert_eq!(
            Saved::from_bytes(&bytes[..bytes.len() - 3]),
            Err(SavedError::Checksum)
        );
        assert!(Saved::from_bytes(b"GEARPAIR").is_err());
        // Any change of the contents fails the checksum: every single-bit flip of the JSON.
        for k in 16..bytes.len() {
            for bit in 0..8 {
                let mut v = bytes.clone();
                v[k] ^= 1 << bit;
                let e = Saved::from_bytes(&v).unwrap_err();
                assert_eq!(e, SavedError::Checksum, "byte {k} bit {bit}: {e}");
            }
        }
        // With a right checksum, the contents are still checked field by field.
        let text = String::from_utf8_lossy(&bytes[16..])
            .replace("\"contact_ratio\":1.75", "\"contact_ratio\":7.5");
        assert!(Saved::from_bytes(&framed(text.as_bytes()))
            .unwrap_err()
            .to_string()
            .contains("contact_ratio"));
    }

    /// Magic, version and checksum before `json`, as `Saved::to_bytes` frames it.
    fn framed(json: &[u8]) -> Vec<u8> {
        let mut out = STATE_MAGIC.to_vec();
        out.extend_from_slice(&STATE_VERSION.to_le_bytes());
        out.extend_from_slice(&crc32fast::hash(json).to_le_bytes());
        out.extend_from_slice(json);
        out
    }

    fn every_value(i: &mut Instance) -> Vec<f64> {
        let mut out = Vec::new();
        for v in crate::vars::VARIABLES.iter() {
            let mut x = [f64::NAN];
            let st = i.get(&[v.vr], v.kind, &mut x);
            out.push(if st == Status::Ok { x[0] } else { -1e300 });
        }
        out
    }

    fn stepped() -> Instance {
        let mut i = Instance::new("t", quiet(), false);
        assert_eq!(i.setup_experiment(0.0, None), Status::Ok);
        assert_eq!(i.enter_initialization(), Status::Ok);
        assert_eq!(i.set(&[1], Kind::Real, &[314.0]), Status::Ok);
        assert_eq!(i.exit_initialization(), Status::Ok);
        for k in 0..10 {
            assert_eq!(i.do_step(k as f64 * 1e-4, 1e-4), Status::Ok);
        }
        i
    }

    /// One doStep does bounded work: a step of more than MAX_ADVANCE_STEPS solver steps is
    /// refused at once with a logged reason, and the instance is exactly as before and usable.
    #[test]
    fn do_step_work_is_bounded() {
        let log = std::rc::Rc::new(std::cell::RefCell::new(Vec::<String>::new()));
        let l = log.clone();
        let mut i = stepped();
        i.log = Box::new(move |_, _, m| l.borrow_mut().push(m.to_string()));
        let before = every_value(&mut i);
        for h in [1e300, 1e6, 101.0] {
            let t0 = std::time::Instant::now();
            assert_eq!(i.do_step(i.time(), h), Status::Error);
            assert!(t0.elapsed().as_secs_f64() < 1.0);
            assert!(
                log.borrow().last().unwrap().contains("refused"),
                "{:?}",
                log.borrow()
            );
            assert_eq!(every_value(&mut i), before);
            assert_eq!(i.phase(), Phase::StepComplete);
        }
        assert_eq!(i.do_step(i.time(), 1e-4), Status::Ok);
    }

    /// A state that parses but is invalid anywhere (simulation part, inputs, phase without a
    /// simulation) is refused whole: every variable reads the same before and after.
    #[test]
    fn refused_states_change_nothing() {
        let mut i = stepped();
        let good = i.save();
        let mut other = stepped();
        assert_eq!(other.do_step(other.time(), 1e-4), Status::Ok);
        let json = |s: &Saved| serde_json::to_value(s).unwrap();
        let mut cases = Vec::new();
        let mut v = json(&good);
        v["sim"]["Pair"]["state"]["mesh_phase"] = serde_json::json!([7.5]);
        v["time"] = serde_json::json!(123.0);
        v["params"]["cfg"]["mesh"]["contact_ratio"] = serde_json::json!(1.2);
        cases.push(v);
        let mut v = json(&good);
        v["inputs"][0] = serde_json::json!(1e300);
        cases.push(v);
        let mut v = json(&good);
        v["sim"] = serde_json::Value::Null;
        cases.push(v);
        let mut v = json(&good);
        v["params"]["slots"] = serde_json::json!([]);
        cases.push(v);
        let mut v = json(&good);
        v["time"] = serde_json::json!(-1.0);
        cases.push(v);
        // Times past the bound, a simulation time that is not the FMU's, a rate no run has.
        let mut v = json(&good);
        v["time"] = serde_json::json!(1e300);
        cases.push(v);
        let mut v = json(&good);
        v["time"] = serde_json::json!(0.5);
        cases.push(v);
        let mut v = json(&good);
        v["sim"]["Pair"]["state"]["pair"]["dte_velocity_m_s"] = serde_json::json!(1e300);
        cases.push(v);
        let mut v = json(&good);
        v["sim"]["Pair"]["state"]["rate_rad_s"][1] = serde_json::json!(1e300);
        cases.push(v);
        // Sizes that are not the pair's.
        let mut v = json(&good);
        v["sim"]["Pair"]["state"]["angle_rad"] = serde_json::json!([0.0]);
        cases.push(v);
        for v in cases {
            let saved: Saved = serde_json::from_value(v.clone()).unwrap();
            let before = every_value(&mut i);
            assert_eq!(i.restore(&saved), Status::Error, "{v}");
            assert_eq!(every_value(&mut i), before, "{v}");
            let bytes = framed(&serde_json::to_vec(&v).unwrap());
            let e = Saved::from_bytes(&bytes).unwrap_err();
            assert!(matches!(e, SavedError::Invalid(_)), "{e}");
        }
        // A good state from another instance is taken whole.
        assert_eq!(i.restore(&other.save()), Status::Ok);
        assert_eq!(every_value(&mut i), every_value(&mut other));
    }

    /// Times are bounded where an f64 still resolves the finest step: a start at 1e12 s (where
    /// the FMU's time drifted from the simulation's) is refused, and so is a step past the
    /// bound; a start just under it works.
    #[test]
    fn times_are_bounded() {
        let mut i = Instance::new("t", quiet(), false);
        for (start, stop) in [
            (1e12, None),
            (-1e12, None),
            (0.0, Some(1e300)),
            (f64::NAN, None),
        ] {
            assert_eq!(i.setup_experiment(start, stop), Status::Error, "{start}");
        }
        let start = MAX_TIME_S - 1e-3;
        assert_eq!(i.setup_experiment(start, None), Status::Ok);
        assert_eq!(i.enter_initialization(), Status::Ok);
        assert_eq!(i.exit_initialization(), Status::Ok);
        assert_eq!(i.do_step(start, 1e-4), Status::Ok);
        assert_eq!(i.time(), start + 1e-4);
        assert_eq!(i.do_step(i.time(), 1e-2), Status::Error);
        assert_eq!(i.time(), start + 1e-4);
    }

    /// A state saved far from time zero restores: the FMU's time (the master's summed
    /// communication points) and the simulation's (summed solver steps) part by round-off
    /// only, which the check allows. Reference: 1e3 steps of 1 ms from a start of 1e6 s, where
    /// each sum rounds by up to 6e-11 s a step.
    #[test]
    fn states_far_from_zero_restore() {
        let mut i = Instance::new("t", quiet(), false);
        assert_eq!(i.setup_experiment(1e6, None), Status::Ok);
        assert_eq!(i.enter_initialization(), Status::Ok);
        assert_eq!(i.exit_initialization(), Status::Ok);
        let mut t = 1e6;
        for _ in 0..1000 {
            assert_eq!(i.do_step(t, 1e-3), Status::Ok);
            t += 1e-3;
        }
        let saved = i.save();
        assert_eq!(i.restore(&saved), Status::Ok);
        assert!(Saved::from_bytes(&saved.to_bytes()).is_ok());
    }
}
