//! `gearphase design`: the two-sub-pair design map.

use std::time::Instant;

use crate::args;
use crate::branch;
use gearphase::ConfigError;

/// Design map for a gear of two half-width sub-pairs: the worst stable response over a
/// speed range (period-one branch by continuation) as a function of the phase offset of the
/// second sub-pair and the split CR1 + CR2 = CR_SUM.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Columns: phase_offset,cr1,cr2,peak_rms_m,peak_p2p_m,folds (folds: turning points of the branch;
each pair bounds a multiple-solution region with jumps).

Example: gearphase design --cr-sum 3.0 --cr1 1.0:1.5:0.05 --offset 0:0.95:0.05 \\
                          --out design.csv --plot design.png")]
pub struct Args {
    /// CR1 + CR2.
    #[arg(long, default_value_t = 3.0)]
    cr_sum: f64,
    /// Contact ratios of sub-pair 1, FROM:TO:STEP (CR2 = CR_SUM - CR1; both must be in [1, 2]).
    #[arg(long, default_value = "1.0:1.5:0.05", value_name = "FROM:TO:STEP")]
    cr1: String,
    /// Phase offsets of sub-pair 2, FROM:TO:STEP base pitches.
    #[arg(long, default_value = "0:0.95:0.05", value_name = "FROM:TO:STEP")]
    offset: String,
    #[command(flatten)]
    rpm: args::RangeArg,
    #[command(flatten)]
    outputs: args::MapOutputs,
    #[command(flatten)]
    study: args::StudyArgs,
}

/// Runs the command.
pub fn run(a: Args) -> anyhow::Result<()> {
    let cfg = a.study.model.config()?;
    let cr_sum = a.cr_sum;
    if !(2.0..=4.0).contains(&cr_sum) {
        return Err(ConfigError::out_of_range("--cr-sum", cr_sum, "[2, 4]").into());
    }
    let cr1s = branch::parse_axis(&a.cr1, "--cr1", 1.0, 2.0)?;
    let offsets = branch::parse_axis(&a.offset, "--offset", -1.0, 2.0)?;
    let range = a.rpm.range()?;
    if cr1s.len() * offsets.len() > 10_000 {
        return Err(ConfigError::out_of_range(
            "--cr1 x --offset",
            cr1s.len() * offsets.len(),
            "at most 10000 cells",
        )
        .into());
    }
    let t0 = Instant::now();
    let cells = branch::run_design(&cfg, &offsets, &cr1s, cr_sum, range)?;
    branch::write_design_csv(&cells, a.outputs.out.as_deref())?;
    if let Some(p) = &a.outputs.plot {
        let title = format!(
            "Two half-width sub-pairs, CR1 + CR2 = {cr_sum}: worst stable AC RMS DTE over {}..{} rpm",
            range.0, range.1
        );
        branch::plot_design(&branch::stem_of(p), &cells, &offsets, &cr1s, &title)?;
    }
    if let Some(best) = cells
        .iter()
        .filter(|_| !a.study.common.quiet)
        .filter(|c| c.peak_rms_m.is_finite())
        .min_by(|x, y| x.peak_rms_m.total_cmp(&y.peak_rms_m))
    {
        eprintln!(
            "gearphase: {} cells in {:.1} s; best: CR {} + {} at offset {}, peak AC RMS {:.3} µm",
            cells.len(),
            t0.elapsed().as_secs_f64(),
            best.cr1,
            best.cr2,
            best.offset,
            best.peak_rms_m * 1e6
        );
    }
    Ok(())
}
