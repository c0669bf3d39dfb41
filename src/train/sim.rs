//! Time simulation of a gear train: the compiled model ([`TrainModel`]) and a running
//! simulation ([`TrainSim`]) with the paper's fixed-step RK5 (by cached affine maps where it
//! can, `affine.rs`), the reference mode, and the exact solver (`exact.rs`).
//!
//! By job: this file holds the state, the outputs and the public stepping calls; `sim/model.rs`
//! compiles a train, `sim/step.rs` steps it on the generic kernel, `sim/inputs.rs` takes what a
//! co-simulation sets, and `sim/pair.rs` is the pair kernel for a train that is the paper's
//! pair.
//!
//! The unknowns are the bodies' deviations `theta_i` from the nominal rotation and their rates
//! (see [`crate::train`]); a body at prescribed speed keeps `theta_i = 0`. Two more components
//! integrate the work of the boundary torques and the energy the dampers dissipate, with the
//! same RK5 formula, so that [`TrainSim::ledger`] balances the stored energy
//! ([`TrainSim::stored_energy_j`]) over any interval. The stiffness switches do work too
//! (`(k_new - k_old) beta(x)^2 / 2` at the instant of the switch), which the ledger counts at
//! the end of the step where a mesh changes segment: exact in the reference mode, which cuts
//! its sub-steps there, and an estimate under fixed-step RK5, whose steps straddle switches.
//!
//! The deviations stay small only while the motion keeps near the nominal rotation: torques
//! that do not balance at the commanded speed (or a motor run-up from a standstill command)
//! make them grow, and the DTEs, differences of the deviations, lose digits in proportion
//! (an angle of 1e3 rad leaves about 1e-11 m of resolution at a 0.07 m radius).
//!
//! Invariants: the state is finite and every DTE below [`crate::sim::DIVERGENCE_LIMIT_M`] after
//! every successful call (a failed one leaves the diverged state for inspection); the inputs
//! are validated before they are applied; one call does at most
//! [`crate::schema::MAX_ADVANCE_STEPS`] steps of work.

use serde::{Deserialize, Serialize};
use std::sync::Arc;

use super::TrainConfig;
use crate::error::{ConfigError, SimError};
use crate::model::Contact;
use crate::params::Method;
use crate::rk5::Dp5Work;
use crate::schema::MAX_ADVANCE_STEPS;

mod inputs;
mod model;
mod pair;
mod step;

use model::Applied;
pub use model::TrainModel;
pub use pair::Kernel;

/// `p` (unwrapped mesh cycles) reduced to [0, 1), the whole cycles added to `cycles`.
#[inline(always)]
pub(super) fn wrap_phase(mut p: f64, cycles: &mut i64) -> f64 {
    if !(0.0..1.0).contains(&p) {
        let whole = p.floor();
        p -= whole;
        *cycles += whole as i64;
        if p >= 1.0 {
            p = 0.0;
            *cycles += 1;
        }
    }
    p
}

/// The energy ledger of a run since the simulation was made, J.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Ledger {
    /// Work of the boundary torques (prescribed bodies' reactions included).
    pub boundary_work_j: f64,
    /// Energy dissipated by shaft and mesh dampers.
    pub dissipated_j: f64,
    /// Work of the mesh stiffness switches on the deflected teeth.
    pub switch_work_j: f64,
    /// Kinetic energy the speed commands put in (the nominal motion's jumps).
    pub speed_change_work_j: f64,
}

impl Ledger {
    /// What the stored energy should have gained: work in minus dissipation, J.
    pub fn net_j(&self) -> f64 {
        self.boundary_work_j + self.switch_work_j + self.speed_change_work_j - self.dissipated_j
    }
}

/// The complete dynamic state of a train.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Simulated time, s.
    pub time_s: f64,
    /// Every body's deviation from the nominal rotation, rad.
    pub angle_rad: Vec<f64>,
    /// Its rate, rad/s.
    pub rate_rad_s: Vec<f64>,
    /// Every mesh's fractional phase in [0, 1), mesh cycles.
    pub mesh_phase: Vec<f64>,
    /// The nominal angle of a body of ratio 1 (the input's), rad: body `i`'s total angle is
    /// `ratio_i` times this plus its deviation.
    #[serde(default)]
    pub nominal_angle_rad: f64,
    /// Whole mesh cycles completed, per mesh.
    pub mesh_cycles: Vec<i64>,
    /// Energy ledger.
    pub ledger: Ledger,
    /// The pair's own coordinates when the train runs on the pair kernel
    /// ([`TrainSim::kernel`]): a restored state whose angles and rates they map to exactly
    /// continues from them bit for bit; otherwise they are ignored (and may be left out).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pair: Option<crate::sim::State>,
}

/// What one mesh shows now.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeshOutputs {
    /// DTE x = r_a theta_a - r_b theta_b, m.
    pub dte_m: f64,
    /// x', m/s.
    pub dte_velocity_m_s: f64,
    /// Mesh force k beta(x) + c x', N.
    pub force_n: f64,
    /// Mesh stiffness now, N/m.
    pub stiffness_n_m: f64,
    /// Contact state.
    pub contact: Contact,
    /// Fractional mesh phase.
    pub phase: f64,
}

/// A running gear-train simulation.
#[derive(Debug, Clone)]
pub struct TrainSim {
    model: Arc<TrainModel>,
    state: TrainState,
    speed: f64,
    /// Mesh frequencies at the current speed, Hz.
    fm: Vec<f64>,
    hints: Vec<usize>,
    y: Vec<f64>,
    work: Dp5Work,
    torque: Vec<f64>,
    /// Scratch: every mesh's driver deviation and stiffness at the start of a step.
    theta_a0: Vec<f64>,
    k_before: Vec<f64>,
    /// Scratch: the cell key of a step (see `affine.rs`).
    cell_key: Vec<u32>,
    /// The RK5 steps' affine maps.
    cache: super::affine::StepCache,
    /// Whether the energy ledger is kept (every step then takes the six-stage path).
    track_energy: bool,
    /// RK5 steps taken by the six-stage evaluation (see [`TrainSim::six_stage_steps`]).
    six_stage_steps: u64,
    /// The exact solver's cells and contact regions (with `solver.method = "exact"`).
    exact: Box<super::exact::Exact>,
    /// Whether inputs changed from outside since the start ([`TrainSim::set_body_torque_n_m`],
    /// [`TrainSim::set_input_motion`]): steps then take RK5's six stages, since cached maps
    /// would be rebuilt at every change.
    driven: bool,
    /// The pair kernel's simulation, when the train is the paper's pair (`pair.rs`).
    pair: Option<Box<crate::Simulation>>,
}

impl TrainSim {
    /// A simulation of `cfg` at rest in static equilibrium under its torques at time 0, at zero
    /// speed and every mesh at phase 0. A train that is the paper's pair
    /// ([`TrainModel::as_pair`]) runs on the pair's solvers ([`Kernel::Pair`]), whose static
    /// equilibrium has the rigid coordinate at 0; any other on the generic kernel, from the
    /// least-squares deviations.
    pub fn new(cfg: &TrainConfig) -> Result<TrainSim, ConfigError> {
        Ok(Self::from_model(Arc::new(TrainModel::new(cfg)?)))
    }

    /// A simulation of an already compiled model (its kernel chosen as [`TrainSim::new`]
    /// says).
    pub fn from_model(model: Arc<TrainModel>) -> TrainSim {
        if model.pair.is_none() {
            return TrainSim::generic(model);
        }
        let mut sim = TrainSim::build(model);
        sim.start_pair();
        sim
    }

    /// A simulation of `model` with every deviation zero, on the generic kernel.
    fn build(model: Arc<TrainModel>) -> TrainSim {
        let (n, nm) = (model.n, model.meshes.len());
        TrainSim {
            state: TrainState {
                time_s: 0.0,
                angle_rad: vec![0.0; n],
                rate_rad_s: vec![0.0; n],
                mesh_phase: vec![0.0; nm],
                mesh_cycles: vec![0; nm],
                nominal_angle_rad: 0.0,
                ledger: Ledger::default(),
                pair: None,
            },
            pair: None,
            driven: false,
            speed: 0.0,
            fm: vec![0.0; nm],
            hints: vec![0; nm],
            y: vec![0.0; 2 * n + 2],
            work: Dp5Work::default(),
            torque: vec![0.0; n],
            theta_a0: vec![0.0; nm],
            k_before: vec![0.0; nm],
            cell_key: Vec::with_capacity(2 * nm),
            cache: Default::default(),
            track_energy: false,
            six_stage_steps: 0,
            exact: Box::default(),
            model,
        }
    }

    /// The compiled model.
    pub fn model(&self) -> &TrainModel {
        &self.model
    }

    /// A shared handle on the compiled model (for a fresh simulation of it).
    pub fn model_arc(&self) -> Arc<TrainModel> {
        Arc::clone(&self.model)
    }

    /// The current state.
    pub fn state(&self) -> &TrainState {
        &self.state
    }

    /// Starts keeping the energy ledger, from zero now ([`TrainSim::ledger`]). Steps then take
    /// RK5's six stages with the two energy integrals (no cached affine maps): slower, the
    /// same motion to round-off.
    ///
    /// Refused for a pair whose teeth differ (faults, pitch errors, runout): the generic
    /// kernel has identical teeth.
    pub fn track_energy(&mut self) -> Result<(), SimError> {
        if self.pair_teeth_differ() {
            return Err(SimError::BadInput {
                name: "energy ledger",
                value: f64::NAN,
                reason: "the energy ledger runs on the generic train kernel, which models \
                         identical teeth only: this pair's teeth differ"
                    .into(),
            });
        }
        // The pair's solvers keep no ledger: the generic kernel takes over from here.
        self.leave_pair();
        self.track_energy = true;
        self.state.ledger = Ledger::default();
        Ok(())
    }

    /// Steps the exact solver finished by RK5 because they held more than
    /// `MAX_EVENTS_PER_STEP` (256) events (a diagnostic; 0 for the other solvers).
    pub fn exact_fallbacks(&self) -> u64 {
        self.exact.fallbacks
    }

    /// RK5 steps taken by the six-stage evaluation rather than a cached affine map: where a
    /// stage changes contact, a law is not affine, the ledger is kept or the input motion is
    /// driven (a diagnostic; 0 for the other solvers).
    pub fn six_stage_steps(&self) -> u64 {
        self.six_stage_steps
    }

    /// The energy ledger since [`TrainSim::track_energy`], or `None` if it is not kept (the
    /// exact solver keeps none).
    pub fn ledger(&self) -> Option<Ledger> {
        (self.track_energy && self.model.cfg.solver.method != Method::Exact)
            .then_some(self.state.ledger)
    }

    /// The input speed, rad/s.
    pub fn speed_rad_s(&self) -> f64 {
        self.speed
    }

    /// The solver step, s.
    pub fn step_s(&self) -> f64 {
        self.model.cfg.solver.step_s
    }

    /// Mesh frequency of mesh `m` at the current speed, Hz.
    pub fn mesh_frequency_hz(&self, m: usize) -> f64 {
        self.fm[m]
    }

    /// Kinetic energy of the absolute motion plus the elastic energy of shafts and meshes, J.
    pub fn stored_energy_j(&self) -> f64 {
        let m = &self.model;
        let th = &self.state.angle_rad;
        let shafts: f64 = m
            .shafts
            .iter()
            .map(|s| 0.5 * s.k * (th[s.i] - th[s.j]).powi(2))
            .sum();
        let meshes: f64 = (0..m.meshes.len())
            .map(|g| {
                let o = self.mesh(g);
                0.5 * o.stiffness_n_m * m.meshes[g].beta(o.dte_m).powi(2)
            })
            .sum();
        self.kinetic_energy_j() + shafts + meshes
    }

    /// What mesh `g` shows now.
    pub fn mesh(&self, g: usize) -> MeshOutputs {
        if let Some(p) = self.pair_sim().filter(|_| g == 0) {
            let o = p.outputs();
            return MeshOutputs {
                dte_m: o.dte_m,
                dte_velocity_m_s: o.dte_velocity_m_s,
                force_n: o.mesh_force_n,
                stiffness_n_m: o.mesh_stiffness_n_m,
                contact: o.contact,
                phase: o.mesh_phase,
            };
        }
        let mesh = &self.model.meshes[g];
        let s = &self.state;
        let x = mesh.ra * s.angle_rad[mesh.a] - mesh.rb * s.angle_rad[mesh.b];
        let v = mesh.ra * s.rate_rad_s[mesh.a] - mesh.rb * s.rate_rad_s[mesh.b];
        let k = mesh.stiffness.at(s.mesh_phase[g]);
        MeshOutputs {
            dte_m: x,
            dte_velocity_m_s: v,
            force_n: k * mesh.beta(x) + mesh.damping(x) * v,
            stiffness_n_m: k,
            contact: match mesh.region(x) {
                1 => Contact::DriveSide,
                -1 => Contact::BackSide,
                _ => Contact::Separated,
            },
            phase: s.mesh_phase[g],
        }
    }

    /// Stiffness of mesh `g` now, N/m.
    #[inline]
    pub fn mesh_stiffness_n_m(&self, g: usize) -> f64 {
        if let Some(p) = self.pair_sim().filter(|_| g == 0) {
            return p.mesh_stiffness();
        }
        self.model.meshes[g].stiffness.at(self.state.mesh_phase[g])
    }

    /// DTE of mesh `g` now, m.
    #[inline]
    pub fn dte_m(&self, g: usize) -> f64 {
        if let Some(p) = self.pair_sim().filter(|_| g == 0) {
            return p.state().dte_m;
        }
        let mesh = &self.model.meshes[g];
        let th = &self.state.angle_rad;
        mesh.ra * th[mesh.a] - mesh.rb * th[mesh.b]
    }

    /// Torque in shaft `s` now (`k (phi_from - phi_to) + c (phi_from' - phi_to')`), N m.
    pub fn shaft_torque_n_m(&self, s: usize) -> f64 {
        let sh = &self.model.shafts[s];
        let st = &self.state;
        sh.k * (st.angle_rad[sh.i] - st.angle_rad[sh.j])
            + sh.c * (st.rate_rad_s[sh.i] - st.rate_rad_s[sh.j])
    }

    /// Absolute speed of body `i` now, rad/s.
    pub fn body_speed_rad_s(&self, i: usize) -> f64 {
        self.model.ratio[i] * self.speed + self.state.rate_rad_s[i]
    }

    /// Total angle of body `i` now (nominal rotation plus deviation), rad.
    pub fn body_angle_rad(&self, i: usize) -> f64 {
        self.model.ratio[i] * self.state.nominal_angle_rad + self.state.angle_rad[i]
    }

    /// The torque the boundary exerts on body `i` now, N m: its law's torque for a free body,
    /// and for a body at prescribed speed the reaction that holds its motion (minus the torque
    /// its shafts and meshes exert on it: the torque an upstream component delivers into the
    /// train there).
    pub fn boundary_torque_n_m(&self, i: usize) -> f64 {
        let m = &*self.model;
        if m.inv_j[i] != 0.0 {
            return m.applied[i].torque(self.state.time_s, self.body_speed_rad_s(i));
        }
        let th = &self.state.angle_rad;
        let om = &self.state.rate_rad_s;
        let mut on = 0.0;
        for s in &m.shafts {
            let t = s.k * (th[s.i] - th[s.j]) + s.c * (om[s.i] - om[s.j]);
            if s.i == i {
                on -= t;
            }
            if s.j == i {
                on += t;
            }
        }
        for (g, mesh) in m.meshes.iter().enumerate() {
            let f = self.mesh(g).force_n;
            if mesh.a == i {
                on -= mesh.ra * f;
            }
            if mesh.b == i {
                on += mesh.rb * f;
            }
        }
        -on
    }

    /// Advances by one solver step.
    pub fn step(&mut self) -> Result<(), SimError> {
        if let Some(done) = self.pair_steps(1) {
            return done;
        }
        self.step_by(self.step_s())
    }

    /// Advances by `dt` (finite, >= 0): whole solver steps, then one shorter step for the rest
    /// (a rest within 1e-9 steps of zero or of a whole step is rounded to it). At most
    /// [`MAX_ADVANCE_STEPS`] steps per call; a refused call changes nothing.
    pub fn advance(&mut self, dt: f64) -> Result<(), SimError> {
        self.check_advance(dt)?;
        if let Some(done) = self.pair_advance(dt) {
            return done;
        }
        let h = self.step_s();
        let (whole, rest) = crate::sim::split_interval(dt, h);
        for _ in 0..whole {
            self.step()?;
        }
        if rest > 0.0 {
            self.step_by(rest)?;
        }
        Ok(())
    }

    /// Whether [`TrainSim::advance`] takes `dt`: finite, non-negative, at most
    /// [`MAX_ADVANCE_STEPS`] solver steps and at most [`crate::schema::MAX_ADVANCE_WORK`] of
    /// work ([`TrainModel::step_work`] per step), so that a caller can check before it
    /// changes anything.
    pub fn check_advance(&self, dt: f64) -> Result<(), SimError> {
        let h = self.step_s();
        if !dt.is_finite() || dt < 0.0 || dt / h > MAX_ADVANCE_STEPS {
            return Err(SimError::BadInput {
                name: "dt",
                value: dt,
                reason: format!(
                    "must be finite, non-negative and at most {MAX_ADVANCE_STEPS:e} solver \
                     steps of {h:e} s"
                ),
            });
        }
        self.check_work((dt / h).ceil(), "dt", dt)
    }

    fn check_work(&self, steps: f64, name: &'static str, value: f64) -> Result<(), SimError> {
        let max = crate::schema::MAX_ADVANCE_WORK;
        let per = self.model.step_work();
        if steps * per > max {
            return Err(SimError::BadInput {
                name,
                value,
                reason: format!(
                    "{} solver steps of this train ({} bodies, {} meshes, {:?}: {} units each) \
                     are {} units of work, more than one call may take ({max:e}); at most {} \
                     steps per call",
                    crate::schema::fmt_number(steps),
                    self.model.n,
                    self.model.meshes.len(),
                    self.model.cfg.solver.method,
                    crate::schema::fmt_number(per),
                    crate::schema::fmt_number(steps * per),
                    crate::schema::fmt_number((max / per).floor())
                ),
            });
        }
        Ok(())
    }

    /// The most solver steps one call may take (by [`MAX_ADVANCE_STEPS`] and
    /// [`crate::schema::MAX_ADVANCE_WORK`]; at least one).
    pub fn max_steps_per_call(&self) -> u64 {
        let by_work = (crate::schema::MAX_ADVANCE_WORK / self.model.step_work()).floor();
        by_work.clamp(1.0, MAX_ADVANCE_STEPS) as u64
    }

    /// Advances by `n` solver steps in as many calls of [`TrainSim::advance_steps`] as the
    /// bounds need (the same steps as one call: a study's own loop, not one request's work).
    pub fn advance_steps_in_calls(&mut self, mut n: u64) -> Result<(), SimError> {
        while n > 0 {
            let k = n.min(self.max_steps_per_call());
            self.advance_steps(k)?;
            n -= k;
        }
        Ok(())
    }

    /// Advances by `n` solver steps (at most [`MAX_ADVANCE_STEPS`] per call; a refused call
    /// changes nothing).
    pub fn advance_steps(&mut self, n: u64) -> Result<(), SimError> {
        self.check_advance_steps(n)?;
        if let Some(done) = self.pair_steps(n) {
            return done;
        }
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// Whether [`TrainSim::advance_steps`] takes `n` steps.
    fn check_advance_steps(&self, n: u64) -> Result<(), SimError> {
        if n as f64 > MAX_ADVANCE_STEPS {
            return Err(SimError::BadInput {
                name: "steps",
                value: n as f64,
                reason: format!(
                    "more solver steps than one call may take ({MAX_ADVANCE_STEPS:e}); \
                     advance in shorter intervals"
                ),
            });
        }
        self.check_work(n as f64, "steps", n as f64)
    }
}
