//! The `tooth-contact` mesh stiffness: the stiffness of one tooth pair along the path of
//! contact by the potential energy method, summed over the pairs in contact and over thin
//! slices of the face width, tabulated once per model as a staircase of the mesh cycle.
//!
//! # The single tooth pair
//! Each tooth is a cantilever on the gear body. Its compliance (per unit face width) at a
//! contact point is the sum of
//! - bending, shear and axial compression of the involute part of the tooth, from its base
//!   circle to the contact point (Yang and Lin, *J. Mech. Trans. Autom. Des.* 109, 1987, for
//!   bending and axial compression; Tian, MSc thesis, University of Alberta, 2004, for shear;
//!   as collected by Wu, Zuo and Parey, *J. Sound Vib.* 317, 2008, Eqs. 8-10),
//! - the same three for the part between the base circle and the root circle when the root
//!   circle lies below the base circle (a straight cantilever of the tooth's thickness at the
//!   base circle, as in Chen and Shao, *Eng. Fail. Anal.* 18, 2011),
//! - the deflection of the fillet and the gear body under the tooth (Sainsot, Velex and
//!   Duverger, *J. Mech. Des.* 126, 2004, with their fitted coefficients L*, M*, P*, Q*),
//!
//! and, for the pair, the Hertzian contact `k_h = pi E b / (4 (1 - nu^2))` (Yang and Lin),
//! independent of load and position. So `1/k = 1/k_h + sum over both gears of (1/k_b + 1/k_s +
//! 1/k_a + 1/k_f)`. The angle conventions are Wu, Zuo and Parey's: `alpha_2` is the half tooth
//! angle on the base circle, `(pi/2 + 2 x tan alpha_n)/z + inv(alpha_t)`, and a contact point at
//! roll angle `theta` (the distance from the base circle's tangent point along the line of
//! action over the base radius) has `alpha_1 = theta - alpha_2`; the integration variable runs
//! over `[-alpha_1, alpha_2]`, the contact point to the base circle. The integrals are taken by
//! 32-point Gauss-Legendre quadrature (the integrands are smooth).
//!
//! # The mesh
//! One slice of width `w` carries `w sum_j k'(s + j p_b)` over the pairs j in contact, where s
//! in `[0, p_b)` is the position of the newest pair from the start of contact A, `k'` the pair
//! stiffness per unit width and `p_b` the transverse base pitch. A helical gear is `n` slices of
//! width `b/n`, the slice at width coordinate `w` phased `w tan(beta_b) / p_b` base pitches
//! ahead (the slicing method, e.g. Wan, Cao, Zi et al., *Mech. Mach. Theory* 92, 2015), each
//! slice a spur pair in the transverse section; the contact line's inclination is not
//! corrected for. A phasing gear is two slices half a pitch apart, sub-pairs are their slices.
//! The sum is tabulated as a [`Component`] whose steps are the cells of a uniform grid of the
//! base pitch (`mesh.stiffness_cells`) cut also where a pair enters or leaves a slice, each
//! step the exact mean of the sum over its cell (Gauss-Legendre on smooth pieces), so the
//! tabulated mean stiffness is the model's and the entry and exit jumps sit where they are.

use std::f64::consts::PI;

use crate::geometry::{inv, Geometry};
use crate::stiffness::Component;

/// Sainsot, Velex and Duverger (2004): the coefficients `(A, B, C, D, E, F)` of
/// `X*(h_f, theta_f) = A/theta_f^2 + B h_f^2 + C h_f/theta_f + D/theta_f + E h_f + F` for
/// X* = L*, M*, P*, Q*, as petrobras/ross tabulates them. Reproductions of the table differ in
/// the exponent of C for M* (-83.431e-4 here; -83.431e-5 in some): the smaller one would lower
/// the paper pair's mean stiffness by 2.1 %.
pub const SAINSOT_COEFFICIENTS: [[f64; 6]; 4] = [
    [-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045],
    [60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086],
    [-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236],
    [
        -6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904,
    ],
];

/// Gauss-Legendre points on the interval of each integral.
const QUADRATURE_POINTS: usize = 32;

/// Gauss-Legendre points per smooth piece of a cell when a slice's sum is averaged.
const CELL_POINTS: usize = 6;

/// Intervals of the table of the pair stiffness along the path of contact that the mesh
/// tabulation interpolates (four-point Lagrange: relative error below 1e-10 for usual teeth).
const PAIR_INTERVALS: usize = 512;

/// One gear's tooth as the potential energy method sees it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Tooth {
    /// Base radius r_b, m.
    pub base_radius_m: f64,
    /// Root radius r_f, m.
    pub root_radius_m: f64,
    /// Half tooth angle on the base circle alpha_2, rad.
    pub alpha2_rad: f64,
    /// Where the tooth's flank starts from the integration's point of view, rad: `alpha_2`
    /// when the root circle is below the base circle (the straight part below the base circle
    /// is added in closed form), else the `alpha` at which the involute meets the root circle.
    pub alpha_root_rad: f64,
    /// Length of the straight part between the base circle and the root circle, m (0 when the
    /// root circle is above the base circle).
    pub straight_length_m: f64,
    /// Half the tooth thickness where it meets the root circle, m.
    pub root_half_thickness_m: f64,
    /// Half angle of the tooth at the root circle theta_f, rad.
    pub root_half_angle_rad: f64,
    /// Radius of the bore under the rim (Sainsot's r_int), m.
    pub bore_radius_m: f64,
}

impl Tooth {
    /// The tooth of gear `i` (0 pinion, 1 gear) of `geo`, on a bore of radius `bore_m`.
    fn of(geo: &Geometry, i: usize, bore_m: f64) -> Tooth {
        let z = f64::from(geo.teeth[i]);
        let rb = geo.base_radius_m[i];
        let rf = geo.root_radius_m[i];
        let a2 = (PI / 2.0 + 2.0 * geo.profile_shift[i] * geo.normal_pressure_angle_rad.tan()) / z
            + inv(geo.transverse_pressure_angle_rad);
        let (a_root, straight, half) = if rf < rb {
            let hb = rb * a2.sin();
            let below = (rf * rf - hb * hb).max(0.0).sqrt();
            (a2, rb * a2.cos() - below, hb)
        } else {
            // The involute point at alpha has tan(a) = alpha_2 - alpha at radius r_b / cos(a).
            let a3 = a2 - ((rf / rb).powi(2) - 1.0).max(0.0).sqrt();
            (a3, 0.0, rb * (a3.sin() + (a2 - a3) * a3.cos()))
        };
        Tooth {
            base_radius_m: rb,
            root_radius_m: rf,
            alpha2_rad: a2,
            alpha_root_rad: a_root,
            straight_length_m: straight,
            root_half_thickness_m: half,
            root_half_angle_rad: (half / rf).clamp(-1.0, 1.0).asin(),
            bore_radius_m: bore_m,
        }
    }

    /// Compliances per unit face width (m/N times m) of bending, shear, axial compression and
    /// the fillet foundation for a contact at force angle `alpha1`.
    fn compliances(&self, alpha1: f64, e: f64, nu: f64, gl: &Quadrature) -> [f64; 4] {
        let a2 = self.alpha2_rad;
        let (s1, c1) = alpha1.sin_cos();
        // Involute part: alpha from -alpha1 (contact) to alpha_root.
        let (lo, hi) = (-alpha1, self.alpha_root_rad);
        let (mut bend, mut shear, mut axial) = (0.0, 0.0, 0.0);
        if hi > lo {
            let (mid, half) = (0.5 * (hi + lo), 0.5 * (hi - lo));
            for (&x, &w) in gl.nodes.iter().zip(&gl.weights) {
                let a = mid + half * x;
                let (sa, ca) = a.sin_cos();
                let arm = (a2 - a) * ca; // dx / (r_b d alpha)
                let h = sa + (a2 - a) * ca; // half thickness / r_b
                let moment = 1.0 + c1 * ((a2 - a) * sa - ca);
                let wq = w * half;
                bend += wq * 3.0 * moment * moment * arm / (2.0 * e * h * h * h);
                shear += wq * 1.2 * (1.0 + nu) * arm * c1 * c1 / (e * h);
                axial += wq * arm * s1 * s1 / (2.0 * e * h);
            }
        }
        // Straight part below the base circle: a beam of half thickness h_b and length l.
        let rb = self.base_radius_m;
        let yc = rb * (c1 + (alpha1 + a2) * s1); // height of the contact point
        let hc = rb * ((alpha1 + a2) * c1 - s1); // half thickness there
        let l = self.straight_length_m;
        if l > 0.0 {
            let hb = self.root_half_thickness_m;
            let d = yc - rb * a2.cos();
            // M(x) / F = cos(a1) (d + x) - sin(a1) h_c; I = 2 h_b^3 / 3 per unit width.
            let c0 = c1 * d - s1 * hc;
            let m2 = c0 * c0 * l + c0 * c1 * l * l + c1 * c1 * l * l * l / 3.0;
            bend += m2 / (e * 2.0 * hb * hb * hb / 3.0);
            let g = e / (2.0 * (1.0 + nu));
            shear += 1.2 * c1 * c1 * l / (g * 2.0 * hb);
            axial += s1 * s1 * l / (e * 2.0 * hb);
        }
        // Fillet foundation (Sainsot et al. 2004, Eq. 9).
        let tf = self.root_half_angle_rad;
        let rf = self.root_radius_m;
        let hf = rf / self.bore_radius_m;
        let sf = 2.0 * rf * tf;
        let uf = yc - hc * (s1 / c1) - rf * tf.cos();
        let [l_s, m_s, p_s, q_s] = SAINSOT_COEFFICIENTS.map(|[a, b, c, d, ee, f]| {
            a / (tf * tf) + b * hf * hf + c * hf / tf + d / tf + ee * hf + f
        });
        let ratio = uf / sf;
        let t1 = s1 / c1;
        let fillet =
            c1 * c1 / e * (l_s * ratio * ratio + m_s * ratio + p_s * (1.0 + q_s * t1 * t1));
        [bend, shear, axial, fillet]
    }
}

/// The compliances of one tooth pair at one contact point, per unit face width (m/N times m:
/// the compliance of a pair of width w is each divided by w).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PairCompliance {
    /// Bending, pinion and gear.
    pub bending: [f64; 2],
    /// Shear, pinion and gear.
    pub shear: [f64; 2],
    /// Axial compression, pinion and gear.
    pub axial: [f64; 2],
    /// Fillet foundation, pinion and gear.
    pub fillet: [f64; 2],
    /// Hertzian contact `4 (1 - nu^2) / (pi E)`.
    pub hertz: f64,
}

impl PairCompliance {
    /// The pair's total compliance per unit width.
    pub fn total(&self) -> f64 {
        self.hertz
            + (0..2)
                .map(|i| self.bending[i] + self.shear[i] + self.axial[i] + self.fillet[i])
                .sum::<f64>()
    }

    /// The pair's stiffness per unit face width, N/m per m.
    pub fn stiffness_per_width(&self) -> f64 {
        1.0 / self.total()
    }
}

/// Gauss-Legendre nodes and weights on [-1, 1].
#[derive(Debug, Clone, PartialEq)]
struct Quadrature {
    nodes: Vec<f64>,
    weights: Vec<f64>,
}

impl Quadrature {
    /// The n-point rule, by Newton's method on the Legendre polynomial from Chebyshev guesses.
    fn new(n: usize) -> Quadrature {
        let mut nodes = vec![0.0; n];
        let mut weights = vec![0.0; n];
        let nf = n as f64;
        for i in 0..n.div_ceil(2) {
            let mut x = (PI * (i as f64 + 0.75) / (nf + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let kf = k as f64;
                    let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
                    p0 = p1;
                    p1 = p2;
                }
                dp = nf * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-15 {
                    break;
                }
            }
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            nodes[i] = x;
            nodes[n - 1 - i] = -x;
            weights[i] = w;
            weights[n - 1 - i] = w;
        }
        Quadrature { nodes, weights }
    }
}

/// The tooth-contact stiffness of a pair: its two teeth, material and path of contact.
#[derive(Debug, Clone, PartialEq)]
pub struct ToothContact {
    teeth: [Tooth; 2],
    youngs_modulus_pa: f64,
    poisson_ratio: f64,
    /// T1A, T1T2, g_alpha and p_b, m.
    t1a_m: f64,
    t1t2_m: f64,
    path_length_m: f64,
    base_pitch_m: f64,
    /// Base radii, m.
    base_radius_m: [f64; 2],
    gl: Quadrature,
    /// The pair stiffness per unit width at PAIR_INTERVALS + 1 equidistant points of [0, g_alpha].
    table: Vec<f64>,
    /// The first of those points where a compliance term is not positive and finite.
    bad_term: Option<BadTerm>,
}

/// A compliance term of the potential energy method that is not positive and finite at a
/// contact point: the formulas (Sainsot's fit above all) are outside the teeth they cover.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BadTerm {
    /// 0 pinion, 1 gear.
    pub gear: usize,
    /// `bending`, `shear`, `axial`, `fillet` or `hertz`.
    pub term: &'static str,
    /// Where along the path of contact, from A, m.
    pub xi_m: f64,
    /// The compliance per unit width there.
    pub value: f64,
}

impl PairCompliance {
    /// The first term that is not positive and finite, if any.
    pub fn bad_term(&self, xi_m: f64) -> Option<BadTerm> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !ok(self.hertz) {
            return Some(BadTerm {
                gear: 0,
                term: "hertz",
                xi_m,
                value: self.hertz,
            });
        }
        for gear in 0..2 {
            let terms = [
                ("bending", self.bending[gear]),
                ("shear", self.shear[gear]),
                ("axial", self.axial[gear]),
                ("fillet", self.fillet[gear]),
            ];
            if let Some(&(term, value)) = terms.iter().find(|t| !ok(t.1)) {
                return Some(BadTerm {
                    gear,
                    term,
                    xi_m,
                    value,
                });
            }
        }
        None
    }
}

impl ToothContact {
    /// The pair of `geo` in a material of Young's modulus `e_pa` and Poisson's ratio `nu`, the
    /// gears on bores of radii `bore_m` (pinion, gear).
    pub fn new(geo: &Geometry, e_pa: f64, nu: f64, bore_m: [f64; 2]) -> ToothContact {
        let mut tc = ToothContact {
            teeth: [Tooth::of(geo, 0, bore_m[0]), Tooth::of(geo, 1, bore_m[1])],
            youngs_modulus_pa: e_pa,
            poisson_ratio: nu,
            t1a_m: geo.path_m[0],
            t1t2_m: geo.centre_distance_m * geo.working_pressure_angle_rad.sin(),
            path_length_m: geo.path_length_m,
            base_pitch_m: geo.base_pitch_m,
            base_radius_m: geo.base_radius_m,
            gl: Quadrature::new(QUADRATURE_POINTS),
            table: Vec::new(),
            bad_term: None,
        };
        let h = tc.path_length_m / PAIR_INTERVALS as f64;
        let mut table = Vec::with_capacity(PAIR_INTERVALS + 1);
        for i in 0..=PAIR_INTERVALS {
            let xi = h * i as f64;
            let c = tc.compliance(xi);
            if tc.bad_term.is_none() {
                tc.bad_term = c.bad_term(xi);
            }
            table.push(c.stiffness_per_width());
        }
        tc.table = table;
        tc
    }

    /// The first point of the tabulated path where a compliance term is not positive and
    /// finite (the pair is then outside what the formulas cover), if any.
    pub fn bad_term(&self) -> Option<BadTerm> {
        self.bad_term
    }

    /// The pair stiffness per unit width at `xi` in [0, g_alpha] from the table (four-point
    /// Lagrange interpolation), N/m per m.
    pub(crate) fn pair_interpolated(&self, xi: f64) -> f64 {
        let n = PAIR_INTERVALS;
        let u = (xi / self.path_length_m * n as f64).clamp(0.0, n as f64);
        let i = (u.floor() as usize).clamp(1, n - 2);
        let t = u - i as f64; // in [-1, 2] relative to point i
        let p = [
            self.table[i - 1],
            self.table[i],
            self.table[i + 1],
            self.table[i + 2],
        ];
        // Lagrange basis on the nodes -1, 0, 1, 2.
        let l0 = -t * (t - 1.0) * (t - 2.0) / 6.0;
        let l1 = (t + 1.0) * (t - 1.0) * (t - 2.0) / 2.0;
        let l2 = -(t + 1.0) * t * (t - 2.0) / 2.0;
        let l3 = (t + 1.0) * t * (t - 1.0) / 6.0;
        l0 * p[0] + l1 * p[1] + l2 * p[2] + l3 * p[3]
    }

    /// The exact mean over a mesh cycle of the stiffness of a mesh of face width `width_m`,
    /// whatever its slices: `b / p_b` times the integral of the pair stiffness per width over
    /// the path of contact, N/m.
    pub fn mean_stiffness_n_m(&self, width_m: f64) -> f64 {
        let g = self.path_length_m;
        let integral: f64 = self
            .gl
            .nodes
            .iter()
            .zip(&self.gl.weights)
            .map(|(&x, &w)| 0.5 * g * w * self.pair_stiffness_per_width(0.5 * g * (1.0 + x)))
            .sum();
        width_m * integral / self.base_pitch_m
    }

    /// The two teeth, pinion and gear.
    pub fn teeth(&self) -> &[Tooth; 2] {
        &self.teeth
    }

    /// Length of the path of contact g_alpha, m.
    pub fn path_length_m(&self) -> f64 {
        self.path_length_m
    }

    /// The force angles alpha_1 of the pinion and of the gear for a contact `xi` metres from
    /// the start of contact A along the line of action, rad.
    pub fn force_angles(&self, xi: f64) -> [f64; 2] {
        let roll = [
            (self.t1a_m + xi) / self.base_radius_m[0],
            (self.t1t2_m - self.t1a_m - xi) / self.base_radius_m[1],
        ];
        [
            roll[0] - self.teeth[0].alpha2_rad,
            roll[1] - self.teeth[1].alpha2_rad,
        ]
    }

    /// The compliances of a tooth pair in contact `xi` metres from A (0 to g_alpha).
    pub fn compliance(&self, xi: f64) -> PairCompliance {
        self.compliance_at_angles(self.force_angles(xi))
    }

    /// The compliances of a tooth pair whose pinion and gear teeth are loaded at force angles
    /// `a1` (see [`ToothContact::force_angles`]), rad.
    pub fn compliance_at_angles(&self, a1: [f64; 2]) -> PairCompliance {
        let (e, nu) = (self.youngs_modulus_pa, self.poisson_ratio);
        let c = [0, 1].map(|i| self.teeth[i].compliances(a1[i], e, nu, &self.gl));
        PairCompliance {
            bending: [c[0][0], c[1][0]],
            shear: [c[0][1], c[1][1]],
            axial: [c[0][2], c[1][2]],
            fillet: [c[0][3], c[1][3]],
            hertz: 4.0 * (1.0 - nu * nu) / (PI * e),
        }
    }

    /// Stiffness of one tooth pair per unit face width `xi` metres from A, N/m per m.
    pub fn pair_stiffness_per_width(&self, xi: f64) -> f64 {
        self.compliance(xi).stiffness_per_width()
    }

    /// Stiffness per unit width of one slice whose newest pair is `s` in `[0, p_b)` from A: the
    /// sum over the pairs in contact at `s + j p_b <= g_alpha`, N/m per m.
    pub fn slice_stiffness_per_width(&self, s: f64) -> f64 {
        let mut k = 0.0;
        let mut xi = s;
        while xi <= self.path_length_m {
            k += self.pair_stiffness_per_width(xi);
            xi += self.base_pitch_m;
        }
        k
    }

    /// The mesh stiffness of slices `(width m, phase offset in base pitches)` as one staircase
    /// component over s in `[0, p_b)` (see [`sliced_component`]).
    pub fn mesh_component(&self, slices: &[(f64, f64)], cells: usize) -> Component {
        sliced_component(
            |xi| self.pair_interpolated(xi),
            self.path_length_m,
            self.base_pitch_m,
            slices,
            cells,
        )
    }
}

/// The mesh stiffness of slices `(width m, phase offset in base pitches)` of a pair whose
/// tooth pair stiffness per unit width is `pair(xi)` on the path of contact `xi` in
/// `[0, g_alpha]`, as one staircase component over s in `[0, p_b)`: `cells` uniform cells cut
/// where a pair enters or leaves a slice, each valued at the mean of the sum over it
/// (Gauss-Legendre on the smooth piece each cell is).
///
/// A constant `pair` gives the rectangular wave exactly: `w k'` with one pair, `2 w k'` with
/// two, switching where the rectangular model does.
pub fn sliced_component(
    pair: impl Fn(f64) -> f64,
    g_alpha: f64,
    pb: f64,
    slices: &[(f64, f64)],
    cells: usize,
) -> Component {
    let frac = |x: f64| x - x.floor();
    let cells = cells.max(1);
    let mut cuts: Vec<f64> = (0..=cells).map(|i| pb * i as f64 / cells as f64).collect();
    let exit = frac(g_alpha / pb);
    for &(_, offset) in slices {
        // A slice sees s' = frac(s / p_b + offset): a pair enters at s' = 0 and leaves at
        // s' = frac(g_alpha / p_b).
        cuts.push(pb * frac(-offset));
        cuts.push(pb * frac(exit - offset));
    }
    cuts.retain(|&c| (0.0..=pb).contains(&c));
    cuts.sort_by(f64::total_cmp);
    cuts.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * pb);
    let slice_sum = |s: f64| -> f64 {
        let mut k = 0.0;
        let mut xi = s;
        while xi <= g_alpha {
            k += pair(xi);
            xi += pb;
        }
        k
    };
    let at = |s: f64| -> f64 {
        slices
            .iter()
            .map(|&(w, offset)| w * slice_sum(pb * frac(s / pb + offset)))
            .sum()
    };
    let gl = Quadrature::new(CELL_POINTS);
    let values: Vec<f64> = cuts
        .windows(2)
        .map(|w| {
            let (mid, half) = (0.5 * (w[0] + w[1]), 0.5 * (w[1] - w[0]));
            gl.nodes
                .iter()
                .zip(&gl.weights)
                .map(|(&x, &wt)| 0.5 * wt * at(mid + half * x))
                .sum()
        })
        .collect();
    // Below 0 and above p_b (a truncated Fourier s(t) rings outside [0, p_b]) the component
    // keeps the values of its two end cells.
    Component {
        phase_offset: 0.0,
        thresholds: cuts[1..cuts.len() - 1].to_vec(),
        values,
    }
}
