//! Time-varying mesh stiffness: the rectangular model of the normal gear, Eq. 1 for the phasing
//! gear, and general sub-pairs, all driven by the contact position s(t) of Eq. 6.
//!
//! Stiffness depends on time only through the mesh phase `phi` (in mesh cycles, `f_m t` at
//! constant speed), so it is tabulated once per configuration as a piecewise-constant function
//! of `phi` in [0, 1): the switch phases are the crossings of s(phi) with the thresholds s1,
//! s_b, s_c, s_d. With the truncated Fourier series (L terms) s(phi) is smooth but rings, so it
//! may cross a threshold several times and leave [0, p_b] near each cycle start: all of those
//! crossings are found by dense sampling plus bisection. With the exact sawtooth (L = 0) the
//! crossings are closed-form. Evaluation is then a table lookup, never a sum of sines.

use serde::Serialize;
use std::f64::consts::PI;

use crate::params::{Config, GearKind, StiffnessModel, SubPair, ToothStiffnessBasis};

/// The contact position along the line of action as a function of mesh phase (Eq. 6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sawtooth {
    /// Transverse base pitch p_b, m.
    pub base_pitch_m: f64,
    /// Fourier terms L; 0 is the exact sawtooth.
    pub terms: u32,
}

impl Sawtooth {
    /// s(phi), m. Exact: `p_b frac(phi)`; truncated: `p_b/2 - p_b/pi sum_{i<=L} sin(2 pi i phi)/i`.
    pub fn s(&self, phase: f64) -> f64 {
        let pb = self.base_pitch_m;
        if self.terms == 0 {
            return pb * (phase - phase.floor());
        }
        // sin(i x) by the Chebyshev recurrence: sin(i x) = 2 cos x sin((i-1) x) - sin((i-2) x).
        let x = 2.0 * PI * (phase - phase.floor());
        let two_cos = 2.0 * x.cos();
        let (mut s_prev, mut s_cur) = (0.0, x.sin());
        let mut sum = 0.0;
        for i in 1..=self.terms {
            sum += s_cur / f64::from(i);
            let next = two_cos * s_cur - s_prev;
            s_prev = s_cur;
            s_cur = next;
        }
        pb / 2.0 - pb / PI * sum
    }
}

/// A piecewise-constant function of the contact position s, seen through a phase offset.
///
/// Value `values[0]` for `s <= thresholds[0]`, `values[j]` for
/// `thresholds[j-1] < s <= thresholds[j]`, and the last value above the last threshold.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Component {
    /// Phase offset of this component, mesh cycles: it sees `s(phi + offset)`.
    pub phase_offset: f64,
    /// Ascending thresholds on s, m.
    pub thresholds: Vec<f64>,
    /// One more value than thresholds, N/m.
    pub values: Vec<f64>,
}

impl Component {
    fn value_at_s(&self, s: f64) -> f64 {
        // The thresholds ascend: the count of those below s, by bisection.
        let j = self.thresholds.partition_point(|&t| s > t);
        self.values[j]
    }
}

/// One constant-stiffness interval of the mesh cycle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Segment {
    /// Start phase (inclusive), mesh cycles in [0, 1).
    pub start: f64,
    /// End phase (exclusive), mesh cycles in (0, 1].
    pub end: f64,
    /// Mesh stiffness on the interval, N/m.
    pub k_n_m: f64,
    /// Unloaded transmission error on the interval, m: the mesh force acts on `x - te_m`
    /// (0 with identical, error-free teeth; see [`crate::teeth`]).
    pub te_m: f64,
}

const BUCKETS: usize = 512;

/// The mesh stiffness of a configuration, tabulated over one mesh cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshStiffness {
    sawtooth: Sawtooth,
    components: Vec<Component>,
    segments: Vec<Segment>,
    buckets: Vec<u32>,
    /// Segments per mesh cycle (all of them with identical teeth).
    per_cycle: usize,
    /// The tooth period, mesh cycles: cycle c's segments are `c per_cycle ..`.
    period: u64,
    /// Per segment, the id of its (stiffness, error) value; empty: the segment's index.
    ids: Vec<u32>,
    /// Distinct values.
    values: usize,
    /// Per value, the pairs in contact as parallel springs (tables over a tooth period).
    springs: Option<Springs>,
}

/// The mesh force of each distinct value of a table over a tooth period: the pairs in contact
/// as parallel springs, pair p of stiffness k_p touching at `e_p +- b`, so that the spring
/// force `sum_p k_p beta(x - e_p)` is `K_r x - G_r` in each region r between the sorted
/// breakpoints `e_p +- b` (`docs/MODEL.md`, "Every tooth its own").
#[derive(Debug, Clone, PartialEq)]
pub struct Springs {
    /// Per value id, where its breakpoints start in `breakpoints` (one more entry at the end).
    start: Vec<u32>,
    /// Sorted breakpoints of each value, m.
    breakpoints: Vec<f64>,
    /// (K_r, G_r) of each region of each value: value i's regions start at `start[i] + i`.
    regions: Vec<(f64, f64)>,
}

impl Springs {
    fn of(pairs: &[&[(f64, f64)]], b: f64) -> Springs {
        let mut out = Springs {
            start: vec![0],
            breakpoints: Vec::new(),
            regions: Vec::new(),
        };
        for springs in pairs {
            let mut bp: Vec<f64> = springs.iter().flat_map(|&(_, e)| [e - b, e + b]).collect();
            bp.sort_by(f64::total_cmp);
            for r in 0..=bp.len() {
                // A point inside region r: (bp[r-1], bp[r]].
                let x = match (r.checked_sub(1).map(|i| bp[i]), bp.get(r)) {
                    (None, Some(&hi)) => hi - 1.0,
                    (Some(lo), None) => lo + 1.0,
                    (Some(lo), Some(&hi)) => 0.5 * (lo + hi),
                    (None, None) => 0.0,
                };
                let (mut k, mut g) = (0.0, 0.0);
                for &(kp, e) in springs.iter() {
                    if x > e + b {
                        k += kp;
                        g += kp * (e + b);
                    } else if x < e - b {
                        k += kp;
                        g += kp * (e - b);
                    }
                }
                out.regions.push((k, g));
            }
            out.breakpoints.extend(bp);
            out.start.push(out.breakpoints.len() as u32);
        }
        out
    }

    /// The region of value `id` that DTE `x` lies in: its index into the regions (for a cache
    /// of maps), its bounds (lo, hi] and its force `K x - G` as (K, G).
    #[inline(always)]
    pub fn region(&self, id: usize, x: f64) -> (usize, f64, f64, f64, f64) {
        let (a, b) = (self.start[id] as usize, self.start[id + 1] as usize);
        let bp = &self.breakpoints[a..b];
        let r = bp.partition_point(|&t| t < x);
        let lo = if r == 0 { f64::NEG_INFINITY } else { bp[r - 1] };
        let hi = bp.get(r).copied().unwrap_or(f64::INFINITY);
        let (k, g) = self.regions[a + id + r];
        (a + id + r, lo, hi, k, g)
    }

    /// A DTE of value `id` at which no pair touches (the middle of a region without contact),
    /// if there is one: the rest state without load.
    pub fn free_point(&self, id: usize) -> Option<f64> {
        let (a, b) = (self.start[id] as usize, self.start[id + 1] as usize);
        let bp = &self.breakpoints[a..b];
        (1..bp.len())
            .find(|&r| self.regions[a + id + r].0 == 0.0)
            .map(|r| 0.5 * (bp[r - 1] + bp[r]))
    }

    /// How many regions all values have together (the size of a cache indexed by them).
    pub fn region_count(&self) -> usize {
        self.regions.len()
    }

    /// The static DTE of value `id` under spring force `f`: the x with `K x - G = f` in its
    /// region, m (`None` where no pair is in contact).
    pub fn static_dte(&self, id: usize, f: f64) -> Option<f64> {
        let (a, b) = (self.start[id] as usize, self.start[id + 1] as usize);
        let bp = &self.breakpoints[a..b];
        for r in 0..=bp.len() {
            let (k, g) = self.regions[a + id + r];
            if k > 0.0 {
                let x = (f + g) / k;
                let lo = if r == 0 { f64::NEG_INFINITY } else { bp[r - 1] };
                let hi = bp.get(r).copied().unwrap_or(f64::INFINITY);
                if x > lo && x <= hi {
                    return Some(x);
                }
            }
        }
        None
    }
}

impl MeshStiffness {
    /// Builds the stiffness function of `cfg` (which should have been validated).
    pub fn new(cfg: &Config) -> MeshStiffness {
        if cfg.mesh.stiffness_model == StiffnessModel::ToothContact {
            return cfg.tooth_contact_stiffness();
        }
        let d = cfg.derived();
        let sawtooth = Sawtooth {
            base_pitch_m: d.base_pitch_m,
            terms: cfg.mesh.fourier_terms,
        };
        let components = match cfg.mesh.gear {
            GearKind::Phasing => vec![eq1_component(d.k0_n_m, cfg.contact_ratio(), d.base_pitch_m)],
            GearKind::Normal | GearKind::SubPairs => sub_pair_components(
                &cfg.effective_sub_pairs(),
                d.k0_n_m,
                d.base_pitch_m,
                cfg.mesh.tooth_stiffness_basis,
            ),
        };
        Self::from_components(sawtooth, components)
    }

    /// Builds the table of an arbitrary sum of components.
    pub fn from_components(sawtooth: Sawtooth, components: Vec<Component>) -> MeshStiffness {
        let mut cuts = vec![0.0, 1.0];
        for c in &components {
            crossings(&sawtooth, c, &mut cuts);
        }
        cuts.sort_by(f64::total_cmp);
        cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-13);
        if let Some(last) = cuts.last_mut() {
            *last = 1.0;
        }
        let eval = |phase: f64| -> f64 {
            components
                .iter()
                .map(|c| c.value_at_s(sawtooth.s(phase + c.phase_offset)))
                .sum()
        };
        let mut segments: Vec<Segment> = Vec::with_capacity(cuts.len());
        for w in cuts.windows(2) {
            let k = eval(0.5 * (w[0] + w[1]));
            match segments.last_mut() {
                Some(prev) if (prev.k_n_m - k).abs() <= 1e-12 * k.abs().max(1.0) => prev.end = w[1],
                _ => segments.push(Segment {
                    start: w[0],
                    end: w[1],
                    k_n_m: k,
                    te_m: 0.0,
                }),
            }
        }
        let buckets = buckets_of(&segments);
        MeshStiffness {
            sawtooth,
            components,
            per_cycle: segments.len(),
            period: 1,
            ids: Vec::new(),
            values: segments.len(),
            springs: None,
            segments,
            buckets,
        }
    }

    /// The table over a tooth period of `period` mesh cycles, each cut at `cuts` (ascending,
    /// from 0 to 1), interval j of cycle c valued `values[c (cuts.len() - 1) + j]` (stiffness,
    /// error); the components and s(t) stay this table's.
    /// `springs[i]` are segment i's pairs in contact (stiffness, error), `b` the half backlash.
    pub(crate) fn with_teeth(
        &self,
        cuts: &[f64],
        period: u64,
        values: &[(f64, f64)],
        springs: &[Vec<(f64, f64)>],
        b: f64,
    ) -> MeshStiffness {
        let n = cuts.len() - 1;
        let segments: Vec<Segment> = values
            .iter()
            .enumerate()
            .map(|(i, &(k, te))| Segment {
                start: cuts[i % n],
                end: cuts[i % n + 1],
                k_n_m: k,
                te_m: te,
            })
            .collect();
        let buckets = buckets_of(&segments[..n]);
        let (ids, first) = crate::teeth::value_ids(values, springs);
        let per_value: Vec<&[(f64, f64)]> = first.iter().map(|&i| springs[i].as_slice()).collect();
        MeshStiffness {
            sawtooth: self.sawtooth,
            components: self.components.clone(),
            segments,
            buckets,
            per_cycle: n,
            period,
            ids,
            values: first.len(),
            springs: Some(Springs::of(&per_value, b)),
        }
    }

    /// The pairs as parallel springs, per value id (tables over a tooth period only: with
    /// identical teeth the mesh is one spring, `k beta(x)`).
    #[inline(always)]
    pub fn springs(&self) -> Option<&Springs> {
        self.springs.as_ref()
    }

    /// The tooth period, mesh cycles: 1 when every tooth of each gear is alike.
    pub fn period_cycles(&self) -> u64 {
        self.period
    }

    /// Segments per mesh cycle.
    pub fn segments_per_cycle(&self) -> usize {
        self.per_cycle
    }

    /// The segment of mesh phase `phase` in [0, 1) of mesh cycle `cycles` (counted since the
    /// start, any sign; only its remainder by the tooth period matters), starting the search
    /// at `*hint` and leaving the index found there (O(1) for successive phases).
    #[inline]
    pub fn locate(&self, cycles: i64, phase: f64, hint: &mut usize) -> &Segment {
        if self.period == 1 {
            self.lookup(phase, hint);
            return &self.segments[*hint];
        }
        let base = cycles.rem_euclid(self.period as i64) as usize * self.per_cycle;
        if let Some(seg) = self.segments.get(*hint) {
            if *hint >= base
                && *hint < base + self.per_cycle
                && phase >= seg.start
                && phase < seg.end
            {
                return seg;
            }
        }
        let b = ((phase * BUCKETS as f64) as usize).min(BUCKETS - 1);
        let mut j = self.buckets[b] as usize;
        let last = self.per_cycle - 1;
        while j < last && phase >= self.segments[j].end {
            j += 1;
        }
        *hint = base + j;
        &self.segments[base + j]
    }

    /// The id of segment `index`'s (stiffness, error) value: segments of one value share it.
    #[inline(always)]
    pub fn value_id(&self, index: usize) -> usize {
        if self.ids.is_empty() {
            index
        } else {
            self.ids[index] as usize
        }
    }

    /// How many distinct values the segments take (ids run below it).
    pub fn value_count(&self) -> usize {
        self.values
    }

    /// Stiffness at mesh phase `phase` (any real; only its fractional part matters), N/m.
    pub fn at(&self, phase: f64) -> f64 {
        let mut hint = 0;
        self.lookup(phase - phase.floor(), &mut hint)
    }

    /// Stiffness at `phase` in [0, 1) (of the first mesh cycle of a tooth period: see
    /// [`MeshStiffness::locate`]), starting the search at segment `*hint` and leaving the
    /// segment found there: O(1) when successive phases are close, as in a time step.
    #[inline]
    pub fn lookup(&self, phase: f64, hint: &mut usize) -> f64 {
        if let Some(seg) = self.segments.get(*hint) {
            if phase >= seg.start && phase < seg.end {
                return seg.k_n_m;
            }
        }
        let b = ((phase * BUCKETS as f64) as usize).min(BUCKETS - 1);
        let mut j = self.buckets[b] as usize;
        let last = self.per_cycle - 1;
        while j < last && phase >= self.segments[j].end {
            j += 1;
        }
        *hint = j;
        self.segments[j].k_n_m
    }

    /// The constant-stiffness intervals of one mesh cycle, in order, covering [0, 1); over a
    /// tooth period, [`MeshStiffness::segments_per_cycle`] per cycle, cycle after cycle.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The components (pieces of Eq. 1 or sub-pairs) the table was built from.
    pub fn components(&self) -> &[Component] {
        &self.components
    }

    /// The s(t) model behind the table.
    pub fn sawtooth(&self) -> Sawtooth {
        self.sawtooth
    }

    /// Exact mean of k over a mesh cycle (over the tooth period), N/m.
    pub fn cycle_mean(&self) -> f64 {
        let sum: f64 = self
            .segments
            .iter()
            .map(|s| (s.end - s.start) * s.k_n_m)
            .sum();
        if self.period == 1 {
            sum
        } else {
            sum / self.period as f64
        }
    }

    /// Smallest stiffness over a cycle, N/m.
    pub fn min(&self) -> f64 {
        self.segments
            .iter()
            .map(|s| s.k_n_m)
            .fold(f64::INFINITY, f64::min)
    }

    /// Largest stiffness over a cycle, N/m.
    pub fn max(&self) -> f64 {
        self.segments
            .iter()
            .map(|s| s.k_n_m)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Phases where the stiffness switches, in [0, 1).
    pub fn switch_phases(&self) -> Vec<f64> {
        let n = self.segments.len();
        let mut out: Vec<f64> = self.segments.iter().skip(1).map(|s| s.start).collect();
        // The cycle start is a switch only if the stiffness differs across it.
        if n > 1 && self.segments[0].k_n_m != self.segments[n - 1].k_n_m {
            out.insert(0, 0.0);
        }
        out
    }
}

/// Each bucket's first segment: the lookup of a phase starts there.
fn buckets_of(segments: &[Segment]) -> Vec<u32> {
    let mut buckets = Vec::with_capacity(BUCKETS);
    let mut j = 0usize;
    for b in 0..BUCKETS {
        let p = b as f64 / BUCKETS as f64;
        while segments[j].end <= p {
            j += 1;
        }
        buckets.push(j as u32);
    }
    buckets
}

/// Eq. 1: the half-pitch phasing gear as the paper prints it, one function of s.
pub fn eq1_component(k0: f64, cr: f64, pb: f64) -> Component {
    let k_min = k0 / cr;
    let k_max = 2.0 * k_min;
    let k_m = 0.5 * (k_max + k_min);
    let s1 = (cr - 1.0) * pb;
    let (sb, sc, sd) = (pb / 2.0, s1 - pb / 2.0, s1 + pb / 2.0);
    if cr >= 1.5 {
        Component {
            phase_offset: 0.0,
            thresholds: vec![sc, sb, s1],
            values: vec![k_max, k_m, k_max, k_m],
        }
    } else {
        Component {
            phase_offset: 0.0,
            thresholds: vec![s1, sb, sd],
            values: vec![k_m, k_min, k_m, k_min],
        }
    }
}

/// Rectangular stiffness of each sub-pair: `w_i k_max,i` while s_i <= s1_i (two tooth pairs),
/// `w_i k_min,i` otherwise, with k_max,i = 2 k_min,i.
pub fn sub_pair_components(
    pairs: &[SubPair],
    k0: f64,
    pb: f64,
    basis: ToothStiffnessBasis,
) -> Vec<Component> {
    let cr_avg: f64 = pairs.iter().map(|p| p.width_share * p.contact_ratio).sum();
    pairs
        .iter()
        .map(|p| {
            let cr_basis = match basis {
                ToothStiffnessBasis::MeanPerSubPair => p.contact_ratio,
                ToothStiffnessBasis::EqualToothStiffness => cr_avg,
            };
            let k_min = p.width_share * k0 / cr_basis;
            Component {
                phase_offset: p.phase,
                thresholds: vec![(p.contact_ratio - 1.0) * pb],
                values: vec![2.0 * k_min, k_min],
            }
        })
        .collect()
}

/// Appends to `cuts` every phase in [0, 1) where `s(phi + offset)` crosses a threshold of `c`
/// (and, for the exact sawtooth, the reset of s at each cycle start).
pub(crate) fn crossings(saw: &Sawtooth, c: &Component, cuts: &mut Vec<f64>) {
    let frac = |x: f64| x - x.floor();
    if saw.terms == 0 {
        cuts.push(frac(-c.phase_offset));
        for &t in &c.thresholds {
            cuts.push(frac(t / saw.base_pitch_m - c.phase_offset));
        }
        return;
    }
    // 128 samples per half-period of the ringing (period 2/(2L+1) cycles).
    let n = 128 * (2 * saw.terms as usize + 1);
    let s_at = |phi: f64| saw.s(phi + c.phase_offset);
    let samples: Vec<f64> = (0..=n).map(|i| s_at(i as f64 / n as f64)).collect();
    // Each sample interval looks only at the thresholds inside its range: a tabulated
    // tooth-contact component has thousands of thresholds.
    let mut sorted = c.thresholds.clone();
    sorted.sort_by(f64::total_cmp);
    for i in 0..n {
        let (s0, s1) = (samples[i], samples[i + 1]);
        let first = sorted.partition_point(|&t| t < s0.min(s1));
        for &t in sorted[first..].iter().take_while(|&&t| t <= s0.max(s1)) {
            let (a, b) = (s0 - t, s1 - t);
            if a == 0.0 {
                cuts.push(i as f64 / n as f64);
            } else if a * b < 0.0 {
                let (mut lo, mut hi) = (i as f64 / n as f64, (i + 1) as f64 / n as f64);
                let up = b > 0.0;
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    if (s_at(mid) - t > 0.0) == up {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                cuts.push(frac(0.5 * (lo + hi)));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{Config, GearKind};

    fn cfg(gear: GearKind, cr: f64, terms: u32) -> Config {
        let mut c = Config::default();
        c.mesh.gear = gear;
        c.mesh.contact_ratio = cr;
        c.mesh.fourier_terms = terms;
        c
    }

    /// Eq. 6 with L -> infinity is the sawtooth p_b phi; with L = 30 it rings (Gibbs) below 0
    /// and above p_b near the cycle start.
    #[test]
    fn fourier_sawtooth_approaches_exact() {
        let pb = 8.856e-3;
        let exact = Sawtooth {
            base_pitch_m: pb,
            terms: 0,
        };
        let l30 = Sawtooth {
            base_pitch_m: pb,
            terms: 30,
        };
        for i in 1..20 {
            let phi = i as f64 / 20.0;
            // Away from the jump the truncation error is O(p_b / (pi L sin(pi phi))).
            let tol = pb / (PI * 30.0 * (PI * phi).sin()) * 1.2;
            assert!((l30.s(phi) - exact.s(phi)).abs() < tol, "phi {phi}");
        }
        // The recurrence equals the direct sum of Eq. 6.
        for i in 0..500 {
            let phi = i as f64 / 500.0;
            let direct = pb / 2.0
                - pb / PI
                    * (1..=30)
                        .map(|j| (2.0 * PI * j as f64 * phi).sin() / j as f64)
                        .sum::<f64>();
            assert!((l30.s(phi) - direct).abs() < 1e-12 * pb);
        }
        // Gibbs undershoot of the 30-term partial sum: -0.0733 p_b (tends to -0.0895 p_b as
        // L grows).
        let min = (0..20000)
            .map(|i| l30.s(i as f64 / 20000.0))
            .fold(f64::INFINITY, f64::min);
        assert!(
            min < -0.072 * pb && min > -0.075 * pb,
            "Gibbs undershoot {}",
            min / pb
        );
    }

    /// Eq. 2 and the rectangular model: cycle mean of both stiffness models is k0 (exact
    /// sawtooth), normal gear is k_max on a fraction CR - 1 of the cycle.
    #[test]
    fn cycle_mean_is_k0_for_exact_sawtooth() {
        for gear in [GearKind::Normal, GearKind::Phasing] {
            for cr in [1.0, 1.1, 1.25, 1.3, 1.5, 1.6, 1.75, 1.9, 2.0] {
                let k = MeshStiffness::new(&cfg(gear, cr, 0));
                let rel = (k.cycle_mean() - 462.1e6).abs() / 462.1e6;
                assert!(rel < 1e-12, "{gear:?} CR {cr}: mean {}", k.cycle_mean());
            }
        }
        let k = MeshStiffness::new(&cfg(GearKind::Normal, 1.75, 0));
        let kmin = 462.1e6 / 1.75;
        assert_eq!(k.segments().len(), 2);
        assert!((k.segments()[0].end - 0.75).abs() < 1e-14);
        assert!((k.segments()[0].k_n_m - 2.0 * kmin).abs() < 1e-3);
        assert!((k.segments()[1].k_n_m - kmin).abs() < 1e-3);
    }

    /// Eq. 1 equals the mean of the normal stiffness at s and at s + p_b/2 (exact sawtooth),
    /// for both CR branches.
    #[test]
    fn eq1_is_mean_of_two_shifted_normal_pairs() {
        for cr in [1.05, 1.1, 1.25, 1.3, 1.45, 1.5, 1.55, 1.75, 1.9, 1.95] {
            let ph = MeshStiffness::new(&cfg(GearKind::Phasing, cr, 0));
            let nm = MeshStiffness::new(&cfg(GearKind::Normal, cr, 0));
            for i in 0..997 {
                let phi = (i as f64 + 0.31) / 997.0;
                let mean = 0.5 * (nm.at(phi) + nm.at(phi + 0.5));
                assert!((ph.at(phi) - mean).abs() < 1e-6 * mean, "CR {cr} phi {phi}");
            }
        }
    }

    /// Section 2: with a rectangular stiffness and an exact sawtooth, the CR = 1.5 phasing gear
    /// has constant stiffness k0; with L = 30 it has short k_max pulses where s < 0 (docs/MODEL.md).
    #[test]
    fn cr_1_5_phasing_constant_only_with_exact_sawtooth() {
        let exact = MeshStiffness::new(&cfg(GearKind::Phasing, 1.5, 0));
        assert_eq!(exact.segments().len(), 1);
        assert!((exact.min() - 462.1e6).abs() < 1e-3);
        let l30 = MeshStiffness::new(&cfg(GearKind::Phasing, 1.5, 30));
        let kmax = 2.0 * 462.1e6 / 1.5;
        assert!((l30.max() - kmax).abs() < 1e-3, "L=30 max {}", l30.max());
        let pulse: f64 = l30
            .segments()
            .iter()
            .filter(|s| s.k_n_m > 462.1e6 * 1.01)
            .map(|s| s.end - s.start)
            .sum();
        assert!(pulse > 0.0 && pulse < 0.1, "pulse fraction {pulse}");
    }

    /// The sub-pair preset with phases 0 and 0.5 equals Eq. 1 for the exact sawtooth, and the
    /// unequal 1.4 + 1.6 pair with equal tooth stiffness and phase 0.4 is exactly constant.
    #[test]
    fn sub_pairs_generalise_phasing() {
        let mut c = cfg(GearKind::SubPairs, 1.75, 0);
        c.mesh.sub_pairs = vec![
            SubPair {
                width_share: 0.5,
                contact_ratio: 1.75,
                phase: 0.0,
            },
            SubPair {
                width_share: 0.5,
                contact_ratio: 1.75,
                phase: 0.5,
            },
        ];
        let sp = MeshStiffness::new(&c);
        let eq1 = MeshStiffness::new(&cfg(GearKind::Phasing, 1.75, 0));
        for i in 0..1000 {
            let phi = (i as f64 + 0.5) / 1000.0;
            assert!((sp.at(phi) - eq1.at(phi)).abs() < 1e-3);
        }
        // Pair 1 has two teeth for phi in [0, 0.4]; pair 2, offset by 0.6 (s2 = p_b frac(phi +
        // 0.6)), has two teeth for phi in [0.4, 1): 2 + 1 or 1 + 2 teeth at every phase.
        c.mesh.sub_pairs = vec![
            SubPair {
                width_share: 0.5,
                contact_ratio: 1.4,
                phase: 0.0,
            },
            SubPair {
                width_share: 0.5,
                contact_ratio: 1.6,
                phase: 0.6,
            },
        ];
        c.mesh.tooth_stiffness_basis = ToothStiffnessBasis::EqualToothStiffness;
        let k = MeshStiffness::new(&c);
        assert!(
            (k.max() - k.min()).abs() < 1e-3 * k.max(),
            "{:?}",
            k.segments()
        );
        assert!((k.cycle_mean() - 462.1e6).abs() < 1e-3);
    }

    /// Lookup with a hint returns the same as a fresh lookup, everywhere.
    #[test]
    fn lookup_matches_direct_evaluation() {
        let k = MeshStiffness::new(&cfg(GearKind::Phasing, 1.25, 30));
        let comps = k.components().to_vec();
        let saw = k.sawtooth();
        let mut hint = 0;
        for i in 0..20011 {
            let phi = i as f64 / 20011.0;
            let direct: f64 = comps
                .iter()
                .map(|c| c.value_at_s(saw.s(phi + c.phase_offset)))
                .sum();
            let got = k.lookup(phi, &mut hint);
            // Points within 1e-9 of a switch may fall either side of the bisected root.
            let near = k.switch_phases().iter().any(|&p| (p - phi).abs() < 1e-9);
            if !near {
                assert_eq!(got, direct, "phi {phi}");
            }
        }
    }
}
