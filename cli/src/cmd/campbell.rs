//! `gearphase campbell`: the Campbell diagram and predicted resonances.

use std::path::PathBuf;

use super::Format;
use crate::args::ModelArgs;

/// Campbell diagram of a gear train: its natural frequencies against every mesh's
/// frequency and harmonics over speed, and the predicted resonance speeds.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Columns: rpm,kind,mesh,harmonic,mode,frequency_hz, one row per crossing up to --max-rpm, by
speed. kind is primary (f_m = f_n), superharmonic (h f_m = f_n, h >= 2) or parametric
(f_m = 2 f_n). Modes are those of `gearphase modes` (mean mesh stiffness, flat in speed).

Examples: gearphase campbell                  # the paper pair: primary resonance at 3260 rpm
          gearphase campbell --train examples/trains/two-stage.toml --max-rpm 6000 \\
                             --plot campbell     # campbell.png and campbell.svg")]
pub struct Args {
    /// Train file (TOML); the pair of the model flags if absent.
    #[arg(long, value_name = "FILE")]
    train: Option<PathBuf>,
    /// Highest input speed, rpm.
    #[arg(
        long,
        default_value_t = 6500.0,
        allow_hyphen_values = true,
        value_name = "RPM"
    )]
    max_rpm: f64,
    /// Harmonics of each mesh frequency, 1..=this.
    #[arg(long, default_value_t = 3, value_name = "H")]
    harmonics: u32,
    /// Output format.
    #[arg(long, value_enum, default_value = "csv")]
    format: Format,
    /// Output file (written atomically); standard output if absent.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Also draw the diagram to STEM.png and STEM.svg.
    #[arg(long, value_name = "STEM")]
    plot: Option<PathBuf>,
    #[command(flatten)]
    model: ModelArgs,
}

/// Runs the command.
pub fn run(a: Args) -> anyhow::Result<()> {
    let cfg = crate::trains::load(a.train.as_deref(), &a.model)?;
    crate::trains::campbell_command(
        &cfg,
        a.max_rpm,
        a.harmonics,
        a.format == Format::Json,
        a.out.as_deref(),
        a.plot.as_deref(),
    )
}
