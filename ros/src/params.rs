//! The node's ROS 2 parameters: every model parameter of the core [`Config`] under its TOML
//! name (`mesh.contact_ratio`, `gear.backlash_m`, ...) and the node's own settings
//! (`publish_rate`, `real_time_factor`, ...), one table with description, range and whether a
//! running node can take a change.
//!
//! [`Settings`] is the single source of truth: a parameter's value is read from it and a change
//! produces a new, validated `Settings` or an error naming the parameter, the value and the
//! allowed range; nothing is half-applied.

use gearphase::params::{MAX_FOURIER_TERMS, MAX_SUB_PAIRS};
use gearphase::Config;
use ros2_client::parameters::{raw, NumericRange, ParameterDescriptor, ParameterType};
use ros2_client::ParameterValue;
use serde_json::Value;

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

/// The advertised numeric range of a parameter (informational for numbers that the core
/// validates itself; the core's check is the authority).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// None advertised.
    None,
    /// Inclusive integer range.
    Int(i64, i64),
    /// Inclusive floating-point range.
    Float(f64, f64),
}

/// One parameter of the table.
#[derive(Debug, Clone, Copy)]
pub struct Spec {
    /// Parameter name (dotted for the model's tables).
    pub name: &'static str,
    /// Declared type.
    pub kind: Kind,
    /// What it is, with unit.
    pub description: &'static str,
    /// Constraints in words (choices, exclusive bounds).
    pub constraints: &'static str,
    /// Advertised range.
    pub range: Range,
    /// Whether a running node takes a change.
    pub live: Live,
}

const fn spec(
    name: &'static str,
    kind: Kind,
    description: &'static str,
    constraints: &'static str,
    range: Range,
    live: Live,
) -> Spec {
    Spec {
        name,
        kind,
        description,
        constraints,
        range,
        live,
    }
}

use Kind::{Bool, Double, DoubleArray, Integer, StringArray};
use Live::{ReadOnly, Restart, Yes};

const MAX_FT: i64 = MAX_FOURIER_TERMS as i64;

/// Every parameter the node declares: the model's first (names as in the TOML config of the
/// `gearphase` CLI), then the node's own.
pub const SPECS: &[Spec] = &[
    spec("gear.teeth_pinion", Integer, "Teeth on the pinion, z1", "", Range::Int(5, 1000), Restart),
    spec("gear.teeth_gear", Integer, "Teeth on the gear, z2", "", Range::Int(5, 1000), Restart),
    spec("gear.module_m", Double, "Module, m", "> 0", Range::Float(0.0, 1.0), Restart),
    spec("gear.pressure_angle_deg", Double, "Pressure angle, degrees", "strictly between 0 and 45", Range::Float(0.0, 45.0), Restart),
    spec("gear.face_width_m", Double, "Face width, m (Table 1; not used by the dynamics)", "> 0", Range::Float(0.0, 10.0), Yes),
    spec("gear.youngs_modulus_pa", Double, "Young's modulus, Pa (Table 1; not used by the dynamics)", "> 0", Range::Float(0.0, 1e13), Yes),
    spec("gear.density_kg_m3", Double, "Density, kg/m^3 (Table 1; not used by the dynamics)", "> 0", Range::Float(0.0, 1e5), Yes),
    spec("gear.gear_mass_kg", Double, "Mass of one gear, kg (Table 1; not used by the dynamics)", "> 0", Range::Float(0.0, 1e6), Yes),
    spec("gear.base_radius_pinion_m", Double, "Base radius of the pinion, r1, m", "> 0", Range::Float(0.0, 100.0), Restart),
    spec("gear.base_radius_gear_m", Double, "Base radius of the gear, r2, m", "> 0", Range::Float(0.0, 100.0), Restart),
    spec("gear.inertia_pinion_kg_m2", Double, "Pinion inertia I1, kg m^2", "> 0", Range::Float(0.0, 1e9), Restart),
    spec("gear.inertia_gear_kg_m2", Double, "Gear inertia I2, kg m^2", "> 0", Range::Float(0.0, 1e9), Restart),
    spec("gear.inertia_driver_kg_m2", Double, "Driver inertia Im, kg m^2", "", Range::Float(0.0, 1e9), Restart),
    spec("gear.inertia_load_kg_m2", Double, "Load inertia IL, kg m^2", "", Range::Float(0.0, 1e9), Restart),
    spec("gear.backlash_m", Double, "Total backlash 2b along the line of action, m", "", Range::Float(0.0, 0.1), Yes),
    spec("mesh.gear", Kind::String, "Mesh stiffness function", "one of: normal, phasing, sub-pairs", Range::None, Yes),
    spec("mesh.mean_stiffness_n_m", Double, "Mean mesh stiffness km, N/m", "> 0", Range::Float(0.0, 1e13), Yes),
    spec("mesh.contact_ratio", Double, "Contact ratio CR", "", Range::Float(1.0, 2.0), Yes),
    spec("mesh.damping_ratio", Double, "Mesh damping ratio zeta (Eq. 5)", "", Range::Float(0.0, 2.0), Yes),
    spec("mesh.damping_basis", Kind::String, "Inertias Eq. 5 uses for the damping coefficient", "one of: gear-inertias, system-inertias", Range::None, Yes),
    spec("mesh.damping_when", Kind::String, "When the mesh damping force acts", "one of: always, in-contact", Range::None, Yes),
    spec("mesh.fourier_terms", Integer, "Fourier terms L of s(t), Eq. 6 (0 = exact sawtooth)", "", Range::Int(0, MAX_FT), Yes),
    spec("mesh.sub_pairs.width_share", DoubleArray, "Width share of each sub-pair (mesh.gear = sub-pairs)", "each in (0, 1], summing to 1; set the three mesh.sub_pairs.* arrays together (set_parameters_atomically) to change their length", Range::None, Yes),
    spec("mesh.sub_pairs.contact_ratio", DoubleArray, "Contact ratio of each sub-pair", "each in [1, 2]", Range::None, Yes),
    spec("mesh.sub_pairs.phase", DoubleArray, "Phase of each sub-pair, fraction of the base pitch", "finite", Range::None, Yes),
    spec("mesh.tooth_stiffness_basis", Kind::String, "How each sub-pair's tooth stiffness is set", "one of: mean-per-sub-pair, equal-tooth-stiffness", Range::None, Yes),
    spec("load.input_torque_n_m", Double, "Input torque Ti, N m (the initial ~/cmd_torque; setting it commands it)", "", Range::Float(-1e9, 1e9), Yes),
    spec("solver.method", Kind::String, "Time integration", "one of: rk5, exact, reference", Range::None, Yes),
    spec("solver.step_s", Double, "Internal step and sample interval, s", "> 0 and at most 1/omega_max", Range::Float(0.0, 1e-2), Yes),
    spec("solver.reference_substeps", Integer, "RK5 sub-steps per step in reference mode", "", Range::Int(1, 1000), Yes),
    // The node's own.
    spec("config_file", Kind::String, "A gearphase TOML config read at start-up; -p values override it", "", Range::None, ReadOnly),
    spec("publish_rate", Double, "Rate of ~/dte, ~/mesh_force, ~/joint_states, ~/dte_batch and /clock, Hz of simulated time", "", Range::Float(1.0, 100_000.0), Yes),
    spec("real_time_factor", Double, "Simulated seconds per wall-clock second (0 = as fast as possible, publishing /clock)", "0, or in [1e-6, 1e6]", Range::Float(0.0, 1e6), Yes),
    spec("min_speed_rad_s", Double, "Smallest accepted ~/cmd_speed, rad/s", "at most max_speed_rad_s", Range::Float(-1e5, 1e5), Yes),
    spec("max_speed_rad_s", Double, "Largest accepted ~/cmd_speed, rad/s", "at least min_speed_rad_s", Range::Float(-1e5, 1e5), Yes),
    spec("max_torque_n_m", Double, "Largest accepted magnitude of ~/cmd_torque and ~/cmd_load_torque, N m", "> 0", Range::Float(0.0, 1e9), Yes),
    spec("publish_batch", Bool, "Publish ~/dte_batch (every internal sample)", "", Range::None, Yes),
    spec("publish_clock", Bool, "Publish /clock also when paced (always on when real_time_factor = 0)", "", Range::None, Yes),
    spec("frame_id", Kind::String, "frame_id of the stamped messages", "", Range::None, Yes),
    spec("joint_names", StringArray, "Names of the pinion and gear joints in ~/joint_states", "exactly two names", Range::None, Yes),
    spec("qos_profile", Kind::String, "QoS of the outputs", "one of: reliable (keep last 10), sensor_data (best effort, keep last 5)", Range::None, ReadOnly),
    spec("service_mapping", Kind::String, "Request/reply layout of the parameter services", "one of: enhanced (rmw_fastrtps, RustDDS), cyclone (rmw_cyclonedds)", Range::None, ReadOnly),
];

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

fn pointer(name: &str) -> String {
    format!("/{}", name.replace('.', "/"))
}

const SUB_PAIR_FIELDS: [&str; 3] = ["width_share", "contact_ratio", "phase"];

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
                spec.name,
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
        let spec = spec_of(name)?;
        if let Some(v) = self.node_get(name) {
            return Some(v);
        }
        let json = serde_json::to_value(&self.config).ok()?;
        if let Some(field) = name.strip_prefix("mesh.sub_pairs.") {
            let pairs = json.pointer("/mesh/sub_pairs")?.as_array()?;
            let vals = pairs
                .iter()
                .map(|p| p.get(field).and_then(Value::as_f64).unwrap_or(f64::NAN))
                .collect();
            return Some(ParameterValue::DoubleArray(vals));
        }
        let v = json.pointer(&pointer(name))?;
        Some(match spec.kind {
            Kind::Bool => ParameterValue::Boolean(v.as_bool()?),
            Kind::Integer => ParameterValue::Integer(v.as_i64()?),
            Kind::Double => ParameterValue::Double(v.as_f64()?),
            Kind::String => ParameterValue::String(v.as_str()?.to_owned()),
            Kind::DoubleArray | Kind::StringArray => return None,
        })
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
            _ => return None,
        })
    }

    /// Every declared parameter with its current value, in table order.
    pub fn all(&self) -> Vec<(&'static str, ParameterValue)> {
        SPECS
            .iter()
            .map(|s| (s.name, self.get(s.name).unwrap_or(ParameterValue::NotSet)))
            .collect()
    }

    /// The settings with the given parameters changed, validated as a whole. The first bad
    /// value stops it; `self` is untouched either way. Read-only and restart-only parameters are
    /// accepted here (start-up); [`Settings::check_live`] guards a running node.
    pub fn with(&self, changes: &[(String, ParameterValue)]) -> Result<Settings, ParamError> {
        let mut node = self.node.clone();
        let mut json =
            serde_json::to_value(&self.config).map_err(|e| err("config", e.to_string()))?;
        let mut touched_model = None;
        for (name, value) in changes {
            let spec = spec_of(name).ok_or_else(|| {
                err(
                    name,
                    "not declared by this node (see `gear_pair_node --help` for the list)",
                )
            })?;
            let value = coerce(spec, value)?;
            if set_node(&mut node, name, &value)? {
                continue;
            }
            touched_model = Some(name.clone());
            set_model_json(&mut json, name, &value)?;
        }
        check_node(&node)?;
        if let Some(name) = changes
            .iter()
            .map(|c| c.0.as_str())
            .find(|n| n.starts_with("mesh.sub_pairs."))
        {
            check_sub_pairs(&mut json, name)?;
        }
        let config = match touched_model {
            None => self.config.clone(),
            Some(last) => {
                let cfg: Config =
                    serde_json::from_value(json).map_err(|e| err(&last, e.to_string()))?;
                cfg.validate().map_err(|e| {
                    let msg = e.to_string();
                    err(model_field_of(&msg).unwrap_or(&last), msg)
                })?;
                cfg
            }
        };
        Ok(Settings { config, node })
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
            name: s.name.to_owned(),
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

/// The `field` named at the start of a core `ConfigError` message ("mesh.contact_ratio = ...").
fn model_field_of(msg: &str) -> Option<&'static str> {
    SPECS
        .iter()
        .map(|s| s.name)
        .filter(|n| msg.contains(n))
        .max_by_key(|n| n.len())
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
    match (name, v) {
        ("config_file", P::String(s)) => n.config_file = s.clone(),
        ("publish_rate", P::Double(d)) => n.publish_rate_hz = *d,
        ("real_time_factor", P::Double(d)) => n.real_time_factor = *d,
        ("min_speed_rad_s", P::Double(d)) => n.min_speed_rad_s = *d,
        ("max_speed_rad_s", P::Double(d)) => n.max_speed_rad_s = *d,
        ("max_torque_n_m", P::Double(d)) => n.max_torque_n_m = *d,
        ("publish_batch", P::Boolean(b)) => n.publish_batch = *b,
        ("publish_clock", P::Boolean(b)) => n.publish_clock = *b,
        ("frame_id", P::String(s)) => n.frame_id = s.clone(),
        ("joint_names", P::StringArray(a)) => {
            let [a, b] = a.as_slice() else {
                return Err(err(
                    name,
                    format!("needs exactly two names, got {}", a.len()),
                ));
            };
            n.joint_names = [a.clone(), b.clone()];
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

fn set_model_json(json: &mut Value, name: &str, v: &ParameterValue) -> Result<(), ParamError> {
    use ParameterValue as P;
    if let Some(field) = name.strip_prefix("mesh.sub_pairs.") {
        let P::DoubleArray(vals) = v else {
            return Err(err(name, "expected a double array"));
        };
        if vals.len() > MAX_SUB_PAIRS {
            return Err(err(
                name,
                format!("{} entries, at most {MAX_SUB_PAIRS} sub-pairs", vals.len()),
            ));
        }
        let pairs = json
            .pointer_mut("/mesh/sub_pairs")
            .and_then(Value::as_array_mut)
            .ok_or_else(|| err(name, "config has no mesh.sub_pairs"))?;
        // Grow with placeholders (NaN fails validation unless the other arrays are set too).
        while pairs.len() < vals.len() {
            let mut o = serde_json::Map::new();
            for f in SUB_PAIR_FIELDS {
                o.insert(f.into(), Value::from(f64::NAN));
            }
            pairs.push(Value::Object(o));
        }
        for (i, p) in pairs.iter_mut().enumerate() {
            let Some(o) = p.as_object_mut() else { continue };
            match vals.get(i) {
                Some(&x) => {
                    o.insert(field.into(), finite_json(name, x)?);
                }
                None => {
                    o.insert(field.into(), Value::Null);
                }
            }
        }
        return Ok(());
    }
    let slot = json
        .pointer_mut(&pointer(name))
        .ok_or_else(|| err(name, "not a field of the model config"))?;
    *slot = match v {
        P::Boolean(b) => Value::from(*b),
        P::Integer(i) => Value::from(*i),
        P::Double(d) => finite_json(name, *d)?,
        P::String(s) => Value::from(s.clone()),
        other => {
            return Err(err(
                name,
                format!("unsupported value {}", describe_value(other)),
            ))
        }
    };
    Ok(())
}

/// After all changes: the three sub-pair arrays must describe the same number of sub-pairs.
fn check_sub_pairs(json: &mut Value, name: &str) -> Result<(), ParamError> {
    let Some(pairs) = json
        .pointer_mut("/mesh/sub_pairs")
        .and_then(Value::as_array_mut)
    else {
        return Ok(());
    };
    let set = |p: &Value, f: &str| {
        p.get(f)
            .and_then(Value::as_f64)
            .is_some_and(|x| !x.is_nan())
    };
    let lens: Vec<usize> = SUB_PAIR_FIELDS
        .iter()
        .map(|f| pairs.iter().take_while(|p| set(p, f)).count())
        .collect();
    let n = lens.iter().copied().max().unwrap_or(0);
    pairs.truncate(n);
    if lens.iter().any(|&l| l != n) {
        return Err(err(
            name,
            format!(
                "the mesh.sub_pairs.{{width_share, contact_ratio, phase}} arrays must have equal \
                 length (now {} / {} / {}); set them together with set_parameters_atomically",
                lens[0], lens[1], lens[2]
            ),
        ));
    }
    Ok(())
}

fn finite_json(name: &str, x: f64) -> Result<Value, ParamError> {
    serde_json::Number::from_f64(x)
        .map(Value::Number)
        .ok_or_else(|| err(name, format!("{x} is not a finite number")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leaves(prefix: &str, v: &Value, out: &mut Vec<String>) {
        match v {
            Value::Object(m) => {
                for (k, v) in m {
                    let p = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    leaves(&p, v, out);
                }
            }
            Value::Array(_) if prefix == "mesh.sub_pairs" => {
                for f in SUB_PAIR_FIELDS {
                    out.push(format!("{prefix}.{f}"));
                }
            }
            _ => out.push(prefix.to_owned()),
        }
    }

    /// Every field of the core config is a parameter (the sweep table is not part of the model,
    /// the load torque follows ~/cmd_load_torque), and every model parameter is a config field.
    #[test]
    fn table_covers_every_model_field() {
        let mut names = Vec::new();
        leaves(
            "",
            &serde_json::to_value(Config::default()).unwrap(),
            &mut names,
        );
        // Not model parameters: the sweep table (averaging windows of the CLI) and the load
        // torque, which is a command here (~/cmd_load_torque; by default To = r2/r1 Ti).
        names.retain(|n| !n.starts_with("sweep.") && n != "load.load_torque_n_m");
        for n in &names {
            assert!(spec_of(n).is_some(), "config field {n} has no parameter");
        }
        let s = Settings::default();
        for spec in SPECS {
            assert!(s.get(spec.name).is_some(), "{} has no value", spec.name);
            if spec.name.contains('.') {
                assert!(
                    names.iter().any(|n| n == spec.name),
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
}
