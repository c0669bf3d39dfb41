//! The time-stepping simulation object shared by sweeps, traces, the FMU and the ROS node.
//!
//! A [`Simulation`] owns its whole state as plain data ([`State`]), takes inputs (speed and
//! torques) that hold until changed, and advances by any interval. The mesh phase integrates
//! the input speed, so a speed change never makes the stiffness jump in phase.
//!
//! The solvers live beside this file, one module each, and share a core (model, state, inputs
//! and the quantities derived from them): `rk5` (the paper's fixed-step RK5 with its
//! affine-step cache), `reference` (RK5 sub-steps cut at every event) and `exact` (the
//! event-driven closed-form solver, its maths and its driver). A stepper holds the chosen
//! solver with its caches; the public methods dispatch to it once each.

use serde::{Deserialize, Serialize};
use std::sync::Arc;

use crate::error::{ConfigError, SimError};
use crate::model::{Contact, Model};
use crate::params::{rad_s_to_rpm, Config, Method};

pub(crate) mod exact;
mod reference;
mod rk5;

/// The complete dynamic state: everything needed to continue a run bit-identically.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Simulated time, s.
    pub time_s: f64,
    /// Dynamic transmission error x = r1 theta1 - r2 theta2, m.
    pub dte_m: f64,
    /// x', m/s.
    pub dte_velocity_m_s: f64,
    /// Rigid-body coordinate q = J1 theta1 / r1 + J2 theta2 / r2, kg m.
    pub rigid_kg_m: f64,
    /// q', kg m/s.
    pub rigid_rate_kg_m_s: f64,
    /// Fractional mesh phase in [0, 1), mesh cycles.
    pub mesh_phase: f64,
    /// Whole mesh cycles completed.
    pub mesh_cycles: i64,
}

impl State {
    fn is_finite(&self) -> bool {
        self.time_s.is_finite()
            && self.dte_m.is_finite()
            && self.dte_velocity_m_s.is_finite()
            && self.rigid_kg_m.is_finite()
            && self.rigid_rate_kg_m_s.is_finite()
            && self.mesh_phase.is_finite()
    }
}

/// Inputs that hold until changed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    /// Input (pinion) speed, rad/s.
    pub speed_rad_s: f64,
    /// Input torque Ti, N m.
    pub input_torque_n_m: f64,
    /// Load torque To, N m.
    pub load_torque_n_m: f64,
}

/// Everything observable at the current instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Outputs {
    /// Simulated time, s.
    pub time_s: f64,
    /// DTE x, m.
    pub dte_m: f64,
    /// x', m/s.
    pub dte_velocity_m_s: f64,
    /// Mesh force k(t) beta(x) + c x', N.
    pub mesh_force_n: f64,
    /// Mesh stiffness k(t), N/m.
    pub mesh_stiffness_n_m: f64,
    /// Contact state.
    pub contact: Contact,
    /// Pinion vibration angle about rigid rotation, rad.
    pub theta1_rad: f64,
    /// Gear 2 vibration angle about rigid rotation, rad.
    pub theta2_rad: f64,
    /// Pinion vibration rate, rad/s.
    pub omega1_rad_s: f64,
    /// Gear 2 vibration rate, rad/s.
    pub omega2_rad_s: f64,
    /// Fractional mesh phase, mesh cycles.
    pub mesh_phase: f64,
}

/// Where sampled runs go: appended to `out` (cleared before each run unless `keep`) and
/// handed to `f` with their stiffness.
pub(crate) struct Sink<'a, F: FnMut(&[f64], f64) + ?Sized> {
    pub(crate) out: &'a mut Vec<f64>,
    pub(crate) keep: bool,
    pub(crate) f: &'a mut F,
}

impl<F: FnMut(&[f64], f64) + ?Sized> Sink<'_, F> {
    /// A run of `len` samples, all `first` and then rewritten by `fill`, at stiffness `k`.
    /// Sizing the run first keeps the sample states in registers through `fill`.
    #[inline(always)]
    pub(crate) fn emit(&mut self, len: usize, first: f64, k: f64, fill: impl FnOnce(&mut [f64])) {
        if !self.keep {
            self.out.clear();
        }
        let start = self.out.len();
        self.out.resize(start + len, first);
        fill(&mut self.out[start..]);
        (self.f)(&self.out[start..], k);
    }
}

/// A running gear-pair simulation.
#[derive(Debug, Clone)]
pub struct Simulation {
    core: Core,
    stepper: Stepper,
    /// Scratch for the samples of one piece.
    chunk: Vec<f64>,
}

/// What every solver reads and advances: the compiled model, the state, the inputs and the
/// quantities derived from them.
#[derive(Debug, Clone)]
pub(crate) struct Core {
    model: Arc<Model>,
    state: State,
    inputs: Inputs,
    /// Static transmitted force F under the current torques, N.
    force: f64,
    /// Acceleration of the rigid coordinate q under the current torques.
    rigid_acc: f64,
    /// Mesh frequency at the current speed, Hz.
    fm: f64,
    /// Stiffness segment of the last lookup (a hint for the next one).
    hint: usize,
    /// The mesh cycle `hint` was found for (tables over a tooth period): while the state stays
    /// in it, a hint that holds the phase needs no search.
    hint_cycles: i64,
}

/// The solver of a simulation, with its caches.
#[derive(Debug, Clone)]
enum Stepper {
    /// The paper's fixed-step RK5, with its affine-step cache.
    Rk5(rk5::Rk5),
    /// RK5 sub-steps cut at every stiffness switch and backlash crossing.
    Reference,
    /// The exact event-driven solver, with its closed-form pieces and settled orbit.
    Exact(Box<exact::Exact>),
}

/// A DTE beyond this magnitude, m, is taken as divergence: no gear pair deflects a metre.
pub const DIVERGENCE_LIMIT_M: f64 = 1.0;

pub use crate::schema::{MAX_SPEED_RAD_S, MAX_TORQUE_N_M};

/// `dt` as whole steps of `h` and a rest: a rest within 1e-9 steps of a whole step is that
/// step, one within 1e-9 steps of zero is nothing.
pub(crate) fn split_interval(dt: f64, h: f64) -> (u64, f64) {
    let mut whole = (dt / h).floor();
    let mut rest = dt - whole * h;
    if rest > h * (1.0 - 1e-9) {
        whole += 1.0;
        rest = 0.0;
    } else if rest < h * 1e-9 {
        rest = 0.0;
    }
    (whole as u64, rest)
}

/// Ok for a commanded input speed every simulation takes: finite, |speed| <=
/// [`MAX_SPEED_RAD_S`] rad/s (so that a caller setting several inputs can check them all
/// before it sets any).
pub fn check_speed(speed: f64) -> Result<(), SimError> {
    if speed.is_finite() && speed.abs() <= MAX_SPEED_RAD_S {
        Ok(())
    } else {
        Err(SimError::BadInput {
            name: "input_speed",
            value: speed,
            reason: format!("must be finite with magnitude at most {MAX_SPEED_RAD_S} rad/s"),
        })
    }
}

impl Simulation {
    /// A simulation of `cfg` at rest in static equilibrium under the configured torques, at
    /// zero speed, time 0 and mesh phase 0.
    pub fn new(cfg: &Config) -> Result<Simulation, ConfigError> {
        Ok(Self::from_model(Arc::new(Model::new(cfg)?)))
    }

    /// A simulation of an already compiled model (cheap: the model is shared).
    pub fn from_model(model: Arc<Model>) -> Simulation {
        let cfg = model.config();
        let inputs = Inputs {
            speed_rad_s: 0.0,
            input_torque_n_m: cfg.load.input_torque_n_m,
            load_torque_n_m: cfg.load_torque_n_m(),
        };
        let mut sim = Simulation {
            core: Core {
                state: State {
                    time_s: 0.0,
                    dte_m: 0.0,
                    dte_velocity_m_s: 0.0,
                    rigid_kg_m: 0.0,
                    rigid_rate_kg_m_s: 0.0,
                    mesh_phase: 0.0,
                    mesh_cycles: 0,
                },
                force: 0.0,
                rigid_acc: 0.0,
                fm: 0.0,
                hint: 0,
                hint_cycles: i64::MIN,
                inputs,
                model,
            },
            stepper: Stepper::Rk5(rk5::Rk5::new()),
            chunk: Vec::new(),
        };
        sim.stepper = Stepper::new(sim.core.model.config().solver.method);
        sim.apply_inputs();
        let c = &mut sim.core;
        let st = c.model.table_at(0.0);
        st.locate(0, 0.0, &mut c.hint);
        c.state.dte_m = c.model.static_dte_in(st, c.hint, c.force);
        sim
    }

    fn apply_inputs(&mut self) {
        let i = self.core.inputs;
        self.core.force = self
            .core
            .model
            .static_force(i.input_torque_n_m, i.load_torque_n_m);
        self.core.rigid_acc = self
            .core
            .model
            .rigid_acceleration(i.input_torque_n_m, i.load_torque_n_m);
        self.core.fm = self.core.model.mesh_frequency_hz(i.speed_rad_s);
    }

    /// The compiled model.
    pub fn model(&self) -> &Model {
        &self.core.model
    }

    /// A shared handle on the compiled model.
    pub fn model_arc(&self) -> Arc<Model> {
        Arc::clone(&self.core.model)
    }

    /// The current state.
    pub fn state(&self) -> &State {
        &self.core.state
    }

    /// Replaces the state (e.g. an FMU state restore); refuses non-finite values.
    pub fn set_state(&mut self, state: State) -> Result<(), SimError> {
        if !state.is_finite() || !(0.0..1.0).contains(&state.mesh_phase) {
            return Err(SimError::BadInput {
                name: "state",
                value: f64::NAN,
                reason: "state must be finite with mesh_phase in [0, 1)".into(),
            });
        }
        self.core.state = state;
        self.core.hint_cycles = i64::MIN;
        Ok(())
    }

    /// The current inputs.
    pub fn inputs(&self) -> &Inputs {
        &self.core.inputs
    }

    /// Sets the input speed, rad/s (finite, |speed| <= [`MAX_SPEED_RAD_S`]).
    pub fn set_speed_rad_s(&mut self, speed: f64) -> Result<(), SimError> {
        check_speed(speed)?;
        self.core.inputs.speed_rad_s = speed;
        self.apply_inputs();
        Ok(())
    }

    /// Sets input and load torque, N m (finite, magnitude at most [`MAX_TORQUE_N_M`]).
    pub fn set_torques(&mut self, input_n_m: f64, load_n_m: f64) -> Result<(), SimError> {
        for (name, v) in [("input_torque", input_n_m), ("load_torque", load_n_m)] {
            if !v.is_finite() || v.abs() > MAX_TORQUE_N_M {
                return Err(SimError::BadInput {
                    name,
                    value: v,
                    reason: format!("must be finite with magnitude at most {MAX_TORQUE_N_M:e} N m"),
                });
            }
        }
        self.core.inputs.input_torque_n_m = input_n_m;
        self.core.inputs.load_torque_n_m = load_n_m;
        self.apply_inputs();
        Ok(())
    }

    /// The solver step, s (also the sample interval of sweeps and traces).
    pub fn step_s(&self) -> f64 {
        self.core.step_s()
    }

    /// Mesh frequency at the current speed, Hz.
    pub fn mesh_frequency_hz(&self) -> f64 {
        self.core.fm
    }

    /// Stiffness at the current mesh phase, N/m.
    pub fn mesh_stiffness(&self) -> f64 {
        self.core.current_segment().k_n_m
    }

    /// Unloaded transmission error of the pairs in contact now (pitch deviations, runout),
    /// m: the mesh force acts on `dte - te` (0 with error-free teeth).
    pub fn transmission_error_m(&self) -> f64 {
        self.core.current_segment().te_m
    }

    /// The mesh stiffness and contact state now (of the pairs, each about its own error, with
    /// teeth that differ): what a sweep counts per sample.
    pub fn mesh_contact(&self) -> (f64, crate::model::Contact) {
        let (index, seg) = self.core.current();
        let st = self.core.table();
        (
            seg.k_n_m,
            self.core.model.contact_in(st, index, self.core.state.dte_m),
        )
    }

    /// Everything observable now.
    pub fn outputs(&self) -> Outputs {
        let s = &self.core.state;
        let m = &self.core.model;
        let (index, seg) = self.core.current();
        let k = seg.k_n_m;
        let (theta1, theta2) = m.thetas(s.dte_m, s.rigid_kg_m);
        let (omega1, omega2) = m.thetas(s.dte_velocity_m_s, s.rigid_rate_kg_m_s);
        Outputs {
            time_s: s.time_s,
            dte_m: s.dte_m,
            dte_velocity_m_s: s.dte_velocity_m_s,
            mesh_force_n: m.mesh_force_in(self.core.table(), index, s.dte_m, s.dte_velocity_m_s),
            mesh_stiffness_n_m: k,
            contact: m.contact_in(self.core.table(), index, s.dte_m),
            theta1_rad: theta1,
            theta2_rad: theta2,
            omega1_rad_s: omega1,
            omega2_rad_s: omega2,
            mesh_phase: s.mesh_phase,
        }
    }

    /// Advances by one solver step (one sample interval). Returns an error, leaving the
    /// diverged state in place for inspection, if the state became non-finite.
    #[inline]
    pub fn step(&mut self) -> Result<(), SimError> {
        let h = self.core.step_s();
        self.stepper.whole_step(&mut self.core, h)?;
        self.core.check()
    }

    /// Advances by `dt` seconds: whole solver steps, then one last partial step when `dt` is
    /// not a multiple of the step. `dt` must be finite, >= 0 and at most
    /// [`crate::schema::MAX_ADVANCE_STEPS`] steps long, so that one call does bounded work; a
    /// refused `dt` changes nothing.
    pub fn advance(&mut self, dt: f64) -> Result<(), SimError> {
        self.check_dt(dt)?;
        let h = self.core.step_s();
        if let Stepper::Exact(ex) = &mut self.stepper {
            ex.advance(&mut self.core, dt)?;
            return self.core.check_all();
        }
        let (whole, rest) = split_interval(dt, h);
        for _ in 0..whole {
            self.step()?;
        }
        if rest > 0.0 {
            self.stepper.partial_step(&mut self.core, rest)?;
            self.core.check_all()?;
        }
        Ok(())
    }

    /// `dt` as an interval one advance may take: finite, >= 0, at most
    /// [`crate::schema::MAX_ADVANCE_STEPS`] solver steps.
    fn check_dt(&self, dt: f64) -> Result<(), SimError> {
        if !dt.is_finite() || dt < 0.0 {
            return Err(SimError::BadInput {
                name: "dt",
                value: dt,
                reason: "must be finite and non-negative".into(),
            });
        }
        let h = self.core.step_s();
        if dt / h > crate::schema::MAX_ADVANCE_STEPS {
            return Err(SimError::BadInput {
                name: "dt",
                value: dt,
                reason: format!(
                    "{:.3e} solver steps of {h:e} s, more than one call may take ({:e}); \
                     advance in shorter intervals",
                    dt / h,
                    crate::schema::MAX_ADVANCE_STEPS
                ),
            });
        }
        Ok(())
    }

    /// Advances by `dt` (as [`Simulation::advance`]) but, with the exact solver, stops at the
    /// first contact loss or impact on the way (the end of a closed-form piece on a backlash
    /// boundary, located to round-off, the DTE there at +-b); returns the time advanced, `dt`
    /// when no such event came. The other solvers advance the whole `dt` (they locate no
    /// events between samples).
    pub fn advance_to_event(&mut self, dt: f64) -> Result<f64, SimError> {
        self.check_dt(dt)?;
        if let Stepper::Exact(ex) = &mut self.stepper {
            let t0 = self.core.state.time_s;
            let left = ex.advance_to_crossing(&mut self.core, dt)?;
            self.core.check_all()?;
            return Ok(if left > 0.0 {
                self.core.state.time_s - t0
            } else {
                dt
            });
        }
        self.advance(dt)?;
        Ok(dt)
    }

    /// Advances by `n` solver steps without looking at them (a discarded transient). The exact
    /// solver crosses the interval from event to event without sampling it and, once the motion
    /// has settled on a periodic orbit (see [`Simulation::set_steady_skip`]), jumps over whole
    /// periods of it.
    pub fn advance_steps(&mut self, n: u64) -> Result<(), SimError> {
        if let Stepper::Exact(ex) = &mut self.stepper {
            ex.advance_steps(&mut self.core, n)?;
            return self.core.check_all();
        }
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// Whether [`Simulation::advance_steps`] with the exact solver may skip whole periods of a
    /// settled periodic orbit (default: on). The skip begins once the state at the start of a
    /// mesh cycle repeats the one `p` cycles earlier (`p` up to 4) to 1e-14 of its size for
    /// `2 p` cycles running; the state it leaves is then the one event-by-event propagation
    /// gives, up to that round-off (more near a bifurcation, where the orbit attracts slowly:
    /// 1e-14 / (1 - |rho|) for a Floquet multiplier rho). The orbit's pieces are kept, and the
    /// samples that follow ([`Simulation::sample_steps`] and the like, from exactly the state
    /// the skip left) are evaluated on them without locating any event. Quasi-periodic and
    /// chaotic motion never repeats and is always propagated event by event; so is everything
    /// when this is off. The other solvers have nothing to skip.
    pub fn set_steady_skip(&mut self, on: bool) {
        if let Stepper::Exact(ex) = &mut self.stepper {
            ex.set_steady_skip(on);
        }
    }

    /// Takes `n` solver steps, calling `f(x, k)` with the DTE and the mesh stiffness after
    /// each (the averaging window of a sweep). Same results as `n` calls of [`Simulation::step`];
    /// the exact solver evaluates the samples inside each closed-form piece by the piece's
    /// one-step map instead of handling each step as an event.
    pub fn sample_steps(&mut self, n: u64, mut f: impl FnMut(f64, f64)) -> Result<(), SimError> {
        self.sample_chunks(n, |xs, k| {
            for &x in xs {
                f(x, k)
            }
        })
    }

    /// As [`Simulation::sample_steps`], handing the samples over in runs that share one mesh
    /// stiffness: `f(xs, k)` with consecutive DTE samples `xs` (oldest first) and their
    /// stiffness `k`. Runs are never empty; their lengths depend on the solver.
    pub fn sample_chunks(
        &mut self,
        n: u64,
        mut f: impl FnMut(&[f64], f64),
    ) -> Result<(), SimError> {
        let mut chunk = std::mem::take(&mut self.chunk);
        let res = self.sample_runs(
            n,
            &mut Sink {
                out: &mut chunk,
                keep: false,
                f: &mut f,
            },
        );
        self.chunk = chunk;
        res
    }

    /// As [`Simulation::sample_chunks`], appending the samples to `out` as well: each run `f`
    /// sees is the part of `out` just appended.
    pub fn sample_into(
        &mut self,
        n: u64,
        out: &mut Vec<f64>,
        mut f: impl FnMut(&[f64], f64),
    ) -> Result<(), SimError> {
        self.sample_runs(
            n,
            &mut Sink {
                out,
                keep: true,
                f: &mut f,
            },
        )
    }

    /// Samples into `sink`.
    fn sample_runs<F: FnMut(&[f64], f64)>(
        &mut self,
        n: u64,
        sink: &mut Sink<'_, F>,
    ) -> Result<(), SimError> {
        if let Stepper::Exact(ex) = &mut self.stepper {
            return ex.sample_runs(&mut self.core, n, sink);
        }
        for _ in 0..n {
            self.step()?;
            let c = &mut self.core;
            let mut hint = c.hint;
            let k = if c.model.per_tooth {
                c.table()
                    .locate(c.state.mesh_cycles, c.state.mesh_phase, &mut hint)
                    .k_n_m
            } else {
                c.model.stiffness().lookup(c.state.mesh_phase, &mut hint)
            };
            sink.emit(1, c.state.dte_m, k, |_| {});
        }
        Ok(())
    }

    /// RK5 step maps cached now (single-segment, staged and spring-region maps; 0 for the
    /// other solvers): a diagnostic of the cache's size.
    pub fn cached_step_maps(&self) -> usize {
        match &self.stepper {
            Stepper::Rk5(r) => r.maps_held(),
            _ => 0,
        }
    }

    /// Mesh cycles skipped so far by the exact solver's steady-state skip (a diagnostic).
    pub fn skipped_cycles(&self) -> u64 {
        match &self.stepper {
            Stepper::Exact(ex) => ex.skipped_cycles(),
            _ => 0,
        }
    }
}

impl Core {
    /// The solver step, s.
    #[inline]
    pub(crate) fn step_s(&self) -> f64 {
        self.model.config().solver.step_s
    }

    pub(crate) fn diverged(&self) -> SimError {
        SimError::Diverged {
            time_s: self.state.time_s,
            speed_rpm: rad_s_to_rpm(self.inputs.speed_rad_s),
        }
    }

    /// Ok while the DTE is finite and below [`DIVERGENCE_LIMIT_M`] and its rate finite.
    #[inline]
    fn check(&self) -> Result<(), SimError> {
        if self.state.dte_m.abs() < DIVERGENCE_LIMIT_M && self.state.dte_velocity_m_s.is_finite() {
            Ok(())
        } else {
            Err(self.diverged())
        }
    }

    /// Ok while the whole state is finite and the DTE below [`DIVERGENCE_LIMIT_M`].
    fn check_all(&self) -> Result<(), SimError> {
        if self.state.is_finite() && self.state.dte_m.abs() < DIVERGENCE_LIMIT_M {
            Ok(())
        } else {
            Err(self.diverged())
        }
    }

    #[inline(always)]
    pub(crate) fn finish_substep(&mut self, y: [f64; 2], h: f64, mut phase: f64) {
        let s = &mut self.state;
        s.dte_m = y[0];
        s.dte_velocity_m_s = y[1];
        s.rigid_kg_m += h * (s.rigid_rate_kg_m_s + 0.5 * h * self.rigid_acc);
        s.rigid_rate_kg_m_s += h * self.rigid_acc;
        if !(0.0..1.0).contains(&phase) {
            let whole = phase.floor();
            phase -= whole;
            s.mesh_cycles += whole as i64;
            if phase >= 1.0 {
                phase = 0.0;
                s.mesh_cycles += 1;
            }
        }
        s.mesh_phase = phase;
        s.time_s += h;
    }
}

impl Core {
    /// The stiffness segment of the current mesh phase.
    pub(crate) fn current_segment(&self) -> crate::stiffness::Segment {
        self.current().1
    }

    /// The index of the stiffness segment of the current mesh phase, and the segment.
    pub(crate) fn current(&self) -> (usize, crate::stiffness::Segment) {
        let mut hint = self.hint;
        let seg = *self
            .table()
            .locate(self.state.mesh_cycles, self.state.mesh_phase, &mut hint);
        (hint, seg)
    }

    /// The mesh table in force now ([`Model::table_at`]).
    #[inline(always)]
    pub(crate) fn table(&self) -> &crate::stiffness::MeshStiffness {
        self.model.table_at(self.state.time_s)
    }
}

impl Stepper {
    /// The stepper of `method`, with empty caches.
    fn new(method: Method) -> Stepper {
        match method {
            Method::Rk5 => Stepper::Rk5(rk5::Rk5::new()),
            Method::Reference => Stepper::Reference,
            Method::Exact => Stepper::Exact(Box::default()),
        }
    }

    /// One whole solver step of length `h` (no divergence check).
    #[inline(always)]
    fn whole_step(&mut self, core: &mut Core, h: f64) -> Result<(), SimError> {
        match self {
            Stepper::Rk5(r) => {
                if !r.affine_step(core, h) {
                    core.rk5_substep(h)
                }
            }
            Stepper::Reference => core.advance_reference(h),
            Stepper::Exact(ex) => ex.advance(core, h)?,
        }
        Ok(())
    }

    /// The last, partial step of an interval, `rest < h` (no divergence check).
    fn partial_step(&mut self, core: &mut Core, rest: f64) -> Result<(), SimError> {
        match self {
            Stepper::Rk5(_) => core.rk5_substep(rest),
            Stepper::Reference => core.advance_reference(rest),
            Stepper::Exact(ex) => ex.advance(core, rest)?,
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
