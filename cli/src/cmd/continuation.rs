//! `gearphase continue`: periodic orbits followed in speed (the work is in `crate::branch`).

use std::path::PathBuf;

use crate::args;
use crate::branch;

/// Follow the periodic orbits in speed (shooting on the mesh period with the exact solver,
/// pseudo-arclength continuation around folds), with their Floquet stability, the fold
/// speeds where sweeps jump, and the period-two branches born at period doublings.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Branch columns: rpm,dte_p2p_m,dte_rms_m,stable,period,branch,spectral_radius (period in mesh
cycles; stable 1 when every Floquet multiplier is inside the unit circle; branch 0 is the
period-one branch, then one per period doubling switched to).
Folds columns: rpm,kind,period,dte_p2p_m (kind: fold, period_doubling, neimark_sacker).

Example: gearphase continue --rpm 500:6500 --out branch.csv --folds folds.csv \\
                            --plot branch.png --sweep 500:6500:50")]
pub struct Args {
    #[command(flatten)]
    rpm: args::RangeArg,
    /// Branch output (CSV); standard output if absent.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Bifurcations output (CSV).
    #[arg(long, value_name = "FILE")]
    folds: Option<PathBuf>,
    /// Plot (PNG and SVG beside it): amplitude vs speed, stable solid, unstable dashed,
    /// bifurcations marked.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    /// Overlay up and down sweeps on this grid (FROM:TO:STEP rpm) on the plot.
    #[arg(long, value_name = "FROM:TO:STEP")]
    sweep: Option<String>,
    /// Do not switch to period-two branches at period doublings.
    #[arg(long)]
    no_switch: bool,
    #[command(flatten)]
    study: args::StudyArgs,
}

/// Runs the command.
pub fn run(a: Args) -> anyhow::Result<()> {
    let cfg = a.study.model.config()?;
    let range = a.rpm.range()?;
    let grid = a
        .sweep
        .as_deref()
        .map(|s| args::parse_grid(s, "--sweep"))
        .transpose()?;
    let c = branch::run_continue(&cfg, range, !a.no_switch)?;
    branch::write_branch_csv(&c, a.out.as_deref())?;
    if let Some(f) = &a.folds {
        branch::write_folds_csv(&c, f)?;
    }
    if let Some(p) = &a.plot {
        let sweeps = match &grid {
            Some(g) => branch::overlay_sweeps(&cfg, g)?,
            None => Vec::new(),
        };
        branch::plot_branch(
            &branch::stem_of(p),
            &c,
            &sweeps,
            "Periodic orbits (shooting + continuation) and sweeps",
        )?;
    }
    if !a.study.common.quiet {
        eprintln!("gearphase: {}", branch::summary(&c));
    }
    Ok(())
}
