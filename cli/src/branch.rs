//! `gearphase continue` and `gearphase stability`: periodic branches with their stability and
//! folds, and the linear parametric stability chart.

use plotters::prelude::*;
use std::path::{Path, PathBuf};

use gearphase::periodic::{
    continue_branch, design_map, stability_chart, switch_at_period_doubling, Branch, ChartAxis,
    ChartCell, ContinuationOptions, DesignCell,
};
use gearphase::sweep::{sweep, Direction, PointResult, SpeedGrid};
use gearphase::{Config, ConfigError};

use crate::output::Output;
use crate::plot;
use crate::render;

/// Slowest speed a continuation starts from, rpm: below it one mesh period is minutes long.
pub const MIN_CONTINUATION_RPM: f64 = 1.0;

/// Parses `FROM:TO` (rpm), `MIN_CONTINUATION_RPM <= FROM < TO <= MAX_RPM` (the sweep's bound).
pub fn parse_range(s: &str, what: &str) -> Result<(f64, f64), ConfigError> {
    let bad = || {
        ConfigError::out_of_range(
            what,
            gearphase::params::clip(s),
            format!(
                "FROM:TO with {MIN_CONTINUATION_RPM} <= FROM < TO <= {}",
                gearphase::schema::fmt_number(gearphase::sweep::MAX_RPM)
            ),
        )
    };
    let (a, b) = s.split_once(':').ok_or_else(bad)?;
    let (a, b): (f64, f64) = (
        a.trim().parse().map_err(|_| bad())?,
        b.trim().parse().map_err(|_| bad())?,
    );
    if !(a.is_finite()
        && b.is_finite()
        && a >= MIN_CONTINUATION_RPM
        && b > a
        && b <= gearphase::sweep::MAX_RPM)
    {
        return Err(bad());
    }
    Ok((a, b))
}

/// All branches of one `continue` run: the period-one branch, then any period-two branches
/// switched to at its period doublings.
pub struct Continued {
    pub branches: Vec<Branch>,
    pub seconds: f64,
    /// The requested range, rpm.
    pub range: (f64, f64),
}

pub fn run_continue(cfg: &Config, rpm: (f64, f64), switch: bool) -> anyhow::Result<Continued> {
    let t0 = std::time::Instant::now();
    let opts = ContinuationOptions {
        rpm_from: rpm.0,
        rpm_to: rpm.1,
        ..Default::default()
    };
    let main = continue_branch(cfg, &opts)?;
    let mut branches = vec![];
    if switch {
        for b in &main.bifurcations {
            // Two period doublings bounding one isola lead to the same period-two branch.
            let covered = branches.iter().any(|o: &Branch| {
                let (lo, hi) = o.points.iter().fold((f64::INFINITY, 0.0f64), |(l, h), p| {
                    (l.min(p.rpm), h.max(p.rpm))
                });
                (lo - 1.0..=hi + 1.0).contains(&b.rpm)
            });
            if covered {
                continue;
            }
            if let Some(sub) = switch_at_period_doubling(cfg, &main, b, &opts)? {
                branches.push(sub);
            }
        }
    }
    branches.insert(0, main);
    // Report only what lies in the requested range (a step may overshoot its ends).
    let inside = |x: f64| x >= rpm.0 - 1e-9 && x <= rpm.1 + 1e-9;
    for b in &mut branches {
        b.points.retain(|p| inside(p.rpm));
        b.bifurcations.retain(|f| inside(f.rpm));
    }
    branches.retain(|b| !b.points.is_empty());
    Ok(Continued {
        branches,
        seconds: t0.elapsed().as_secs_f64(),
        range: rpm,
    })
}

pub fn write_branch_csv(c: &Continued, path: Option<&Path>) -> anyhow::Result<()> {
    let mut sink = Output::create(path)?;
    let res = (|| -> anyhow::Result<()> {
        let mut w = csv::Writer::from_writer(sink.writer());
        w.write_record([
            "rpm",
            "dte_p2p_m",
            "dte_rms_m",
            "stable",
            "period",
            "branch",
            "spectral_radius",
        ])?;
        for (i, b) in c.branches.iter().enumerate() {
            for p in &b.points {
                w.write_record(&[
                    p.rpm.to_string(),
                    p.p2p_m.to_string(),
                    p.rms_m.to_string(),
                    u8::from(p.stable()).to_string(),
                    p.period.to_string(),
                    i.to_string(),
                    p.spectral_radius().to_string(),
                ])?;
            }
        }
        w.flush()?;
        Ok(())
    })();
    sink.finish(res)
}

pub fn write_folds_csv(c: &Continued, path: &Path) -> anyhow::Result<()> {
    let mut sink = Output::create(Some(path))?;
    let res = (|| -> anyhow::Result<()> {
        let mut w = csv::Writer::from_writer(sink.writer());
        w.write_record(["rpm", "kind", "period", "dte_p2p_m"])?;
        for b in &c.branches {
            let period = b.points.first().map_or(1, |p| p.period);
            for f in &b.bifurcations {
                w.write_record(&[
                    f.rpm.to_string(),
                    f.kind.name().to_string(),
                    period.to_string(),
                    f.p2p_m.to_string(),
                ])?;
            }
        }
        w.flush()?;
        Ok(())
    })();
    sink.finish(res)
}

/// Up and down sweeps to overlay on the branch plot.
pub fn overlay_sweeps(cfg: &Config, grid: &SpeedGrid) -> anyhow::Result<Vec<PointResult>> {
    Ok(sweep(cfg, grid, Direction::Both)?)
}

fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("plot: {e:?}")
}

/// Peak-to-peak DTE vs speed: stable orbits solid, unstable dashed, bifurcations marked, sweep
/// points overlaid.
pub fn branch_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    c: &Continued,
    sweeps: &[PointResult],
) -> anyhow::Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let all = c.branches.iter().flat_map(|b| b.points.iter());
    let (mut x0, mut x1, mut y1) = (f64::INFINITY, 0.0f64, 0.0f64);
    for p in all {
        x0 = x0.min(p.rpm);
        x1 = x1.max(p.rpm);
        y1 = y1.max(p.p2p_m * 1e6);
    }
    for s in sweeps {
        y1 = y1.max(s.dte_p2p_m * 1e6);
    }
    let mut chart = plot::frame(
        root,
        &plot::Frame {
            caption: Some((title, 20)),
            margin: 12,
            x_area: 40,
            x_desc: "input speed (rpm)",
            y_desc: "peak-to-peak DTE (µm)",
            text: 13,
            whole_x: true,
            ..plot::Frame::default()
        },
        x0..x1,
        0.0..y1 * 1.05,
    )?;
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
    ];
    // One legend entry per (period, stability).
    let mut labelled: Vec<(u32, bool)> = Vec::new();
    for b in &c.branches {
        let period = b.points.first().map_or(1, |p| p.period);
        let col = colors[(period as usize - 1).min(colors.len() - 1)];
        // Runs of equal stability, each drawn solid (stable) or dashed (unstable).
        let mut start = 0;
        for k in 1..=b.points.len() {
            if k < b.points.len()
                && b.points[k].stable() == b.points[start].stable()
                && !b.points[k].after_gap
            {
                continue;
            }
            let joins = b.points.get(k).filter(|p| !p.after_gap);
            let run: Vec<(f64, f64)> = b.points[start..k.min(b.points.len())]
                .iter()
                .chain(joins)
                .map(|p| (p.rpm, p.p2p_m * 1e6))
                .collect();
            let stable = b.points[start].stable();
            let label = format!(
                "period {period}, {}",
                if stable { "stable" } else { "unstable" }
            );
            let first = !labelled.contains(&(period, stable));
            if first {
                labelled.push((period, stable));
            }
            if stable {
                let s = chart
                    .draw_series(LineSeries::new(run, col.stroke_width(2)))
                    .map_err(err)?;
                if first {
                    s.label(label).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
                    });
                }
            } else {
                let s = chart
                    .draw_series(DashedLineSeries::new(run, 6, 4, col.stroke_width(1)))
                    .map_err(err)?;
                if first {
                    s.label(label).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], col.mix(0.6))
                    });
                }
            }
            start = k;
        }
        chart
            .draw_series(
                b.bifurcations
                    .iter()
                    .map(|f| Cross::new((f.rpm, f.p2p_m * 1e6), 6, BLACK.stroke_width(2))),
            )
            .map_err(err)?;
    }
    for (dir, col, name) in [
        (Direction::Up, RGBColor(255, 127, 14), "sweep up"),
        (Direction::Down, RGBColor(148, 103, 189), "sweep down"),
    ] {
        let pts: Vec<(f64, f64)> = sweeps
            .iter()
            .filter(|p| p.direction == dir)
            .map(|p| (p.rpm, p.dte_p2p_m * 1e6))
            .collect();
        if pts.is_empty() {
            continue;
        }
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, col.filled())))
            .map_err(err)?
            .label(name)
            .legend(move |(x, y)| Circle::new((x + 10, y), 3, col.filled()));
    }
    plot::legend(&mut chart)?;
    Ok(())
}

pub fn plot_branch(
    stem: &Path,
    c: &Continued,
    sweeps: &[PointResult],
    title: &str,
) -> anyhow::Result<()> {
    plot::init_fonts()?;
    render!(stem, (1100, 600), |root| branch_figure(
        &root, title, c, sweeps
    ))
}

/// Parses `FROM:TO:STEP` for a chart axis.
pub fn parse_axis(s: &str, what: &str, lo: f64, hi: f64) -> Result<Vec<f64>, ConfigError> {
    let bad = || {
        ConfigError::out_of_range(
            what,
            s,
            format!("FROM:TO:STEP within [{lo}, {hi}], STEP > 0, at most 5000 values"),
        )
    };
    let parts: Vec<f64> = s
        .split(':')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    let [a, b, st] = parts[..] else {
        return Err(bad());
    };
    if !(a.is_finite()
        && b.is_finite()
        && st.is_finite()
        && st > 0.0
        && a <= b
        && a >= lo
        && b <= hi)
    {
        return Err(bad());
    }
    let n = ((b - a) / st + 1e-9).floor() as usize + 1;
    if n > 5000 {
        return Err(bad());
    }
    // Rounded to 1e-12 so that 0.7 is written 0.7, not 0.7000000000000001.
    Ok((0..n)
        .map(|i| ((a + i as f64 * st) * 1e12).round() / 1e12)
        .collect())
}

pub fn run_design(
    cfg: &Config,
    offsets: &[f64],
    cr1s: &[f64],
    cr_sum: f64,
    rpm: (f64, f64),
) -> anyhow::Result<Vec<DesignCell>> {
    Ok(design_map(cfg, offsets, cr1s, cr_sum, rpm)?)
}

pub fn run_stability(
    cfg: &Config,
    axis: ChartAxis,
    rpms: &[f64],
    values: &[f64],
) -> anyhow::Result<Vec<ChartCell>> {
    Ok(stability_chart(cfg, axis, rpms, values)?)
}

pub fn write_chart_csv(
    cells: &[ChartCell],
    axis: ChartAxis,
    path: Option<&Path>,
) -> anyhow::Result<()> {
    let mut sink = Output::create(path)?;
    let res = (|| -> anyhow::Result<()> {
        let mut w = csv::Writer::from_writer(sink.writer());
        let name = match axis {
            ChartAxis::ContactRatio => "contact_ratio",
            ChartAxis::DampingRatio => "damping_ratio",
        };
        w.write_record(["rpm", name, "spectral_radius", "unstable"])?;
        for c in cells {
            w.write_record(&[
                c.rpm.to_string(),
                c.value.to_string(),
                c.spectral_radius.to_string(),
                u8::from(c.spectral_radius > 1.0).to_string(),
            ])?;
        }
        w.flush()?;
        Ok(())
    })();
    sink.finish(res)
}

/// A map of `(x, y, value, flagged)` cells on regular axes `xs` x `ys`: cells with a value are
/// coloured (viridis over `0..=top`), the others left white; flagged cells get a small ring; a
/// colour bar on the right.
#[allow(clippy::too_many_arguments)]
fn heatmap_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    cells: &[(f64, f64, Option<f64>, bool)],
    xs: &[f64],
    ys: &[f64],
    x_desc: &str,
    y_desc: &str,
    bar_desc: &str,
) -> anyhow::Result<()> {
    let font = "sans-serif";
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (font, 18)).map_err(err)?;
    let (area, bar_area) = root.split_horizontally(root.dim_in_pixel().0 - 110);
    let step = |v: &[f64], d: f64| if v.len() > 1 { v[1] - v[0] } else { d };
    let (dx, dy) = (step(xs, 1.0), step(ys, 0.01));
    let (x0, x1) = (xs[0] - dx / 2.0, xs[xs.len() - 1] + dx / 2.0);
    let (y0, y1) = (ys[0] - dy / 2.0, ys[ys.len() - 1] + dy / 2.0);
    let mut chart = plot::frame(
        &area,
        &plot::Frame {
            margin: 12,
            x_area: 40,
            x_desc,
            y_desc,
            text: 13,
            grid: plot::Grid::None,
            ..plot::Frame::default()
        },
        x0..x1,
        y0..y1,
    )?;
    let top = cells.iter().filter_map(|c| c.2).fold(1e-300, f64::max);
    chart
        .draw_series(cells.iter().filter_map(|&(x, y, v, _)| {
            let v = v?;
            let col = ViridisRGB::get_color_normalized(v, 0.0, top);
            Some(Rectangle::new(
                [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
                col.filled(),
            ))
        }))
        .map_err(err)?;
    chart
        .draw_series(
            cells
                .iter()
                .filter(|c| c.3)
                .map(|&(x, y, _, _)| Circle::new((x, y), 4, WHITE.stroke_width(2))),
        )
        .map_err(err)?;
    let mut bar = plot::colour_bar(&bar_area, bar_desc, 55, 0.0..top)?;
    bar.draw_series((0..100).map(|i| {
        let v = top * i as f64 / 100.0;
        Rectangle::new(
            [(0.0, v), (1.0, v + top / 100.0)],
            ViridisRGB::get_color_normalized(v, 0.0, top).filled(),
        )
    }))
    .map_err(err)?;
    Ok(())
}

pub fn plot_chart(
    stem: &Path,
    cells: &[ChartCell],
    rpms: &[f64],
    values: &[f64],
    axis: ChartAxis,
    title: &str,
) -> anyhow::Result<()> {
    plot::init_fonts()?;
    let map: Vec<_> = cells
        .iter()
        .map(|c| {
            (
                c.rpm,
                c.value,
                (c.spectral_radius > 1.0).then(|| c.spectral_radius.ln()),
                false,
            )
        })
        .collect();
    let y_desc = match axis {
        ChartAxis::ContactRatio => "contact ratio CR",
        ChartAxis::DampingRatio => "damping ratio zeta",
    };
    render!(stem, (1200, 600), |root| heatmap_figure(
        &root,
        title,
        &map,
        rpms,
        values,
        "input speed (rpm)",
        y_desc,
        "ln |mu| per mesh cycle"
    ))
}

pub fn write_design_csv(cells: &[DesignCell], path: Option<&Path>) -> anyhow::Result<()> {
    let mut sink = Output::create(path)?;
    let res = (|| -> anyhow::Result<()> {
        let mut w = csv::Writer::from_writer(sink.writer());
        w.write_record([
            "phase_offset",
            "cr1",
            "cr2",
            "peak_rms_m",
            "peak_p2p_m",
            "folds",
            "complete",
        ])?;
        for c in cells {
            w.write_record(&[
                c.offset.to_string(),
                c.cr1.to_string(),
                c.cr2.to_string(),
                c.peak_rms_m.to_string(),
                c.peak_p2p_m.to_string(),
                c.folds.to_string(),
                u8::from(c.complete).to_string(),
            ])?;
        }
        w.flush()?;
        Ok(())
    })();
    sink.finish(res)
}

pub fn plot_design(
    stem: &Path,
    cells: &[DesignCell],
    offsets: &[f64],
    cr1s: &[f64],
    title: &str,
) -> anyhow::Result<()> {
    plot::init_fonts()?;
    let map: Vec<_> = cells
        .iter()
        // Rings mark cells whose branch has gaps (restarts past a grazing or a turn out of the
        // range): their worst response may be missed.
        .map(|c| {
            (
                c.offset,
                c.cr1,
                c.peak_rms_m.is_finite().then_some(c.peak_rms_m * 1e6),
                !c.complete,
            )
        })
        .collect();
    render!(stem, (1200, 600), |root| heatmap_figure(
        &root,
        title,
        &map,
        offsets,
        cr1s,
        "phase offset of sub-pair 2 (base pitches)",
        "CR of sub-pair 1",
        "peak AC RMS DTE (µm)"
    ))
}

/// The stem of a plot path (`x.png` -> `x`, writing `x.png` and `x.svg`).
pub fn stem_of(p: &Path) -> PathBuf {
    p.with_extension("")
}

/// Summary line.
pub fn summary(c: &Continued) -> String {
    let Some(main) = c.branches.first() else {
        return "no periodic orbit found in the range".into();
    };
    let folds: Vec<String> = c
        .branches
        .iter()
        .flat_map(|b| b.bifurcations.iter().map(move |f| (b.points[0].period, f)))
        .map(|(p, f)| format!("{} {:.1} rpm (period {p})", f.kind.name(), f.rpm))
        .collect();
    let reach = main.points.iter().map(|p| p.rpm).fold(f64::NAN, f64::max);
    let note = if reach < c.range.1 - 1e-6 * c.range.1 {
        format!("; the branch stops at {reach:.1} rpm, before the end of the range")
    } else if !main.complete {
        "; the range is covered with restarts past gaps (points marked after_gap)".into()
    } else {
        String::new()
    };
    format!(
        "{} branch(es), {} orbits, {} maps of one period, {:.3} s; bifurcations: {}{note}",
        c.branches.len(),
        c.branches.iter().map(|b| b.points.len()).sum::<usize>(),
        c.branches
            .iter()
            .map(|b| b.map_evaluations)
            .sum::<u64>()
            .max(main.map_evaluations),
        c.seconds,
        if folds.is_empty() {
            "none".into()
        } else {
            folds.join(", ")
        }
    )
}
