//! An FMI 3.0 instance: the FMI 2.0 FMU's safe instance and what FMI 3.0 adds (early return
//! at contact events, the intermediate update callback, Configuration Mode), with the checks
//! FMI 3.0's typed getters and setters need. No pointer is touched here: `ffi.rs` hands this
//! module safe values.
//!
//! Invariant: one fmi3DoStep visits at most [`MAX_EVENTS_PER_STEP`] events, so one call does
//! bounded work, and without early return or a callback it is the FMI 2.0 doStep bit for bit.

use std::ffi::c_void;

use crate::ffi::Fmi3IntermediateUpdateCallback;
use gearphase_fmu::instance::{Instance, Phase, Status};
use gearphase_fmu::vars::Kind;

/// An FMI 3.0 instance: the shared instance and what FMI 3.0 adds.
pub struct Instance3 {
    pub(crate) inner: Instance,
    /// Whether the master allows early return from fmi3DoStep.
    pub early_return_allowed: bool,
    /// The master's intermediate update callback and environment, if it gave one.
    pub(crate) intermediate: Fmi3IntermediateUpdateCallback,
    pub(crate) env: *mut c_void,
    /// In Configuration Mode (entered from the instantiated state): only structural
    /// parameters may be set.
    pub(crate) configuring: bool,
}

/// Most contact events one fmi3DoStep visits when it stops at each (early return or
/// intermediate updates), so that one call does bounded work: past it the rest of the step is
/// taken in one go, without stopping at events, and the step returns fmi3Warning (a refused
/// step would leave the instance advanced, which fmi3Error does not allow).
pub const MAX_EVENTS_PER_STEP: u32 = 1_000_000;

impl Instance3 {
    /// One fmi3DoStep from `t` by `h`. Without early return and without an intermediate
    /// update callback it is the FMI 2.0 instance's doStep (bit for bit). Otherwise the step
    /// goes from contact event to contact event (a pair with the exact solver has them: every
    /// contact loss and impact, located to round-off); at each the master's callback, if any,
    /// hears of it (intermediateStepFinished, no variable access), and with early return
    /// allowed the step ends there unless the callback declines the early return. Returns the
    /// status and whether it returned early.
    pub(crate) fn step(&mut self, t: f64, h: f64) -> (Status, bool) {
        self.step_bounded(t, h, MAX_EVENTS_PER_STEP)
    }

    /// [`Instance3::step`] visiting at most `max_events` events.
    pub(crate) fn step_bounded(&mut self, t: f64, h: f64, max_events: u32) -> (Status, bool) {
        if !self.early_return_allowed && self.intermediate.is_none() {
            return (self.inner.do_step(t, h), false);
        }
        let end = t + h;
        let mut now = t;
        for _ in 0..max_events {
            let (s, at_event) = self.inner.do_step_early(now, end - now);
            if !matches!(s, Status::Ok | Status::Warning) {
                return (s, false);
            }
            now = self.inner.time();
            if !at_event {
                return (s, false);
            }
            let stop = match self.intermediate {
                Some(cb) => {
                    let (mut requested, mut at) = (0u8, now);
                    // SAFETY: the master's callback with its environment; the two
                    // out-values are ours and live for the call.
                    unsafe {
                        cb(
                            self.env,
                            now,
                            0,
                            0,
                            1,
                            u8::from(self.early_return_allowed),
                            &mut requested,
                            &mut at,
                        )
                    };
                    self.early_return_allowed && requested != 0
                }
                None => true,
            };
            if stop {
                return (s, true);
            }
        }
        let m = format!(
            "fmi3DoStep: more than {max_events} contact events in one step of {} s; the rest \
             of the step, from {} s, was taken without stopping at events",
            gearphase::schema::fmt_number(h),
            gearphase::schema::fmt_number(now)
        );
        // Nothing left (the last event at the step's end, to round-off): nothing to take.
        if end - now > 1e-12 * end.abs().max(1.0) {
            let s = self.inner.do_step(now, end - now);
            if !matches!(s, Status::Ok | Status::Warning) {
                return (s, false);
            }
        }
        self.inner.log(Status::Warning, "logStatusWarning", &m);
        (Status::Warning, false)
    }

    pub(crate) fn error(&mut self, msg: &str) -> Status {
        self.inner.log(Status::Error, "logStatusError", msg);
        Status::Error
    }

    /// In Configuration Mode only structural parameters may be set (they may also be set in
    /// the instantiated state, as every parameter with an exact start: FMI 3.0's table for
    /// fmi3Set{VariableType}); checks `vrs` for a setter.
    pub(crate) fn check_structural(&mut self, call: &str, vrs: &[u32]) -> bool {
        if !self.configuring {
            // Structural parameters are set only in the instantiated state and in
            // Configuration Mode (FMI 3.0, section 2.2.10): not in Initialization Mode.
            if self.inner.phase() == Phase::InitializationMode {
                let spec = self.inner.spec();
                if let Some(v) = vrs
                    .iter()
                    .filter_map(|&vr| spec.by_vr(vr))
                    .find(|v| crate::xml::is_structural(&v.name))
                {
                    let m = format!(
                        "{call}: {} is a structural parameter, set only before \
                         fmi3EnterInitializationMode (or in Configuration Mode)",
                        v.name
                    );
                    self.error(&m);
                    return false;
                }
            }
            return true;
        }
        let spec = self.inner.spec();
        for &vr in vrs {
            let Some(v) = spec.by_vr(vr) else { continue };
            if !crate::xml::is_structural(&v.name) {
                let m = format!(
                    "{call}: in Configuration Mode only structural parameters may be set, not {} \
                     (fmi3ExitConfigurationMode first)",
                    v.name
                );
                self.error(&m);
                return false;
            }
        }
        true
    }

    /// The FMI 3.0 type of value reference `vr`: which getter and setter it belongs to.
    pub(crate) fn type_of(&self, vr: u32) -> Option<&'static str> {
        let spec = self.inner.spec();
        let v = spec.by_vr(vr)?;
        Some(match (v.kind, v.enumeration.is_some()) {
            (Kind::Real, _) => "Float64",
            (Kind::Integer, true) => "Int64",
            (Kind::Integer, false) => "Int32",
            (Kind::Boolean, _) => "Boolean",
        })
    }

    /// Checks that every value reference is of `ty` (unknown ones are left to the instance,
    /// which names them) and that there is one value per reference.
    pub(crate) fn check_call(
        &mut self,
        call: &str,
        ty: &str,
        vrs: &[u32],
        n_values: usize,
    ) -> bool {
        if n_values != vrs.len() {
            let m = format!(
                "{call}: {n_values} values for {} value references (every variable is a scalar)",
                vrs.len()
            );
            self.error(&m);
            return false;
        }
        for &vr in vrs {
            if let Some(t) = self.type_of(vr) {
                if t != ty {
                    let m = format!("{call}: value reference {vr} is a {t} variable, not {ty}");
                    self.error(&m);
                    return false;
                }
            }
        }
        true
    }
}
