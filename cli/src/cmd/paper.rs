//! `gearphase paper`: the paper's study, figures and judged claims (the work is in
//! `crate::paper`).

use std::path::PathBuf;

use crate::args;

/// Regenerate the paper's whole numerical study (Figs. 6 to 17, waterfall maps, the
/// unequal-pair suggestion) and judge each of its eleven claims: figures as PNG and SVG,
/// their data as CSV and JSON, and report.md / report.html.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
The full run uses the paper's protocol (500..6500 rpm every 50 rpm, up then down, 1e5 samples
discarded and 2e4 averaged per speed, RK5 at 1e-5 s); independent curves run in parallel on all
cores. --quick previews the same study on a coarse grid in seconds. The exit status is 0 whether
or not the claims are reproduced (that is a finding); it is non-zero only when something could
not be computed or written.

Example: gearphase paper --out out/paper && xdg-open out/paper/report.html")]
pub struct Args {
    /// Output directory.
    #[arg(long, default_value = "out/paper", value_name = "DIR")]
    out: PathBuf,
    /// Coarse preview: 250-rpm grid, 1e4 discarded and 4e3 averaged samples.
    #[arg(long)]
    quick: bool,
    #[command(flatten)]
    common: args::CommonArgs,
    /// Integrator for every curve: the paper's RK5, or the exact event-driven solver.
    #[arg(long, value_enum, default_value = "rk5")]
    solver: args::SolverFlag,
}

/// Runs the command.
pub fn run(a: Args) -> anyhow::Result<()> {
    let quiet = a.common.quiet;
    crate::paper::run(&a.out, a.quick, a.solver.method(), |n| {
        crate::progress(n, quiet)
    })
}
