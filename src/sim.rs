//! The time-stepping simulation object shared by sweeps, traces, the FMU and the ROS node.
//!
//! A [`Simulation`] owns its whole state as plain data ([`State`]), takes inputs (speed and
//! torques) that hold until changed, and advances by any interval. The mesh phase integrates
//! the input speed, so a speed change never makes the stiffness jump in phase.

use serde::{Deserialize, Serialize};
use std::sync::Arc;

use crate::error::{ConfigError, SimError};
use crate::exact::{Affine, CycleWatch, Piece, Side, MAX_STEADY_PERIOD};
use crate::model::{Contact, Model};
use crate::params::{rad_s_to_rpm, Config, Method};
use crate::rk5::{dp5_step, System};
use crate::stiffness::MeshStiffness;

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

/// The right-hand side of the DTE equation over one step, for the RK5 stepper. The model's
/// constants are copied in so the hot loop reads them from registers.
struct DteRhs<'a> {
    stiffness: &'a MeshStiffness,
    b: f64,
    c_contact: f64,
    c_separated: f64,
    inv_me: f64,
    force: f64,
    phase0: f64,
    fm: f64,
    hint: &'a mut usize,
}

impl System<2> for DteRhs<'_> {
    #[inline(always)]
    fn rhs(&mut self, tau: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        let mut p = self.phase0 + self.fm * tau;
        if !(0.0..1.0).contains(&p) {
            p -= p.floor();
        }
        let k = self.stiffness.lookup(p, self.hint);
        let (x, v) = (y[0], y[1]);
        let (beta, c) = if x > self.b {
            (x - self.b, self.c_contact)
        } else if x < -self.b {
            (x + self.b, self.c_contact)
        } else {
            (0.0, self.c_separated)
        };
        dy[0] = v;
        dy[1] = (self.force - k * beta - c * v) * self.inv_me;
    }
}

/// One RK5 step of length `h` taken entirely inside one stiffness segment and one contact
/// region, where the right-hand side is affine: `y1 = M y0 + g`. The RK5 step of an affine
/// system is itself affine, and so are its stage states; the x components of stages 2..6 are
/// kept to check that every stage really stays in the region the map assumes.
#[derive(Debug, Clone, Copy, PartialEq)]
struct AffineStep {
    m: [[f64; 2]; 2],
    g: [f64; 2],
    stage_x: [[f64; 3]; 5],
}

/// The affine right-hand side of one (stiffness, region) cell, recording the stage states.
struct AffineRhs {
    k: f64,
    c: f64,
    inv_me: f64,
    offset: f64,
    force: f64,
    stages: [f64; 6],
    calls: usize,
}

impl System<2> for AffineRhs {
    fn rhs(&mut self, _tau: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        if self.calls < 6 {
            self.stages[self.calls] = y[0];
        }
        self.calls += 1;
        dy[0] = y[1];
        dy[1] = (self.force - self.k * (y[0] + self.offset) - self.c * y[1]) * self.inv_me;
    }
}

impl AffineStep {
    /// The RK5 step map of `m_e x'' + c x' + k (x + offset) = F` over `h`.
    fn new(k: f64, c: f64, inv_me: f64, offset: f64, force: f64, h: f64) -> AffineStep {
        let run = |y0: [f64; 2], offset: f64, force: f64| {
            let mut sys = AffineRhs {
                k,
                c,
                inv_me,
                offset,
                force,
                stages: [0.0; 6],
                calls: 0,
            };
            let mut y = y0;
            dp5_step(&mut sys, &mut y, h);
            (y, sys.stages)
        };
        // Linear part from the homogeneous system on unit vectors, offset from the zero state.
        let (c1, s1) = run([1.0, 0.0], 0.0, 0.0);
        let (c2, s2) = run([0.0, 1.0], 0.0, 0.0);
        let (g, s0) = run([0.0, 0.0], offset, force);
        let mut stage_x = [[0.0; 3]; 5];
        for j in 0..5 {
            stage_x[j] = [s1[j + 1], s2[j + 1], s0[j + 1]];
        }
        AffineStep {
            m: [[c1[0], c2[0]], [c1[1], c2[1]]],
            g,
            stage_x,
        }
    }
}

/// Affine step maps per (stiffness segment, contact region), valid for one step length and
/// one static force.
#[derive(Debug, Clone, PartialEq)]
struct StepCache {
    h: f64,
    force: f64,
    maps: Vec<Option<AffineStep>>,
}

/// Closed-form pieces and propagators of the exact solver for one speed and one force: per
/// stiffness segment, the dynamics on each side and the contact propagators over the whole
/// segment and over one sample step.
#[derive(Debug, Clone, PartialEq)]
struct ExactCache {
    fm: f64,
    force: f64,
    h: f64,
    /// [back, flight, drive] per segment.
    pieces: Vec<[Piece; 3]>,
    /// Duration of each segment at this speed, s.
    durations: Vec<f64>,
    /// Contact propagators over the whole segment: [back, drive] each.
    full: Vec<[[[f64; 2]; 2]; 2]>,
    /// Maps over h and over `SAMPLE_CHAINS` h: [back, flight, drive] per segment.
    h_maps: Vec<[[Affine; 2]; 3]>,
    zeros: Vec<f64>,
}

/// One closed-form piece of a settled periodic orbit.
#[derive(Debug, Clone, Copy, PartialEq)]
struct OrbitPiece {
    j: usize,
    side: Side,
    /// Duration, s.
    dur: f64,
    /// State (x, x') at the start.
    y0: (f64, f64),
    /// Fractional mesh phase at the start.
    phase0: f64,
    /// Whether the piece begins a mesh cycle.
    cycle_start: bool,
}

/// A periodic orbit the exact solver has settled on (at one speed and force), with the
/// simulation's position on it. It is used only while the simulation's state is exactly the
/// one it left there, so any change of state or inputs retires it.
#[derive(Debug, Clone, PartialEq)]
struct SteadyOrbit {
    fm: f64,
    force: f64,
    /// The pieces of `cycles` mesh cycles, from the start of a cycle.
    pieces: Vec<OrbitPiece>,
    cycles: usize,
    /// Sum of the pieces' durations, s.
    duration: f64,
    /// Per piece, the first samples of successive visits (filled when first sampled).
    chains: Vec<FirstSamples>,
    /// The position: the piece and the time into it, and the state there.
    piece: usize,
    into: f64,
    at: State,
}

/// The first sample of one orbit piece on successive visits. Samples are h apart and the orbit
/// lasts P, so from one visit to the next the first sample moves by delta = Q h - P or by
/// delta + h (Q = floor(P / h)) relative to the piece's start: the piece's own propagator over
/// that shift carries the last first sample to the next one, instead of a propagation from the
/// piece's start (exponentials and sines). Every [`REANCHOR`] visits, and whenever the shift
/// is neither, it is propagated from the start again, so round-off cannot build up.
#[derive(Debug, Clone, PartialEq)]
struct FirstSamples {
    delta: f64,
    maps: [Affine; 2],
    last: Option<(f64, (f64, f64))>,
    uses: u32,
}

/// Visits a chain of [`FirstSamples`] serves before it starts again from the piece's start.
const REANCHOR: u32 = 32;

impl FirstSamples {
    fn new(piece: &Piece, period: f64, h: f64) -> FirstSamples {
        let delta = (period / h).floor() * h - period;
        FirstSamples {
            delta,
            maps: [piece.affine(delta), piece.affine(delta + h)],
            last: None,
            uses: 0,
        }
    }

    /// The state `tau` into the piece that starts at `y0`.
    #[inline]
    fn first_sample(&mut self, piece: &Piece, y0: (f64, f64), tau: f64, h: f64) -> (f64, f64) {
        let tol = 1e-6 * h;
        let chained = match self.last {
            Some((t_last, y)) if self.uses < REANCHOR => {
                let d = tau - t_last;
                if (d - self.delta).abs() <= tol {
                    Some(self.maps[0].apply(y.0, y.1))
                } else if (d - self.delta - h).abs() <= tol {
                    Some(self.maps[1].apply(y.0, y.1))
                } else {
                    None
                }
            }
            _ => None,
        };
        let y = match chained {
            Some(y) => {
                self.uses += 1;
                y
            }
            None => {
                self.uses = 0;
                piece.propagate(y0.0, y0.1, tau)
            }
        };
        self.last = Some((tau, y));
        y
    }
}

impl SteadyOrbit {
    fn from_cycles<'a>(
        cycles: impl Iterator<Item = &'a Vec<OrbitPiece>>,
        period: usize,
        fm: f64,
        force: f64,
    ) -> SteadyOrbit {
        let pieces: Vec<OrbitPiece> = cycles.flatten().copied().collect();
        SteadyOrbit {
            fm,
            force,
            duration: pieces.iter().map(|p| p.dur).sum(),
            pieces,
            cycles: period,
            chains: Vec::new(),
            piece: 0,
            into: 0.0,
            at: State {
                time_s: f64::NAN,
                dte_m: f64::NAN,
                dte_velocity_m_s: f64::NAN,
                rigid_kg_m: f64::NAN,
                rigid_rate_kg_m_s: f64::NAN,
                mesh_phase: f64::NAN,
                mesh_cycles: 0,
            },
        }
    }

    fn holds_at(&self, state: &State, fm: f64, force: f64) -> bool {
        self.fm == fm && self.force == force && self.at == *state
    }
}

/// How a closed-form piece of the exact solver ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PieceEnd {
    /// At a stiffness switch.
    Switch,
    /// At a backlash boundary crossing.
    Crossing,
    /// At the end of the requested interval.
    Limit,
}

/// One closed-form piece: segment, side, duration, end state (snapped to the side it enters)
/// and unwrapped end phase.
#[derive(Debug, Clone, Copy)]
struct PieceStep {
    j: usize,
    side: Side,
    t: f64,
    end: [f64; 2],
    phase_end: f64,
    how: PieceEnd,
}

fn side_index(s: Side) -> usize {
    match s {
        Side::Back => 0,
        Side::Flight => 1,
        Side::Drive => 2,
    }
}

/// Fills `out` with the DTE of successive samples one step apart, the first at `y0`, by the
/// one-step map `maps[0]` and the `SAMPLE_CHAINS`-step map `maps[1]`: after the first few
/// samples, the samples go forward in independent chains, so the loop is not bound by the
/// latency of one map per sample.
#[inline(always)]
fn fill_samples(out: &mut [f64], y0: (f64, f64), maps: &[Affine; 2]) {
    let len = out.len();
    let mut chains = [y0; SAMPLE_CHAINS];
    for i in 1..len.min(SAMPLE_CHAINS) {
        chains[i] = maps[0].apply(chains[i - 1].0, chains[i - 1].1);
        out[i] = chains[i].0;
    }
    let mut i = SAMPLE_CHAINS;
    while i + SAMPLE_CHAINS <= len {
        for (l, y) in chains.iter_mut().enumerate() {
            *y = maps[1].apply(y.0, y.1);
            out[i + l] = y.0;
        }
        i += SAMPLE_CHAINS;
    }
    for (l, y) in chains.iter_mut().take(len.saturating_sub(i)).enumerate() {
        *y = maps[1].apply(y.0, y.1);
        out[i + l] = y.0;
    }
}

/// Where sampled runs go: appended to `out` (cleared before each run unless `keep`) and
/// handed to `f` with their stiffness.
struct Sink<'a, F: FnMut(&[f64], f64) + ?Sized> {
    out: &'a mut Vec<f64>,
    keep: bool,
    f: &'a mut F,
}

impl<F: FnMut(&[f64], f64) + ?Sized> Sink<'_, F> {
    /// A run of `len` samples, all `first` and then rewritten by `fill`, at stiffness `k`.
    /// Sizing the run first keeps the sample states in registers through `fill`.
    #[inline(always)]
    fn emit(&mut self, len: usize, first: f64, k: f64, fill: impl FnOnce(&mut [f64])) {
        if !self.keep {
            self.out.clear();
        }
        let start = self.out.len();
        self.out.resize(start + len, first);
        fill(&mut self.out[start..]);
        (self.f)(&self.out[start..], k);
    }
}

/// The time of sample `k`, `k h` (through a signed conversion, which is one instruction;
/// sample counts stay far below 2^63).
#[inline(always)]
fn sample_time(k: u64, h: f64) -> f64 {
    k as i64 as f64 * h
}

/// A sample within this fraction of a step of a piece's end is taken as falling on the event
/// and belongs to the next piece: a sample on a stiffness switch has the stiffness that starts
/// there (as a step that lands on the switch phase does), whatever the round-off in the two
/// times. That matters where the sample grid meets the switches exactly, every cycle.
const AT_EVENT: f64 = 1e-6;

/// The samples k, k + 1, .. (up to `last`) whose times lie before `stop`: the end of that run
/// (exclusive), or `None` if sample k itself is not before `stop`.
#[inline(always)]
fn samples_before(k: u64, last: u64, stop: f64, h: f64) -> Option<u64> {
    let s = sample_time(k, h);
    if k > last || s >= stop {
        return None;
    }
    let fit = ((stop - s) / h).ceil().max(1.0);
    let mut k_end = (k + fit as i64 as u64).min(last + 1);
    // Round-off in the count: the last sample must lie before `stop`.
    while k_end > k + 1 && sample_time(k_end - 1, h) >= stop {
        k_end -= 1;
    }
    Some(k_end)
}

/// Independent sample chains of [`fill_samples`].
const SAMPLE_CHAINS: usize = 4;

/// Most events one call to the exact solver handles before it reports divergence.
const MAX_EVENTS: u64 = 100_000_000;

/// A running gear-pair simulation.
#[derive(Debug, Clone)]
pub struct Simulation {
    model: Arc<Model>,
    state: State,
    inputs: Inputs,
    force: f64,
    rigid_acc: f64,
    fm: f64,
    hint: usize,
    cache: StepCache,
    exact: Option<Box<ExactCache>>,
    steady_skip: bool,
    skipped_cycles: u64,
    /// Scratch for the samples of one piece.
    chunk: Vec<f64>,
    /// The periodic orbit the exact solver last settled on.
    steady: Option<Box<SteadyOrbit>>,
}

/// A DTE beyond this magnitude, m, is taken as divergence: no gear pair deflects a metre.
pub const DIVERGENCE_LIMIT_M: f64 = 1.0;

pub use crate::schema::{MAX_SPEED_RAD_S, MAX_TORQUE_N_M};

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
            cache: StepCache {
                h: f64::NAN,
                force: f64::NAN,
                maps: Vec::new(),
            },
            exact: None,
            steady_skip: true,
            skipped_cycles: 0,
            chunk: Vec::new(),
            steady: None,
            inputs,
            model,
        };
        sim.apply_inputs();
        sim.state.dte_m = sim
            .model
            .static_dte(sim.force, sim.model.stiffness().at(0.0));
        sim
    }

    fn apply_inputs(&mut self) {
        let i = self.inputs;
        self.force = self
            .model
            .static_force(i.input_torque_n_m, i.load_torque_n_m);
        self.rigid_acc = self
            .model
            .rigid_acceleration(i.input_torque_n_m, i.load_torque_n_m);
        self.fm = self.model.mesh_frequency_hz(i.speed_rad_s);
    }

    /// The compiled model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// A shared handle on the compiled model.
    pub fn model_arc(&self) -> Arc<Model> {
        Arc::clone(&self.model)
    }

    /// The current state.
    pub fn state(&self) -> &State {
        &self.state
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
        self.state = state;
        Ok(())
    }

    /// The current inputs.
    pub fn inputs(&self) -> &Inputs {
        &self.inputs
    }

    /// Sets the input speed, rad/s (finite, |speed| <= [`MAX_SPEED_RAD_S`]).
    pub fn set_speed_rad_s(&mut self, speed: f64) -> Result<(), SimError> {
        if !speed.is_finite() || speed.abs() > MAX_SPEED_RAD_S {
            return Err(SimError::BadInput {
                name: "input_speed",
                value: speed,
                reason: format!("must be finite with magnitude at most {MAX_SPEED_RAD_S} rad/s"),
            });
        }
        self.inputs.speed_rad_s = speed;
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
        self.inputs.input_torque_n_m = input_n_m;
        self.inputs.load_torque_n_m = load_n_m;
        self.apply_inputs();
        Ok(())
    }

    /// The solver step, s (also the sample interval of sweeps and traces).
    pub fn step_s(&self) -> f64 {
        self.model.config().solver.step_s
    }

    /// Mesh frequency at the current speed, Hz.
    pub fn mesh_frequency_hz(&self) -> f64 {
        self.fm
    }

    /// Stiffness at the current mesh phase, N/m.
    pub fn mesh_stiffness(&self) -> f64 {
        self.model.stiffness().at(self.state.mesh_phase)
    }

    /// Everything observable now.
    pub fn outputs(&self) -> Outputs {
        let s = &self.state;
        let m = &self.model;
        let k = self.mesh_stiffness();
        let (theta1, theta2) = m.thetas(s.dte_m, s.rigid_kg_m);
        let (omega1, omega2) = m.thetas(s.dte_velocity_m_s, s.rigid_rate_kg_m_s);
        Outputs {
            time_s: s.time_s,
            dte_m: s.dte_m,
            dte_velocity_m_s: s.dte_velocity_m_s,
            mesh_force_n: m.mesh_force(k, s.dte_m, s.dte_velocity_m_s),
            mesh_stiffness_n_m: k,
            contact: m.contact(s.dte_m),
            theta1_rad: theta1,
            theta2_rad: theta2,
            omega1_rad_s: omega1,
            omega2_rad_s: omega2,
            mesh_phase: s.mesh_phase,
        }
    }

    fn diverged(&self) -> SimError {
        SimError::Diverged {
            time_s: self.state.time_s,
            speed_rpm: rad_s_to_rpm(self.inputs.speed_rad_s),
        }
    }

    /// The RK5 step of length `h` by its affine map, when the whole step lies in one stiffness
    /// segment and every stage in one contact region (the common case: no discontinuity
    /// inside the step). Returns false, changing nothing, when it does not apply.
    #[inline(always)]
    fn affine_step(&mut self, h: f64) -> bool {
        let phase0 = self.state.mesh_phase;
        let phase1 = phase0 + self.fm * h;
        let st = self.model.stiffness();
        st.lookup(phase0, &mut self.hint);
        let seg = st.segments()[self.hint];
        if !(phase1 >= seg.start && phase1 < seg.end) {
            return false;
        }
        if self.cache.h != h || self.cache.force != self.force {
            self.cache = StepCache {
                h,
                force: self.force,
                maps: vec![None; 3 * st.segments().len()],
            };
        }
        let (x, v) = (self.state.dte_m, self.state.dte_velocity_m_s);
        let b = self.model.b;
        let r = (x > b) as usize + (x >= -b) as usize; // 0 back, 1 separated, 2 drive
        let idx = 3 * self.hint + r;
        let map = match self.cache.maps[idx] {
            Some(m) => m,
            None => {
                let m = &*self.model;
                let (k, c, offset) = match r {
                    2 => (seg.k_n_m, m.c, -b),
                    0 => (seg.k_n_m, m.c, b),
                    _ => (0.0, if m.damp_separated { m.c } else { 0.0 }, 0.0),
                };
                let map = AffineStep::new(k, c, m.inv_me, offset, self.force, h);
                self.cache.maps[idx] = Some(map);
                map
            }
        };
        let mut inside = true;
        for sx in &map.stage_x {
            let xs = sx[0] * x + sx[1] * v + sx[2];
            inside &= match r {
                2 => xs > b,
                0 => xs < -b,
                _ => xs.abs() <= b,
            };
        }
        if !inside {
            return false;
        }
        let y = [
            map.m[0][0] * x + map.m[0][1] * v + map.g[0],
            map.m[1][0] * x + map.m[1][1] * v + map.g[1],
        ];
        self.finish_substep(y, h, phase1);
        true
    }

    /// One RK5 step of length `h` (no checks).
    #[inline(always)]
    fn rk5_substep(&mut self, h: f64) {
        self.rk5_substep_to(h, self.state.mesh_phase + self.fm * h);
    }

    /// One RK5 step of length `h` whose mesh phase ends at `phase_end` (unwrapped).
    #[inline(always)]
    fn rk5_substep_to(&mut self, h: f64, phase_end: f64) {
        let mut y = [self.state.dte_m, self.state.dte_velocity_m_s];
        let m = &*self.model;
        let mut rhs = DteRhs {
            stiffness: m.stiffness(),
            b: m.b,
            c_contact: m.c,
            c_separated: if m.damp_separated { m.c } else { 0.0 },
            inv_me: m.inv_me,
            force: self.force,
            phase0: self.state.mesh_phase,
            fm: self.fm,
            hint: &mut self.hint,
        };
        dp5_step(&mut rhs, &mut y, h);
        self.finish_substep(y, h, phase_end);
    }

    #[inline(always)]
    fn finish_substep(&mut self, y: [f64; 2], h: f64, mut phase: f64) {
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

    /// Advances by one solver step (one sample interval). Returns an error, leaving the
    /// diverged state in place for inspection, if the state became non-finite.
    #[inline]
    pub fn step(&mut self) -> Result<(), SimError> {
        let h = self.step_s();
        match self.model.config().solver.method {
            Method::Rk5 => {
                if !self.affine_step(h) {
                    self.rk5_substep(h)
                }
            }
            Method::Reference => self.advance_reference(h),
            Method::Exact => self.advance_exact(h)?,
        }
        if self.state.dte_m.abs() < DIVERGENCE_LIMIT_M && self.state.dte_velocity_m_s.is_finite() {
            Ok(())
        } else {
            Err(self.diverged())
        }
    }

    /// Advances by `dt` seconds: whole solver steps, then one last partial step when `dt` is
    /// not a multiple of the step. `dt` must be finite and >= 0.
    pub fn advance(&mut self, dt: f64) -> Result<(), SimError> {
        if !dt.is_finite() || dt < 0.0 {
            return Err(SimError::BadInput {
                name: "dt",
                value: dt,
                reason: "must be finite and non-negative".into(),
            });
        }
        if self.model.config().solver.method == Method::Exact {
            self.advance_exact(dt)?;
            return if self.state.is_finite() && self.state.dte_m.abs() < DIVERGENCE_LIMIT_M {
                Ok(())
            } else {
                Err(self.diverged())
            };
        }
        let h = self.step_s();
        let ratio = dt / h;
        let mut whole = ratio.floor();
        let mut rest = dt - whole * h;
        // A remainder within round-off of a whole step is that step; one within round-off of
        // zero is nothing.
        if rest > h * (1.0 - 1e-9) {
            whole += 1.0;
            rest = 0.0;
        } else if rest < h * 1e-9 {
            rest = 0.0;
        }
        for _ in 0..whole as u64 {
            self.step()?;
        }
        if rest > 0.0 {
            match self.model.config().solver.method {
                Method::Rk5 => self.rk5_substep(rest),
                Method::Reference => self.advance_reference(rest),
                Method::Exact => self.advance_exact(rest)?,
            }
            if !self.state.is_finite() || self.state.dte_m.abs() >= DIVERGENCE_LIMIT_M {
                return Err(self.diverged());
            }
        }
        Ok(())
    }

    /// Reference integration over `dt`: RK5 sub-steps of `step / reference_substeps`, cut at
    /// every stiffness switch and at every crossing of a backlash boundary x = +-b, so that
    /// each sub-step sees a smooth right-hand side.
    fn advance_reference(&mut self, dt: f64) {
        let n_sub = self.model.config().solver.reference_substeps;
        let h_max = self.step_s() / f64::from(n_sub);
        let b = self.model.half_backlash_m();
        let region = |x: f64| (x > b) as i8 - (x < -b) as i8;
        let mut remaining = dt;
        while remaining > h_max * 1e-12 && self.state.dte_m.is_finite() {
            let mut h = remaining.min(h_max);
            // Cut at the end of the current stiffness segment (in the direction of travel),
            // landing exactly on the switch phase.
            let seg = self.current_segment();
            let mut phase_end = self.state.mesh_phase + self.fm * h;
            if self.fm > 0.0 && (seg.end - self.state.mesh_phase) / self.fm <= h {
                h = (seg.end - self.state.mesh_phase) / self.fm;
                phase_end = seg.end;
            } else if self.fm < 0.0 && (self.state.mesh_phase - seg.start) / -self.fm <= h {
                h = (self.state.mesh_phase - seg.start) / -self.fm;
                phase_end = seg.start - 1e-15;
            }
            let r0 = region(self.state.dte_m);
            let start = (self.state, self.hint);
            self.rk5_substep_to(h, phase_end);
            if region(self.state.dte_m) != r0 {
                // Bisect for the step that ends on the boundary: lo stays in r0, hi leaves it.
                let (mut lo, mut hi) = (0.0, h);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    (self.state, self.hint) = start;
                    self.rk5_substep(mid);
                    if region(self.state.dte_m) == r0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                (self.state, self.hint) = start;
                self.rk5_substep(hi);
                h = hi;
            }
            remaining -= h;
        }
    }

    /// Advances by `n` solver steps without looking at them (a discarded transient). The exact
    /// solver crosses the interval from event to event without sampling it and, once the motion
    /// has settled on a periodic orbit (see [`Simulation::set_steady_skip`]), jumps over whole
    /// periods of it.
    pub fn advance_steps(&mut self, n: u64) -> Result<(), SimError> {
        if self.model.config().solver.method == Method::Exact {
            let dt = n as f64 * self.step_s();
            let mut cache = self.exact_cache();
            let res = self.advance_exact_skipping(&mut cache, dt);
            self.exact = Some(cache);
            res?;
            if self.state.is_finite() && self.state.dte_m.abs() < DIVERGENCE_LIMIT_M {
                Ok(())
            } else {
                Err(self.diverged())
            }
        } else {
            for _ in 0..n {
                self.step()?;
            }
            Ok(())
        }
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
    /// when this is off.
    pub fn set_steady_skip(&mut self, on: bool) {
        self.steady_skip = on;
        if !on {
            self.steady = None;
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
        if self.model.config().solver.method != Method::Exact {
            for _ in 0..n {
                self.step()?;
                let mut hint = self.hint;
                let k = self
                    .model
                    .stiffness()
                    .lookup(self.state.mesh_phase, &mut hint);
                sink.emit(1, self.state.dte_m, k, |_| {});
            }
            return Ok(());
        }
        let mut cache = self.exact_cache();
        if let Some(mut orbit) = self.steady.take() {
            if n > 0 && self.steady_skip && orbit.holds_at(&self.state, self.fm, self.force) {
                self.replay(&cache, &mut orbit, n as f64 * cache.h, n, sink);
                self.steady = Some(orbit);
                self.exact = Some(cache);
                return Ok(());
            }
        }
        let res = self.sample_exact(&mut cache, n, sink);
        self.exact = Some(cache);
        res
    }

    /// The exact solver's sampling: samples at k h (k = 1..=n) from the current instant, each
    /// evaluated on the closed-form piece that contains it (the first of a piece from the
    /// piece's start, the others by the piece's one-step maps), into `sink` a piece at a time.
    fn sample_exact<F: FnMut(&[f64], f64)>(
        &mut self,
        cache: &mut ExactCache,
        n: u64,
        sink: &mut Sink<'_, F>,
    ) -> Result<(), SimError> {
        let h = cache.h;
        let model = Arc::clone(&self.model);
        let segs = model.stiffness().segments();
        let t_last = n as f64 * h;
        // Index of the next sample and the offset of the current state from the window start.
        let (mut k, mut t) = (1u64, 0.0);
        let mut events = 0u64;
        while k <= n {
            events += 1;
            if events > MAX_EVENTS {
                return Err(self.diverged());
            }
            let limit = t_last - t;
            if limit.is_nan() || limit <= 0.0 {
                // The window ends here to round-off: the remaining samples are this state.
                let x = self.state.dte_m;
                let kk = self.sample_stiffness(h);
                sink.emit((n + 1 - k) as usize, x, kk, |_| {});
                break;
            }
            let (x0, v0) = (self.state.dte_m, self.state.dte_velocity_m_s);
            let p = self.exact_piece(cache, limit);
            let stiffness = segs[p.j].k_n_m;
            let t_end = t + p.t;
            // The window's last sample is the end state of a piece that the window ends.
            let last_inside = if p.how == PieceEnd::Limit { n - 1 } else { n };
            let s = sample_time(k, h);
            let stop = if p.how == PieceEnd::Limit {
                t_end
            } else {
                t_end - AT_EVENT * h
            };
            if let Some(k_end) = samples_before(k, last_inside, stop, h) {
                let side = side_index(p.side);
                let (x, v) = cache.pieces[p.j][side].propagate(x0, v0, s - t);
                let maps = &cache.h_maps[p.j][side];
                sink.emit((k_end - k) as usize, x, stiffness, |xs| {
                    fill_samples(xs, (x, v), maps)
                });
                k = k_end;
            }
            self.finish_substep(p.end, p.t, p.phase_end);
            t = t_end;
            let (x, v) = (self.state.dte_m, self.state.dte_velocity_m_s);
            if !(x.abs() < DIVERGENCE_LIMIT_M && v.is_finite()) {
                return Err(self.diverged());
            }
            if p.how == PieceEnd::Limit {
                let kk = self.sample_stiffness(h);
                sink.emit(1, x, kk, |_| {});
                k = n + 1;
            }
        }
        Ok(())
    }

    fn exact_cache(&mut self) -> Box<ExactCache> {
        let h = self.step_s();
        if let Some(c) = self.exact.take() {
            if c.fm == self.fm && c.force == self.force && c.h == h {
                return c;
            }
        }
        let m = &*self.model;
        let segs = m.stiffness().segments();
        let c_sep = if m.damp_separated { m.c } else { 0.0 };
        let mut cache = ExactCache {
            fm: self.fm,
            force: self.force,
            h,
            pieces: Vec::with_capacity(segs.len()),
            durations: Vec::with_capacity(segs.len()),
            full: Vec::with_capacity(segs.len()),
            h_maps: Vec::with_capacity(segs.len()),
            zeros: Vec::new(),
        };
        for seg in segs {
            let p = [
                Piece::new(Side::Back, seg.k_n_m, m.c, m.inv_me, self.force, m.b),
                Piece::new(Side::Flight, 0.0, c_sep, m.inv_me, self.force, m.b),
                Piece::new(Side::Drive, seg.k_n_m, m.c, m.inv_me, self.force, m.b),
            ];
            let dur = if self.fm != 0.0 {
                (seg.end - seg.start) / self.fm.abs()
            } else {
                f64::INFINITY
            };
            let full = |p: &Piece| {
                if dur.is_finite() {
                    p.contact_matrix(dur)
                } else {
                    [[0.0; 2]; 2]
                }
            };
            cache.full.push([full(&p[0]), full(&p[2])]);
            cache
                .h_maps
                .push(p.map(|p| [p.affine(h), p.affine(SAMPLE_CHAINS as f64 * h)]));
            cache.durations.push(dur);
            cache.pieces.push(p);
        }
        Box::new(cache)
    }

    /// Exact propagation over `dt`: closed-form pieces from event to event.
    fn advance_exact(&mut self, dt: f64) -> Result<(), SimError> {
        let mut cache = self.exact_cache();
        let res = self.advance_exact_with(&mut cache, dt, false, None);
        self.exact = Some(cache);
        res.map(|_| ())
    }

    /// As [`Simulation::advance_exact`], skipping whole periods of a settled periodic orbit
    /// (when enabled and the speed is positive). Once settled, the orbit's pieces are kept, so
    /// that the rest of the interval and the samples that follow are evaluated on them without
    /// locating any event again.
    fn advance_exact_skipping(&mut self, cache: &mut ExactCache, dt: f64) -> Result<(), SimError> {
        if !self.steady_skip || self.fm <= 0.0 {
            return self.advance_exact_with(cache, dt, false, None).map(|_| ());
        }
        if let Some(mut orbit) = self.steady.take() {
            if orbit.holds_at(&self.state, self.fm, self.force) {
                let whole = (dt / orbit.duration).floor();
                if whole >= 1.0 {
                    let span = whole * orbit.duration;
                    self.jump(span, whole as i64 * orbit.cycles as i64);
                    self.replay_quietly(cache, &mut orbit, (dt - span).max(0.0));
                } else {
                    self.replay_quietly(cache, &mut orbit, dt);
                }
                self.steady = Some(orbit);
                return Ok(());
            }
        }
        let m = &*self.model;
        let k_max = m
            .stiffness()
            .segments()
            .iter()
            .fold(0.0_f64, |a, s| a.max(s.k_n_m));
        let mut watch = CycleWatch::new(m.b, (k_max * m.inv_me).sqrt().max(f64::MIN_POSITIVE));
        // The pieces of the last few whole cycles, newest last.
        let mut recent: std::collections::VecDeque<Vec<OrbitPiece>> =
            std::collections::VecDeque::with_capacity(MAX_STEADY_PERIOD + 1);
        let mut record = Vec::new();
        let mut remaining = self.advance_exact_with(cache, dt, true, None)?;
        loop {
            if remaining <= 0.0 {
                return Ok(());
            }
            if let Some(period) = watch.push(self.state.dte_m, self.state.dte_velocity_m_s) {
                let mut orbit = SteadyOrbit::from_cycles(
                    recent.range(recent.len() - period..),
                    period,
                    self.fm,
                    self.force,
                );
                let orbits = ((remaining * self.fm).floor() / period as f64).floor();
                if orbits >= 1.0 {
                    let span = orbits * orbit.duration;
                    self.jump(span, orbits as i64 * period as i64);
                    remaining -= span;
                }
                self.replay_quietly(cache, &mut orbit, remaining.max(0.0));
                self.steady = Some(Box::new(orbit));
                return Ok(());
            }
            if recent.len() > MAX_STEADY_PERIOD {
                record = recent.pop_front().unwrap_or_default();
            }
            record.clear();
            remaining = self.advance_exact_with(cache, remaining, true, Some(&mut record))?;
            recent.push_back(std::mem::take(&mut record));
        }
    }

    /// Moves time, mesh cycles and the rigid-body motion on by `span` seconds (whole periods
    /// of a settled orbit, which leave the DTE state as it is).
    fn jump(&mut self, span: f64, cycles: i64) {
        let s = &mut self.state;
        s.rigid_kg_m += span * (s.rigid_rate_kg_m_s + 0.5 * span * self.rigid_acc);
        s.rigid_rate_kg_m_s += span * self.rigid_acc;
        s.mesh_cycles += cycles;
        s.time_s += span;
        self.skipped_cycles += cycles.unsigned_abs();
    }

    /// [`Simulation::replay`] without samples.
    fn replay_quietly(&mut self, cache: &ExactCache, orbit: &mut SteadyOrbit, dt: f64) {
        let mut nothing = |_: &[f64], _: f64| {};
        let mut sink = Sink {
            out: &mut Vec::new(),
            keep: false,
            f: &mut nothing,
        };
        self.replay(cache, orbit, dt, 0, &mut sink);
    }

    /// Moves along a settled orbit by `dt` seconds from the simulation's position on it,
    /// evaluating each state on the orbit's recorded pieces. With `n > 0` (and `dt = n h`) it
    /// also hands the samples at k h, k = 1..=n, to `sink` a piece at a time, as
    /// [`Simulation::sample_exact`] does.
    fn replay<F: FnMut(&[f64], f64) + ?Sized>(
        &mut self,
        cache: &ExactCache,
        orbit: &mut SteadyOrbit,
        dt: f64,
        n: u64,
        sink: &mut Sink<'_, F>,
    ) {
        let h = cache.h;
        let segs = self.model.stiffness().segments();
        if n > 0 && orbit.chains.is_empty() {
            orbit.chains = orbit
                .pieces
                .iter()
                .map(|pc| {
                    FirstSamples::new(&cache.pieces[pc.j][side_index(pc.side)], orbit.duration, h)
                })
                .collect();
        }
        let (mut i, mut into) = (orbit.piece, orbit.into);
        let (mut k, mut t, mut cycles) = (1u64, 0.0, 0i64);
        let (x, v, phase) = loop {
            let pc = orbit.pieces[i];
            let piece = &cache.pieces[pc.j][side_index(pc.side)];
            let t_end = t + (pc.dur - into);
            let ends = t_end >= dt;
            let last_inside = if ends { n.saturating_sub(1) } else { n };
            let stop = if ends { dt } else { t_end - AT_EVENT * h };
            let s = sample_time(k, h);
            if let Some(k_end) = samples_before(k, last_inside, stop, h) {
                let tau = into + (s - t);
                let (x, v) = orbit.chains[i].first_sample(piece, pc.y0, tau, h);
                let maps = &cache.h_maps[pc.j][side_index(pc.side)];
                sink.emit((k_end - k) as usize, x, segs[pc.j].k_n_m, |xs| {
                    fill_samples(xs, (x, v), maps)
                });
                k = k_end;
            }
            if ends {
                let tau = into + (dt - t);
                let (x, v) = piece.propagate(pc.y0.0, pc.y0.1, tau);
                let mut phase = pc.phase0 + self.fm * tau;
                if tau >= pc.dur {
                    // At the piece's end: the position is the start of the next one.
                    i = (i + 1) % orbit.pieces.len();
                    let next = orbit.pieces[i];
                    cycles += i64::from(next.cycle_start);
                    (orbit.piece, orbit.into, phase) = (i, 0.0, next.phase0);
                } else {
                    (orbit.piece, orbit.into) = (i, tau);
                    // Inside the piece the phase stays below the cycle's end (round-off).
                    phase = phase.min(1.0_f64.next_down());
                }
                break (x, v, phase);
            }
            t = t_end;
            into = 0.0;
            i = (i + 1) % orbit.pieces.len();
            if orbit.pieces[i].cycle_start {
                cycles += 1;
            }
        };
        self.finish_substep([x, v], dt, phase);
        self.state.mesh_cycles += cycles;
        if n > 0 {
            let k_end = self.sample_stiffness(h);
            sink.emit(1, x, k_end, |_| {});
        }
        orbit.at = self.state;
    }

    /// The stiffness of a sample at the current state: that of the segment it is in, or of the
    /// next one in the direction of travel when the phase is within [`AT_EVENT`] of a step of
    /// its switch (see there).
    fn sample_stiffness(&mut self, h: f64) -> f64 {
        let mut phase = self.state.mesh_phase + AT_EVENT * h * self.fm;
        if phase >= 1.0 {
            phase -= 1.0;
        } else if phase < 0.0 {
            phase += 1.0;
        }
        self.model.stiffness().lookup(phase, &mut self.hint)
    }

    /// Mesh cycles skipped so far by the exact solver's steady-state skip (a diagnostic).
    pub fn skipped_cycles(&self) -> u64 {
        self.skipped_cycles
    }

    /// Closed-form pieces from event to event over `dt`. With `stop_at_cycle` (and a positive
    /// speed) it stops early at the first start of a mesh cycle and returns the time left;
    /// otherwise it returns 0.
    fn advance_exact_with(
        &mut self,
        cache: &mut ExactCache,
        dt: f64,
        stop_at_cycle: bool,
        mut record: Option<&mut Vec<OrbitPiece>>,
    ) -> Result<f64, SimError> {
        // While the mesh turns, the time left is counted from the mesh phase still to go, not
        // by subtracting piece durations: that would add up their round-off (1e5 pieces in a
        // second at speed), and the mesh phase, which the dynamics see, would drift with it.
        let (c0, target) = (self.state.mesh_cycles, self.state.mesh_phase + self.fm * dt);
        let by_phase = self.fm != 0.0 && target.is_finite();
        let mut remaining = dt;
        let mut events = 0u64;
        while remaining > 0.0 {
            events += 1;
            if events > MAX_EVENTS {
                return Err(self.diverged());
            }
            let p = self.exact_piece(cache, remaining);
            if let Some(r) = record.as_deref_mut() {
                r.push(OrbitPiece {
                    j: p.j,
                    side: p.side,
                    dur: p.t,
                    y0: (self.state.dte_m, self.state.dte_velocity_m_s),
                    phase0: self.state.mesh_phase,
                    cycle_start: r.is_empty(),
                });
            }
            self.finish_substep(p.end, p.t, p.phase_end);
            remaining = if by_phase {
                let done = (self.state.mesh_cycles - c0) as f64 + self.state.mesh_phase;
                (target - done) / self.fm
            } else {
                remaining - p.t
            };
            match p.how {
                PieceEnd::Limit => break,
                PieceEnd::Switch => {
                    if stop_at_cycle && self.fm > 0.0 && self.state.mesh_phase == 0.0 {
                        return Ok(remaining.max(0.0));
                    }
                }
                PieceEnd::Crossing => {}
            }
        }
        Ok(0.0)
    }

    /// The closed-form piece that starts at the current state, at most `limit` seconds long:
    /// it ends at the next stiffness switch, at the first backlash crossing or at `limit`,
    /// whichever comes first. The state is not changed (only the segment hint).
    #[inline]
    fn exact_piece(&mut self, cache: &mut ExactCache, limit: f64) -> PieceStep {
        let b = self.model.b;
        let h = cache.h;
        let st = self.model.stiffness();
        let phase = self.state.mesh_phase;
        st.lookup(phase, &mut self.hint);
        let j = self.hint;
        let seg = st.segments()[j];
        // Time to the next stiffness switch in the direction of travel.
        let (t_sw, phase_sw) = if self.fm > 0.0 {
            if phase == seg.start {
                (cache.durations[j], seg.end)
            } else {
                ((seg.end - phase) / self.fm, seg.end)
            }
        } else if self.fm < 0.0 {
            ((phase - seg.start) / -self.fm, seg.start - 1e-15)
        } else {
            (f64::INFINITY, phase)
        };
        let reaches_switch = t_sw <= limit;
        let t_piece = if reaches_switch { t_sw } else { limit };
        let (x, v) = (self.state.dte_m, self.state.dte_velocity_m_s);
        let side = Side::of(x, b);
        let piece = cache.pieces[j][side_index(side)];
        // The end state of the whole piece, by a cached propagator when the piece is a
        // whole segment in contact or exactly one sample step.
        let whole_segment = reaches_switch && phase == seg.start && self.fm > 0.0;
        let (x1, v1) = if side != Side::Flight && whole_segment {
            let m = &cache.full[j][if side == Side::Back { 0 } else { 1 }];
            let y = x - piece.xeq();
            (
                piece.xeq() + m[0][0] * y + m[0][1] * v,
                m[1][0] * y + m[1][1] * v,
            )
        } else if t_piece == h {
            cache.h_maps[j][side_index(side)][0].apply(x, v)
        } else {
            piece.propagate(x, v, t_piece)
        };
        if let Some((tc, new_side)) =
            piece.first_crossing_to(x, v, t_piece, x1, v1, &mut cache.zeros)
        {
            if tc < t_piece {
                let (xc, vc) = piece.propagate(x, v, tc);
                return PieceStep {
                    j,
                    side,
                    t: tc,
                    end: [Piece::snap(xc, b, new_side), vc],
                    phase_end: phase + self.fm * tc,
                    how: PieceEnd::Crossing,
                };
            }
        }
        // A state that ends exactly on a boundary stays on its side.
        let x1 = if Side::of(x1, b) != side {
            Piece::snap(x1, b, side)
        } else {
            x1
        };
        PieceStep {
            j,
            side,
            t: t_piece,
            end: [x1, v1],
            phase_end: if reaches_switch {
                phase_sw
            } else {
                phase + self.fm * t_piece
            },
            how: if reaches_switch {
                PieceEnd::Switch
            } else {
                PieceEnd::Limit
            },
        }
    }

    fn current_segment(&self) -> crate::stiffness::Segment {
        let segs = self.model.stiffness().segments();
        let mut hint = self.hint;
        self.model
            .stiffness()
            .lookup(self.state.mesh_phase, &mut hint);
        segs[hint]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{rpm_to_rad_s, GearKind};

    /// The affine fast path is the RK5 step itself, only evaluated as a map: stepping with it
    /// and with the stage-by-stage formula gives the same trajectory to round-off (1e-12 of
    /// the DTE), through stiffness switches and contact loss.
    #[test]
    fn affine_path_equals_stagewise_rk5() {
        for gear in [GearKind::Normal, GearKind::Phasing] {
            let mut cfg = Config::default();
            cfg.mesh.gear = gear;
            let mut fast = Simulation::new(&cfg).unwrap();
            fast.set_speed_rad_s(rpm_to_rad_s(3101.3)).unwrap();
            let mut slow = fast.clone();
            let h = fast.step_s();
            let mut used = 0;
            let mut separated = 0;
            for _ in 0..20_000 {
                fast.step().unwrap();
                slow.rk5_substep(h);
                if fast.state.dte_m.abs() <= fast.model.b {
                    separated += 1;
                }
                used += 1;
                let d = (fast.state.dte_m - slow.state.dte_m).abs();
                assert!(
                    d < 1e-12 * fast.state.dte_m.abs(),
                    "{gear:?} step {used}: {d:e}"
                );
            }
            if gear == GearKind::Normal {
                assert!(separated > 1000, "the run should lose contact: {separated}");
            }
        }
    }

    /// A linear mesh (no backlash) inside a parametric instability tongue grows without
    /// bound; the simulator reports divergence with time and speed instead of returning
    /// absurd numbers.
    #[test]
    fn divergence_is_reported() {
        let mut cfg = Config::default();
        cfg.gear.backlash_m = 0.0;
        let mut sim = Simulation::new(&cfg).unwrap();
        sim.set_speed_rad_s(rpm_to_rad_s(3250.0)).unwrap();
        let err = sim.advance(10.0).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("diverged") && msg.contains("3250.0 rpm"),
            "{msg}"
        );
    }

    /// In separation, damping acts or not as configured: with `in-contact` the flight is free
    /// (x'' = F/m_e, a parabola), with `always` (Eq. 3 as printed) it is damped.
    #[test]
    fn damping_when_separated() {
        use crate::params::DampingWhen;
        for (when, method) in [
            (DampingWhen::InContact, Method::Rk5),
            (DampingWhen::InContact, Method::Exact),
            (DampingWhen::Always, Method::Exact),
        ] {
            let mut cfg = Config::default();
            cfg.mesh.damping_when = when;
            cfg.solver.method = method;
            let mut sim = Simulation::new(&cfg).unwrap();
            let (v0, t) = (-0.05, 2e-5);
            sim.set_state(State {
                dte_m: 0.0,
                dte_velocity_m_s: v0,
                ..*sim.state()
            })
            .unwrap();
            sim.advance(t).unwrap();
            let d = cfg.derived();
            let a = d.static_force_n / d.equivalent_mass_kg;
            let free_v = v0 + a * t;
            let got = sim.state().dte_velocity_m_s;
            match when {
                DampingWhen::InContact => assert!(
                    (got - free_v).abs() < 1e-12,
                    "{method:?}: {got} vs {free_v}"
                ),
                DampingWhen::Always => {
                    let g = d.damping_n_s_m / d.equivalent_mass_kg;
                    let vinf = a / g;
                    let damped = vinf + (v0 - vinf) * (-g * t).exp();
                    assert!((got - damped).abs() < 1e-12, "{got} vs {damped}");
                }
            }
        }
    }

    #[test]
    fn bad_inputs_are_refused() {
        let mut sim = Simulation::new(&Config::default()).unwrap();
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(sim.set_speed_rad_s(v).is_err());
            assert!(sim.set_torques(v, 0.0).is_err());
            assert!(sim.set_torques(0.0, v).is_err());
            assert!(sim.advance(v).is_err());
        }
        assert!(sim.set_speed_rad_s(1e10).is_err());
        assert!(sim.set_torques(1e10, 0.0).is_err());
        assert!(sim.advance(-1.0).is_err());
        assert_eq!(sim.inputs().speed_rad_s, 0.0);
        let mut bad = *sim.state();
        bad.mesh_phase = 1.5;
        assert!(sim.set_state(bad).is_err());
    }

    /// advance() over an interval that is not a multiple of the step ends exactly at the
    /// requested time, and the state round-trips through serde.
    #[test]
    fn advance_partial_steps_and_state_round_trip() {
        let mut sim = Simulation::new(&Config::default()).unwrap();
        sim.set_speed_rad_s(rpm_to_rad_s(1234.0)).unwrap();
        sim.advance(1.234_567e-3).unwrap();
        assert!((sim.state().time_s - 1.234_567e-3).abs() < 1e-15);
        let json = serde_json::to_string(sim.state()).unwrap();
        let back: State = serde_json::from_str(&json).unwrap();
        assert_eq!(&back, sim.state());
        let mut other = sim.clone();
        other.set_state(back).unwrap();
        sim.advance(0.01).unwrap();
        other.advance(0.01).unwrap();
        assert_eq!(sim.state(), other.state());
    }
}
