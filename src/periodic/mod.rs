//! Periodic steady states beyond sweeping: shooting on the mesh period, Floquet multipliers,
//! pseudo-arclength continuation in speed (following folds around), and the linear parametric
//! stability chart of the piecewise-constant k(t).
//!
//! The one-period map P takes the state (x, x') at mesh phase 0 to the state one (or `period`)
//! mesh cycles later, computed with the exact event-driven solver, so P is accurate to
//! round-off even across contact loss. A periodic orbit is a fixed point of P; its monodromy
//! matrix (the Jacobian of P, by central differences of the exact map) gives the Floquet
//! multipliers: all inside the unit circle = stable; one leaving through +1 = fold (the jump
//! speeds of up/down sweeps), through -1 = period doubling, a complex pair = Neimark-Sacker.
//!
//! Unknowns are scaled: X = (x - b - F/k_m) / (F/k_m), V = x' / (omega_n F/k_m), L = rpm / 1000,
//! so that all three are of order one.

use crate::error::SimError;
use crate::params::{rpm_to_rad_s, Config, Method};
use crate::sim::exact::closed_form::{Piece, Side};
use crate::sim::{Simulation, State};
use crate::ConfigError;

mod maps;

pub use maps::{design_map, linear_multipliers, stability_chart, ChartAxis, ChartCell, DesignCell};

/// Floquet multiplier, real and imaginary part.
pub type Multiplier = (f64, f64);

/// One periodic orbit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orbit {
    /// Input speed, rpm.
    pub rpm: f64,
    /// Period, mesh cycles.
    pub period: u32,
    /// DTE at mesh phase 0, m.
    pub x0_m: f64,
    /// DTE rate at mesh phase 0, m/s.
    pub v0_m_s: f64,
    /// Peak-to-peak DTE over the orbit, m.
    pub p2p_m: f64,
    /// AC RMS DTE over the orbit (mean removed), m.
    pub rms_m: f64,
    /// Mean DTE, m.
    pub mean_m: f64,
    /// Floquet multipliers.
    pub multipliers: [Multiplier; 2],
    /// The continuation could not follow the branch to this orbit and restarted here from a
    /// simulated transient (a gap before this point: a grazing or a jump it could not pass).
    pub after_gap: bool,
}

impl Orbit {
    /// Largest multiplier modulus.
    pub fn spectral_radius(&self) -> f64 {
        self.multipliers
            .iter()
            .map(|&(re, im)| re.hypot(im))
            .fold(0.0, f64::max)
    }

    /// Stable: every multiplier strictly inside the unit circle.
    pub fn stable(&self) -> bool {
        self.spectral_radius() < 1.0
    }
}

/// Kinds of bifurcation found along a branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BifurcationKind {
    /// Saddle-node: the branch turns back in speed (a multiplier passes +1).
    Fold,
    /// A real multiplier passes -1: a period-2 orbit branches off.
    PeriodDoubling,
    /// A complex pair leaves the unit circle: a quasi-periodic orbit branches off.
    NeimarkSacker,
}

impl BifurcationKind {
    /// The name used in CSV files.
    pub fn name(self) -> &'static str {
        match self {
            BifurcationKind::Fold => "fold",
            BifurcationKind::PeriodDoubling => "period_doubling",
            BifurcationKind::NeimarkSacker => "neimark_sacker",
        }
    }
}

/// A bifurcation located between two branch points (linear interpolation of its test function).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bifurcation {
    /// Speed, rpm.
    pub rpm: f64,
    /// Kind.
    pub kind: BifurcationKind,
    /// Peak-to-peak DTE there, m (interpolated).
    pub p2p_m: f64,
}

/// A continued branch.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Branch {
    /// Orbits in arclength order.
    pub points: Vec<Orbit>,
    /// Bifurcations in arclength order.
    pub bifurcations: Vec<Bifurcation>,
    /// Newton iterations spent, for reporting.
    pub newton_iterations: u64,
    /// Evaluations of the one-period map.
    pub map_evaluations: u64,
    /// Whether the branch reached the end of the speed range.
    pub complete: bool,
}

/// How to continue.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuationOptions {
    /// First speed, rpm (the branch starts at the orbit reached from rest there).
    pub rpm_from: f64,
    /// Last speed, rpm.
    pub rpm_to: f64,
    /// Period of the orbits, mesh cycles (1 = period-one, 2 = period-two).
    pub period: u32,
    /// First arclength step (scaled units).
    pub ds: f64,
    /// Largest arclength step.
    pub ds_max: f64,
    /// Smallest arclength step before giving up.
    pub ds_min: f64,
    /// Largest speed step, rpm (keeps flat stretches resolved).
    pub max_rpm_step: f64,
    /// Most branch points.
    pub max_points: usize,
}

impl Default for ContinuationOptions {
    fn default() -> Self {
        ContinuationOptions {
            rpm_from: 500.0,
            rpm_to: 6500.0,
            period: 1,
            ds: 0.02,
            ds_max: 0.2,
            ds_min: 1e-6,
            max_rpm_step: 25.0,
            max_points: 20_000,
        }
    }
}

const NEWTON_TOL: f64 = 1e-10;
const FD_STEP: f64 = 1e-6;

/// The one-period map of a configuration, by the exact solver.
pub struct Shooter {
    sim: Simulation,
    /// Offset and scale of x (m), scale of v (m/s).
    x_off: f64,
    x_scale: f64,
    v_scale: f64,
    teeth: f64,
    evaluations: u64,
}

impl Shooter {
    /// A shooter for `cfg` (the solver method is forced to exact).
    pub fn new(cfg: &Config) -> Result<Shooter, ConfigError> {
        crate::teeth::require_identical(cfg, "periodic orbits")?;
        let mut cfg = cfg.clone();
        cfg.solver.method = Method::Exact;
        let sim = Simulation::new(&cfg)?;
        let d = cfg.derived();
        let x_scale = d.static_deflection_m.max(1e-12);
        Ok(Shooter {
            sim,
            x_off: d.half_backlash_m + d.static_deflection_m,
            x_scale,
            v_scale: x_scale * std::f64::consts::TAU * d.natural_frequency_hz,
            teeth: f64::from(cfg.gear.teeth_pinion),
            evaluations: 0,
        })
    }

    /// Mesh period at `rpm`, s.
    pub fn mesh_period_s(&self, rpm: f64) -> f64 {
        60.0 / (rpm * self.teeth)
    }

    fn physical(&self, y: [f64; 2]) -> (f64, f64) {
        (self.x_off + self.x_scale * y[0], self.v_scale * y[1])
    }

    fn scaled(&self, x: f64, v: f64) -> [f64; 2] {
        [(x - self.x_off) / self.x_scale, v / self.v_scale]
    }

    fn start(&mut self, rpm: f64, x: f64, v: f64) -> Result<(), SimError> {
        self.sim.set_speed_rad_s(rpm_to_rad_s(rpm))?;
        self.sim.set_state(State {
            time_s: 0.0,
            dte_m: x,
            dte_velocity_m_s: v,
            rigid_kg_m: 0.0,
            rigid_rate_kg_m_s: 0.0,
            mesh_phase: 0.0,
            mesh_cycles: 0,
        })
    }

    /// P: the scaled state `period` mesh cycles after `y` at speed `rpm`.
    pub fn map(&mut self, y: [f64; 2], rpm: f64, period: u32) -> Result<[f64; 2], SimError> {
        self.evaluations += 1;
        let (x, v) = self.physical(y);
        self.start(rpm, x, v)?;
        self.sim
            .advance(f64::from(period) * self.mesh_period_s(rpm))?;
        let s = self.sim.state();
        Ok(self.scaled(s.dte_m, s.dte_velocity_m_s))
    }

    /// The residual P(y) - y and its Jacobian with respect to (X, V, L) by central differences.
    fn residual_jacobian(
        &mut self,
        y: [f64; 3],
        period: u32,
    ) -> Result<([f64; 2], [[f64; 3]; 2]), SimError> {
        let g = |s: &mut Shooter, y: [f64; 3]| -> Result<[f64; 2], SimError> {
            let p = s.map([y[0], y[1]], 1000.0 * y[2], period)?;
            Ok([p[0] - y[0], p[1] - y[1]])
        };
        let r = g(self, y)?;
        let mut j = [[0.0; 3]; 2];
        for k in 0..3 {
            let h = FD_STEP * (1.0 + y[k].abs());
            let (mut yp, mut ym) = (y, y);
            yp[k] += h;
            ym[k] -= h;
            let (gp, gm) = (g(self, yp)?, g(self, ym)?);
            for i in 0..2 {
                j[i][k] = (gp[i] - gm[i]) / (2.0 * h);
            }
        }
        Ok((r, j))
    }

    /// Converges to the periodic orbit at fixed `rpm` from the scaled guess `y` (Newton on
    /// P(y) = y with the monodromy matrix).
    pub fn solve_at(
        &mut self,
        rpm: f64,
        period: u32,
        mut y: [f64; 2],
    ) -> Result<Option<[f64; 2]>, SimError> {
        for _ in 0..30 {
            let (r, j) = self.residual_jacobian([y[0], y[1], rpm / 1000.0], period)?;
            let a = [[j[0][0], j[0][1]], [j[1][0], j[1][1]]];
            let Some(d) = solve2(a, [-r[0], -r[1]]) else {
                return Ok(None);
            };
            // Damped step: the map is only piecewise smooth across contact loss.
            let n = d[0].hypot(d[1]);
            let s = if n > 1.0 { 1.0 / n } else { 1.0 };
            y = [y[0] + s * d[0], y[1] + s * d[1]];
            if n < NEWTON_TOL && r[0].abs().max(r[1].abs()) < 1e3 * NEWTON_TOL {
                return Ok(Some(y));
            }
        }
        Ok(None)
    }

    /// The orbit through scaled `y` at `rpm`: statistics over one period (400 samples per mesh
    /// cycle) and Floquet multipliers.
    pub fn orbit(&mut self, rpm: f64, period: u32, y: [f64; 2]) -> Result<Orbit, SimError> {
        let (_, j) = self.residual_jacobian([y[0], y[1], rpm / 1000.0], period)?;
        self.orbit_with(rpm, period, y, j)
    }

    /// [`Shooter::orbit`] with the residual's Jacobian at `y` already computed.
    fn orbit_with(
        &mut self,
        rpm: f64,
        period: u32,
        y: [f64; 2],
        j: [[f64; 3]; 2],
    ) -> Result<Orbit, SimError> {
        let m = [[j[0][0] + 1.0, j[0][1]], [j[1][0], j[1][1] + 1.0]];
        let (x0, v0) = self.physical(y);
        self.start(rpm, x0, v0)?;
        let n = 400 * period as usize;
        let dt = f64::from(period) * self.mesh_period_s(rpm) / n as f64;
        // Sums about x0 keep the variance free of the cancellation of x^2 ~ (b + F/k)^2.
        let (mut lo, mut hi, mut sum, mut sum2) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0.0);
        for _ in 0..n {
            self.sim.advance(dt)?;
            let x = self.sim.state().dte_m;
            lo = lo.min(x);
            hi = hi.max(x);
            sum += x - x0;
            sum2 += (x - x0) * (x - x0);
        }
        let shift = sum / n as f64;
        let mean = x0 + shift;
        let var = (sum2 / n as f64 - shift * shift).max(0.0);
        Ok(Orbit {
            rpm,
            period,
            x0_m: x0,
            v0_m_s: v0,
            p2p_m: hi - lo,
            rms_m: var.sqrt(),
            mean_m: mean,
            multipliers: eigenvalues2(m),
            after_gap: false,
        })
    }

    /// The scaled state at mesh phase 0 after `cycles` mesh cycles at `rpm` from the scaled
    /// state `y` (a sweep's speed step).
    pub fn settle_from(
        &mut self,
        y: [f64; 2],
        rpm: f64,
        cycles: u32,
    ) -> Result<[f64; 2], SimError> {
        let (x, v) = self.physical(y);
        self.start(rpm, x, v)?;
        self.sim
            .advance(f64::from(cycles) * self.mesh_period_s(rpm))?;
        let s = *self.sim.state();
        Ok(self.scaled(s.dte_m, s.dte_velocity_m_s))
    }

    /// The scaled state at mesh phase 0 after `cycles` mesh cycles from static equilibrium at
    /// `rpm` (a starting guess on the branch a sweep would find).
    pub fn settle(&mut self, rpm: f64, cycles: u32) -> Result<[f64; 2], SimError> {
        // Scaled (0, 0) is the static equilibrium b + F/k_m at rest.
        self.settle_from([0.0, 0.0], rpm, cycles)
    }
}

/// Solves the 2 x 2 system a x = b (None if singular).
fn solve2(a: [[f64; 2]; 2], b: [f64; 2]) -> Option<[f64; 2]> {
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    if det.abs() < 1e-300 || !det.is_finite() {
        return None;
    }
    Some([
        (b[0] * a[1][1] - a[0][1] * b[1]) / det,
        (a[0][0] * b[1] - b[0] * a[1][0]) / det,
    ])
}

/// Solves the 3 x 3 system a x = b by Cramer's rule (None if singular).
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det3 = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det3(a);
    if d.abs() < 1e-300 || !d.is_finite() {
        return None;
    }
    let mut x = [0.0; 3];
    for (k, xk) in x.iter_mut().enumerate() {
        let mut m = a;
        for i in 0..3 {
            m[i][k] = b[i];
        }
        *xk = det3(m) / d;
    }
    Some(x)
}

/// Eigenvalues of a real 2 x 2 matrix.
fn eigenvalues2(m: [[f64; 2]; 2]) -> [Multiplier; 2] {
    let tr = m[0][0] + m[1][1];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let disc = 0.25 * tr * tr - det;
    if disc >= 0.0 {
        let r = disc.sqrt();
        [(0.5 * tr + r, 0.0), (0.5 * tr - r, 0.0)]
    } else {
        let i = (-disc).sqrt();
        [(0.5 * tr, i), (0.5 * tr, -i)]
    }
}

/// The tangent of the branch: the null vector of the 2 x 3 Jacobian, unit length.
fn tangent(j: [[f64; 3]; 2]) -> [f64; 3] {
    let (a, b) = (j[0], j[1]);
    let t = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    let n = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
    [t[0] / n, t[1] / n, t[2] / n]
}

/// Follows the periodic orbits of `cfg` in speed by pseudo-arclength continuation from the
/// orbit reached from rest at `opts.rpm_from`, around folds, until the speed leaves
/// `[rpm_from, rpm_to]`. Stability and bifurcations come from the Floquet multipliers.
pub fn continue_branch(cfg: &Config, opts: &ContinuationOptions) -> Result<Branch, SimError> {
    let mut sh = Shooter::new(cfg).map_err(SimError::Config)?;
    let period = opts.period.max(1);
    let guess = sh.settle(opts.rpm_from, 400 * period)?;
    let y0 = sh
        .solve_at(opts.rpm_from, period, guess)?
        .ok_or_else(|| SimError::BadInput {
            name: "rpm_from",
            value: opts.rpm_from,
            reason: "no periodic orbit converged at the start speed".into(),
        })?;
    let y = [y0[0], y0[1], opts.rpm_from / 1000.0];
    let (_, j) = sh.residual_jacobian(y, period)?;
    let mut t = tangent(j);
    let dir = if opts.rpm_to >= opts.rpm_from {
        1.0
    } else {
        -1.0
    };
    if t[2] * dir < 0.0 {
        t = [-t[0], -t[1], -t[2]];
    }
    let first = sh.orbit_with(opts.rpm_from, period, y0, j)?;
    run(&mut sh, opts, period, y, t, first, None)
}

/// Switches at a period doubling of a period-`n` branch to the period-`2n` branch born there and
/// continues it (both ways from the bifurcation, the direction whose first step converges to an
/// orbit that is not the period-`n` one).
pub fn switch_at_period_doubling(
    cfg: &Config,
    branch: &Branch,
    at: &Bifurcation,
    opts: &ContinuationOptions,
) -> Result<Option<Branch>, SimError> {
    if at.kind != BifurcationKind::PeriodDoubling {
        return Ok(None);
    }
    let Some(i) = branch.points.windows(2).position(|w| {
        let (lo, hi) = (w[0].rpm.min(w[1].rpm), w[0].rpm.max(w[1].rpm));
        (lo..=hi).contains(&at.rpm)
    }) else {
        return Ok(None);
    };
    let mut sh = Shooter::new(cfg).map_err(SimError::Config)?;
    let o = branch.points[i];
    let n = o.period;
    let y = sh.scaled(o.x0_m, o.v0_m_s);
    // Refine the period-n orbit at the bifurcation speed and take the eigenvector of the
    // multiplier nearest -1.
    let Some(y) = sh.solve_at(at.rpm, n, y)? else {
        return Ok(None);
    };
    let (_, j) = sh.residual_jacobian([y[0], y[1], at.rpm / 1000.0], n)?;
    let m = [[j[0][0] + 1.0, j[0][1]], [j[1][0], j[1][1] + 1.0]];
    let mu = eigenvalues2(m)
        .iter()
        .map(|&(re, _)| re)
        .min_by(|a, b| (a + 1.0).abs().total_cmp(&(b + 1.0).abs()))
        .unwrap_or(-1.0);
    let v = if (m[0][1]).abs() > (m[1][0]).abs() {
        [m[0][1], mu - m[0][0]]
    } else {
        [mu - m[1][1], m[1][0]]
    };
    let nv = v[0].hypot(v[1]);
    if nv.is_nan() || nv <= 0.0 {
        return Ok(None);
    }
    let v = [v[0] / nv, v[1] / nv];
    let first = sh.orbit(at.rpm, 2 * n, y)?;
    for sign in [1.0, -1.0] {
        let t = [sign * v[0], sign * v[1], 0.0];
        let mut o2 = *opts;
        o2.max_points = opts.max_points.min(4000);
        let b = run(
            &mut sh,
            &o2,
            2 * n,
            [y[0], y[1], at.rpm / 1000.0],
            t,
            first,
            Some(n),
        )?;
        // A genuine period-2n orbit differs from its image after n cycles.
        let genuine = b.points.get(1).is_some_and(|p| {
            let ys = sh.scaled(p.x0_m, p.v0_m_s);
            sh.map(ys, p.rpm, n)
                .is_ok_and(|q| (q[0] - ys[0]).hypot(q[1] - ys[1]) > 1e-6)
        });
        if genuine {
            return Ok(Some(b));
        }
    }
    Ok(None)
}

fn run(
    sh: &mut Shooter,
    opts: &ContinuationOptions,
    period: u32,
    mut y: [f64; 3],
    mut t: [f64; 3],
    first: Orbit,
    merge_period: Option<u32>,
) -> Result<Branch, SimError> {
    let mut branch = Branch::default();
    branch.points.push(first);
    let (lo, hi) = (
        opts.rpm_from.min(opts.rpm_to),
        opts.rpm_from.max(opts.rpm_to),
    );
    let mut ds = opts.ds;
    let dir = if opts.rpm_to >= opts.rpm_from {
        1.0
    } else {
        -1.0
    };
    // The point of the branch farthest along the speed range so far.
    let mut far = (y, 1000.0 * y[2]);
    while branch.points.len() < opts.max_points {
        // Keep each speed step under the cap.
        let step = ds.min(opts.max_rpm_step / 1000.0 / t[2].abs().max(1e-12));
        let yp = [y[0] + step * t[0], y[1] + step * t[1], y[2] + step * t[2]];
        let mut yc = yp;
        let mut converged = false;
        let mut iters = 0;
        for _ in 0..8 {
            iters += 1;
            branch.newton_iterations += 1;
            let (r, j) = sh.residual_jacobian(yc, period)?;
            let arc = t[0] * (yc[0] - yp[0]) + t[1] * (yc[1] - yp[1]) + t[2] * (yc[2] - yp[2]);
            let Some(d) = solve3([j[0], j[1], t], [-r[0], -r[1], -arc]) else {
                break;
            };
            yc = [yc[0] + d[0], yc[1] + d[1], yc[2] + d[2]];
            if !yc.iter().all(|v| v.is_finite()) || yc[2] <= 0.0 {
                break;
            }
            let dn = d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if dn < 1e-9 && r[0].abs().max(r[1].abs()) < 1e-7 {
                converged = true;
                break;
            }
        }
        if !converged {
            ds *= 0.5;
            if ds >= opts.ds_min {
                continue;
            }
            // Stuck (a grazing of the backlash boundary makes the map non-smooth): restart a
            // speed step beyond the farthest point reached, from the orbit a sweep would reach.
            let r = restart(sh, opts, period, far, dir)?;
            if !resume(r, (&mut y, &mut t, &mut far), &mut branch, &mut ds, opts) {
                break;
            }
            continue;
        }
        let (_, j) = sh.residual_jacobian(yc, period)?;
        let mut tn = tangent(j);
        if tn[0] * t[0] + tn[1] * t[1] + tn[2] * t[2] < 0.0 {
            tn = [-tn[0], -tn[1], -tn[2]];
        }
        let orbit = sh.orbit_with(1000.0 * yc[2], period, [yc[0], yc[1]], j)?;
        let last = *branch.points.last().expect("the start point");
        // The first step off a branch switch starts with a zero speed component: no fold there.
        if branch.points.len() > 1 || merge_period.is_none() {
            detect(&last, &orbit, t[2], tn[2], &mut branch.bifurcations);
        }
        branch.points.push(orbit);
        t = tn;
        y = yc;
        // A period-2n branch ends where it merges back into a period-n one (another period
        // doubling): beyond, it would retrace the period-n orbits.
        if let Some(n) = merge_period {
            let ys = [y[0], y[1]];
            let q = sh.map(ys, 1000.0 * y[2], n)?;
            if branch.points.len() > 3 && (q[0] - ys[0]).hypot(q[1] - ys[1]) < 1e-5 {
                break;
            }
        }
        if iters <= 3 {
            ds = (ds * 1.5).min(opts.ds_max);
        }
        let rpm = 1000.0 * y[2];
        if (rpm - far.1) * dir > 0.0 {
            far = (y, rpm);
        }
        if rpm > hi || rpm < lo {
            if (dir > 0.0 && rpm > hi) || (dir < 0.0 && rpm < lo) {
                branch.complete = true;
                break;
            }
            // The branch turned back out of the range: go on beyond its farthest point.
            let r = restart(sh, opts, period, far, dir)?;
            if !resume(r, (&mut y, &mut t, &mut far), &mut branch, &mut ds, opts) {
                break;
            }
        }
    }
    branch.map_evaluations = sh.evaluations;
    Ok(branch)
}

/// A restart point, its tangent and its orbit.
type Restart = ([f64; 3], [f64; 3], Orbit);

/// Takes a restart into the running continuation (point, tangent, farthest point, step); false
/// when there is none and the branch ends.
fn resume(
    r: Option<Restart>,
    (y, t, far): (&mut [f64; 3], &mut [f64; 3], &mut ([f64; 3], f64)),
    branch: &mut Branch,
    ds: &mut f64,
    opts: &ContinuationOptions,
) -> bool {
    let Some((yr, tr, orbit)) = r else {
        return false;
    };
    (*y, *t) = (yr, tr);
    *far = (yr, orbit.rpm);
    branch.points.push(orbit);
    *ds = opts.ds;
    true
}

/// A new start `max_rpm_step` beyond `far` (scaled state, rpm): settle from its state at the new
/// speed as a sweep step would, converge, and return the point, its tangent and its orbit
/// (marked as after a gap). None when beyond the range or nothing converges.
fn restart(
    sh: &mut Shooter,
    opts: &ContinuationOptions,
    period: u32,
    far: ([f64; 3], f64),
    dir: f64,
) -> Result<Option<Restart>, SimError> {
    let (lo, hi) = (
        opts.rpm_from.min(opts.rpm_to),
        opts.rpm_from.max(opts.rpm_to),
    );
    let rpm = far.1 + dir * opts.max_rpm_step;
    if rpm > hi || rpm < lo {
        return Ok(None);
    }
    let guess = sh.settle_from([far.0[0], far.0[1]], rpm, 200 * period)?;
    let Some(yr) = sh.solve_at(rpm, period, guess)? else {
        return Ok(None);
    };
    let y = [yr[0], yr[1], rpm / 1000.0];
    let (_, j) = sh.residual_jacobian(y, period)?;
    let mut t = tangent(j);
    if t[2] * dir < 0.0 {
        t = [-t[0], -t[1], -t[2]];
    }
    let mut orbit = sh.orbit_with(rpm, period, yr, j)?;
    orbit.after_gap = true;
    Ok(Some((y, t, orbit)))
}

/// Appends `b` unless it repeats the last bifurcation of its kind (within 0.5 rpm).
fn push(out: &mut Vec<Bifurcation>, b: Bifurcation) {
    if !out
        .iter()
        .rev()
        .find(|o| o.kind == b.kind)
        .is_some_and(|o| (o.rpm - b.rpm).abs() < 0.5)
    {
        out.push(b);
    }
}

fn detect(a: &Orbit, b: &Orbit, ta: f64, tb: f64, out: &mut Vec<Bifurcation>) {
    let lerp = |fa: f64, fb: f64| {
        let s = if fa == fb { 0.5 } else { fa / (fa - fb) };
        (
            a.rpm + s * (b.rpm - a.rpm),
            a.p2p_m + s * (b.p2p_m - a.p2p_m),
        )
    };
    // A sign change of the speed component of the tangent; below 1e-4 on both sides it is the
    // round-off of a branch leaving a period doubling vertically, not a turn.
    if ta * tb < 0.0 && ta.abs().max(tb.abs()) > 1e-4 {
        let (rpm, p2p_m) = lerp(ta, tb);
        push(
            out,
            Bifurcation {
                rpm,
                kind: BifurcationKind::Fold,
                p2p_m,
            },
        );
    }
    // Period doubling: the smallest real multiplier passes -1.
    let real_min = |o: &Orbit| {
        if o.multipliers[0].1 == 0.0 {
            Some(o.multipliers[0].0.min(o.multipliers[1].0) + 1.0)
        } else {
            None
        }
    };
    if let (Some(fa), Some(fb)) = (real_min(a), real_min(b)) {
        if fa * fb < 0.0 {
            let (rpm, p2p_m) = lerp(fa, fb);
            push(
                out,
                Bifurcation {
                    rpm,
                    kind: BifurcationKind::PeriodDoubling,
                    p2p_m,
                },
            );
        }
    }
    // Neimark-Sacker: a complex pair crosses the unit circle.
    if a.multipliers[0].1 != 0.0 && b.multipliers[0].1 != 0.0 {
        let (fa, fb) = (a.spectral_radius() - 1.0, b.spectral_radius() - 1.0);
        if fa * fb < 0.0 {
            let (rpm, p2p_m) = lerp(fa, fb);
            push(
                out,
                Bifurcation {
                    rpm,
                    kind: BifurcationKind::NeimarkSacker,
                    p2p_m,
                },
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_solvers() {
        let x = solve3(
            [[2.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 4.0]],
            [3.0, 5.0, 5.0],
        )
        .unwrap();
        for (a, b) in x.iter().zip([1.0, 1.0, 1.0]) {
            assert!((a - b).abs() < 1e-14);
        }
        let e = eigenvalues2([[0.0, -1.0], [1.0, 0.0]]);
        assert_eq!(e, [(0.0, 1.0), (0.0, -1.0)]);
        let t = tangent([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        assert_eq!(t, [0.0, 0.0, 1.0]);
    }
}
