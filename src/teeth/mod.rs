//! Every tooth its own: which tooth of each gear is in each contact, the stiffness of each
//! tooth (a seeded fault) and its unloaded transmission error (pitch deviations, runout), and
//! the mesh table over the tooth period they give (`docs/MODEL.md`, "Every tooth its own").
//!
//! Bookkeeping. Every stiffness model is a sum of tracks (a sub-pair, or a slice of a helical
//! face width), each a tooth pair's stiffness `w P(xi)` summed over the pairs in contact, xi
//! the pair's roll position from the start A of the path of contact, in [0, g]. On a track
//! with phase offset `o`, at mesh phase `phi` of mesh cycle `n` (counted from 0 since the
//! start), the newest pair is `N = n + floor(phi + o)` at `xi = p_b frac(phi + o)`, and pair
//! `N - m` is at `xi + m p_b` while that is on the path. Pair N is pinion tooth `N mod z1 + 1`
//! and gear tooth `N mod z2 + 1`: tooth 1 of each meet in the first cycle.
//!
//! A pair's stiffness is `w P(xi)` times the factors of its two teeth (1 for a healthy tooth),
//! and it touches at a DTE of `e_N(xi)`: its teeth's position deviations along the line of
//! action, the eccentricities' transmission error and the profile modifications at its roll
//! position. The pairs in contact are parallel springs, each with the backlash about its own
//! error: the mesh force is `sum_N k_N beta(x - e_N)`, so a late pair carries nothing until
//! the mesh deflects to it ([`crate::stiffness::Springs`]). Each interval's stiffness is the
//! healthy table's times the ratio of the faulty to the healthy sum over its pairs, so teeth
//! without stiffness faults keep the healthy stiffness bit for bit.
//!
//! With teeth that differ the excitation repeats over the tooth period
//! `H = lcm(P1, P2)` mesh cycles, `P_i = z_i` when gear i has a tooth unlike the others and 1
//! otherwise (a 25/50 pair with one faulty pinion tooth: 25; a 23/57 pair with pitch errors
//! on both gears: 1311, the hunting period).

use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::params::{Config, FaultGear, FaultKind};

/// A seeded fault on one tooth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    /// What it is.
    pub kind: FaultKind,
    /// How bad, in [0, 1].
    pub severity: f64,
    /// The part of the path of contact a spall covers, shares of the path from A.
    pub path: [f64; 2],
    /// Whether the tooth is the pinion's (its tip meets the gear at the end E of the path;
    /// gear 2's tip at the start A).
    pub on_pinion: bool,
}

impl Fault {
    /// The factor of the tooth's stiffness at share `u` of the path of contact from A.
    pub fn factor(&self, u: f64) -> f64 {
        let sev = self.severity;
        match self.kind {
            FaultKind::Crack => 1.0 - sev,
            FaultKind::Missing => 0.0,
            FaultKind::Spall if u >= self.path[0] && u < self.path[1] => 1.0 - sev,
            FaultKind::Spall => 1.0,
            FaultKind::Chip if self.on_pinion && u > 1.0 - sev => 0.0,
            FaultKind::Chip if !self.on_pinion && u < sev => 0.0,
            FaultKind::Chip => 1.0,
        }
    }

    /// Shares of the path where the factor changes.
    pub(crate) fn cuts(&self) -> Vec<f64> {
        match self.kind {
            FaultKind::Spall => self.path.to_vec(),
            FaultKind::Chip if self.on_pinion => vec![1.0 - self.severity],
            FaultKind::Chip => vec![self.severity],
            FaultKind::Crack | FaultKind::Missing => Vec::new(),
        }
    }
}

/// The teeth of one gear.
#[derive(Debug, Clone, PartialEq)]
pub struct GearTeeth {
    /// Position deviation of each tooth along the line of action, m (index 0 is tooth 1):
    /// positive meets the mate later (needs more DTE to touch).
    pub position_m: Vec<f64>,
    /// Single pitch deviations on the reference circle, m: `pitch_m[i]` is the pitch from
    /// tooth i to tooth i + 1 minus the nominal one (they sum to zero).
    pub pitch_m: Vec<f64>,
    /// The faulty tooth (0-based) and its fault.
    pub fault: Option<(usize, Fault)>,
    /// Eccentricity, m, and its angle from tooth 1, rad.
    pub runout: (f64, f64),
}

impl GearTeeth {
    /// Whether this gear has a tooth unlike the others.
    pub fn uniform(&self) -> bool {
        self.fault.is_none() && self.runout.0 == 0.0 && self.position_m.iter().all(|&p| p == 0.0)
    }

    fn factor(&self, tooth: usize, u: f64) -> f64 {
        match self.fault {
            Some((t, f)) if t == tooth => f.factor(u),
            _ => 1.0,
        }
    }
}

/// Profile modifications of every tooth: tip and root relief, uniform wear.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    /// Tip relief (amount m, share of the path from the tip end) of the pinion and gear 2.
    pub tip: [(f64, f64); 2],
    /// Root relief (amount m, share of the path from the root end) of the pinion and gear 2.
    pub root: [(f64, f64); 2],
    /// Exponent of the relief's growth: 1 linear, 2 parabolic.
    pub power: i32,
    /// Uniform wear depth of the pinion and gear 2, m.
    pub wear: [f64; 2],
    /// The pitch point's share of the path from A (no wear there).
    pub pitch_point: f64,
    /// Lead crowning of the pinion and gear 2 together, m: removed at each end of the face.
    pub crowning: f64,
}

impl Profile {
    /// Whether any tooth is modified.
    pub fn any(&self) -> bool {
        self.tip
            .iter()
            .chain(&self.root)
            .any(|r| r.0 > 0.0 && r.1 > 0.0)
            || self.wear.iter().any(|&w| w > 0.0)
            || self.crowning > 0.0
    }

    /// The unloaded transmission error a pair's modifications add at share `u` of the path
    /// from A, m: material removed from either flank delays the contact. The pinion's tip and
    /// gear 2's root meet at E (u = 1), gear 2's tip and the pinion's root at A (u = 0).
    pub fn error_m(&self, u: f64) -> f64 {
        let grow = |amount: f64, extent: f64, into: f64| {
            if amount > 0.0 && extent > 0.0 && into < extent {
                amount * ((extent - into) / extent).powi(self.power)
            } else {
                0.0
            }
        };
        let from_e = 1.0 - u;
        let mut e = grow(self.tip[0].0, self.tip[0].1, from_e)
            + grow(self.root[1].0, self.root[1].1, from_e)
            + grow(self.tip[1].0, self.tip[1].1, u)
            + grow(self.root[0].0, self.root[0].1, u);
        let far = self.pitch_point.max(1.0 - self.pitch_point);
        for w in self.wear {
            if w > 0.0 && far > 0.0 {
                e += w * ((u - self.pitch_point) / far).powi(2);
            }
        }
        e
    }

    /// Shares of the path where a modification's cells are cut (16 cells over each relief,
    /// 32 over the path with wear), so that the table's means follow its shape.
    pub(crate) fn cuts(&self) -> Vec<f64> {
        let mut out = Vec::new();
        let mut cells = |from: f64, to: f64, n: usize| {
            for i in 0..=n {
                out.push(from + (to - from) * i as f64 / n as f64);
            }
        };
        for (i, &(amount, extent)) in self.tip.iter().enumerate() {
            if amount > 0.0 {
                if i == 0 {
                    cells(1.0 - extent, 1.0, 16)
                } else {
                    cells(0.0, extent, 16)
                }
            }
        }
        for (i, &(amount, extent)) in self.root.iter().enumerate() {
            if amount > 0.0 {
                if i == 0 {
                    cells(0.0, extent, 16)
                } else {
                    cells(1.0 - extent, 1.0, 16)
                }
            }
        }
        if self.wear.iter().any(|&w| w > 0.0) {
            cells(0.0, 1.0, 32);
        }
        out
    }
}

/// Every tooth of both gears.
#[derive(Debug, Clone, PartialEq)]
pub struct Teeth {
    /// The pinion's teeth.
    pub pinion: GearTeeth,
    /// Gear 2's teeth.
    pub gear: GearTeeth,
    /// The tooth period H, mesh cycles (1 when every tooth of each gear is alike).
    pub period: u64,
    /// The profile modifications every tooth shares.
    pub profile: Profile,
}

/// ISO 1328-1:2013 tolerances of flank tolerance class `grade` for reference diameter `d_m`
/// and normal module `mn_m`: (single pitch f_pT, cumulative pitch F_pT), m, by the
/// standard's tolerance formulas `f_pT = (0.001 d + 0.4 m_n + 5) sqrt(2)^(A - 5)` and
/// `F_pT = (0.002 d + 0.55 sqrt(d) + 0.7 m_n + 12) sqrt(2)^(A - 5)`, µm with d and m_n in mm,
/// unrounded (the standard rounds its tables; `docs/MODEL.md` says where they are quoted
/// from).
pub fn iso1328_pitch_tolerances_m(grade: u32, d_m: f64, mn_m: f64) -> (f64, f64) {
    let (d, mn) = (d_m * 1e3, mn_m * 1e3);
    let scale = std::f64::consts::SQRT_2.powi(grade as i32 - 5);
    let f_pt = (0.001 * d + 0.4 * mn + 5.0) * scale;
    let f_p = (0.002 * d + 0.55 * d.sqrt() + 0.7 * mn + 12.0) * scale;
    (f_pt * 1e-6, f_p * 1e-6)
}

/// Single pitch deviations of `z` teeth drawn within class `grade`, m: uniform in
/// `[-f_pT, f_pT]` from ChaCha8 seeded by `seed` on stream `stream`, less their mean (they
/// close the circle), scaled down if needed so that every one is within f_pT and the
/// cumulative pitch deviation (the spread of the teeth's positions) within F_pT.
pub fn draw_pitch_deviations_m(
    z: usize,
    grade: u32,
    d_m: f64,
    mn_m: f64,
    seed: u64,
    stream: u64,
) -> Vec<f64> {
    let (f_pt, f_p) = iso1328_pitch_tolerances_m(grade, d_m, mn_m);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    let mut v: Vec<f64> = (0..z)
        .map(|_| {
            let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
            f_pt * (2.0 * u - 1.0)
        })
        .collect();
    let mean = v.iter().sum::<f64>() / z as f64;
    v.iter_mut().for_each(|x| *x -= mean);
    let single = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let positions = cumulative(&v);
    let spread = positions.iter().fold(f64::NEG_INFINITY, |a, &x| a.max(x))
        - positions.iter().fold(f64::INFINITY, |a, &x| a.min(x));
    let mut scale = 1.0f64;
    if single > f_pt {
        scale = scale.min(f_pt / single);
    }
    if spread > f_p {
        scale = scale.min(f_p / spread);
    }
    v.iter_mut().for_each(|x| *x *= scale);
    v
}

/// Tooth positions from single pitch deviations: tooth 1 at 0, tooth i + 1 at the sum of the
/// first i pitches' deviations.
fn cumulative(pitch: &[f64]) -> Vec<f64> {
    let mut at = 0.0;
    let mut out = Vec::with_capacity(pitch.len());
    for p in pitch {
        out.push(at);
        at += p;
    }
    out
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

impl Teeth {
    /// The teeth `cfg` describes (which should have been validated).
    pub fn of(cfg: &Config) -> Teeth {
        let geo = cfg.geometry();
        let z = [cfg.gear.teeth_pinion as usize, cfg.gear.teeth_gear as usize];
        let t = &cfg.teeth;
        let grade = [t.pitch_grade_pinion, t.pitch_grade_gear];
        let runout = [
            (t.runout_pinion_m, t.runout_phase_pinion_deg.to_radians()),
            (t.runout_gear_m, t.runout_phase_gear_deg.to_radians()),
        ];
        let f = &cfg.fault;
        let active = f.severity > 0.0 || f.kind == FaultKind::Missing;
        let gears = [0, 1].map(|i| {
            let pitch_m = if grade[i] == 0 {
                vec![0.0; z[i]]
            } else {
                draw_pitch_deviations_m(
                    z[i],
                    grade[i],
                    2.0 * geo.reference_radius_m[i],
                    geo.normal_module_m,
                    t.pitch_seed,
                    i as u64,
                )
            };
            // Arc on the reference circle to the line of action: r_b / r = cos(alpha_t).
            let to_line = geo.base_radius_m[i] / geo.reference_radius_m[i];
            let mut position_m: Vec<f64> =
                cumulative(&pitch_m).iter().map(|p| p * to_line).collect();
            let mean = position_m.iter().sum::<f64>() / z[i] as f64;
            position_m.iter_mut().for_each(|p| *p -= mean);
            if grade[i] == 0 {
                position_m.iter_mut().for_each(|p| *p = 0.0);
            }
            let on = match f.gear {
                FaultGear::Pinion => i == 0,
                FaultGear::Gear => i == 1,
                FaultGear::None => false,
            };
            let fault = (on && active).then(|| {
                (
                    (f.tooth as usize).saturating_sub(1),
                    Fault {
                        kind: f.kind,
                        severity: f.severity,
                        path: [f.path_start, f.path_end],
                        on_pinion: i == 0,
                    },
                )
            });
            GearTeeth {
                position_m,
                pitch_m,
                fault,
                runout: runout[i],
            }
        });
        let [pinion, gear] = gears;
        let p1 = if pinion.uniform() { 1 } else { z[0] as u64 };
        let p2 = if gear.uniform() { 1 } else { z[1] as u64 };
        let power = match t.relief_shape {
            crate::params::ReliefShape::Linear => 1,
            crate::params::ReliefShape::Parabolic => 2,
        };
        let path = geo.path_m;
        let pitch_point = if geo.path_length_m > 0.0 {
            ((path[2] - path[0]) / geo.path_length_m).clamp(0.0, 1.0)
        } else {
            0.5
        };
        Teeth {
            period: p1 / gcd(p1, p2) * p2,
            pinion,
            gear,
            profile: Profile {
                tip: [
                    (t.tip_relief_pinion_m, t.tip_relief_extent_pinion),
                    (t.tip_relief_gear_m, t.tip_relief_extent_gear),
                ],
                root: [
                    (t.root_relief_pinion_m, t.root_relief_extent_pinion),
                    (t.root_relief_gear_m, t.root_relief_extent_gear),
                ],
                power,
                wear: [t.wear_pinion_m, t.wear_gear_m],
                pitch_point,
                crowning: t.crowning_pinion_m + t.crowning_gear_m,
            },
        }
    }

    /// Whether no tooth has a seeded fault.
    pub fn fault_free(&self) -> bool {
        self.pinion.fault.is_none() && self.gear.fault.is_none()
    }

    /// Whether every tooth of each gear is alike and unmodified (the paper's gears): the mesh
    /// is then one spring and the healthy table serves.
    pub fn uniform(&self) -> bool {
        self.period == 1 && !self.profile.any()
    }

    /// The field that makes gear `i`'s teeth differ, for messages.
    pub(crate) fn cause(cfg: &Config) -> &'static str {
        let t = &cfg.teeth;
        let f = &cfg.fault;
        if f.gear != FaultGear::None && (f.severity > 0.0 || f.kind == FaultKind::Missing) {
            "fault.gear"
        } else if cfg.teeth.pitch_grade_gear > 0 {
            "teeth.pitch_grade_gear"
        } else if cfg.teeth.pitch_grade_pinion > 0 {
            "teeth.pitch_grade_pinion"
        } else if cfg.teeth.runout_gear_m > 0.0 {
            "teeth.runout_gear_m"
        } else if t.runout_pinion_m > 0.0 {
            "teeth.runout_pinion_m"
        } else if t.tip_relief_pinion_m > 0.0 {
            "teeth.tip_relief_pinion_m"
        } else if t.tip_relief_gear_m > 0.0 {
            "teeth.tip_relief_gear_m"
        } else if t.root_relief_pinion_m > 0.0 {
            "teeth.root_relief_pinion_m"
        } else if t.root_relief_gear_m > 0.0 {
            "teeth.root_relief_gear_m"
        } else if t.wear_pinion_m > 0.0 {
            "teeth.wear_pinion_m"
        } else if t.wear_gear_m > 0.0 {
            "teeth.wear_gear_m"
        } else if t.crowning_pinion_m > 0.0 {
            "teeth.crowning_pinion_m"
        } else {
            "teeth.crowning_gear_m"
        }
    }

    /// The unloaded transmission error of pair `n` (pinion tooth `n mod z1`, gear tooth
    /// `n mod z2`) at absolute mesh phase `phase` (cycles since the start), m.
    pub(crate) fn error_m(&self, n: i64, phase: f64) -> f64 {
        let z1 = self.pinion.position_m.len() as i64;
        let z2 = self.gear.position_m.len() as i64;
        let mut e = self.pinion.position_m[n.rem_euclid(z1) as usize]
            + self.gear.position_m[n.rem_euclid(z2) as usize];
        for (g, z) in [(&self.pinion, z1), (&self.gear, z2)] {
            let (a, psi) = g.runout;
            if a != 0.0 {
                // The eccentric centre turns with the gear, tooth n at the contact point at
                // mesh phase n: its projection on the line of action.
                e += a * (std::f64::consts::TAU * phase / z as f64 + psi).sin();
            }
        }
        e
    }

    pub(crate) fn factor(&self, n: i64, u: f64) -> f64 {
        let z1 = self.pinion.position_m.len() as i64;
        let z2 = self.gear.position_m.len() as i64;
        self.pinion.factor(n.rem_euclid(z1) as usize, u)
            * self.gear.factor(n.rem_euclid(z2) as usize, u)
    }
}

mod check;
mod table;

pub use check::{check, check_onset, require_identical};
pub(crate) use table::value_ids;
pub use table::{table, MAX_TOOTH_TABLE_SEGMENTS, MAX_TOOTH_TABLE_WORK};
