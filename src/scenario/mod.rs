//! Scenarios with verdicts: a model, then cases, each an input timeline per input, the signals
//! to record and assertions over time windows, in one TOML file. [`Scenario::from_toml_str`]
//! parses and validates everything before anything runs (errors name the file, the line and
//! the field); [`run()`] runs a case on the core and [`Assertion::judge`] gives the verdicts.
//!
//! Signals and inputs are named as GearPair.fmu names its variables (`input_speed` rad/s,
//! `input_torque` and `load_torque` N m in; `dte` m, `dte_velocity` m/s, `mesh_force` N,
//! `mesh_stiffness` N/m, `contact_state` 1/0/-1, `mesh_phase` out), so that a scenario means the
//! same on every target. SI units inside; run-up rates in rpm/s at the edge.
//!
//! ```toml
//! [model]
//! set = { "mesh.gear" = "phasing" }   # schema paths, as `gearphase params` lists them
//!
//! [[case]]
//! name = "3000 rpm"
//! duration_s = 0.4
//! record = ["dte", "mesh_force"]
//! input = [{ signal = "input_speed", kind = "hold", value = 314.159 }]
//! assert = [{ signal = "dte", stat = "ac_rms", window = [0.3, 0.4], max = 2e-7 }]
//! ```

use std::collections::BTreeMap;

use serde::Deserialize;
use toml::Spanned;

use crate::schema::{fmt_number, Value};
use crate::train::TrainConfig;
use crate::{Config, ConfigError};

pub mod run;
pub mod runup;

pub use run::{run, run_on, CaseRun, Target, TargetError};

/// Most cases in one scenario.
pub const MAX_CASES: usize = 1000;
/// Most solver steps one case may take.
pub const MAX_CASE_STEPS: f64 = 1e9;
/// Most samples one case may record (per signal).
pub const MAX_RECORDED: f64 = 2e6;
/// Most reference points one reference assertion may visit (samples times the reference's
/// points inside the time shift), so that judging is bounded work.
pub const MAX_REFERENCE_WORK: f64 = 1e9;
/// Most points of a table timeline.
pub const MAX_TABLE_POINTS: usize = 100_000;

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

    fn knows(&self, s: &str) -> bool {
        self.outputs.iter().chain(&self.inputs).any(|x| x == s)
    }

    /// The names, at most 40 of them, for messages.
    fn list(names: &[String]) -> String {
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

/// One `set` entry of a case (the model's, then the case's own): a parameter path or name and
/// its value, for targets that take parameters by name.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// The parameter's path (`mesh.gear`) or, for an FMU, its variable name.
    pub path: String,
    /// Its value.
    pub value: Value,
    /// The line it is on.
    pub line: usize,
    /// Where it is, for messages (`model.set.k`, `case[2].set.k`).
    pub field: String,
}

/// A scenario error: the file, the line (1-based, 0 when unknown), the field and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{origin}:{line}: {field}: {reason}")]
pub struct ScenarioError {
    /// The file.
    pub origin: String,
    /// The line.
    pub line: usize,
    /// The field's path (`case[2].assert[1].window`).
    pub field: String,
    /// Why.
    pub reason: String,
}

/// How an input varies in time (SI units; `t` in s of simulated time).
#[derive(Debug, Clone, PartialEq)]
pub enum Timeline {
    /// Constant.
    Hold(f64),
    /// `before` until `t_s`, `after` from then on.
    Step {
        /// Switch time, s.
        t_s: f64,
        /// Value before.
        before: f64,
        /// Value after.
        after: f64,
    },
    /// Linear from `from` at `t0_s` to `to` at `t1_s`, held outside.
    Ramp {
        /// Start, s.
        t0_s: f64,
        /// End, s.
        t1_s: f64,
        /// Value at the start.
        from: f64,
        /// Value at the end.
        to: f64,
    },
    /// Piecewise linear through `(t, value)` points (times increasing), held outside.
    Table(Vec<(f64, f64)>),
}

impl Timeline {
    /// The least and the greatest value it takes (at its breakpoints: it is piecewise linear).
    pub fn range(&self) -> (f64, f64) {
        let vals: Vec<f64> = match self {
            Timeline::Hold(v) => vec![*v],
            Timeline::Step { before, after, .. } => vec![*before, *after],
            Timeline::Ramp { from, to, .. } => vec![*from, *to],
            Timeline::Table(p) => p.iter().map(|x| x.1).collect(),
        };
        vals.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(*v), hi.max(*v))
            })
    }

    /// The value at time `t`.
    pub fn at(&self, t: f64) -> f64 {
        match self {
            Timeline::Hold(v) => *v,
            Timeline::Step { t_s, before, after } => {
                if t < *t_s {
                    *before
                } else {
                    *after
                }
            }
            Timeline::Ramp {
                t0_s,
                t1_s,
                from,
                to,
            } => {
                if t <= *t0_s {
                    *from
                } else if t >= *t1_s {
                    *to
                } else {
                    from + (to - from) * (t - t0_s) / (t1_s - t0_s)
                }
            }
            Timeline::Table(p) => {
                let i = p.partition_point(|(tp, _)| *tp <= t);
                if i == 0 {
                    p[0].1
                } else if i == p.len() {
                    p[p.len() - 1].1
                } else {
                    let ((t0, v0), (t1, v1)) = (p[i - 1], p[i]);
                    v0 + (v1 - v0) * (t - t0) / (t1 - t0)
                }
            }
        }
    }
}

/// What an assertion measures over its window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stat {
    /// Largest value.
    Max,
    /// Smallest value.
    Min,
    /// Mean.
    Mean,
    /// Root mean square.
    Rms,
    /// RMS about the mean.
    AcRms,
    /// Peak to peak.
    P2p,
    /// Frequency of the largest spectral peak over the mesh frequency (teeth of the pinion
    /// times the mean input speed over the window).
    DominantOrder,
    /// Fraction of samples out of drive-side contact (`contact_state` != 1).
    ContactLossFraction,
    /// Time from the window's start after which the signal stays inside `band` to the
    /// window's end, s; a signal still outside the band at the window's end never settles, and
    /// its assertion fails whatever the bounds.
    SettlingTime,
    /// 1 if the run reached its end with every recorded value finite, else 0.
    NoDivergence,
    /// How far the signal leaves the tube around a reference CSV (0 inside): at time t the
    /// tube spans the reference's values over `[t - time_shift_s, t + time_shift_s]`, each
    /// widened by `tolerance + rel_tolerance |value|`, as the FMI cross-check's comparison
    /// does. Samples outside the reference's time range are not judged.
    Reference,
    /// The input speed (rpm) at the largest jump of the signal's AC RMS between neighbouring
    /// blocks of 20 mesh cycles (a jump is a change by at least 1.5 times; NaN without one):
    /// where a run-up or coast-down jumps (see [`runup`]).
    JumpRpm,
}

impl Stat {
    /// Its name in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            Stat::Max => "max",
            Stat::Min => "min",
            Stat::Mean => "mean",
            Stat::Rms => "rms",
            Stat::AcRms => "ac_rms",
            Stat::P2p => "p2p",
            Stat::DominantOrder => "dominant_order",
            Stat::ContactLossFraction => "contact_loss_fraction",
            Stat::SettlingTime => "settling_time",
            Stat::NoDivergence => "no_divergence",
            Stat::Reference => "reference",
            Stat::JumpRpm => "jump_rpm",
        }
    }
}

/// What the measured value must satisfy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Check {
    /// `|measured - expected| <= abs + rel |expected|`.
    Near {
        /// Expected value.
        expected: f64,
        /// Absolute tolerance.
        abs: f64,
        /// Relative tolerance.
        rel: f64,
    },
    /// `lo <= measured <= hi` (either may be infinite).
    Within {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
}

impl Check {
    /// Whether `x` passes.
    pub fn passes(&self, x: f64) -> bool {
        match *self {
            Check::Near { expected, abs, rel } => {
                (x - expected).abs() <= abs + rel * expected.abs()
            }
            Check::Within { lo, hi } => x >= lo && x <= hi,
        }
    }

    /// The expectation in words, for reports.
    pub fn describe(&self) -> String {
        match *self {
            Check::Near { expected, abs, rel } => {
                let mut s = format!("{expected:e}");
                if abs > 0.0 {
                    s += &format!(" +- {abs:e}");
                }
                if rel > 0.0 {
                    s += &format!(" +- {:.3}%", rel * 100.0);
                }
                s
            }
            Check::Within { lo, hi } => match (lo.is_finite(), hi.is_finite()) {
                (true, true) => format!("in [{lo:e}, {hi:e}]"),
                (true, false) => format!(">= {lo:e}"),
                (false, true) => format!("<= {hi:e}"),
                (false, false) => "any value".into(),
            },
        }
    }
}

/// One assertion of a case.
#[derive(Debug, Clone, PartialEq)]
pub struct Assertion {
    /// The signal it reads (`dte`, ...).
    pub signal: String,
    /// What it measures.
    pub stat: Stat,
    /// Time window, s.
    pub window: (f64, f64),
    /// The band of `settling_time`.
    pub band: Option<(f64, f64)>,
    /// The check.
    pub check: Check,
    /// The reference of `reference`.
    pub reference: Option<Reference>,
    /// Where it is written (line).
    pub line: usize,
}

/// A reference signal and its tube.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// Sample times, s (non-decreasing).
    pub time: Vec<f64>,
    /// Values.
    pub value: Vec<f64>,
    /// Absolute half-width.
    pub abs: f64,
    /// Relative half-width.
    pub rel: f64,
    /// Time shift allowed either way, s.
    pub shift_s: f64,
}

impl Reference {
    /// How far `x` at time `t` lies outside the tube (0 inside); `None` outside the
    /// reference's time range.
    pub fn excess(&self, t: f64, x: f64) -> Option<f64> {
        let (t0, t1) = (*self.time.first()?, *self.time.last()?);
        if t < t0 || t > t1 {
            return None;
        }
        let at = |tq: f64| -> f64 {
            let i = self.time.partition_point(|v| *v <= tq);
            if i == 0 {
                self.value[0]
            } else if i == self.time.len() {
                self.value[i - 1]
            } else {
                let (ta, tb) = (self.time[i - 1], self.time[i]);
                let (va, vb) = (self.value[i - 1], self.value[i]);
                if tb > ta {
                    va + (vb - va) * (tq - ta) / (tb - ta)
                } else {
                    vb
                }
            }
        };
        let (a, b) = ((t - self.shift_s).max(t0), (t + self.shift_s).min(t1));
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut take = |v: f64| {
            let w = self.abs + self.rel * v.abs();
            lo = lo.min(v - w);
            hi = hi.max(v + w);
        };
        take(at(a));
        take(at(b));
        let i = self.time.partition_point(|v| *v < a);
        for k in i..self.time.len() {
            if self.time[k] > b {
                break;
            }
            take(self.value[k]);
        }
        Some((lo - x).max(x - hi).max(0.0))
    }
}

/// Most bytes of a reference CSV.
pub const MAX_REFERENCE_BYTES: usize = 256 << 20;

/// The time column (the first) and column `name` of a CSV with a header line (names may be
/// quoted), as the FMI cross-check's `_ref.csv` files are.
pub fn parse_reference_csv(text: &str, name: &str) -> Result<(Vec<f64>, Vec<f64>), String> {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<String> = lines
        .next()
        .ok_or("the file is empty")?
        .split(',')
        .map(|h| h.trim().trim_matches('"').to_owned())
        .collect();
    let col = header
        .iter()
        .position(|h| h == name)
        .filter(|&c| c > 0)
        .ok_or_else(|| {
            format!(
                "no column {name:?} after the time column; columns: {}",
                header.join(", ")
            )
        })?;
    let (mut t, mut v) = (Vec::new(), Vec::new());
    for (k, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let num = |i: usize| -> Result<f64, String> {
            cells
                .get(i)
                .and_then(|c| c.trim().parse::<f64>().ok())
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("row {}: column {} is not a finite number", k + 2, i + 1))
        };
        let (ti, vi) = (num(0)?, num(col)?);
        if t.last().is_some_and(|p| ti < *p) {
            return Err(format!("row {}: time {} goes back", k + 2, fmt_number(ti)));
        }
        t.push(ti);
        v.push(vi);
    }
    if t.len() < 2 {
        return Err("needs at least two rows".into());
    }
    Ok((t, v))
}

/// The file name stem of a case's outputs: its name with letters and digits kept (any
/// script), `-` and `_`, and every other character made `_`. Two cases of one scenario never
/// share a stem, even ignoring case (checked when it is read).
pub fn file_stem(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// A verdict of one assertion.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// `dte ac_rms over [0.3, 0.4] s`.
    pub what: String,
    /// The measured value (NaN when it could not be measured).
    pub measured: f64,
    /// The expectation in words.
    pub expected: String,
    /// Passed.
    pub pass: bool,
    /// Why it failed whatever the expectation, when it did: a non-finite sample in the window
    /// (with its time), an empty window, a signal that never settles.
    pub note: Option<String>,
    /// The line of the assertion.
    pub line: usize,
}

/// One case.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Its name.
    pub name: String,
    /// The pair model with the scenario's and the case's overrides (the defaults with an
    /// FMU's vocabulary, used only for tooth counts there).
    pub config: Config,
    /// The train model, when the scenario names a train file (the core runs it instead of the
    /// pair).
    pub train: Option<TrainConfig>,
    /// The `set` entries in force: the model's, then the case's (a later one of the same path
    /// replaces an earlier one).
    pub sets: Vec<Setting>,
    /// Simulated duration, s.
    pub duration_s: f64,
    /// Interval at which inputs are applied and samples taken, s (a whole number of solver
    /// steps; default one solver step).
    pub step_s: f64,
    /// Signals recorded (besides `time`).
    pub record: Vec<String>,
    /// Input timelines; inputs not given keep the model's values (speed 0 rad/s).
    pub inputs: Vec<(String, Timeline)>,
    /// Assertions.
    pub asserts: Vec<Assertion>,
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The file it came from.
    pub origin: String,
    /// Its cases.
    pub cases: Vec<Case>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileModel {
    /// A config file, relative to the scenario.
    config: Option<Spanned<String>>,
    /// A train file, relative to the scenario.
    train: Option<Spanned<String>>,
    #[serde(default)]
    set: BTreeMap<String, Spanned<toml::Value>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileInput {
    signal: Spanned<String>,
    kind: Spanned<String>,
    value: Option<f64>,
    t_s: Option<f64>,
    before: Option<f64>,
    after: Option<f64>,
    t0_s: Option<f64>,
    t1_s: Option<f64>,
    from: Option<f64>,
    to: Option<f64>,
    points: Option<Vec<crate::schema::Two>>,
    from_rpm: Option<f64>,
    rate_rpm_s: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileAssert {
    signal: Spanned<String>,
    stat: Spanned<String>,
    window: Option<Spanned<crate::schema::Two>>,
    band: Option<crate::schema::Two>,
    expected: Option<f64>,
    tolerance: Option<f64>,
    rel_tolerance: Option<f64>,
    min: Option<f64>,
    max: Option<f64>,
    file: Option<String>,
    column: Option<String>,
    time_shift_s: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileCase {
    name: Spanned<String>,
    duration_s: Spanned<f64>,
    step_s: Option<Spanned<f64>>,
    #[serde(default)]
    record: Vec<Spanned<String>>,
    #[serde(default)]
    set: BTreeMap<String, Spanned<toml::Value>>,
    #[serde(default)]
    input: Vec<Spanned<FileInput>>,
    #[serde(default)]
    assert: Vec<Spanned<FileAssert>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(default)]
    model: Option<FileModel>,
    #[serde(default)]
    case: Vec<Spanned<FileCase>>,
}

struct Ctx<'a> {
    origin: &'a str,
    text: &'a str,
}

impl Ctx<'_> {
    fn line(&self, span: std::ops::Range<usize>) -> usize {
        let end = span.start.min(self.text.len());
        self.text[..end].bytes().filter(|b| *b == b'\n').count() + 1
    }
    fn err(
        &self,
        line: usize,
        field: impl Into<String>,
        reason: impl Into<String>,
    ) -> ScenarioError {
        ScenarioError {
            origin: self.origin.to_owned(),
            line,
            field: field.into(),
            reason: reason.into(),
        }
    }
}

fn to_value(v: &toml::Value) -> Option<Value> {
    match v {
        toml::Value::Float(x) => Some(Value::Real(*x)),
        toml::Value::Integer(i) => Some(Value::Integer(*i)),
        toml::Value::String(s) => Some(Value::Choice(s.clone())),
        _ => None,
    }
}

/// The `set` table's entries as settings, in path order.
fn settings(
    cx: &Ctx,
    set: &BTreeMap<String, Spanned<toml::Value>>,
    prefix: &str,
) -> Result<Vec<Setting>, ScenarioError> {
    set.iter()
        .map(|(path, v)| {
            let line = cx.line(v.span());
            let value = to_value(v.get_ref()).ok_or_else(|| {
                cx.err(
                    line,
                    format!("{prefix}set.{path}"),
                    "expected a number or a string",
                )
            })?;
            Ok(Setting {
                path: path.clone(),
                value,
                line,
                field: format!("{prefix}set.{path}"),
            })
        })
        .collect()
}

/// `base` with `sets` applied through the schema, validated as a whole.
fn apply_set(
    cx: &Ctx,
    base: &Config,
    sets: &[Setting],
    prefix: &str,
) -> Result<Config, ScenarioError> {
    let mut c = base.clone();
    for x in sets {
        c.set(&x.path, &x.value)
            .map_err(|e| cx.err(x.line, format!("{prefix}set.{}", x.path), config_reason(&e)))?;
    }
    c.validate().map_err(|e| {
        let line = sets.first().map_or(0, |c| c.line);
        cx.err(line, format!("{prefix}set"), config_reason(&e))
    })?;
    Ok(c)
}

/// Checks that every setting names one of the target's parameters (a train on the core has
/// none to set: its parameters are in its file).
fn check_sets(
    cx: &Ctx,
    vocab: &Vocabulary,
    sets: &[Setting],
    prefix: &str,
) -> Result<(), ScenarioError> {
    for x in sets {
        let field = format!("{prefix}set.{}", x.path);
        match &vocab.parameters {
            None => {
                return Err(cx.err(
                    x.line,
                    field,
                    format!(
                        "{} takes its parameters from its file; edit the train file instead",
                        vocab.name
                    ),
                ))
            }
            Some(p) if !p.contains(&x.path) => {
                return Err(cx.err(
                    x.line,
                    field,
                    format!(
                        "{} has no parameter {:?}; parameters: {}",
                        vocab.name,
                        x.path,
                        Vocabulary::list(p)
                    ),
                ))
            }
            Some(_) => {}
        }
    }
    Ok(())
}

fn config_reason(e: &ConfigError) -> String {
    e.to_string()
}

fn finite(cx: &Ctx, line: usize, field: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(cx.err(
            line,
            field,
            format!("{} is not a finite number", fmt_number(v)),
        ))
    }
}

impl Scenario {
    /// Parses and validates a scenario's text; it may name no config file.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        Self::parse(text, origin, &|name| {
            Err(format!(
                "{name}: no config files here (see Scenario::parse)"
            ))
        })
    }

    /// Parses and validates a scenario's text (from `origin`, for messages) for the core;
    /// `read` gives the text of a config, train or reference file the scenario names, or why
    /// it cannot (the core does no I/O).
    pub fn parse(
        text: &str,
        origin: &str,
        read: &dyn Fn(&str) -> Result<String, String>,
    ) -> Result<Scenario, ScenarioError> {
        Self::parse_for(text, origin, read, None)
    }

    /// [`Scenario::parse`] for a target with its own `vocabulary` (an FMU's variables): inputs,
    /// signals and `set` names are checked against it instead of the core model's. The core's
    /// model (`model.config`, `model.train`) is still read and checked.
    pub fn parse_for(
        text: &str,
        origin: &str,
        read: &dyn Fn(&str) -> Result<String, String>,
        vocabulary: Option<&Vocabulary>,
    ) -> Result<Scenario, ScenarioError> {
        let cx = Ctx { origin, text };
        crate::files::check_toml_budget(text, origin)
            .map_err(|e| cx.err(0, "(size)", e.to_string()))?;
        let file: File = toml::from_str(text).map_err(|e| {
            let line = e.span().map_or(0, |s| cx.line(s));
            cx.err(line, "(syntax)", e.message().to_string())
        })?;
        let mut base = Config::default();
        let mut train = None;
        let mut model_sets = Vec::new();
        if let Some(m) = &file.model {
            if let (Some(_), Some(t)) = (&m.config, &m.train) {
                return Err(cx.err(
                    cx.line(t.span()),
                    "model.train",
                    "give a config file or a train file, not both",
                ));
            }
            if let Some(c) = &m.config {
                let line = cx.line(c.span());
                let t = read(c.get_ref()).map_err(|e| cx.err(line, "model.config", e))?;
                if t.len() as u64 > crate::files::MAX_CONFIG_BYTES {
                    return Err(cx.err(
                        line,
                        "model.config",
                        format!(
                            "{}: larger than {} MiB, the most a config file may be",
                            c.get_ref(),
                            crate::files::MAX_CONFIG_BYTES >> 20
                        ),
                    ));
                }
                base = Config::from_toml_str(&t, c.get_ref())
                    .map_err(|e| cx.err(line, "model.config", e.to_string()))?;
            }
            if let Some(c) = &m.train {
                let line = cx.line(c.span());
                let t = read(c.get_ref()).map_err(|e| cx.err(line, "model.train", e))?;
                if t.len() as u64 > crate::files::MAX_CONFIG_BYTES {
                    return Err(cx.err(
                        line,
                        "model.train",
                        format!(
                            "{}: larger than {} MiB, the most a train file may be",
                            c.get_ref(),
                            crate::files::MAX_CONFIG_BYTES >> 20
                        ),
                    ));
                }
                train = Some(
                    TrainConfig::from_toml_str(&t, c.get_ref())
                        .map_err(|e| cx.err(line, "model.train", e.to_string()))?,
                );
            }
            model_sets = settings(&cx, &m.set, "model.")?;
        }
        let own;
        let vocab = match vocabulary {
            Some(v) => v,
            None => {
                own = match &train {
                    Some(t) => Vocabulary::train(t),
                    None => Vocabulary::pair(),
                };
                &own
            }
        };
        let schema_sets = vocab.parameters.is_none() && train.is_none();
        if schema_sets {
            base = apply_set(&cx, &base, &model_sets, "model.")?;
        } else {
            check_sets(&cx, vocab, &model_sets, "model.")?;
        }
        if file.case.is_empty() {
            return Err(cx.err(0, "case", "a scenario needs at least one [[case]]"));
        }
        if file.case.len() > MAX_CASES {
            return Err(cx.err(
                0,
                "case",
                format!("{} cases, at most {MAX_CASES}", file.case.len()),
            ));
        }
        let mut cases = Vec::new();
        let mut names: Vec<String> = Vec::new();
        for (ci, fc) in file.case.iter().enumerate() {
            let p = format!("case[{}]", ci + 1);
            let c = fc.get_ref();
            let name = c.name.get_ref().trim().to_owned();
            let nline = cx.line(c.name.span());
            if name.is_empty() || name.len() > 200 {
                return Err(cx.err(nline, format!("{p}.name"), "needs 1 to 200 characters"));
            }
            if let Some(bad) = name.chars().find(|c| c.is_control()) {
                return Err(cx.err(
                    nline,
                    format!("{p}.name"),
                    format!(
                        "holds the control character U+{:04X}: names appear in reports, \
                         file names and terminals",
                        bad as u32
                    ),
                ));
            }
            if names.contains(&name) {
                return Err(cx.err(
                    nline,
                    format!("{p}.name"),
                    format!("{name:?} names another case too"),
                ));
            }
            let stem = file_stem(&name).to_lowercase();
            // A case writes STEM.*, STEM_orders.csv, STEM_waterfall.*, STEM_ref.* and
            // STEM_in.csv: no case's stem may be another's, or another's with a suffix.
            let clash = |a: &str, b: &str| {
                a == b
                    || ["_orders", "_waterfall", "_ref", "_in"]
                        .iter()
                        .any(|x| a.strip_suffix(x) == Some(b) || b.strip_suffix(x) == Some(a))
            };
            if let Some(other) = names
                .iter()
                .find(|o| clash(&file_stem(o).to_lowercase(), &stem))
            {
                return Err(cx.err(
                    nline,
                    format!("{p}.name"),
                    format!(
                        "{name:?} and {other:?} make one file name ({:?}, letters and digits \
                         kept, case ignored, with the suffixes _orders, _waterfall, _ref and \
                         _in of a case's files): name them apart",
                        file_stem(&name)
                    ),
                ));
            }
            names.push(name.clone());
            let case_sets = settings(&cx, &c.set, &format!("{p}."))?;
            let config = if schema_sets {
                apply_set(&cx, &base, &case_sets, &format!("{p}."))?
            } else {
                check_sets(&cx, vocab, &case_sets, &format!("{p}."))?;
                base.clone()
            };
            let mut sets = model_sets.clone();
            for x in case_sets {
                sets.retain(|y: &Setting| y.path != x.path);
                sets.push(x);
            }
            let h = match &train {
                Some(t) => t.solver.step_s,
                None => config.solver.step_s,
            };
            let dline = cx.line(c.duration_s.span());
            let duration = finite(
                &cx,
                dline,
                &format!("{p}.duration_s"),
                *c.duration_s.get_ref(),
            )?;
            if duration <= 0.0 || duration / h > MAX_CASE_STEPS {
                return Err(cx.err(
                    dline,
                    format!("{p}.duration_s"),
                    format!(
                        "{} s: must be > 0 and at most {MAX_CASE_STEPS:e} solver steps of {h:e} s",
                        fmt_number(duration)
                    ),
                ));
            }
            let step_s = match &c.step_s {
                None => h,
                Some(s) => {
                    let line = cx.line(s.span());
                    let v = finite(&cx, line, &format!("{p}.step_s"), *s.get_ref())?;
                    let n = (v / h).round();
                    if n < 1.0 || (v / h - n).abs() > 1e-9 * n || v > duration {
                        return Err(cx.err(
                            line,
                            format!("{p}.step_s"),
                            format!("{} s: must be a whole number of solver steps ({h:e} s) and at most duration_s", fmt_number(v)),
                        ));
                    }
                    n * h
                }
            };
            if duration / step_s > MAX_RECORDED {
                return Err(cx.err(
                    dline,
                    format!("{p}.duration_s"),
                    format!(
                        "{:e} samples per signal, at most {MAX_RECORDED:e}: raise step_s",
                        duration / step_s
                    ),
                ));
            }
            let known = |s: &str| vocab.knows(s);
            let list = || {
                let all: Vec<String> = vocab.outputs.iter().chain(&vocab.inputs).cloned().collect();
                format!("{} has {}", vocab.name, Vocabulary::list(&all))
            };
            let mut record = Vec::new();
            for (ri, r) in c.record.iter().enumerate() {
                let line = cx.line(r.span());
                if !known(r.get_ref()) {
                    return Err(cx.err(
                        line,
                        format!("{p}.record[{}]", ri + 1),
                        format!("unknown signal {:?}; {}", r.get_ref(), list()),
                    ));
                }
                if !record.contains(r.get_ref()) {
                    record.push(r.get_ref().clone());
                }
            }
            let mut inputs: Vec<(String, Timeline)> = Vec::new();
            for (ii, fi) in c.input.iter().enumerate() {
                let ip = format!("{p}.input[{}]", ii + 1);
                let line = cx.line(fi.span());
                let i = fi.get_ref();
                let sig = i.signal.get_ref();
                if !vocab.inputs.iter().any(|x| x == sig) {
                    return Err(cx.err(
                        cx.line(i.signal.span()),
                        format!("{ip}.signal"),
                        format!(
                            "{sig:?} is not an input; {} has inputs {}",
                            vocab.name,
                            Vocabulary::list(&vocab.inputs)
                        ),
                    ));
                }
                if inputs.iter().any(|(s, _)| s == sig) {
                    return Err(cx.err(
                        line,
                        format!("{ip}.signal"),
                        format!("{sig} has a timeline already"),
                    ));
                }
                let t = timeline(&cx, line, &ip, i, duration)?;
                if vocabulary.is_none() {
                    // The core's inputs take the schema's bounds: a timeline that leaves them
                    // is refused now, not when the run reaches it.
                    let (bound, unit) = if sig == "input_speed" {
                        (crate::schema::MAX_SPEED_RAD_S, "rad/s")
                    } else {
                        (crate::schema::MAX_TORQUE_N_M, "N m")
                    };
                    let (lo, hi) = t.range();
                    let worst = if lo.abs() > hi.abs() { lo } else { hi };
                    if worst.abs() > bound {
                        return Err(cx.err(
                            line,
                            ip.clone(),
                            format!(
                                "{sig} reaches {} {unit}; the model takes magnitudes up to {} {unit}",
                                fmt_number(worst),
                                fmt_number(bound)
                            ),
                        ));
                    }
                }
                inputs.push((sig.clone(), t));
            }
            let mut asserts = Vec::new();
            for (ai, fa) in c.assert.iter().enumerate() {
                let ap = format!("{p}.assert[{}]", ai + 1);
                let line = cx.line(fa.span());
                let a = fa.get_ref();
                let sline = cx.line(a.stat.span());
                let stat: Stat = Stat::deserialize(toml::Value::String(a.stat.get_ref().clone()))
                    .map_err(|_| {
                    cx.err(
                        sline,
                        format!("{ap}.stat"),
                        format!(
                            "unknown stat {:?}; stats: max, min, mean, rms, ac_rms, p2p, \
                                 dominant_order, contact_loss_fraction, settling_time, \
                                 no_divergence, reference, jump_rpm",
                            a.stat.get_ref()
                        ),
                    )
                })?;
                let sig = a.signal.get_ref();
                if !known(sig) {
                    return Err(cx.err(
                        cx.line(a.signal.span()),
                        format!("{ap}.signal"),
                        format!("unknown signal {sig:?}; {}", list()),
                    ));
                }
                if stat == Stat::ContactLossFraction && !sig.ends_with("contact_state") {
                    return Err(cx.err(
                        line,
                        format!("{ap}.signal"),
                        "contact_loss_fraction reads contact_state",
                    ));
                }
                let window = match &a.window {
                    None => (0.0, duration),
                    Some(w) => {
                        let wl = cx.line(w.span());
                        let crate::schema::Two([t0, t1]) = *w.get_ref();
                        if !(t0.is_finite()
                            && t1.is_finite()
                            && 0.0 <= t0
                            && t0 < t1
                            && t1 <= duration * (1.0 + 1e-12))
                        {
                            return Err(cx.err(
                                wl,
                                format!("{ap}.window"),
                                format!(
                                    "[{}, {}] s is not inside the run [0, {}] s (start before end)",
                                    fmt_number(t0),
                                    fmt_number(t1),
                                    fmt_number(duration)
                                ),
                            ));
                        }
                        if (t1 - t0) < step_s {
                            return Err(cx.err(
                                wl,
                                format!("{ap}.window"),
                                format!("shorter than one sample ({step_s:e} s)"),
                            ));
                        }
                        (t0, t1)
                    }
                };
                let band = match (stat, a.band) {
                    (Stat::SettlingTime, Some(crate::schema::Two([lo, hi])))
                        if lo.is_finite() && hi.is_finite() && lo < hi =>
                    {
                        Some((lo, hi))
                    }
                    (Stat::SettlingTime, _) => {
                        return Err(cx.err(
                            line,
                            format!("{ap}.band"),
                            "settling_time needs band = [low, high] (finite, low < high)",
                        ))
                    }
                    (_, Some(_)) => {
                        return Err(cx.err(
                            line,
                            format!("{ap}.band"),
                            "only settling_time takes a band",
                        ))
                    }
                    (_, None) => None,
                };
                let (check, reference) = if stat == Stat::Reference {
                    (
                        Check::Within {
                            lo: f64::NEG_INFINITY,
                            hi: 0.0,
                        },
                        Some(reference_of(
                            &cx, line, &ap, a, sig, duration, step_s, read,
                        )?),
                    )
                } else {
                    if a.file.is_some() || a.column.is_some() || a.time_shift_s.is_some() {
                        return Err(cx.err(
                            line,
                            format!("{ap}.file"),
                            "file, column and time_shift_s go with stat = \"reference\"",
                        ));
                    }
                    (check_of(&cx, line, &ap, a)?, None)
                };
                asserts.push(Assertion {
                    signal: sig.clone(),
                    stat,
                    window,
                    band,
                    check,
                    reference,
                    line,
                });
            }
            cases.push(Case {
                name,
                config,
                train: train.clone(),
                sets,
                duration_s: duration,
                step_s,
                record,
                inputs,
                asserts,
            });
        }
        Ok(Scenario {
            origin: origin.to_owned(),
            cases,
        })
    }
}

/// `v` as a non-negative finite tolerance (0 when absent), or the error naming `ap.name`.
fn tolerance(
    cx: &Ctx,
    line: usize,
    ap: &str,
    name: &str,
    v: Option<f64>,
) -> Result<f64, ScenarioError> {
    match v {
        None => Ok(0.0),
        Some(x) if x.is_finite() && x >= 0.0 => Ok(x),
        Some(x) => Err(cx.err(
            line,
            format!("{ap}.{name}"),
            format!("{x}: must be finite and >= 0"),
        )),
    }
}

#[allow(clippy::too_many_arguments)]
fn reference_of(
    cx: &Ctx,
    line: usize,
    ap: &str,
    a: &FileAssert,
    sig: &str,
    duration: f64,
    step_s: f64,
    read: &dyn Fn(&str) -> Result<String, String>,
) -> Result<Reference, ScenarioError> {
    if a.expected.is_some() || a.min.is_some() || a.max.is_some() {
        return Err(cx.err(line, format!("{ap}.expected"), "a reference assertion passes inside its tube: give tolerance and/or rel_tolerance, not expected, min or max"));
    }
    let file = a.file.as_ref().ok_or_else(|| {
        cx.err(
            line,
            format!("{ap}.file"),
            "stat = \"reference\" needs file = \"ref.csv\"",
        )
    })?;
    let tol = |name: &str, v: Option<f64>| tolerance(cx, line, ap, name, v);
    let (abs, rel) = (
        tol("tolerance", a.tolerance)?,
        tol("rel_tolerance", a.rel_tolerance)?,
    );
    let shift_s = tol("time_shift_s", a.time_shift_s)?;
    if shift_s > duration {
        return Err(cx.err(
            line,
            format!("{ap}.time_shift_s"),
            format!("{shift_s} s is longer than the run"),
        ));
    }
    let text = read(file).map_err(|e| cx.err(line, format!("{ap}.file"), e))?;
    if text.len() > MAX_REFERENCE_BYTES {
        return Err(cx.err(
            line,
            format!("{ap}.file"),
            format!("more than {MAX_REFERENCE_BYTES} bytes"),
        ));
    }
    let column = a.column.as_deref().unwrap_or(sig);
    let (time, value) = parse_reference_csv(&text, column)
        .map_err(|e| cx.err(line, format!("{ap}.file"), format!("{file}: {e}")))?;
    let span = (time[time.len() - 1] - time[0]).max(f64::MIN_POSITIVE);
    let per_window = 2.0 + 2.0 * shift_s * (time.len() as f64) / span;
    let samples = duration / step_s + 1.0;
    if per_window * samples > MAX_REFERENCE_WORK {
        return Err(cx.err(
            line,
            format!("{ap}.time_shift_s"),
            format!(
                "{shift_s} s spans about {per_window:.0} reference points per sample over \
                 {samples:.0} samples: more than {MAX_REFERENCE_WORK:e} comparisons; allow a \
                 shorter shift"
            ),
        ));
    }
    Ok(Reference {
        time,
        value,
        abs,
        rel,
        shift_s,
    })
}

fn check_of(cx: &Ctx, line: usize, ap: &str, a: &FileAssert) -> Result<Check, ScenarioError> {
    let tol = |name: &str, v: Option<f64>| tolerance(cx, line, ap, name, v);
    match (a.expected, a.min, a.max) {
        (Some(e), None, None) => {
            let e = finite(cx, line, &format!("{ap}.expected"), e)?;
            let (abs, rel) = (
                tol("tolerance", a.tolerance)?,
                tol("rel_tolerance", a.rel_tolerance)?,
            );
            if a.tolerance.is_none() && a.rel_tolerance.is_none() {
                return Err(cx.err(
                    line,
                    format!("{ap}.tolerance"),
                    "expected needs tolerance and/or rel_tolerance",
                ));
            }
            Ok(Check::Near {
                expected: e,
                abs,
                rel,
            })
        }
        (None, lo, hi) if lo.is_some() || hi.is_some() => {
            if a.tolerance.is_some() || a.rel_tolerance.is_some() {
                return Err(cx.err(
                    line,
                    format!("{ap}.tolerance"),
                    "tolerances go with expected, not with min/max",
                ));
            }
            let lo = match lo {
                Some(x) => finite(cx, line, &format!("{ap}.min"), x)?,
                None => f64::NEG_INFINITY,
            };
            let hi = match hi {
                Some(x) => finite(cx, line, &format!("{ap}.max"), x)?,
                None => f64::INFINITY,
            };
            if lo > hi {
                return Err(cx.err(
                    line,
                    format!("{ap}.min"),
                    format!("min {lo} is above max {hi}"),
                ));
            }
            Ok(Check::Within { lo, hi })
        }
        _ => Err(cx.err(
            line,
            ap.to_owned(),
            "give expected with tolerance and/or rel_tolerance, or min and/or max",
        )),
    }
}

fn timeline(
    cx: &Ctx,
    line: usize,
    ip: &str,
    i: &FileInput,
    duration: f64,
) -> Result<Timeline, ScenarioError> {
    // A change that would come after the run's end never acts: refused, not ignored.
    let within = |name: &str, t: f64| -> Result<(), ScenarioError> {
        if t > duration {
            Err(cx.err(
                line,
                format!("{ip}.{name}"),
                format!(
                    "{} s is after the run's end ({} s): it would never act",
                    fmt_number(t),
                    fmt_number(duration)
                ),
            ))
        } else {
            Ok(())
        }
    };
    let need = |name: &str, v: Option<f64>| -> Result<f64, ScenarioError> {
        let v = v.ok_or_else(|| {
            cx.err(
                line,
                format!("{ip}.{name}"),
                format!("kind {:?} needs {name}", i.kind.get_ref()),
            )
        })?;
        finite(cx, line, &format!("{ip}.{name}"), v)
    };
    let speed = i.signal.get_ref() == "input_speed";
    let t = match i.kind.get_ref().as_str() {
        "hold" => Timeline::Hold(need("value", i.value)?),
        "step" => {
            let t_s = need("t_s", i.t_s)?;
            within("t_s", t_s)?;
            Timeline::Step {
                t_s,
                before: need("before", i.before)?,
                after: need("after", i.after)?,
            }
        }
        "ramp" => {
            let (t0, t1) = (need("t0_s", i.t0_s)?, need("t1_s", i.t1_s)?);
            if t1 <= t0 {
                return Err(cx.err(line, format!("{ip}.t1_s"), "t1_s must be after t0_s"));
            }
            within("t0_s", t0)?;
            Timeline::Ramp {
                t0_s: t0,
                t1_s: t1,
                from: need("from", i.from)?,
                to: need("to", i.to)?,
            }
        }
        "table" => {
            let pts = i.points.as_ref().ok_or_else(|| {
                cx.err(
                    line,
                    format!("{ip}.points"),
                    "kind \"table\" needs points = [[t, value], ...]",
                )
            })?;
            if pts.is_empty() || pts.len() > MAX_TABLE_POINTS {
                return Err(cx.err(
                    line,
                    format!("{ip}.points"),
                    format!("needs 1 to {MAX_TABLE_POINTS} points"),
                ));
            }
            let mut out = Vec::with_capacity(pts.len());
            for (k, crate::schema::Two([t, v])) in pts.iter().enumerate() {
                if !(t.is_finite() && v.is_finite())
                    || out.last().is_some_and(|(tp, _): &(f64, f64)| *t <= *tp)
                {
                    return Err(cx.err(
                        line,
                        format!("{ip}.points[{}]", k + 1),
                        "times must increase and values be finite",
                    ));
                }
                out.push((*t, *v));
            }
            Timeline::Table(out)
        }
        "runup" | "coastdown" if speed => {
            // rpm and rpm/s at the edge; a ramp in rad/s inside.
            let from = need("from_rpm", i.from_rpm)?;
            let rate = need("rate_rpm_s", i.rate_rpm_s)?;
            let to_rpm = i.to.ok_or_else(|| {
                cx.err(
                    line,
                    format!("{ip}.to"),
                    "a run-up needs to (rpm) where it ends",
                )
            })?;
            let t0 = i.t0_s.unwrap_or(0.0);
            within("t0_s", t0)?;
            if rate <= 0.0 {
                return Err(cx.err(
                    line,
                    format!("{ip}.rate_rpm_s"),
                    format!(
                        "{} rpm/s: a rate is positive (the kind says which way: runup or \
                         coastdown)",
                        fmt_number(rate)
                    ),
                ));
            }
            let rate = if i.kind.get_ref() == "coastdown" {
                -rate.abs()
            } else {
                rate.abs()
            };
            if rate == 0.0 || (to_rpm - from) * rate <= 0.0 {
                return Err(cx.err(
                    line,
                    format!("{ip}.rate_rpm_s"),
                    "the rate must move from from_rpm towards to",
                ));
            }
            let rpm = crate::params::rpm_to_rad_s;
            Timeline::Ramp {
                t0_s: t0,
                t1_s: t0 + (to_rpm - from) / rate,
                from: rpm(from),
                to: rpm(to_rpm),
            }
        }
        other => {
            return Err(cx.err(
                cx.line(i.kind.span()),
                format!("{ip}.kind"),
                format!(
                    "unknown kind {other:?}; kinds: hold, step, ramp, table{}",
                    if speed {
                        ", runup, coastdown (input_speed)"
                    } else {
                        ""
                    }
                ),
            ))
        }
    };
    Ok(t)
}

impl Verdict {
    /// `dte max over [0, 1] s: measured 2e-6, expected <= 1e-6`, and why it failed whatever
    /// the expectation when it did (`; non-finite sample (NaN) at t = 0.5 s`).
    pub fn describe(&self) -> String {
        let mut s = format!(
            "{}: measured {:e}, expected {}",
            self.what, self.measured, self.expected
        );
        if let Some(n) = &self.note {
            s += "; ";
            s += n;
        }
        s
    }
}

impl Assertion {
    /// `dte ac_rms over [0.3, 0.4] s`.
    pub fn what(&self) -> String {
        format!(
            "{} {} over [{}, {}] s",
            self.signal,
            self.stat.name(),
            self.window.0,
            self.window.1
        )
    }

    /// The verdict on a run: `time` and `values` the samples of the signal, `diverged` whether
    /// the run ended early, `teeth` and `speed` (rad/s samples) for the dominant order.
    pub fn judge(
        &self,
        time: &[f64],
        values: &[f64],
        speed: &[f64],
        teeth: f64,
        diverged: bool,
    ) -> Verdict {
        let (t0, t1) = self.window;
        let eps = 1e-9 * t1.abs().max(1.0);
        let idx: Vec<usize> = (0..time.len())
            .filter(|&k| time[k] >= t0 - eps && time[k] <= t1 + eps)
            .collect();
        let x: Vec<f64> = idx.iter().map(|&k| values[k]).collect();
        let n = x.len() as f64;
        // Any non-finite sample in the window fails the assertion (a statistic that skipped
        // it, as a max or min fold does, would judge a signal that is not there); the whole
        // run for `no_divergence`.
        let bad = if self.stat == Stat::NoDivergence {
            values.iter().position(|v| !v.is_finite())
        } else {
            idx.iter().copied().find(|&k| !values[k].is_finite())
        };
        let mut note = bad.map(|k| {
            format!(
                "non-finite sample ({}) at t = {} s",
                values[k],
                crate::schema::fmt_number(time.get(k).copied().unwrap_or(f64::NAN))
            )
        });
        if note.is_none() && x.is_empty() && self.stat != Stat::NoDivergence {
            note = Some("no sample in the window".into());
        }
        let mean = x.iter().sum::<f64>() / n;
        let measured = if self.stat == Stat::NoDivergence {
            if !diverged && values.iter().all(|v| v.is_finite()) {
                1.0
            } else {
                0.0
            }
        } else if x.is_empty() {
            f64::NAN
        } else {
            match self.stat {
                Stat::Max => x.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                Stat::Min => x.iter().copied().fold(f64::INFINITY, f64::min),
                Stat::Mean => mean,
                Stat::Rms => (x.iter().map(|v| v * v).sum::<f64>() / n).sqrt(),
                Stat::AcRms => (x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n).sqrt(),
                Stat::P2p => {
                    x.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                        - x.iter().copied().fold(f64::INFINITY, f64::min)
                }
                Stat::ContactLossFraction => x.iter().filter(|v| **v != 1.0).count() as f64 / n,
                Stat::SettlingTime => {
                    let (lo, hi) = self.band.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                    match x.iter().rposition(|v| !(*v >= lo && *v <= hi)) {
                        None => 0.0,
                        Some(k) if k + 1 == x.len() => {
                            note.get_or_insert_with(|| {
                                format!(
                                    "never settles: outside the band at the window's end ({})",
                                    crate::schema::fmt_number(x[k])
                                )
                            });
                            f64::INFINITY
                        }
                        Some(k) => time[idx[k + 1]] - t0,
                    }
                }
                Stat::DominantOrder => {
                    let dt = if idx.len() > 1 {
                        time[idx[1]] - time[idx[0]]
                    } else {
                        f64::NAN
                    };
                    let w: f64 = idx.iter().map(|&k| speed[k]).sum::<f64>() / n;
                    let fm = teeth * w / std::f64::consts::TAU;
                    let s =
                        crate::spectrum::amplitude_spectrum(&x, dt, crate::spectrum::Window::Hann);
                    match s.dominant_frequency_hz() {
                        Some(f) if fm > 0.0 => f / fm,
                        _ => f64::NAN,
                    }
                }
                Stat::JumpRpm => {
                    let t: Vec<f64> = idx.iter().map(|&k| time[k]).collect();
                    let w: Vec<f64> = idx.iter().map(|&k| speed[k]).collect();
                    let tr = runup::order_track(&t, &x, &w, teeth, &[], runup::BLOCK_CYCLES);
                    runup::jump(&tr, runup::JUMP_RATIO).map_or(f64::NAN, |j| j.0)
                }
                Stat::Reference => match &self.reference {
                    Some(r) => {
                        let ex: Vec<f64> = idx
                            .iter()
                            .filter_map(|&k| r.excess(time[k], values[k]))
                            .collect();
                        if ex.is_empty() {
                            note.get_or_insert_with(|| {
                                "no sample of the window lies in the reference's time range".into()
                            });
                            f64::NAN
                        } else {
                            ex.into_iter().fold(0.0, f64::max)
                        }
                    }
                    None => f64::NAN,
                },
                Stat::NoDivergence => unreachable!("handled above"),
            }
        };
        let expected = match &self.reference {
            Some(r) => format!(
                "0 (inside the reference's tube: +- {:e} + {:e} |ref|, +- {} s)",
                r.abs, r.rel, r.shift_s
            ),
            None => self.check.describe(),
        };
        Verdict {
            what: self.what(),
            measured,
            expected,
            pass: note.is_none() && measured.is_finite() && self.check.passes(measured),
            line: self.line,
            note,
        }
    }
}

#[cfg(test)]
mod tests;
