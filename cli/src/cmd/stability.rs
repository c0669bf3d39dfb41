//! `gearphase stability`: the linear parametric stability chart.

use crate::args;
use crate::branch;
use gearphase::periodic::ChartAxis;
use gearphase::ConfigError;

/// The linear parametric stability chart (no contact loss): the largest Floquet multiplier
/// of the piecewise-constant k(t) over speed and contact ratio (or damping ratio). The
/// instability tongues sit near f_m = 2 f_n / r; the phasing gear removes the odd ones.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Columns: rpm,contact_ratio|damping_ratio,spectral_radius,unstable.

Example: gearphase stability --rpm 1000:10000:20 --cr-axis 1.0:2.0:0.01 --out chart.csv \\
                           --plot chart.png")]
#[command(mut_arg("grid", |a| a.default_value("1000:10000:20")))]
pub struct Args {
    #[command(flatten)]
    rpm: args::GridArg,
    /// Contact ratios, FROM:TO:STEP (the default axis, 1.0:2.0:0.02).
    #[arg(long, value_name = "FROM:TO:STEP", conflicts_with = "zeta_axis")]
    cr_axis: Option<String>,
    /// Damping ratios instead of contact ratios, FROM:TO:STEP.
    #[arg(long, value_name = "FROM:TO:STEP")]
    zeta_axis: Option<String>,
    #[command(flatten)]
    outputs: args::MapOutputs,
    #[command(flatten)]
    study: args::StudyArgs,
}

/// Runs the command.
pub fn run(a: Args) -> anyhow::Result<()> {
    let cfg = a.study.model.config()?;
    let rpms = a.rpm.grid()?.rpm().to_vec();
    if rpms[0] < 1.0 {
        return Err(ConfigError::out_of_range("--rpm", rpms[0], "speeds of at least 1 rpm").into());
    }
    let (axis, values) = match (&a.cr_axis, &a.zeta_axis) {
        (_, Some(z)) => (
            ChartAxis::DampingRatio,
            branch::parse_axis(z, "--zeta-axis", 0.0, 2.0)?,
        ),
        (Some(c), None) => (
            ChartAxis::ContactRatio,
            branch::parse_axis(c, "--cr-axis", 1.0, 2.0)?,
        ),
        (None, None) => (
            ChartAxis::ContactRatio,
            branch::parse_axis("1.0:2.0:0.02", "--cr-axis", 1.0, 2.0)?,
        ),
    };
    if rpms.len() * values.len() > 4_000_000 {
        return Err(ConfigError::out_of_range(
            "--rpm x --cr",
            rpms.len() * values.len(),
            "at most 4e6 cells",
        )
        .into());
    }
    let cells = branch::run_stability(&cfg, axis, &rpms, &values)?;
    branch::write_chart_csv(&cells, axis, a.outputs.out.as_deref())?;
    if let Some(p) = &a.outputs.plot {
        branch::plot_chart(
            &branch::stem_of(p),
            &cells,
            &rpms,
            &values,
            axis,
            "Linear parametric stability: unstable where coloured (log of the largest Floquet \
             multiplier)",
        )?;
    }
    let unstable = cells.iter().filter(|c| c.spectral_radius > 1.0).count();
    if !a.study.common.quiet {
        eprintln!("gearphase: {} cells, {unstable} unstable", cells.len());
    }
    Ok(())
}
