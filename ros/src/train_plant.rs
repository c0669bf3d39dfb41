//! A drivetrain as a live plant: a gear train of the core ([`TrainSim`]), from a train file,
//! from one stage of a chain train, or the pair in the flange coupling. Its input body turns at
//! prescribed speed (`~/cmd_speed`); in a flange stage the input flange follows
//! `~/input_flange` (angle and speed) instead when one arrives; the output body (the last with
//! a torque law) carries the load torque (`~/cmd_load_torque`, resisting when positive). No DDS
//! here: the node feeds it commands and publishes what it returns.

use std::sync::Arc;

use gearphase::train::{Law, TrainConfig, TrainModel, TrainSim};
use gearphase::SimError;

use crate::plant::{Limits, Rejected, Reset, MAX_BATCH};

/// Joint positions, velocities and efforts of every body.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainJoints {
    /// Total angles, rad.
    pub position_rad: Vec<f64>,
    /// Total speeds, rad/s.
    pub velocity_rad_s: Vec<f64>,
    /// The torque each body's boundary exerts (the reaction for a body at prescribed speed),
    /// 0 for a free body, N m.
    pub effort_n_m: Vec<f64>,
}

/// One mesh's outputs now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshNow {
    /// DTE, m.
    pub dte_m: f64,
    /// Mesh force, N.
    pub force_n: f64,
}

/// A flange's state: total angle, speed and the torque through it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlangeNow {
    /// Total angle, rad.
    pub angle_rad: f64,
    /// Speed, rad/s.
    pub speed_rad_s: f64,
    /// Torque, N m.
    pub torque_n_m: f64,
}

/// Most input flange samples held for later times.
pub const MAX_FLANGE_SAMPLES: usize = 16;

/// The running train.
pub struct TrainPlant {
    sim: TrainSim,
    model: Arc<TrainModel>,
    input: usize,
    output: Option<usize>,
    flange: bool,
    speed_rad_s: f64,
    load_torque_n_m: f64,
    /// Input flange samples not yet applied: angle, speed, time (oldest first, at most
    /// [`MAX_FLANGE_SAMPLES`]).
    pending_flange: std::collections::VecDeque<(f64, f64, f64)>,
    /// No step taken since the start or the last reset: the first input flange moves the
    /// whole stage with it (its static state is relative to the input).
    at_start: bool,
    limits: Limits,
    steps: u64,
    t_base_s: f64,
    batch: Vec<f64>,
    batch_on: bool,
    batch_dropped: u64,
}

impl TrainPlant {
    /// A plant of train `cfg` at rest (speed 0) in static equilibrium under its torques. With
    /// `flange`, the input flange also follows [`TrainPlant::input_flange`]; the input body must
    /// be at prescribed speed either way.
    pub fn new(cfg: &TrainConfig, flange: bool, limits: Limits) -> Result<TrainPlant, String> {
        let model = Arc::new(TrainModel::new(cfg).map_err(|e| e.to_string())?);
        let t = &cfg.train;
        let input = t.input_index();
        if t.body[input].boundary.as_ref().map(|b| b.law) != Some(Law::Speed) {
            return Err(format!(
                "the train's input body {:?} must be at prescribed speed (boundary law \
                 \"speed\"): the node commands its speed",
                t.body[input].name
            ));
        }
        let output = (0..t.body.len())
            .rev()
            .find(|&i| t.body[i].boundary.as_ref().map(|b| b.law) == Some(Law::Torque));
        let load = output
            .and_then(|i| t.body[i].boundary.as_ref())
            .and_then(|b| b.torque_n_m)
            .map_or(0.0, |x| -x);
        let sim = TrainSim::from_model(Arc::clone(&model));
        Ok(TrainPlant {
            sim,
            model,
            input,
            output,
            flange,
            speed_rad_s: 0.0,
            load_torque_n_m: load,
            pending_flange: std::collections::VecDeque::new(),
            at_start: true,
            limits,
            steps: 0,
            t_base_s: 0.0,
            batch: Vec::new(),
            batch_on: true,
            batch_dropped: 0,
        })
    }

    /// The train.
    pub fn config(&self) -> &TrainConfig {
        self.model.config()
    }

    /// Whether the input flange follows `~/input_flange`.
    pub fn is_flange(&self) -> bool {
        self.flange
    }

    /// Names of the bodies, in order.
    pub fn body_names(&self) -> Vec<String> {
        self.config()
            .train
            .body
            .iter()
            .map(|b| b.name.clone())
            .collect()
    }

    /// Number of meshes.
    pub fn meshes(&self) -> usize {
        self.model.meshes()
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.sim.state().time_s
    }

    /// The solver step, s.
    pub fn step_s(&self) -> f64 {
        self.sim.step_s()
    }

    /// The commanded input speed, rad/s.
    pub fn speed_rad_s(&self) -> f64 {
        self.speed_rad_s
    }

    /// The load torque at the output flange, N m.
    pub fn load_torque_n_m(&self) -> f64 {
        self.load_torque_n_m
    }

    /// Changes the command limits.
    pub fn set_limits(&mut self, limits: Limits) {
        self.limits = limits;
    }

    /// Turns sample collection for `~/dte_batch` on or off.
    pub fn set_batch(&mut self, on: bool) {
        self.batch_on = on;
        if !on {
            self.batch.clear();
        }
    }

    fn refuse(what: &'static str, value: f64, reason: impl Into<String>, kept: f64) -> Rejected {
        Rejected {
            what,
            value,
            reason: reason.into(),
            kept,
        }
    }

    fn in_range(what: &'static str, v: f64, lo: f64, hi: f64, kept: f64) -> Result<(), Rejected> {
        if !v.is_finite() {
            return Err(Self::refuse(what, v, "not a finite number", kept));
        }
        if v < lo || v > hi {
            return Err(Self::refuse(
                what,
                v,
                format!("outside the allowed range [{lo}, {hi}]"),
                kept,
            ));
        }
        Ok(())
    }

    /// Commands the input speed, rad/s: the input flange keeps its angle and turns at the new
    /// speed from the next step on.
    pub fn command_speed(&mut self, v: f64) -> Result<(), Rejected> {
        let l = self.limits;
        let kept = self.speed_rad_s;
        Self::in_range("cmd_speed", v, l.min_speed_rad_s, l.max_speed_rad_s, kept)?;
        let r = if self.flange {
            let a = self.sim.body_angle_rad(self.input);
            self.sim.set_input_motion(a, v)
        } else {
            self.sim.set_speed_rad_s(v)
        };
        r.map_err(|e| Self::refuse("cmd_speed", v, e.to_string(), kept))?;
        self.speed_rad_s = v;
        Ok(())
    }

    /// The input torque is not a command of a train: its input is at prescribed speed.
    pub fn command_torque(&mut self, v: f64) -> Result<(), Rejected> {
        Err(Self::refuse(
            "cmd_torque",
            v,
            "this train's input is at prescribed speed (command ~/cmd_speed, or ~/input_flange \
             in a flange stage); its torque is an output (~/input_flange_torque)",
            f64::NAN,
        ))
    }

    /// Commands the load torque at the output flange, N m (resisting when positive).
    pub fn command_load_torque(&mut self, v: f64) -> Result<(), Rejected> {
        let m = self.limits.max_torque_n_m;
        let kept = self.load_torque_n_m;
        let Some(out) = self.output else {
            return Err(Self::refuse(
                "cmd_load_torque",
                v,
                "the train has no body with a torque law to load",
                kept,
            ));
        };
        Self::in_range("cmd_load_torque", v, -m, m, kept)?;
        self.sim
            .set_body_torque_n_m(out, -v)
            .map_err(|e| Self::refuse("cmd_load_torque", v, e.to_string(), kept))?;
        self.load_torque_n_m = v;
        Ok(())
    }

    /// The input flange's angle (rad) and speed (rad/s) from upstream (`~/input_flange`), at
    /// simulated time `stamp_s` (None: now; the node passes a stamp only when it lies within a
    /// step and a half of its time, so wall-clock or zero stamps mean now). A sample applies
    /// from its time on: each step
    /// starts from the latest sample not later than its start, carried to it at the sample's
    /// speed; samples stamped later wait (at most [`MAX_FLANGE_SAMPLES`], the oldest dropped).
    /// So a chain of stages stepped upstream first exchanges flange states of the same instant,
    /// as a co-simulation master does. Before the first step (after the start or a reset) the
    /// whole stage moves with the flange, keeping its static state relative to it. Between
    /// samples the flange turns at the last speed.
    pub fn input_flange(
        &mut self,
        angle_rad: f64,
        speed_rad_s: f64,
        stamp_s: Option<f64>,
    ) -> Result<(), Rejected> {
        let kept = self.speed_rad_s;
        if !self.flange {
            return Err(Self::refuse(
                "input_flange",
                speed_rad_s,
                "this node is not a flange stage (set chain_stage, or coupling.mode:=flange)",
                kept,
            ));
        }
        let l = self.limits;
        Self::in_range(
            "input_flange velocity",
            speed_rad_s,
            l.min_speed_rad_s,
            l.max_speed_rad_s,
            kept,
        )?;
        Self::in_range(
            "input_flange position",
            angle_rad,
            -gearphase::schema::MAX_ANGLE_RAD,
            gearphase::schema::MAX_ANGLE_RAD,
            self.sim.body_angle_rad(self.input),
        )?;
        let now = self.time_s();
        let t = stamp_s.filter(|t| t.is_finite()).unwrap_or(now);
        if self.pending_flange.len() == MAX_FLANGE_SAMPLES {
            self.pending_flange.pop_front();
        }
        self.pending_flange.push_back((angle_rad, speed_rad_s, t));
        Ok(())
    }

    /// Steps until the simulated time reaches `t_s` (to within half a step). On divergence the
    /// plant resets to rest at speed 0 (torques kept), keeps the time and says what happened.
    pub fn advance_to(&mut self, t_s: f64) -> Result<(), Reset> {
        self.apply_due_flange(t_s)?;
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
        self.at_start = false;
        let result = if self.batch_on {
            let meshes = self.model.meshes();
            let t0 = self.t_base_s + self.steps as f64 * h;
            let mut r = Ok(());
            for i in 1..=n {
                if let Err(e) = self.sim.step() {
                    r = Err(e);
                    break;
                }
                if self.batch.len() + meshes < MAX_BATCH * 2 {
                    self.batch.push(t0 + i as f64 * h);
                    for g in 0..meshes {
                        self.batch.push(self.sim.dte_m(g));
                    }
                } else {
                    self.batch_dropped += 1;
                }
            }
            r
        } else {
            self.sim.advance_steps(n)
        };
        match result {
            Ok(()) => {
                self.steps += n;
                // A sample of the instant reached takes effect now, so that the torque the
                // input flange reports is that of the upstream's actual angle (the flange
                // torque is a direct feedthrough of the flange's motion).
                self.apply_due_flange(t_s)
            }
            Err(e) => Err(self.diverged(t_s, e)),
        }
    }

    /// Applies the latest input flange sample not later than now (dropping older ones).
    fn apply_due_flange(&mut self, t_s: f64) -> Result<(), Reset> {
        let now = self.time_s();
        // The latest sample not later than now; the later ones wait.
        let mut due: Option<(f64, f64, f64)> = None;
        for &(a, w, ts) in &self.pending_flange {
            if ts <= now + 1e-12 && due.is_none_or(|d| ts >= d.2) {
                due = Some((a, w, ts));
            }
        }
        self.pending_flange.retain(|&(_, _, ts)| ts > now + 1e-12);
        if let Some((a, w, ts)) = due {
            let angle = a + w * (now - ts);
            let r = if self.at_start {
                // Upstream's state at the start: the stage in its static state relative to
                // the flange, turning with it (as a chain's stages start together).
                let ratio = self.model.ratios()[self.input];
                let mut st = self.sim.state().clone();
                st.nominal_angle_rad = angle / ratio;
                self.sim
                    .set_state(st)
                    .and_then(|()| self.sim.set_speed_rad_s(w / ratio))
            } else {
                self.sim.set_input_motion(angle, w)
            };
            if let Err(e) = r {
                return Err(self.diverged(t_s, e));
            }
            self.speed_rad_s = w;
        }
        Ok(())
    }

    fn diverged(&mut self, t_s: f64, e: SimError) -> Reset {
        let reset = Reset {
            time_s: self.sim.state().time_s,
            speed_rad_s: self.speed_rad_s,
            message: e.to_string(),
        };
        self.speed_rad_s = 0.0;
        self.fresh(t_s);
        reset
    }

    /// A fresh simulation at time `t_s` in static equilibrium, turning at the commanded speed
    /// under the commanded load.
    fn fresh(&mut self, t_s: f64) {
        let mut sim = TrainSim::from_model(Arc::clone(&self.model));
        // Commands were accepted before (or are the file's); applying them cannot fail.
        let _ = sim.set_speed_rad_s(self.speed_rad_s);
        if let Some(out) = self.output {
            let _ = sim.set_body_torque_n_m(out, -self.load_torque_n_m);
        }
        let mut st = sim.state().clone();
        st.time_s = t_s;
        let _ = sim.set_state(st);
        self.sim = sim;
        self.pending_flange.clear();
        self.at_start = true;
        self.t_base_s = t_s;
        self.steps = 0;
        self.batch.clear();
    }

    /// ResetSimulation: with `state`, back to static equilibrium turning at the commanded
    /// speed under the commanded load (as `gearphase trace --train` starts), every angle 0; with
    /// `time`, simulated time back to 0.
    pub fn reset(&mut self, time: bool, state: bool) {
        let t = if time { 0.0 } else { self.time_s() };
        if state {
            self.fresh(t);
        } else {
            let mut st = self.sim.state().clone();
            st.time_s = t;
            let _ = self.sim.set_state(st);
            self.t_base_s = t;
            self.steps = 0;
            self.batch.clear();
            // Their stamps are of the old time.
            self.pending_flange.clear();
        }
    }

    /// Mesh `g` now.
    pub fn mesh(&self, g: usize) -> MeshNow {
        let o = self.sim.mesh(g);
        MeshNow {
            dte_m: o.dte_m,
            force_n: o.force_n,
        }
    }

    /// Every body's angle, speed and boundary torque.
    pub fn joints(&self) -> TrainJoints {
        let bodies = &self.config().train.body;
        let n = bodies.len();
        TrainJoints {
            position_rad: (0..n).map(|i| self.sim.body_angle_rad(i)).collect(),
            velocity_rad_s: (0..n).map(|i| self.sim.body_speed_rad_s(i)).collect(),
            effort_n_m: (0..n)
                .map(|i| {
                    if bodies[i].boundary.is_some() {
                        self.sim.boundary_torque_n_m(i)
                    } else {
                        0.0
                    }
                })
                .collect(),
        }
    }

    /// The output flange (the load's body): angle, speed, and the load torque in force.
    pub fn output_flange(&self) -> Option<FlangeNow> {
        self.output.map(|i| FlangeNow {
            angle_rad: self.sim.body_angle_rad(i),
            speed_rad_s: self.sim.body_speed_rad_s(i),
            torque_n_m: self.load_torque_n_m,
        })
    }

    /// The torque the input flange delivers into the train now (the load it puts on an
    /// upstream stage), N m.
    pub fn input_flange_torque_n_m(&self) -> f64 {
        self.sim.boundary_torque_n_m(self.input)
    }

    /// Samples not kept for `~/dte_batch` (a message would exceed its bound).
    pub fn batch_dropped(&self) -> u64 {
        self.batch_dropped
    }

    /// The rows `(time s, DTE of each mesh m)` collected since the last call, flattened.
    pub fn take_batch(&mut self) -> Vec<f64> {
        std::mem::take(&mut self.batch)
    }
}

/// A ROS name segment for an element name: letters, digits and `_` (others become `_`), not
/// starting with a digit.
pub fn ros_segment(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, '_');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Limits {
        Limits {
            min_speed_rad_s: 0.0,
            max_speed_rad_s: 2000.0,
            max_torque_n_m: 1e5,
        }
    }

    fn gearbox() -> TrainConfig {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../examples/trains/gearbox.toml"
        ))
        .unwrap();
        TrainConfig::from_toml_str(&text, "gearbox.toml").unwrap()
    }

    /// Reference: the core's own TrainSim at the same speed from static equilibrium (the
    /// plant adds no dynamics): after a speed command and a reset, 2000 steps equal a fresh
    /// TrainSim's to the bit.
    #[test]
    fn reset_and_steps_equal_the_core_train() {
        let cfg = gearbox();
        let mut p = TrainPlant::new(&cfg, false, limits()).unwrap();
        p.command_speed(300.0).unwrap();
        p.advance_to(0.01).unwrap();
        p.reset(true, true);
        p.advance_to(0.02).unwrap();
        let mut sim = TrainSim::new(&cfg).unwrap();
        sim.set_speed_rad_s(300.0).unwrap();
        sim.advance_steps(2000).unwrap();
        assert_eq!(p.mesh(0).dte_m, sim.dte_m(0));
        assert_eq!(p.mesh(1).dte_m, sim.dte_m(1));
        let b = p.take_batch();
        assert_eq!(b.len(), 2000 * 3);
        assert_eq!(b[b.len() - 1], sim.dte_m(1));
    }

    /// Static balance (closed form): at rest under the 300 N m load the motor delivers
    /// 300 * 20/50 * 25/60 = 50 N m into the train, and the output flange reports the load.
    /// Tolerance 1e-5 relative: the core's static solve (least squares over the contacts) and
    /// 5000 RK5 steps at rest leave a residual of 2.4e-6 here.
    #[test]
    fn flanges_at_rest_balance_the_load() {
        let mut p = TrainPlant::new(&gearbox(), true, limits()).unwrap();
        p.advance_to(0.05).unwrap();
        let want = 300.0 * 20.0 / 50.0 * 25.0 / 60.0;
        assert!(
            (p.input_flange_torque_n_m() - want).abs() < 1e-5 * want,
            "{}",
            p.input_flange_torque_n_m()
        );
        assert_eq!(p.output_flange().unwrap().torque_n_m, 300.0);
        assert!(p.command_torque(1.0).is_err());
        assert!(p.input_flange(f64::NAN, 1.0, None).is_err());
        assert!(p.input_flange(0.0, 1e9, None).is_err());
        p.input_flange(1.0, 10.0, None).unwrap();
        p.advance_to(0.06).unwrap();
        assert!((p.joints().position_rad[0] - 1.1).abs() < 1e-9);
    }

    /// Samples apply from their time: one stamped in the coming step waits for it, a later
    /// stale one does not block it, and a time reset drops samples of the old time.
    #[test]
    fn flange_samples_apply_at_their_time() {
        let mut p = TrainPlant::new(&gearbox(), true, limits()).unwrap();
        p.advance_to(0.001).unwrap();
        // Due now: carried from its stamp (0.0005 s) to now at its speed.
        p.input_flange(2.0, 10.0, Some(0.0005)).unwrap();
        // Due at the end of the next step.
        p.input_flange(3.0, 10.0, Some(0.002)).unwrap();
        p.advance_to(0.002).unwrap();
        // Taken at 0.001 s as 2 + 10 * 0.0005 = 2.005, turned 0.01 rad, then the 0.002 s
        // sample replaced it at the step's end.
        assert!((p.joints().position_rad[0] - 3.0).abs() < 1e-12);
        p.input_flange(9.0, 10.0, Some(5.0)).unwrap();
        p.reset(true, false);
        p.input_flange(4.0, 10.0, Some(0.0)).unwrap();
        p.advance_to(0.001).unwrap();
        assert!(
            (p.joints().position_rad[0] - 4.01).abs() < 1e-9,
            "{}",
            p.joints().position_rad[0]
        );
    }

    #[test]
    fn names_become_ros_segments() {
        assert_eq!(ros_segment("stage 1"), "stage_1");
        assert_eq!(ros_segment("1st"), "_1st");
        assert_eq!(ros_segment("Gear-2"), "gear_2");
    }
}
