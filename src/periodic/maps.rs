//! Maps over parameters: the linear parametric stability chart (closed-form propagators of
//! the stiffness segments, no contact loss) and the design map of two half-width sub-pairs
//! (one continued branch per offset and contact-ratio split, in parallel).

use super::*;

/// Floquet multipliers of the linear model without contact loss (always on the drive side) at
/// `rpm`: the product of the closed-form propagators of the stiffness segments over one mesh
/// period. Its spectral radius above 1 means parametric instability.
pub fn linear_multipliers(cfg: &Config, rpm: f64) -> Result<[Multiplier; 2], ConfigError> {
    crate::teeth::require_identical(cfg, "stability charts")?;
    let model = crate::Model::new(cfg)?;
    Ok(linear_multipliers_of(&model, rpm))
}

fn linear_multipliers_of(model: &crate::Model, rpm: f64) -> [Multiplier; 2] {
    let period = 60.0 / (rpm * model.teeth);
    let mut m = [[1.0, 0.0], [0.0, 1.0]];
    for seg in model.stiffness().segments() {
        let piece = Piece::new(Side::Drive, seg.k_n_m, model.c, model.inv_me, 0.0, model.b);
        let p = piece.contact_matrix((seg.end - seg.start) * period);
        m = [
            [
                p[0][0] * m[0][0] + p[0][1] * m[1][0],
                p[0][0] * m[0][1] + p[0][1] * m[1][1],
            ],
            [
                p[1][0] * m[0][0] + p[1][1] * m[1][0],
                p[1][0] * m[0][1] + p[1][1] * m[1][1],
            ],
        ];
    }
    eigenvalues2(m)
}

/// One cell of a stability chart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChartCell {
    /// Speed, rpm.
    pub rpm: f64,
    /// The varied parameter's value (contact ratio or damping ratio).
    pub value: f64,
    /// Largest Floquet multiplier modulus of the linear model.
    pub spectral_radius: f64,
}

/// Which parameter the chart varies against speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChartAxis {
    /// Contact ratio CR.
    ContactRatio,
    /// Damping ratio zeta.
    DampingRatio,
}

/// The linear parametric stability chart over `rpms` x `values` of `axis`.
pub fn stability_chart(
    cfg: &Config,
    axis: ChartAxis,
    rpms: &[f64],
    values: &[f64],
) -> Result<Vec<ChartCell>, ConfigError> {
    let model = cfg.mesh.stiffness_model;
    if axis == ChartAxis::ContactRatio && model != crate::params::StiffnessModel::Rectangular {
        use crate::schema::Choice;
        return Err(ConfigError::Geometry {
            field: "mesh.stiffness_model".into(),
            value: format!("\"{}\"", model.name()),
            reason: format!(
                "a chart over the contact ratio needs the rectangular model ({} takes the \
                 contact ratio from the geometry)",
                model.name()
            ),
        });
    }
    let mut out = Vec::with_capacity(rpms.len() * values.len());
    for &value in values {
        let mut c = cfg.clone();
        match axis {
            ChartAxis::ContactRatio => c.mesh.contact_ratio = value,
            ChartAxis::DampingRatio => c.mesh.damping_ratio = value,
        }
        let model = crate::Model::new(&c)?;
        for &rpm in rpms {
            let mu = linear_multipliers_of(&model, rpm);
            let spectral_radius = mu.iter().map(|&(re, im)| re.hypot(im)).fold(0.0, f64::max);
            out.push(ChartCell {
                rpm,
                value,
                spectral_radius,
            });
        }
    }
    Ok(out)
}

/// One cell of a two-sub-pair design map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignCell {
    /// Phase offset of the second sub-pair, fraction of the base pitch.
    pub offset: f64,
    /// Contact ratio of the first sub-pair.
    pub cr1: f64,
    /// Contact ratio of the second sub-pair.
    pub cr2: f64,
    /// Largest AC RMS DTE of any stable periodic orbit over the speed range, m (NaN when the
    /// continuation failed).
    pub peak_rms_m: f64,
    /// Largest peak-to-peak DTE of any stable periodic orbit over the speed range, m.
    pub peak_p2p_m: f64,
    /// Folds found (each fold pair is a multiple-solution region with jumps).
    pub folds: usize,
    /// The branch covered the whole speed range without restarts.
    pub complete: bool,
}

/// The design map of a gear made of two half-width sub-pairs with contact ratios `cr1` and
/// `cr_sum - cr1`, the second shifted by `offset` base pitches: for each cell, the period-one
/// branch is continued over `rpm` and its worst stable response reported. Cells run in
/// parallel.
pub fn design_map(
    cfg: &Config,
    offsets: &[f64],
    cr1s: &[f64],
    cr_sum: f64,
    rpm: (f64, f64),
) -> Result<Vec<DesignCell>, ConfigError> {
    use crate::params::{GearKind, SubPair};
    use rayon::prelude::*;
    let mut jobs = Vec::new();
    for &cr1 in cr1s {
        for &offset in offsets {
            let mut c = cfg.clone();
            c.mesh.gear = GearKind::SubPairs;
            c.mesh.sub_pairs = vec![
                SubPair {
                    width_share: 0.5,
                    contact_ratio: cr1,
                    phase: 0.0,
                },
                SubPair {
                    width_share: 0.5,
                    contact_ratio: cr_sum - cr1,
                    phase: offset,
                },
            ];
            c.validate()?;
            jobs.push((offset, cr1, c));
        }
    }
    let opts = ContinuationOptions {
        rpm_from: rpm.0,
        rpm_to: rpm.1,
        ..Default::default()
    };
    Ok(jobs
        .par_iter()
        .map(|(offset, cr1, c)| {
            let (peak_rms_m, peak_p2p_m, folds, complete) = match continue_branch(c, &opts) {
                Ok(b) => {
                    let stable = b.points.iter().filter(|p| p.stable());
                    let (r, p) = stable.fold((0.0f64, 0.0f64), |(r, p), o| {
                        (r.max(o.rms_m), p.max(o.p2p_m))
                    });
                    let folds = b
                        .bifurcations
                        .iter()
                        .filter(|f| f.kind == BifurcationKind::Fold)
                        .count();
                    (
                        r,
                        p,
                        folds,
                        b.complete && !b.points.iter().any(|o| o.after_gap),
                    )
                }
                Err(_) => (f64::NAN, f64::NAN, 0, false),
            };
            DesignCell {
                offset: *offset,
                cr1: *cr1,
                cr2: cr_sum - cr1,
                peak_rms_m,
                peak_p2p_m,
                folds,
                complete,
            }
        })
        .collect())
}
