//! The gear pair as a live plant: the core's pair as a two-body train on the pair kernel
//! ([`gearphase::train::TrainModel::from_pair`], the pair's own solvers) stepped at its
//! internal step, with validated commands that hold until replaced, every internal sample
//! collected for `~/dte_batch`, joint states for `~/joint_states`, and recovery from
//! divergence. No DDS here: the node feeds it commands and publishes what it returns.

use std::sync::Arc;

use gearphase::train::{TrainModel, TrainSim};
use gearphase::{Config, Outputs, SimError};

/// Commands in force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Commands {
    /// Input speed, rad/s.
    pub speed_rad_s: f64,
    /// Input torque, N m.
    pub input_torque_n_m: f64,
    /// Load torque, N m; `None` follows `r2/r1 * input torque`.
    pub load_torque_n_m: Option<f64>,
}

/// Limits on the commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Smallest accepted speed, rad/s.
    pub min_speed_rad_s: f64,
    /// Largest accepted speed, rad/s.
    pub max_speed_rad_s: f64,
    /// Largest accepted torque magnitude, N m.
    pub max_torque_n_m: f64,
}

/// A command that was refused (the previous one stays in force).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("rejected {what} = {value}: {reason}; keeping {kept}")]
pub struct Rejected {
    /// Which command (`cmd_speed`, ...).
    pub what: &'static str,
    /// The value received.
    pub value: f64,
    /// Why.
    pub reason: String,
    /// The value still in force.
    pub kept: f64,
}

/// A divergence the plant recovered from by resetting to rest.
#[derive(Debug, Clone, PartialEq)]
pub struct Reset {
    /// Simulated time of the divergence, s.
    pub time_s: f64,
    /// Speed command in force then, rad/s.
    pub speed_rad_s: f64,
    /// The core's message.
    pub message: String,
}

/// Positions, velocities and efforts of the pinion and the gear joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joints {
    /// Absolute angles (rigid rotation plus vibration), rad.
    pub position_rad: [f64; 2],
    /// Angular velocities (rigid plus vibration), rad/s.
    pub velocity_rad_s: [f64; 2],
    /// Applied torques: input on the pinion, load on the gear, N m.
    pub effort_n_m: [f64; 2],
}

/// The running model.
pub struct Plant {
    /// The pair, a two-body train on the pair kernel.
    sim: Box<TrainSim>,
    config: Config,
    commands: Commands,
    limits: Limits,
    /// Internal steps taken since the start (time = steps * h within one configuration).
    steps: u64,
    /// Time at which the current step count started (changes when the step size changes).
    t_base_s: f64,
    batch: Vec<[f64; 2]>,
    batch_on: bool,
    batch_dropped: u64,
}

/// Most samples held for one `~/dte_batch` message (16 MB); beyond, samples are counted as
/// dropped (a tiny step with a slow publish rate would otherwise grow without bound).
pub const MAX_BATCH: usize = 1 << 20;

impl Plant {
    /// A plant of `config` at rest in static equilibrium, speed 0, the configured torque.
    pub fn new(config: &Config, limits: Limits) -> Result<Plant, String> {
        let model = TrainModel::from_pair(config).map_err(|e| e.to_string())?;
        let sim = Box::new(TrainSim::from_model(Arc::new(model)));
        let commands = Commands {
            speed_rad_s: 0.0,
            input_torque_n_m: config.load.input_torque_n_m,
            load_torque_n_m: config.load.load_torque_n_m,
        };
        let mut p = Plant {
            sim,
            config: config.clone(),
            commands,
            limits,
            steps: 0,
            t_base_s: 0.0,
            batch: Vec::new(),
            batch_on: true,
            batch_dropped: 0,
        };
        p.apply_commands().map_err(|e| e.to_string())?;
        Ok(p)
    }

    /// The configuration in force.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The commands in force.
    pub fn commands(&self) -> Commands {
        self.commands
    }

    /// Changes the command limits (commands already in force stay).
    pub fn set_limits(&mut self, limits: Limits) {
        self.limits = limits;
    }

    /// Turns the collection of samples for `~/dte_batch` on or off.
    pub fn set_batch(&mut self, on: bool) {
        self.batch_on = on;
        if !on {
            self.batch.clear();
        }
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.sim.state().time_s
    }

    /// The internal step, s.
    pub fn step_s(&self) -> f64 {
        self.sim.step_s()
    }

    /// Internal steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    fn load_of(&self, c: &Commands) -> f64 {
        c.load_torque_n_m.unwrap_or_else(|| {
            c.input_torque_n_m * self.config.gear.base_radius_gear_m
                / self.config.gear.base_radius_pinion_m
        })
    }

    fn apply_commands(&mut self) -> Result<(), SimError> {
        let c = self.commands;
        let load = self.load_of(&c);
        gearphase::sim::check_speed(c.speed_rad_s)?;
        self.sim.set_pair_torques(c.input_torque_n_m, load)?;
        self.sim.set_speed_rad_s(c.speed_rad_s)
    }

    fn check(
        &self,
        what: &'static str,
        v: f64,
        lo: f64,
        hi: f64,
        kept: f64,
    ) -> Result<(), Rejected> {
        let reason = if !v.is_finite() {
            "not a finite number".to_owned()
        } else if v < lo || v > hi {
            format!("outside the allowed range [{lo}, {hi}]")
        } else {
            return Ok(());
        };
        Err(Rejected {
            what,
            value: v,
            reason,
            kept,
        })
    }

    /// Commands the input speed, rad/s.
    pub fn command_speed(&mut self, v: f64) -> Result<(), Rejected> {
        let l = self.limits;
        let kept = self.commands.speed_rad_s;
        self.check("cmd_speed", v, l.min_speed_rad_s, l.max_speed_rad_s, kept)?;
        self.sim.set_speed_rad_s(v).map_err(|e| Rejected {
            what: "cmd_speed",
            value: v,
            reason: e.to_string(),
            kept,
        })?;
        self.commands.speed_rad_s = v;
        Ok(())
    }

    /// Commands the input torque, N m (the load torque follows unless commanded).
    pub fn command_torque(&mut self, v: f64) -> Result<(), Rejected> {
        let m = self.limits.max_torque_n_m;
        let kept = self.commands.input_torque_n_m;
        self.check("cmd_torque", v, -m, m, kept)?;
        let next = Commands {
            input_torque_n_m: v,
            ..self.commands
        };
        self.set_torques(&next, "cmd_torque", v, kept)
    }

    /// Commands the load torque, N m (from then on it no longer follows the input torque).
    pub fn command_load_torque(&mut self, v: f64) -> Result<(), Rejected> {
        let m = self.limits.max_torque_n_m;
        let kept = self.load_of(&self.commands);
        self.check("cmd_load_torque", v, -m, m, kept)?;
        let next = Commands {
            load_torque_n_m: Some(v),
            ..self.commands
        };
        self.set_torques(&next, "cmd_load_torque", v, kept)
    }

    /// Applies the torques of `next`; commits them only if the simulation took them.
    fn set_torques(
        &mut self,
        next: &Commands,
        what: &'static str,
        v: f64,
        kept: f64,
    ) -> Result<(), Rejected> {
        let load = self.load_of(next);
        self.sim
            .set_pair_torques(next.input_torque_n_m, load)
            .map_err(|e| Rejected {
                what,
                value: v,
                reason: e.to_string(),
                kept,
            })?;
        self.commands = *next;
        Ok(())
    }

    /// Steps until the simulated time reaches `t_s` (to within half a step). On divergence the
    /// plant resets to rest at speed 0, keeps the time and returns what happened.
    pub fn advance_to(&mut self, t_s: f64) -> Result<(), Reset> {
        let h = self.sim.step_s();
        let target = ((t_s - self.t_base_s) / h + 0.5).floor();
        let n = if target > self.steps as f64 {
            target as u64 - self.steps
        } else {
            0
        };
        if n == 0 {
            return Ok(());
        }
        let t0 = self.t_base_s + self.steps as f64 * h;
        let (mut done, mut result) = (0u64, Ok(()));
        // In calls of at most the simulation's bound each (the same steps as one call).
        while done < n && result.is_ok() {
            let k = (n - done).min(self.sim.max_steps_per_call());
            result = if self.batch_on {
                let (batch, dropped) = (&mut self.batch, &mut self.batch_dropped);
                let mut i = done;
                self.sim.sample_steps(k, |x, _k| {
                    i += 1;
                    if batch.len() < MAX_BATCH {
                        batch.push([t0 + i as f64 * h, x]);
                    } else {
                        *dropped += 1;
                    }
                })
            } else {
                self.sim.advance_steps(k)
            };
            done += k;
        }
        match result {
            Ok(()) => {
                self.steps += n;
                Ok(())
            }
            Err(e) => {
                let reset = Reset {
                    time_s: self.sim.state().time_s,
                    speed_rad_s: self.commands.speed_rad_s,
                    message: e.to_string(),
                };
                self.reset_to_rest(t_s);
                Err(reset)
            }
        }
    }

    /// Back to static equilibrium at speed 0 (commanded torques kept), at time `t_s`.
    fn reset_to_rest(&mut self, t_s: f64) {
        self.sim = fresh_at(&self.sim, t_s);
        self.commands.speed_rad_s = 0.0;
        // The torques were accepted before; re-applying them cannot fail.
        let _ = self.apply_commands();
        self.sim_rebase(t_s);
        self.batch.clear();
    }

    /// ResetSimulation: with `state`, back to the start (static equilibrium, mesh phase 0) with
    /// the commands in force kept, as `gearphase trace` starts; with `time`, simulated time back
    /// to 0. Collected batch samples are dropped either way.
    pub fn reset(&mut self, time: bool, state: bool) {
        let t = if time { 0.0 } else { self.time_s() };
        if state {
            self.sim = fresh_at(&self.sim, t);
            // The commands were accepted before; re-applying them cannot fail.
            let _ = self.apply_commands();
        } else if let Some(mut st) = self.sim.pair_state() {
            st.time_s = t;
            // The pair's own state with another time: finite, so taken.
            let _ = self.sim.set_pair_state(st);
        }
        self.sim_rebase(t);
        self.batch.clear();
    }

    fn sim_rebase(&mut self, t_s: f64) {
        self.t_base_s = t_s;
        self.steps = 0;
    }

    /// Takes a new configuration live: the model is rebuilt and the state (DTE, rates, mesh
    /// phase, time) carries over. `input_torque_changed` makes the config's input torque the
    /// torque command. Coordinates-changing parameters are refused earlier (see
    /// [`crate::params::Settings::check_live`]).
    pub fn reconfigure(
        &mut self,
        config: &Config,
        input_torque_changed: bool,
    ) -> Result<(), String> {
        let model = TrainModel::from_pair(config).map_err(|e| e.to_string())?;
        self.reconfigure_with(Arc::new(model), input_torque_changed)
    }

    /// As [`Plant::reconfigure`], with the model already built (off the real-time loop: the
    /// node builds it on a worker thread and swaps it in here).
    pub fn reconfigure_with(
        &mut self,
        model: Arc<TrainModel>,
        input_torque_changed: bool,
    ) -> Result<(), String> {
        let config = &model
            .as_pair()
            .ok_or("the model is not the paper's pair")?
            .clone();
        let mut sim = Box::new(TrainSim::from_model(model));
        let now = self.time_s();
        // The pair's own state carries over exactly (DTE, rigid coordinate, rates, phase).
        let st = self
            .sim
            .pair_state()
            .ok_or("the plant left the pair kernel")?;
        sim.set_pair_state(st).map_err(|e| e.to_string())?;
        let old = (
            std::mem::replace(&mut self.sim, sim),
            self.config.clone(),
            self.commands,
        );
        self.config = config.clone();
        if input_torque_changed {
            self.commands.input_torque_n_m = config.load.input_torque_n_m;
        }
        if let Err(e) = self.apply_commands() {
            (self.sim, self.config, self.commands) = old;
            return Err(e.to_string());
        }
        self.sim_rebase(now);
        Ok(())
    }

    /// The outputs at the current instant.
    pub fn outputs(&self) -> Outputs {
        self.pair_outputs()
    }

    /// The pair's outputs (the plant's train has the pair's shape, so there are always some).
    fn pair_outputs(&self) -> Outputs {
        self.sim.pair_outputs().unwrap_or(Outputs {
            time_s: self.time_s(),
            dte_m: f64::NAN,
            dte_velocity_m_s: f64::NAN,
            mesh_force_n: f64::NAN,
            mesh_stiffness_n_m: f64::NAN,
            contact: gearphase::model::Contact::Separated,
            theta1_rad: f64::NAN,
            theta2_rad: f64::NAN,
            omega1_rad_s: f64::NAN,
            omega2_rad_s: f64::NAN,
            mesh_phase: f64::NAN,
        })
    }

    /// Joint positions, velocities and efforts at the current instant. The rigid rotation is
    /// the integral of the input speed (from the mesh phase); the gear turns at `z1/z2` of it.
    pub fn joints(&self) -> Joints {
        let o = self.pair_outputs();
        let s = self.sim.state();
        let g = &self.config.gear;
        let ratio = g.teeth_pinion as f64 / g.teeth_gear as f64;
        let pinion = std::f64::consts::TAU * (s.mesh_cycles[0] as f64 + s.mesh_phase[0])
            / g.teeth_pinion as f64;
        let speed = self.commands.speed_rad_s;
        let load = self.load_of(&self.commands);
        Joints {
            position_rad: [pinion + o.theta1_rad, pinion * ratio + o.theta2_rad],
            velocity_rad_s: [speed + o.omega1_rad_s, speed * ratio + o.omega2_rad_s],
            effort_n_m: [self.commands.input_torque_n_m, load],
        }
    }

    /// Samples not kept for `~/dte_batch` because a message would exceed [`MAX_BATCH`].
    pub fn batch_dropped(&self) -> u64 {
        self.batch_dropped
    }

    /// The samples `(time s, DTE m)` collected since the last call.
    pub fn take_batch(&mut self) -> Vec<[f64; 2]> {
        std::mem::take(&mut self.batch)
    }
}

/// A fresh simulation of `sim`'s model (static equilibrium, speed 0, mesh phase 0) at time
/// `t_s`.
fn fresh_at(sim: &TrainSim, t_s: f64) -> Box<TrainSim> {
    let mut fresh = Box::new(TrainSim::from_model(sim.model_arc()));
    if let Some(mut st) = fresh.pair_state() {
        st.time_s = t_s;
        // A fresh simulation's state is finite; it is taken.
        let _ = fresh.set_pair_state(st);
    }
    fresh
}

#[cfg(test)]
mod tests {
    use super::*;
    use gearphase::params::Derived;

    fn limits() -> Limits {
        Limits {
            min_speed_rad_s: 0.0,
            max_speed_rad_s: 1100.0,
            max_torque_n_m: 1e5,
        }
    }

    /// Reference: at zero speed the pair sits in static equilibrium, x = b + F/k(0)
    /// (docs/MODEL.md, Eq. 3 with x' = x'' = 0), with F = Ti / r1.
    #[test]
    fn rest_is_static_equilibrium() {
        let cfg = Config::default();
        let mut p = Plant::new(&cfg, limits()).unwrap();
        p.advance_to(0.01).unwrap();
        let d = Derived::of(&cfg);
        let k0 = (p.outputs().mesh_stiffness_n_m).max(1.0);
        let want = d.half_backlash_m + d.static_force_n / k0;
        assert!(
            (p.outputs().dte_m - want).abs() < 1e-12,
            "{} vs {want}",
            p.outputs().dte_m
        );
        assert_eq!(p.steps(), 1000);
        let b = p.take_batch();
        assert_eq!(b.len(), 1000);
        assert!((b[999][0] - 0.01).abs() < 1e-12);
    }

    #[test]
    fn bad_commands_are_rejected_and_the_last_good_stays() {
        let mut p = Plant::new(&Config::default(), limits()).unwrap();
        p.command_speed(300.0).unwrap();
        for bad in [f64::NAN, f64::INFINITY, -1.0, 5000.0] {
            let e = p.command_speed(bad).unwrap_err();
            assert_eq!(e.kept, 300.0, "{e}");
        }
        assert_eq!(p.commands().speed_rad_s, 300.0);
        assert!(p
            .command_torque(2e5)
            .unwrap_err()
            .to_string()
            .contains("cmd_torque"));
        assert!(p.command_load_torque(f64::NAN).is_err());
        assert_eq!(p.commands().input_torque_n_m, 150.0);
    }

    /// The effort follows the commands; the load follows To = r2/r1 Ti until commanded.
    #[test]
    fn joints_report_commands() {
        let mut p = Plant::new(&Config::default(), limits()).unwrap();
        p.command_torque(100.0).unwrap();
        assert_eq!(p.joints().effort_n_m, [100.0, 100.0]);
        p.command_speed(100.0).unwrap();
        p.advance_to(0.1).unwrap();
        let j = p.joints();
        // Balanced torques, 0.1 s at 100 rad/s: 10 rad of rigid rotation plus the vibration
        // angles, of order x / r (DTE with the 0.2 mm backlash offset over 70 mm: 3e-3 rad);
        // z1 = z2, so the gear turns the same.
        assert!((j.position_rad[0] - 10.0).abs() < 1e-2, "{j:?}");
        assert!((j.position_rad[1] - 10.0).abs() < 1e-2, "{j:?}");
        assert!((j.velocity_rad_s[0] - 100.0).abs() < 1.0, "{j:?}");
        p.command_load_torque(80.0).unwrap();
        p.command_torque(120.0).unwrap();
        assert_eq!(p.joints().effort_n_m, [120.0, 80.0]);
    }

    /// Unequal gears pin the kinematics: To = (r2/r1) Ti follows the torque command and the
    /// gear turns at z1/z2 of the pinion (z1 = 50, z2 = 100, r2 = 2 r1, rigid part to 1e-3 rad).
    #[test]
    fn unequal_gears_follow_the_ratios() {
        let mut cfg = Config::default();
        cfg.gear.teeth_gear = 100;
        cfg.gear.base_radius_gear_m = 2.0 * cfg.gear.base_radius_pinion_m;
        let mut p = Plant::new(&cfg, limits()).unwrap();
        p.command_torque(100.0).unwrap();
        assert_eq!(p.joints().effort_n_m, [100.0, 200.0]);
        p.command_speed(100.0).unwrap();
        p.advance_to(0.1).unwrap();
        let j = p.joints();
        assert!((j.position_rad[0] - 10.0).abs() < 1e-2, "{j:?}");
        assert!((j.position_rad[1] - 5.0).abs() < 1e-2, "{j:?}");
        assert!((j.velocity_rad_s[1] - 50.0).abs() < 1.0, "{j:?}");
    }

    /// Zero backlash, zero damping, normal gear inside the f_m = f_n tongue: the linear model is
    /// parametrically unstable; the plant must reset to rest instead of producing NaN.
    #[test]
    fn divergence_resets_to_rest() {
        let mut cfg = Config::default();
        cfg.gear.backlash_m = 0.0;
        cfg.mesh.damping_ratio = 0.0;
        let d = Derived::of(&cfg);
        let mut p = Plant::new(&cfg, limits()).unwrap();
        p.command_speed(gearphase::params::rpm_to_rad_s(d.parametric_resonance_rpm))
            .unwrap();
        let r = p.advance_to(200.0).unwrap_err();
        assert!(r.message.contains("diverged"), "{}", r.message);
        assert_eq!(p.commands().speed_rad_s, 0.0);
        assert!(p.outputs().dte_m.is_finite());
        p.advance_to(200.01).unwrap();
        assert!(p.outputs().dte_m.abs() < 1e-3);
    }

    /// Any stream of commands, special floats included: no panic, outputs stay finite, every
    /// rejected value leaves the previous command in force.
    #[test]
    fn no_command_stream_breaks_it() {
        let mut p = Plant::new(&Config::default(), limits()).unwrap();
        let specials = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -0.0,
            0.0,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            1e-300,
            1099.999,
            1100.0,
            1100.0001,
        ];
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut t = 0.0;
        for i in 0..3000 {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let v = if i % 3 == 0 {
                specials[(seed % specials.len() as u64) as usize]
            } else {
                f64::from_bits(seed) // any bit pattern: NaNs, subnormals, huge values
            };
            let before = p.commands();
            let r = match i % 3 {
                0 => p.command_speed(v),
                1 => p.command_torque(v),
                _ => p.command_load_torque(v),
            };
            if r.is_err() {
                assert_eq!(p.commands(), before);
            }
            t += 1e-4;
            let _ = p.advance_to(t);
            let o = p.outputs();
            assert!(o.dte_m.is_finite() && o.mesh_force_n.is_finite(), "{o:?}");
        }
    }

    #[test]
    fn reconfigure_keeps_the_state() {
        let mut p = Plant::new(&Config::default(), limits()).unwrap();
        p.command_speed(300.0).unwrap();
        p.advance_to(0.05).unwrap();
        let x = p.outputs().dte_m;
        let mut cfg = p.config().clone();
        cfg.mesh.damping_ratio = 0.1;
        p.reconfigure(&cfg, false).unwrap();
        assert_eq!(p.outputs().dte_m, x);
        assert!((p.time_s() - 0.05).abs() < 1e-12);
        p.advance_to(0.06).unwrap();
        assert!((p.time_s() - 0.06).abs() < 1e-12);
        assert_eq!(p.commands().speed_rad_s, 300.0);
    }
}
