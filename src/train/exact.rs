//! The exact solver for gear trains: between events the train is linear with constant
//! coefficients, so each piece is a matrix exponential.
//!
//! With every boundary law affine (none, constant torque, motor curve, prescribed speed) and
//! every mesh phase nominal, the equations of the free bodies' state `y = (theta, theta')` are
//! `y' = A y + c` while every mesh stays in one stiffness segment and one contact region (a
//! *cell*). Augmented with a constant component, `z = (y, 1)` obeys `z' = Ã z`, so
//! `z(t + tau) = exp(Ã tau) z(t)`. Per cell the map of a whole sample step, `exp(Ã h)`, is
//! computed once (nalgebra's Padé exponential) and cached; pieces shorter than a step (up to an
//! event, or from one to the step's end) apply `exp(Ã tau)` to the state by its Taylor series
//! in rates scaled by the step (`theta' h`), where `||Ã h||` is of order `omega_max h <= 1`.
//!
//! Events: a stiffness switch of any mesh falls at a known time (the nominal phase reaches the
//! segment's end; the phase lands exactly on it); a backlash crossing of any mesh is found
//! where the DTE leaves the region of the cell, or where the cubic through the DTE and its rate
//! at both ends of the piece crosses a boundary (a grazing touch inside one step), and then
//! located by Newton's method on the exact solution inside the bracket, to round-off. Each
//! mesh's contact region is state of the solver, set at each crossing by the side the DTE goes
//! to, so a DTE within round-off of a boundary does not chatter between cells.
//!
//! Limits: a step with more than [`MAX_EVENTS_PER_STEP`] events (a DTE resting on a boundary)
//! finishes by the RK5 step instead (counted in [`super::TrainSim::exact_fallbacks`]). Trains
//! with incommensurate mesh frequencies are not periodic, and no steady-state skip is tried:
//! every step is propagated.

use nalgebra::{DMatrix, DVector};

use super::affine::Cells;
use super::sim::{wrap_phase, TrainModel};

/// Most events one sample step may hold before it finishes by the RK5 step.
pub const MAX_EVENTS_PER_STEP: usize = 256;

/// A cell's scaled augmented system and its step map.
#[derive(Debug, Clone)]
struct Cell {
    /// `Ã h` in scaled coordinates (`theta`, `theta' h`, 1).
    ah: DMatrix<f64>,
    /// `exp(Ã h)`.
    step: DMatrix<f64>,
    /// `exp(Ã h j / GRID)` for j = 1..GRID-1: a piece of any length is one of these times a
    /// short Taylor series.
    grid: Vec<DMatrix<f64>>,
    /// The value the constant component takes in this cell (the forcing column's size).
    unit: f64,
}

/// Sub-divisions of a step whose maps a cell keeps.
const GRID: usize = 16;

/// The exact stepper of a train simulation: its cells and the meshes' contact regions.
#[derive(Debug, Clone, Default)]
pub(super) struct Exact {
    h: f64,
    speed: f64,
    cells: Cells<Cell>,
    /// Every mesh's contact region (-1, 0, 1), or empty when it is to be read from the state.
    pub(super) regions: Vec<i8>,
    free: Vec<usize>,
    /// Per mesh: the positions of its driver and driven gear among the free bodies, with radii.
    mesh_at: Vec<(Option<usize>, f64, Option<usize>, f64)>,
    /// Whether `next` was overwritten since the piece's end state was computed.
    dirty: bool,
    z: DVector<f64>,
    z1: DVector<f64>,
    term: DVector<f64>,
    next: DVector<f64>,
    /// Scratch: every mesh's stiffness segment.
    segments: Vec<usize>,
    /// Steps finished by RK5 after too many events.
    pub(super) fallbacks: u64,
}

/// `out = m x` for a column-major `m` over contiguous columns (see `affine.rs` on why not
/// nalgebra's generic `gemv`).
fn mul_into(m: &DMatrix<f64>, x: &DVector<f64>, out: &mut DVector<f64>) {
    let o = out.as_mut_slice();
    o.fill(0.0);
    let rows = o.len();
    for (col, &xj) in m.as_slice().chunks_exact(rows).zip(x.as_slice()) {
        if xj != 0.0 {
            for (oi, &mij) in o.iter_mut().zip(col) {
                *oi += mij * xj;
            }
        }
    }
}

/// A piece's outcome.
struct Piece {
    /// Length, s.
    tau: f64,
    /// Mesh whose switch ends it, with the phase it lands on.
    land: Option<(usize, f64)>,
    /// Mesh whose crossing ends it, with its new region.
    cross: Option<(usize, i8)>,
}

impl Exact {
    /// Forgets every cell (the model's torques changed).
    pub(super) fn forget(&mut self) {
        self.h = f64::NAN;
        self.cells.clear();
        self.regions.clear();
    }

    /// Makes the state vector's layout for `m`; clears every cache.
    fn layout(&mut self, m: &TrainModel) {
        self.free = (0..m.bodies()).filter(|&i| m.is_free(i)).collect();
        self.mesh_at = (0..m.meshes())
            .map(|g| {
                let (a, ra, b, rb) = m.mesh_coupling(g);
                let pos = |body: usize| self.free.iter().position(|&f| f == body);
                (pos(a), ra, pos(b), rb)
            })
            .collect();
        let n = 2 * self.free.len() + 1;
        for v in [&mut self.z, &mut self.z1, &mut self.term, &mut self.next] {
            *v = DVector::zeros(n);
        }
        // A cell holds `ah`, `step` and the grid's maps, n x n each.
        self.cells
            .budget((GRID + 1) * n * n * std::mem::size_of::<f64>());
    }

    fn cell(&mut self, m: &TrainModel, segments: &[usize]) -> usize {
        let Exact {
            cells,
            regions,
            free,
            h,
            speed,
            ..
        } = self;
        let (h, speed) = (*h, *speed);
        cells.find(segments, regions, || {
            let (a, c) = m.affine_system(speed, segments, regions);
            let n = m.bodies();
            let nf = free.len();
            // Scaled state (theta, theta' h, 1): Ã_s h = D Ã D^-1 h with D = diag(1, h, 1).
            let rows: Vec<usize> = free
                .iter()
                .copied()
                .chain(free.iter().map(|i| n + i))
                .collect();
            let d = DVector::from_iterator(
                rows.len(),
                rows.iter().map(|&r| if r < n { 1.0 } else { h }),
            );
            let scaled = DMatrix::from_diagonal(&d)
                * a.select_rows(&rows).select_columns(&rows)
                * DMatrix::from_diagonal(&d.map(|x| 1.0 / x))
                * h;
            let mut ah = DMatrix::<f64>::zeros(2 * nf + 1, 2 * nf + 1);
            ah.view_mut((0, 0), (2 * nf, 2 * nf)).copy_from(&scaled);
            // The forcing column, scaled to unit size and the constant component carrying its
            // size instead: the exponential's round-off is relative to the matrix's norm, and
            // a tiny column would lose its own digits.
            let forcing = c.select_rows(&rows).component_mul(&d) * h;
            let unit = forcing.amax();
            let unit = if unit > 0.0 { unit } else { 1.0 };
            ah.view_mut((0, 2 * nf), (2 * nf, 1))
                .copy_from(&(forcing / unit));
            let step = ah.clone().exp();
            let first = (&ah / GRID as f64).exp();
            let mut grid = vec![first.clone()];
            for _ in 2..GRID {
                let next = &first * grid.last().expect("not empty");
                grid.push(next);
            }
            Cell {
                ah,
                step,
                grid,
                unit,
            }
        })
    }

    /// `next = exp(Ã tau) z`: the cell's map of the grid point below `tau` times the Taylor
    /// series (in the scaled coordinates) over the rest, at most a sixteenth of a step.
    fn propagate(&mut self, i: usize, tau: f64) {
        let s = (tau / self.h).clamp(0.0, 1.0);
        let j = ((s * GRID as f64).floor() as usize).min(GRID - 1);
        let r = s - j as f64 / GRID as f64;
        let Exact {
            cells,
            z,
            term,
            next,
            z1,
            ..
        } = self;
        let cell = &cells[i];
        let last = z.len() - 1;
        z[last] = cell.unit;
        next.copy_from(z);
        term.copy_from(z);
        for k in 1..40 {
            mul_into(&cell.ah, term, z1);
            let f = r / k as f64;
            for (t, x) in term.iter_mut().zip(z1.iter()) {
                *t = x * f;
            }
            *next += &*term;
            if term.amax() <= 1e-24 * next.amax() {
                break;
            }
        }
        if j > 0 {
            z1.copy_from(next);
            mul_into(&cell.grid[j - 1], z1, next);
        }
    }

    /// One sample step of length `h` from the simulation's state, event by event. Returns
    /// false (the state left where the events stopped) when more than
    /// [`MAX_EVENTS_PER_STEP`] events came: the caller finishes the step another way, over the
    /// returned time left.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn step(
        &mut self,
        m: &TrainModel,
        h: f64,
        speed: f64,
        fm: &[f64],
        angle: &mut [f64],
        rate: &mut [f64],
        phase: &mut [f64],
        cycles: &mut [i64],
        hints: &mut [usize],
    ) -> Result<(), f64> {
        if self.h != h || self.speed != speed || self.free.len() + 1 > self.z.len() {
            self.h = h;
            self.speed = speed;
            self.cells.clear();
            self.layout(m);
        }
        let nm = m.meshes();
        if self.regions.len() != nm {
            self.regions = (0..nm)
                .map(|g| {
                    let (a, ra, b, rb) = m.mesh_coupling(g);
                    region(ra * angle[a] - rb * angle[b], m.half_backlash_m(g))
                })
                .collect();
        }
        let nf = self.free.len();
        for (k, &b) in self.free.iter().enumerate() {
            self.z[k] = angle[b];
            self.z[nf + k] = rate[b] * h;
        }
        self.z[2 * nf] = 1.0;
        let mut segments = std::mem::take(&mut self.segments);
        segments.resize(nm, 0);
        let mut left = h;
        let mut events = 0usize;
        let result = loop {
            for g in 0..nm {
                m.stiffness(g).lookup(phase[g], &mut hints[g]);
                segments[g] = hints[g];
            }
            let i = self.cell(m, &segments);
            // `piece` leaves the state at its end in `next`.
            let piece = self.piece(m, i, left, fm, phase, &segments);
            std::mem::swap(&mut self.z, &mut self.next);
            for g in 0..nm {
                let mut p = phase[g] + fm[g] * piece.tau;
                if let Some((lg, lp)) = piece.land {
                    if lg == g {
                        p = lp;
                    }
                }
                phase[g] = wrap_phase(p, &mut cycles[g]);
            }
            if let Some((g, r)) = piece.cross {
                self.regions[g] = r;
            }
            left -= piece.tau;
            if piece.land.is_none() && piece.cross.is_none() {
                break Ok(());
            }
            events += 1;
            if events > MAX_EVENTS_PER_STEP {
                break Err(left);
            }
            if left <= 0.0 {
                break Ok(());
            }
        };
        for (k, &b) in self.free.iter().enumerate() {
            angle[b] = self.z[k];
            rate[b] = self.z[nf + k] / h;
        }
        self.segments = segments;
        result
    }

    /// The next piece from `z` in cell `i`: up to the first switch or crossing within `left`.
    fn piece(
        &mut self,
        m: &TrainModel,
        i: usize,
        left: f64,
        fm: &[f64],
        phase: &[f64],
        segments: &[usize],
    ) -> Piece {
        let mut tau = left;
        let mut land = None;
        for g in 0..m.meshes() {
            if fm[g] == 0.0 {
                continue;
            }
            let seg = m.stiffness(g).segments()[segments[g]];
            let (to, end) = if fm[g] > 0.0 {
                ((seg.end - phase[g]) / fm[g], seg.end)
            } else {
                ((phase[g] - seg.start) / -fm[g], seg.start - 1e-15)
            };
            // A switch within round-off of the step's end is left to the next step: the
            // sample then sees the stiffness its phase reads, as under RK5 and the pair's
            // solvers (a sample exactly on a switch is a convention, and one for all).
            if to <= tau && to < left * (1.0 - 1e-12) {
                tau = to.max(0.0);
                land = Some((g, end));
            }
        }
        self.end_state(i, tau);
        // Crossings within [0, tau]: the earliest over every mesh.
        let mut first: Option<(f64, usize, i8)> = None;
        for g in 0..m.meshes() {
            let b = m.half_backlash_m(g);
            let (x0, v0) = self.dte(g, &self.z);
            let (x1, v1) = self.dte(g, &self.next);
            let r = self.regions[g];
            let bounds: &[f64] = match r {
                1 => &[b],
                -1 => &[-b],
                _ => &[b, -b],
            };
            for &bnd in bounds {
                // Leaving the region: for the drive side x falls below b, back side x rises
                // above -b, separated x passes either.
                let outside = |x: f64| match r {
                    1 => x <= bnd,
                    -1 => x >= bnd,
                    _ => {
                        if bnd > 0.0 {
                            x > bnd
                        } else {
                            x < bnd
                        }
                    }
                };
                let bracket = if outside(x1) {
                    Some((0.0, tau))
                } else {
                    hermite_bracket(x0, v0, x1, v1, tau, &outside)
                };
                if let Some((lo, hi)) = bracket {
                    if first.is_some_and(|(t, _, _)| t <= lo) {
                        continue;
                    }
                    if let Some(t) = self.locate(i, g, bnd, lo, hi, &outside) {
                        let new = if r == 0 {
                            if bnd > 0.0 {
                                1
                            } else {
                                -1
                            }
                        } else {
                            0
                        };
                        if first.is_none_or(|(t0, _, _)| t < t0) {
                            first = Some((t, g, new));
                        }
                    }
                }
            }
        }
        match first {
            Some((t, g, new)) => {
                self.end_state(i, t);
                Piece {
                    tau: t,
                    land: None,
                    cross: Some((g, new)),
                }
            }
            None => {
                if self.dirty {
                    self.end_state(i, tau);
                }
                Piece {
                    tau,
                    land,
                    cross: None,
                }
            }
        }
    }

    /// `next = exp(Ã tau) z`: the cached step map for a whole step, the series otherwise.
    fn end_state(&mut self, i: usize, tau: f64) {
        if tau == self.h {
            let Exact { cells, z, next, .. } = self;
            let last = z.len() - 1;
            z[last] = cells[i].unit;
            mul_into(&cells[i].step, z, next);
        } else if tau == 0.0 {
            self.next.copy_from(&self.z);
        } else {
            self.propagate(i, tau);
        }
        self.dirty = false;
    }

    /// DTE and its rate of mesh `g` in the scaled state `v`.
    fn dte(&self, g: usize, v: &DVector<f64>) -> (f64, f64) {
        let (a, ra, b, rb) = self.mesh_at[g];
        let nf = self.free.len();
        let (mut x, mut xv) = (0.0, 0.0);
        if let Some(k) = a {
            x += ra * v[k];
            xv += ra * v[nf + k] / self.h;
        }
        if let Some(k) = b {
            x -= rb * v[k];
            xv -= rb * v[nf + k] / self.h;
        }
        (x, xv)
    }

    /// The first time in `(lo, hi]` where mesh `g`'s DTE is outside (`outside` true at `hi`,
    /// false at `lo`), by Newton's method on the exact solution kept inside the bracket,
    /// to a bracket of 1e-15 of the step. `None` if the bracket does not hold a crossing.
    #[allow(clippy::too_many_arguments)]
    fn locate(
        &mut self,
        i: usize,
        g: usize,
        bnd: f64,
        mut lo: f64,
        mut hi: f64,
        outside: &dyn Fn(f64) -> bool,
    ) -> Option<f64> {
        let at = |ex: &mut Exact, t: f64| {
            ex.propagate(i, t);
            ex.dirty = true;
            let n = std::mem::take(&mut ex.next);
            let xv = ex.dte(g, &n);
            ex.next = n;
            xv
        };
        let (xh, _) = at(self, hi);
        if !outside(xh) {
            return None;
        }
        // Newton's method kept inside the bracket (bisection where it would leave it or stall),
        // until the iterate moves by less than 1e-15 of the step.
        let tol = 1e-15 * self.h;
        let mut t = 0.5 * (lo + hi);
        let mut last_width = hi - lo;
        for _ in 0..200 {
            let (x, v) = at(self, t);
            if outside(x) {
                hi = t;
            } else {
                lo = t;
            }
            let newton = if v != 0.0 {
                t - (x - bnd) / v
            } else {
                f64::NAN
            };
            let width = hi - lo;
            let shrinking = width <= 0.5 * last_width;
            last_width = width;
            let next =
                if newton > lo && newton < hi && (shrinking || (newton - t).abs() < 0.25 * width) {
                    newton
                } else {
                    0.5 * (lo + hi)
                };
            if (next - t).abs() <= tol || width <= tol {
                break;
            }
            t = next;
        }
        // The converged iterate, when it is outside, is the crossing; else the crossing is
        // just past it (the inside end of the bracket): nudge across in doubling steps.
        if hi == t {
            return Some(hi);
        }
        let mut eps = tol;
        while hi - lo > 2.0 * tol {
            let t = lo + eps;
            if t >= hi {
                break;
            }
            let (x, _) = at(self, t);
            if outside(x) {
                return Some(t);
            }
            lo = t;
            eps *= 2.0;
        }
        Some(hi)
    }
}

/// A bracket `(lo, hi)` where the cubic Hermite interpolant of the DTE over `[0, tau]` (from
/// its values and rates at both ends) goes outside at an extremum inside, or `None`.
fn hermite_bracket(
    x0: f64,
    v0: f64,
    x1: f64,
    v1: f64,
    tau: f64,
    outside: &dyn Fn(f64) -> bool,
) -> Option<(f64, f64)> {
    if tau <= 0.0 {
        return None;
    }
    // p(s) = a s^3 + b s^2 + c s + d on s in [0, 1].
    let (m0, m1) = (tau * v0, tau * v1);
    let a = 2.0 * x0 + m0 - 2.0 * x1 + m1;
    let b = -3.0 * x0 - 2.0 * m0 + 3.0 * x1 - m1;
    let (c, d) = (m0, x0);
    let p = |s: f64| ((a * s + b) * s + c) * s + d;
    // Critical points: 3 a s^2 + 2 b s + c = 0.
    let mut crit = [f64::NAN; 2];
    if a.abs() > 1e-300 {
        let disc = b * b - 3.0 * a * c;
        if disc >= 0.0 {
            let q = -(b + b.signum() * disc.sqrt());
            crit = [q / (3.0 * a), if q != 0.0 { c / q } else { f64::NAN }];
        }
    } else if b.abs() > 1e-300 {
        crit[0] = -c / (2.0 * b);
    }
    let mut hits: Vec<f64> = crit
        .into_iter()
        .filter(|s| *s > 0.0 && *s < 1.0 && outside(p(*s)))
        .collect();
    hits.sort_by(f64::total_cmp);
    hits.first().map(|&s| (0.0, s * tau))
}

fn region(x: f64, b: f64) -> i8 {
    (x > b) as i8 - (x < -b) as i8
}
