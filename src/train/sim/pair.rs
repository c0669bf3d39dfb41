//! The pair kernel: a train that is the paper's pair runs on the pair's own solvers.
//!
//! A train of two torque-driven bodies joined by one nominal-phase mesh, with no shaft, is
//! exactly [`TrainConfig::from_pair`] of a pair configuration. Its model then carries that
//! pair's compiled [`Model`], and a simulation of it steps a [`Simulation`] (2x2 affine maps,
//! the exact solver's closed forms and its steady-state skip) instead of the generic kernel:
//! the train of one pair gives the pair's results bit for bit, at the pair's speed. The
//! kernel is chosen once, when the simulation is made ([`TrainSim::kernel`]).
//!
//! The train's view is kept in step with the pair's state after every call: the bodies'
//! deviations are the pair's `theta1`, `theta2` (from its DTE and rigid coordinate), the mesh
//! phase and cycles are the pair's, and [`TrainState::pair`] carries the pair's own
//! coordinates so that a saved state continues bit for bit. What the pair has no equivalent
//! for (the energy ledger, a torque that ramps within a step) hands the run over to the
//! generic kernel from the state it has reached; that hand-over is one-way.
//!
//! Invariant: with the pair kernel, the train's state is the pair's state mapped, and every
//! output (DTE, its rate, mesh force, stiffness, contact, phase) is read from the pair.

use std::sync::Arc;

use super::{Applied, TrainModel, TrainSim, TrainState};
use crate::error::SimError;
use crate::model::Model;
use crate::params::rpm_to_rad_s;
use crate::params::Config;
use crate::sim::{Simulation, State, DIVERGENCE_LIMIT_M};
use crate::spectrum::SpectrumWorkspace;
use crate::sweep::{Direction, OrderAxis, SpeedGrid};
use crate::train::sweep::TrainPoint;
use crate::train::{Train, TrainConfig};

/// Which kernel a [`TrainSim`] steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// The generic kernel: any train (`affine.rs`, `exact.rs` and the six-stage RK5).
    Generic,
    /// The pair's own solvers, for a train that is the paper's pair (see the module docs).
    Pair,
}

/// The pair configuration `cfg` is [`TrainConfig::from_pair`] of, if it is one: two bodies
/// with constant torques (the pinion first and driving), one nominal-phase mesh, no shaft,
/// the input the pinion. Body and mesh names do not matter; the pinion's and gear's inertias
/// become `I1 + Ii` and `I2 + Io` with `Ii`, `Io` what the mesh's gear table leaves over, and
/// the result is checked by building the train back from it (exact equality, so the pair's
/// model is the train's to the last bit).
pub(crate) fn pair_config(cfg: &TrainConfig) -> Option<Config> {
    let t = &cfg.train;
    if t.body.len() != 2 || !t.shaft.is_empty() || t.mesh.len() != 1 || t.input_index() != 0 {
        return None;
    }
    let torque = |i: usize| {
        let b = t.body[i].boundary.as_ref()?;
        (b.law == crate::train::Law::Torque).then_some(b.torque_n_m?)
    };
    let (ti, tl) = (torque(0)?, torque(1)?);
    let mesh = &t.mesh[0];
    let mut gear = mesh.gear.clone();
    let leftover = |total: f64, own: f64, given: f64| {
        if own + given == total {
            Some(given)
        } else {
            let rest = total - own;
            (rest >= 0.0 && own + rest == total).then_some(rest)
        }
    };
    gear.inertia_driver_kg_m2 = leftover(
        t.body[0].inertia_kg_m2,
        gear.inertia_pinion_kg_m2,
        gear.inertia_driver_kg_m2,
    )?;
    gear.inertia_load_kg_m2 = leftover(
        t.body[1].inertia_kg_m2,
        gear.inertia_gear_kg_m2,
        gear.inertia_load_kg_m2,
    )?;
    let pair = Config {
        gear,
        mesh: mesh.mesh.clone(),
        load: crate::params::LoadParams {
            input_torque_n_m: ti,
            load_torque_n_m: Some(-tl),
        },
        solver: cfg.solver.clone(),
        sweep: cfg.sweep.clone(),
        // A train's meshes have identical, error-free teeth.
        teeth: Default::default(),
        fault: Default::default(),
    };
    let mut back = Train::from_pair(&pair);
    back.input = t.input.clone();
    for (b, named) in back.body.iter_mut().zip(&t.body) {
        b.name.clone_from(&named.name);
    }
    // The train takes its inertias from the bodies: the gear table's driver and load
    // inertias are the pair's leftovers above, and play no part in the train.
    back.mesh[0].gear = mesh.gear.clone();
    back.mesh[0].name.clone_from(&mesh.name);
    back.mesh[0].driver.clone_from(&mesh.driver);
    back.mesh[0].driven.clone_from(&mesh.driven);
    (back == *t).then_some(pair)
}

/// The pair's compiled model for a train that is one (see [`pair_config`]), if the pair's own
/// validation takes it.
pub(super) fn pair_model(cfg: &TrainConfig) -> Option<Arc<Model>> {
    Model::new(&pair_config(cfg)?).ok().map(Arc::new)
}

impl TrainModel {
    /// The paper's pair this train is, if it is one (two torque-driven bodies, one
    /// nominal-phase mesh, no shaft): then [`TrainSim::new`] runs it on the pair's solvers.
    pub fn as_pair(&self) -> Option<&Config> {
        self.pair.as_deref().map(Model::config)
    }
}

impl TrainSim {
    /// A simulation of `model` on the generic kernel even where the pair kernel applies: for
    /// cross-checks of the two and for benchmarks. Otherwise as [`TrainSim::from_model`].
    pub fn generic(model: Arc<TrainModel>) -> TrainSim {
        let mut sim = TrainSim::build(model);
        sim.state.angle_rad = sim.static_equilibrium();
        sim
    }

    /// The kernel this simulation steps.
    pub fn kernel(&self) -> Kernel {
        if self.pair.is_some() {
            Kernel::Pair
        } else {
            Kernel::Generic
        }
    }

    /// Starts the pair kernel on a fresh simulation of a model that is a pair: the pair's
    /// static equilibrium (its DTE under the torques, the rigid coordinate at 0).
    pub(super) fn start_pair(&mut self) {
        if let Some(m) = &self.model.pair {
            self.pair = Some(Box::new(Simulation::from_model(Arc::clone(m))));
            self.sync_pair();
        }
    }

    /// Copies the pair's state into the train's view.
    pub(super) fn sync_pair(&mut self) {
        let Some(p) = &self.pair else { return };
        let st = *p.state();
        let m = p.model();
        let ([t1, t2], [w1, w2]) = (
            m.thetas(st.dte_m, st.rigid_kg_m).into(),
            m.thetas(st.dte_velocity_m_s, st.rigid_rate_kg_m_s).into(),
        );
        let s = &mut self.state;
        s.time_s = st.time_s;
        if let ([a1, a2], [r1, r2], [p], [c]) = (
            &mut s.angle_rad[..],
            &mut s.rate_rad_s[..],
            &mut s.mesh_phase[..],
            &mut s.mesh_cycles[..],
        ) {
            (*a1, *a2, *r1, *r2) = (t1, t2, w1, w2);
            (*p, *c) = (st.mesh_phase, st.mesh_cycles);
        }
        s.pair = Some(st);
    }

    /// Whether this is a pair whose teeth differ (faults, errors): only the pair kernel runs
    /// it, the generic kernel having identical teeth.
    pub(super) fn pair_teeth_differ(&self) -> bool {
        self.model
            .pair
            .as_ref()
            .is_some_and(|p| p.stiffness().springs().is_some())
    }

    /// Hands the run over to the generic kernel from where the pair kernel has brought it.
    pub(super) fn leave_pair(&mut self) {
        if self.pair.take().is_some() {
            self.state.pair = None;
            self.hints.fill(0);
        }
    }

    /// The pair kernel's simulation, if it runs.
    pub(super) fn pair_sim(&self) -> Option<&Simulation> {
        self.pair.as_deref()
    }

    /// Pair kernel: `n` solver steps (bounds checked by the caller).
    pub(super) fn pair_steps(&mut self, n: u64) -> Option<Result<(), SimError>> {
        let p = self.pair.as_deref_mut()?;
        let r = if n == 1 { p.step() } else { p.advance_steps(n) };
        if r.is_ok() {
            self.state.nominal_angle_rad += self.speed * (n as f64 * self.step_s());
        }
        self.sync_pair();
        Some(r)
    }

    /// Pair kernel: advances by `dt` (checked by the caller) as the pair does.
    pub(super) fn pair_advance(&mut self, dt: f64) -> Option<Result<(), SimError>> {
        let p = self.pair.as_deref_mut()?;
        let r = p.advance(dt);
        if r.is_ok() {
            self.state.nominal_angle_rad += self.speed * dt;
        }
        self.sync_pair();
        Some(r)
    }

    /// Pair kernel: a whole sweep by the pair's own protocol and pipeline
    /// ([`crate::sweep::sweep_with_threads`]: bit for bit the pair's points, the metrics of
    /// one point computed while the next is simulated), each point handed on as a train's.
    pub(crate) fn pair_sweep<E: From<SimError>>(
        &mut self,
        grid: &SpeedGrid,
        direction: Direction,
        axis: Option<OrderAxis>,
        on_point: &mut impl FnMut(TrainPoint) -> Result<(), E>,
    ) -> Option<Result<(), E>> {
        let h = self.step_s();
        let p = self.pair.as_deref_mut()?;
        let model = p.model_arc();
        let per = (model.config().sweep.discard + model.config().sweep.average) as f64;
        let mut turned = 0.0;
        let mut ws = SpectrumWorkspace::default();
        let threads = crate::sweep::default_sweep_threads();
        let done = crate::sweep::sweep_with_threads(p, grid, direction, threads, |pt, xs| {
            let w = rpm_to_rad_s(pt.rpm);
            turned += w * per * h;
            let spectra = axis
                .map(|a| vec![a.bin(&mut ws, xs, h, model.mesh_frequency_hz(w).abs())])
                .unwrap_or_default();
            on_point(TrainPoint {
                direction: pt.direction,
                rpm: pt.rpm,
                meshes: vec![pt],
                shafts: Vec::new(),
                spectra,
            })
        });
        self.speed = p.inputs().speed_rad_s;
        self.fm[0] = p.mesh_frequency_hz();
        self.state.nominal_angle_rad += turned;
        self.sync_pair();
        Some(done)
    }

    /// Pair kernel: the input speed.
    pub(super) fn pair_set_speed(&mut self, speed: f64) {
        if let Some(p) = self.pair.as_deref_mut() {
            // Checked by the caller.
            let _ = p.set_speed_rad_s(speed);
            self.fm[0] = p.mesh_frequency_hz();
        }
    }

    /// Pair kernel: the bodies' constant torques as the pair's input and load torques.
    pub(super) fn pair_set_torques(&mut self) {
        let torque = |a: &Applied| match a {
            Applied::Torque(t) => *t,
            _ => 0.0,
        };
        let (ti, tl) = (
            torque(&self.model.applied[0]),
            torque(&self.model.applied[1]),
        );
        if let Some(p) = self.pair.as_deref_mut() {
            // Both were checked by the caller against the same bounds.
            let _ = p.set_torques(ti, -tl);
        }
    }

    /// Pair kernel: [`TrainSim::recentre`] on the pair's coordinates. The DTE and its rate stay
    /// as they are (to the bit); the rigid coordinate is set so that the pinion's deviation is
    /// zero, and the nominal speed becomes the pinion's speed.
    pub(super) fn pair_recentre(&mut self) -> Option<bool> {
        let p = self.pair.as_deref_mut()?;
        let w = self.model.ratio[0] * self.speed + self.state.rate_rad_s[0];
        if crate::sim::check_speed(w).is_err() {
            return Some(false);
        }
        let (da, dw) = (self.state.angle_rad[0], self.state.rate_rad_s[0]);
        if da == 0.0 && dw == 0.0 {
            return Some(true);
        }
        let m = p.model();
        let mut st = *p.state();
        st.rigid_kg_m = m
            .modal(0.0, -st.dte_m / m.config().gear.base_radius_gear_m)
            .1;
        st.rigid_rate_kg_m_s = m
            .modal(
                0.0,
                -st.dte_velocity_m_s / m.config().gear.base_radius_gear_m,
            )
            .1;
        // Finite (from a finite state) and the phase unchanged: the pair takes it.
        let _ = p.set_state(st);
        let _ = p.set_speed_rad_s(w);
        self.state.nominal_angle_rad += da / self.model.ratio[0];
        self.speed = w;
        self.fm[0] = p.mesh_frequency_hz();
        self.sync_pair();
        Some(true)
    }

    /// Pair kernel: takes a train state already checked for sizes, finiteness and phases. The
    /// pair's coordinates it carries are used when they map to its angles and rates exactly
    /// (a saved state), otherwise they are computed from them. A state out of range changes
    /// nothing. (Without the pair kernel, nothing to do.)
    pub(super) fn pair_set_state(&mut self, state: TrainState) -> Result<(), SimError> {
        let Some(p) = self.pair.as_deref_mut() else {
            return Ok(());
        };
        let m = p.model();
        let carried = state.pair.filter(|c| {
            let (t1, t2) = m.thetas(c.dte_m, c.rigid_kg_m);
            let (w1, w2) = m.thetas(c.dte_velocity_m_s, c.rigid_rate_kg_m_s);
            [t1, t2] == state.angle_rad[..]
                && [w1, w2] == state.rate_rad_s[..]
                && c.mesh_phase == state.mesh_phase[0]
                && c.mesh_cycles == state.mesh_cycles[0]
                && c.time_s == state.time_s
        });
        let st = carried.unwrap_or_else(|| {
            let (x, q) = m.modal(state.angle_rad[0], state.angle_rad[1]);
            let (v, qr) = m.modal(state.rate_rad_s[0], state.rate_rad_s[1]);
            State {
                time_s: state.time_s,
                dte_m: x,
                dte_velocity_m_s: v,
                rigid_kg_m: q,
                rigid_rate_kg_m_s: qr,
                mesh_phase: state.mesh_phase[0],
                mesh_cycles: state.mesh_cycles[0],
            }
        });
        let bad = |reason: String| SimError::BadInput {
            name: "state",
            value: f64::NAN,
            reason,
        };
        if !st.dte_m.is_finite() || st.dte_m.abs() >= DIVERGENCE_LIMIT_M {
            return Err(bad(format!(
                "the state is out of range: a DTE of {:e} m",
                st.dte_m
            )));
        }
        p.set_state(st)?;
        let nominal = state.nominal_angle_rad;
        self.state = state;
        self.state.nominal_angle_rad = nominal;
        self.sync_pair();
        Ok(())
    }
}

impl TrainSim {
    /// The pair's outputs (its DTE, force, stiffness, gear vibration angles and rates, phase)
    /// for a train of the pair's shape (two bodies, one mesh): the pair's own on the pair
    /// kernel, otherwise mesh 0 and bodies 0 and 1 of the train's view (the same values: the
    /// view is the pair's state mapped); `None` for a train of another shape.
    pub fn pair_outputs(&self) -> Option<crate::sim::Outputs> {
        if let Some(p) = self.pair_sim() {
            return Some(p.outputs());
        }
        let s = &self.state;
        if s.angle_rad.len() != 2 || s.mesh_phase.len() != 1 {
            return None;
        }
        let m = self.mesh(0);
        Some(crate::sim::Outputs {
            time_s: s.time_s,
            dte_m: m.dte_m,
            dte_velocity_m_s: m.dte_velocity_m_s,
            mesh_force_n: m.force_n,
            mesh_stiffness_n_m: m.stiffness_n_m,
            contact: m.contact,
            theta1_rad: s.angle_rad[0],
            theta2_rad: s.angle_rad[1],
            omega1_rad_s: s.rate_rad_s[0],
            omega2_rad_s: s.rate_rad_s[1],
            mesh_phase: m.phase,
        })
    }

    /// The pair's own state (DTE, rigid coordinate, their rates, phase, time) on the pair
    /// kernel; `None` on the generic kernel.
    pub fn pair_state(&self) -> Option<State> {
        self.pair_sim().map(|p| *p.state())
    }

    /// On the pair kernel, replaces the pair's own state (as [`Simulation::set_state`]: finite,
    /// the phase in [0, 1)); the train's view follows. On the generic kernel it is converted
    /// to the bodies' angles (`Model::thetas`) and set as [`TrainSim::set_state`] sets a state.
    /// A refused state changes nothing.
    pub fn set_pair_state(&mut self, st: State) -> Result<(), SimError> {
        if let Some(p) = self.pair.as_deref_mut() {
            if !st.dte_m.is_finite() || st.dte_m.abs() >= DIVERGENCE_LIMIT_M {
                return Err(SimError::BadInput {
                    name: "state",
                    value: st.dte_m,
                    reason: "the DTE must be finite and below the divergence limit".into(),
                });
            }
            p.set_state(st)?;
            self.sync_pair();
            return Ok(());
        }
        let Some(m) = self.model.pair.clone() else {
            return Err(SimError::BadInput {
                name: "state",
                value: f64::NAN,
                reason: "the train is not the paper's pair".into(),
            });
        };
        let (t1, t2) = m.thetas(st.dte_m, st.rigid_kg_m);
        let (w1, w2) = m.thetas(st.dte_velocity_m_s, st.rigid_rate_kg_m_s);
        let state = TrainState {
            time_s: st.time_s,
            angle_rad: vec![t1, t2],
            rate_rad_s: vec![w1, w2],
            mesh_phase: vec![st.mesh_phase],
            mesh_cycles: vec![st.mesh_cycles],
            pair: None,
            ..self.state.clone()
        };
        self.set_state(state)
    }

    /// Sets the pair's input torque Ti (the pinion's, body 0) and load torque To (against the
    /// gear, body 1: its torque is `-To`), as [`Simulation::set_torques`] takes them; both are
    /// checked before either is set.
    pub fn set_pair_torques(&mut self, input_n_m: f64, load_n_m: f64) -> Result<(), SimError> {
        self.check_body_torque_n_m(0, input_n_m)?;
        self.check_body_torque_n_m(1, -load_n_m)?;
        self.set_body_torque_n_m(0, input_n_m)?;
        self.set_body_torque_n_m(1, -load_n_m)
    }

    /// Advances by `n` solver steps (bounded as [`TrainSim::advance_steps`]), handing `f` the
    /// DTE of mesh 0 after each step and the stiffness it stepped with: on the pair kernel the
    /// pair's sampled stepping ([`Simulation::sample_steps`]), otherwise step by step.
    pub fn sample_steps(&mut self, n: u64, mut f: impl FnMut(f64, f64)) -> Result<(), SimError> {
        self.check_advance_steps(n)?;
        if let Some(p) = self.pair.as_deref_mut() {
            let r = p.sample_steps(n, f);
            if r.is_ok() {
                self.state.nominal_angle_rad += self.speed * (n as f64 * self.step_s());
            }
            self.sync_pair();
            return r;
        }
        for _ in 0..n {
            let k = self.mesh_stiffness_n_m(0);
            self.step()?;
            f(self.dte_m(0), k);
        }
        Ok(())
    }

    /// Advances by `dt` as [`TrainSim::advance`] does, but on the pair kernel with the exact
    /// solver stops at the first contact loss or impact on the way (as
    /// [`Simulation::advance_to_event`]); returns the time advanced (`dt` when no such event
    /// came, and always on the generic kernel and the other solvers). A refused call changes
    /// nothing.
    pub fn advance_to_event(&mut self, dt: f64) -> Result<f64, SimError> {
        self.check_advance(dt)?;
        let Some(p) = self.pair.as_deref_mut() else {
            return self.advance(dt).map(|()| dt);
        };
        let r = p.advance_to_event(dt);
        if let Ok(done) = r {
            self.state.nominal_angle_rad += self.speed * done;
        }
        self.sync_pair();
        r
    }
}
