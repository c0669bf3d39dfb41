//! The gear-train work of `modes`, `campbell`, `sweep --train` and `trace --train`, with
//! their files and figures.

use plotters::prelude::*;
use std::io::Write;
use std::path::Path;

use crate::args::ModelArgs;
use crate::output::Output;
use crate::plot::{self, frame, Frame, Grid};
use gearphase::sweep::{Direction, SpeedGrid, POINT_COLUMNS};
use gearphase::train::campbell::{campbell, Campbell, CrossingKind};
use gearphase::train::sweep::{sweep_with, sweep_with_spectra, TrainPoint};
use gearphase::train::{TrainConfig, TrainSim};

/// The train of `--train FILE` (see [`ModelArgs::train_config`]), or the pair of the model
/// flags as a two-body train.
pub fn load(path: Option<&Path>, model: &ModelArgs) -> anyhow::Result<TrainConfig> {
    match path {
        Some(p) => model.train_config(p),
        None => Ok(TrainConfig::from_pair(&model.config()?)),
    }
}

/// `gearphase modes`: CSV or JSON on standard output.
pub fn modes(cfg: &TrainConfig, json: bool) -> anyhow::Result<()> {
    let modes = cfg.train.modes()?;
    let stdout = std::io::stdout();
    let mut o = stdout.lock();
    if json {
        serde_json::to_writer_pretty(
            &mut o,
            &serde_json::json!({ "train": cfg.train, "modes": modes }),
        )?;
        writeln!(o)?;
    } else {
        writeln!(o, "mode,frequency_hz,rigid,shape")?;
        for (i, m) in modes.iter().enumerate() {
            let shape: Vec<String> = m.shape.iter().map(|x| x.to_string()).collect();
            writeln!(
                o,
                "{},{},{},{}",
                i + 1,
                m.frequency_hz,
                m.rigid,
                shape.join(";")
            )?;
        }
    }
    Ok(())
}

/// `gearphase campbell`: the predicted resonances, and the diagram when asked.
pub fn campbell_command(
    cfg: &TrainConfig,
    max_rpm: f64,
    harmonics: u32,
    json: bool,
    out: Option<&Path>,
    plot_stem: Option<&Path>,
) -> anyhow::Result<()> {
    let c = campbell(cfg, max_rpm, harmonics)?;
    let mut sink = Output::create(out)?;
    let res = (|| -> anyhow::Result<()> {
        let w = sink.writer();
        if json {
            serde_json::to_writer_pretty(&mut *w, &c)?;
            writeln!(w)?;
        } else {
            writeln!(w, "rpm,kind,mesh,harmonic,mode,frequency_hz")?;
            for x in &c.crossings {
                writeln!(
                    w,
                    "{},{},{},{},{},{}",
                    x.rpm,
                    kind_name(x.kind),
                    csv_text(&x.mesh_name),
                    x.harmonic,
                    x.mode + 1,
                    x.frequency_hz
                )?;
            }
        }
        Ok(())
    })();
    sink.finish(res)?;
    if let Some(stem) = plot_stem {
        plot::init_fonts()?;
        crate::render!(stem, (1000, 620), |root| {
            root.fill(&WHITE).map_err(draw_err)?;
            campbell_panel(&root, &c, "Campbell diagram")
        })?;
    }
    Ok(())
}

fn kind_name(k: CrossingKind) -> &'static str {
    match k {
        CrossingKind::Primary => "primary",
        CrossingKind::Superharmonic => "superharmonic",
        CrossingKind::Parametric => "parametric",
    }
}

/// A CSV field: quoted when it holds a comma, a quote or a line break.
fn csv_text(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn draw_err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing failed: {e:?}")
}

/// The Campbell diagram on `area`: modes flat in speed, every mesh's harmonics as rays from the
/// origin, the predicted crossings as dots.
fn campbell_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    c: &Campbell,
    title: &str,
) -> anyhow::Result<()> {
    let top = c
        .modes
        .iter()
        .map(|m| m.frequency_hz)
        .fold(0.0_f64, f64::max)
        .max(1.0)
        * 1.15;
    let mut chart = frame(
        area,
        &Frame {
            caption: Some((title, 16)),
            x_desc: "input speed (rpm)",
            y_desc: "frequency (Hz)",
            whole_x: true,
            grid: Grid::Major,
            y_area: 70,
            ..Frame::default()
        },
        0.0..c.max_rpm,
        0.0..top,
    )?;
    for m in c.modes.iter().filter(|m| !m.rigid) {
        chart
            .draw_series(LineSeries::new(
                [(0.0, m.frequency_hz), (c.max_rpm, m.frequency_hz)],
                BLACK.mix(0.5).stroke_width(1),
            ))
            .map_err(draw_err)?;
    }
    const COLOURS: [RGBColor; 4] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
    ];
    for (g, &per_rpm) in c.mesh_hz_per_rpm.iter().enumerate() {
        let col = COLOURS[g % COLOURS.len()];
        let name = c
            .crossings
            .iter()
            .find(|x| x.mesh == g)
            .map_or_else(|| format!("mesh {}", g + 1), |x| x.mesh_name.clone());
        for h in 1..=c.harmonics {
            let f = f64::from(h) * per_rpm.abs();
            let end = (c.max_rpm).min(top / f.max(1e-300));
            let style = if h == 1 {
                col.stroke_width(2)
            } else {
                col.mix(0.6).stroke_width(1)
            };
            let s = chart
                .draw_series(LineSeries::new([(0.0, 0.0), (end, end * f)], style))
                .map_err(draw_err)?;
            if h == 1 {
                s.label(format!("{name}: f_m and harmonics"))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 22, y)], col.stroke_width(2))
                    });
            }
        }
        chart
            .draw_series(
                c.crossings
                    .iter()
                    .filter(|x| x.mesh == g && x.kind != CrossingKind::Parametric)
                    .map(|x| Circle::new((x.rpm, x.frequency_hz), 4, col.filled())),
            )
            .map_err(draw_err)?;
    }
    plot::legend(&mut chart)?;
    Ok(())
}

/// Options of `gearphase sweep --train`.
pub struct SweepOptions<'a> {
    pub grid: SpeedGrid,
    pub direction: Direction,
    pub json: bool,
    pub out: Option<&'a Path>,
    pub shafts: Option<&'a Path>,
    pub plot: Option<&'a Path>,
    pub quiet: bool,
}

/// `gearphase sweep --train`: one row per speed and mesh.
pub fn sweep_command(cfg: &TrainConfig, o: SweepOptions<'_>) -> anyhow::Result<()> {
    let mut sim = TrainSim::new(cfg)?;
    gearphase::train::sweep::check_step_for_speed(&sim, o.grid.max_rpm())?;
    let n = o.grid.schedule(o.direction).len() as f64;
    gearphase::train::sweep::check_study_work(
        &sim,
        n * (cfg.sweep.discard + cfg.sweep.average) as f64,
    )?;
    if let (Some(a), Some(b)) = (o.out, o.shafts) {
        if a == b {
            anyhow::bail!(gearphase::ConfigError::out_of_range(
                "--shafts",
                b.display(),
                "a file other than --out's"
            ));
        }
    }
    // Outputs are opened before the work, so that a bad path fails at once.
    let mut sink = Output::create(o.out)?;
    let shafts_sink = o
        .shafts
        .map(|p| Output::create_for("--shafts", Some(p)))
        .transpose()?;
    let pb = crate::progress(o.grid.schedule(o.direction).len() as u64, o.quiet);
    let mut points: Vec<TrainPoint> = Vec::new();
    let axis = o.plot.map(|_| gearphase::paper::WATERFALL_AXIS);
    let res = sweep_with_spectra(
        &mut sim,
        &o.grid,
        o.direction,
        axis,
        |p| -> anyhow::Result<()> {
            pb.set_message(format!("{} {:.0} rpm", p.direction.as_str(), p.rpm));
            points.push(p);
            pb.inc(1);
            Ok(())
        },
    );
    pb.finish_and_clear();
    if let Err(e) = res {
        sink.discard();
        if let Some(s) = shafts_sink {
            s.discard();
        }
        return Err(e);
    }
    let t = &cfg.train;
    let res = (|| -> anyhow::Result<()> {
        let w = sink.writer();
        if o.json {
            let doc = serde_json::json!({
                "train": t,
                "solver": cfg.solver,
                "sweep": cfg.sweep,
                "rpm": o.grid.rpm(),
                "direction": o.direction,
                "meshes": (0..t.mesh.len()).map(|g| t.mesh_name(g)).collect::<Vec<_>>(),
                "shafts": (0..t.shaft.len()).map(|s| t.shaft_name(s)).collect::<Vec<_>>(),
                "points": points,
            });
            serde_json::to_writer_pretty(&mut *w, &doc)?;
            writeln!(w)?;
        } else {
            let mut head = vec!["direction", "rpm", "mesh"];
            head.extend(&POINT_COLUMNS[2..]);
            writeln!(w, "{}", head.join(","))?;
            for p in &points {
                for (g, m) in p.meshes.iter().enumerate() {
                    let v = serde_json::to_value(m)?;
                    let mut row = vec![
                        p.direction.as_str().to_string(),
                        p.rpm.to_string(),
                        csv_text(&t.mesh_name(g)),
                    ];
                    for col in &POINT_COLUMNS[2..] {
                        row.push(match &v[*col] {
                            serde_json::Value::Null => String::new(),
                            x => x.to_string(),
                        });
                    }
                    writeln!(w, "{}", row.join(","))?;
                }
            }
        }
        Ok(())
    })();
    sink.finish(res)?;
    if let Some(mut sink) = shafts_sink {
        let res = (|| -> anyhow::Result<()> {
            let w = sink.writer();
            writeln!(w, "direction,rpm,shaft,mean_n_m,rms_ac_n_m,max_abs_n_m")?;
            for p in &points {
                for (s, r) in p.shafts.iter().enumerate() {
                    writeln!(
                        w,
                        "{},{},{},{},{},{}",
                        p.direction.as_str(),
                        p.rpm,
                        csv_text(&t.shaft_name(s)),
                        r.mean_n_m,
                        r.rms_ac_n_m,
                        r.max_abs_n_m
                    )?;
                }
            }
            Ok(())
        })();
        sink.finish(res)?;
    }
    if let Some(stem) = o.plot {
        let c = campbell(cfg, o.grid.max_rpm(), 2)?;
        plot::init_fonts()?;
        let h = 380 + 260 * t.mesh.len().max(1) as u32;
        crate::render!(stem, (1100, h), |root| sweep_figure(
            &root, cfg, &c, &points
        ))?;
        // Fig. 6's panels with every mesh a curve, and a waterfall map per mesh.
        let curves: Vec<gearphase::paper::CurveResult> = (0..t.mesh.len())
            .map(|g| mesh_curve(cfg, &o, &points, g))
            .collect();
        let refs: Vec<&gearphase::paper::CurveResult> = curves.iter().collect();
        let panels = plot::sweep_panels(true);
        let metrics = with_suffix(stem, "-metrics");
        crate::render!(&metrics, (1100, 250 * panels.len() as u32 + 60), |root| {
            plot::sweep_figure(
                &root,
                "Every mesh of the train, up solid, down dashed",
                &refs,
                &panels,
            )
        })?;
        let modes = t.modes()?;
        let ratios = t.ratios()?;
        let ups = points
            .iter()
            .filter(|p| p.direction == Direction::Up)
            .count();
        for (g, curve) in curves.iter().enumerate().filter(|_| ups >= 2) {
            let m = &t.mesh[g];
            let (a, b) = (
                t.body_index(&m.driver).unwrap_or(0),
                t.body_index(&m.driven).unwrap_or(0),
            );
            // The mode that deflects this mesh most, for the map's natural-frequency line.
            let deflection = |md: &gearphase::train::Mode| {
                (m.gear.base_radius_pinion_m * md.shape[a]
                    - m.gear.base_radius_gear_m * md.shape[b])
                    .abs()
            };
            let f_n = modes
                .iter()
                .filter(|md| !md.rigid)
                .max_by(|x, y| deflection(x).total_cmp(&deflection(y)))
                .map_or(0.0, |md| md.frequency_hz);
            let teeth = f64::from(m.gear.teeth_pinion) * ratios[a];
            let map = with_suffix(stem, &format!("-waterfall-mesh-{}", g + 1));
            let title = format!("{}: DTE spectrum vs speed (up sweep)", t.mesh_name(g));
            crate::render!(&map, (1200, 600), |root| plot::waterfall_figure(
                &root, &title, curve, f_n, teeth
            ))?;
        }
    }
    Ok(())
}

/// `STEM` with `suffix` added to its file name.
fn with_suffix(stem: &Path, suffix: &str) -> std::path::PathBuf {
    let mut name = stem.file_name().unwrap_or_default().to_os_string();
    name.push(suffix);
    stem.with_file_name(name)
}

/// Mesh `g`'s points of a train sweep as a study curve (for the paper's figures).
fn mesh_curve(
    cfg: &TrainConfig,
    o: &SweepOptions<'_>,
    points: &[TrainPoint],
    g: usize,
) -> gearphase::paper::CurveResult {
    gearphase::paper::CurveResult {
        spec: gearphase::paper::CurveSpec {
            id: format!("mesh-{}", g + 1),
            label: cfg.train.mesh_name(g),
            config: cfg.train.mesh[g].stage(),
            grid: o.grid.clone(),
            direction: o.direction,
            spectra: Some(gearphase::paper::WATERFALL_AXIS),
        },
        points: points.iter().map(|p| p.meshes[g].clone()).collect(),
        spectra: points
            .iter()
            .map(|p| p.spectra.get(g).cloned().unwrap_or_default())
            .collect(),
        error: None,
    }
}

/// The Campbell diagram over the sweep's speeds, then every mesh's AC RMS DTE (up solid, down
/// dashed) with its predicted primary and superharmonic crossings marked.
fn sweep_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    cfg: &TrainConfig,
    c: &Campbell,
    points: &[TrainPoint],
) -> anyhow::Result<()> {
    root.fill(&WHITE).map_err(draw_err)?;
    let t = &cfg.train;
    let (top, rest) = root.split_vertically(380);
    campbell_panel(
        &top,
        c,
        "(a) Campbell diagram: modes at mean mesh stiffness, mesh harmonics",
    )?;
    let areas = rest.split_evenly((t.mesh.len().max(1), 1));
    let x1 = points
        .iter()
        .map(|p| p.rpm)
        .fold(0.0_f64, f64::max)
        .max(1.0);
    let x0 = points.iter().map(|p| p.rpm).fold(x1, f64::min);
    for (g, area) in areas.iter().enumerate().take(t.mesh.len()) {
        let v = |p: &TrainPoint| p.meshes[g].dte_rms_ac_m * 1e6;
        let y1 = points.iter().map(v).fold(0.0_f64, f64::max).max(1e-9) * 1.1;
        let caption = format!(
            "({}) {}: AC RMS DTE (up solid, down dashed; dots: predicted resonances)",
            (b'b' + g as u8) as char,
            t.mesh_name(g)
        );
        let mut chart = frame(
            area,
            &Frame {
                caption: Some((&caption, 15)),
                x_desc: "input speed (rpm)",
                y_desc: "AC RMS DTE (µm)",
                whole_x: true,
                grid: Grid::Major,
                y_area: 70,
                ..Frame::default()
            },
            x0..x1,
            0.0..y1,
        )?;
        let col = RGBColor(31, 119, 180);
        let branch = |d: Direction| -> Vec<(f64, f64)> {
            let mut b: Vec<(f64, f64)> = points
                .iter()
                .filter(|p| p.direction == d)
                .map(|p| (p.rpm, v(p)))
                .collect();
            b.sort_by(|a, b| a.0.total_cmp(&b.0));
            b
        };
        chart
            .draw_series(LineSeries::new(branch(Direction::Up), col.stroke_width(2)))
            .map_err(draw_err)?;
        let down = branch(Direction::Down);
        if !down.is_empty() {
            chart
                .draw_series(DashedLineSeries::new(down, 6, 4, col.stroke_width(1)))
                .map_err(draw_err)?;
        }
        for x in c
            .crossings
            .iter()
            .filter(|x| x.kind != CrossingKind::Parametric && x.rpm >= x0 && x.rpm <= x1)
        {
            let red = if x.mesh == g {
                RGBColor(214, 39, 40)
            } else {
                RGBColor(150, 150, 150)
            };
            chart
                .draw_series(LineSeries::new(
                    [(x.rpm, 0.0), (x.rpm, y1)],
                    red.mix(0.5).stroke_width(1),
                ))
                .map_err(draw_err)?;
        }
    }
    Ok(())
}

/// Most samples one trace records (a bound on the file written).
pub const MAX_TRACE_SAMPLES: u64 = 10_000_000;

/// `gearphase trace --train`: one row per step after the transient.
pub fn trace_command(
    cfg: &TrainConfig,
    rpm: f64,
    approach: Option<&SpeedGrid>,
    samples: u64,
    out: Option<&Path>,
    quiet: bool,
) -> anyhow::Result<()> {
    if !(1..=MAX_TRACE_SAMPLES).contains(&samples) {
        anyhow::bail!(gearphase::ConfigError::out_of_range(
            "--samples",
            samples,
            format!("1..={MAX_TRACE_SAMPLES}")
        ));
    }
    let mut sim = TrainSim::new(cfg)?;
    gearphase::train::sweep::check_step_for_speed(&sim, rpm)?;
    // The output is opened before the work, so that a bad path fails at once.
    let mut sink = Output::create(out)?;
    let approach_points = approach.map_or(0, |g| g.rpm().iter().filter(|&&r| r < rpm).count());
    gearphase::train::sweep::check_study_work(
        &sim,
        (approach_points as f64) * (cfg.sweep.discard + cfg.sweep.average) as f64
            + cfg.sweep.discard as f64
            + samples as f64,
    )?;
    if let Some(g) = approach {
        let below: Vec<f64> = g.rpm().iter().copied().filter(|&r| r < rpm).collect();
        if !below.is_empty() {
            let pb = crate::progress(below.len() as u64, quiet);
            let lower = SpeedGrid::from_points(below)?;
            sweep_with(&mut sim, &lower, Direction::Up, |_| -> anyhow::Result<()> {
                pb.inc(1);
                Ok(())
            })?;
            pb.finish_and_clear();
        }
    }
    sim.set_speed_rad_s(gearphase::params::rpm_to_rad_s(rpm))?;
    sim.advance_steps_in_calls(cfg.sweep.discard)?;
    let t = &cfg.train;
    let (nm, ns, nb) = (t.mesh.len(), t.shaft.len(), t.body.len());
    let res = (|| -> anyhow::Result<()> {
        let w = sink.writer();
        let mut head = vec!["t_s".to_string()];
        for g in 1..=nm {
            for c in [
                "dte_m",
                "force_n",
                "stiffness_n_m",
                "contact_state",
                "phase",
            ] {
                head.push(format!("mesh[{g}].{c}"));
            }
        }
        head.extend((1..=ns).map(|s| format!("shaft[{s}].torque_n_m")));
        head.extend((1..=nb).map(|b| format!("body[{b}].speed_rad_s")));
        writeln!(w, "{}", head.join(","))?;
        let mut row = String::new();
        for _ in 0..samples {
            sim.step()?;
            row.clear();
            row.push_str(&sim.state().time_s.to_string());
            for g in 0..nm {
                let o = sim.mesh(g);
                row.push_str(&format!(
                    ",{},{},{},{},{}",
                    o.dte_m,
                    o.force_n,
                    o.stiffness_n_m,
                    o.contact.code(),
                    o.phase
                ));
            }
            for s in 0..ns {
                row.push_str(&format!(",{}", sim.shaft_torque_n_m(s)));
            }
            for b in 0..nb {
                row.push_str(&format!(",{}", sim.body_speed_rad_s(b)));
            }
            writeln!(w, "{row}")?;
        }
        Ok(())
    })();
    sink.finish(res)
}
