//! The names a scenario may use: the pair's inputs and signals (GearPair.fmu's), a train's
//! (its bodies', meshes' and shafts' quantities), and a target's own ([`Vocabulary`]).
//!
//! Invariant: a scenario is validated against one vocabulary, so a name means one thing on
//! every target that offers it.

use crate::train::TrainConfig;

/// The inputs a scenario can drive.
pub const INPUTS: &[(&str, &str)] = &[
    ("input_speed", "rad/s"),
    ("input_torque", "N m"),
    ("load_torque", "N m"),
];

/// The signals a scenario can record and assert on (besides the inputs and `time`).
pub const SIGNALS: &[(&str, &str)] = &[
    ("dte", "m"),
    ("dte_velocity", "m/s"),
    ("mesh_force", "N"),
    ("mesh_stiffness", "N/m"),
    ("contact_state", "1 drive side, 0 separated, -1 back side"),
    ("mesh_phase", "mesh cycles"),
];

/// What a target offers a scenario: the inputs a timeline may drive, the signals it records,
/// and the parameters `set` may name. Scenarios are validated against it before anything runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Vocabulary {
    /// What it describes, for messages (`the core's pair model`, `GearPair.fmu`).
    pub name: String,
    /// Inputs a timeline may drive.
    pub inputs: Vec<String>,
    /// Signals that may be recorded and asserted on, besides the inputs.
    pub outputs: Vec<String>,
    /// The parameters `set` may name; `None` for the core's models (the schema's paths for a
    /// pair; a train takes its parameters from its file).
    pub parameters: Option<Vec<String>>,
}

impl Vocabulary {
    /// The core's pair model: [`INPUTS`] and [`SIGNALS`], the schema's parameters.
    pub fn pair() -> Vocabulary {
        Vocabulary {
            name: "the core's pair model".into(),
            inputs: INPUTS.iter().map(|x| x.0.to_string()).collect(),
            outputs: SIGNALS.iter().map(|x| x.0.to_string()).collect(),
            parameters: None,
        }
    }

    /// The core's model of train `t`, named as GearTrain.fmu names its variables: inputs
    /// `input_speed` and `<body>.torque` per body with a constant-torque law; outputs
    /// `<mesh>.dte`, `.dte_velocity`, `.mesh_force`, `.mesh_stiffness`, `.contact_state` per
    /// mesh, `<shaft>.torque` per shaft, `<body>.angle` and `<body>.speed` per body (names made
    /// identifiers by [`crate::train::identifier`]).
    pub fn train(t: &TrainConfig) -> Vocabulary {
        use crate::train::identifier as id;
        let tr = &t.train;
        let mut inputs = vec!["input_speed".to_string()];
        for b in &tr.body {
            if b.boundary.as_ref().map(|b| b.law) == Some(crate::train::Law::Torque) {
                inputs.push(format!("{}.torque", id(&b.name)));
            }
        }
        let mut outputs = Vec::new();
        for g in 0..tr.mesh.len() {
            for f in MESH_SIGNALS {
                outputs.push(format!("{}.{f}", id(&tr.mesh_name(g))));
            }
        }
        for s in 0..tr.shaft.len() {
            outputs.push(format!("{}.torque", id(&tr.shaft_name(s))));
        }
        for b in &tr.body {
            outputs.push(format!("{}.angle", id(&b.name)));
            outputs.push(format!("{}.speed", id(&b.name)));
        }
        Vocabulary {
            name: "the core's train model".into(),
            inputs,
            outputs,
            parameters: None,
        }
    }

    pub(super) fn knows(&self, s: &str) -> bool {
        self.outputs.iter().chain(&self.inputs).any(|x| x == s)
    }

    /// The names, at most 40 of them, for messages.
    pub(super) fn list(names: &[String]) -> String {
        let mut s = names
            .iter()
            .take(40)
            .map(String::as_str)
            .collect::<Vec<_>>()
            .join(", ");
        if names.len() > 40 {
            s += &format!(" and {} more", names.len() - 40);
        }
        s
    }
}

/// The per-mesh signals of a train, after `<mesh>.`.
pub const MESH_SIGNALS: [&str; 5] = [
    "dte",
    "dte_velocity",
    "mesh_force",
    "mesh_stiffness",
    "contact_state",
];
