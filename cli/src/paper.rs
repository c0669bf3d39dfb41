//! `gearphase paper`: runs the paper's study, writes every figure (PNG, SVG, CSV, JSON) and the
//! claims report (Markdown and HTML).

use anyhow::Context;
use indicatif::ProgressBar;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::render;
use gearphase::analysis::{branch, level, Metric};
use gearphase::paper::{
    self, ClaimResult, CurveResult, FigureKind, PaperOptions, Plan, Results, Verdict, UNEQUAL_PAIRS,
};
use gearphase::params::Method;
use gearphase::spectrum::Window;
use gearphase::sweep::{Direction, POINT_COLUMNS};
use gearphase::trace::TRACE_COLUMNS;

use crate::plot;

/// Everything `paper` writes, for the summary.
pub struct Written {
    pub files: Vec<PathBuf>,
}

pub fn run(
    out: &Path,
    quick: bool,
    method: gearphase::params::Method,
    pb: impl Fn(u64) -> ProgressBar,
) -> anyhow::Result<()> {
    plot::init_fonts()?;
    let mut opts = if quick {
        PaperOptions::quick()
    } else {
        PaperOptions::full()
    };
    opts.base.solver.method = method;
    let plan = paper::plan(&opts);
    // The same study with the other integrator, so that every verdict is seen under both: the
    // paper's RK5 (the reproduction) and the exact event-driven solver (no discretisation
    // error); a verdict that moves with the integrator is flagged in the report.
    let other = match method {
        Method::Exact => Method::Rk5,
        _ => Method::Exact,
    };
    let mut other_opts = opts.clone();
    other_opts.base.solver.method = other;
    let other_plan = paper::plan(&other_opts);
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let bar = pb(plan.work_units() + other_plan.work_units());
    bar.set_message(format!(
        "{} curves, {} traces",
        plan.curves.len(),
        plan.traces.len()
    ));
    let t = Instant::now();
    let results = paper::run(&plan, &|n| bar.inc(n));
    let compute_s = t.elapsed().as_secs_f64();
    bar.set_message(format!(
        "cross-check with the {} solver",
        method_name(other)
    ));
    let t2 = Instant::now();
    let other_results = paper::run(&other_plan, &|n| bar.inc(n));
    let cross = CrossCheck {
        method: other,
        claims: paper::evaluate(&other_plan, &other_results),
        compute_s: t2.elapsed().as_secs_f64(),
    };
    bar.set_message("figures and report");
    let claims = paper::evaluate(&plan, &results);
    let mut written = Written { files: Vec::new() };
    write_figures(out, &plan, &results, &mut written)?;
    let periodic = periodic_section(out, &results, &mut written)?;
    let total_s = t.elapsed().as_secs_f64();
    write_reports(
        out,
        Study {
            plan: &plan,
            results: &results,
            claims: &claims,
            cross: &cross,
            quick,
            compute_s,
            total_s,
        },
        periodic,
        &mut written,
    )?;
    bar.finish_and_clear();
    print_summary(
        &claims,
        &cross,
        &results,
        out,
        compute_s,
        total_s,
        written.files.len(),
    )?;
    Ok(())
}

/// The speed pairs between which a sweep leaves its branch: consecutive points of one direction
/// whose peak-to-peak DTE differs by more than a factor 1.5.
fn sweep_jumps(points: &[gearphase::PointResult], dir: gearphase::Direction) -> Vec<(f64, f64)> {
    let pts: Vec<_> = points.iter().filter(|p| p.direction == dir).collect();
    pts.windows(2)
        .filter(|w| !(1.0 / 1.5..=1.5).contains(&(w[1].dte_p2p_m / w[0].dte_p2p_m)))
        .map(|w| (w[0].rpm, w[1].rpm))
        .collect()
}

/// Periodic orbits of the reference normal gear by continuation over the study's speed range,
/// beside its sweeps: the figure, the bifurcations as CSV, and the report section.
fn periodic_section(
    out: &Path,
    results: &Results,
    written: &mut Written,
) -> anyhow::Result<Vec<Block>> {
    let mut b = vec![Block::H(
        2,
        "Beyond the sweeps: periodic orbits of the normal gear".into(),
    )];
    let Some(curve) = results
        .curves
        .get("normal-cr1.75")
        .filter(|c| !c.points.is_empty())
    else {
        return Ok(Vec::new());
    };
    let g = curve.spec.grid.rpm();
    let c = match crate::branch::run_continue(&curve.spec.config, (g[0], g[g.len() - 1]), true) {
        Ok(c) => c,
        Err(e) => {
            b.push(Block::P(format!("The continuation failed: {e}.")));
            return Ok(b);
        }
    };
    let stem = out.join("periodic-normal");
    crate::branch::plot_branch(
        &stem,
        &c,
        &curve.points,
        "Normal gear, CR 1.75: periodic orbits (lines) and the study's sweeps (dots)",
    )?;
    written.files.push(stem.with_extension("png"));
    written.files.push(stem.with_extension("svg"));
    let folds = out.join("periodic-normal-bifurcations.csv");
    crate::branch::write_folds_csv(&c, &folds)?;
    written.files.push(folds);
    b.push(Block::P(format!(
        "The sweeps show only stable branches and place a jump within one speed step. Shooting on the mesh period with the exact solver and pseudo-arclength continuation in speed (`gearphase continue`) give the whole picture: {} branches (period one, and period two from the period doublings), {} periodic orbits, in {:.2} s. Stable orbits solid, unstable dashed, bifurcations crossed. An up sweep leaves a branch at its upper fold, a down sweep at its lower fold.",
        c.branches.len(),
        c.branches.iter().map(|br| br.points.len()).sum::<usize>(),
        c.seconds
    )));
    let fmt = |v: &[(f64, f64)]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.iter()
                .map(|(a, b)| format!("{a:.0}->{b:.0}"))
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    let kinds = |period: u32, kind: gearphase::periodic::BifurcationKind| {
        let v: Vec<String> = c
            .branches
            .iter()
            .filter(|br| br.points.first().is_some_and(|p| p.period == period))
            .flat_map(|br| br.bifurcations.iter())
            .filter(|f| f.kind == kind)
            .map(|f| format!("{:.1}", f.rpm))
            .collect();
        if v.is_empty() {
            "none".into()
        } else {
            format!("{} rpm", v.join(", "))
        }
    };
    use gearphase::periodic::BifurcationKind as K;
    b.push(Block::List(vec![
        format!("folds of the period-one branch: {}", kinds(1, K::Fold)),
        format!("period doublings: {}", kinds(1, K::PeriodDoubling)),
        format!("folds of the period-two branches: {}", kinds(2, K::Fold)),
        format!(
            "sweep jumps up (last -> first speed of the jump, rpm): {}",
            fmt(&sweep_jumps(&curve.points, gearphase::Direction::Up))
        ),
        format!(
            "sweep jumps down: {}",
            fmt(&sweep_jumps(&curve.points, gearphase::Direction::Down))
        ),
    ]));
    b.push(Block::Img(
        "periodic-normal.png".into(),
        "periodic orbits and sweeps".into(),
    ));
    b.push(Block::P(
        "[SVG](periodic-normal.svg) · [bifurcations CSV](periodic-normal-bifurcations.csv)".into(),
    ));
    Ok(b)
}

fn curves<'a>(results: &'a Results, ids: &[String]) -> anyhow::Result<Vec<&'a CurveResult>> {
    ids.iter()
        .map(|id| {
            results
                .curves
                .get(id)
                .with_context(|| format!("curve {id} missing"))
        })
        .collect()
}

fn write_file(path: PathBuf, text: &str, written: &mut Written) -> anyhow::Result<()> {
    std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    written.files.push(path);
    Ok(())
}

fn sweep_csv(curves: &[&CurveResult]) -> anyhow::Result<String> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    let mut header = vec!["curve"];
    header.extend_from_slice(POINT_COLUMNS);
    w.write_record(&header)?;
    for c in curves {
        for p in &c.points {
            let mut row = csv::WriterBuilder::new()
                .has_headers(false)
                .from_writer(Vec::new());
            row.serialize(p)?;
            let line = String::from_utf8(row.into_inner()?)?;
            let mut rec = vec![c.spec.id.clone()];
            rec.extend(line.trim_end().split(',').map(str::to_string));
            w.write_record(&rec)?;
        }
    }
    Ok(String::from_utf8(w.into_inner()?)?)
}

fn write_figures(
    out: &Path,
    plan: &Plan,
    results: &Results,
    written: &mut Written,
) -> anyhow::Result<()> {
    let d = plan.options.base.derived();
    for fig in &plan.figures {
        let stem = out.join(&fig.id);
        let mut side =
            serde_json::json!({ "figure": fig.id, "title": fig.title, "kind": fig.kind });
        match &fig.kind {
            FigureKind::Sweep {
                curves: ids,
                stiffness_panel,
            } => {
                let cs = curves(results, ids)?;
                let panels = plot::sweep_panels(*stiffness_panel);
                let h = 60 + 300 * panels.len() as u32;
                render!(&stem, (1100, h), |root| plot::sweep_figure(
                    &root, &fig.title, &cs, &panels
                ))?;
                write_file(stem.with_extension("csv"), &sweep_csv(&cs)?, written)?;
                side["curves"] = serde_json::json!(cs
                    .iter()
                    .map(|c| serde_json::json!({
                        "id": c.spec.id, "label": c.spec.label, "config": c.spec.config,
                        "rpm": c.spec.grid.rpm(), "direction": c.spec.direction, "error": c.error,
                    }))
                    .collect::<Vec<_>>());
            }
            FigureKind::Trace { trace } => {
                let t = results
                    .traces
                    .get(trace)
                    .with_context(|| format!("trace {trace} missing"))?;
                side["trace"] = serde_json::json!({
                    "id": t.spec.id, "label": t.spec.label, "rpm": t.spec.rpm,
                    "samples": t.spec.samples, "config": t.spec.config, "error": t.error,
                    "approach": "up the study grid",
                });
                if let Some(tr) = &t.trace {
                    render!(&stem, (1500, 480), |root| plot::trace_figure(
                        &root, &fig.title, t
                    ))?;
                    let mut w = csv::WriterBuilder::new()
                        .has_headers(false)
                        .from_writer(Vec::new());
                    w.write_record(TRACE_COLUMNS)?;
                    for s in &tr.samples {
                        w.serialize(s)?;
                    }
                    write_file(
                        stem.with_extension("csv"),
                        &String::from_utf8(w.into_inner()?)?,
                        written,
                    )?;
                    let sp = tr.spectrum(Window::Hann);
                    let mut text = String::from("frequency_hz,mesh_order,amplitude_m\n");
                    for (f, a) in sp.frequency_hz.iter().zip(&sp.amplitude) {
                        writeln!(text, "{f},{},{a}", f / tr.mesh_frequency_hz)?;
                    }
                    write_file(out.join(format!("{}-spectrum.csv", fig.id)), &text, written)?;
                }
            }
            FigureKind::Waterfall { curve } => {
                let c = results
                    .curves
                    .get(curve)
                    .with_context(|| format!("curve {curve} missing"))?;
                let teeth = f64::from(c.spec.config.gear.teeth_pinion);
                render!(&stem, (1100, 650), |root| plot::waterfall_figure(
                    &root,
                    &fig.title,
                    c,
                    d.natural_frequency_hz,
                    teeth
                ))?;
                let orders = paper::WATERFALL_AXIS.orders();
                let mut text = String::from("rpm,mesh_order,amplitude_m\n");
                for (p, s) in c
                    .points
                    .iter()
                    .zip(&c.spectra)
                    .filter(|(p, _)| p.direction == Direction::Up)
                {
                    for (o, a) in orders.iter().zip(s) {
                        writeln!(text, "{},{o},{a}", p.rpm)?;
                    }
                }
                write_file(stem.with_extension("csv"), &text, written)?;
                side["curve"] = serde_json::json!({ "id": c.spec.id, "config": c.spec.config,
                    "order_axis": paper::WATERFALL_AXIS, "sweep": "up" });
            }
            FigureKind::OffsetScan => {
                let (series, refs) = offset_series(plan, results);
                render!(&stem, (1000, 600), |root| plot::offset_figure(
                    &root, &fig.title, &series, &refs
                ))?;
                let mut text = String::from("pair,offset,level_m\n");
                for (name, pts) in &series {
                    for (o, l) in pts {
                        writeln!(text, "{name},{o},{l}")?;
                    }
                }
                for (name, l) in &refs {
                    writeln!(text, "{name},,{l}")?;
                }
                write_file(stem.with_extension("csv"), &text, written)?;
                side["level"] = "mean AC RMS DTE of an up sweep on the scan grid, m".into();
                side["scan_rpm"] = serde_json::json!(plan.options.scan_grid.rpm());
            }
        }
        for ext in ["png", "svg"] {
            let p = stem.with_extension(ext);
            if p.exists() {
                written.files.push(p);
            }
        }
        write_file(
            stem.with_extension("json"),
            &serde_json::to_string_pretty(&side)?,
            written,
        )?;
    }
    Ok(())
}

type Series = Vec<(String, Vec<(f64, f64)>)>;

fn offset_series(plan: &Plan, results: &Results) -> (Series, Vec<(String, f64)>) {
    let lv = |id: &str| {
        results
            .curves
            .get(id)
            .filter(|c| c.error.is_none())
            .map(|c| level(&branch(&c.points, Direction::Up, Metric::DteRmsAc)))
    };
    let series = UNEQUAL_PAIRS
        .iter()
        .map(|(a, b)| {
            let pts = plan
                .options
                .offsets
                .iter()
                .filter_map(|&o| lv(&format!("scan-{a}+{b}-off{o}")).map(|l| (o, l)))
                .collect();
            (format!("{a} + {b}"), pts)
        })
        .collect();
    let refs = [
        ("1.5 + 1.5, offset 0.5", "scan-1.5+1.5-off0.5"),
        ("normal CR 1.75", "scan-normal-cr1.75"),
    ]
    .iter()
    .filter_map(|(n, id)| lv(id).map(|l| (n.to_string(), l)))
    .collect();
    (series, refs)
}

/// A report as blocks, rendered to Markdown and HTML.
enum Block {
    H(u8, String),
    P(String),
    Table(Vec<String>, Vec<Vec<String>>),
    List(Vec<String>),
    Img(String, String),
    Code(String),
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn md(blocks: &[Block]) -> String {
    let mut s = String::new();
    for b in blocks {
        match b {
            Block::H(n, t) => s += &format!("{} {t}\n\n", "#".repeat(*n as usize)),
            Block::P(t) => s += &format!("{t}\n\n"),
            Block::Table(h, rows) => {
                s += &format!("| {} |\n|{}\n", h.join(" | "), " --- |".repeat(h.len()));
                for r in rows {
                    s += &format!(
                        "| {} |\n",
                        r.iter()
                            .map(|c| c.replace('|', "\\|"))
                            .collect::<Vec<_>>()
                            .join(" | ")
                    );
                }
                s += "\n";
            }
            Block::List(items) => {
                for i in items {
                    s += &format!("- {i}\n");
                }
                s += "\n";
            }
            Block::Img(src, alt) => s += &format!("![{alt}]({src})\n\n"),
            Block::Code(t) => s += &format!("```\n{t}\n```\n\n"),
        }
    }
    s
}

fn html(title: &str, blocks: &[Block]) -> String {
    let mut s = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\n<style>\
body{{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;max-width:1150px;margin:2em auto;padding:0 1em;color:#222}}\
table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #bbb;padding:4px 8px;vertical-align:top;text-align:left}}\
th{{background:#eee}}img{{max-width:100%;border:1px solid #ddd}}pre{{background:#f6f6f6;padding:8px;overflow:auto}}\
.reproduced{{background:#d8f5d8}}.partly{{background:#fff2c6}}.not-reproduced{{background:#f9d4d4}}.not-evaluated{{background:#e4e4e4}}\
</style></head><body>\n",
        esc(title)
    );
    for b in blocks {
        match b {
            Block::H(n, t) => s += &format!("<h{n}>{}</h{n}>\n", esc(t)),
            Block::P(t) => s += &format!("<p>{}</p>\n", esc(t)),
            Block::Table(h, rows) => {
                s += "<table><tr>";
                for c in h {
                    s += &format!("<th>{}</th>", esc(c));
                }
                s += "</tr>\n";
                for r in rows {
                    s += "<tr>";
                    for c in r {
                        let class = match c.as_str() {
                            "reproduced" => " class=\"reproduced\"",
                            "partly" => " class=\"partly\"",
                            "not reproduced" => " class=\"not-reproduced\"",
                            "not evaluated" => " class=\"not-evaluated\"",
                            _ => "",
                        };
                        s += &format!("<td{class}>{}</td>", esc(c));
                    }
                    s += "</tr>\n";
                }
                s += "</table>\n";
            }
            Block::List(items) => {
                s += "<ul>";
                for i in items {
                    s += &format!("<li>{}</li>", esc(i));
                }
                s += "</ul>\n";
            }
            Block::Img(src, alt) => {
                s += &format!(
                    "<p><a href=\"{src}\"><img src=\"{src}\" alt=\"{}\"></a></p>\n",
                    esc(alt)
                )
            }
            Block::Code(t) => s += &format!("<pre>{}</pre>\n", esc(t)),
        }
    }
    s += "</body></html>\n";
    s
}

#[allow(clippy::too_many_arguments)]
/// The study's verdicts under the other integrator.
struct CrossCheck {
    method: Method,
    claims: Vec<ClaimResult>,
    compute_s: f64,
}

impl CrossCheck {
    fn of(&self, number: u32) -> Option<&ClaimResult> {
        self.claims.iter().find(|c| c.number == number)
    }

    fn differing<'a>(&self, claims: &'a [ClaimResult]) -> Vec<&'a ClaimResult> {
        claims
            .iter()
            .filter(|c| self.of(c.number).is_some_and(|o| o.verdict != c.verdict))
            .collect()
    }
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::Rk5 => "RK5",
        Method::Reference => "reference",
        Method::Exact => "exact",
    }
}

/// What one `paper` run computed, for the report.
#[derive(Clone, Copy)]
struct Study<'a> {
    plan: &'a Plan,
    results: &'a Results,
    claims: &'a [ClaimResult],
    cross: &'a CrossCheck,
    quick: bool,
    compute_s: f64,
    total_s: f64,
}

fn write_reports(
    out: &Path,
    study: Study<'_>,
    periodic: Vec<Block>,
    written: &mut Written,
) -> anyhow::Result<()> {
    let Study {
        plan,
        results,
        claims,
        cross,
        quick,
        compute_s,
        total_s,
    } = study;
    let cfg = &plan.options.base;
    let d = cfg.derived();
    let g = plan.options.grid.rpm();
    let mut b = vec![Block::H(
        1,
        "Phasing gears: the paper's study, recomputed".into(),
    )];
    b.push(Block::P(format!(
        "Generated by `gearphase paper{}{}` (gearphase {}). {} sweep curves and {} traces, {} speed points in all, computed in {compute_s:.1} s ({total_s:.1} s with figures) on {} threads. Speed grid {:.0}..{:.0} rpm every {:.0} rpm, each curve swept up and then down from the top's state; {} samples discarded and {} averaged per speed; {} at {:e} s.{}",
        if quick { " --quick" } else { "" },
        match cfg.solver.method {
            gearphase::params::Method::Rk5 => "",
            gearphase::params::Method::Reference => " --solver reference",
            gearphase::params::Method::Exact => " --solver exact",
        },
        env!("CARGO_PKG_VERSION"),
        plan.curves.len(),
        plan.traces.len(),
        plan.work_units(),
        rayon::current_num_threads(),
        g[0],
        g[g.len() - 1],
        g.get(1).map(|x| x - g[0]).unwrap_or(0.0),
        cfg.sweep.discard,
        cfg.sweep.average,
        match cfg.solver.method {
            gearphase::params::Method::Rk5 => "fixed-step RK5",
            gearphase::params::Method::Reference => "reference RK5 (cut at every event)",
            gearphase::params::Method::Exact => "exact event-driven solver sampled",
        },
        cfg.solver.step_s,
        if quick { " This is a coarse preview (--quick): fewer speeds and shorter transients than the paper; verdicts may differ from the full run." } else { "" }
    )));
    b.push(Block::P("Every claim is judged by a criterion stated before its numbers; a claim that the model does not reproduce is reported as such. The response level used throughout is the RMS of DTE minus its mean (the vibration): RDTE of Eq. 7 includes the backlash offset b = 200 µm and changes only in its third digit, and ODTE of Eq. 7 scales with the sample interval. Both are in every figure and CSV as well.".into()));

    b.push(Block::H(2, "Claims".into()));
    let main = method_name(cfg.solver.method);
    let second = method_name(cross.method);
    let differ = cross.differing(claims);
    b.push(Block::P(format!(
        "Headline verdicts are the {main} solver's{}; the same study with the {second} solver ({:.1} s) stands beside them, so that a verdict that moves with the integrator's discretisation error shows. {}",
        if cfg.solver.method == Method::Rk5 { " (the paper's method, at its step: the reproduction)" } else { "" },
        cross.compute_s,
        if differ.is_empty() {
            "Both solvers give the same verdict for every claim.".to_string()
        } else {
            format!(
                "The verdicts differ for claim{} {}: see each claim for both sets of numbers.",
                if differ.len() > 1 { "s" } else { "" },
                differ.iter().map(|c| c.number.to_string()).collect::<Vec<_>>().join(", ")
            )
        }
    )));
    b.push(Block::Table(
        vec![
            "#".into(),
            "claim".into(),
            format!("verdict ({main})"),
            format!("verdict ({second})"),
            "measured (first line)".into(),
        ],
        claims
            .iter()
            .map(|c| {
                let o = cross.of(c.number).map(|o| o.verdict);
                vec![
                    c.number.to_string(),
                    c.claim.clone(),
                    c.verdict.as_str().into(),
                    match o {
                        Some(v) if v == c.verdict => v.as_str().to_string(),
                        Some(v) => format!("{} (differs)", v.as_str()),
                        None => "-".into(),
                    },
                    c.measured.first().cloned().unwrap_or_default(),
                ]
            })
            .collect(),
    ));
    for c in claims {
        b.push(Block::H(
            3,
            format!("Claim {}: {}", c.number, c.verdict.as_str()),
        ));
        b.push(Block::P(c.claim.clone()));
        if !c.criterion.is_empty() {
            b.push(Block::P(format!("Criterion: {}", c.criterion)));
        }
        let mut items = c.measured.clone();
        if !c.parts.is_empty() {
            items.push(format!(
                "parts of the criterion: {}",
                c.parts
                    .iter()
                    .map(|p| if *p { "holds" } else { "fails" })
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        items.push(format!("figures: {}", c.figures.join(", ")));
        b.push(Block::List(items));
        if let Some(o) = cross.of(c.number) {
            let mut other = vec![format!(
                "verdict: {}{}",
                o.verdict.as_str(),
                if o.verdict == c.verdict {
                    " (the same)"
                } else {
                    " (differs)"
                }
            )];
            other.extend(o.measured.iter().cloned());
            b.push(Block::P(format!("With the {second} solver:")));
            b.push(Block::List(other));
            if o.verdict != c.verdict {
                b.push(Block::P(format!(
                    "The verdicts differ because the numbers of the criterion move with the integrator: the {} solver's discretisation error shifts the folds of the response by a few rpm and, near a fold, decides which branch a sweep lands on, and so where the multiple-solution bands start and end. The exact solver has no discretisation error; the numbers above, side by side, say by how much the verdict depends on it.",
                    method_name(Method::Rk5)
                )));
            }
        }
    }

    b.extend(periodic);

    b.push(Block::H(2, "Model choices".into()));
    let lv = |id: &str| {
        results
            .curves
            .get(id)
            .filter(|c| c.error.is_none())
            .map(|c| {
                format!(
                    "{:.3} µm",
                    c.points.iter().map(|p| p.dte_rms_ac_m).sum::<f64>() / c.points.len() as f64
                        * 1e6
                )
            })
            .unwrap_or_else(|| "failed".into())
    };
    b.push(Block::Table(
        vec![
            "choice".into(),
            "paper's reading".into(),
            "alternative".into(),
        ],
        vec![
            vec![
                "s(t) at CR 1.5 phasing (mean AC RMS DTE)".into(),
                format!("Fourier L = 30: {}", lv("phasing-cr1.5")),
                format!("exact sawtooth: {}", lv("phasing-cr1.5-exact")),
            ],
            vec![
                "s(t) at CR 1.5 normal".into(),
                format!("Fourier L = 30: {}", lv("normal-cr1.5")),
                format!("exact sawtooth: {}", lv("normal-cr1.5-exact")),
            ],
            vec![
                "Eq. 5 damping basis, normal CR 1.75".into(),
                format!(
                    "gear inertias (system zeta {:.4}): {}",
                    d.effective_damping_ratio,
                    lv("normal-cr1.75")
                ),
                format!(
                    "system inertias (system zeta {}): {}",
                    cfg.mesh.damping_ratio,
                    lv("normal-system-damping")
                ),
            ],
            vec![
                "Eq. 5 damping basis, phasing CR 1.75".into(),
                format!("gear inertias: {}", lv("phasing-cr1.75")),
                format!("system inertias: {}", lv("phasing-system-damping")),
            ],
        ],
    ));
    let failed: Vec<String> = results
        .curves
        .values()
        .filter_map(|c| {
            c.error
                .as_ref()
                .map(|e| format!("{}: {e} ({} points computed)", c.spec.id, c.points.len()))
        })
        .chain(
            results
                .traces
                .values()
                .filter_map(|t| t.error.as_ref().map(|e| format!("{}: {e}", t.spec.id))),
        )
        .collect();
    if !failed.is_empty() {
        b.push(Block::H(2, "Curves that did not complete".into()));
        b.push(Block::List(failed));
    }

    b.push(Block::H(2, "Figures".into()));
    b.push(Block::P("Up sweeps solid, down sweeps dashed. Each figure has its data as CSV (all columns of `gearphase sweep`, one row per curve and speed) and its parameters as JSON beside it.".into()));
    for f in &plan.figures {
        b.push(Block::H(3, f.title.clone()));
        b.push(Block::Img(format!("{}.png", f.id), f.title.clone()));
        b.push(Block::P(format!(
            "[SVG]({0}.svg) · [CSV]({0}.csv) · [parameters]({0}.json)",
            f.id
        )));
    }

    b.push(Block::H(2, "Parameters".into()));
    b.push(Block::Table(
        vec!["quantity".into(), "value".into()],
        vec![
            vec!["teeth z1 = z2".into(), cfg.gear.teeth_pinion.to_string()],
            vec!["module".into(), format!("{} m", cfg.gear.module_m)],
            vec![
                "pressure angle".into(),
                format!("{} deg", cfg.gear.pressure_angle_deg),
            ],
            vec![
                "base radius r1 = r2".into(),
                format!("{} m", cfg.gear.base_radius_pinion_m),
            ],
            vec![
                "inertias I1 = I2 = Ii = Io".into(),
                format!("{} kg m^2", cfg.gear.inertia_pinion_kg_m2),
            ],
            vec![
                "total backlash 2b".into(),
                format!("{} µm", cfg.gear.backlash_m * 1e6),
            ],
            vec![
                "mean mesh stiffness k0".into(),
                format!("{:e} N/m", cfg.mesh.mean_stiffness_n_m),
            ],
            vec![
                "contact ratio (reference)".into(),
                cfg.mesh.contact_ratio.to_string(),
            ],
            vec![
                "damping ratio zeta (reference)".into(),
                cfg.mesh.damping_ratio.to_string(),
            ],
            vec!["Fourier terms L".into(), cfg.mesh.fourier_terms.to_string()],
            vec![
                "input torque Ti, To = (r2/r1) Ti".into(),
                format!("{} N m", cfg.load.input_torque_n_m),
            ],
            vec!["time step".into(), format!("{:e} s", cfg.solver.step_s)],
            vec![
                "discard / average".into(),
                format!("{} / {}", cfg.sweep.discard, cfg.sweep.average),
            ],
        ],
    ));
    b.push(Block::H(2, "Derived quantities".into()));
    b.push(Block::Table(
        vec!["quantity".into(), "value".into()],
        vec![
            vec!["base pitch p_b".into(), format!("{:.6e} m", d.base_pitch_m)],
            vec![
                "s1, s_b, s_c, s_d".into(),
                format!(
                    "{:.4e}, {:.4e}, {:.4e}, {:.4e} m",
                    d.s1_m, d.sb_m, d.sc_m, d.sd_m
                ),
            ],
            vec![
                "k_min, k_max, k_m".into(),
                format!(
                    "{:.4e}, {:.4e}, {:.4e} N/m",
                    d.k_min_n_m, d.k_max_n_m, d.k_m_n_m
                ),
            ],
            vec![
                "equivalent mass m_e".into(),
                format!("{:.5} kg", d.equivalent_mass_kg),
            ],
            vec![
                "damping c (Eq. 5)".into(),
                format!(
                    "{:.2} N s/m (system damping ratio {:.4})",
                    d.damping_n_s_m, d.effective_damping_ratio
                ),
            ],
            vec![
                "static force F, deflection F/k0".into(),
                format!(
                    "{:.1} N, {:.3} µm",
                    d.static_force_n,
                    d.static_deflection_m * 1e6
                ),
            ],
            vec![
                "natural frequency f_n".into(),
                format!("{:.1} Hz", d.natural_frequency_hz),
            ],
            vec![
                "primary resonance f_m = f_n".into(),
                format!("{:.0} rpm", d.primary_resonance_rpm),
            ],
            vec![
                "superharmonic 2 f_m = f_n".into(),
                format!("{:.0} rpm", d.superharmonic_resonance_rpm),
            ],
            vec![
                "parametric f_m = 2 f_n".into(),
                format!("{:.0} rpm", d.parametric_resonance_rpm),
            ],
        ],
    ));
    b.push(Block::H(
        2,
        "Configuration of the reference case (TOML)".into(),
    ));
    b.push(Block::Code(cfg.to_toml_string()));

    write_file(out.join("report.md"), &md(&b), written)?;
    write_file(
        out.join("report.html"),
        &html("gearphase: the paper's study", &b),
        written,
    )?;
    let json = serde_json::json!({
        "quick": quick,
        "compute_seconds": compute_s,
        "solver": method_name(cfg.solver.method),
        "claims": claims,
        "cross_check": {
            "solver": method_name(cross.method),
            "compute_seconds": cross.compute_s,
            "claims": cross.claims,
            "differing": cross.differing(claims).iter().map(|c| c.number).collect::<Vec<_>>(),
        },
        "derived": d,
        "curves": results.curves.values().map(|c| serde_json::json!({
            "id": c.spec.id, "points": c.points.len(), "error": c.error })).collect::<Vec<_>>(),
    });
    write_file(
        out.join("claims.json"),
        &serde_json::to_string_pretty(&json)?,
        written,
    )?;
    Ok(())
}

fn print_summary(
    claims: &[ClaimResult],
    cross: &CrossCheck,
    results: &Results,
    out: &Path,
    compute_s: f64,
    total_s: f64,
    files: usize,
) -> std::io::Result<()> {
    use std::io::Write;
    let o = &mut std::io::stdout().lock();
    writeln!(
        o,
        "gearphase paper: {} curves computed in {compute_s:.1} s, {files} files in {total_s:.1} s",
        results.curves.len()
    )?;
    writeln!(o)?;
    writeln!(
        o,
        "{:>3}  {:<15} {:<15} claim",
        "#",
        "verdict",
        method_name(cross.method)
    )?;
    for c in claims {
        let mut text: String = c.claim.chars().take(76).collect();
        if c.claim.chars().count() > 76 {
            text.push('…');
        }
        let other = cross.of(c.number).map_or("-", |o| o.verdict.as_str());
        writeln!(
            o,
            "{:>3}  {:<15} {:<15} {text}",
            c.number,
            c.verdict.as_str(),
            other
        )?;
    }
    let n = |v: Verdict| claims.iter().filter(|c| c.verdict == v).count();
    writeln!(o)?;
    writeln!(
        o,
        "{} reproduced, {} partly, {} not reproduced, {} not evaluated. Report: {}",
        n(Verdict::Reproduced),
        n(Verdict::Partly),
        n(Verdict::NotReproduced),
        n(Verdict::NotEvaluated),
        out.join("report.html").display()
    )?;
    let differ = cross.differing(claims);
    writeln!(
        o,
        "The {} solver gives {} for every claim.",
        method_name(cross.method),
        if differ.is_empty() {
            "the same verdict".to_string()
        } else {
            format!(
                "the same verdict except claim{} {}",
                if differ.len() > 1 { "s" } else { "" },
                differ
                    .iter()
                    .map(|c| c.number.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }
    )?;
    Ok(())
}
