//! `gearphase sweep`: the pair's or a train's up-and-down speed sweep.

use std::path::PathBuf;

use super::{DirectionFlag, Format};
use crate::args;
use crate::output::Output;
use gearphase::sweep::{sweep_with, Direction, POINT_COLUMNS};
use gearphase::Simulation;

/// Sweep the input speed up and/or down, carrying the state from speed to speed, and write
/// RDTE, ODTE and the other metrics per speed: of the pair, or of every mesh of a gear train
/// (--train).
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Columns (SI units): direction,rpm,rdte_m,odte_m,odte_rate_m_s,dte_rms_ac_m,dte_p2p_m,dte_min_m,
dte_max_m,dte_mean_m,mean_stiffness_n_m,contact_mean_stiffness_n_m,separated_fraction,
back_side_fraction,dominant_order. RDTE and ODTE are Eq. 7; DTE carries the backlash offset b,
so the vibration is in dte_rms_ac_m and dte_p2p_m; dominant_order is the strongest spectral
line over the mesh frequency.

With --train FILE (a gear train, see `gearphase modes --help`): the long form, one row per
speed and mesh, direction,rpm,mesh, then the metrics above for that mesh (its dominant_order in
its own mesh orders). --shafts writes direction,rpm,shaft,mean_n_m,rms_ac_n_m,max_abs_n_m.
--plot STEM draws STEM.png (the Campbell diagram over the swept speeds above every mesh's AC
RMS DTE, predicted resonances marked), STEM-metrics.png (Fig. 6's four panels, every mesh a
curve) and STEM-waterfall-mesh-N.png (each mesh's DTE spectrum over speed, drawn when the
sweep goes up through two speeds or more), each also as SVG.
The train file is the model: of the model flags only --solver, --dt, --discard and --average
apply.

Examples: gearphase sweep --gear phasing --rpm 500:6500:50 --direction both --out phasing.csv
          gearphase sweep --train examples/trains/two-stage.toml --rpm 500:6000:50 \\
                          --out two-stage.csv --shafts shafts.csv --plot two-stage")]
pub struct Args {
    #[command(flatten)]
    rpm: args::GridArg,
    /// Visiting order: up, down, or up then down (exposes jumps).
    #[arg(long, value_enum, default_value = "both")]
    direction: DirectionFlag,
    /// Output format.
    #[arg(long, value_enum, default_value = "csv")]
    format: Format,
    /// Output file (written atomically); standard output if absent.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Gear train file (TOML): sweep it, every mesh, instead of the pair.
    #[arg(long, value_name = "FILE")]
    train: Option<PathBuf>,
    /// With --train: also write the shaft torques (CSV) to this file.
    #[arg(long, value_name = "FILE", requires = "train")]
    shafts: Option<PathBuf>,
    /// With --train: also draw the figures to STEM.png and STEM.svg (and the metrics and
    /// waterfall maps beside them).
    #[arg(long, value_name = "STEM", requires = "train")]
    plot: Option<PathBuf>,
    #[command(flatten)]
    study: args::StudyArgs,
}

/// Runs the command.
pub fn run(a: Args) -> anyhow::Result<()> {
    let grid = a.rpm.grid()?;
    let direction: Direction = a.direction.into();
    let quiet = a.study.common.quiet;
    if let Some(path) = &a.train {
        let cfg = a.study.model.train_config(path)?;
        return crate::trains::sweep_command(
            &cfg,
            crate::trains::SweepOptions {
                grid,
                direction,
                json: a.format == Format::Json,
                out: a.out.as_deref(),
                shafts: a.shafts.as_deref(),
                plot: a.plot.as_deref(),
                quiet,
            },
        );
    }
    let cfg = a.study.model.config()?;
    gearphase::sweep::check_step_for_speed(&cfg, grid.max_rpm())?;
    let total = grid.schedule(direction).len() as u64;
    let run_s = total as f64 * (cfg.sweep.discard + cfg.sweep.average) as f64 * cfg.solver.step_s;
    gearphase::teeth::check_onset(&cfg, run_s)?;
    let pb = crate::progress(total, quiet);
    let mut sim = Simulation::new(&cfg)?;
    let mut sink = Output::create(a.out.as_deref())?;
    match a.format {
        Format::Csv => {
            let mut w = csv::WriterBuilder::new()
                .has_headers(false)
                .from_writer(sink.writer());
            w.write_record(POINT_COLUMNS)?;
            let res = sweep_with(&mut sim, &grid, direction, |p| -> anyhow::Result<()> {
                pb.set_message(format!("{} {:.0} rpm", p.direction.as_str(), p.rpm));
                w.serialize(&p)?;
                w.flush()?;
                pb.inc(1);
                Ok(())
            });
            drop(w);
            pb.finish_and_clear();
            sink.finish(res)?;
        }
        Format::Json => {
            let mut points = Vec::new();
            let res = sweep_with(&mut sim, &grid, direction, |p| -> anyhow::Result<()> {
                pb.set_message(format!("{} {:.0} rpm", p.direction.as_str(), p.rpm));
                points.push(p);
                pb.inc(1);
                Ok(())
            });
            pb.finish_and_clear();
            let res = res.and_then(|()| {
                let doc = serde_json::json!({
                    "config": cfg,
                    "derived": cfg.derived(),
                    "rpm": grid.rpm(),
                    "direction": direction,
                    "points": points,
                });
                serde_json::to_writer_pretty(sink.writer(), &doc)?;
                writeln!(sink.writer())?;
                Ok(())
            });
            sink.finish(res)?;
        }
    }
    Ok(())
}
