//! Measurements on sweep curves: up/down hysteresis (jumps and multiple-solution regions),
//! response near a speed, peak prominence and overall level. The paper's claims are judged
//! with these; they are plain functions of the points, so they are tested on synthetic curves.

use serde::Serialize;

use crate::sweep::{Direction, PointResult};

/// Which metric of a point a measurement reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// RMS of x - mean(x), m.
    DteRmsAc,
    /// ODTE of Eq. 7, m.
    Odte,
    /// RDTE of Eq. 7, m.
    Rdte,
    /// Peak-to-peak DTE, m.
    DteP2p,
    /// Mean mesh stiffness, N/m.
    MeanStiffness,
}

impl Metric {
    /// The metric's value at a point.
    pub fn of(self, p: &PointResult) -> f64 {
        match self {
            Metric::DteRmsAc => p.dte_rms_ac_m,
            Metric::Odte => p.odte_m,
            Metric::Rdte => p.rdte_m,
            Metric::DteP2p => p.dte_p2p_m,
            Metric::MeanStiffness => p.mean_stiffness_n_m,
        }
    }
}

/// One sweep direction of a curve as (rpm, value), ascending in rpm.
pub fn branch(points: &[PointResult], dir: Direction, metric: Metric) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.direction == dir)
        .map(|p| (p.rpm, metric.of(p)))
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

/// The larger of the up and down values at each speed, ascending in rpm (the envelope a
/// figure shows when both sweeps are drawn).
pub fn envelope(points: &[PointResult], metric: Metric) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> = Vec::new();
    let mut all: Vec<(f64, f64)> = points.iter().map(|p| (p.rpm, metric.of(p))).collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (r, y) in all {
        match v.last_mut() {
            Some(last) if last.0 == r => last.1 = last.1.max(y),
            _ => v.push((r, y)),
        }
    }
    v
}

/// A contiguous speed band where the up and down sweeps disagree: a multiple-solution region
/// bounded by jumps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Band {
    /// Lowest speed of the band, rpm.
    pub from_rpm: f64,
    /// Highest speed of the band, rpm.
    pub to_rpm: f64,
    /// Largest |up - down| inside the band, in the metric's unit.
    pub max_difference: f64,
    /// Largest |up - down| / max(up, down) inside the band.
    pub max_relative_difference: f64,
}

impl Band {
    /// Width of the band, rpm (0 for a single grid point).
    pub fn width_rpm(&self) -> f64 {
        self.to_rpm - self.from_rpm
    }

    /// Whether the band overlaps [lo, hi] rpm.
    pub fn overlaps(&self, lo: f64, hi: f64) -> bool {
        self.from_rpm <= hi && self.to_rpm >= lo
    }
}

/// Thresholds of the hysteresis detector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HysteresisCriterion {
    /// Minimum |up - down| / max(up, down) at a speed.
    pub relative: f64,
    /// Minimum |up - down| as a fraction of the curve's largest value (ignores noise on a
    /// nearly flat, tiny response).
    pub of_curve_max: f64,
}

impl Default for HysteresisCriterion {
    fn default() -> Self {
        HysteresisCriterion {
            relative: 0.2,
            of_curve_max: 0.05,
        }
    }
}

/// Speed bands where up and down sweeps differ by more than the criterion at every grid
/// speed of the band. Needs both directions on the same grid; returns none otherwise.
pub fn hysteresis_bands(
    points: &[PointResult],
    metric: Metric,
    crit: HysteresisCriterion,
) -> Vec<Band> {
    grow_bands(points, metric, crit, |_| ())
        .into_iter()
        .map(|(b, ())| b)
        .collect()
}

/// The up/down comparison shared by the band detectors: at each grid speed where the sweeps
/// differ by more than `crit`, the band grows if `label` of the resonant (larger) point is the
/// open band's; otherwise a new band starts. None where the directions' grids differ.
fn grow_bands<L: PartialEq>(
    points: &[PointResult],
    metric: Metric,
    crit: HysteresisCriterion,
    label: impl Fn(&PointResult) -> L,
) -> Vec<(Band, L)> {
    let pick = |dir: Direction| {
        let mut v: Vec<&PointResult> = points.iter().filter(|p| p.direction == dir).collect();
        v.sort_by(|a, b| a.rpm.total_cmp(&b.rpm));
        v
    };
    let (up, down) = (pick(Direction::Up), pick(Direction::Down));
    let curve_max = up
        .iter()
        .chain(&down)
        .map(|p| metric.of(p))
        .fold(0.0, f64::max);
    let mut out: Vec<(Band, L)> = Vec::new();
    let mut open = false;
    for (u, d) in up.iter().zip(&down) {
        if u.rpm != d.rpm {
            return Vec::new();
        }
        let (vu, vd) = (metric.of(u), metric.of(d));
        let diff = (vu - vd).abs();
        let rel = diff / vu.max(vd).max(f64::MIN_POSITIVE);
        let hit = rel > crit.relative && diff > crit.of_curve_max * curve_max;
        if hit {
            let l = label(if vu >= vd { u } else { d });
            match out.last_mut() {
                Some((b, open_label)) if open && *open_label == l => {
                    b.to_rpm = u.rpm;
                    b.max_difference = b.max_difference.max(diff);
                    b.max_relative_difference = b.max_relative_difference.max(rel);
                }
                _ => out.push((
                    Band {
                        from_rpm: u.rpm,
                        to_rpm: u.rpm,
                        max_difference: diff,
                        max_relative_difference: rel,
                    },
                    l,
                )),
            }
        }
        open = hit;
    }
    out
}

/// What a multiple-solution region is, read from the dominant mesh order of its resonant
/// (larger) branch: the response frequency over the mesh frequency.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Resonance {
    /// Order 1: the primary resonance (f_m near the natural frequency).
    Primary,
    /// Integer order n >= 2: the superharmonic resonance n f_m near the natural frequency.
    Superharmonic(u32),
    /// Order 1/2: the principal parametric (period-two) resonance.
    Parametric,
    /// Any other order, or none known.
    Other,
}

impl Resonance {
    /// The class of dominant order `order` (within 0.05 of 1/2 or of an integer).
    pub fn of_order(order: Option<f64>) -> Resonance {
        let Some(o) = order.filter(|o| o.is_finite() && *o > 0.0) else {
            return Resonance::Other;
        };
        if (o - 0.5).abs() < 0.05 {
            return Resonance::Parametric;
        }
        let n = o.round();
        if (o - n).abs() >= 0.05 || n < 1.0 {
            Resonance::Other
        } else if n == 1.0 {
            Resonance::Primary
        } else {
            Resonance::Superharmonic(n as u32)
        }
    }

    /// For humans: "primary", "superharmonic 2", "order-1/2 parametric", "other".
    pub fn name(self) -> String {
        match self {
            Resonance::Primary => "primary".into(),
            Resonance::Superharmonic(n) => format!("superharmonic {n}"),
            Resonance::Parametric => "order-1/2 parametric".into(),
            Resonance::Other => "other".into(),
        }
    }
}

/// A multiple-solution band with what it is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LabelledBand {
    /// The band.
    pub band: Band,
    /// The resonance of its resonant branch.
    pub resonance: Resonance,
}

/// Multiple-solution bands separated by what they are: where the up and down sweeps differ
/// (as [`hysteresis_bands`] finds them), each speed is labelled by the dominant order of the
/// branch with the larger response there (the resonant one), and a band ends where the label
/// changes. So a region where the order-1/2 branch and the primary branch follow one another
/// without a gap (low damping, where bands merge) is reported as two bands, each with its
/// own width.
pub fn labelled_bands(
    points: &[PointResult],
    metric: Metric,
    crit: HysteresisCriterion,
) -> Vec<LabelledBand> {
    grow_bands(points, metric, crit, |p| {
        Resonance::of_order(p.dominant_order)
    })
    .into_iter()
    .map(|(band, resonance)| LabelledBand { band, resonance })
    .collect()
}

/// A jump: between two successive speeds of one sweep direction the response changes by a
/// large factor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Jump {
    /// Sweep direction.
    pub direction: Direction,
    /// Speed before the jump, rpm.
    pub from_rpm: f64,
    /// Speed after the jump, rpm.
    pub to_rpm: f64,
    /// Value before.
    pub from_value: f64,
    /// Value after.
    pub to_value: f64,
}

impl Jump {
    /// Mid speed of the jump, rpm.
    pub fn rpm(&self) -> f64 {
        0.5 * (self.from_rpm + self.to_rpm)
    }
}

/// Jumps in each sweep direction: successive points whose values differ by more than `ratio`
/// times and by more than `of_curve_max` of the curve's largest value.
pub fn jumps(points: &[PointResult], metric: Metric, ratio: f64, of_curve_max: f64) -> Vec<Jump> {
    let curve_max = points.iter().map(|p| metric.of(p)).fold(0.0, f64::max);
    let mut out = Vec::new();
    for dir in [Direction::Up, Direction::Down] {
        let seq: Vec<&PointResult> = points.iter().filter(|p| p.direction == dir).collect();
        for w in seq.windows(2) {
            let (a, b) = (metric.of(w[0]), metric.of(w[1]));
            let (lo, hi) = (a.min(b), a.max(b));
            if hi > ratio * lo && hi - lo > of_curve_max * curve_max {
                out.push(Jump {
                    direction: dir,
                    from_rpm: w[0].rpm,
                    to_rpm: w[1].rpm,
                    from_value: a,
                    to_value: b,
                });
            }
        }
    }
    out
}

/// The largest value of `curve` within [lo, hi] rpm, with its speed.
pub fn max_in(curve: &[(f64, f64)], lo: f64, hi: f64) -> Option<(f64, f64)> {
    curve
        .iter()
        .filter(|p| p.0 >= lo && p.0 <= hi)
        .copied()
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// The largest value of the whole curve, with its speed.
pub fn peak(curve: &[(f64, f64)]) -> Option<(f64, f64)> {
    max_in(curve, f64::NEG_INFINITY, f64::INFINITY)
}

/// Mean of the curve's values (the grid is uniform, so this is the speed average).
pub fn level(curve: &[(f64, f64)]) -> f64 {
    if curve.is_empty() {
        return f64::NAN;
    }
    curve.iter().map(|p| p.1).sum::<f64>() / curve.len() as f64
}

/// Prominence of a resonance at `rpm`: the largest value within +-`core` (a fraction of rpm)
/// over the median of the values in the flanks, between `core` and `flank` away. Around 1 means
/// no peak there; `None` without enough points.
pub fn prominence(curve: &[(f64, f64)], rpm: f64, core: f64, flank: f64) -> Option<f64> {
    let top = max_in(curve, rpm * (1.0 - core), rpm * (1.0 + core))?.1;
    let mut flanks: Vec<f64> = curve
        .iter()
        .filter(|p| {
            let d = (p.0 - rpm).abs() / rpm;
            d > core && d <= flank
        })
        .map(|p| p.1)
        .collect();
    if flanks.len() < 2 {
        return None;
    }
    flanks.sort_by(f64::total_cmp);
    let median = flanks[flanks.len() / 2];
    (median > 0.0).then(|| top / median)
}

/// Pearson correlation of two curves' values on the same grid.
pub fn correlation(a: &[(f64, f64)], b: &[(f64, f64)]) -> Option<f64> {
    if a.len() != b.len() || a.len() < 3 {
        return None;
    }
    let n = a.len() as f64;
    let ma = a.iter().map(|p| p.1).sum::<f64>() / n;
    let mb = b.iter().map(|p| p.1).sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x.1 - ma) * (y.1 - mb);
        saa += (x.1 - ma).powi(2);
        sbb += (y.1 - mb).powi(2);
    }
    (saa > 0.0 && sbb > 0.0).then(|| sab / (saa * sbb).sqrt())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A synthetic sweep: `up(rpm)` and `down(rpm)` give the AC RMS of each direction.
    pub(crate) fn synthetic(
        grid: &[f64],
        up: impl Fn(f64) -> f64,
        down: impl Fn(f64) -> f64,
    ) -> Vec<PointResult> {
        let mk = |dir, rpm: f64, v: f64| PointResult {
            direction: dir,
            rpm,
            rdte_m: 2e-4,
            odte_m: v / 10.0,
            odte_rate_m_s: v * 1e4,
            dte_rms_ac_m: v,
            dte_p2p_m: 3.0 * v,
            dte_min_m: 2e-4 - v,
            dte_max_m: 2e-4 + v,
            dte_mean_m: 2e-4,
            mean_stiffness_n_m: 4.6e8,
            contact_mean_stiffness_n_m: 4.6e8,
            separated_fraction: 0.0,
            back_side_fraction: 0.0,
            dominant_order: Some(1.0),
        };
        let mut v: Vec<PointResult> = grid.iter().map(|&r| mk(Direction::Up, r, up(r))).collect();
        v.extend(grid.iter().rev().map(|&r| mk(Direction::Down, r, down(r))));
        v
    }

    fn grid() -> Vec<f64> {
        (0..=120).map(|i| 500.0 + 50.0 * i as f64).collect()
    }

    /// Two adjacent multiple-solution regions that merge into one up/down band (the down sweep
    /// rides an order-1/2 branch from 6000 to 2000 rpm, then the primary branch down to 1250):
    /// the labelled detector reports two bands, with their own widths and kinds, where the
    /// plain one reports a single 4750-rpm band.
    #[test]
    fn merged_bands_are_separated_by_what_they_are() {
        let g = grid();
        let mut pts = synthetic(
            &g,
            |_| 1e-6,
            |r| {
                if (1250.0..=6000.0).contains(&r) {
                    2e-5
                } else {
                    1e-6
                }
            },
        );
        for p in &mut pts {
            p.dominant_order = Some(match (p.direction, p.rpm) {
                (Direction::Down, r) if (2000.0..=6000.0).contains(&r) => 0.5,
                (Direction::Down, _) => 1.0,
                _ => 2.0,
            });
        }
        let plain = hysteresis_bands(&pts, Metric::DteRmsAc, HysteresisCriterion::default());
        assert_eq!(plain.len(), 1);
        assert_eq!((plain[0].from_rpm, plain[0].to_rpm), (1250.0, 6000.0));
        let l = labelled_bands(&pts, Metric::DteRmsAc, HysteresisCriterion::default());
        assert_eq!(l.len(), 2, "{l:?}");
        assert_eq!(l[0].resonance, Resonance::Primary);
        assert_eq!((l[0].band.from_rpm, l[0].band.to_rpm), (1250.0, 1950.0));
        assert_eq!(l[1].resonance, Resonance::Parametric);
        assert_eq!((l[1].band.from_rpm, l[1].band.to_rpm), (2000.0, 6000.0));
        // A band where the up sweep is the resonant branch takes the up sweep's order.
        let mut pts = synthetic(
            &g,
            |r| {
                if (1000.0..=1200.0).contains(&r) {
                    2e-5
                } else {
                    1e-6
                }
            },
            |_| 1e-6,
        );
        for p in &mut pts {
            p.dominant_order = Some(if p.direction == Direction::Up {
                2.0
            } else {
                1.0
            });
        }
        let l = labelled_bands(&pts, Metric::DteRmsAc, HysteresisCriterion::default());
        assert_eq!(l.len(), 1);
        assert_eq!(l[0].resonance, Resonance::Superharmonic(2));
        assert_eq!(l[0].band.width_rpm(), 200.0);
    }

    #[test]
    fn orders_name_resonances() {
        assert_eq!(Resonance::of_order(Some(1.01)), Resonance::Primary);
        assert_eq!(Resonance::of_order(Some(0.499)), Resonance::Parametric);
        assert_eq!(Resonance::of_order(Some(2.97)), Resonance::Superharmonic(3));
        assert_eq!(Resonance::of_order(Some(1.5)), Resonance::Other);
        assert_eq!(Resonance::of_order(None), Resonance::Other);
        assert_eq!(Resonance::of_order(Some(f64::NAN)), Resonance::Other);
    }

    /// A softening resonance: the down sweep stays on the high branch from 3300 down to 2700
    /// rpm, the up sweep jumps up at 3300: one band, 2700..3250 rpm.
    #[test]
    fn jump_is_detected_as_one_band() {
        let base = |r: f64| 1e-6 + 4e-6 / (1.0 + ((r - 3300.0) / 150.0).powi(2));
        let up = |r: f64| {
            if r < 3300.0 {
                1e-6 + 0.5e-6 * (r / 3300.0)
            } else {
                base(r)
            }
        };
        let down = |r: f64| {
            if r >= 3300.0 {
                base(r)
            } else if r >= 2700.0 {
                base(r).max(5e-6 - (3300.0 - r) * 2e-9)
            } else {
                up(r)
            }
        };
        let pts = synthetic(&grid(), up, down);
        let bands = hysteresis_bands(&pts, Metric::DteRmsAc, HysteresisCriterion::default());
        assert_eq!(bands.len(), 1, "{bands:?}");
        assert_eq!(bands[0].from_rpm, 2700.0);
        assert_eq!(bands[0].to_rpm, 3250.0);
        assert!(bands[0].overlaps(3000.0, 3500.0));
        let j = jumps(&pts, Metric::DteRmsAc, 2.0, 0.1);
        assert_eq!(j.len(), 2, "{j:?}");
        assert!(j
            .iter()
            .any(|j| j.direction == Direction::Up && j.to_rpm == 3300.0));
        assert!(j
            .iter()
            .any(|j| j.direction == Direction::Down && j.to_rpm == 2650.0));
    }

    /// Identical up and down sweeps (a resonance without jump), or a difference below the
    /// thresholds, give no band.
    #[test]
    fn no_jump_no_band() {
        let f = |r: f64| 1e-6 + 4e-6 / (1.0 + ((r - 3300.0) / 150.0).powi(2));
        let pts = synthetic(&grid(), f, f);
        assert!(
            hysteresis_bands(&pts, Metric::DteRmsAc, HysteresisCriterion::default()).is_empty()
        );
        let g = |r: f64| f(r) * 1.1; // 10 % apart everywhere: below the 20 % criterion
        let pts = synthetic(&grid(), f, g);
        assert!(
            hysteresis_bands(&pts, Metric::DteRmsAc, HysteresisCriterion::default()).is_empty()
        );
        // A smooth, sharp resonance is not a jump either.
        assert!(jumps(&pts, Metric::DteRmsAc, 2.0, 0.1).is_empty());
    }

    #[test]
    fn prominence_level_and_correlation() {
        let f = |r: f64| 1e-6 + 4e-6 / (1.0 + ((r - 3300.0) / 100.0).powi(2));
        let pts = synthetic(&grid(), f, f);
        let env = envelope(&pts, Metric::DteRmsAc);
        assert_eq!(env.len(), 121);
        let p = prominence(&env, 3300.0, 0.05, 0.3).unwrap();
        assert!(p > 3.0, "prominence at the peak {p}");
        let flat = prominence(&env, 1000.0, 0.05, 0.3).unwrap();
        assert!((flat - 1.0).abs() < 0.1, "prominence off the peak {flat}");
        assert_eq!(peak(&env).unwrap().0, 3300.0);
        let scaled: Vec<(f64, f64)> = env.iter().map(|p| (p.0, 2.0 * p.1)).collect();
        assert!((correlation(&env, &scaled).unwrap() - 1.0).abs() < 1e-12);
        assert!((level(&scaled) / level(&env) - 2.0).abs() < 1e-12);
    }
}
