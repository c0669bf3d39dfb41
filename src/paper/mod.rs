//! The paper's numerical study (section 4, Figs. 6 to 17) as a plan of sweep curves and traces,
//! its execution in parallel, and the evaluation of each of the paper's claims by a computed
//! criterion. Pure computation: writing figures and reports is the caller's business.

use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;

mod claims;

use crate::params::{Config, GearKind, SubPair, ToothStiffnessBasis};
use crate::sweep::{sweep_many, Direction, OrderAxis, PointResult, SpeedGrid, SweepJob};
use crate::trace::{trace, Approach, Trace};
pub use claims::{claim_texts, evaluate, ClaimResult, Verdict, LEVEL_METRIC};

/// Options of a study run.
#[derive(Debug, Clone)]
pub struct PaperOptions {
    /// Base configuration (the paper's reference case unless changed).
    pub base: Config,
    /// Speed grid of every figure's sweeps.
    pub grid: SpeedGrid,
    /// Speed grid of the phase-offset scan of claim 11 (up sweeps only).
    pub scan_grid: SpeedGrid,
    /// Phase offsets of the second sub-pair scanned for claim 11, fractions of the base pitch.
    pub offsets: Vec<f64>,
    /// Samples recorded by the trace figures.
    pub trace_samples: usize,
}

impl PaperOptions {
    /// The paper's protocol: 500..6500 rpm every 50 rpm, 1e5 discarded and 2e4 averaged
    /// samples per speed, RK5 at 1e-5 s.
    pub fn full() -> PaperOptions {
        PaperOptions {
            base: Config::default(),
            grid: SpeedGrid::range(500.0, 6500.0, 50.0).expect("valid grid"),
            scan_grid: SpeedGrid::range(500.0, 6500.0, 100.0).expect("valid grid"),
            offsets: (0..10).map(|i| i as f64 / 10.0).collect(),
            trace_samples: 20_000,
        }
    }

    /// A coarse preview in seconds: 250-rpm grid, 1e4 discarded and 4e3 averaged samples.
    pub fn quick() -> PaperOptions {
        let mut base = Config::default();
        base.sweep.discard = 10_000;
        base.sweep.average = 4_000;
        PaperOptions {
            base,
            grid: SpeedGrid::range(500.0, 6500.0, 250.0).expect("valid grid"),
            scan_grid: SpeedGrid::range(500.0, 6500.0, 500.0).expect("valid grid"),
            offsets: (0..5).map(|i| i as f64 / 5.0).collect(),
            trace_samples: 8_000,
        }
    }
}

/// A sweep curve of the study.
#[derive(Debug, Clone, Serialize)]
pub struct CurveSpec {
    /// Identifier, used in file names and CSV (e.g. `phasing-cr1.25`).
    pub id: String,
    /// Legend text.
    pub label: String,
    /// Model configuration.
    pub config: Config,
    /// Speeds.
    #[serde(skip)]
    pub grid: SpeedGrid,
    /// Sweep order.
    pub direction: Direction,
    /// Spectra kept per point, for waterfall maps.
    pub spectra: Option<OrderAxis>,
}

/// A time trace of the study.
#[derive(Debug, Clone, Serialize)]
pub struct TraceSpec {
    /// Identifier.
    pub id: String,
    /// Caption text.
    pub label: String,
    /// Model configuration.
    pub config: Config,
    /// Speed, rpm.
    pub rpm: f64,
    /// Reached by sweeping up the study grid.
    #[serde(skip)]
    pub approach: Approach,
    /// Samples recorded.
    pub samples: usize,
}

/// What a figure shows.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FigureKind {
    /// Response vs speed of several curves; up solid, down dashed.
    Sweep {
        /// Curve ids.
        curves: Vec<String>,
        /// Add the average-mesh-stiffness panel (Figs. 6c, 8c, 9c, 10c).
        stiffness_panel: bool,
    },
    /// Phase diagram, time trace and spectrum at one speed (Figs. 11, 12).
    Trace {
        /// Trace id.
        trace: String,
    },
    /// DTE spectrum vs speed (up sweep) with mesh orders and resonance lines.
    Waterfall {
        /// Curve id (spectra kept).
        curve: String,
    },
    /// Claim 11: response level vs the second sub-pair's phase offset.
    OffsetScan,
}

/// A figure of the study.
#[derive(Debug, Clone, Serialize)]
pub struct FigureSpec {
    /// File stem (e.g. `fig06`).
    pub id: String,
    /// Title.
    pub title: String,
    /// Content.
    pub kind: FigureKind,
}

/// The study: its curves, traces and figures.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Options it was made from.
    pub options: PaperOptions,
    /// Sweep curves, each computed once.
    pub curves: Vec<CurveSpec>,
    /// Traces.
    pub traces: Vec<TraceSpec>,
    /// Figures.
    pub figures: Vec<FigureSpec>,
}

impl Plan {
    /// Points (sweep speeds, including the traces' approach sweeps) the study computes.
    pub fn work_units(&self) -> u64 {
        let c: usize = self
            .curves
            .iter()
            .map(|c| c.grid.schedule(c.direction).len())
            .sum();
        let t: usize = self.traces.iter().map(trace_units).sum();
        (c + t) as u64
    }

    /// The curve with id `id`.
    pub fn curve(&self, id: &str) -> Option<&CurveSpec> {
        self.curves.iter().find(|c| c.id == id)
    }
}

fn trace_units(t: &TraceSpec) -> usize {
    match &t.approach {
        Approach::Up(g) => g.rpm().iter().filter(|&&r| r < t.rpm).count() + 1,
        Approach::Down(g) => g.rpm().iter().filter(|&&r| r > t.rpm).count() + 1,
        Approach::Direct => 1,
    }
}

/// Order axis of the waterfall maps: 0..8 mesh orders in 160 bins.
pub const WATERFALL_AXIS: OrderAxis = OrderAxis {
    max_order: 8.0,
    bins: 160,
};

/// CRs of Fig. 8 (phasing, CR > 1.5).
pub const CR_ABOVE: [f64; 7] = [1.55, 1.6, 1.7, 1.75, 1.8, 1.9, 2.0];
/// CRs of Fig. 9 (phasing, CR < 1.5).
pub const CR_BELOW: [f64; 5] = [1.1, 1.2, 1.25, 1.3, 1.4];
/// Damping ratios of Fig. 14.
pub const ZETAS: [f64; 5] = [0.02, 0.04, 0.07, 0.1, 0.15];
/// Total backlash values of Fig. 16, m.
pub const BACKLASH_M: [f64; 5] = [20e-6, 50e-6, 100e-6, 200e-6, 400e-6];
/// Input torques of Fig. 17, N m.
pub const TORQUES: [f64; 5] = [50.0, 100.0, 150.0, 200.0, 300.0];
/// Unequal sub-pair CRs of claim 11.
pub const UNEQUAL_PAIRS: [(f64, f64); 2] = [(1.4, 1.6), (1.3, 1.7)];

fn gear_name(g: GearKind) -> &'static str {
    match g {
        GearKind::Normal => "normal",
        GearKind::Phasing => "phasing",
        GearKind::SubPairs => "sub-pairs",
    }
}

/// Collects curves, each once by id.
struct Builder<'a> {
    base: &'a Config,
    grid: &'a SpeedGrid,
    curves: Vec<CurveSpec>,
}

impl Builder<'_> {
    fn add(
        &mut self,
        id: String,
        label: String,
        config: Config,
        grid: &SpeedGrid,
        direction: Direction,
    ) -> String {
        if !self.curves.iter().any(|c| c.id == id) {
            self.curves.push(CurveSpec {
                id: id.clone(),
                label,
                config,
                grid: grid.clone(),
                direction,
                spectra: None,
            });
        }
        id
    }

    fn gear_cr(&self, gear: GearKind, cr: f64) -> Config {
        let mut c = self.base.clone();
        c.mesh.gear = gear;
        c.mesh.contact_ratio = cr;
        c
    }

    /// A both-ways sweep of `gear` at `cr` on the study grid.
    fn gc(&mut self, gear: GearKind, cr: f64) -> String {
        let (c, g) = (self.gear_cr(gear, cr), self.grid.clone());
        self.add(
            format!("{}-cr{cr}", gear_name(gear)),
            format!("{} CR {cr}", gear_name(gear)),
            c,
            &g,
            Direction::Both,
        )
    }

    /// As [`Builder::gc`] at the reference CR with one change, or the reference curve itself
    /// when `is_reference`.
    fn variant(
        &mut self,
        gear: GearKind,
        is_reference: bool,
        id: String,
        label: String,
        f: impl Fn(&mut Config),
    ) -> String {
        let cr = self.base.mesh.contact_ratio;
        if is_reference {
            return self.gc(gear, cr);
        }
        let mut c = self.gear_cr(gear, cr);
        f(&mut c);
        let g = self.grid.clone();
        self.add(id, label, c, &g, Direction::Both)
    }
}

fn sweep_fig(id: &str, title: &str, curves: Vec<String>, stiffness_panel: bool) -> FigureSpec {
    FigureSpec {
        id: id.into(),
        title: title.into(),
        kind: FigureKind::Sweep {
            curves,
            stiffness_panel,
        },
    }
}

/// Builds the study plan.
pub fn plan(opts: &PaperOptions) -> Plan {
    let base = &opts.base;
    let g = &opts.grid;
    let mut b = Builder {
        base,
        grid: g,
        curves: Vec::new(),
    };
    let mut figures = Vec::new();
    let (normal, phasing) = (GearKind::Normal, GearKind::Phasing);

    // Fig. 6: reference normal vs phasing; their spectra feed the waterfall maps.
    let n_ref = b.gc(normal, 1.75);
    let p_ref = b.gc(phasing, 1.75);
    for c in b.curves.iter_mut() {
        c.spectra = Some(WATERFALL_AXIS);
    }
    figures.push(sweep_fig(
        "fig06",
        "Fig. 6: normal and phasing gears, reference parameters",
        vec![n_ref.clone(), p_ref.clone()],
        true,
    ));
    let f7 = vec![b.gc(normal, 1.9), b.gc(phasing, 1.9)];
    figures.push(sweep_fig(
        "fig07",
        "Fig. 7: normal and phasing gears, CR 1.9",
        f7,
        false,
    ));
    let f8: Vec<String> = CR_ABOVE.iter().map(|&cr| b.gc(phasing, cr)).collect();
    figures.push(sweep_fig(
        "fig08",
        "Fig. 8: phasing gear, CR > 1.5",
        f8,
        true,
    ));
    let f9: Vec<String> = CR_BELOW.iter().map(|&cr| b.gc(phasing, cr)).collect();
    figures.push(sweep_fig(
        "fig09",
        "Fig. 9: phasing gear, CR < 1.5",
        f9,
        true,
    ));
    let f10: Vec<String> = [1.3, 1.4, 1.5, 1.6, 1.7]
        .iter()
        .map(|&cr| b.gc(phasing, cr))
        .collect();
    figures.push(sweep_fig(
        "fig10",
        "Fig. 10: phasing gear, CR on both sides of 1.5",
        f10,
        true,
    ));

    // Figs. 11 and 12: traces of the CR 1.25 phasing gear reached by sweeping up.
    let mut traces = Vec::new();
    for (fig, rpm) in [("fig11", 1565.0), ("fig12", 3260.0)] {
        let id = format!("phasing-cr1.25-{rpm}rpm");
        traces.push(TraceSpec {
            id: id.clone(),
            label: format!("phasing CR 1.25 at {rpm} rpm, reached by sweeping up"),
            config: b.gear_cr(phasing, 1.25),
            rpm,
            approach: Approach::Up(g.clone()),
            samples: opts.trace_samples,
        });
        figures.push(FigureSpec {
            id: fig.into(),
            title: format!(
                "Fig. {}: phasing gear CR 1.25 at {rpm} rpm during a speed increase",
                &fig[3..]
            ),
            kind: FigureKind::Trace { trace: id },
        });
    }

    // Fig. 13: CR 1.5, with the exact sawtooth as well (model choice: L = 30 vs exact).
    let mut f13 = vec![b.gc(normal, 1.5), b.gc(phasing, 1.5)];
    for gear in [normal, phasing] {
        let mut c = b.gear_cr(gear, 1.5);
        c.mesh.fourier_terms = 0;
        let name = gear_name(gear);
        f13.push(b.add(
            format!("{name}-cr1.5-exact"),
            format!("{name} CR 1.5, exact sawtooth"),
            c,
            g,
            Direction::Both,
        ));
    }
    figures.push(sweep_fig(
        "fig13",
        "Fig. 13: CR 1.5, Fourier L = 30 and exact s(t)",
        f13,
        false,
    ));

    // Figs. 14 and 15: damping.
    let zeta = |b: &mut Builder, gear: GearKind, z: f64| {
        let name = gear_name(gear);
        b.variant(
            gear,
            z == base.mesh.damping_ratio,
            format!("{name}-zeta{z}"),
            format!("{name} zeta {z}"),
            |c| c.mesh.damping_ratio = z,
        )
    };
    let f14: Vec<String> = ZETAS.iter().map(|&z| zeta(&mut b, phasing, z)).collect();
    figures.push(sweep_fig(
        "fig14",
        "Fig. 14: phasing gear, mesh damping ratio",
        f14,
        false,
    ));
    let f15 = vec![zeta(&mut b, normal, 0.04), zeta(&mut b, phasing, 0.04)];
    figures.push(sweep_fig(
        "fig15",
        "Fig. 15: normal and phasing gears, zeta 0.04",
        f15,
        false,
    ));

    // Fig. 16: backlash.
    let mut f16 = Vec::new();
    for gear in [normal, phasing] {
        for &bl in &BACKLASH_M {
            let um = (bl * 1e6).round();
            let name = gear_name(gear);
            f16.push(b.variant(
                gear,
                bl == base.gear.backlash_m,
                format!("{name}-backlash{um}um"),
                format!("{name} 2b = {um} µm"),
                |c| c.gear.backlash_m = bl,
            ));
        }
    }
    figures.push(sweep_fig(
        "fig16",
        "Fig. 16: normal and phasing gears, total backlash 2b",
        f16,
        false,
    ));

    // Fig. 17: torque.
    let f17: Vec<String> = TORQUES
        .iter()
        .map(|&t| {
            b.variant(
                phasing,
                t == base.load.input_torque_n_m,
                format!("phasing-torque{t}"),
                format!("phasing Ti = {t} N m"),
                |c| {
                    c.load.input_torque_n_m = t;
                    c.load.load_torque_n_m = None;
                },
            )
        })
        .collect();
    figures.push(sweep_fig(
        "fig17",
        "Fig. 17: phasing gear, input torque",
        f17,
        false,
    ));

    // Model choice: Eq. 5 on the system inertias instead of the gear inertias.
    let mut f_basis = vec![n_ref.clone(), p_ref.clone()];
    for gear in [normal, phasing] {
        let name = gear_name(gear);
        f_basis.push(b.variant(
            gear,
            false,
            format!("{name}-system-damping"),
            format!("{name} CR 1.75, Eq. 5 on system inertias"),
            |c| c.mesh.damping_basis = crate::params::DampingBasis::SystemInertias,
        ));
    }
    figures.push(sweep_fig(
        "damping-basis",
        "Model choice: Eq. 5 with gear inertias (paper) or system inertias",
        f_basis,
        false,
    ));

    // Waterfall maps.
    for (id, curve) in [("waterfall-normal", &n_ref), ("waterfall-phasing", &p_ref)] {
        figures.push(FigureSpec {
            id: id.into(),
            title: format!(
                "DTE spectrum vs speed (up sweep), {}",
                curve.replace("-cr", " CR ")
            ),
            kind: FigureKind::Waterfall {
                curve: curve.clone(),
            },
        });
    }

    // Claim 11: unequal sub-pairs, phase offset of the second pair scanned (up sweeps).
    let sg = &opts.scan_grid;
    let up = Direction::Up;
    let sub = |pairs: Vec<SubPair>, basis: ToothStiffnessBasis| {
        let mut c = base.clone();
        c.mesh.gear = GearKind::SubPairs;
        c.mesh.sub_pairs = pairs;
        c.mesh.tooth_stiffness_basis = basis;
        c
    };
    let half = |cr: f64, phase: f64| SubPair {
        width_share: 0.5,
        contact_ratio: cr,
        phase,
    };
    let c = b.gear_cr(normal, 1.75);
    b.add(
        "scan-normal-cr1.75".into(),
        "normal CR 1.75".into(),
        c,
        sg,
        up,
    );
    let c = b.gear_cr(phasing, 1.75);
    b.add(
        "scan-phasing-cr1.75".into(),
        "phasing CR 1.75 (Eq. 1)".into(),
        c,
        sg,
        up,
    );
    let c = b.gear_cr(phasing, 1.5);
    b.add(
        "scan-phasing-cr1.5".into(),
        "phasing CR 1.5 (Eq. 1)".into(),
        c,
        sg,
        up,
    );
    let c = sub(
        vec![half(1.5, 0.0), half(1.5, 0.5)],
        ToothStiffnessBasis::MeanPerSubPair,
    );
    b.add(
        "scan-1.5+1.5-off0.5".into(),
        "1.5 + 1.5, offset 0.5".into(),
        c,
        sg,
        up,
    );
    for (p1, p2) in UNEQUAL_PAIRS {
        for &off in &opts.offsets {
            let c = sub(
                vec![half(p1, 0.0), half(p2, off)],
                ToothStiffnessBasis::MeanPerSubPair,
            );
            b.add(
                format!("scan-{p1}+{p2}-off{off}"),
                format!("{p1} + {p2}, offset {off}"),
                c,
                sg,
                up,
            );
        }
        let off = 2.0 - p1;
        let c = sub(
            vec![half(p1, 0.0), half(p2, off)],
            ToothStiffnessBasis::EqualToothStiffness,
        );
        b.add(
            format!("scan-{p1}+{p2}-equal-tooth"),
            format!("{p1} + {p2}, offset {off:.1}, equal tooth stiffness"),
            c,
            sg,
            up,
        );
    }
    figures.push(FigureSpec {
        id: "claim11-offsets".into(),
        title: "Claim 11: unequal sub-pairs, response vs phase offset".into(),
        kind: FigureKind::OffsetScan,
    });

    Plan {
        options: opts.clone(),
        curves: b.curves,
        traces,
        figures,
    }
}

/// A computed curve.
#[derive(Debug, Clone)]
pub struct CurveResult {
    /// What was computed.
    pub spec: CurveSpec,
    /// Points in visiting order.
    pub points: Vec<PointResult>,
    /// Spectra per point on [`WATERFALL_AXIS`], when kept.
    pub spectra: Vec<Vec<f64>>,
    /// Why the sweep stopped early, if it did.
    pub error: Option<String>,
}

/// A computed trace.
#[derive(Debug, Clone)]
pub struct TraceResult {
    /// What was computed.
    pub spec: TraceSpec,
    /// The trace, unless it failed.
    pub trace: Option<Trace>,
    /// Why it failed.
    pub error: Option<String>,
}

/// Everything the study computed.
#[derive(Debug, Clone, Default)]
pub struct Results {
    /// Curves by id.
    pub curves: BTreeMap<String, CurveResult>,
    /// Traces by id.
    pub traces: BTreeMap<String, TraceResult>,
}

/// Runs every curve and trace of `plan` in parallel. `progress(n)` reports n finished points.
pub fn run(plan: &Plan, progress: &(dyn Fn(u64) + Sync)) -> Results {
    let jobs: Vec<SweepJob> = plan
        .curves
        .iter()
        .map(|c| SweepJob {
            label: c.id.clone(),
            config: c.config.clone(),
            grid: c.grid.clone(),
            direction: c.direction,
            spectra: c.spectra,
        })
        .collect();
    let (outcomes, traces) = rayon::join(
        || sweep_many(&jobs, &|| progress(1)),
        || {
            plan.traces
                .par_iter()
                .map(|t| {
                    let r = trace(&t.config, t.rpm, &t.approach, t.samples);
                    progress(trace_units(t) as u64);
                    r
                })
                .collect::<Vec<_>>()
        },
    );
    let mut results = Results::default();
    for (spec, o) in plan.curves.iter().zip(outcomes) {
        results.curves.insert(
            spec.id.clone(),
            CurveResult {
                spec: spec.clone(),
                points: o.points,
                spectra: o.spectra,
                error: o.error.map(|e| e.to_string()),
            },
        );
    }
    for (spec, r) in plan.traces.iter().zip(traces) {
        let (trace, error) = match r {
            Ok(t) => (Some(t), None),
            Err(e) => (None, Some(e.to_string())),
        };
        results.traces.insert(
            spec.id.clone(),
            TraceResult {
                spec: spec.clone(),
                trace,
                error,
            },
        );
    }
    results
}
