//! The eleven claims of the paper (`docs/MODEL.md`), each judged by a computed criterion on
//! the study's results: the criterion is stated, the numbers measured, a verdict per part.

use serde::Serialize;

use super::{Plan, Results, BACKLASH_M, CR_ABOVE, CR_BELOW, TORQUES, UNEQUAL_PAIRS, ZETAS};
use crate::analysis::{
    branch, envelope, hysteresis_bands, jumps, labelled_bands, level, max_in, peak, prominence,
    Band, HysteresisCriterion, LabelledBand, Metric, Resonance,
};
use crate::spectrum::Window;
use crate::sweep::{Direction, PointResult};

/// How a claim fared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Every part of the criterion holds.
    Reproduced,
    /// Some parts hold.
    Partly,
    /// No part holds.
    NotReproduced,
    /// A curve it needs failed or is missing.
    NotEvaluated,
}

impl Verdict {
    /// Human text.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::Partly => "partly",
            Verdict::NotReproduced => "not reproduced",
            Verdict::NotEvaluated => "not evaluated",
        }
    }

    fn of(parts: &[bool]) -> Verdict {
        let n = parts.iter().filter(|&&p| p).count();
        if n == parts.len() {
            Verdict::Reproduced
        } else if n == 0 {
            Verdict::NotReproduced
        } else {
            Verdict::Partly
        }
    }
}

/// One claim of the paper judged against the computation.
#[derive(Debug, Clone, Serialize)]
pub struct ClaimResult {
    /// Number in `docs/MODEL.md`'s list (1..=11).
    pub number: u32,
    /// The claim, as the paper makes it.
    pub claim: String,
    /// The computed criterion, stated before the numbers.
    pub criterion: String,
    /// What was measured.
    pub measured: Vec<String>,
    /// The result of each part of the criterion, in order.
    pub parts: Vec<bool>,
    /// The verdict.
    pub verdict: Verdict,
    /// Figures that show it.
    pub figures: Vec<String>,
}

fn um(x: f64) -> String {
    format!("{:.3} µm", x * 1e6)
}

/// Metric used for the response level of a curve: RMS of x - mean(x), i.e. the vibration.
pub const LEVEL_METRIC: Metric = Metric::DteRmsAc;

/// Claim-evaluation context: the curves with their failures.
struct Ctx<'a> {
    r: &'a Results,
    f_pr: f64,
}

impl Ctx<'_> {
    fn pts(&self, id: &str) -> Result<&[PointResult], String> {
        match self.r.curves.get(id) {
            None => Err(format!("curve {id} was not computed")),
            Some(c) => match &c.error {
                Some(e) => Err(format!("curve {id} failed: {e}")),
                None => Ok(&c.points),
            },
        }
    }
    fn env(&self, id: &str) -> Result<Vec<(f64, f64)>, String> {
        Ok(envelope(self.pts(id)?, LEVEL_METRIC))
    }
    fn level(&self, id: &str) -> Result<f64, String> {
        let p = self.pts(id)?;
        Ok(p.iter().map(|p| LEVEL_METRIC.of(p)).sum::<f64>() / p.len() as f64)
    }
    fn bands(&self, id: &str) -> Result<Vec<Band>, String> {
        Ok(hysteresis_bands(
            self.pts(id)?,
            LEVEL_METRIC,
            HysteresisCriterion::default(),
        ))
    }
    fn labelled(&self, id: &str) -> Result<Vec<LabelledBand>, String> {
        Ok(labelled_bands(
            self.pts(id)?,
            LEVEL_METRIC,
            HysteresisCriterion::default(),
        ))
    }
}

fn labelled_text(b: &[LabelledBand]) -> String {
    if b.is_empty() {
        return "none".into();
    }
    b.iter()
        .map(|b| {
            format!(
                "{:.0}-{:.0} rpm {}",
                b.band.from_rpm,
                b.band.to_rpm,
                b.resonance.name()
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn bands_text(b: &[Band]) -> String {
    if b.is_empty() {
        return "none".into();
    }
    b.iter()
        .map(|b| format!("{:.0}-{:.0} rpm", b.from_rpm, b.to_rpm))
        .collect::<Vec<_>>()
        .join(", ")
}

fn total_width(b: &[Band], step: f64) -> f64 {
    b.iter().map(|b| b.width_rpm() + step).sum()
}

/// Evaluates the eleven claims of `docs/MODEL.md` on the study's results.
pub fn evaluate(plan: &Plan, results: &Results) -> Vec<ClaimResult> {
    let d = plan.options.base.derived();
    let cx = Ctx {
        r: results,
        f_pr: d.primary_resonance_rpm,
    };
    let step = plan
        .options
        .grid
        .rpm()
        .get(1)
        .map(|r| r - plan.options.grid.rpm()[0])
        .unwrap_or(50.0);
    let texts = claim_texts();
    let mut out = Vec::new();
    type Eval<'a> = Box<dyn Fn(&Ctx) -> Result<(String, Vec<String>, Vec<bool>), String> + 'a>;
    let evals: Vec<(u32, Vec<&str>, Eval)> = vec![
        (1, vec!["fig06"], Box::new(claim1)),
        (
            2,
            vec!["fig06", "waterfall-normal", "waterfall-phasing"],
            Box::new(move |cx| claim2(cx, step)),
        ),
        (3, vec!["fig07"], Box::new(claim3)),
        (4, vec!["fig08"], Box::new(claim4)),
        (5, vec!["fig09", "fig10"], Box::new(claim5)),
        (6, vec!["fig11", "fig12"], Box::new(claim6)),
        (7, vec!["fig13"], Box::new(claim7)),
        (8, vec!["fig14", "fig15"], Box::new(claim8)),
        (9, vec!["fig16"], Box::new(claim9)),
        (10, vec!["fig17"], Box::new(claim10)),
        (
            11,
            vec!["claim11-offsets"],
            Box::new(|cx| claim11(cx, &plan.options.offsets)),
        ),
    ];
    for (n, figs, f) in evals {
        let claim = texts[n as usize - 1].to_string();
        let figures = figs.iter().map(|s| s.to_string()).collect();
        match f(&cx) {
            Ok((criterion, measured, parts)) => out.push(ClaimResult {
                number: n,
                claim,
                criterion,
                measured,
                verdict: Verdict::of(&parts),
                parts,
                figures,
            }),
            Err(why) => out.push(ClaimResult {
                number: n,
                claim,
                criterion: String::new(),
                measured: vec![why],
                parts: vec![],
                verdict: Verdict::NotEvaluated,
                figures,
            }),
        }
    }
    out
}

/// The claims, as `docs/MODEL.md` lists them.
pub fn claim_texts() -> [&'static str; 11] {
    [
        "Normal gear: jumps at the primary resonance and at the superharmonic resonance.",
        "Phasing gear: no primary resonance; only weak odd superharmonic resonances; overlap (multiple-solution) regions almost undetectable; slightly lower average mesh stiffness than normal.",
        "CR = 1.9: phasing excites only odd superharmonics.",
        "CR > 1.5 phasing: responses near CR 2.0 or 1.5 smaller than near 1.75.",
        "CR < 1.5 phasing: amplitudes largest at CR = 1.1, not 1.25; CR < 1.5 responds more than CR > 1.5.",
        "CR = 1.25 phasing at 1565 rpm (up-sweep): strong component at twice the tooth mesh frequency; at 3260 rpm: strong component at the tooth mesh frequency (subharmonic of the phasing gear).",
        "CR = 1.5 phasing: no jumps, no resonance, steady response at all speeds.",
        "Damping: response falls as damping rises; below about zeta = 0.04 the phasing gear's subharmonic resonance (the normal gear's primary) dominates with wide multiple-solution regions.",
        "Backlash: the normal gear bends right (hardening, double-sided contact) at small backlash; the phasing gear does not.",
        "Torque: amplitude proportional to input torque, trends alike.",
        "Suggested, not computed by the paper: unequal pairs whose CRs sum to 3.0 (1.4 + 1.6, 1.3 + 1.7) with suitable phasing behave like 1.5 + 1.5.",
    ]
}

type Eval = Result<(String, Vec<String>, Vec<bool>), String>;

fn near(jumps: &[crate::analysis::Jump], lo: f64, hi: f64) -> Vec<f64> {
    jumps
        .iter()
        .map(|j| j.rpm())
        .filter(|&r| r >= lo && r <= hi)
        .collect()
}

fn claim1(cx: &Ctx) -> Eval {
    let pts = cx.pts("normal-cr1.75")?;
    let j = jumps(pts, LEVEL_METRIC, 2.0, 0.1);
    let bands = cx.bands("normal-cr1.75")?;
    let (pl, ph) = (0.6 * cx.f_pr, 1.15 * cx.f_pr);
    let (sl, sh) = (0.6 * cx.f_pr / 2.0, 1.15 * cx.f_pr / 2.0);
    let jp = near(&j, pl, ph);
    let js = near(&j, sl, sh);
    let bp = bands.iter().any(|b| b.overlaps(pl, ph));
    let bs = bands.iter().any(|b| b.overlaps(sl, sh));
    Ok((
        format!(
            "A jump is a change by more than 2x between successive speeds of one sweep (and by more than 10 % of the curve's maximum) of the AC RMS DTE; a multiple-solution band is where up and down sweeps differ by more than 20 % (and 5 % of the maximum). Reproduced if a jump and a band lie in the primary window {pl:.0}-{ph:.0} rpm (0.6-1.15 f_n) and in the superharmonic window {sl:.0}-{sh:.0} rpm."
        ),
        vec![
            format!("jumps (rpm): {}", j.iter().map(|j| format!("{:.0} {}", j.rpm(), j.direction.as_str())).collect::<Vec<_>>().join(", ")),
            format!("multiple-solution bands: {}", bands_text(&bands)),
        ],
        vec![!jp.is_empty() && bp, !js.is_empty() && bs],
    ))
}

fn claim2(cx: &Ctx, step: f64) -> Eval {
    let (n, p) = ("normal-cr1.75", "phasing-cr1.75");
    let (ne, pe) = (cx.env(n)?, cx.env(p)?);
    let (lo, hi) = (0.85 * cx.f_pr, 1.15 * cx.f_pr);
    let np = max_in(&ne, lo, hi).ok_or("no points near the primary resonance")?;
    let pp = max_in(&pe, lo, hi).ok_or("no points near the primary resonance")?;
    let primary_ratio = pp.1 / np.1;
    let (ng, pg) = (peak(&ne).unwrap_or_default(), peak(&pe).unwrap_or_default());
    let weak = pg.1 / ng.1;
    let odd3 = prominence(&pe, cx.f_pr / 3.0, 0.05, 0.25).unwrap_or(f64::NAN);
    let (nb, pb) = (cx.bands(n)?, cx.bands(p)?);
    let (nw, pw) = (total_width(&nb, step), total_width(&pb, step));
    let k = |id: &str, m: fn(&PointResult) -> f64| -> Result<f64, String> {
        let pts = cx.pts(id)?;
        Ok(pts.iter().map(m).sum::<f64>() / pts.len() as f64)
    };
    let (nk, pk) = (
        k(n, |p| p.mean_stiffness_n_m)?,
        k(p, |p| p.mean_stiffness_n_m)?,
    );
    let (nkc, pkc) = (
        k(n, |p| p.contact_mean_stiffness_n_m)?,
        k(p, |p| p.contact_mean_stiffness_n_m)?,
    );
    let dk = pk / nk - 1.0;
    let cycle_mean = |id: &str| {
        cx.r.curves
            .get(id)
            .map(|c| crate::stiffness::MeshStiffness::new(&c.spec.config).cycle_mean())
            .unwrap_or(f64::NAN)
    };
    let (nc, pc) = (cycle_mean(n), cycle_mean(p));
    Ok((
        "(a) no primary resonance: the phasing gear's largest AC RMS DTE within 0.85-1.15 f_n is below 0.2 of the normal gear's there; (b) weak superharmonics only: its largest response anywhere is below 0.5 of the normal gear's, and it has no resonance at the normal gear's third-order superharmonic (prominence at f_n/3 below 1.5); (c) multiple-solution bands of total width at most 10 % of the normal gear's; (d) average mesh stiffness (time mean of k over the averaging window, mean over all speeds) lower than the normal gear's by 0 to 5 %.".into(),
        vec![
            format!("near f_n: phasing {} at {:.0} rpm vs normal {} at {:.0} rpm (ratio {primary_ratio:.3})", um(pp.1), pp.0, um(np.1), np.0),
            format!("largest response: phasing {} at {:.0} rpm vs normal {} at {:.0} rpm (ratio {weak:.3}); phasing prominence at f_n/3: {odd3:.2}", um(pg.1), pg.0, um(ng.1), ng.0),
            format!("bands: phasing {} (total {pw:.0} rpm) vs normal {} (total {nw:.0} rpm)", bands_text(&pb), bands_text(&nb)),
            format!("mean stiffness: phasing {:.4e} vs normal {:.4e} N/m ({:+.3} %); contact-weighted (k counted only in contact): phasing {:.4e} vs normal {:.4e} N/m; exact cycle means of k(t) with L = 30: phasing {:.4e}, normal {:.4e} N/m (both are k0 = {:.4e} with the exact sawtooth)", pk, nk, dk * 100.0, pkc, nkc, pc, nc, cx.r.curves.get(n).map(|c| c.spec.config.mesh.mean_stiffness_n_m).unwrap_or(f64::NAN)),
        ],
        vec![primary_ratio < 0.2, weak < 0.5 && odd3 < 1.5, pw <= 0.1 * nw, dk < 0.0 && dk > -0.05],
    ))
}

fn order_prominences(env: &[(f64, f64)], f_pr: f64) -> Vec<(u32, f64)> {
    (1..=6)
        .filter_map(|n| {
            let rpm = f_pr / n as f64;
            prominence(env, rpm, 0.05, 0.25).map(|p| (n, p))
        })
        .collect()
}

fn claim3(cx: &Ctx) -> Eval {
    let pe = cx.env("phasing-cr1.9")?;
    let ne = cx.env("normal-cr1.9")?;
    let pp = order_prominences(&pe, cx.f_pr);
    let np = order_prominences(&ne, cx.f_pr);
    let get =
        |v: &[(u32, f64)], n: u32| v.iter().find(|p| p.0 == n).map(|p| p.1).unwrap_or(f64::NAN);
    let fmt = |v: &[(u32, f64)]| {
        v.iter()
            .map(|(n, p)| format!("n={n}: {p:.2}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let odd_absent = [3u32, 5].iter().all(|&n| get(&pp, n) < 1.5);
    let even_present = [2u32, 4].iter().any(|&n| get(&pp, n) >= 1.5);
    Ok((
        "Resonances n f_m = f_n sit at f_n/n; the phasing gear's stiffness has period 1/(2 f_m), so only even n (its own 1st, 3rd... superharmonics in the paper's counting) should respond. Prominence = largest AC RMS within 5 % of f_n/n over the median of the flanks 5-25 % away. Reproduced if the phasing gear has a resonance (prominence >= 1.5) at n = 2 or 4 and none at n = 3 and 5. (n = 1 is the subharmonic resonance, judged in claim 8.)".into(),
        vec![format!("phasing CR 1.9 prominence: {}", fmt(&pp)), format!("normal CR 1.9 prominence: {}", fmt(&np))],
        vec![even_present, odd_absent],
    ))
}

fn claim4(cx: &Ctx) -> Eval {
    let mut lv = Vec::new();
    for cr in CR_ABOVE {
        lv.push((cr, cx.level(&format!("phasing-cr{cr}"))?));
    }
    let at = |cr: f64| {
        lv.iter()
            .find(|p| p.0 == cr)
            .map(|p| p.1)
            .unwrap_or(f64::NAN)
    };
    Ok((
        "Response level = mean AC RMS DTE over all speeds of both sweeps. Reproduced if the level at CR 1.75 exceeds both the level at CR 1.55 (near 1.5) and at CR 2.0.".into(),
        vec![lv.iter().map(|(c, l)| format!("CR {c}: {}", um(*l))).collect::<Vec<_>>().join(", ")],
        vec![at(1.75) > at(1.55), at(1.75) > at(2.0)],
    ))
}

fn claim5(cx: &Ctx) -> Eval {
    let mut below = Vec::new();
    for cr in CR_BELOW {
        below.push((cr, cx.level(&format!("phasing-cr{cr}"))?));
    }
    let mut above = Vec::new();
    for cr in CR_ABOVE {
        above.push((cr, cx.level(&format!("phasing-cr{cr}"))?));
    }
    let max_cr = below
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|p| p.0)
        .unwrap_or(f64::NAN);
    let mut peaks = Vec::new();
    for cr in CR_BELOW {
        let pts = cx.pts(&format!("phasing-cr{cr}"))?;
        let o = peak(&envelope(pts, Metric::Odte))
            .map(|p| p.1)
            .unwrap_or(f64::NAN);
        let r = peak(&envelope(pts, Metric::DteRmsAc))
            .map(|p| p.1)
            .unwrap_or(f64::NAN);
        peaks.push(format!("CR {cr}: {} / {}", um(o), um(r)));
    }
    let mean = |v: &[(f64, f64)]| v.iter().map(|p| p.1).sum::<f64>() / v.len() as f64;
    let (mb, ma) = (mean(&below), mean(&above));
    Ok((
        "Response level = mean AC RMS DTE over all speeds of both sweeps. Reproduced if, among CR 1.1, 1.2, 1.25, 1.3, 1.4, the largest level is at CR 1.1, and the mean level of these exceeds the mean level of CR 1.55..2.0.".into(),
        vec![
            below.iter().map(|(c, l)| format!("CR {c}: {}", um(*l))).collect::<Vec<_>>().join(", "),
            format!("largest at CR {max_cr}; mean CR < 1.5: {}, mean CR > 1.5: {}", um(mb), um(ma)),
            format!("for information, peak ODTE / peak AC RMS DTE: {}", peaks.join(", ")),
        ],
        vec![max_cr == 1.1, mb > ma],
    ))
}

fn claim6(cx: &Ctx) -> Eval {
    let mut measured = Vec::new();
    let mut parts = Vec::new();
    for (rpm, want) in [(1565.0, 2.0), (3260.0, 1.0)] {
        let id = format!("phasing-cr1.25-{rpm}rpm");
        let t = cx.r.traces.get(&id).ok_or(format!("trace {id} missing"))?;
        let tr = t.trace.as_ref().ok_or(format!(
            "trace {id} failed: {}",
            t.error.clone().unwrap_or_default()
        ))?;
        let sp = tr.spectrum(Window::Hann);
        let orders = sp.mesh_orders(tr.mesh_frequency_hz);
        let amp_at = |o: f64| {
            orders
                .iter()
                .zip(&sp.amplitude)
                .filter(|(x, _)| (**x - o).abs() < 0.05)
                .map(|(_, a)| *a)
                .fold(0.0, f64::max)
        };
        let dom = sp
            .dominant_frequency_hz()
            .map(|f| f / tr.mesh_frequency_hz)
            .unwrap_or(f64::NAN);
        measured.push(format!(
            "{rpm} rpm: dominant order {dom:.3}; amplitude at order 1: {}, order 2: {}, order 4: {}",
            um(amp_at(1.0)),
            um(amp_at(2.0)),
            um(amp_at(4.0))
        ));
        parts.push((dom - want).abs() < 0.05);
    }
    Ok((
        "Traces of the CR 1.25 phasing gear reached by sweeping up the grid. Reproduced if the strongest spectral line of the DTE is at mesh order 2 at 1565 rpm and at mesh order 1 at 3260 rpm (within 0.05 orders).".into(),
        measured,
        parts,
    ))
}

fn claim7(cx: &Ctx) -> Eval {
    let mut measured = Vec::new();
    let mut parts = Vec::new();
    let normal_peak = peak(&cx.env("normal-cr1.5")?)
        .map(|p| p.1)
        .unwrap_or(f64::NAN);
    for id in ["phasing-cr1.5", "phasing-cr1.5-exact"] {
        let pts = cx.pts(id)?;
        let j = jumps(pts, LEVEL_METRIC, 2.0, 0.1);
        let b = cx.bands(id)?;
        let env = cx.env(id)?;
        let pk = peak(&env).unwrap_or_default();
        let ratio = pk.1 / normal_peak;
        let lvl = cx.level(id)?;
        measured.push(format!(
            "{id}: multiple-solution bands {}; largest response {} at {:.0} rpm = {ratio:.4} of the normal CR 1.5 gear's peak; mean level {}; {} steps of more than 2x between successive speeds of one sweep (narrow peaks of a tiny response, identical up and down)",
            bands_text(&b),
            um(pk.1),
            pk.0,
            um(lvl),
            j.len(),
        ));
        if id == "phasing-cr1.5" {
            parts.push(b.is_empty());
            parts.push(ratio < 0.1);
        }
    }
    Ok((
        "For the paper's model (L = 30): (a) no jump phenomenon: no multiple-solution band (claim 1's detector: up and down sweeps agree everywhere); (b) no resonance: its largest AC RMS DTE anywhere is below 0.1 of the normal CR 1.5 gear's peak. The exact-sawtooth curve is shown for comparison: its stiffness is constant, so its response is the static deflection. With L = 30, Eq. 1 sees the Gibbs ringing of s(t) below 0 near each cycle start as short k_max pulses, which keep a small, sharply peaked response alive.".into(),
        measured,
        parts,
    ))
}

fn claim8(cx: &Ctx) -> Eval {
    let mut lv = Vec::new();
    for z in ZETAS {
        let id = if z == 0.07 {
            "phasing-cr1.75".to_string()
        } else {
            format!("phasing-zeta{z}")
        };
        lv.push((z, id.clone(), cx.level(&id)?));
    }
    let falls = lv.windows(2).all(|w| w[1].2 < w[0].2);
    let (pl, ph) = (0.6 * cx.f_pr, 1.15 * cx.f_pr);
    let widest_near_primary = |id: &str| -> Result<f64, String> {
        Ok(cx
            .bands(id)?
            .iter()
            .filter(|b| b.overlaps(pl, ph))
            .map(|b| b.width_rpm())
            .fold(0.0, f64::max))
    };
    let w002 = widest_near_primary("phasing-zeta0.02")?;
    let w004 = widest_near_primary("phasing-zeta0.04")?;
    let w007 = widest_near_primary("phasing-cr1.75")?;
    // The normal gear's superharmonic band: the order-2 region near f_n / 2, separated from
    // the primary and order-1/2 regions it can merge with at low damping.
    let normal = cx.labelled("normal-zeta0.04")?;
    let sup = normal
        .iter()
        .filter(|b| b.resonance == Resonance::Superharmonic(2))
        .filter(|b| b.band.overlaps(0.6 * cx.f_pr / 2.0, 1.15 * cx.f_pr / 2.0))
        .map(|b| b.band.width_rpm())
        .fold(0.0, f64::max);
    let dom = |id: &str| -> Result<Option<f64>, String> {
        let pts = cx.pts(id)?;
        let env = envelope(pts, LEVEL_METRIC);
        let pk = peak(&env).map(|p| p.0).unwrap_or(f64::NAN);
        Ok(pts
            .iter()
            .filter(|p| p.rpm == pk)
            .max_by(|a, b| a.dte_rms_ac_m.total_cmp(&b.dte_rms_ac_m))
            .and_then(|p| p.dominant_order))
    };
    let d002 = dom("phasing-zeta0.02")?;
    let sub_dominates = d002.is_some_and(|o| (o - 1.0).abs() < 0.05);
    Ok((
        "(a) the response level (mean AC RMS DTE) falls at every step of zeta = 0.02, 0.04, 0.07, 0.10, 0.15; (b) at zeta = 0.02 the phasing gear's largest response is the subharmonic one (dominant mesh order 1), and its widest multiple-solution band touching 0.6-1.15 f_n at zeta 0.02 and 0.04 is wider than the normal gear's superharmonic band at zeta 0.04 (its order-2 multiple-solution band touching 0.6-1.15 f_n / 2, each band labelled by the dominant order of its resonant branch, so that merged primary and order-1/2 regions are not counted), while at zeta 0.07 it is narrower.".into(),
        vec![
            lv.iter().map(|(z, _, l)| format!("zeta {z}: {}", um(*l))).collect::<Vec<_>>().join(", "),
            format!("phasing widest band near f_n: zeta 0.02: {w002:.0} rpm, 0.04: {w004:.0} rpm, 0.07: {w007:.0} rpm; normal zeta 0.04 superharmonic band: {sup:.0} rpm"),
            format!("normal zeta 0.04 bands by kind: {}", labelled_text(&normal)),
            format!("dominant order at the phasing zeta 0.02 peak: {}", d002.map(|o| format!("{o:.3}")).unwrap_or("-".into())),
        ],
        vec![falls, sub_dominates && w002 > sup && w004 > sup && w007 < w004],
    ))
}

fn claim9(cx: &Ctx) -> Eval {
    let mut measured = Vec::new();
    // The primary-resonance response: points whose strongest line is at mesh order 1, within
    // 0.6-1.5 f_n (other branches there, e.g. the order-1/2 parametric one, are excluded).
    let peak_rpm = |id: &str| -> Result<(f64, f64), String> {
        let pts = cx.pts(id)?;
        let back = pts.iter().map(|p| p.back_side_fraction).fold(0.0, f64::max);
        let best = pts
            .iter()
            .filter(|p| p.rpm >= 0.6 * cx.f_pr && p.rpm <= 1.5 * cx.f_pr)
            .filter(|p| p.dominant_order.is_some_and(|o| (o - 1.0).abs() < 0.05))
            .max_by(|a, b| LEVEL_METRIC.of(a).total_cmp(&LEVEL_METRIC.of(b)));
        Ok((best.map(|p| p.rpm).unwrap_or(f64::NAN), back))
    };
    let small = BACKLASH_M[0];
    let sid = |gear: &str, bl: f64| {
        if bl == 400e-6 {
            format!("{gear}-cr1.75")
        } else {
            format!("{gear}-backlash{}um", (bl * 1e6).round())
        }
    };
    let (n_small, n_back) = peak_rpm(&sid("normal", small))?;
    let (n_ref, _) = peak_rpm("normal-cr1.75")?;
    let mut phasing_back = 0.0f64;
    let mut phasing_peaks = Vec::new();
    for &bl in &BACKLASH_M {
        let (r, b) = peak_rpm(&sid("phasing", bl))?;
        phasing_back = phasing_back.max(b);
        phasing_peaks.push(r);
    }
    let spread = phasing_peaks.iter().fold(0.0f64, |a, &r| {
        a.max((r - phasing_peaks[phasing_peaks.len() - 1]).abs())
    }) / cx.f_pr;
    measured.push(format!(
        "normal: largest primary-resonance response (dominant order 1, 0.6-1.5 f_n) at {n_small:.0} rpm for 2b = {:.0} µm vs {n_ref:.0} rpm for 400 µm; largest back-side fraction at 2b = {:.0} µm: {n_back:.3}",
        small * 1e6,
        small * 1e6
    ));
    measured.push(format!(
        "phasing: peaks at {} rpm for 2b = {} µm; largest back-side fraction {phasing_back:.3}",
        phasing_peaks
            .iter()
            .map(|r| format!("{r:.0}"))
            .collect::<Vec<_>>()
            .join(", "),
        BACKLASH_M
            .iter()
            .map(|b| format!("{:.0}", b * 1e6))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    Ok((
        format!("(a) normal gear bends right: at the smallest backlash (2b = {:.0} µm) it has back-side contact (fraction > 0.01 at some speed) and the speed of its largest primary-resonance response (points with dominant mesh order 1 within 0.6-1.5 f_n) is above that at 2b = 400 µm; (b) the phasing gear does not: no back-side contact (fraction <= 0.01) at any backlash and its peak speed moves by less than 5 % of f_n.", small * 1e6),
        measured,
        vec![n_back > 0.01 && n_small > n_ref, phasing_back <= 0.01 && spread < 0.05],
    ))
}

fn claim10(cx: &Ctx) -> Eval {
    let reference = branch(cx.pts("phasing-cr1.75")?, Direction::Up, LEVEL_METRIC);
    let mut worst = 0.0f64;
    let mut corr_min = 1.0f64;
    let mut measured = Vec::new();
    for t in TORQUES {
        if t == 150.0 {
            continue;
        }
        let c = branch(
            cx.pts(&format!("phasing-torque{t}"))?,
            Direction::Up,
            LEVEL_METRIC,
        );
        let mut devs: Vec<f64> = c
            .iter()
            .zip(&reference)
            .map(|(a, b)| ((a.1 / t) / (b.1 / 150.0) - 1.0).abs())
            .collect();
        devs.sort_by(f64::total_cmp);
        let median = devs.get(devs.len() / 2).copied().unwrap_or(f64::NAN);
        let corr = crate::analysis::correlation(&c, &reference).unwrap_or(f64::NAN);
        worst = worst.max(median);
        corr_min = corr_min.min(corr);
        measured.push(format!(
            "Ti = {t} N m: median |(x/Ti) / (x_150/150) - 1| = {median:.2e}, correlation {corr:.4}"
        ));
    }
    Ok((
        "Up sweeps of the phasing gear at Ti = 50, 100, 200, 300 N m against 150 N m. Reproduced if the AC RMS DTE divided by Ti deviates from the 150 N m curve by a median of less than 10 % (proportional), and every curve correlates with it above 0.95 (trends alike).".into(),
        measured,
        vec![worst < 0.1, corr_min > 0.95],
    ))
}

fn claim11(cx: &Ctx, offsets: &[f64]) -> Eval {
    let lv = |id: &str| -> Result<f64, String> {
        Ok(level(&branch(cx.pts(id)?, Direction::Up, LEVEL_METRIC)))
    };
    let sub15 = lv("scan-1.5+1.5-off0.5")?;
    let eq1_15 = lv("scan-phasing-cr1.5")?;
    let phasing = lv("scan-phasing-cr1.75")?;
    let normal = lv("scan-normal-cr1.75")?;
    let mut measured = vec![format!(
        "levels: normal CR 1.75 {}; half-pitch phasing CR 1.75 (Eq. 1) {}; 1.5 + 1.5 by Eq. 1 with L = 30 {}; 1.5 + 1.5 as two sub-pairs {}",
        um(normal),
        um(phasing),
        um(eq1_15),
        um(sub15)
    )];
    let mut parts = Vec::new();
    let step = offsets.get(1).map(|o| o - offsets[0]).unwrap_or(0.1);
    for (a, b) in UNEQUAL_PAIRS {
        let mut scan = Vec::new();
        for &off in offsets {
            scan.push((off, lv(&format!("scan-{a}+{b}-off{off}"))?));
        }
        let best = scan
            .iter()
            .copied()
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .ok_or("empty scan")?;
        let eq = lv(&format!("scan-{a}+{b}-equal-tooth"))?;
        let interleave = 2.0 - a;
        measured.push(format!(
            "{a} + {b}: {}; best offset {} with {} ({:.3} of the normal gear's, {:.3} of the CR 1.75 phasing gear's); with equal tooth stiffness at offset {interleave:.1}: {}",
            scan.iter().map(|(o, l)| format!("{o}: {}", um(*l))).collect::<Vec<_>>().join(", "),
            best.0,
            um(best.1),
            best.1 / normal,
            best.1 / phasing,
            um(eq)
        ));
        parts.push(best.1 < phasing);
        parts.push((best.0 - interleave).abs() <= step * 0.5 + 1e-9);
        parts.push(best.1 <= 2.0 * eq1_15);
    }
    Ok((
        format!("Response level = mean AC RMS DTE of an up sweep on the scan grid; the second half-width pair's phase offset is scanned in steps of {step} base pitch. For each unequal pair: (a) at its best offset it vibrates less than the paper's reference phasing gear (half-pitch CR 1.75), as 1.5 + 1.5 does; (b) the best offset is the one that interleaves the two pairs' double-contact intervals, 2 - CR1 (within half a scan step); (c) its level is at most twice that of 1.5 + 1.5 in the paper's model (Eq. 1, L = 30; as two sub-pairs 1.5 + 1.5 cancels exactly and vibrates not at all, which no unequal pair can match). Sub-pairs keep their own k_min = w k0 / CR (Eq. 2 per pair), so the stiffness steps of 1.4 and 1.6 differ in size and cannot cancel exactly; with equal tooth stiffness they cancel at 2 - CR1 (shown for reference)."),
        measured,
        parts,
    ))
}

#[cfg(test)]
mod tests {
    use super::super::{plan, CurveResult, CurveSpec, FigureKind, PaperOptions};
    use super::*;
    use crate::analysis::tests::synthetic;
    use crate::params::Config;
    use crate::sweep::SpeedGrid;

    fn grid() -> Vec<f64> {
        (0..=120).map(|i| 500.0 + 50.0 * i as f64).collect()
    }

    fn results_with(id: &str, pts: Vec<PointResult>) -> Results {
        let mut r = Results::default();
        let spec = CurveSpec {
            id: id.into(),
            label: id.into(),
            config: Config::default(),
            grid: SpeedGrid::from_points(grid()).unwrap(),
            direction: Direction::Both,
            spectra: None,
        };
        r.curves.insert(
            id.into(),
            CurveResult {
                spec,
                points: pts,
                spectra: vec![],
                error: None,
            },
        );
        r
    }

    /// Claim 1 on synthetic curves: jumps in both resonance windows give "reproduced"; a
    /// curve without jumps gives "not reproduced"; a missing curve gives "not evaluated".
    #[test]
    fn claim1_judges_synthetic_curves() {
        let res = |f: f64, r: f64| 1e-6 + 5e-6 / (1.0 + ((r - f) / 100.0).powi(2));
        let up = |r: f64| {
            if (2700.0..3200.0).contains(&r) || (1300.0..1600.0).contains(&r) {
                1e-6
            } else {
                res(3200.0, r) + res(1600.0, r)
            }
        };
        let down = |r: f64| {
            res(3200.0, r).max(if (2700.0..3200.0).contains(&r) {
                6e-6
            } else {
                0.0
            }) + res(1600.0, r).max(if (1300.0..1600.0).contains(&r) {
                6e-6
            } else {
                0.0
            })
        };
        let cx_r = results_with("normal-cr1.75", synthetic(&grid(), up, down));
        let cx = Ctx {
            r: &cx_r,
            f_pr: 3260.0,
        };
        let (_, _, parts) = claim1(&cx).unwrap();
        assert_eq!(Verdict::of(&parts), Verdict::Reproduced, "{parts:?}");

        let smooth = |r: f64| res(3200.0, r) + res(1600.0, r);
        let cx_r = results_with("normal-cr1.75", synthetic(&grid(), smooth, smooth));
        let cx = Ctx {
            r: &cx_r,
            f_pr: 3260.0,
        };
        let (_, _, parts) = claim1(&cx).unwrap();
        assert_eq!(Verdict::of(&parts), Verdict::NotReproduced);

        let empty = Results::default();
        let cx = Ctx {
            r: &empty,
            f_pr: 3260.0,
        };
        assert!(claim1(&cx).is_err());
    }

    #[test]
    fn plan_has_every_figure_and_unique_curves() {
        let p = plan(&PaperOptions::quick());
        for f in [
            "fig06", "fig07", "fig08", "fig09", "fig10", "fig11", "fig12", "fig13", "fig14",
            "fig15", "fig16", "fig17",
        ] {
            assert!(p.figures.iter().any(|x| x.id == f), "missing {f}");
        }
        let mut ids: Vec<&str> = p.curves.iter().map(|c| c.id.as_str()).collect();
        let n = ids.len();
        ids.sort();
        ids.dedup();
        assert_eq!(ids.len(), n);
        for f in &p.figures {
            if let FigureKind::Sweep { curves, .. } = &f.kind {
                for c in curves {
                    assert!(p.curve(c).is_some(), "{} names unknown curve {c}", f.id);
                }
            }
        }
    }
}
