//! What a co-simulation or a study sets on a running train: the input speed, body torques
//! (held or ramped), the input's kinematic motion, re-centring, and a whole state.
//!
//! Invariant: every input is validated before it is applied; a refused one changes nothing.

use std::sync::Arc;

use super::{Applied, TrainSim, TrainState};
use crate::error::SimError;
use crate::params::Method;

impl TrainSim {
    /// Sets the input speed, rad/s (finite, |speed| <= [`crate::schema::MAX_SPEED_RAD_S`]).
    /// The deviations carry over, so every body's actual speed jumps with its nominal one; the
    /// mesh phases do not jump.
    pub fn set_speed_rad_s(&mut self, speed: f64) -> Result<(), SimError> {
        crate::sim::check_speed(speed)?;
        if self.pair.is_some() {
            // No ledger is kept on the pair kernel.
            self.speed = speed;
            self.pair_set_speed(speed);
            return Ok(());
        }
        let before = self.kinetic_energy_j();
        self.speed = speed;
        let m = &self.model;
        for g in 0..m.meshes.len() {
            self.fm[g] = m.mesh_frequency_hz(g, speed);
        }
        self.state.ledger.speed_change_work_j += self.kinetic_energy_j() - before;
        self.pair_set_speed(speed);
        Ok(())
    }

    /// Sets the constant torque of body `i`, whose boundary law must be `torque`, N m
    /// (finite, |torque| <= [`crate::schema::MAX_TORQUE_N_M`]): a co-simulation's torque
    /// input, held until the next call. A refused value changes nothing.
    pub fn set_body_torque_n_m(&mut self, i: usize, torque: f64) -> Result<(), SimError> {
        self.set_body_torque_ramp(i, torque, 0.0)
    }

    /// Sets the torque of body `i`, whose boundary law must be `torque`, to `torque` now
    /// changing at `slope` N m/s (a co-simulation input extrapolated from its last two values;
    /// both finite, the torque at most [`crate::schema::MAX_TORQUE_N_M`] in magnitude, the
    /// slope at most that per microsecond). A non-zero slope needs the RK5 or reference
    /// solver (the exact solver's forcing is constant between events). A refused value changes
    /// nothing.
    pub fn set_body_torque_ramp(
        &mut self,
        i: usize,
        torque: f64,
        slope: f64,
    ) -> Result<(), SimError> {
        self.check_body_torque_ramp(i, torque, slope)?;
        let law = self.model.applied.get(i);
        let next = if slope == 0.0 {
            Applied::Torque(torque)
        } else {
            Applied::Ramp {
                t0: self.state.time_s,
                x0: torque,
                slope,
            }
        };
        if law != Some(&next) {
            if slope != 0.0 {
                // The pair's torques hold between calls: the generic kernel takes over.
                self.leave_pair();
            }
            // Copy on write: a model shared with other simulations stays as it is.
            Arc::make_mut(&mut self.model).applied[i] = next;
            self.cache = Default::default();
            self.exact.forget();
            self.driven = true;
            self.pair_set_torques();
        }
        Ok(())
    }

    /// Whether [`TrainSim::set_body_torque_n_m`] takes `torque` for body `i` (so that a caller
    /// setting several inputs can check them all before it changes any).
    pub fn check_body_torque_n_m(&self, i: usize, torque: f64) -> Result<(), SimError> {
        self.check_body_torque_ramp(i, torque, 0.0)
    }

    /// Whether [`TrainSim::set_body_torque_ramp`] takes its arguments.
    pub(super) fn check_body_torque_ramp(
        &self,
        i: usize,
        torque: f64,
        slope: f64,
    ) -> Result<(), SimError> {
        let max = crate::schema::MAX_TORQUE_N_M;
        let law = self.model.applied.get(i);
        let bad = |value: f64, reason: String| SimError::BadInput {
            name: "body torque",
            value,
            reason,
        };
        if !matches!(law, Some(Applied::Torque(_) | Applied::Ramp { .. })) {
            return Err(bad(
                torque,
                format!(
                    "body {} has no constant-torque boundary (law = \"torque\") to set",
                    i + 1
                ),
            ));
        }
        if !(torque.is_finite() && torque.abs() <= max) {
            return Err(bad(
                torque,
                format!("must be finite with magnitude at most {max:e} N m"),
            ));
        }
        if !(slope.is_finite() && slope.abs() <= max * 1e6) {
            return Err(SimError::BadInput {
                name: "body torque slope",
                value: slope,
                reason: format!(
                    "the torque's slope must be finite with magnitude at most {:e} N m/s",
                    max * 1e6
                ),
            });
        }
        if slope != 0.0 && self.pair_teeth_differ() {
            return Err(bad(
                slope,
                "a torque ramp hands the pair to the generic train kernel, which models \
                 identical teeth only: this pair's teeth differ (hold the torque constant)"
                    .into(),
            ));
        }
        if slope != 0.0 && self.model.cfg.solver.method == Method::Exact {
            return Err(bad(
                slope,
                "a torque that changes within a step needs solver.method rk5 or reference".into(),
            ));
        }
        Ok(())
    }

    /// Drives the train's bodies at prescribed speed kinematically, as an upstream component's
    /// flange does in a co-simulation: from now on the input body (the train's `input`, whose
    /// law must be `speed`) turns at `speed_rad_s` from the total angle `angle_rad`, and every
    /// other body at prescribed speed at its ratio of that. The free bodies keep their total
    /// angles and speeds (their deviations are rebased), so the shafts and meshes that connect
    /// them to the input see the jump. Angle finite with magnitude at most 1e12 rad; speed as
    /// [`TrainSim::set_speed_rad_s`]. A refused input changes nothing.
    pub fn set_input_motion(&mut self, angle_rad: f64, speed_rad_s: f64) -> Result<(), SimError> {
        crate::sim::check_speed(speed_rad_s)?;
        if !(angle_rad.is_finite() && angle_rad.abs() <= crate::schema::MAX_ANGLE_RAD) {
            return Err(SimError::BadInput {
                name: "input_angle",
                value: angle_rad,
                reason: format!(
                    "must be finite with magnitude at most {:e} rad",
                    crate::schema::MAX_ANGLE_RAD
                ),
            });
        }
        let m = Arc::clone(&self.model);
        let p = m.cfg.train.input_index();
        if m.inv_j[p] != 0.0 {
            return Err(SimError::BadInput {
                name: "input_angle",
                value: angle_rad,
                reason: format!(
                    "the train's input body {:?} is not at prescribed speed (law = \"speed\")",
                    m.cfg.train.body[p].name
                ),
            });
        }
        let before = self.kinetic_energy_j();
        let (dw, da) = (
            speed_rad_s - self.speed,
            (angle_rad - self.body_angle_rad(p)) / m.ratio[p],
        );
        if dw == 0.0 && da == 0.0 {
            return Ok(());
        }
        let s = &mut self.state;
        for i in 0..m.n {
            if m.inv_j[i] != 0.0 {
                s.rate_rad_s[i] -= m.ratio[i] * dw;
                s.angle_rad[i] -= m.ratio[i] * da;
            }
        }
        s.nominal_angle_rad += da;
        self.speed = speed_rad_s;
        for g in 0..m.meshes.len() {
            self.fm[g] = m.mesh_frequency_hz(g, speed_rad_s);
        }
        self.state.ledger.speed_change_work_j += self.kinetic_energy_j() - before;
        self.driven = true;
        Ok(())
    }

    /// Re-centres the deviation coordinates on the input body's present motion, for a train
    /// with no body at prescribed speed (a torque-driven run-up): the nominal speed becomes
    /// the input body's actual speed and the nominal angle its total angle, so the deviations
    /// stay small however far the speed wanders. Nothing physical changes (total angles,
    /// speeds, DTEs, mesh phases); the nominal-phase meshes' frequencies follow the new speed.
    /// Returns false, changing nothing, when a body is at prescribed speed or the input's
    /// speed is out of range.
    pub fn recentre(&mut self) -> bool {
        if let Some(done) = self.pair_recentre() {
            return done;
        }
        let m = Arc::clone(&self.model);
        if m.inv_j.contains(&0.0) {
            return false;
        }
        let p = m.cfg.train.input_index();
        let w = self.body_speed_rad_s(p);
        if crate::sim::check_speed(w).is_err() {
            return false;
        }
        let (dw, da) = (
            self.state.rate_rad_s[p] / m.ratio[p],
            self.state.angle_rad[p] / m.ratio[p],
        );
        if dw == 0.0 && da == 0.0 {
            return true;
        }
        let s = &mut self.state;
        for i in 0..m.n {
            s.rate_rad_s[i] -= m.ratio[i] * dw;
            s.angle_rad[i] -= m.ratio[i] * da;
        }
        s.nominal_angle_rad += da;
        self.speed += dw;
        for g in 0..m.meshes.len() {
            self.fm[g] = m.mesh_frequency_hz(g, self.speed);
        }
        self.driven = true;
        true
    }

    /// Replaces the dynamic state (from [`TrainSim::state`] of a simulation of the same model),
    /// after checking its sizes, that it is finite, its phases are in [0, 1) and its DTEs in
    /// range. A refused state changes nothing.
    pub fn set_state(&mut self, state: TrainState) -> Result<(), SimError> {
        let m = &self.model;
        let bad = |reason: String| SimError::BadInput {
            name: "state",
            value: f64::NAN,
            reason,
        };
        if state.angle_rad.len() != m.n
            || state.rate_rad_s.len() != m.n
            || state.mesh_phase.len() != m.meshes.len()
            || state.mesh_cycles.len() != m.meshes.len()
        {
            return Err(bad(format!(
                "sizes do not match the train ({} bodies, {} meshes)",
                m.n,
                m.meshes.len()
            )));
        }
        let finite = state
            .angle_rad
            .iter()
            .chain(&state.rate_rad_s)
            .chain([&state.time_s, &state.nominal_angle_rad])
            .all(|x| x.is_finite());
        if !finite || state.mesh_phase.iter().any(|p| !(0.0..1.0).contains(p)) {
            return Err(bad(
                "a value is not finite or a mesh phase is outside [0, 1)".into(),
            ));
        }
        if (0..m.n)
            .any(|i| m.inv_j[i] == 0.0 && (state.angle_rad[i] != 0.0 || state.rate_rad_s[i] != 0.0))
        {
            return Err(bad("a body at prescribed speed has a deviation".into()));
        }
        if self.pair.is_some() {
            return self.pair_set_state(state);
        }
        // The generic kernel has no pair coordinates to keep.
        let old = std::mem::replace(
            &mut self.state,
            TrainState {
                pair: None,
                ..state
            },
        );
        if let Err(e) = self.check() {
            self.state = old;
            return Err(bad(format!("the state is out of range: {e}")));
        }
        self.exact.regions.clear();
        Ok(())
    }

    pub(super) fn kinetic_energy_j(&self) -> f64 {
        let m = &self.model;
        (0..m.n)
            .map(|i| {
                let w = m.ratio[i] * self.speed + self.state.rate_rad_s[i];
                0.5 * m.inertia[i] * w * w
            })
            .sum()
    }
}
