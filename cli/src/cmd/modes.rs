//! `gearphase modes`: natural frequencies and mode shapes.

use std::path::PathBuf;

use super::Format;
use crate::args::ModelArgs;

/// Natural frequencies and mode shapes of a gear train at mean mesh stiffness (the pair of
/// the model flags, or a train file); rigid-body modes are marked, bodies at prescribed
/// speed held.
#[derive(Debug, clap::Args)]
#[command(after_help = crate::TRAIN_FILE_HELP)]
pub struct Args {
    /// Train file (TOML); the pair of the model flags if absent.
    #[arg(long, value_name = "FILE")]
    train: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value = "csv")]
    format: Format,
    #[command(flatten)]
    model: ModelArgs,
}

/// Runs the command.
pub fn run(a: Args) -> anyhow::Result<()> {
    let cfg = crate::trains::load(a.train.as_deref(), &a.model)?;
    crate::trains::modes(&cfg, a.format == Format::Json)
}
