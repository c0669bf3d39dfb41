//! The claim evaluators on the exact-solver results of the reference study (the paper's
//! section 4 protocol, about 1.5 s): at low damping the normal gear's multiple-solution
//! regions merge, and claim 8 must still find its superharmonic band by what it is.

use gearphase::analysis::{labelled_bands, HysteresisCriterion, Metric, Resonance};
use gearphase::paper::{self, PaperOptions, Verdict};
use gearphase::params::Method;

#[test]
fn exact_solver_study_separates_merged_bands() {
    let mut opts = PaperOptions::full();
    opts.base.solver.method = Method::Exact;
    let plan = paper::plan(&opts);
    let results = paper::run(&plan, &|_| {});
    let claims = paper::evaluate(&plan, &results);
    let c8 = claims.iter().find(|c| c.number == 8).unwrap();
    // Reference: the labelled bands of the normal gear at zeta 0.04 (see the measured text):
    // the down sweep rides the order-1/2 branch from 6150 to 1950 rpm, then the primary branch
    // (pushed down by contact loss) to 1050 rpm: two regions, neither superharmonic.
    let pts = &results.curves["normal-zeta0.04"].points;
    let bands = labelled_bands(pts, Metric::DteRmsAc, HysteresisCriterion::default());
    let kinds: Vec<Resonance> = bands.iter().map(|b| b.resonance).collect();
    assert!(kinds.contains(&Resonance::Primary), "{bands:?}");
    assert!(kinds.contains(&Resonance::Parametric), "{bands:?}");
    assert!(bands.len() >= 2, "merged into one: {bands:?}");
    assert!(
        c8.measured
            .iter()
            .any(|m| m.contains("superharmonic band: 0 rpm")),
        "{:?}",
        c8.measured
    );
    assert_eq!(c8.verdict, Verdict::Reproduced, "{:?}", c8.measured);
}
