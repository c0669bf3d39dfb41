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
//! By job: this file holds the types of a parsed scenario; `format.rs` reads the file,
//! `validate.rs` checks its timelines, checks and references, `vocabulary.rs` names what a
//! target offers, `reference.rs` reads reference CSVs, `judge.rs` gives the verdicts, `run.rs`
//! drives a target and `runup.rs` measures run-ups.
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

use serde::Deserialize;

use crate::schema::Value;
use crate::train::TrainConfig;
use crate::Config;

mod format;
mod judge;
mod reference;
pub mod run;
pub mod runup;
mod validate;
mod vocabulary;

pub use reference::{parse_reference_csv, Reference, ReferenceCsvError, MAX_REFERENCE_BYTES};
pub use vocabulary::{Vocabulary, INPUTS, MESH_SIGNALS, SIGNALS};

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

#[cfg(test)]
mod tests;
