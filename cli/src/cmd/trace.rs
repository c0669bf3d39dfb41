//! `gearphase trace`: the pair's or a train's time series at one speed.

use std::io::IsTerminal;
use std::path::PathBuf;

use super::{ApproachFlag, Format};
use crate::args;
use crate::output::Output;
use gearphase::spectrum::Window;
use gearphase::sweep::SpeedGrid;
use gearphase::trace::{trace, Approach, TRACE_COLUMNS};
use gearphase::ConfigError;
use plotters::prelude::IntoDrawingArea;

/// Record the DTE time series at one speed (phase plane x, x'), with its amplitude spectrum
/// on a mesh-order axis; or, with --train, every mesh's, shaft's and body's time series of a
/// gear train.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Trace columns: t_s,dte_m,dte_velocity_m_s,mesh_force_n,mesh_stiffness_n_m,contact_state,
mesh_phase (contact_state 1 drive side, 0 separated, -1 back side; mesh_phase in cycles).
Spectrum columns: frequency_hz,mesh_order,amplitude_m.

With --train FILE (CSV only): t_s, then per mesh i (from 1, in the file's order)
mesh[i].dte_m, mesh[i].force_n, mesh[i].stiffness_n_m, mesh[i].contact_state (1 drive side, 0
separated, -1 back side), mesh[i].phase (cycles); per shaft shaft[i].torque_n_m; per body
body[i].speed_rad_s. The run starts in static equilibrium at the speed (or sweeps up to it with
--approach up over --grid), discards the file's sweep.discard steps, then records --samples
steps. Of the model flags only --solver, --dt, --discard and --average apply.

Examples (Fig. 11): gearphase trace --gear phasing --cr 1.25 --rpm 1565 --approach up \\
                    --out fig11.csv --spectrum fig11-spectrum.csv
          gearphase trace --train examples/trains/two-stage.toml --rpm 6000 \\
                          --samples 2000 --out trace.csv")]
pub struct Args {
    /// Speed, rpm.
    #[arg(long, allow_hyphen_values = true, value_name = "RPM")]
    rpm: f64,
    /// How the speed is reached: directly, or by sweeping up or down the --grid first (a train:
    /// direct or up).
    #[arg(long, value_enum, default_value = "direct")]
    approach: ApproachFlag,
    /// Grid swept by --approach up|down, FROM:TO:STEP rpm.
    #[arg(
        long,
        allow_hyphen_values = true,
        default_value = "500:6500:50",
        value_name = "FROM:TO:STEP"
    )]
    grid: String,
    /// Samples to record after the discarded transient: the pair 2..=1e8, a train 1..=1e7
    /// (default: --average, or the train file's sweep.average).
    #[arg(long, allow_hyphen_values = true)]
    samples: Option<u64>,
    /// Output format of the trace (a train's: csv).
    #[arg(long, value_enum, default_value = "csv")]
    format: Format,
    /// Trace output file; standard output if absent.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Also write the amplitude spectrum (CSV) to this file (the pair's).
    #[arg(long, value_name = "FILE", conflicts_with = "train")]
    spectrum: Option<PathBuf>,
    /// Also draw the trace (FILE.png and FILE.svg): the DTE over the last mesh cycles and its
    /// spectrum in dB, and, when the teeth differ (a [fault], pitch errors or runout), the
    /// same pair with healthy, error-free teeth beside it (the pair's).
    #[arg(long, value_name = "FILE.png", conflicts_with = "train")]
    plot: Option<PathBuf>,
    /// Gear train file (TOML): trace it instead of the pair.
    #[arg(long, value_name = "FILE")]
    train: Option<PathBuf>,
    #[command(flatten)]
    study: args::StudyArgs,
}

/// Runs the command.
pub fn run(a: Args) -> anyhow::Result<()> {
    match &a.train {
        Some(path) => run_train(&a, path),
        None => run_pair(a),
    }
}

fn run_train(a: &Args, path: &std::path::Path) -> anyhow::Result<()> {
    let cfg = a.study.model.train_config(path)?;
    if a.format != Format::Csv {
        return Err(ConfigError::out_of_range("--format", "json", "csv for a train trace").into());
    }
    let point = SpeedGrid::from_points(vec![a.rpm])?;
    let grid = args::parse_grid(&a.grid, "--grid")?;
    let approach = match a.approach {
        ApproachFlag::Direct => None,
        ApproachFlag::Up => Some(grid),
        ApproachFlag::Down => {
            return Err(ConfigError::out_of_range(
                "--approach",
                "down",
                "direct or up for a train trace",
            )
            .into())
        }
    };
    crate::trains::trace_command(
        &cfg,
        point.rpm()[0],
        approach.as_ref(),
        a.samples.unwrap_or(cfg.sweep.average),
        a.out.as_deref(),
        a.study.common.quiet,
    )
}

fn run_pair(a: Args) -> anyhow::Result<()> {
    let cfg = a.study.model.config()?;
    let rpm = a.rpm;
    let g = args::parse_grid(&a.grid, "--grid")?;
    SpeedGrid::from_points(vec![rpm])?;
    let approach = match a.approach {
        ApproachFlag::Direct => Approach::Direct,
        ApproachFlag::Up => Approach::Up(g),
        ApproachFlag::Down => Approach::Down(g),
    };
    let n = a.samples.unwrap_or(cfg.sweep.average);
    if !(2..=100_000_000).contains(&n) {
        return Err(ConfigError::out_of_range("--samples", n, "2..=1e8").into());
    }
    let n = n as usize;
    if (a.spectrum.is_some() || a.plot.is_some()) && rpm <= 0.0 {
        return Err(ConfigError::out_of_range(
            "--rpm",
            rpm,
            "a speed > 0 with --spectrum or --plot (their mesh-order axis divides by the mesh frequency)",
        )
        .into());
    }
    // Outputs are opened before the work, so that a bad path fails at once.
    let mut sink = Output::create(a.out.as_deref())?;
    let spectrum_sink = a
        .spectrum
        .as_deref()
        .map(|p| Output::create(Some(p)))
        .transpose()?;
    if !a.study.common.quiet && std::io::stderr().is_terminal() {
        eprintln!("gearphase: tracing {rpm} rpm ...");
    }
    let tr = match trace(&cfg, rpm, &approach, n) {
        Ok(tr) => tr,
        Err(e) => {
            sink.discard();
            if let Some(s) = spectrum_sink {
                s.discard();
            }
            return Err(e.into());
        }
    };
    let res = (|| -> anyhow::Result<()> {
        match a.format {
            Format::Csv => {
                let mut w = csv::WriterBuilder::new()
                    .has_headers(false)
                    .from_writer(sink.writer());
                w.write_record(TRACE_COLUMNS)?;
                for s in &tr.samples {
                    w.serialize(s)?;
                }
                w.flush()?;
            }
            Format::Json => {
                // Serialized straight from the trace (no document tree in memory).
                #[derive(serde::Serialize)]
                struct Doc<'a> {
                    config: &'a gearphase::Config,
                    derived: gearphase::params::Derived,
                    trace: &'a gearphase::trace::Trace,
                }
                let doc = Doc {
                    config: &cfg,
                    derived: cfg.derived(),
                    trace: &tr,
                };
                serde_json::to_writer(sink.writer(), &doc)?;
                writeln!(sink.writer())?;
            }
        }
        Ok(())
    })();
    sink.finish(res)?;
    if let Some(p) = &a.plot {
        plot_traces(p, &cfg, &tr, rpm, &approach, n, a.study.common.quiet)?;
    }
    if let Some(mut sink) = spectrum_sink {
        let sp = tr.spectrum(Window::Hann);
        let orders = sp.mesh_orders(tr.mesh_frequency_hz);
        let res = (|| -> anyhow::Result<()> {
            let mut w = csv::Writer::from_writer(sink.writer());
            w.write_record(["frequency_hz", "mesh_order", "amplitude_m"])?;
            for ((f, o), a) in sp.frequency_hz.iter().zip(&orders).zip(&sp.amplitude) {
                w.write_record(&[f.to_string(), o.to_string(), a.to_string()])?;
            }
            w.flush()?;
            Ok(())
        })();
        sink.finish(res)?;
    }
    Ok(())
}

/// Draws `tr` (and, when `cfg`'s teeth differ, the same run with healthy teeth) to `path`'s
/// stem as PNG and SVG.
fn plot_traces(
    path: &std::path::Path,
    cfg: &gearphase::Config,
    tr: &gearphase::trace::Trace,
    rpm: f64,
    approach: &Approach,
    n: usize,
    quiet: bool,
) -> anyhow::Result<()> {
    let teeth = gearphase::teeth::Teeth::of(cfg);
    let period = teeth.period;
    let modified = !teeth.uniform();
    let mut rows: Vec<(String, gearphase::trace::Trace)> = Vec::new();
    if modified {
        let mut healthy = cfg.clone();
        healthy.teeth = Default::default();
        healthy.fault = Default::default();
        if !quiet && std::io::stderr().is_terminal() {
            eprintln!("gearphase: tracing {rpm} rpm with healthy teeth ...");
        }
        rows.push((
            "healthy, error-free teeth".into(),
            trace(&healthy, rpm, approach, n)?,
        ));
    }
    let label = if period > 1 {
        format!("as configured (the teeth repeat every {period} mesh cycles)")
    } else if modified {
        "as configured (modified teeth, every one alike)".to_string()
    } else {
        "identical teeth".to_string()
    };
    rows.push((label, tr.clone()));
    crate::plot::init_fonts()?;
    let stem = crate::branch::stem_of(path);
    let title = format!("DTE at {rpm} rpm");
    let cycles = (period as f64).clamp(12.0, 100.0);
    crate::render!(&stem, (1500, 440 * rows.len() as u32), |root| {
        crate::plot::teeth_figure(&root, &title, &rows, cycles)
    })?;
    if !quiet {
        eprintln!("gearphase: wrote {}", stem.with_extension("png").display());
    }
    Ok(())
}
