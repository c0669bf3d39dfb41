//! The scenario file: its TOML layout, the `set` table's schema paths, and
//! [`Scenario::from_toml_str`], which parses and validates every case before anything runs.
//!
//! Invariant: every error names the file, the line and the field, and nothing of a refused
//! file is kept.

use std::collections::BTreeMap;

use serde::Deserialize;
use toml::Spanned;

use super::validate::{check_of, reference_of, timeline};
use super::{
    file_stem, Assertion, Case, Check, Scenario, ScenarioError, Setting, Stat, Timeline,
    Vocabulary, MAX_CASES, MAX_CASE_STEPS, MAX_RECORDED,
};
use crate::schema::{fmt_number, Value};
use crate::train::TrainConfig;
use crate::{Config, ConfigError};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileModel {
    /// A config file, relative to the scenario.
    pub(super) config: Option<Spanned<String>>,
    /// A train file, relative to the scenario.
    pub(super) train: Option<Spanned<String>>,
    #[serde(default)]
    pub(super) set: BTreeMap<String, Spanned<toml::Value>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileInput {
    pub(super) signal: Spanned<String>,
    pub(super) kind: Spanned<String>,
    pub(super) value: Option<f64>,
    pub(super) t_s: Option<f64>,
    pub(super) before: Option<f64>,
    pub(super) after: Option<f64>,
    pub(super) t0_s: Option<f64>,
    pub(super) t1_s: Option<f64>,
    pub(super) from: Option<f64>,
    pub(super) to: Option<f64>,
    pub(super) points: Option<Vec<crate::schema::Two>>,
    pub(super) from_rpm: Option<f64>,
    pub(super) rate_rpm_s: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileAssert {
    pub(super) signal: Spanned<String>,
    pub(super) stat: Spanned<String>,
    pub(super) window: Option<Spanned<crate::schema::Two>>,
    pub(super) band: Option<crate::schema::Two>,
    pub(super) expected: Option<f64>,
    pub(super) tolerance: Option<f64>,
    pub(super) rel_tolerance: Option<f64>,
    pub(super) min: Option<f64>,
    pub(super) max: Option<f64>,
    pub(super) file: Option<String>,
    pub(super) column: Option<String>,
    pub(super) time_shift_s: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileCase {
    pub(super) name: Spanned<String>,
    pub(super) duration_s: Spanned<f64>,
    pub(super) step_s: Option<Spanned<f64>>,
    #[serde(default)]
    pub(super) record: Vec<Spanned<String>>,
    #[serde(default)]
    pub(super) set: BTreeMap<String, Spanned<toml::Value>>,
    #[serde(default)]
    pub(super) input: Vec<Spanned<FileInput>>,
    #[serde(default)]
    pub(super) assert: Vec<Spanned<FileAssert>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct File {
    #[serde(default)]
    pub(super) model: Option<FileModel>,
    #[serde(default)]
    pub(super) case: Vec<Spanned<FileCase>>,
}

pub(super) struct Ctx<'a> {
    pub(super) origin: &'a str,
    pub(super) text: &'a str,
}

impl Ctx<'_> {
    pub(super) fn line(&self, span: std::ops::Range<usize>) -> usize {
        let end = span.start.min(self.text.len());
        self.text[..end].bytes().filter(|b| *b == b'\n').count() + 1
    }
    pub(super) fn err(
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

pub(super) fn to_value(v: &toml::Value) -> Option<Value> {
    match v {
        toml::Value::Float(x) => Some(Value::Real(*x)),
        toml::Value::Integer(i) => Some(Value::Integer(*i)),
        toml::Value::String(s) => Some(Value::Choice(s.clone())),
        _ => None,
    }
}

/// The `set` table's entries as settings, in path order.
pub(super) fn settings(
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
pub(super) fn apply_set(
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
pub(super) fn check_sets(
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

pub(super) fn config_reason(e: &ConfigError) -> String {
    e.to_string()
}

pub(super) fn finite(cx: &Ctx, line: usize, field: &str, v: f64) -> Result<f64, ScenarioError> {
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
