//! Time simulation of a gear train: the compiled model ([`TrainModel`]) and a running
//! simulation ([`TrainSim`]) with the paper's fixed-step RK5 (by cached affine maps where it
//! can, `affine.rs`), the reference mode, and the exact solver (`exact.rs`).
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

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;
use std::sync::Arc;

use super::{Law, PhaseSource, TrainConfig};
use crate::error::{ConfigError, SimError};
use crate::model::Contact;
use crate::params::{rad_s_to_rpm, DampingBasis, DampingWhen, Method};
use crate::rk5::{dp5_step_dyn, Dp5Work, DynSystem};
use crate::schema::MAX_ADVANCE_STEPS;
use crate::sim::DIVERGENCE_LIMIT_M;
use crate::stiffness::MeshStiffness;

mod pair;
pub use pair::Kernel;

/// A boundary law compiled.
#[derive(Debug, Clone, PartialEq)]
enum Applied {
    None,
    Torque(f64),
    /// A co-simulation's torque input extrapolated linearly: `x0 + slope (t - t0)`.
    Ramp {
        t0: f64,
        x0: f64,
        slope: f64,
    },
    Schedule(Vec<[f64; 2]>),
    Motor {
        t0: f64,
        w0: f64,
    },
    Quadratic(f64),
    Speed,
}

impl Applied {
    /// The torque at time `t` and absolute speed `w` (0 for a prescribed body: its torque is
    /// the reaction).
    #[inline]
    fn torque(&self, t: f64, w: f64) -> f64 {
        match self {
            Applied::None | Applied::Speed => 0.0,
            Applied::Torque(x) => *x,
            Applied::Ramp { t0, x0, slope } => x0 + slope * (t - t0),
            Applied::Motor { t0, w0 } => t0 * (1.0 - w / w0),
            Applied::Quadratic(c) => -c * w * w.abs(),
            Applied::Schedule(pts) => schedule_at(pts, t),
        }
    }
}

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

/// Linear interpolation in a schedule, held beyond its ends.
fn schedule_at(pts: &[[f64; 2]], t: f64) -> f64 {
    let j = pts.partition_point(|p| p[0] <= t);
    if j == 0 {
        return pts.first().map_or(0.0, |p| p[1]);
    }
    if j == pts.len() {
        return pts[j - 1][1];
    }
    let ([t0, y0], [t1, y1]) = (pts[j - 1], pts[j]);
    y0 + (y1 - y0) * (t - t0) / (t1 - t0)
}

#[derive(Debug, Clone, PartialEq)]
struct CShaft {
    i: usize,
    j: usize,
    k: f64,
    c: f64,
}

#[derive(Debug, Clone)]
struct CMesh {
    a: usize,
    b: usize,
    ra: f64,
    rb: f64,
    /// Half backlash, m.
    half_b: f64,
    /// Damping coefficient, N s/m.
    c: f64,
    damp_separated: bool,
    /// Teeth of the driving gear.
    teeth: f64,
    driver_angle: bool,
    stiffness: MeshStiffness,
}

impl CMesh {
    #[inline(always)]
    fn beta(&self, x: f64) -> f64 {
        crate::model::beta(x, self.half_b)
    }

    #[inline(always)]
    fn damping(&self, x: f64) -> f64 {
        if self.damp_separated || x.abs() > self.half_b {
            self.c
        } else {
            0.0
        }
    }

    #[inline(always)]
    fn region(&self, x: f64) -> i8 {
        (x > self.half_b) as i8 - (x < -self.half_b) as i8
    }
}

/// How many multiply-adds of a cached map one unit of six-stage work (an element of the
/// train, per stage) is worth, as measured: beyond it, RK5 steps take the six stages.
const MAP_WORK_RATIO: usize = 20;

/// A validated train compiled into the constants its equations of motion use.
#[derive(Debug, Clone)]
pub struct TrainModel {
    cfg: TrainConfig,
    n: usize,
    inertia: Vec<f64>,
    /// 1/J for free bodies, 0 for bodies at prescribed speed.
    inv_j: Vec<f64>,
    ratio: Vec<f64>,
    applied: Vec<Applied>,
    shafts: Vec<CShaft>,
    meshes: Vec<CMesh>,
    /// Whether every boundary law is affine in the state, every mesh phase nominal and the
    /// train small enough for a map to be cheaper than six stages (the RK5 step may then use
    /// the cached affine maps).
    affine: bool,
    /// The paper's pair this train is, compiled, if it is one (the pair kernel, `pair.rs`).
    pair: Option<Arc<crate::model::Model>>,
}

impl TrainModel {
    /// Validates `cfg` and compiles it.
    pub fn new(cfg: &TrainConfig) -> Result<TrainModel, ConfigError> {
        cfg.validate()?;
        Self::compile(cfg)
    }

    /// The paper's pair `cfg` as a train ([`TrainConfig::from_pair`]), validated by the pair's
    /// own rules ([`Config::validate`](crate::Config::validate), so that it takes exactly the
    /// configurations the pair takes and names their fields as the pair does) and compiled for
    /// the pair kernel: a simulation of it steps the pair's solvers ([`Kernel::Pair`]).
    pub fn from_pair(cfg: &crate::Config) -> Result<TrainModel, ConfigError> {
        let pair = Arc::new(crate::model::Model::new(cfg)?);
        let mut model = Self::compile(&TrainConfig::from_pair(cfg))?;
        model.pair = Some(pair);
        Ok(model)
    }

    /// Compiles a validated train.
    fn compile(cfg: &TrainConfig) -> Result<TrainModel, ConfigError> {
        let t = &cfg.train;
        let n = t.body.len();
        let inertia: Vec<f64> = t.body.iter().map(|b| b.inertia_kg_m2).collect();
        let applied: Vec<Applied> = t
            .body
            .iter()
            .map(|b| match &b.boundary {
                None => Applied::None,
                Some(bc) => match bc.law {
                    Law::Torque => Applied::Torque(bc.torque_n_m.unwrap_or(0.0)),
                    Law::Schedule => Applied::Schedule(bc.schedule.clone()),
                    Law::Motor => Applied::Motor {
                        t0: bc.stall_torque_n_m.unwrap_or(0.0),
                        w0: bc.no_load_speed_rad_s.unwrap_or(1.0),
                    },
                    Law::Quadratic => Applied::Quadratic(bc.coefficient_n_m_s2.unwrap_or(0.0)),
                    Law::Speed => Applied::Speed,
                },
            })
            .collect();
        let inv_j = inertia
            .iter()
            .zip(&applied)
            .map(|(j, a)| if *a == Applied::Speed { 0.0 } else { 1.0 / j })
            .collect();
        let idx = |name: &str| t.body_index(name).unwrap_or(0);
        let shafts = t
            .shaft
            .iter()
            .map(|s| {
                let (i, j) = (idx(&s.from), idx(&s.to));
                let c = s.damping_coefficient(inertia[i], inertia[j]);
                CShaft {
                    i,
                    j,
                    k: s.stiffness_n_m_rad,
                    c,
                }
            })
            .collect();
        let meshes = t
            .mesh
            .iter()
            .map(|m| {
                let stage = m.stage();
                let d = stage.derived();
                let (a, b) = (idx(&m.driver), idx(&m.driven));
                let (ra, rb) = (m.gear.base_radius_pinion_m, m.gear.base_radius_gear_m);
                let c = match m.mesh.damping_basis {
                    DampingBasis::GearInertias => d.damping_n_s_m,
                    DampingBasis::SystemInertias => {
                        let me = 1.0 / (ra * ra / inertia[a] + rb * rb / inertia[b]);
                        2.0 * m.mesh.damping_ratio * (m.mesh.mean_stiffness_n_m * me).sqrt()
                    }
                };
                CMesh {
                    a,
                    b,
                    ra,
                    rb,
                    half_b: d.half_backlash_m,
                    c,
                    damp_separated: m.mesh.damping_when == DampingWhen::Always,
                    teeth: f64::from(m.gear.teeth_pinion),
                    driver_angle: m.phase == PhaseSource::DriverAngle,
                    stiffness: MeshStiffness::new(&stage),
                }
            })
            .collect();
        // The cached map costs (2 n + 5 meshes) x 2 n multiply-adds a step, the six stages a
        // few tens of operations per body, shaft and mesh each: past some 28 bodies of a
        // chain of stages the six stages are cheaper (measured with the chains of
        // `train_bench`, ns per step by maps and by six stages: 24 bodies 1650 and 1860,
        // 32 bodies 4020 and 2310, 48 bodies 17 400 and 6070).
        let map_work = (2 * n + 5 * t.mesh.len()) * 2 * n;
        let stage_work = 6 * (n + t.shaft.len() + t.mesh.len());
        let affine = applied
            .iter()
            .all(|a| !matches!(a, Applied::Schedule(_) | Applied::Quadratic(_)))
            && t.mesh.iter().all(|m| m.phase == PhaseSource::Nominal)
            && map_work <= MAP_WORK_RATIO * stage_work;
        Ok(TrainModel {
            affine,
            pair: pair::pair_model(cfg),
            ratio: t.ratios()?,
            cfg: cfg.clone(),
            n,
            inertia,
            inv_j,
            applied,
            shafts,
            meshes,
        })
    }

    /// The description this model was built from.
    pub fn config(&self) -> &TrainConfig {
        &self.cfg
    }

    /// The work of one solver step, in units of a body or mesh stepped once: bodies + meshes
    /// for RK5 and the reference mode, bodies cubed for the exact solver (dense maps). The
    /// bound of one call is [`crate::schema::MAX_ADVANCE_WORK`].
    pub fn step_work(&self) -> f64 {
        self.cfg.step_work()
    }

    /// Number of bodies.
    pub fn bodies(&self) -> usize {
        self.n
    }

    /// Number of meshes.
    pub fn meshes(&self) -> usize {
        self.meshes.len()
    }

    /// Number of shafts.
    pub fn shafts(&self) -> usize {
        self.shafts.len()
    }

    /// Every body's nominal speed per unit input speed.
    pub fn ratios(&self) -> &[f64] {
        &self.ratio
    }

    /// Half backlash of mesh `m`, m.
    pub fn half_backlash_m(&self, m: usize) -> f64 {
        self.meshes[m].half_b
    }

    /// The stiffness table of mesh `m`.
    pub fn stiffness(&self, m: usize) -> &MeshStiffness {
        &self.meshes[m].stiffness
    }

    /// Damping coefficient of mesh `m`, N s/m.
    pub fn mesh_damping_n_s_m(&self, m: usize) -> f64 {
        self.meshes[m].c
    }

    /// Whether body `i` is free to move (not at prescribed speed).
    pub(super) fn is_free(&self, i: usize) -> bool {
        self.inv_j[i] != 0.0
    }

    /// The bodies and radii mesh `g` couples: `(a, r_a, b, r_b)` with `x = r_a theta_a -
    /// r_b theta_b`.
    pub(super) fn mesh_coupling(&self, g: usize) -> (usize, f64, usize, f64) {
        let m = &self.meshes[g];
        (m.a, m.ra, m.b, m.rb)
    }

    /// The equations `y' = A y + c` of the state `y = (theta, theta')` at input speed `speed`
    /// with mesh `g` in stiffness segment `segments[g]` and contact region `regions[g]` (for a
    /// model whose laws are affine; bodies at prescribed speed keep zero rows).
    pub(super) fn affine_system(
        &self,
        speed: f64,
        segments: &[usize],
        regions: &[i8],
    ) -> (DMatrix<f64>, DVector<f64>) {
        let n = self.n;
        let mut k = DMatrix::<f64>::zeros(n, n);
        let mut c = DMatrix::<f64>::zeros(n, n);
        let mut t = DVector::<f64>::zeros(n);
        let coupling = |i: usize, ci: f64, j: usize, cj: f64| {
            let mut v = DVector::<f64>::zeros(n);
            v[i] += ci;
            v[j] -= cj;
            v
        };
        for s in &self.shafts {
            let v = coupling(s.i, 1.0, s.j, 1.0);
            let vv = &v * v.transpose();
            k += s.k * &vv;
            c += s.c * vv;
        }
        for (g, mesh) in self.meshes.iter().enumerate() {
            let r = regions[g];
            let v = coupling(mesh.a, mesh.ra, mesh.b, mesh.rb);
            let vv = &v * v.transpose();
            if r != 0 {
                let kk = mesh.stiffness.segments()[segments[g]].k_n_m;
                k += kk * &vv;
                // k (x - r b): the offset is a constant torque r b k g on the bodies.
                t += (kk * f64::from(r) * mesh.half_b) * &v;
            }
            if r != 0 || mesh.damp_separated {
                c += mesh.c * vv;
            }
        }
        for (i, law) in self.applied.iter().enumerate() {
            match law {
                Applied::Torque(x) => t[i] += x,
                Applied::Motor { t0, w0 } => {
                    t[i] += t0 * (1.0 - self.ratio[i] * speed / w0);
                    c[(i, i)] += t0 / w0;
                }
                _ => {}
            }
        }
        // theta' = F theta' (F selects the free bodies), theta'' = -M^-1 (K theta + C theta') +
        // M^-1 T, with M^-1 zero on bodies at prescribed speed.
        let inv_m = DMatrix::from_diagonal(&DVector::from_column_slice(&self.inv_j));
        let free = DMatrix::from_diagonal(&DVector::from_iterator(
            n,
            self.inv_j.iter().map(|&x| if x != 0.0 { 1.0 } else { 0.0 }),
        ));
        let mut a = DMatrix::<f64>::zeros(2 * n, 2 * n);
        a.view_mut((0, n), (n, n)).copy_from(&free);
        a.view_mut((n, 0), (n, n)).copy_from(&(-&inv_m * &k));
        a.view_mut((n, n), (n, n)).copy_from(&(-&inv_m * &c));
        let mut cv = DVector::<f64>::zeros(2 * n);
        cv.rows_mut(n, n).copy_from(&(&inv_m * &t));
        (a, cv)
    }

    /// Mesh frequency of mesh `m` at input speed `omega`, Hz.
    pub fn mesh_frequency_hz(&self, m: usize, omega_rad_s: f64) -> f64 {
        let g = &self.meshes[m];
        g.teeth * self.ratio[g.a] * omega_rad_s / TAU
    }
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

/// The right-hand side over one step.
struct Rhs<'a> {
    m: &'a TrainModel,
    t0: f64,
    speed: f64,
    phase0: &'a [f64],
    fm: &'a [f64],
    theta_a0: &'a [f64],
    hints: &'a mut [usize],
    torque: &'a mut [f64],
    /// Every mesh's stiffness at the start of the step, used throughout when `frozen` (the
    /// reference mode's sub-steps end at a switch at the latest, so no stage belongs past it).
    k_start: &'a [f64],
    frozen: bool,
}

impl Rhs<'_> {
    /// The phase of mesh `g` at `tau` into the step with driver deviation `theta_a`.
    #[inline(always)]
    fn phase(&self, g: usize, tau: f64, theta_a: f64) -> f64 {
        let mesh = &self.m.meshes[g];
        let mut p = self.phase0[g] + self.fm[g] * tau;
        if mesh.driver_angle {
            p += mesh.teeth * (theta_a - self.theta_a0[g]) / TAU;
        }
        p - p.floor()
    }
}

impl DynSystem for Rhs<'_> {
    fn rhs(&mut self, tau: f64, y: &[f64], dy: &mut [f64]) {
        let m = self.m;
        let n = m.n;
        let (th, om) = (&y[..n], &y[n..2 * n]);
        self.torque.fill(0.0);
        let mut diss = 0.0;
        for s in &m.shafts {
            let d = th[s.i] - th[s.j];
            let dv = om[s.i] - om[s.j];
            let t = s.k * d + s.c * dv;
            self.torque[s.i] -= t;
            self.torque[s.j] += t;
            diss += s.c * dv * dv;
        }
        for (g, mesh) in m.meshes.iter().enumerate() {
            let k = if self.frozen {
                self.k_start[g]
            } else {
                let p = self.phase(g, tau, th[mesh.a]);
                mesh.stiffness.lookup(p, &mut self.hints[g])
            };
            let x = mesh.ra * th[mesh.a] - mesh.rb * th[mesh.b];
            let v = mesh.ra * om[mesh.a] - mesh.rb * om[mesh.b];
            let c = mesh.damping(x);
            let f = k * mesh.beta(x) + c * v;
            self.torque[mesh.a] -= mesh.ra * f;
            self.torque[mesh.b] += mesh.rb * f;
            diss += c * v * v;
        }
        let t = self.t0 + tau;
        let mut power = 0.0;
        for i in 0..n {
            let w = m.ratio[i] * self.speed + om[i];
            if m.inv_j[i] == 0.0 {
                // The reaction that holds the body at its nominal speed.
                power -= self.torque[i] * w;
                dy[i] = 0.0;
                dy[n + i] = 0.0;
            } else {
                let ta = m.applied[i].torque(t, w);
                power += ta * w;
                dy[i] = om[i];
                dy[n + i] = (self.torque[i] + ta) * m.inv_j[i];
            }
        }
        dy[2 * n] = power;
        dy[2 * n + 1] = diss;
    }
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

    /// Deviations in static equilibrium at time 0 and rest: the linear problem of every mesh
    /// in the contact its static force points to, solved by least squares (a train free to
    /// turn has a rigid mode; unbalanced torques have no static state and only their balanced
    /// part is taken), repeated until the contacts agree with the deflections.
    fn static_equilibrium(&self) -> Vec<f64> {
        let m = &*self.model;
        let n = m.n;
        let free: Vec<usize> = (0..n).filter(|&i| m.inv_j[i] != 0.0).collect();
        if free.is_empty() {
            return vec![0.0; n];
        }
        let torques: Vec<f64> = (0..n).map(|i| m.applied[i].torque(0.0, 0.0)).collect();
        // Contact state per mesh: None = linear (no backlash) for the first solve.
        let mut contact: Vec<Option<i8>> = vec![None; m.meshes.len()];
        let mut theta = vec![0.0; n];
        for _ in 0..12 {
            let mut kk = DMatrix::<f64>::zeros(n, n);
            let mut rhs = DVector::<f64>::from_vec(torques.clone());
            for s in &m.shafts {
                for (a, b, sg) in [
                    (s.i, s.i, 1.0),
                    (s.j, s.j, 1.0),
                    (s.i, s.j, -1.0),
                    (s.j, s.i, -1.0),
                ] {
                    kk[(a, b)] += sg * s.k;
                }
            }
            for (g, mesh) in m.meshes.iter().enumerate() {
                let s = match contact[g] {
                    Some(0) => continue,
                    Some(s) => f64::from(s),
                    None => 0.0,
                };
                let k = mesh.stiffness.at(0.0);
                let v = [(mesh.a, mesh.ra), (mesh.b, -mesh.rb)];
                for (i, ci) in v {
                    for (j, cj) in v {
                        kk[(i, j)] += k * ci * cj;
                    }
                    // k (x - s b): the offset moves to the right-hand side.
                    rhs[i] += k * s * mesh.half_b * ci;
                }
            }
            let kf = DMatrix::from_fn(free.len(), free.len(), |r, c| kk[(free[r], free[c])]);
            let rf = DVector::from_fn(free.len(), |r, _| rhs[free[r]]);
            let scale = kf.amax().max(f64::MIN_POSITIVE);
            let Ok(sol) = kf.svd(true, true).solve(&rf, 1e-12 * scale) else {
                break;
            };
            theta = vec![0.0; n];
            for (r, &i) in free.iter().enumerate() {
                theta[i] = sol[r];
            }
            // The first, linear solve gives each mesh's static force direction (its flank);
            // later ones check the contacts against the deflections.
            let linear = contact.iter().all(Option::is_none);
            let next: Vec<Option<i8>> = m
                .meshes
                .iter()
                .map(|g| {
                    let x = g.ra * theta[g.a] - g.rb * theta[g.b];
                    Some(if linear {
                        (x > 0.0) as i8 - (x < 0.0) as i8
                    } else {
                        g.region(x)
                    })
                })
                .collect();
            if next == contact {
                break;
            }
            contact = next;
        }
        if theta.iter().all(|t| t.is_finite()) {
            theta
        } else {
            vec![0.0; n]
        }
    }

    /// The compiled model.
    pub fn model(&self) -> &TrainModel {
        &self.model
    }

    /// The current state.
    pub fn state(&self) -> &TrainState {
        &self.state
    }

    /// Starts keeping the energy ledger, from zero now ([`TrainSim::ledger`]). Steps then take
    /// RK5's six stages with the two energy integrals (no cached affine maps): slower, the
    /// same motion to round-off.
    pub fn track_energy(&mut self) {
        // The pair's solvers keep no ledger: the generic kernel takes over from here.
        self.leave_pair();
        self.track_energy = true;
        self.state.ledger = Ledger::default();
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

    /// Sets the input speed, rad/s (finite, |speed| <= [`crate::schema::MAX_SPEED_RAD_S`]). The deviations
    /// carry over, so every body's actual speed jumps with its nominal one; the mesh phases
    /// do not jump.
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

    /// Mesh frequency of mesh `m` at the current speed, Hz.
    pub fn mesh_frequency_hz(&self, m: usize) -> f64 {
        self.fm[m]
    }

    fn kinetic_energy_j(&self) -> f64 {
        let m = &self.model;
        (0..m.n)
            .map(|i| {
                let w = m.ratio[i] * self.speed + self.state.rate_rad_s[i];
                0.5 * m.inertia[i] * w * w
            })
            .sum()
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
        if let Some(p) = self.pair_sim() {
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
        if let Some(p) = self.pair_sim() {
            return p.mesh_stiffness();
        }
        self.model.meshes[g].stiffness.at(self.state.mesh_phase[g])
    }

    /// DTE of mesh `g` now, m.
    #[inline]
    pub fn dte_m(&self, g: usize) -> f64 {
        if let Some(p) = self.pair_sim() {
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
    fn check_body_torque_ramp(&self, i: usize, torque: f64, slope: f64) -> Result<(), SimError> {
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
        let old = std::mem::replace(&mut self.state, state);
        if let Err(e) = self.check() {
            self.state = old;
            return Err(bad(format!("the state is out of range: {e}")));
        }
        self.exact.regions.clear();
        Ok(())
    }

    /// The stiffness segment index of every mesh at the current phases.
    fn segments_now(&mut self) -> Vec<usize> {
        let m = &self.model;
        (0..m.meshes.len())
            .map(|g| {
                m.meshes[g]
                    .stiffness
                    .lookup(self.state.mesh_phase[g], &mut self.hints[g]);
                self.hints[g]
            })
            .collect()
    }

    /// One RK5 step of length `h` from the current state; `land[g]`, when set, is the phase
    /// mesh `g` ends on exactly (a switch the reference mode cut the step at).
    fn rk5_substep(&mut self, h: f64, land: Option<(usize, f64)>) {
        let frozen = self.model.cfg.solver.method == Method::Reference;
        let TrainSim {
            model,
            state: s,
            speed,
            fm,
            hints,
            y,
            work,
            torque,
            theta_a0,
            k_before,
            ..
        } = self;
        let m = &**model;
        let n = m.n;
        y[..n].copy_from_slice(&s.angle_rad);
        y[n..2 * n].copy_from_slice(&s.rate_rad_s);
        y[2 * n] = 0.0;
        y[2 * n + 1] = 0.0;
        for (g, mesh) in m.meshes.iter().enumerate() {
            theta_a0[g] = s.angle_rad[mesh.a];
            k_before[g] = mesh.stiffness.lookup(s.mesh_phase[g], &mut hints[g]);
        }
        let mut rhs = Rhs {
            m,
            t0: s.time_s,
            speed: *speed,
            phase0: &s.mesh_phase,
            fm,
            theta_a0,
            hints,
            torque,
            k_start: k_before,
            frozen,
        };
        dp5_step_dyn(&mut rhs, y, h, work);
        s.angle_rad.copy_from_slice(&y[..n]);
        s.rate_rad_s.copy_from_slice(&y[n..2 * n]);
        s.ledger.boundary_work_j += y[2 * n];
        s.ledger.dissipated_j += y[2 * n + 1];
        for (g, mesh) in m.meshes.iter().enumerate() {
            let mut p = s.mesh_phase[g] + fm[g] * h;
            if mesh.driver_angle {
                p += mesh.teeth * (s.angle_rad[mesh.a] - theta_a0[g]) / TAU;
            }
            if let Some((lg, lp)) = land {
                if lg == g {
                    p = lp;
                }
            }
            let p = wrap_phase(p, &mut s.mesh_cycles[g]);
            s.mesh_phase[g] = p;
            let k_after = mesh.stiffness.lookup(p, &mut hints[g]);
            if k_after != k_before[g] {
                let x = mesh.ra * s.angle_rad[mesh.a] - mesh.rb * s.angle_rad[mesh.b];
                s.ledger.switch_work_j += 0.5 * (k_after - k_before[g]) * mesh.beta(x).powi(2);
            }
        }
        s.time_s += h;
    }

    /// The RK5 step of length `h` by its cell's cached affine map (see `affine.rs`), when the
    /// model's laws are affine, the ledger is not kept and every stage stays in its contact
    /// region. Returns false, changing nothing, otherwise.
    fn affine_step(&mut self, h: f64) -> bool {
        if !self.model.affine || self.track_energy || self.driven {
            return false;
        }
        let m = &*self.model;
        let s = &mut self.state;
        let key = &mut self.cell_key;
        key.clear();
        let mut staged = false;
        for (g, mesh) in m.meshes.iter().enumerate() {
            let p0 = s.mesh_phase[g];
            mesh.stiffness.lookup(p0, &mut self.hints[g]);
            let seg = mesh.stiffness.segments()[self.hints[g]];
            let p1 = p0 + self.fm[g] * h;
            let x = mesh.ra * s.angle_rad[mesh.a] - mesh.rb * s.angle_rad[mesh.b];
            let region = mesh.region(x);
            if p1 >= seg.start && p1 < seg.end {
                super::affine::push_mesh_key(key, self.hints[g], region);
            } else {
                // Across a switch: each stage's segment at its own instant, as the six-stage
                // step looks it up (`Rhs::phase`).
                let mut hint = self.hints[g];
                let stages = crate::rk5::STAGE_NODES.map(|c| {
                    let p = p0 + self.fm[g] * (c * h);
                    mesh.stiffness.lookup(p - p.floor(), &mut hint);
                    hint
                });
                super::affine::push_stage_key(key, &stages, region);
                staged = true;
            }
        }
        let Some(i) = self.cache.cell(m, h, self.speed, key, staged) else {
            return false;
        };
        if !self.cache.apply(m, i, &mut s.angle_rad, &mut s.rate_rad_s) {
            return false;
        }
        for g in 0..m.meshes.len() {
            s.mesh_phase[g] = wrap_phase(s.mesh_phase[g] + self.fm[g] * h, &mut s.mesh_cycles[g]);
        }
        s.time_s += h;
        true
    }

    /// The contact region of every mesh now.
    fn regions(&self) -> Vec<i8> {
        let m = &self.model;
        (0..m.meshes.len())
            .map(|g| m.meshes[g].region(self.dte_m(g)))
            .collect()
    }

    /// Reference integration over `dt`: RK5 sub-steps of `step / reference_substeps`, cut at
    /// every stiffness switch of every mesh (the nominal ones exactly on the switch phase, those
    /// following the driver's angle by bisection) and at every backlash crossing of every mesh
    /// (by bisection), so that each sub-step sees a smooth right-hand side.
    fn advance_reference(&mut self, dt: f64) {
        let h_max = self.step_s() / f64::from(self.model.cfg.solver.reference_substeps);
        let mut remaining = dt;
        while remaining > h_max * 1e-12 {
            let mut h = remaining.min(h_max);
            let mut land = None;
            let segs = self.segments_now();
            for (g, mesh) in self.model.meshes.iter().enumerate() {
                if mesh.driver_angle || self.fm[g] == 0.0 {
                    continue;
                }
                let seg = mesh.stiffness.segments()[segs[g]];
                let p = self.state.mesh_phase[g];
                let (to_switch, end) = if self.fm[g] > 0.0 {
                    ((seg.end - p) / self.fm[g], seg.end)
                } else {
                    ((p - seg.start) / -self.fm[g], seg.start - 1e-15)
                };
                if to_switch <= h {
                    h = to_switch;
                    land = Some((g, end));
                }
            }
            let start = (self.state.clone(), self.hints.clone());
            let r0 = self.regions();
            self.rk5_substep(h, land);
            let changed = |sim: &mut TrainSim| {
                let segs_now = sim.segments_now();
                let da = sim
                    .model
                    .meshes
                    .iter()
                    .enumerate()
                    .any(|(g, mesh)| mesh.driver_angle && segs_now[g] != segs[g]);
                da || sim.regions() != r0
            };
            if changed(self) {
                let (mut lo, mut hi) = (0.0, h);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    (self.state, self.hints) = start.clone();
                    self.rk5_substep(mid, None);
                    if changed(self) {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                (self.state, self.hints) = start;
                self.rk5_substep(hi, if hi == h { land } else { None });
                h = hi;
            }
            remaining -= h;
        }
    }

    fn check(&self) -> Result<(), SimError> {
        let s = &self.state;
        // A NaN or an infinity anywhere makes the sum non-finite (one pass, no branches); a
        // finite sum of finite values can only overflow past 1e308, far beyond divergence.
        let sum: f64 = s
            .angle_rad
            .iter()
            .chain(&s.rate_rad_s)
            .map(|v| v.abs())
            .sum();
        let finite = sum.is_finite() && s.time_s.is_finite();
        let ok = finite
            && (0..self.model.meshes.len()).all(|g| self.dte_m(g).abs() < DIVERGENCE_LIMIT_M);
        if ok {
            Ok(())
        } else {
            Err(SimError::Diverged {
                time_s: s.time_s,
                speed_rpm: rad_s_to_rpm(self.speed),
            })
        }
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

    /// Advances by one step of length `h`.
    fn step_by(&mut self, h: f64) -> Result<(), SimError> {
        match self.model.cfg.solver.method {
            Method::Reference => self.advance_reference(h),
            Method::Exact => {
                let TrainSim {
                    model,
                    state: s,
                    speed,
                    fm,
                    hints,
                    exact,
                    ..
                } = self;
                let res = exact.step(
                    model,
                    h,
                    *speed,
                    fm,
                    &mut s.angle_rad,
                    &mut s.rate_rad_s,
                    &mut s.mesh_phase,
                    &mut s.mesh_cycles,
                    hints,
                );
                if let Err(left) = res {
                    // Too many events in one step: finish it by RK5 and read the contact
                    // regions afresh.
                    self.exact.fallbacks += 1;
                    self.exact.regions.clear();
                    let t = self.state.time_s;
                    self.rk5_substep(left, None);
                    self.state.time_s = t;
                }
                self.state.time_s += h;
            }
            _ => {
                if !self.affine_step(h) {
                    self.six_stage_steps += 1;
                    self.rk5_substep(h, None)
                }
            }
        }
        self.state.nominal_angle_rad += self.speed * h;
        self.check()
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
        self.check_work(n as f64, "steps", n as f64)?;
        if let Some(done) = self.pair_steps(n) {
            return done;
        }
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }
}
