//! Stepping a train on the generic kernel: the right-hand side, RK5 by six stages or by cached
//! affine maps (`affine.rs`), the reference mode's sub-steps cut at every event, the exact
//! solver's step (`exact.rs`), the divergence check, and the static equilibrium a simulation
//! starts from.
//!
//! Invariant: a step leaves every mesh phase in [0, 1) with its whole cycles counted, and the
//! state checked finite and within [`DIVERGENCE_LIMIT_M`].

use nalgebra::{DMatrix, DVector};
use std::f64::consts::TAU;

use super::{wrap_phase, TrainModel, TrainSim};
use crate::error::SimError;
use crate::params::{rad_s_to_rpm, Method};
use crate::rk5::{dp5_step_dyn, DynSystem};
use crate::sim::DIVERGENCE_LIMIT_M;

/// The right-hand side over one step.
pub(super) struct Rhs<'a> {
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
    /// Deviations in static equilibrium at time 0 and rest: the linear problem of every mesh
    /// in the contact its static force points to, solved by least squares (a train free to
    /// turn has a rigid mode; unbalanced torques have no static state and only their balanced
    /// part is taken), repeated until the contacts agree with the deflections.
    pub(super) fn static_equilibrium(&self) -> Vec<f64> {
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

    /// The stiffness segment index of every mesh at the current phases.
    pub(super) fn segments_now(&mut self) -> Vec<usize> {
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
    pub(super) fn rk5_substep(&mut self, h: f64, land: Option<(usize, f64)>) {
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
    pub(super) fn affine_step(&mut self, h: f64) -> bool {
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
                crate::train::affine::push_mesh_key(key, self.hints[g], region);
            } else {
                // Across a switch: each stage's segment at its own instant, as the six-stage
                // step looks it up (`Rhs::phase`).
                let mut hint = self.hints[g];
                let stages = crate::rk5::STAGE_NODES.map(|c| {
                    let p = p0 + self.fm[g] * (c * h);
                    mesh.stiffness.lookup(p - p.floor(), &mut hint);
                    hint
                });
                crate::train::affine::push_stage_key(key, &stages, region);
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
    pub(super) fn regions(&self) -> Vec<i8> {
        let m = &self.model;
        (0..m.meshes.len())
            .map(|g| m.meshes[g].region(self.dte_m(g)))
            .collect()
    }

    /// Reference integration over `dt`: RK5 sub-steps of `step / reference_substeps`, cut at
    /// every stiffness switch of every mesh (the nominal ones exactly on the switch phase, those
    /// following the driver's angle by bisection) and at every backlash crossing of every mesh
    /// (by bisection), so that each sub-step sees a smooth right-hand side.
    pub(super) fn advance_reference(&mut self, dt: f64) {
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

    pub(super) fn check(&self) -> Result<(), SimError> {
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

    /// Advances by one step of length `h`.
    pub(super) fn step_by(&mut self, h: f64) -> Result<(), SimError> {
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
}
