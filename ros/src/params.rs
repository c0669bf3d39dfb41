//! The node's ROS 2 parameters: every model parameter of the core [`Config`] under its TOML
//! name (`mesh.contact_ratio`, `gear.backlash_m`, ...) and the node's own settings
//! (`publish_rate`, `real_time_factor`, ...), one table with description, range and whether a
//! running node can take a change.
//!
//! [`Settings`] is the single source of truth: a parameter's value is read from it and a change
//! produces a new, validated `Settings` or an error naming the parameter, the value and the
//! allowed range; nothing is half-applied.

use std::sync::LazyLock;

use gearphase::params::SubPair;
use gearphase::schema::{
    self, Field, Kind as SchemaKind, Live as SchemaLive, Scope, Value, MAX_SUB_PAIRS,
};
use gearphase::train::coupling::Coupling;
use gearphase::train::TrainConfig;
use gearphase::{Config, ConfigError};
use ros2_client::parameters::{raw, NumericRange, ParameterDescriptor, ParameterType};
use ros2_client::ParameterValue;

/// How a running node treats a change of a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Live {
    /// Taken at once; the model is rebuilt if needed and the state carries over.
    Yes,
    /// Changes the meaning of the state (inertias, radii, tooth counts); rejected while running,
    /// settable at start-up.
    Restart,
    /// Fixed at start-up (e.g. QoS); reported read-only.
    ReadOnly,
}

/// The declared type of a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `bool`.
    Bool,
    /// `int64`.
    Integer,
    /// `double` (integers are accepted and converted).
    Double,
    /// `string`.
    String,
    /// `double[]` (integer arrays are accepted and converted).
    DoubleArray,
    /// `string[]`.
    StringArray,
}

impl Kind {
    fn ros_type(self) -> ParameterType {
        match self {
            Kind::Bool => ParameterType::Bool,
            Kind::Integer => ParameterType::Integer,
            Kind::Double => ParameterType::Double,
            Kind::String => ParameterType::String,
            Kind::DoubleArray => ParameterType::DoubleArray,
            Kind::StringArray => ParameterType::StringArray,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Kind::Bool => "bool",
            Kind::Integer => "integer",
            Kind::Double => "double",
            Kind::String => "string",
            Kind::DoubleArray => "double array",
            Kind::StringArray => "string array",
        }
    }
}

/// The advertised numeric range of a parameter (for model parameters, the core schema's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// None advertised.
    None,
    /// Inclusive integer range.
    Int(i64, i64),
    /// Inclusive floating-point range.
    Float(f64, f64),
}

/// Where a parameter's value lives.
#[derive(Debug, Clone, Copy)]
pub enum Source {
    /// A scalar field of the core config (a row of [`gearphase::schema::FIELDS`]).
    Field(&'static Field<Config>),
    /// One field of every sub-pair, as an array (`mesh.sub_pairs.width_share`).
    SubPairs(&'static Field<SubPair>),
    /// A field of the stage coupling (`coupling.mode`, ...), the core schema's row.
    Coupling(&'static Field<Coupling>),
    /// A setting of the node itself.
    Node,
}

/// One parameter of the table.
#[derive(Debug, Clone)]
pub struct Spec {
    /// Parameter name (dotted for the model's tables).
    pub name: String,
    /// Declared type.
    pub kind: Kind,
    /// What it is, with unit.
    pub description: String,
    /// Constraints in words (choices, bounds, lengths).
    pub constraints: String,
    /// Advertised range.
    pub range: Range,
    /// Whether a running node takes a change.
    pub live: Live,
    /// Where the value lives.
    pub source: Source,
}

/// Most solver steps one publish period may take (`1 / publish_rate / solver.step_s`), so
/// that one tick of the loop does bounded work (about 25 ms) and shutdown stays prompt.
pub const MAX_STEPS_PER_TICK: f64 = 1.0e6;

/// Longest accepted string parameter (and each element of a string array), bytes.
pub const MAX_STRING_BYTES: usize = 256;

fn node_spec(
    name: &str,
    kind: Kind,
    description: &str,
    constraints: &str,
    range: Range,
    live: Live,
) -> Spec {
    Spec {
        name: name.to_owned(),
        kind,
        description: description.to_owned(),
        constraints: constraints.to_owned(),
        range,
        live,
        source: Source::Node,
    }
}

fn with_unit(description: &str, symbol: &str, unit: &str) -> String {
    let mut d = description.to_owned();
    if !symbol.is_empty() {
        d = format!("{d}, {symbol}");
    }
    if !unit.is_empty() {
        d = format!("{d}, {unit}");
    }
    d
}

fn model_spec(f: &'static Field<Config>) -> Spec {
    let (kind, range, constraints) = match f.kind {
        SchemaKind::Real | SchemaKind::OptionalReal => {
            (Kind::Double, Range::Float(f.min, f.max), String::new())
        }
        SchemaKind::Integer => (
            Kind::Integer,
            Range::Int(f.min as i64, f.max as i64),
            String::new(),
        ),
        SchemaKind::Choice(_) => (Kind::String, Range::None, f.allowed()),
    };
    let mut constraints = constraints;
    if f.name == "solver.step_s" {
        constraints = "at most 1/omega_max of the configured mesh".into();
    }
    if f.name == "load.input_torque_n_m" {
        constraints = "the initial ~/cmd_torque; setting it commands it".into();
    }
    Spec {
        name: f.name.to_owned(),
        kind,
        description: with_unit(f.description, f.symbol, f.unit),
        constraints,
        range,
        live: match f.live {
            SchemaLive::Yes => Live::Yes,
            SchemaLive::Start => Live::Restart,
        },
        source: Source::Field(f),
    }
}

fn sub_pair_spec(f: &'static Field<SubPair>) -> Spec {
    let list = &schema::SUB_PAIRS;
    Spec {
        name: format!("{}.{}", list.name, f.name),
        kind: Kind::DoubleArray,
        description: format!(
            "{} (one entry per sub-pair; mesh.gear = sub-pairs)",
            with_unit(f.description, f.symbol, f.unit)
        ),
        constraints: format!(
            "each in {}; at most {} entries; set the {} arrays together \
             (set_parameters_atomically) to change their length",
            f.allowed(),
            list.max_len,
            list.fields
                .iter()
                .map(|g| format!("{}.{}", list.name, g.name))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        range: Range::None,
        live: Live::Yes,
        source: Source::SubPairs(f),
    }
}

fn build_specs() -> Vec<Spec> {
    use Kind::{Bool, Double, StringArray};
    use Live::{ReadOnly, Yes};
    let mut out = Vec::new();
    for f in schema::FIELDS {
        // The load torque is a command (~/cmd_load_torque; by default To = r2/r1 Ti), and the
        // sweep table is the command line's protocol, not the model.
        let model =
            f.scope == Scope::Model || (f.scope == Scope::Input && f.kind == SchemaKind::Real);
        if model {
            out.push(model_spec(f));
        }
        if f.name == "mesh.fourier_terms" {
            out.extend(schema::SUB_PAIRS.fields.iter().map(sub_pair_spec));
        }
    }
    // The coupling of a stage to its neighbours, as GearPair.fmu has it (the node holds its
    // torque inputs between messages, so it has no torque extrapolation).
    for f in schema::train::COUPLING
        .iter()
        .filter(|f| f.name != "torque_extrapolation")
    {
        let (kind, range, constraints) = match f.kind {
            SchemaKind::Choice(_) => (
                Kind::String,
                Range::None,
                "one of: prescribed-speed, flange".to_owned(),
            ),
            _ => (Kind::Double, Range::Float(f.min, f.max), String::new()),
        };
        out.push(Spec {
            name: format!("coupling.{}", f.name),
            kind,
            description: with_unit(f.description, f.symbol, f.unit),
            constraints,
            range,
            live: ReadOnly,
            source: Source::Coupling(f),
        });
    }
    let speed = schema::MAX_SPEED_RAD_S;
    let torque = schema::MAX_TORQUE_N_M;
    let strings = format!("at most {MAX_STRING_BYTES} bytes");
    out.extend([
        node_spec("config_file", Kind::String, "A gearphase TOML config read at start-up; -p values override it", "", Range::None, ReadOnly),
        node_spec("publish_rate", Double, "Rate of ~/dte, ~/mesh_force, ~/joint_states, ~/dte_batch and /clock, Hz of simulated time", "", Range::Float(1.0, 100_000.0), Yes),
        node_spec("real_time_factor", Double, "Simulated seconds per wall-clock second (0 = as fast as possible, publishing /clock)", "0, or in [1e-6, 1e6]", Range::Float(0.0, 1e6), Yes),
        node_spec("min_speed_rad_s", Double, "Smallest accepted ~/cmd_speed, rad/s", "at most max_speed_rad_s", Range::Float(-speed, speed), Yes),
        node_spec("max_speed_rad_s", Double, "Largest accepted ~/cmd_speed, rad/s", "at least min_speed_rad_s", Range::Float(-speed, speed), Yes),
        node_spec("max_torque_n_m", Double, "Largest accepted magnitude of ~/cmd_torque and ~/cmd_load_torque, N m", "> 0", Range::Float(0.0, torque), Yes),
        node_spec("publish_batch", Bool, "Publish ~/dte_batch (every internal sample)", "", Range::None, Yes),
        node_spec("publish_clock", Bool, "Publish /clock also when paced (always on when real_time_factor = 0)", "", Range::None, Yes),
        node_spec("frame_id", Kind::String, "frame_id of the stamped messages", &strings, Range::None, Yes),
        node_spec("joint_names", StringArray, "Names of the pinion and gear joints in ~/joint_states", &format!("exactly two names, each {strings}"), Range::None, Yes),
        node_spec("qos_profile", Kind::String, "QoS of the outputs", "one of: reliable (keep last 10), sensor_data (best effort, keep last 5)", Range::None, ReadOnly),
        node_spec("service_mapping", Kind::String, "Request/reply layout of the parameter services", "one of: enhanced (rmw_fastrtps, RustDDS), cyclone (rmw_cyclonedds)", Range::None, ReadOnly),
        node_spec("chain_stage", Kind::Integer, "With a chain train as config_file (input at prescribed speed, then shaft - mesh per stage): simulate its stage K alone as a flange stage, 0 = the whole train", "", Range::Int(0, gearphase::train::MAX_BODIES as i64), ReadOnly),
        node_spec("managed", Bool, "Run as a lifecycle (managed) node: start unconfigured, publish only when active", "", Range::None, ReadOnly),
        node_spec("start_state", Kind::String, "simulation_interfaces state at start (playing runs at once; paused waits for StepSimulation or SetSimulationState)", "one of: playing, paused, stopped", Range::None, ReadOnly),
        node_spec("use_sim_time", Bool, "Whether the node follows /clock: never, it is the clock (it publishes /clock when stepped or unpaced)", "false only", Range::None, Yes),
    ]);
    out
}

/// Every parameter the node declares: the model's first (the core schema's rows, named as in
/// the TOML config of the `gearphase` CLI), then the node's own.
pub static SPECS: LazyLock<Vec<Spec>> = LazyLock::new(build_specs);

/// The spec of `name`, if declared.
pub fn spec_of(name: &str) -> Option<&'static Spec> {
    SPECS.iter().find(|s| s.name == name)
}

/// QoS of the node's outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QosChoice {
    /// Reliable, volatile, keep last 10 (ROS default).
    Reliable,
    /// Best effort, volatile, keep last 5 (ROS sensor data).
    SensorData,
}

/// Layout of service requests and replies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mapping {
    /// Request id in the RTPS sample identity (rmw_fastrtps, RustDDS).
    Enhanced,
    /// A 16-byte header in the payload (rmw_cyclonedds).
    Cyclone,
}

/// The node's own settings.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeSettings {
    /// Config file read at start-up ("" = none).
    pub config_file: String,
    /// Output rate, Hz of simulated time.
    pub publish_rate_hz: f64,
    /// Pacing, 0 = unpaced.
    pub real_time_factor: f64,
    /// Accepted speed range, rad/s.
    pub min_speed_rad_s: f64,
    /// Accepted speed range, rad/s.
    pub max_speed_rad_s: f64,
    /// Accepted torque magnitude, N m.
    pub max_torque_n_m: f64,
    /// Publish `~/dte_batch`.
    pub publish_batch: bool,
    /// Publish `/clock` when paced too.
    pub publish_clock: bool,
    /// frame_id of stamped messages.
    pub frame_id: String,
    /// Joint names of `~/joint_states`.
    pub joint_names: [String; 2],
    /// Output QoS.
    pub qos: QosChoice,
    /// Service layout.
    pub mapping: Mapping,
    /// A lifecycle (managed) node.
    pub managed: bool,
    /// The stage of a chain train to run (0 = the whole train).
    pub chain_stage: i64,
    /// The pair's coupling to its neighbours.
    pub coupling: Coupling,
    /// Simulation state at start.
    pub start_state: StartState,
}

/// The `simulation_interfaces` state a node starts in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartState {
    /// Running (paced or not).
    Playing,
    /// Paused at time 0: advances only when stepped.
    Paused,
    /// Stopped (paused at the start).
    Stopped,
}

impl Default for NodeSettings {
    fn default() -> Self {
        NodeSettings {
            config_file: String::new(),
            publish_rate_hz: 1000.0,
            real_time_factor: 1.0,
            min_speed_rad_s: 0.0,
            // About 10 500 rpm: above every speed of the paper's study.
            max_speed_rad_s: 1100.0,
            max_torque_n_m: 1.0e5,
            publish_batch: true,
            publish_clock: false,
            frame_id: String::new(),
            joint_names: ["pinion_joint".into(), "gear_joint".into()],
            qos: QosChoice::Reliable,
            mapping: Mapping::Enhanced,
            managed: false,
            chain_stage: 0,
            coupling: Coupling::default(),
            start_state: StartState::Playing,
        }
    }
}

/// The model config and the node settings: everything the parameters describe.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Settings {
    /// The model.
    pub config: Config,
    /// The node.
    pub node: NodeSettings,
    /// The train of a train file given as `config_file` (then the pair's `config` is unused).
    pub train: Option<TrainConfig>,
}

/// A rejected parameter value or change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter {name}: {reason}")]
pub struct ParamError {
    /// The parameter.
    pub name: String,
    /// Why, naming the value and what is allowed.
    pub reason: String,
}

fn err(name: &str, reason: impl Into<String>) -> ParamError {
    ParamError {
        name: name.to_owned(),
        reason: reason.into(),
    }
}

fn describe_value(v: &ParameterValue) -> String {
    match v {
        ParameterValue::NotSet => "not set".into(),
        ParameterValue::Boolean(b) => format!("{b} (bool)"),
        ParameterValue::Integer(i) => format!("{i} (integer)"),
        ParameterValue::Double(d) => format!("{d} (double)"),
        ParameterValue::String(s) => format!("{s:?} (string)"),
        ParameterValue::ByteArray(a) => format!("{a:?} (byte array)"),
        ParameterValue::BooleanArray(a) => format!("{a:?} (bool array)"),
        ParameterValue::IntegerArray(a) => format!("{a:?} (integer array)"),
        ParameterValue::DoubleArray(a) => format!("{a:?} (double array)"),
        ParameterValue::StringArray(a) => format!("{a:?} (string array)"),
    }
}

/// `value` as the spec's kind (integers widen to doubles), or an error naming both types.
fn coerce(spec: &Spec, value: &ParameterValue) -> Result<ParameterValue, ParamError> {
    use ParameterValue as P;
    let ok = match (spec.kind, value) {
        (Kind::Bool, P::Boolean(_))
        | (Kind::Integer, P::Integer(_))
        | (Kind::Double, P::Double(_))
        | (Kind::String, P::String(_))
        | (Kind::DoubleArray, P::DoubleArray(_))
        | (Kind::StringArray, P::StringArray(_)) => value.clone(),
        (Kind::Double, P::Integer(i)) => P::Double(*i as f64),
        (Kind::DoubleArray, P::IntegerArray(a)) => {
            P::DoubleArray(a.iter().map(|&i| i as f64).collect())
        }
        // An empty YAML list parses as an empty string array.
        (Kind::DoubleArray, P::StringArray(a)) if a.is_empty() => P::DoubleArray(Vec::new()),
        _ => {
            return Err(err(
                &spec.name,
                format!(
                    "expected a {} value, got {}",
                    spec.kind.name(),
                    describe_value(value)
                ),
            ))
        }
    };
    Ok(ok)
}

impl Settings {
    /// The current value of parameter `name`.
    pub fn get(&self, name: &str) -> Option<ParameterValue> {
        match spec_of(name)?.source {
            Source::Node => self.node_get(name),
            Source::Coupling(f) => Some(to_ros(&f.get(&self.node.coupling))),
            Source::Field(f) => Some(to_ros(&f.get(&self.config))),
            Source::SubPairs(f) => Some(ParameterValue::DoubleArray(
                schema::SUB_PAIRS
                    .items(&self.config)
                    .iter()
                    .map(|p| match f.get(p) {
                        Value::Real(x) => x,
                        _ => f64::NAN,
                    })
                    .collect(),
            )),
        }
    }

    fn node_get(&self, name: &str) -> Option<ParameterValue> {
        use ParameterValue as P;
        let n = &self.node;
        Some(match name {
            "config_file" => P::String(n.config_file.clone()),
            "publish_rate" => P::Double(n.publish_rate_hz),
            "real_time_factor" => P::Double(n.real_time_factor),
            "min_speed_rad_s" => P::Double(n.min_speed_rad_s),
            "max_speed_rad_s" => P::Double(n.max_speed_rad_s),
            "max_torque_n_m" => P::Double(n.max_torque_n_m),
            "publish_batch" => P::Boolean(n.publish_batch),
            "publish_clock" => P::Boolean(n.publish_clock),
            "frame_id" => P::String(n.frame_id.clone()),
            "joint_names" => P::StringArray(n.joint_names.to_vec()),
            "qos_profile" => P::String(
                match n.qos {
                    QosChoice::Reliable => "reliable",
                    QosChoice::SensorData => "sensor_data",
                }
                .into(),
            ),
            "service_mapping" => P::String(
                match n.mapping {
                    Mapping::Enhanced => "enhanced",
                    Mapping::Cyclone => "cyclone",
                }
                .into(),
            ),
            "managed" => P::Boolean(n.managed),
            "chain_stage" => P::Integer(n.chain_stage),
            "start_state" => P::String(
                match n.start_state {
                    StartState::Playing => "playing",
                    StartState::Paused => "paused",
                    StartState::Stopped => "stopped",
                }
                .into(),
            ),
            "use_sim_time" => P::Boolean(false),
            _ => return None,
        })
    }

    /// Every declared parameter with its current value, in table order.
    pub fn all(&self) -> Vec<(&'static str, ParameterValue)> {
        SPECS
            .iter()
            .map(|s| {
                (
                    s.name.as_str(),
                    self.get(&s.name).unwrap_or(ParameterValue::NotSet),
                )
            })
            .collect()
    }

    /// The settings with the given parameters changed, validated as a whole. The first bad
    /// value stops it; `self` is untouched either way. Read-only and restart-only parameters are
    /// accepted here (start-up); [`Settings::check_live`] guards a running node.
    pub fn with(&self, changes: &[(String, ParameterValue)]) -> Result<Settings, ParamError> {
        let mut node = self.node.clone();
        let mut config = self.config.clone();
        let mut arrays: Vec<(&'static Field<SubPair>, &str, Vec<f64>)> = Vec::new();
        let mut touched_model = false;
        for (name, value) in changes {
            let spec = spec_of(name).ok_or_else(|| {
                err(
                    name,
                    "not declared by this node (see `gear_pair_node --help` for the list)",
                )
            })?;
            let value = coerce(spec, value)?;
            match spec.source {
                Source::Node => {
                    set_node(&mut node, name, &value)?;
                }
                Source::Coupling(f) => {
                    if f.name == "mode"
                        && !matches!(&value, ParameterValue::String(m) if m == "prescribed-speed" || m == "flange")
                    {
                        return Err(err(
                            name,
                            format!(
                                "{} is not one of: prescribed-speed, flange (torque-driven is \
                                 GearPair.fmu's)",
                                describe_value(&value)
                            ),
                        ));
                    }
                    f.set(name, &mut node.coupling, &from_ros(&value))
                        .map_err(|e| config_err(&e))?;
                }
                Source::Field(f) => {
                    touched_model = true;
                    f.set(f.name, &mut config, &from_ros(&value))
                        .map_err(|e| config_err(&e))?;
                }
                Source::SubPairs(f) => {
                    let ParameterValue::DoubleArray(vals) = value else {
                        return Err(err(name, "expected a double array"));
                    };
                    if vals.len() > MAX_SUB_PAIRS {
                        return Err(err(
                            name,
                            format!("{} entries, at most {MAX_SUB_PAIRS} sub-pairs", vals.len()),
                        ));
                    }
                    touched_model = true;
                    arrays.retain(|(g, _, _)| g.name != f.name);
                    arrays.push((f, name, vals));
                }
            }
        }
        check_node(&node)?;
        if !arrays.is_empty() {
            set_sub_pairs(&mut config, &arrays)?;
        }
        if touched_model {
            config.validate().map_err(|e| config_err(&e))?;
        }
        let step_s = self
            .train
            .as_ref()
            .map_or(config.solver.step_s, |t| t.solver.step_s);
        let per_tick = 1.0 / node.publish_rate_hz / step_s;
        if per_tick > MAX_STEPS_PER_TICK {
            let name = changes
                .iter()
                .rev()
                .map(|c| c.0.as_str())
                .find(|n| *n == "publish_rate" || *n == "solver.step_s")
                .unwrap_or("solver.step_s");
            return Err(err(
                name,
                format!(
                    "one publish period (1 / {} Hz) would take {per_tick:.3e} solver steps of {:e} s, \
                     at most {MAX_STEPS_PER_TICK:e}: raise publish_rate or solver.step_s",
                    node.publish_rate_hz, step_s
                ),
            ));
        }
        if let Some(t) = &self.train {
            let work = per_tick.ceil() * t.step_work();
            let max = gearphase::schema::MAX_ADVANCE_WORK;
            if work > max {
                let name = changes
                    .iter()
                    .rev()
                    .map(|c| c.0.as_str())
                    .find(|n| *n == "publish_rate" || *n == "solver.step_s")
                    .unwrap_or("publish_rate");
                return Err(err(
                    name,
                    format!(
                        "one publish period (1 / {} Hz) of this train would be {work:.3e} units \
                         of work ({per_tick:.3e} steps of {:.0} each), at most {max:e}: raise \
                         publish_rate",
                        node.publish_rate_hz,
                        t.step_work()
                    ),
                ));
            }
        }
        Ok(Settings {
            config,
            node,
            train: self.train.clone(),
        })
    }

    /// Whether a running node can take a change of `name`; the error gives the reason.
    pub fn check_live(name: &str) -> Result<(), ParamError> {
        match spec_of(name).map(|s| s.live) {
            None => Err(err(name, "not declared by this node")),
            Some(Live::Yes) => Ok(()),
            Some(Live::Restart) => Err(err(
                name,
                "cannot change while running: it changes the inertias or geometry that define the \
                 state's coordinates; restart the node with --ros-args -p NAME:=VALUE",
            )),
            Some(Live::ReadOnly) => Err(err(name, "read-only: fixed when the node starts")),
        }
    }

    /// A ROS parameter descriptor of `name`.
    pub fn descriptor(name: &str) -> raw::ParameterDescriptor {
        let Some(s) = spec_of(name) else {
            return ParameterDescriptor::unknown(name).into();
        };
        let range = match s.range {
            Range::None => NumericRange::NotSpecified,
            Range::Int(a, b) => NumericRange::IntegerRange {
                from_value: a,
                to_value: b,
                step: 0,
            },
            Range::Float(a, b) => NumericRange::FloatingPointRange {
                from_value: a,
                to_value: b,
                step: 0.0,
            },
        };
        let mut constraints = s.constraints.to_owned();
        if s.live == Live::Restart {
            if !constraints.is_empty() {
                constraints.push_str("; ");
            }
            constraints.push_str("set at start-up only");
        }
        ParameterDescriptor {
            name: s.name.clone(),
            param_type: s.kind.ros_type(),
            description: s.description.to_owned(),
            additional_constraints: constraints,
            read_only: s.live == Live::ReadOnly,
            dynamic_typing: false,
            range,
        }
        .into()
    }
}

/// A core error as a parameter error: the parameter is the field the error names (for a
/// sub-pair element, `mesh.sub_pairs[2].phase`, the array parameter `mesh.sub_pairs.phase`).
fn config_err(e: &ConfigError) -> ParamError {
    let field = e.field().unwrap_or("config");
    let list = schema::SUB_PAIRS.name;
    let name = match field.strip_prefix(list).and_then(|r| r.strip_prefix('[')) {
        Some(rest) => match rest.split_once("].") {
            Some((_, f)) => format!("{list}.{f}"),
            None => list.to_owned(),
        },
        None if field.starts_with(list) => list.to_owned(),
        None => field.to_owned(),
    };
    let name = if spec_of(&name).is_some() {
        name
    } else {
        format!("{list}.width_share")
    };
    err(&name, e.to_string())
}

/// A core value as a ROS parameter value.
fn to_ros(v: &Value) -> ParameterValue {
    match v {
        Value::Real(x) => ParameterValue::Double(*x),
        Value::Integer(i) => ParameterValue::Integer(*i),
        Value::Choice(s) => ParameterValue::String(s.clone()),
        Value::Unset => ParameterValue::NotSet,
    }
}

/// A ROS parameter value (already coerced to its spec's kind) as a core value.
fn from_ros(v: &ParameterValue) -> Value {
    match v {
        ParameterValue::Double(x) => Value::Real(*x),
        ParameterValue::Integer(i) => Value::Integer(*i),
        ParameterValue::String(s) => Value::Choice(s.clone()),
        _ => Value::Unset,
    }
}

/// Applies the sub-pair arrays: the arrays not given keep their current entries, and all
/// three must then have one length, which becomes the number of sub-pairs.
fn set_sub_pairs(
    config: &mut Config,
    arrays: &[(&'static Field<SubPair>, &str, Vec<f64>)],
) -> Result<(), ParamError> {
    let list = &schema::SUB_PAIRS;
    let current: Vec<Vec<f64>> = list
        .fields
        .iter()
        .map(|f| {
            arrays
                .iter()
                .find(|(g, _, _)| g.name == f.name)
                .map(|(_, _, v)| v.clone())
                .unwrap_or_else(|| {
                    list.items(config)
                        .iter()
                        .map(|p| match f.get(p) {
                            Value::Real(x) => x,
                            _ => f64::NAN,
                        })
                        .collect()
                })
        })
        .collect();
    let name = arrays[arrays.len() - 1].1;
    let n = current[0].len();
    if current.iter().any(|v| v.len() != n) {
        let lens: Vec<String> = current.iter().map(|v| v.len().to_string()).collect();
        let names: Vec<&str> = list.fields.iter().map(|f| f.name).collect();
        return Err(err(
            name,
            format!(
                "the {}.{{{}}} arrays must have equal length (now {}); set them together with \
                 set_parameters_atomically",
                list.name,
                names.join(", "),
                lens.join(" / ")
            ),
        ));
    }
    list.resize(config, n).map_err(|e| config_err(&e))?;
    for (f, vals) in list.fields.iter().zip(&current) {
        for (i, x) in vals.iter().enumerate() {
            let path = list.path(i, f);
            config
                .set(&path, &Value::Real(*x))
                .map_err(|e| config_err(&e))?;
        }
    }
    Ok(())
}

fn set_node(n: &mut NodeSettings, name: &str, v: &ParameterValue) -> Result<bool, ParamError> {
    use ParameterValue as P;
    let choice = |v: &ParameterValue, allowed: &[&str]| -> Result<String, ParamError> {
        match v {
            P::String(s) if allowed.contains(&s.as_str()) => Ok(s.clone()),
            _ => Err(err(
                name,
                format!(
                    "{} is not one of: {}",
                    describe_value(v),
                    allowed.join(", ")
                ),
            )),
        }
    };
    let short = |s: &String| -> Result<String, ParamError> {
        if s.len() <= MAX_STRING_BYTES {
            Ok(s.clone())
        } else {
            Err(err(
                name,
                format!("{} bytes, at most {MAX_STRING_BYTES}", s.len()),
            ))
        }
    };
    match (name, v) {
        ("config_file", P::String(s)) => n.config_file = s.clone(),
        ("publish_rate", P::Double(d)) => n.publish_rate_hz = *d,
        ("real_time_factor", P::Double(d)) => n.real_time_factor = *d,
        ("min_speed_rad_s", P::Double(d)) => n.min_speed_rad_s = *d,
        ("max_speed_rad_s", P::Double(d)) => n.max_speed_rad_s = *d,
        ("max_torque_n_m", P::Double(d)) => n.max_torque_n_m = *d,
        ("publish_batch", P::Boolean(b)) => n.publish_batch = *b,
        ("publish_clock", P::Boolean(b)) => n.publish_clock = *b,
        ("frame_id", P::String(s)) => n.frame_id = short(s)?,
        ("joint_names", P::StringArray(a)) => {
            let [a, b] = a.as_slice() else {
                return Err(err(
                    name,
                    format!("needs exactly two names, got {}", a.len()),
                ));
            };
            n.joint_names = [short(a)?, short(b)?];
        }
        ("qos_profile", v) => {
            n.qos = match choice(v, &["reliable", "sensor_data"])?.as_str() {
                "reliable" => QosChoice::Reliable,
                _ => QosChoice::SensorData,
            }
        }
        ("service_mapping", v) => {
            n.mapping = match choice(v, &["enhanced", "cyclone"])?.as_str() {
                "enhanced" => Mapping::Enhanced,
                _ => Mapping::Cyclone,
            }
        }
        ("managed", P::Boolean(b)) => n.managed = *b,
        ("chain_stage", P::Integer(k)) => {
            if !(0..=gearphase::train::MAX_BODIES as i64).contains(k) {
                return Err(err(
                    name,
                    format!("{k} is outside [0, {}]", gearphase::train::MAX_BODIES),
                ));
            }
            n.chain_stage = *k
        }
        ("start_state", v) => {
            n.start_state = match choice(v, &["playing", "paused", "stopped"])?.as_str() {
                "playing" => StartState::Playing,
                "paused" => StartState::Paused,
                _ => StartState::Stopped,
            }
        }
        ("use_sim_time", P::Boolean(false)) => {}
        ("use_sim_time", P::Boolean(true)) => {
            return Err(err(
                name,
                "true is not supported: this node is the simulation's clock (it publishes /clock \
                 when stepped or unpaced); set use_sim_time:=true on the nodes that follow it",
            ))
        }
        _ => return Ok(false),
    }
    Ok(true)
}

fn check_node(n: &NodeSettings) -> Result<(), ParamError> {
    let finite_in = |name: &str, v: f64, lo: f64, hi: f64, open_lo: bool| {
        let above = if open_lo { v > lo } else { v >= lo };
        if v.is_finite() && above && v <= hi {
            Ok(())
        } else {
            let l = if open_lo { "(" } else { "[" };
            Err(err(name, format!("{v} is outside {l}{lo}, {hi}]")))
        }
    };
    finite_in("publish_rate", n.publish_rate_hz, 1.0, 100_000.0, false)?;
    finite_in("real_time_factor", n.real_time_factor, 0.0, 1e6, false)?;
    if n.real_time_factor > 0.0 && n.real_time_factor < 1e-6 {
        return Err(err(
            "real_time_factor",
            format!(
                "{} is neither 0 (unpaced) nor in [1e-6, 1e6]",
                n.real_time_factor
            ),
        ));
    }
    finite_in("min_speed_rad_s", n.min_speed_rad_s, -1e5, 1e5, false)?;
    finite_in("max_speed_rad_s", n.max_speed_rad_s, -1e5, 1e5, false)?;
    finite_in("max_torque_n_m", n.max_torque_n_m, 0.0, 1e9, true)?;
    if n.min_speed_rad_s > n.max_speed_rad_s {
        return Err(err(
            "min_speed_rad_s",
            format!(
                "{} is above max_speed_rad_s = {}",
                n.min_speed_rad_s, n.max_speed_rad_s
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every schema row is a parameter (the rows cover the config, a core test checks), except
    /// the sweep protocol of the CLI and the load torque, which is a command here
    /// (~/cmd_load_torque; by default To = r2/r1 Ti); every dotted parameter is a schema row or
    /// a sub-pair array or a coupling row; every parameter has a value.
    #[test]
    fn table_covers_every_model_field() {
        let mut names: Vec<String> = schema::FIELDS
            .iter()
            .filter(|f| f.scope != Scope::Protocol && f.name != "load.load_torque_n_m")
            .map(|f| f.name.to_string())
            .collect();
        names.extend(
            schema::SUB_PAIRS
                .fields
                .iter()
                .map(|f| format!("{}.{}", schema::SUB_PAIRS.name, f.name)),
        );
        let coupling: Vec<String> = schema::train::COUPLING
            .iter()
            .filter(|f| f.name != "torque_extrapolation")
            .map(|f| format!("coupling.{}", f.name))
            .collect();
        for n in &names {
            assert!(spec_of(n).is_some(), "config field {n} has no parameter");
        }
        let s = Settings::default();
        for spec in SPECS.iter() {
            assert!(s.get(&spec.name).is_some(), "{} has no value", spec.name);
            if spec.name.contains('.') {
                assert!(
                    names.contains(&spec.name) || coupling.contains(&spec.name),
                    "{} is not a config field",
                    spec.name
                );
            }
        }
    }

    #[test]
    fn set_validates_with_the_core_and_leaves_self_alone() {
        let s = Settings::default();
        let t = s
            .with(&[("mesh.contact_ratio".into(), ParameterValue::Double(1.4))])
            .unwrap();
        assert_eq!(t.config.mesh.contact_ratio, 1.4);
        assert_eq!(s.config.mesh.contact_ratio, 1.75);
        let e = s
            .with(&[("mesh.contact_ratio".into(), ParameterValue::Double(2.5))])
            .unwrap_err();
        assert_eq!(e.name, "mesh.contact_ratio");
        assert!(
            e.reason.contains("2.5") && e.reason.contains("[1, 2]"),
            "{e}"
        );
        let e = s
            .with(&[(
                "mesh.contact_ratio".into(),
                ParameterValue::String("x".into()),
            )])
            .unwrap_err();
        assert!(e.reason.contains("expected a double"), "{e}");
        let e = s
            .with(&[("mesh.gear".into(), ParameterValue::String("helical".into()))])
            .unwrap_err();
        assert!(e.reason.contains("helical"), "{e}");
        let e = s
            .with(&[("nope".into(), ParameterValue::Boolean(true))])
            .unwrap_err();
        assert!(e.reason.contains("not declared"), "{e}");
        let e = s
            .with(&[("publish_rate".into(), ParameterValue::Double(f64::NAN))])
            .unwrap_err();
        assert_eq!(e.name, "publish_rate");
        let e = s
            .with(&[("max_speed_rad_s".into(), ParameterValue::Double(-5.0))])
            .unwrap_err();
        assert!(e.reason.contains("above max_speed_rad_s"), "{e}");
        // Pacing and rate bounds keep every time span of the loop finite.
        for (name, v) in [
            ("real_time_factor", 1e-9),
            ("publish_rate", 0.5),
            ("publish_rate", 1e9),
        ] {
            let e = s
                .with(&[(name.into(), ParameterValue::Double(v))])
                .unwrap_err();
            assert_eq!(e.name, name, "{e}");
        }
        assert!(s
            .with(&[("real_time_factor".into(), ParameterValue::Double(0.0))])
            .is_ok());
        // Integers widen to doubles, as `ros2 param set x 2` sends an integer.
        let t = s
            .with(&[("gear.backlash_m".into(), ParameterValue::Integer(0))])
            .unwrap();
        assert_eq!(t.config.gear.backlash_m, 0.0);
    }

    #[test]
    fn sub_pairs_change_length_only_together() {
        let s = Settings::default()
            .with(&[("mesh.gear".into(), ParameterValue::String("phasing".into()))])
            .unwrap();
        let three = |a: Vec<f64>, b: Vec<f64>, c: Vec<f64>| {
            vec![
                (
                    "mesh.gear".to_string(),
                    ParameterValue::String("sub-pairs".into()),
                ),
                (
                    "mesh.sub_pairs.width_share".to_string(),
                    ParameterValue::DoubleArray(a),
                ),
                (
                    "mesh.sub_pairs.contact_ratio".to_string(),
                    ParameterValue::DoubleArray(b),
                ),
                (
                    "mesh.sub_pairs.phase".to_string(),
                    ParameterValue::DoubleArray(c),
                ),
            ]
        };
        let t = s
            .with(&three(vec![0.5, 0.5], vec![1.4, 1.6], vec![0.0, 0.6]))
            .unwrap();
        assert_eq!(t.config.mesh.sub_pairs.len(), 2);
        assert_eq!(
            t.get("mesh.sub_pairs.contact_ratio"),
            Some(ParameterValue::DoubleArray(vec![1.4, 1.6]))
        );
        let e = t
            .with(&[(
                "mesh.sub_pairs.phase".into(),
                ParameterValue::DoubleArray(vec![0.0, 0.5, 0.2]),
            )])
            .unwrap_err();
        assert!(e.reason.contains("equal"), "{e}");
    }

    #[test]
    fn live_rules_and_descriptors() {
        assert!(Settings::check_live("mesh.damping_ratio").is_ok());
        let e = Settings::check_live("gear.inertia_pinion_kg_m2").unwrap_err();
        assert!(e.reason.contains("restart"), "{e}");
        assert!(Settings::check_live("qos_profile")
            .unwrap_err()
            .reason
            .contains("read-only"));
        let d = Settings::descriptor("mesh.contact_ratio");
        assert_eq!(d.r#type, ParameterType::Double as u8);
        assert_eq!(d.floating_point_range.len(), 1);
        assert_eq!(d.floating_point_range[0].to_value, 2.0);
        assert!(!d.description.is_empty());
    }

    /// The node's model parameters are the schema's rows: same range in the descriptor, and
    /// for each bound and one step beyond it the node accepts exactly what the core accepts
    /// for the whole config (`Config::with`, the reference), naming the same field when not.
    #[test]
    fn model_parameters_agree_with_the_core() {
        use gearphase::schema::{Kind as K, Value as V};
        let s = Settings::default();
        let mut checked = 0;
        for spec in SPECS.iter() {
            let Source::Field(f) = spec.source else {
                continue;
            };
            let d = Settings::descriptor(&spec.name);
            let probes: Vec<(V, ParameterValue)> = match f.kind {
                K::Real => {
                    assert_eq!(d.floating_point_range[0].from_value, f.min, "{}", f.name);
                    assert_eq!(d.floating_point_range[0].to_value, f.max, "{}", f.name);
                    let e = |x: f64| x.abs().max(1e-300) * 1e-9;
                    [f.min, f.max, f.min - e(f.min), f.max + e(f.max)]
                        .into_iter()
                        .map(|x| (V::Real(x), ParameterValue::Double(x)))
                        .collect()
                }
                K::Integer => {
                    assert_eq!(d.integer_range[0].from_value, f.min as i64, "{}", f.name);
                    assert_eq!(d.integer_range[0].to_value, f.max as i64, "{}", f.name);
                    [
                        f.min as i64,
                        f.max as i64,
                        f.min as i64 - 1,
                        f.max as i64 + 1,
                    ]
                    .into_iter()
                    .map(|i| (V::Integer(i), ParameterValue::Integer(i)))
                    .collect()
                }
                K::Choice(names) => names
                    .iter()
                    .map(|n| n.to_string())
                    .chain(["helical".to_string()])
                    .map(|n| (V::Choice(n.clone()), ParameterValue::String(n)))
                    .collect(),
                K::OptionalReal => unreachable!("not a node parameter"),
            };
            for (core_value, ros_value) in probes {
                let core = s.config.with(&[(f.name, core_value.clone())]);
                let node = s.with(&[(spec.name.clone(), ros_value)]);
                match (&core, &node) {
                    (Ok(a), Ok(b)) => assert_eq!(a, &b.config, "{} = {core_value}", f.name),
                    (Err(a), Err(b)) => {
                        // A sub-pair error names the array parameter it is in.
                        let field = a.field().unwrap_or_default();
                        if field.starts_with(schema::SUB_PAIRS.name) {
                            assert!(b.name.starts_with("mesh.sub_pairs."), "{}", b.name);
                        } else {
                            assert_eq!(b.name, field, "{} = {core_value}", f.name);
                        }
                        assert_eq!(b.reason, a.to_string());
                    }
                    _ => panic!("{} = {core_value}: core {core:?}, node {node:?}", f.name),
                }
            }
            checked += 1;
        }
        assert!(checked >= 20, "{checked}");
    }

    /// Strings are bounded (a 1 MB frame_id is refused, naming the bound), and so is the work
    /// of one tick: a step so small that one publish period needs more than
    /// MAX_STEPS_PER_TICK steps is refused whichever parameter makes it so.
    #[test]
    fn strings_and_tick_work_are_bounded() {
        let s = Settings::default();
        let big = "x".repeat(1 << 20);
        let e = s
            .with(&[("frame_id".into(), ParameterValue::String(big.clone()))])
            .unwrap_err();
        assert!(e.reason.contains("at most 256"), "{e}");
        let e = s
            .with(&[(
                "joint_names".into(),
                ParameterValue::StringArray(vec!["a".into(), big]),
            )])
            .unwrap_err();
        assert_eq!(e.name, "joint_names");
        assert!(Settings::descriptor("frame_id")
            .additional_constraints
            .contains("256 bytes"));
        let e = s
            .with(&[
                ("publish_rate".into(), ParameterValue::Double(1.0)),
                ("solver.step_s".into(), ParameterValue::Double(1e-9)),
            ])
            .unwrap_err();
        assert_eq!(e.name, "solver.step_s", "{e}");
        assert!(e.reason.contains("solver steps"), "{e}");
        let fast = s
            .with(&[("solver.step_s".into(), ParameterValue::Double(1e-9))])
            .unwrap();
        let e = fast
            .with(&[("publish_rate".into(), ParameterValue::Double(10.0))])
            .unwrap_err();
        assert_eq!(e.name, "publish_rate", "{e}");
        let e = s
            .with(&[("solver.step_s".into(), ParameterValue::Double(1e-300))])
            .unwrap_err();
        assert_eq!(e.name, "solver.step_s", "{e}");
    }
}
