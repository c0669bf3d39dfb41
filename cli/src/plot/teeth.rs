//! Figures of teeth that differ: a faulty gear beside the healthy one, and the static
//! transmission error with its Harris map.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{color, err, frame, legend, range_of, Frame, FONT};
use gearphase::spectrum::Window;

/// Rows of (label, trace): the DTE over the last `cycles` mesh cycles and its amplitude
/// spectrum in dB re the row's largest line, up to 3 mesh orders (a faulty gear's beside the
/// healthy one: shaft-order sidebands show as lines between the mesh orders).
pub fn teeth_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    rows: &[(String, gearphase::trace::Trace)],
    cycles: f64,
) -> anyhow::Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (FONT, 20)).map_err(err)?;
    let areas = root.split_evenly((rows.len(), 2));
    // One DTE scale for every row, so that the rows compare.
    fn span(
        tr: &gearphase::trace::Trace,
        cycles: f64,
    ) -> impl Iterator<Item = &gearphase::trace::TraceSample> {
        let end = tr.samples.last().map_or(0.0, |s| s.t_s);
        let from = end - cycles / tr.mesh_frequency_hz;
        tr.samples.iter().filter(move |s| s.t_s >= from)
    }
    let (y0, y1) = range_of(
        rows.iter()
            .flat_map(|(_, tr)| span(tr, cycles).map(|s| s.dte_m * 1e6)),
    );
    for (i, (label, tr)) in rows.iter().enumerate() {
        let end = tr.samples.last().map_or(0.0, |s| s.t_s);
        let pts: Vec<(f64, f64)> = span(tr, cycles)
            .map(|s| ((s.t_s - end) * tr.mesh_frequency_hz, s.dte_m * 1e6))
            .collect();
        let caption = format!("{label}: DTE, the last {cycles} mesh cycles");
        let mut c = frame(
            &areas[2 * i],
            &Frame {
                caption: Some((&caption, 15)),
                x_desc: "time (mesh cycles before the end)",
                y_desc: "DTE x (µm)",
                ..Frame::default()
            },
            -cycles..0.0,
            y0..y1,
        )?;
        c.draw_series(LineSeries::new(pts, color(i).stroke_width(1)))
            .map_err(err)?;
        let sp = tr.spectrum(Window::Hann);
        let orders = sp.mesh_orders(tr.mesh_frequency_hz);
        let top = sp.amplitude.iter().copied().fold(0.0, f64::max).max(1e-300);
        let floor = -100.0;
        let lines: Vec<(f64, f64)> = orders
            .iter()
            .zip(&sp.amplitude)
            .filter(|(o, _)| **o <= 3.0)
            .map(|(o, a)| (*o, (20.0 * (a / top).log10()).max(floor)))
            .collect();
        let mut c = frame(
            &areas[2 * i + 1],
            &Frame {
                caption: Some(("amplitude spectrum (Hann window)", 15)),
                x_desc: "frequency / tooth mesh frequency (mesh order)",
                y_desc: "dB re largest line",
                ..Frame::default()
            },
            0.0..3.0,
            floor..0.0,
        )?;
        c.draw_series(LineSeries::new(lines, color(i).stroke_width(1)))
            .map_err(err)?;
    }
    Ok(())
}

/// The loaded static transmission error: (a) the curves of up to six of the loads over the
/// tooth period, (b) the peak-to-peak per load (the Harris map).
pub fn ste_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    curves: &[gearphase::ste::SteCurve],
) -> anyhow::Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let root = root
        .titled("Loaded static transmission error", (FONT, 20))
        .map_err(err)?;
    let areas = root.split_evenly((1, 2));
    let pick: Vec<&gearphase::ste::SteCurve> = if curves.len() <= 6 {
        curves.iter().collect()
    } else {
        (0..6)
            .map(|i| &curves[i * (curves.len() - 1) / 5])
            .collect()
    };
    let span = pick
        .iter()
        .filter_map(|c| c.phase_end_cycles.last().copied())
        .fold(1.0, f64::max)
        .min(60.0);
    let (y0, y1) = range_of(
        pick.iter()
            .flat_map(|c| c.ste_m.iter().map(|x| x * 1e6))
            .filter(|x| x.is_finite()),
    );
    let mut c = frame(
        &areas[0],
        &Frame {
            caption: Some((
                "(a) STE over the tooth period (the first 60 cycles at most)",
                16,
            )),
            x_desc: "position (mesh cycles)",
            y_desc: "STE (µm)",
            ..Frame::default()
        },
        0.0..span,
        y0..y1,
    )?;
    for (i, curve) in pick.iter().enumerate() {
        let mut pts = Vec::new();
        for k in 0..curve.ste_m.len() {
            if curve.phase_cycles[k] > span || !curve.ste_m[k].is_finite() {
                continue;
            }
            pts.push((curve.phase_cycles[k], curve.ste_m[k] * 1e6));
            pts.push((curve.phase_end_cycles[k].min(span), curve.ste_m[k] * 1e6));
        }
        let col = color(i);
        c.draw_series(LineSeries::new(pts, col.stroke_width(1)))
            .map_err(err)?
            .label(format!("{} N m", curve.torque_n_m))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], col.stroke_width(2)));
    }
    legend(&mut c)?;
    let (t0, t1) = range_of(curves.iter().map(|c| c.torque_n_m));
    let (_, p1) = range_of(curves.iter().map(|c| c.peak_to_peak_m * 1e6));
    let mut c = frame(
        &areas[1],
        &Frame {
            caption: Some(("(b) peak-to-peak STE per load (Harris map)", 16)),
            x_desc: "pinion torque (N m)",
            y_desc: "STE peak-to-peak (µm)",
            ..Frame::default()
        },
        t0..t1,
        0.0..p1,
    )?;
    let pts: Vec<(f64, f64)> = curves
        .iter()
        .map(|c| (c.torque_n_m, c.peak_to_peak_m * 1e6))
        .collect();
    c.draw_series(LineSeries::new(pts.clone(), color(0).stroke_width(2)))
        .map_err(err)?;
    c.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color(0).filled())))
        .map_err(err)?;
    Ok(())
}
