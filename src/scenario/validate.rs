//! Validating the parts of a case: tolerances, reference assertions, checks and input
//! timelines, each against the model's bounds and the case's duration.
//!
//! Invariant: what a run would only find on reaching it (a timeline past the model's speed or
//! torque bound, a window outside the case) is refused here.

use super::format::{finite, Ctx, FileAssert, FileInput};
use super::{
    parse_reference_csv, Check, Reference, ScenarioError, Timeline, MAX_REFERENCE_BYTES,
    MAX_REFERENCE_WORK, MAX_TABLE_POINTS,
};
use crate::schema::fmt_number;

/// `v` as a non-negative finite tolerance (0 when absent), or the error naming `ap.name`.
pub(super) fn tolerance(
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
pub(super) fn reference_of(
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

pub(super) fn check_of(
    cx: &Ctx,
    line: usize,
    ap: &str,
    a: &FileAssert,
) -> Result<Check, ScenarioError> {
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

pub(super) fn timeline(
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
