//! Figures of the paper study, drawn with plotters to PNG and SVG (text in an embedded DejaVu
//! Sans, so PNGs render the same on every machine).

use anyhow::anyhow;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::sync::Once;

use gearphase::analysis::{branch, Metric};
use gearphase::paper::{CurveResult, TraceResult, WATERFALL_AXIS};
use gearphase::spectrum::Window;
use gearphase::sweep::Direction;

mod teeth;
pub use teeth::{ste_figure, teeth_figure};

const FONT: &str = "sans-serif";

/// Registers the embedded font once.
pub fn init_fonts() -> anyhow::Result<()> {
    static ONCE: Once = Once::new();
    let mut res = Ok(());
    ONCE.call_once(|| {
        res = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .map_err(|_| anyhow!("embedded font rejected"));
    });
    res
}

/// The figures' colours, in order of use (matplotlib's tab10).
pub(crate) const COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// How a panel's grid is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Grid {
    /// Major and minor lines (plotters' default).
    Full,
    /// Major lines only.
    Major,
    /// None (maps and colour bars).
    None,
}

/// The frame of one panel in the house style: caption, margins, axis areas, axis labels and
/// text sizes. Every figure builds its panels with [`frame`], so they look alike.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'t> {
    /// Caption above the panel, with its font size.
    pub caption: Option<(&'t str, u32)>,
    /// Margin around the panel, px.
    pub margin: u32,
    /// Left margin instead of `margin`, px (colour bars sit close to their map).
    pub margin_left: Option<u32>,
    /// Height of the x label area, px.
    pub x_area: u32,
    /// Width of the y label area, px.
    pub y_area: u32,
    /// x axis description ("" for none).
    pub x_desc: &'t str,
    /// y axis description.
    pub y_desc: &'t str,
    /// Tick label size; axis descriptions are one point larger.
    pub text: u32,
    /// x tick labels as whole numbers (speeds in rpm).
    pub whole_x: bool,
    /// Whether the x axis is drawn.
    pub x_axis: bool,
    /// Grid lines.
    pub grid: Grid,
}

impl Default for Frame<'_> {
    fn default() -> Self {
        Frame {
            caption: None,
            margin: 8,
            margin_left: None,
            x_area: 38,
            y_area: 60,
            x_desc: "",
            y_desc: "",
            text: 12,
            whole_x: false,
            x_axis: true,
            grid: Grid::Full,
        }
    }
}

/// The legend of a chart in the house style (upper right, translucent box).
pub fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
) -> anyhow::Result<()> {
    chart
        .configure_series_labels()
        .label_font((FONT, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    Ok(())
}

/// A vertical colour bar: a chart over `[0, 1] x y` with only its y axis, described `desc`.
pub fn colour_bar<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    desc: &str,
    y_area: u32,
    y: std::ops::Range<f64>,
) -> anyhow::Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>> {
    frame(
        area,
        &Frame {
            margin: 10,
            margin_left: Some(5),
            x_area: 40,
            y_area,
            y_desc: desc,
            x_axis: false,
            grid: Grid::None,
            ..Frame::default()
        },
        0.0..1.0,
        y,
    )
}

/// A 2-D chart on `area` over `x` by `y` with its frame and mesh drawn.
pub fn frame<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    f: &Frame<'_>,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
) -> anyhow::Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>> {
    let mut b = ChartBuilder::on(area);
    if let Some((text, size)) = f.caption {
        b.caption(text, (FONT, size));
    }
    b.margin(f.margin);
    if let Some(l) = f.margin_left {
        b.margin_left(l);
    }
    let mut chart = b
        .x_label_area_size(f.x_area)
        .y_label_area_size(f.y_area)
        .build_cartesian_2d(x, y)
        .map_err(err)?;
    let whole = |x: &f64| format!("{x:.0}");
    let mut mesh = chart.configure_mesh();
    mesh.y_desc(f.y_desc)
        .label_style((FONT, f.text))
        .axis_desc_style((FONT, f.text + 1));
    if !f.x_desc.is_empty() {
        mesh.x_desc(f.x_desc);
    }
    if f.whole_x {
        mesh.x_label_formatter(&whole);
    }
    if !f.x_axis {
        mesh.disable_x_axis();
    }
    match f.grid {
        Grid::Full => {}
        Grid::Major => {
            mesh.light_line_style(WHITE.mix(0.0));
        }
        Grid::None => {
            mesh.disable_mesh();
        }
    }
    mesh.draw().map_err(err)?;
    Ok(chart)
}

fn color(i: usize) -> RGBColor {
    COLORS[i % COLORS.len()]
}

/// Draws one figure into `STEM.svg` and `STEM.png`: `render!(stem, (w, h), |root| expr)`,
/// where `expr` draws on `root` and returns `anyhow::Result<()>`.
#[macro_export]
macro_rules! render {
    ($stem:expr, $size:expr, |$root:ident| $body:expr) => {{
        let stem: &std::path::Path = $stem;
        // STEM.svg and STEM.png, appended: a stem with a dot (`run.v1`) keeps it.
        let with_ext = |ext: &str| {
            let mut s = stem.as_os_str().to_os_string();
            s.push(".");
            s.push(ext);
            std::path::PathBuf::from(s)
        };
        let svg = with_ext("svg");
        {
            let $root = plotters::prelude::SVGBackend::new(&svg, $size).into_drawing_area();
            $body?;
            $root
                .present()
                .map_err(|e| anyhow::anyhow!("{}: {e}", svg.display()))?;
        }
        let png = with_ext("png");
        {
            let $root = plotters::prelude::BitMapBackend::new(&png, $size).into_drawing_area();
            $body?;
            $root
                .present()
                .map_err(|e| anyhow::anyhow!("{}: {e}", png.display()))?;
        }
        anyhow::Ok(())
    }};
}

fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e:?}")
}

/// One panel of a sweep figure.
pub struct Panel {
    pub title: &'static str,
    pub y_label: &'static str,
    pub metric: Metric,
    pub scale: f64,
}

/// Panels of the paper's sweep figures, plus the AC RMS (the vibration itself).
pub fn sweep_panels(stiffness: bool) -> Vec<Panel> {
    let mut p = vec![
        Panel {
            title: "ODTE (Eq. 7)",
            y_label: "ODTE (µm)",
            metric: Metric::Odte,
            scale: 1e6,
        },
        Panel {
            title: "RDTE (Eq. 7)",
            y_label: "RDTE (µm)",
            metric: Metric::Rdte,
            scale: 1e6,
        },
    ];
    if stiffness {
        p.push(Panel {
            title: "average mesh stiffness",
            y_label: "k mean (MN/m)",
            metric: Metric::MeanStiffness,
            scale: 1e-6,
        });
    }
    p.push(Panel {
        title: "RMS of DTE - mean (the vibration)",
        y_label: "AC RMS DTE (µm)",
        metric: Metric::DteRmsAc,
        scale: 1e6,
    });
    p
}

fn range_of(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(hi.abs() * 1e-6).max(1e-12);
    (lo - pad, hi + pad)
}

/// Response vs speed: one panel per metric, up sweeps solid, down sweeps dashed.
pub fn sweep_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    curves: &[&CurveResult],
    panels: &[Panel],
) -> anyhow::Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (FONT, 22)).map_err(err)?;
    let areas = root.split_evenly((panels.len(), 1));
    let (x0, x1) = range_of(curves.iter().flat_map(|c| c.points.iter().map(|p| p.rpm)));
    for (k, (panel, area)) in panels.iter().zip(areas.iter()).enumerate() {
        let (y0, y1) = range_of(
            curves
                .iter()
                .flat_map(|c| c.points.iter().map(|p| panel.metric.of(p) * panel.scale)),
        );
        let caption = format!("({}) {}", (b'a' + k as u8) as char, panel.title);
        let mut chart = frame(
            area,
            &Frame {
                caption: Some((&caption, 16)),
                y_area: 70,
                x_desc: "input speed (rpm)",
                y_desc: panel.y_label,
                text: 13,
                whole_x: true,
                grid: Grid::Major,
                ..Frame::default()
            },
            x0..x1,
            y0..y1,
        )?;
        for (i, c) in curves.iter().enumerate() {
            let col = color(i);
            let up: Vec<(f64, f64)> = branch(&c.points, Direction::Up, panel.metric)
                .into_iter()
                .map(|(r, v)| (r, v * panel.scale))
                .collect();
            let down: Vec<(f64, f64)> = branch(&c.points, Direction::Down, panel.metric)
                .into_iter()
                .map(|(r, v)| (r, v * panel.scale))
                .collect();
            let label = match &c.error {
                Some(_) => format!("{} (diverged)", c.spec.label),
                None => c.spec.label.clone(),
            };
            chart
                .draw_series(LineSeries::new(up, col.stroke_width(2)))
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 22, y)], col.stroke_width(2))
                });
            if !down.is_empty() {
                chart
                    .draw_series(DashedLineSeries::new(down, 6, 4, col.stroke_width(1)))
                    .map_err(err)?;
            }
        }
        if k == 0 {
            legend(&mut chart)?;
        }
    }
    Ok(())
}

/// Phase diagram, time trace and spectrum at one speed (Figs. 11 and 12).
pub fn trace_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    t: &TraceResult,
) -> anyhow::Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (FONT, 20)).map_err(err)?;
    let tr = t
        .trace
        .as_ref()
        .ok_or_else(|| anyhow!("trace {} failed", t.spec.id))?;
    let areas = root.split_evenly((1, 3));
    let xs: Vec<f64> = tr.samples.iter().map(|s| s.dte_m * 1e6).collect();
    let vs: Vec<f64> = tr.samples.iter().map(|s| s.dte_velocity_m_s).collect();

    // (a) phase diagram
    let (x0, x1) = range_of(xs.iter().copied());
    let (v0, v1) = range_of(vs.iter().copied());
    let mut c = frame(
        &areas[0],
        &Frame {
            caption: Some(("(a) phase diagram", 16)),
            x_desc: "DTE x (µm)",
            y_desc: "x' (m/s)",
            ..Frame::default()
        },
        x0..x1,
        v0..v1,
    )?;
    c.draw_series(LineSeries::new(
        xs.iter().copied().zip(vs.iter().copied()),
        color(0).stroke_width(1),
    ))
    .map_err(err)?;

    // (b) time trace: the last 12 mesh cycles
    let cycles = 12.0;
    let span = (cycles / tr.mesh_frequency_hz).min(tr.dt_s * tr.samples.len() as f64);
    let t_end = tr.samples.last().map(|s| s.t_s).unwrap_or(0.0);
    let pts: Vec<(f64, f64)> = tr
        .samples
        .iter()
        .filter(|s| s.t_s >= t_end - span)
        .map(|s| (s.t_s * 1e3, s.dte_m * 1e6))
        .collect();
    let (t0, t1) = range_of(pts.iter().map(|p| p.0));
    let (y0, y1) = range_of(pts.iter().map(|p| p.1));
    let caption = format!("(b) time trace, last {cycles} mesh cycles");
    let mut c = frame(
        &areas[1],
        &Frame {
            caption: Some((&caption, 16)),
            x_desc: "time (ms)",
            y_desc: "DTE x (µm)",
            ..Frame::default()
        },
        t0..t1,
        y0..y1,
    )?;
    c.draw_series(LineSeries::new(pts, color(0).stroke_width(1)))
        .map_err(err)?;

    // (c) spectrum on the mesh-order axis
    let sp = tr.spectrum(Window::Hann);
    let orders = sp.mesh_orders(tr.mesh_frequency_hz);
    let max_order = 8.0;
    let spec: Vec<(f64, f64)> = orders
        .iter()
        .zip(&sp.amplitude)
        .filter(|(o, _)| **o <= max_order)
        .map(|(o, a)| (*o, a * 1e6))
        .collect();
    let (_, a1) = range_of(spec.iter().map(|p| p.1));
    let mut c = frame(
        &areas[2],
        &Frame {
            caption: Some(("(c) amplitude spectrum", 16)),
            x_desc: "frequency / tooth mesh frequency (mesh order)",
            y_desc: "amplitude (µm)",
            ..Frame::default()
        },
        0.0..max_order,
        0.0..a1,
    )?;
    c.draw_series(
        spec.iter()
            .map(|&(o, a)| PathElement::new(vec![(o, 0.0), (o, a)], color(1).stroke_width(1))),
    )
    .map_err(err)?;
    Ok(())
}

/// The colour bar of the waterfall maps: 0 to -80 dB re peak, viridis.
fn db_colour_bar<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>) -> anyhow::Result<()> {
    let mut bar = colour_bar(area, "dB re peak", 45, -80.0..0.0)?;
    bar.draw_series((0..80).map(|i| {
        let v = -80.0 + i as f64;
        Rectangle::new(
            [(0.0, v), (1.0, v + 1.0)],
            ViridisRGB::get_color_normalized(v, -80.0, 0.0).filled(),
        )
    }))
    .map_err(err)?;
    Ok(())
}

/// A run-up's (or coast-down's) order map: the amplitude of each order (evenly spaced from 0
/// to `max_order`, one row each) per block of the track against the block's mean speed, in dB
/// below the map's peak, with the mesh orders as faint lines; NaN amplitudes (orders not
/// resolved) are grey.
pub fn runup_waterfall<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    track: &gearphase::scenario::runup::OrderTrack,
    max_order: f64,
) -> anyhow::Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (FONT, 20)).map_err(err)?;
    let (map_area, bar_area) = root.split_horizontally(root.dim_in_pixel().0 - 110);
    let rpm = &track.rpm;
    let n = rpm.len();
    // Each block spans half-way to its neighbours (speeds rise in a run-up, fall in a
    // coast-down).
    let edge = |k: usize| -> f64 {
        if k == 0 {
            rpm[0] - (rpm[1] - rpm[0]) / 2.0
        } else if k == n {
            rpm[n - 1] + (rpm[n - 1] - rpm[n - 2]) / 2.0
        } else {
            (rpm[k - 1] + rpm[k]) / 2.0
        }
    };
    let (lo, hi) = (edge(0).min(edge(n)), edge(0).max(edge(n)));
    let peak = track
        .amplitude
        .iter()
        .flatten()
        .copied()
        .filter(|a| a.is_finite())
        .fold(0.0, f64::max)
        .max(1e-30);
    let floor = peak * 1e-4;
    let mut chart = frame(
        &map_area,
        &Frame {
            margin: 10,
            x_area: 40,
            x_desc: "input speed (rpm)",
            y_desc: "mesh order (f / f_m)",
            text: 13,
            whole_x: true,
            grid: Grid::None,
            ..Frame::default()
        },
        lo..hi,
        0.0..max_order,
    )?;
    let db = |a: f64| (a.max(floor) / peak).log10() * 20.0;
    let rows = track.orders.len().max(1);
    let dh = max_order / rows as f64;
    chart
        .draw_series((0..n).flat_map(|k| {
            let (x0, x1) = (edge(k), edge(k + 1));
            track.amplitude[k].iter().enumerate().map(move |(i, a)| {
                // An order the track could not resolve (NaN) is grey.
                let col = if a.is_nan() {
                    RGBColor(215, 215, 215)
                } else {
                    ViridisRGB::get_color_normalized(db(*a), -80.0, 0.0)
                };
                Rectangle::new(
                    [(x0, i as f64 * dh), (x1, (i + 1) as f64 * dh)],
                    col.filled(),
                )
            })
        }))
        .map_err(err)?;
    for q in 1..max_order.ceil() as usize {
        chart
            .draw_series(LineSeries::new(
                vec![(lo, q as f64), (hi, q as f64)],
                WHITE.mix(0.35),
            ))
            .map_err(err)?;
    }
    db_colour_bar(&bar_area)
}

/// DTE spectrum vs speed of the up sweep: log amplitude colour map, mesh orders on the y
/// axis, and the natural frequency line f = f_n (order f_n / f_m) dashed.
pub fn waterfall_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    c: &CurveResult,
    natural_frequency_hz: f64,
    teeth: f64,
) -> anyhow::Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (FONT, 20)).map_err(err)?;
    let (map_area, bar_area) = root.split_horizontally(root.dim_in_pixel().0 - 110);
    let axis = WATERFALL_AXIS;
    let up: Vec<(f64, &Vec<f64>)> = c
        .points
        .iter()
        .zip(&c.spectra)
        .filter(|(p, _)| p.direction == Direction::Up)
        .map(|(p, s)| (p.rpm, s))
        .collect();
    if up.len() < 2 {
        return Err(anyhow!("curve {} has no spectra to map", c.spec.id));
    }
    let step = up[1].0 - up[0].0;
    let (x0, x1) = (up[0].0 - step / 2.0, up[up.len() - 1].0 + step / 2.0);
    let peak = up
        .iter()
        .flat_map(|(_, s)| s.iter())
        .copied()
        .fold(0.0, f64::max)
        .max(1e-30);
    let floor = peak * 1e-4; // 80 dB below the peak
    let mut chart = frame(
        &map_area,
        &Frame {
            margin: 10,
            x_area: 40,
            x_desc: "input speed (rpm)",
            y_desc: "mesh order (f / f_m)",
            text: 13,
            whole_x: true,
            grid: Grid::None,
            ..Frame::default()
        },
        x0..x1,
        0.0..axis.max_order,
    )?;
    let db = |a: f64| (a.max(floor) / peak).log10() * 20.0; // -80..0
    let dh = axis.max_order / axis.bins as f64;
    chart
        .draw_series(up.iter().flat_map(|(rpm, s)| {
            s.iter().enumerate().map(move |(i, a)| {
                let col = ViridisRGB::get_color_normalized(db(*a), -80.0, 0.0);
                Rectangle::new(
                    [
                        (rpm - step / 2.0, i as f64 * dh),
                        (rpm + step / 2.0, (i + 1) as f64 * dh),
                    ],
                    col.filled(),
                )
            })
        }))
        .map_err(err)?;
    for n in 1..axis.max_order as usize {
        chart
            .draw_series(LineSeries::new(
                vec![(x0, n as f64), (x1, n as f64)],
                WHITE.mix(0.35),
            ))
            .map_err(err)?;
    }
    let line: Vec<(f64, f64)> = (0..=400)
        .map(|i| x0 + (x1 - x0) * i as f64 / 400.0)
        .map(|r| (r, natural_frequency_hz * 60.0 / (teeth * r)))
        .filter(|p| p.1 <= axis.max_order)
        .collect();
    chart
        .draw_series(DashedLineSeries::new(line, 8, 5, WHITE.stroke_width(2)))
        .map_err(err)?
        .label("f = f_n");
    // Colour bar.
    db_colour_bar(&bar_area)
}

/// Claim 11: level vs phase offset for each unequal pair, with the 1.5 + 1.5 and normal
/// levels as references.
pub fn offset_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    series: &[(String, Vec<(f64, f64)>)],
    references: &[(String, f64)],
) -> anyhow::Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (FONT, 20)).map_err(err)?;
    let (_, y1) = range_of(
        series
            .iter()
            .flat_map(|s| s.1.iter().map(|p| p.1 * 1e6))
            .chain(references.iter().map(|r| r.1 * 1e6)),
    );
    let mut chart = frame(
        &root,
        &Frame {
            margin: 12,
            x_area: 40,
            y_area: 70,
            x_desc: "phase offset of the second pair (fraction of the base pitch)",
            y_desc: "mean AC RMS DTE, up sweep (µm)",
            text: 13,
            ..Frame::default()
        },
        0.0..1.0,
        0.0..y1,
    )?;
    for (i, (name, pts)) in series.iter().enumerate() {
        let col = color(i);
        let pts: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1 * 1e6)).collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), col.stroke_width(2)))
            .map_err(err)?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], col.stroke_width(2)));
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, col.filled())))
            .map_err(err)?;
    }
    for (j, (name, v)) in references.iter().enumerate() {
        let col = color(series.len() + j);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(0.0, v * 1e6), (1.0, v * 1e6)],
                8,
                5,
                col.stroke_width(2),
            ))
            .map_err(err)?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], col.stroke_width(2)));
    }
    legend(&mut chart)?;
    Ok(())
}
