//! The paper's solver: the fixed-step fifth-order Dormand-Prince formula on the DTE equation,
//! with a cache of its affine one-step maps.
//!
//! Between switches the DTE equation is affine with constant coefficients, so one RK5 step of
//! it is an affine map `y1 = M y0 + g`, and so are its stage states. The maps are cached per
//! (stiffness segment, contact region) and used when the whole step lies in one segment and
//! every stage state in one region; otherwise the six stages are evaluated. Both give the
//! paper's RK5 step to round-off. A staircase finer than a step (`tooth-contact`) also has
//! maps of steps whose stages lie in different segments, per interval of start phases with one
//! stage pattern (see [`Staged`]).

use super::Core;
use crate::rk5::{dp5_step, System};
use crate::stiffness::MeshStiffness;

/// The right-hand side of the DTE equation over one step, for the RK5 stepper. The model's
/// constants are copied in so the hot loop reads them from registers.
struct DteRhs<'a, const TEETH: bool> {
    stiffness: &'a MeshStiffness,
    b: f64,
    c_contact: f64,
    c_separated: f64,
    inv_me: f64,
    force: f64,
    phase0: f64,
    /// Mesh cycles at the step's start (the tooth period's cycle).
    cycles0: i64,
    fm: f64,
    hint: &'a mut usize,
    /// The stiffness to use throughout the step instead of the table's (NaN: the table's). The
    /// reference mode's sub-steps end at a switch at the latest, so no stage belongs past it,
    /// even where the last stage's phase rounds onto the next segment.
    frozen_k: f64,
}

impl<const TEETH: bool> System<2> for DteRhs<'_, TEETH> {
    #[inline(always)]
    fn rhs(&mut self, tau: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        if TEETH {
            self.rhs_teeth(tau, y, dy);
            return;
        }
        let mut p = self.phase0 + self.fm * tau;
        if !(0.0..1.0).contains(&p) {
            p -= p.floor();
        }
        let k = if self.frozen_k.is_nan() {
            self.stiffness.lookup(p, self.hint)
        } else {
            self.frozen_k
        };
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

impl<const TEETH: bool> DteRhs<'_, TEETH> {
    /// The right-hand side on a table over a tooth period (the pairs as parallel springs).
    #[inline(always)]
    fn rhs_teeth(&mut self, tau: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        let mut p = self.phase0 + self.fm * tau;
        let mut cycles = self.cycles0;
        if !(0.0..1.0).contains(&p) {
            let whole = p.floor();
            p -= whole;
            cycles += whole as i64;
        }
        let seg = self.stiffness.locate(cycles, p, self.hint);
        if let Some(sp) = self.stiffness.springs() {
            // Teeth that differ: the pairs in contact as parallel springs.
            let (_, _, _, k, g) = sp.region(self.stiffness.value_id(*self.hint), y[0]);
            let c = if k > 0.0 {
                self.c_contact
            } else {
                self.c_separated
            };
            dy[0] = y[1];
            dy[1] = (self.force - (k * y[0] - g) - c * y[1]) * self.inv_me;
            return;
        }
        let (k, e) = if self.frozen_k.is_nan() {
            (seg.k_n_m, seg.te_m)
        } else {
            (self.frozen_k, seg.te_m)
        };
        let (x, v) = (y[0] - e, y[1]);
        let (beta, c) = if k == 0.0 {
            (0.0, self.c_separated)
        } else if x > self.b {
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

/// The affine right-hand side of one (stiffness, region) cell, recording the stage states:
/// stage i sees stiffness `ks[i]` (all equal within one segment).
struct AffineRhs {
    ks: [f64; 6],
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
        let k = self.ks[self.calls.min(5)];
        self.calls += 1;
        dy[0] = y[1];
        dy[1] = (self.force - k * (y[0] + self.offset) - self.c * y[1]) * self.inv_me;
    }
}

impl AffineStep {
    /// The RK5 step map of `m_e x'' + c x' + k (x + offset) = F` over `h`, stage i with
    /// stiffness `ks[i]`.
    fn new(ks: [f64; 6], c: f64, inv_me: f64, offset: f64, force: f64, h: f64) -> AffineStep {
        let run = |y0: [f64; 2], offset: f64, force: f64| {
            let mut sys = AffineRhs {
                ks,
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
/// one static force; with staged maps also per (segment of each stage, region).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct StepCache {
    h: f64,
    force: f64,
    /// The table the maps are of ([`crate::Model::table_index`]).
    table: u8,
    maps: Vec<Option<AffineStep>>,
    staged: Staged,
    /// With teeth that differ: per spring region (see [`crate::stiffness::Springs`]), the
    /// generation it was built in and the index of its map in `spring_store` (older
    /// generations: not built yet, so a new force or step keeps the allocation).
    spring_maps: Vec<(u32, u32)>,
    spring_generation: u32,
    spring_store: Vec<AffineStep>,
}

/// The maps of steps whose stages fall in different stiffness segments, for one mesh
/// frequency (the stage patterns depend on how far the phase moves in a step).
///
/// At a fixed step and speed, stage i of a step starting at phase `p0` lies at `p0 + d_i`; so
/// within a start segment the segments of all six stages change only where some `p0 + d_i`
/// meets a segment boundary. Each start segment's range is cut at those thresholds into
/// intervals of one stage pattern, found by one scan of a short sorted list per step (instead
/// of a lookup per stage); each interval's map is built the first time it is used. A start
/// phase within [`THRESHOLD_MARGIN`] of a threshold takes the six stages, so that no step
/// ever uses a pattern its stages would not find themselves.
#[derive(Debug, Clone, PartialEq)]
struct Staged {
    /// The mesh frequency the intervals hold for, Hz (NaN: none yet).
    fm: f64,
    /// The candidate frequency and how many steps in a row have had it: the intervals are
    /// built only at a speed held [`WARM_STEPS`] steps (not on every step of a ramp).
    candidate_fm: f64,
    candidate_steps: u32,
    /// Generation of the intervals; `segments[j].0 == generation` marks start segment j
    /// as cut at this frequency.
    generation: u32,
    /// Per start segment: (generation, first interval, number of intervals; 0 if the segment
    /// has too many thresholds to cut). A segment's intervals are followed by a sentinel.
    segments: Vec<(u32, u32, u32)>,
    intervals: Vec<Interval>,
    maps: Vec<AffineStep>,
}

/// One stage pattern's range of start phases and its maps per contact region.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Interval {
    /// The start phase where the interval begins (the segment's start for the first).
    lo: f64,
    /// Index into `Staged::maps` per contact region (u32::MAX: not built yet).
    maps: [u32; 3],
    /// The segment the last stage (the step's end) lies in, once a map is built: the next
    /// step's lookup starts there.
    end_segment: u32,
}

/// Most staged maps one cache holds (about 11 MB); steps beyond them take the six stages.
const MAX_STAGED_MAPS: usize = 1 << 16;

/// Most stage-pattern intervals per start segment (a step spanning very many segments takes
/// the six stages instead).
const MAX_INTERVALS_PER_SEGMENT: usize = 64;

/// Most intervals one cache holds over all start segments.
const MAX_INTERVALS: usize = 1 << 20;

/// Steps in a row at one mesh frequency before its intervals are built.
const WARM_STEPS: u32 = 16;

/// A start phase this close to a stage-pattern threshold (in mesh cycles) takes the six
/// stages: the thresholds are computed, the stages' phases summed, each to a few ulps.
const THRESHOLD_MARGIN: f64 = 1e-12;

impl Staged {
    fn new() -> Staged {
        Staged {
            fm: f64::NAN,
            candidate_fm: f64::NAN,
            candidate_steps: 0,
            generation: 0,
            segments: Vec::new(),
            intervals: Vec::new(),
            maps: Vec::new(),
        }
    }
}

/// The RK5 stepper: its affine-step cache.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Rk5 {
    cache: StepCache,
}

impl Rk5 {
    /// An empty cache.
    pub(super) fn new() -> Rk5 {
        Rk5 {
            cache: StepCache {
                h: f64::NAN,
                force: f64::NAN,
                table: 1,
                maps: Vec::new(),
                staged: Staged::new(),
                spring_maps: Vec::new(),
                spring_generation: 1,
                spring_store: Vec::new(),
            },
        }
    }

    /// The RK5 step of length `h` by its affine map, when the whole step lies in one stiffness
    /// segment and every stage in one contact region (the common case: no discontinuity
    /// inside the step). Returns false, changing nothing, when it does not apply.
    #[inline(always)]
    pub(super) fn affine_step(&mut self, core: &mut Core, h: f64) -> bool {
        if core.model.per_tooth {
            return self.affine_step_teeth(core, h);
        }
        let phase0 = core.state.mesh_phase;
        let phase1 = phase0 + core.fm * h;
        let st = core.model.stiffness();
        st.lookup(phase0, &mut core.hint);
        let seg = st.segments()[core.hint];
        if self.cache.h != h || self.cache.force != core.force {
            self.cache = StepCache {
                h,
                force: core.force,
                table: 1,
                maps: vec![None; 3 * st.segments().len()],
                staged: Staged::new(),
                spring_maps: Vec::new(),
                spring_generation: 1,
                spring_store: Vec::new(),
            };
        }
        let (x, v) = (core.state.dte_m, core.state.dte_velocity_m_s);
        let b = core.model.b;
        let r = (x > b) as usize + (x >= -b) as usize; // 0 back, 1 separated, 2 drive
        let map = if phase1 >= seg.start && phase1 < seg.end {
            let idx = 3 * core.hint + r;
            match self.cache.maps[idx] {
                Some(m) => m,
                None => {
                    let m = &*core.model;
                    let (k, c, offset) = match r {
                        2 => (seg.k_n_m, m.c, -b),
                        0 => (seg.k_n_m, m.c, b),
                        _ => (0.0, if m.damp_separated { m.c } else { 0.0 }, 0.0),
                    };
                    let map = AffineStep::new([k; 6], c, m.inv_me, offset, core.force, h);
                    self.cache.maps[idx] = Some(map);
                    map
                }
            }
        } else if core.model.staged_maps {
            match self.staged_map(core, h, r) {
                Some((i, end)) => {
                    core.hint = end;
                    self.cache.staged.maps[i]
                }
                None => return false,
            }
        } else {
            return false;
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
        core.finish_substep(y, h, phase1);
        true
    }

    /// [`Rk5::affine_step`] for a model whose teeth differ or change at a fault's onset:
    /// the table in force now, its spring regions, the cache keyed by the table too.
    #[inline]
    fn affine_step_teeth(&mut self, core: &mut Core, h: f64) -> bool {
        let phase0 = core.state.mesh_phase;
        let phase1 = phase0 + core.fm * h;
        let table = core.model.table_index(core.state.time_s);
        let st = core.model.table_at(core.state.time_s);
        if self.cache.table != table {
            // Another table (at the fault's onset): the hint indexes the old one.
            core.hint_cycles = i64::MIN;
        }
        let seg = match st.segments().get(core.hint) {
            Some(s)
                if core.hint_cycles == core.state.mesh_cycles
                    && phase0 >= s.start
                    && phase0 < s.end =>
            {
                *s
            }
            _ => {
                let s = *st.locate(core.state.mesh_cycles, phase0, &mut core.hint);
                core.hint_cycles = core.state.mesh_cycles;
                s
            }
        };
        if self.cache.h != h || self.cache.force != core.force || self.cache.table != table {
            // The spring maps keep their allocation: a new generation marks them unbuilt.
            let regions = st.springs().map_or(0, |sp| sp.region_count());
            let mut spring_maps = std::mem::take(&mut self.cache.spring_maps);
            let mut generation = self.cache.spring_generation.wrapping_add(1);
            if spring_maps.len() != regions || generation == 0 {
                spring_maps = vec![(0, u32::MAX); regions];
                generation = 1;
            }
            let mut spring_store = std::mem::take(&mut self.cache.spring_store);
            spring_store.clear();
            self.cache = StepCache {
                h,
                force: core.force,
                table,
                maps: vec![
                    None;
                    if st.springs().is_some() {
                        0
                    } else {
                        3 * st.value_count()
                    }
                ],
                staged: Staged::new(),
                spring_maps,
                spring_generation: generation,
                spring_store,
            };
        }
        if let Some(sp) = st.springs() {
            if !(phase1 >= seg.start && phase1 < seg.end) {
                return false;
            }
            let (x, v) = (core.state.dte_m, core.state.dte_velocity_m_s);
            let (slot, lo, hi, k, g) = sp.region(st.value_id(core.hint), x);
            let (built, index) = self.cache.spring_maps[slot];
            let map = match index {
                i if built == self.cache.spring_generation && i != u32::MAX => {
                    self.cache.spring_store[i as usize]
                }
                _ => {
                    if self.cache.spring_store.len() >= MAX_STAGED_MAPS {
                        return false;
                    }
                    let m = &*core.model;
                    let (k, c, offset) = if k > 0.0 {
                        (k, m.c, -g / k)
                    } else {
                        (0.0, if m.damp_separated { m.c } else { 0.0 }, 0.0)
                    };
                    let map = AffineStep::new([k; 6], c, m.inv_me, offset, core.force, h);
                    self.cache.spring_maps[slot] = (
                        self.cache.spring_generation,
                        self.cache.spring_store.len() as u32,
                    );
                    self.cache.spring_store.push(map);
                    map
                }
            };
            for sx in &map.stage_x {
                let xs = sx[0] * x + sx[1] * v + sx[2];
                if !(xs > lo && xs <= hi) {
                    return false;
                }
            }
            let y = [
                map.m[0][0] * x + map.m[0][1] * v + map.g[0],
                map.m[1][0] * x + map.m[1][1] * v + map.g[1],
            ];
            core.finish_substep(y, h, phase1);
            return true;
        }
        let (x, v) = (core.state.dte_m, core.state.dte_velocity_m_s);
        let b = core.model.b;
        // The region of x - e (0 back, 1 separated, 2 drive); no pair in contact, separated.
        let e = seg.te_m;
        let free = seg.k_n_m == 0.0;
        let r = if free {
            1
        } else {
            (x - e > b) as usize + (x - e >= -b) as usize
        };
        let map = if phase1 >= seg.start && phase1 < seg.end {
            let idx = 3 * st.value_id(core.hint) + r;
            match self.cache.maps[idx] {
                Some(m) => m,
                None => {
                    let m = &*core.model;
                    let (k, c, offset) = match r {
                        2 => (seg.k_n_m, m.c, -b - e),
                        0 => (seg.k_n_m, m.c, b - e),
                        _ => (0.0, if m.damp_separated { m.c } else { 0.0 }, 0.0),
                    };
                    let map = AffineStep::new([k; 6], c, m.inv_me, offset, core.force, h);
                    self.cache.maps[idx] = Some(map);
                    map
                }
            }
        } else if core.model.staged_maps {
            match self.staged_map(core, h, r) {
                Some((i, end)) => {
                    core.hint = end;
                    self.cache.staged.maps[i]
                }
                None => return false,
            }
        } else {
            return false;
        };
        let mut inside = true;
        for sx in &map.stage_x {
            let xs = sx[0] * x + sx[1] * v + sx[2] - e;
            inside &= match r {
                2 => xs > b,
                0 => xs < -b,
                _ => free || xs.abs() <= b,
            };
        }
        if !inside {
            return false;
        }
        let y = [
            map.m[0][0] * x + map.m[0][1] * v + map.g[0],
            map.m[1][0] * x + map.m[1][1] * v + map.g[1],
        ];
        core.finish_substep(y, h, phase1);
        true
    }
}

impl Rk5 {
    /// Maps held: single-segment, staged and spring-region ones.
    pub(super) fn maps_held(&self) -> usize {
        let c = &self.cache;
        c.maps.iter().filter(|m| m.is_some()).count() + c.staged.maps.len() + c.spring_store.len()
    }

    /// Staged maps held (for tests: that the staged path is taken).
    #[cfg(test)]
    pub(super) fn staged_maps_held(&self) -> usize {
        self.cache.staged.maps.len()
    }

    /// The map of a step whose stages fall in different stiffness segments, in region `r`:
    /// its index in `staged.maps` and the segment the step ends in, or None where the six
    /// stages must be taken (a speed not yet held, a start phase at a threshold, a full cache).
    #[inline(always)]
    fn staged_map(&mut self, core: &Core, h: f64, r: usize) -> Option<(usize, usize)> {
        let sc = &mut self.cache.staged;
        if sc.fm != core.fm && !sc.hold(core) {
            return None;
        }
        let j0 = core.hint;
        let (generation, first, count) = sc.segments[j0];
        if generation != sc.generation {
            return self.first_in_segment(core, h, r);
        }
        if count == 0 {
            return None;
        }
        // The interval the start phase lies in (entry `first + count` is the sentinel at the
        // segment's end, above every phase in it).
        let p0 = core.state.mesh_phase;
        let iv = &sc.intervals;
        let mut k = first as usize;
        while p0 >= iv[k + 1].lo {
            k += 1;
        }
        if p0 - iv[k].lo < THRESHOLD_MARGIN || iv[k + 1].lo - p0 < THRESHOLD_MARGIN {
            return None;
        }
        let e = iv[k];
        if e.maps[r] != u32::MAX {
            return Some((e.maps[r] as usize, e.end_segment as usize));
        }
        sc.build(core, h, r, k)
    }

    /// [`Rk5::staged_map`] in a start segment not yet cut at this speed: cuts it, then finds
    /// the map.
    #[cold]
    fn first_in_segment(&mut self, core: &Core, h: f64, r: usize) -> Option<(usize, usize)> {
        let sc = &mut self.cache.staged;
        if sc.intervals.len() + MAX_INTERVALS_PER_SEGMENT + 1 > MAX_INTERVALS {
            return None;
        }
        let j0 = core.hint;
        let first = sc.intervals.len();
        let count = cut_segment(core, h, j0, &mut sc.intervals);
        sc.segments[j0] = (sc.generation, first as u32, count as u32);
        self.staged_map(core, h, r)
    }
}

impl Staged {
    /// Counts a step at the core's mesh frequency (not the one the intervals hold for); once
    /// it has been held [`WARM_STEPS`] steps, starts the intervals afresh for it. Whether they
    /// are now for it.
    #[cold]
    fn hold(&mut self, core: &Core) -> bool {
        if self.candidate_fm == core.fm {
            self.candidate_steps += 1;
        } else {
            self.candidate_fm = core.fm;
            self.candidate_steps = 1;
        }
        if self.candidate_steps < WARM_STEPS {
            return false;
        }
        self.fm = core.fm;
        self.generation = self.generation.wrapping_add(1);
        self.intervals.clear();
        self.maps.clear();
        let n = core.model.stiffness().segments().len();
        self.segments
            .resize(n, (self.generation.wrapping_sub(1), 0, 0));
        true
    }

    /// Builds the map of interval `slot` in region `r` for a step starting at the core's
    /// phase (inside the interval, off its thresholds).
    #[cold]
    fn build(&mut self, core: &Core, h: f64, r: usize, slot: usize) -> Option<(usize, usize)> {
        if self.maps.len() >= MAX_STAGED_MAPS {
            return None;
        }
        // The stages' stiffnesses, found as the six-stage step finds them.
        let st = core.model.stiffness();
        let p0 = core.state.mesh_phase;
        let mut j = core.hint;
        let mut ks = [st.segments()[j].k_n_m; 6];
        for (i, node) in crate::rk5::STAGE_NODES.iter().enumerate().skip(1) {
            let mut p = p0 + core.fm * (node * h);
            if !(0.0..1.0).contains(&p) {
                p -= p.floor();
            }
            ks[i] = st.lookup(p, &mut j);
        }
        let m = &*core.model;
        let b = m.b;
        let (ks, c, offset) = match r {
            2 => (ks, m.c, -b),
            0 => (ks, m.c, b),
            _ => ([0.0; 6], if m.damp_separated { m.c } else { 0.0 }, 0.0),
        };
        let i = self.maps.len();
        self.maps
            .push(AffineStep::new(ks, c, m.inv_me, offset, core.force, h));
        self.intervals[slot].maps[r] = i as u32;
        self.intervals[slot].end_segment = j as u32;
        Some((i, j))
    }
}

/// Cuts start segment `j0` at the start phases where a stage of a step of length `h` at the
/// core's mesh frequency meets a segment boundary, appending its intervals (in order) to
/// `out`, then a sentinel starting at the segment's end; returns how many intervals, without
/// the sentinel (0, and nothing appended, if there would be more than
/// [`MAX_INTERVALS_PER_SEGMENT`]).
fn cut_segment(core: &Core, h: f64, j0: usize, out: &mut Vec<Interval>) -> usize {
    let st = core.model.stiffness();
    let segs = st.segments();
    let n = segs.len();
    let seg = segs[j0];
    let mut cuts: Vec<f64> = Vec::new();
    for node in crate::rk5::STAGE_NODES.iter().skip(1) {
        let d = core.fm * (node * h);
        // The stage's phase runs over [start + d, end + d) (unwrapped): every segment boundary
        // (a segment's end, at whole cycles too) inside it is a threshold at boundary - d.
        let u0 = seg.start + d;
        let mut cycle = u0.floor();
        let mut hint = 0;
        st.lookup(u0 - cycle, &mut hint);
        let mut j = hint;
        loop {
            let boundary = cycle + segs[j].end;
            let t = boundary - d;
            if t >= seg.end {
                break;
            }
            if t > seg.start {
                cuts.push(t);
                if cuts.len() >= MAX_INTERVALS_PER_SEGMENT {
                    return 0;
                }
            }
            j += 1;
            if j == n {
                j = 0;
                cycle += 1.0;
            }
        }
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let count = 1 + cuts.len();
    let blank = |lo| Interval {
        lo,
        maps: [u32::MAX; 3],
        end_segment: 0,
    };
    out.push(blank(seg.start));
    out.extend(cuts.into_iter().map(blank));
    out.push(blank(seg.end));
    count
}

impl Core {
    /// One RK5 step of length `h` (no checks).
    #[inline(always)]
    pub(crate) fn rk5_substep(&mut self, h: f64) {
        self.rk5_substep_to(h, self.state.mesh_phase + self.fm * h);
    }

    /// One RK5 step of length `h` whose mesh phase ends at `phase_end` (unwrapped).
    #[inline(always)]
    pub(crate) fn rk5_substep_to(&mut self, h: f64, phase_end: f64) {
        self.rk5_substep_with(h, phase_end, f64::NAN);
    }

    /// One RK5 step of length `h` inside one stiffness segment (the reference mode's): every
    /// stage sees the stiffness of the segment the step starts in.
    #[inline(always)]
    pub(crate) fn rk5_substep_in_segment(&mut self, h: f64, phase_end: f64) {
        let k = self.current_segment().k_n_m;
        self.rk5_substep_with(h, phase_end, k);
    }

    #[inline(always)]
    fn rk5_substep_with(&mut self, h: f64, phase_end: f64, frozen_k: f64) {
        let mut y = [self.state.dte_m, self.state.dte_velocity_m_s];
        let m = &*self.model;
        macro_rules! run {
            ($teeth:literal) => {{
                let mut rhs = DteRhs::<$teeth> {
                    stiffness: m.table_at(self.state.time_s),
                    b: m.b,
                    c_contact: m.c,
                    c_separated: if m.damp_separated { m.c } else { 0.0 },
                    inv_me: m.inv_me,
                    force: self.force,
                    phase0: self.state.mesh_phase,
                    cycles0: self.state.mesh_cycles,
                    fm: self.fm,
                    hint: &mut self.hint,
                    frozen_k,
                };
                dp5_step(&mut rhs, &mut y, h);
            }};
        }
        if m.per_tooth {
            run!(true);
        } else {
            run!(false);
        }
        self.finish_substep(y, h, phase_end);
    }
}
