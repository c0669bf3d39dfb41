//! `gearphase`: spur-gear-pair vibration with time-varying mesh stiffness, backlash and
//! phasing gears, from the command line.

mod args;
mod branch;
mod cmd;
mod output;
mod paper;
mod plot;
mod scenario;
mod trains;
#[cfg(feature = "fmu")]
mod worker;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::process::ExitCode;

use gearphase::ConfigError;

const ABOUT: &str =
    "Spur-gear-pair vibration: time-varying mesh stiffness, backlash and phasing gears";

const LONG_ABOUT: &str = "\
Simulates the torsional vibration of a spur gear pair with a rectangular time-varying mesh
stiffness, backlash and mesh damping, and of the \"phasing gear\": two half-width pairs phased by
half a base pitch, which cancels most of the stiffness variation.

Every default is the paper's reference case (50 + 50 teeth, module 3 mm, k0 = 462.1e6 N/m,
CR 1.75, zeta 0.07, 2b = 400 µm, Ti = 150 N m, RK5 at 1e-5 s, 1e5 samples discarded and 2e4
averaged per speed). Speeds are given in rpm and backlash in µm on the command line; files are
in SI units.";

const AFTER_HELP: &str = "\
Examples:
  gearphase paper                                    the paper's whole study and claims report
  gearphase params                                   derived quantities of the reference case
  gearphase compare --out out/compare                spur, phasing, stepped and helical gears
                                                     by tooth-contact stiffness, with a figure
  gearphase sweep --rpm 500:6500:50 --direction both --out normal.csv
  gearphase sweep --gear phasing --cr 1.25 --rpm 1000:4000:50 --format json --out p.json
  gearphase trace --gear phasing --cr 1.25 --rpm 1565 --approach up --out trace.csv \\
                  --spectrum spectrum.csv
  gearphase continue --plot branch.png --sweep 500:6500:50
                                                     periodic orbits, folds, stability, with sweeps
  gearphase stability --cr-axis 1.0:2.0:0.01 --plot chart.png
                                                     linear parametric instability tongues
  gearphase design --cr-sum 3.0 --plot design.png    two sub-pairs: phase offset x CR split
  gearphase campbell --train examples/trains/two-stage.toml --plot campbell
                                                     gear-train resonances over speed
  gearphase sweep --train examples/trains/two-stage.toml --rpm 500:6000:50 --plot t
                                                     a gear train's sweep, every mesh
  gearphase bench                                    time one 121-point sweep";

pub(crate) const TRAIN_FILE_HELP: &str = "\
A train file is TOML: [[train.body]] (name, inertia_kg_m2, optional boundary = { law = ... }:
torque (torque_n_m), schedule (schedule = [[t_s, torque_n_m], ...]), motor (stall_torque_n_m,
no_load_speed_rad_s), quadratic (coefficient_n_m_s2), speed (held at the commanded speed)),
[[train.shaft]] (from, to: body names; stiffness_n_m_rad; damping_n_m_s_rad or damping_ratio),
[[train.mesh]] (driver, driven: body names; phase = nominal | driver-angle; [train.mesh.gear]
and [train.mesh.mesh] take the pair's gear and mesh keys, the driver as the pinion),
train.input (the body whose speed is commanded), and the pair's [solver] and [sweep] tables
(method rk5, reference, or exact for laws linear between events and nominal phases).
Examples: examples/trains/*.toml. Modes columns: mode,frequency_hz,rigid,shape (the bodies'
angles, mass-normalised, separated by ;).

Example: gearphase modes                      # the paper pair: 0 Hz (rigid) and 2716.9 Hz
         gearphase modes --train examples/trains/two-stage.toml --format json";

#[derive(Debug, Parser)]
#[command(name = "gearphase", version, about = ABOUT, long_about = LONG_ABOUT, after_help = AFTER_HELP)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The subcommands, each a module of `cmd` with its flags, help and run.
#[derive(Debug, Subcommand)]
enum Command {
    Paper(cmd::paper::Args),
    Compare(cmd::compare::Args),
    Sweep(cmd::sweep::Args),
    Trace(cmd::trace::Args),
    Modes(cmd::modes::Args),
    Ste(cmd::ste::Args),
    Campbell(cmd::campbell::Args),
    Params(cmd::params::Args),
    Continue(cmd::continuation::Args),
    Stability(cmd::stability::Args),
    Design(cmd::design::Args),
    Scenario(cmd::scenario::Args),
    Bench(cmd::bench::Args),
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Paper(a) => cmd::paper::run(a),
        Command::Compare(a) => cmd::compare::run(a),
        Command::Sweep(a) => cmd::sweep::run(a),
        Command::Trace(a) => cmd::trace::run(a),
        Command::Modes(a) => cmd::modes::run(a),
        Command::Ste(a) => cmd::ste::run(a),
        Command::Campbell(a) => cmd::campbell::run(a),
        Command::Params(a) => cmd::params::run(a),
        Command::Continue(a) => cmd::continuation::run(a),
        Command::Stability(a) => cmd::stability::run(a),
        Command::Design(a) => cmd::design::run(a),
        Command::Scenario(a) => cmd::scenario::run(a),
        Command::Bench(a) => cmd::bench::run(a),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        // A reader that went away (`gearphase bench | head -1`) is not an error of ours.
        Err(e)
            if e.chain().any(|c| {
                c.downcast_ref::<std::io::Error>()
                    .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            }) =>
        {
            ExitCode::SUCCESS
        }
        Err(e) => {
            let mut msg = format!("gearphase: error: {e}");
            for cause in e.chain().skip(1) {
                msg.push_str(&format!(": {cause}"));
            }
            eprintln!("{msg}");
            // A bad value is a usage error (2); a failure to compute or write is 1.
            if e.chain().any(|c| {
                c.downcast_ref::<ConfigError>().is_some()
                    || c.downcast_ref::<gearphase::scenario::ScenarioError>()
                        .is_some()
                    || c.downcast_ref::<args::NotWithTrain>().is_some()
                    || bad_target(c)
            }) || e
                .downcast_ref::<gearphase::SimError>()
                .is_some_and(|s| matches!(s, gearphase::SimError::Config(_)))
            {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

/// Whether `c` is an unusable scenario target (a usage error).
fn bad_target(c: &(dyn std::error::Error + 'static)) -> bool {
    #[cfg(feature = "fmu")]
    if c.downcast_ref::<scenario::BadTarget>().is_some() {
        return true;
    }
    let _ = c;
    false
}

/// A progress bar of `total` steps on standard error, hidden when `quiet` or when standard
/// error is not a terminal.
pub(crate) fn progress(total: u64, quiet: bool) -> ProgressBar {
    let pb = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    if quiet || !std::io::stderr().is_terminal() {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    pb.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} {msg} (eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    pb
}
