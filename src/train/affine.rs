//! The RK5 step of a train by its affine map, as the pair's RK5 stepper does it.
//!
//! While every mesh stays in one stiffness segment and one contact region, and every boundary
//! law is affine in the state (none, constant torque, motor curve, prescribed speed), the
//! train's equations are `y' = A y + c` with constant `A` and `c`, so one RK5 step is the affine
//! map `y1 = M y0 + g` ([`crate::rk5::dp5_affine`]). The maps are cached per cell (every mesh's
//! segment and region) for the current step and speed; a step uses its cell's map when every
//! stage state of every mesh lies in the cell's region (checked by the stages' own maps), and the
//! six-stage evaluation otherwise. Both are the same RK5 step to round-off.

use nalgebra::{DMatrix, DVector};
use std::collections::HashMap;

use super::sim::TrainModel;

/// Most cells a cache holds before it starts afresh (memory stays bounded however the contacts
/// wander).
const MAX_CELLS: usize = 4096;

/// Cells of a piecewise-linear train, keyed by every mesh's stiffness segment and contact
/// region, with the one used last checked first (most steps stay in it) and at most
/// [`MAX_CELLS`] kept (then it starts afresh: memory stays bounded however the contacts wander).
#[derive(Debug, Clone)]
pub(super) struct Cells<C> {
    cells: Vec<C>,
    index: HashMap<Vec<u32>, usize>,
    key: Vec<u32>,
    last: usize,
}

impl<C> Default for Cells<C> {
    fn default() -> Self {
        Cells {
            cells: Vec::new(),
            index: HashMap::new(),
            key: Vec::new(),
            last: 0,
        }
    }
}

impl<C> Cells<C> {
    /// Forgets every cell.
    pub(super) fn clear(&mut self) {
        self.cells.clear();
        self.index.clear();
    }

    /// The index of the cell of `segments` and `regions`, built by `build` on first use.
    pub(super) fn find(
        &mut self,
        segments: &[usize],
        regions: &[i8],
        build: impl FnOnce() -> C,
    ) -> usize {
        let code = |s: usize, r: i8| s as u32 * 3 + (r + 1) as u32;
        let same = self.last < self.cells.len()
            && self.key.len() == segments.len()
            && self
                .key
                .iter()
                .zip(segments.iter().zip(regions))
                .all(|(k, (s, r))| *k == code(*s, *r));
        if same {
            return self.last;
        }
        self.key.clear();
        self.key
            .extend(segments.iter().zip(regions).map(|(s, r)| code(*s, *r)));
        if let Some(&i) = self.index.get(&self.key) {
            self.last = i;
            return i;
        }
        if self.cells.len() >= MAX_CELLS {
            self.clear();
        }
        self.index.insert(self.key.clone(), self.cells.len());
        self.cells.push(build());
        self.last = self.cells.len() - 1;
        self.last
    }
}

impl<C> std::ops::Index<usize> for Cells<C> {
    type Output = C;
    fn index(&self, i: usize) -> &C {
        &self.cells[i]
    }
}

/// One cell's step map.
#[derive(Debug, Clone)]
pub(super) struct Cell {
    /// One map for the whole step, `z = map y0 + off`: rows `5 g + i` are the DTE of mesh g at
    /// stage i + 2 (to check the regions), the last `2 n` rows the new state `y1`.
    map: DMatrix<f64>,
    off: DVector<f64>,
    /// The bodies free to move: the map acts on their angles then their rates only (bodies at
    /// prescribed speed keep zero deviations).
    free: Vec<usize>,
    /// Per mesh, the region the cell assumes (-1, 0, 1).
    regions: Vec<i8>,
}

/// The cache of a simulation.
#[derive(Debug, Clone, Default)]
pub(super) struct StepCache {
    h: f64,
    speed: f64,
    cells: Cells<Cell>,
    y0: DVector<f64>,
    z: DVector<f64>,
}

impl StepCache {
    /// The map of the cell of `segments` and `regions` for a step `h` at input speed `speed`,
    /// built on first use.
    pub(super) fn cell(
        &mut self,
        m: &TrainModel,
        h: f64,
        speed: f64,
        segments: &[usize],
        regions: &[i8],
    ) -> usize {
        if self.h != h || self.speed != speed {
            self.h = h;
            self.speed = speed;
            self.cells.clear();
        }
        self.cells
            .find(segments, regions, || build(m, h, speed, segments, regions))
    }

    /// Applies cell `i` (from [`StepCache::cell`]) to the state (angles then rates) when every
    /// stage of every mesh stays in the cell's region, writing the result back; returns false,
    /// changing nothing, otherwise.
    pub(super) fn apply(
        &mut self,
        m: &TrainModel,
        i: usize,
        angle: &mut [f64],
        rate: &mut [f64],
    ) -> bool {
        let c = &self.cells[i];
        let nf = c.free.len();
        if self.y0.len() != 2 * nf || self.z.len() != c.off.len() {
            self.y0 = DVector::zeros(2 * nf);
            self.z = DVector::zeros(c.off.len());
        }
        let y0 = self.y0.as_mut_slice();
        for (k, &b) in c.free.iter().enumerate() {
            y0[k] = angle[b];
            y0[nf + k] = rate[b];
        }
        // z = off + map y0, column by column over contiguous slices: nalgebra's generic `gemv`
        // walks dynamic matrices with run-time strides one scalar at a time, which costs this
        // hot step several times what the vectorised columns do.
        // Row blocks of eight: each block's sums stay in registers over all the columns, added
        // in column order as one column at a time would (the same sums, bit for bit).
        let z = self.z.as_mut_slice();
        let rows = z.len();
        let map = c.map.as_slice();
        let y = self.y0.as_slice();
        let off = c.off.as_slice();
        let mut r = 0;
        const BLOCK: usize = 8;
        while r + BLOCK <= rows {
            let mut acc = [0.0; BLOCK];
            acc.copy_from_slice(&off[r..r + BLOCK]);
            for (k, &yk) in y.iter().enumerate() {
                let col = &map[k * rows + r..k * rows + r + BLOCK];
                for (a, &m) in acc.iter_mut().zip(col) {
                    *a += m * yk;
                }
            }
            z[r..r + BLOCK].copy_from_slice(&acc);
            r += BLOCK;
        }
        for i in r..rows {
            let mut a = off[i];
            for (k, &yk) in y.iter().enumerate() {
                a += map[k * rows + i] * yk;
            }
            z[i] = a;
        }
        let z = self.z.as_slice();
        let nm = c.regions.len();
        let stages = (z.len() - 2 * nf) / nm.max(1);
        for (g, &r) in c.regions.iter().enumerate() {
            let b = m.half_backlash_m(g);
            let inside = z[g * stages..(g + 1) * stages].iter().all(|&x| match r {
                1 => x > b,
                -1 => x < -b,
                _ => x.abs() <= b,
            });
            if !inside {
                return false;
            }
        }
        let y1 = &z[nm * stages..];
        for (k, &b) in c.free.iter().enumerate() {
            angle[b] = y1[k];
            rate[b] = y1[nf + k];
        }
        true
    }
}

/// The cell's affine system `y' = A y + c` and its RK5 step map.
fn build(m: &TrainModel, h: f64, speed: f64, segments: &[usize], regions: &[i8]) -> Cell {
    let (a, c) = m.affine_system(speed, segments, regions);
    let (map, g, stages) = crate::rk5::dp5_affine(&a, &c, h);
    let n = m.bodies();
    let nm = regions.len();
    let rows = nm * stages.len();
    let mut map_all = DMatrix::<f64>::zeros(rows + 2 * n, 2 * n);
    let mut off = DVector::<f64>::zeros(rows + 2 * n);
    for gi in 0..nm {
        // x = r_a theta_a - r_b theta_b: the row of the DTE over the state.
        let mut dte = DVector::<f64>::zeros(2 * n);
        let (a_idx, ra, b_idx, rb) = m.mesh_coupling(gi);
        dte[a_idx] += ra;
        dte[b_idx] -= rb;
        for (i, (s, v)) in stages.iter().enumerate() {
            let r = gi * stages.len() + i;
            map_all.row_mut(r).copy_from(&(dte.transpose() * s));
            off[r] = dte.dot(v);
        }
    }
    map_all.rows_mut(rows, 2 * n).copy_from(&map);
    off.rows_mut(rows, 2 * n).copy_from(&g);
    // Keep the free bodies' columns, and rows of the stage checks and the free bodies' state.
    let free: Vec<usize> = (0..n).filter(|&i| m.is_free(i)).collect();
    let cols: Vec<usize> = free
        .iter()
        .copied()
        .chain(free.iter().map(|i| n + i))
        .collect();
    let keep: Vec<usize> = (0..rows).chain(cols.iter().map(|c| rows + c)).collect();
    Cell {
        map: map_all.select_rows(&keep).select_columns(&cols),
        off: off.select_rows(&keep),
        free,
        regions: regions.to_vec(),
    }
}
