//! The RK5 step of a train by its affine map, as the pair's RK5 stepper does it.
//!
//! While every boundary law is affine in the state (none, constant torque, motor curve,
//! prescribed speed) and every mesh stays in one contact region, the train's equations are
//! `y' = A y + c` with `A` and `c` constant between stiffness switches, so one RK5 step is the
//! affine map `y1 = M y0 + g` ([`crate::rk5::dp5_affine`]). A step across switches (the mesh
//! phases are nominal, so their instants are known before the step) is affine too: each of
//! the six stages sees the stiffness of its own instant, as the six-stage evaluation looks it
//! up ([`crate::rk5::dp5_affine_staged`]). The maps are cached per cell (every mesh's segment
//! at every stage and its region, see [`push_stage_key`]) for the current step and speed; a
//! step uses its cell's map when every stage state of every mesh lies in the cell's region
//! (checked by the stages' own maps), and the six-stage evaluation otherwise (a contact
//! change). Both are the same RK5 step to round-off.
//!
//! The map is applied with the widest vector instructions the processor has, chosen at run
//! time (`pulp`), without fused multiply-adds: every instruction set gives the same bits.

use nalgebra::{DMatrix, DVector};
use std::collections::HashMap;

use super::sim::TrainModel;

/// Most cells a cache holds before it starts afresh (memory stays bounded however the contacts
/// wander).
const MAX_CELLS: usize = 4096;

/// Most bytes of maps a cache holds (fewer cells than [`MAX_CELLS`] for large trains, whose
/// cells are large: see [`Cells::budget`]).
const MAX_CACHE_BYTES: usize = 256 << 20;

/// Cells of a piecewise-linear train, keyed by every mesh's stiffness segment and contact
/// region, with the one used last checked first (most steps stay in it) and at most
/// [`MAX_CELLS`] kept, fewer if they are large ([`Cells::budget`]; then it starts afresh: memory
/// stays bounded however the contacts wander).
#[derive(Debug, Clone)]
pub(super) struct Cells<C> {
    cells: Vec<C>,
    /// Most cells kept.
    limit: usize,
    index: HashMap<Vec<u32>, usize>,
    key: Vec<u32>,
    last: usize,
}

impl<C> Default for Cells<C> {
    fn default() -> Self {
        Cells {
            cells: Vec::new(),
            limit: MAX_CELLS,
            index: HashMap::new(),
            key: Vec::new(),
            last: 0,
        }
    }
}

impl<C> Cells<C> {
    /// Keeps at most as many cells of `bytes` each as fit in [`MAX_CACHE_BYTES`] (at least one,
    /// at most [`MAX_CELLS`]).
    pub(super) fn budget(&mut self, bytes: usize) {
        self.limit = (MAX_CACHE_BYTES / bytes.max(1)).clamp(1, MAX_CELLS);
    }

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
        self.insert_key(build)
    }

    /// The index of the cell of `key` (any encoding that tells cells apart), built by `build`
    /// on first use.
    pub(super) fn find_key(&mut self, key: &[u32], build: impl FnOnce() -> C) -> usize {
        if let Some(i) = self.get_key(key) {
            return i;
        }
        self.key.clear();
        self.key.extend_from_slice(key);
        self.insert_key(build)
    }

    /// The index of the cell of `key` if it is built.
    pub(super) fn get_key(&mut self, key: &[u32]) -> Option<usize> {
        // Element by element: these keys are a few words, shorter than a call to `memcmp`
        // is worth.
        let same = self.key.len() == key.len() && self.key.iter().zip(key).all(|(a, b)| a == b);
        if self.last < self.cells.len() && same {
            return Some(self.last);
        }
        let i = *self.index.get(key)?;
        self.key.clear();
        self.key.extend_from_slice(key);
        self.last = i;
        Some(i)
    }

    /// The cell of `self.key`, built by `build` if it is new.
    fn insert_key(&mut self, build: impl FnOnce() -> C) -> usize {
        if let Some(&i) = self.index.get(&self.key) {
            self.last = i;
            return i;
        }
        if self.cells.len() >= self.limit {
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
    /// One map for the whole step, `z = map y0 + off` over the state `y0` (every body's angle
    /// then every body's rate): the first `2 n` rows are the new state `y1` (a body at
    /// prescribed speed keeps its deviations: identity rows), rows `2 n + stages g + i` the DTE
    /// of mesh g at stage i + 2 (to check the regions), then zero rows to a multiple of
    /// [`ROW_BLOCK`] (every row in a block of registers).
    map: DMatrix<f64>,
    off: DVector<f64>,
    /// Per mesh, the region the cell assumes (-1, 0, 1).
    regions: Vec<i8>,
    /// Stage rows per mesh.
    stages: usize,
}

/// How often a step across a switch asks for its cell before the cell is built (each build
/// costs some hundred six-stage steps of the train).
const STAGED_BUILD_AFTER: u32 = 3;

/// Stage DTEs of a mesh a map checks (stages 2 to 6).
const STAGES: usize = 5;

/// Rows of `map` summed together in registers.
const ROW_BLOCK: usize = 8;

/// Rows of a cell's map for `n` bodies and `meshes` meshes: the state, every mesh's stage
/// DTEs, zero rows to whole blocks of [`ROW_BLOCK`].
fn map_rows(n: usize, meshes: usize) -> usize {
    (2 * n + meshes * STAGES).div_ceil(ROW_BLOCK) * ROW_BLOCK
}

/// The cache of a simulation.
#[derive(Debug, Clone, Default)]
pub(super) struct StepCache {
    h: f64,
    speed: f64,
    cells: Cells<Cell>,
    /// Keys of steps across a switch asked for and not built yet, with how often.
    seen: HashMap<Vec<u32>, u32>,
    z: DVector<f64>,
    /// The processor's vector instructions.
    arch: pulp::Arch,
}

/// The key words of one mesh in a cell: `[segment * 3 + region + 1, 0]` when it stays in
/// one segment all step, `[segment * 3 + region + 1, 1, s2, s3, s4, s5, s6]` (the segments
/// of stages 2 to 6) when it switches within the step. Pushed by [`push_mesh_key`] or
/// [`push_stage_key`], read by [`decode`].
#[inline]
pub(super) fn push_mesh_key(key: &mut Vec<u32>, segment: usize, region: i8) {
    key.extend([segment as u32 * 3 + (region + 1) as u32, 0]);
}

/// The key words of a mesh whose six stages fall in segments `stages`, in region `region`.
pub(super) fn push_stage_key(key: &mut Vec<u32>, stages: &[usize; 6], region: i8) {
    push_mesh_key(key, stages[0], region);
    if stages.iter().any(|&s| s != stages[0]) {
        let last = key.len() - 1;
        key[last] = 1;
        key.extend(stages[1..].iter().map(|&s| s as u32));
    }
}

/// Every mesh's segment at each stage, and its region, from a cell's key.
fn decode(key: &[u32]) -> (Vec<[usize; 6]>, Vec<i8>) {
    let (mut stages, mut regions) = (Vec::new(), Vec::new());
    let mut i = 0;
    while i + 1 < key.len() {
        let (segment, region) = ((key[i] / 3) as usize, (key[i] % 3) as i8 - 1);
        let mut st = [segment; 6];
        if key[i + 1] == 0 {
            i += 2;
        } else {
            for (s, &k) in st[1..].iter_mut().zip(&key[i + 2..]) {
                *s = k as usize;
            }
            i += 7;
        }
        stages.push(st);
        regions.push(region);
    }
    (stages, regions)
}

impl StepCache {
    /// The map of the cell of `key` (every mesh's key words, in mesh order, see
    /// [`push_stage_key`]) for a step `h` at input speed `speed`, built on first use, or for a
    /// step across a switch (`staged`) on its [`STAGED_BUILD_AFTER`]th (`None` before: such a
    /// cell serves only the steps that cross a switch at that point of the step, and where the
    /// motion does not repeat, most would be built for one step).
    pub(super) fn cell(
        &mut self,
        m: &TrainModel,
        h: f64,
        speed: f64,
        key: &[u32],
        staged: bool,
    ) -> Option<usize> {
        if self.h != h || self.speed != speed {
            self.h = h;
            self.speed = speed;
            self.cells.clear();
            self.seen.clear();
            let n = m.bodies();
            let rows = map_rows(n, m.meshes());
            self.cells.budget(rows * 2 * n * std::mem::size_of::<f64>());
        }
        if staged {
            if let Some(i) = self.cells.get_key(key) {
                return Some(i);
            }
            if self.seen.len() >= self.cells.limit {
                self.seen.clear();
            }
            let n = self.seen.entry(key.to_vec()).or_insert(0);
            *n += 1;
            if *n < STAGED_BUILD_AFTER {
                return None;
            }
            self.seen.remove(key);
        }
        Some(self.cells.find_key(key, || {
            let (stages, regions) = decode(key);
            build(m, h, speed, &stages, &regions)
        }))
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
        let n = angle.len();
        if self.z.len() != c.off.len() {
            self.z = DVector::zeros(c.off.len());
        }
        // Row blocks of eight (the map is padded with zero rows to whole blocks): each block's
        // sums stay in registers over all the columns, added in column order as one column at
        // a time would (the same sums, bit for bit, whatever the vector width: the widest the
        // processor has, chosen at run time, with no fused multiply-add).
        let rows = c.off.len();
        let (map, off) = (c.map.as_slice(), c.off.as_slice());
        self.arch.dispatch(MatVec {
            map,
            rows,
            y: [angle, rate],
            off,
            z: &mut self.z.as_mut_slice()[..rows],
        });
        let z = self.z.as_slice();
        let stages = c.stages;
        let checks = &z[2 * n..];
        for (g, &r) in c.regions.iter().enumerate() {
            let b = m.half_backlash_m(g);
            let inside = checks[g * stages..(g + 1) * stages]
                .iter()
                .all(|&x| match r {
                    1 => x > b,
                    -1 => x < -b,
                    _ => x.abs() <= b,
                });
            if !inside {
                return false;
            }
        }
        angle.copy_from_slice(&z[..n]);
        rate.copy_from_slice(&z[n..2 * n]);
        true
    }
}

/// [`matvec`] compiled for the vector instructions `pulp` dispatches to (its body inlined into
/// each instruction set's copy).
struct MatVec<'a> {
    map: &'a [f64],
    rows: usize,
    y: [&'a [f64]; 2],
    off: &'a [f64],
    z: &'a mut [f64],
}

impl pulp::WithSimd for MatVec<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        matvec(self.map, self.rows, self.y, self.off, self.z)
    }
}

/// `z = off + map y` for the column-major `map` of `rows` rows (a multiple of [`ROW_BLOCK`])
/// and `y` the concatenation of its two parts, column by column over contiguous slices:
/// nalgebra's generic `gemv` walks dynamic matrices with run-time strides one scalar at a time,
/// which costs this hot step several times what the vectorised columns do. Maps of up to 48
/// rows keep all their sums in registers.
#[inline(always)]
fn matvec(map: &[f64], rows: usize, y: [&[f64]; 2], off: &[f64], z: &mut [f64]) {
    match rows {
        8 => matvec_fixed::<8>(map, y, off, z),
        16 => matvec_fixed::<16>(map, y, off, z),
        24 => matvec_fixed::<24>(map, y, off, z),
        32 => matvec_fixed::<32>(map, y, off, z),
        40 => matvec_fixed::<40>(map, y, off, z),
        48 => matvec_fixed::<48>(map, y, off, z),
        _ => matvec_blocks(map, rows, y, off, z),
    }
}

/// [`matvec`] for maps of `R` rows, every sum in a register.
#[inline(always)]
fn matvec_fixed<const R: usize>(map: &[f64], y: [&[f64]; 2], off: &[f64], z: &mut [f64]) {
    let (Some(off), Some(z)) = (off.first_chunk::<R>(), z.first_chunk_mut::<R>()) else {
        return matvec_blocks(map, R, y, off, z);
    };
    let mut acc = *off;
    let (first, second) = map.split_at(y[0].len() * R);
    for (cols, y) in [(first, y[0]), (second, y[1])] {
        for (col, &yk) in cols.chunks_exact(R).zip(y) {
            let Ok(col) = <&[f64; R]>::try_from(col) else {
                continue;
            };
            for (a, &m) in acc.iter_mut().zip(col) {
                *a += m * yk;
            }
        }
    }
    *z = acc;
}

/// [`matvec`] for maps of any multiple of [`ROW_BLOCK`] rows, a block of rows at a time.
#[inline(always)]
fn matvec_blocks(map: &[f64], rows: usize, y: [&[f64]; 2], off: &[f64], z: &mut [f64]) {
    debug_assert_eq!(rows % ROW_BLOCK, 0);
    for r in (0..rows).step_by(ROW_BLOCK) {
        let mut acc = [0.0; ROW_BLOCK];
        acc.copy_from_slice(&off[r..r + ROW_BLOCK]);
        for (col, &yk) in map.chunks_exact(rows).zip(y[0].iter().chain(y[1])) {
            for (a, &m) in acc.iter_mut().zip(&col[r..r + ROW_BLOCK]) {
                *a += m * yk;
            }
        }
        z[r..r + ROW_BLOCK].copy_from_slice(&acc);
    }
}

/// The cell's RK5 step map: each stage's affine system `y' = A_i y + c_i` (the segments of
/// `stages` at that stage) and the map of the step and of its stages' DTEs.
fn build(m: &TrainModel, h: f64, speed: f64, stages: &[[usize; 6]], regions: &[i8]) -> Cell {
    let mut systems: Vec<(DMatrix<f64>, DVector<f64>)> = Vec::with_capacity(6);
    for i in 0..6 {
        let segments: Vec<usize> = stages.iter().map(|s| s[i]).collect();
        let same = i > 0 && stages.iter().all(|s| s[i] == s[i - 1]);
        let system = if same {
            systems[i - 1].clone()
        } else {
            m.affine_system(speed, &segments, regions)
        };
        systems.push(system);
    }
    let refs: [(&DMatrix<f64>, &DVector<f64>); 6] =
        std::array::from_fn(|i| (&systems[i].0, &systems[i].1));
    let (map, g, stages) = crate::rk5::dp5_affine_staged(&refs, h);
    let n = m.bodies();
    let nm = regions.len();
    debug_assert_eq!(stages.len(), STAGES);
    let rows = map_rows(n, nm);
    let mut map_all = DMatrix::<f64>::zeros(rows, 2 * n);
    let mut off = DVector::<f64>::zeros(rows);
    map_all.rows_mut(0, 2 * n).copy_from(&map);
    off.rows_mut(0, 2 * n).copy_from(&g);
    for gi in 0..nm {
        // x = r_a theta_a - r_b theta_b: the row of the DTE over the state.
        let mut dte = DVector::<f64>::zeros(2 * n);
        let (a_idx, ra, b_idx, rb) = m.mesh_coupling(gi);
        dte[a_idx] += ra;
        dte[b_idx] -= rb;
        for (i, (s, v)) in stages.iter().enumerate() {
            let r = 2 * n + gi * stages.len() + i;
            map_all.row_mut(r).copy_from(&(dte.transpose() * s));
            off[r] = dte.dot(v);
        }
    }
    Cell {
        map: map_all,
        off,
        regions: regions.to_vec(),
        stages: stages.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cache holds as many cells as its byte budget allows, at least one and at most
    /// [`MAX_CELLS`], and starts afresh past them.
    #[test]
    fn caches_keep_to_their_budget() {
        let mut cells = Cells::<u8>::default();
        assert_eq!(cells.limit, MAX_CELLS);
        cells.budget(MAX_CACHE_BYTES / 3);
        assert_eq!(cells.limit, 3);
        for k in 0..4u32 {
            cells.find_key(&[k], || 0);
        }
        // The fourth cell started the cache afresh.
        assert_eq!((cells.cells.len(), cells.index.len()), (1, 1));
        cells.budget(usize::MAX);
        assert_eq!(cells.limit, 1);
        cells.budget(1);
        assert_eq!(cells.limit, MAX_CELLS);
    }

    /// A cell's key gives back the stage segments and the regions it was made from.
    #[test]
    fn keys_decode_to_their_stages() {
        let cases: [([usize; 6], i8); 5] = [
            ([3; 6], 1),
            ([2, 2, 2, 3, 3, 3], -1),
            ([7, 0, 0, 0, 0, 0], 0),
            ([1, 1, 1, 1, 2, 0], 1),
            ([4, 4, 4, 4, 4, 9], 1),
        ];
        let mut key = Vec::new();
        for (stages, region) in cases {
            push_stage_key(&mut key, &stages, region);
            push_mesh_key(&mut key, 5, -1);
        }
        let (got, regions) = decode(&key);
        let want: Vec<[usize; 6]> = cases.iter().flat_map(|c| [c.0, [5; 6]]).collect();
        assert_eq!(got, want);
        let want: Vec<i8> = cases.iter().flat_map(|c| [c.1, -1]).collect();
        assert_eq!(regions, want);
        // A mesh that stays in its segment takes two words.
        let mut one = Vec::new();
        push_stage_key(&mut one, &[1; 6], 0);
        assert_eq!(one, [4, 0]);
    }
}
