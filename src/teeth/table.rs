//! The mesh table over the tooth period: each interval's stiffness, error and pairs in
//! contact as parallel springs.

use std::collections::HashMap;

use super::Teeth;
use crate::error::ConfigError;
use crate::params::{Config, StiffnessModel};
use crate::stiffness::MeshStiffness;

/// Most segments of a table over the tooth period (tooth period times segments per mesh
/// cycle): 512 Ki segments, some 200 MB while it is built with its springs and caches.
pub const MAX_TOOTH_TABLE_SEGMENTS: u64 = 1 << 19;

/// Most pair evaluations building a table over the tooth period (about a second).
pub const MAX_TOOTH_TABLE_WORK: f64 = 2.0e8;

/// Gauss-Legendre nodes and weights on [-1, 1], four points: the mean of a pair's stiffness
/// over an interval of the table.
const GL4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
];

/// What a track's tooth pair stiffness per unit weight is along the path.
enum PairStiffness {
    /// The rectangular models: one constant per pair.
    Constant(f64),
    /// The potential energy method, per unit face width.
    Contact(Box<crate::tooth_contact::ToothContact>),
}

/// A sub-pair or a slice of one: tooth pairs of one phase offset.
struct Track {
    /// Phase offset, mesh cycles.
    offset: f64,
    /// Weight: 1, or the slice's width, m.
    weight: f64,
    /// Length of the path of contact, m.
    path_m: f64,
    /// Which pair stiffness (index into the table's list).
    pair: usize,
    /// The lead crowning's error on this track (its slice's place across the face), m.
    crowning_m: f64,
}

fn tracks(cfg: &Config) -> (Vec<Track>, Vec<PairStiffness>) {
    let pb = cfg.base_pitch_m();
    let subs = cfg.effective_sub_pairs();
    if cfg.mesh.stiffness_model == StiffnessModel::ToothContact {
        let tc = cfg.tooth_contact();
        let g = tc.path_length_m();
        let b = cfg.gear.face_width_m;
        let eps_beta = cfg.geometry().overlap_ratio;
        let crowning = cfg.teeth.crowning_pinion_m + cfg.teeth.crowning_gear_m;
        // A crowned face is cut into slices even when spur, so that each carries its own error.
        let n = if eps_beta > 0.0 || crowning > 0.0 {
            cfg.mesh.helix_slices.max(1) as usize
        } else {
            1
        };
        let mut out = Vec::new();
        let mut at = 0.0;
        for p in &subs {
            for i in 0..n {
                let w = at + p.width_share * (i as f64 + 0.5) / n as f64;
                out.push(Track {
                    offset: p.phase + w * eps_beta,
                    weight: b * p.width_share / n as f64,
                    path_m: g,
                    pair: 0,
                    crowning_m: crowning * (2.0 * w - 1.0).powi(2),
                });
            }
            at += p.width_share;
        }
        (out, vec![PairStiffness::Contact(Box::new(tc))])
    } else {
        let d = cfg.derived();
        let comps = crate::stiffness::sub_pair_components(
            &subs,
            d.k0_n_m,
            pb,
            cfg.mesh.tooth_stiffness_basis,
        );
        let mut pairs = Vec::new();
        let out = subs
            .iter()
            .zip(&comps)
            .enumerate()
            .map(|(i, (p, c))| {
                pairs.push(PairStiffness::Constant(c.values[1]));
                Track {
                    offset: p.phase,
                    weight: 1.0,
                    path_m: p.contact_ratio * pb,
                    pair: i,
                    crowning_m: 0.0,
                }
            })
            .collect();
        (out, pairs)
    }
}

/// Adds, weighted by `wt`, each pair in contact at mesh phase `phase` of cycle `cycle` to
/// `out` (one entry per pair N over all tracks): (N, healthy stiffness, faulty stiffness,
/// faulty stiffness times the pair's error). The newest pair's roll position is the table's
/// own s(t) (`saw`), so that the pairs counted are those the healthy table counts, also where
/// a truncated Fourier s(t) rings.
#[allow(clippy::too_many_arguments)]
fn add_pairs(
    teeth: &Teeth,
    tracks: &[Track],
    pairs: &[PairStiffness],
    saw: &crate::stiffness::Sawtooth,
    cycle: u64,
    phase: f64,
    wt: f64,
    out: &mut Vec<(i64, f64, f64, f64)>,
) {
    let pb = saw.base_pitch_m;
    let absolute = cycle as f64 + phase;
    // With crowning each slice's pair is its own spring (its error differs across the face).
    let per_track = tracks.iter().any(|t| t.crowning_m != 0.0);
    let count = tracks.len() as i64;
    for (index, t) in tracks.iter().enumerate() {
        let u = phase + t.offset;
        let newest = u.floor();
        let mut xi = saw.s(u);
        let mut n = cycle as i64 + newest as i64;
        while xi <= t.path_m {
            let k = t.weight
                * match &pairs[t.pair] {
                    PairStiffness::Constant(k) => *k,
                    PairStiffness::Contact(tc) => tc.pair_interpolated(xi),
                };
            let u = xi / t.path_m;
            let kf = k * teeth.factor(n, u);
            let e = teeth.error_m(n, absolute) + teeth.profile.error_m(u) + t.crowning_m;
            let key = if per_track {
                n * count + index as i64
            } else {
                n
            };
            let entry = match out.iter().position(|p| p.0 == key) {
                Some(i) => &mut out[i],
                None => {
                    out.push((key, 0.0, 0.0, 0.0));
                    out.last_mut().expect("just pushed")
                }
            };
            entry.1 += wt * k;
            entry.2 += wt * kf;
            entry.3 += wt * kf * e;
            xi += pb;
            n -= 1;
        }
    }
}

/// The mesh table of `cfg` over its tooth period, from the healthy table `healthy` of the
/// same configuration; the healthy table itself when every tooth is alike. Refuses, naming
/// the field, a period whose table would exceed [`MAX_TOOTH_TABLE_SEGMENTS`] or
/// [`MAX_TOOTH_TABLE_WORK`].
pub fn table(cfg: &Config, healthy: MeshStiffness) -> Result<MeshStiffness, ConfigError> {
    let teeth = Teeth::of(cfg);
    if teeth.uniform() {
        return Ok(healthy);
    }
    let pb = cfg.base_pitch_m();
    let saw = healthy.sawtooth();
    let (z1, z2) = (cfg.gear.teeth_pinion, cfg.gear.teeth_gear);
    let (tracks, pairs) = tracks(cfg);
    // The intervals of one cycle: the healthy table's, cut where a fault's factor changes.
    let frac = |x: f64| x - x.floor();
    let mut cuts: Vec<f64> = healthy.segments().iter().map(|s| s.start).collect();
    cuts.push(1.0);
    // Every pair's entry (u = 0) and exit (u = 1): the healthy table merges intervals of equal
    // stiffness, where a pair may come or go.
    let mut fault_cuts: Vec<f64> = vec![0.0, 1.0];
    fault_cuts.extend(
        [&teeth.pinion, &teeth.gear]
            .iter()
            .filter_map(|g| g.fault.map(|(_, f)| f.cuts()))
            .flatten(),
    );
    fault_cuts.extend(teeth.profile.cuts());
    // Where each track's s(t) meets the contact positions of those shares (pairs m pitches
    // older at s + m p_b), found as the healthy table finds its switches: closed form for the
    // exact sawtooth, sampling and bisection for the ringing series.
    for t in &tracks {
        let mut thresholds = Vec::new();
        for &u in &fault_cuts {
            let mut s = u * t.path_m;
            while s >= 0.0 {
                if s > 0.0 && s < pb {
                    thresholds.push(s);
                }
                s -= pb;
            }
        }
        // A pair enters where the track's cycle begins (s wraps and the newest pair's index
        // steps on), also where the healthy stiffness does not change.
        cuts.push(frac(-t.offset));
        thresholds.sort_by(f64::total_cmp);
        thresholds.dedup();
        let probe = crate::stiffness::Component {
            phase_offset: t.offset,
            values: vec![0.0; thresholds.len() + 1],
            thresholds,
        };
        crate::stiffness::crossings(&saw, &probe, &mut cuts);
    }
    // Runout is smooth in time: cells of each cycle short enough that its mean steps by at
    // most 1 % of its amplitude from one to the next (2 pi / (z cells) <= 0.01).
    let z_runout = [(&teeth.pinion, z1), (&teeth.gear, z2)]
        .iter()
        .filter(|(g, _)| g.runout.0 > 0.0)
        .map(|(_, z)| *z)
        .min();
    if let Some(z) = z_runout {
        let cells = (200.0 * std::f64::consts::PI / z as f64)
            .ceil()
            .clamp(1.0, 256.0) as usize;
        cuts.extend((0..cells).map(|i| i as f64 / cells as f64));
    }
    cuts.retain(|c| (0.0..=1.0).contains(c));
    cuts.sort_by(f64::total_cmp);
    cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-13);
    if let Some(last) = cuts.last_mut() {
        *last = 1.0;
    }
    let n = cuts.len() - 1;
    let period = teeth.period;
    let segments = period * n as u64;
    let pairs_per_track = tracks
        .iter()
        .map(|t| (t.path_m / pb).floor() + 1.0)
        .sum::<f64>();
    let work = segments as f64 * GL4.len() as f64 * pairs_per_track;
    if segments > MAX_TOOTH_TABLE_SEGMENTS || work > MAX_TOOTH_TABLE_WORK {
        let field = Teeth::cause(cfg);
        return Err(ConfigError::Geometry {
            field: field.into(),
            value: cfg.get(field).map_or(String::new(), |v| v.to_string()),
            reason: format!(
                "the teeth repeat every {period} mesh cycles of {n} stiffness intervals: a table of {segments} intervals and {work:.3e} pair evaluations, where at most {MAX_TOOTH_TABLE_SEGMENTS} intervals ({} mesh cycles of these) and {MAX_TOOTH_TABLE_WORK:e} evaluations are allowed (tooth counts with a common factor, fewer helix slices or stiffness cells)",
                MAX_TOOTH_TABLE_SEGMENTS / n as u64
            ),
        });
    }
    let mut values = Vec::with_capacity(segments as usize);
    let mut springs: Vec<Vec<(f64, f64)>> = Vec::with_capacity(segments as usize);
    let mut hint = 0;
    let mut acc: Vec<(i64, f64, f64, f64)> = Vec::new();
    for c in 0..period {
        for w in cuts.windows(2) {
            let (mid, half) = (0.5 * (w[0] + w[1]), 0.5 * (w[1] - w[0]));
            let k_healthy = healthy.lookup(mid, &mut hint);
            acc.clear();
            for (x, wt) in GL4 {
                add_pairs(
                    &teeth,
                    &tracks,
                    &pairs,
                    &saw,
                    c,
                    mid + half * x,
                    wt,
                    &mut acc,
                );
            }
            acc.sort_by_key(|p| std::cmp::Reverse(p.0));
            let k0: f64 = acc.iter().map(|p| p.1).sum();
            let kf: f64 = acc.iter().map(|p| p.2).sum();
            let kfe: f64 = acc.iter().map(|p| p.3).sum();
            let ratio = if k0 > 0.0 { kf / k0 } else { 1.0 };
            let te = if kf > 0.0 { kfe / kf } else { 0.0 };
            values.push((k_healthy * ratio, te));
            // The pairs as parallel springs: each its share of the stiffness and its own error.
            let pair_springs: Vec<(f64, f64)> = acc
                .iter()
                .filter(|p| p.2 > 0.0 && k0 > 0.0)
                .map(|p| (k_healthy * p.2 / k0, p.3 / p.2))
                .collect();
            springs.push(pair_springs);
        }
    }
    Ok(healthy.with_teeth(&cuts, period, &values, &springs, 0.5 * cfg.backlash_m()))
}

/// Builds the value ids of a table: segments of equal stiffness, error and springs share one.
pub(crate) fn value_ids(
    values: &[(f64, f64)],
    springs: &[Vec<(f64, f64)>],
) -> (Vec<u32>, Vec<usize>) {
    let mut seen: HashMap<Vec<u64>, u32> = HashMap::new();
    let mut first = Vec::new();
    let ids = values
        .iter()
        .zip(springs)
        .enumerate()
        .map(|(i, (&(k, e), sp))| {
            let mut key = vec![k.to_bits(), e.to_bits()];
            key.extend(sp.iter().flat_map(|&(k, e)| [k.to_bits(), e.to_bits()]));
            let n = seen.len() as u32;
            *seen.entry(key).or_insert_with(|| {
                first.push(i);
                n
            })
        })
        .collect();
    (ids, first)
}
