//! `gearphase scenario run | check` (and the hidden `scenario worker` of FMU cases); the work
//! is in `crate::scenario` and `crate::worker`.

use std::path::PathBuf;

use crate::args;
use crate::scenario::{self, Limits, DEFAULT_CALL_TIMEOUT_S, DEFAULT_CASE_TIMEOUT_S};

/// Scenarios with verdicts: run every case of a scenario file (input timelines, recorded
/// signals, assertions over time windows), print a summary, write per-case CSV and plots
/// and a JUnit XML report. Exit status 0 when every case passes, 1 when any fails, 2 for a
/// bad scenario (named by file, line and field before anything runs).
#[derive(Debug, clap::Args)]
#[command(after_help = "\
A scenario file is TOML: an optional [model] (config = \"pair.toml\" or train =
\"gearbox.toml\", relative to the file, and set = { \"mesh.gear\" = \"phasing\" }: schema paths
as `gearphase params` lists them), then [[case]] tables: name, duration_s, optional step_s
(inputs applied and samples taken every step_s, a whole number of solver steps), record =
[signals], set = { overrides }, input = [ { signal, kind, ... } ] and assert = [ { signal,
stat, window = [t0, t1], then expected with tolerance and/or rel_tolerance, or min and/or
max } ].
Inputs: input_speed (rad/s), input_torque, load_torque (N m). Kinds: hold (value), step (t_s,
before, after), ramp (t0_s, t1_s, from, to), table (points = [[t, v], ...]), runup and
coastdown for input_speed (from_rpm, to in rpm, rate_rpm_s, optional t0_s).
Signals: dte, dte_velocity, mesh_force, mesh_stiffness, contact_state, mesh_phase and the
inputs. Stats: max, min, mean, rms, ac_rms, p2p, dominant_order, contact_loss_fraction,
settling_time (band = [low, high]), no_divergence, jump_rpm (the speed where a run-up's
response jumps; --out then also writes CASE_orders.csv and a CASE_waterfall.png order map), and
reference: inside the tube around a CSV's column (file = \"ref.csv\", column, tolerance and/or
rel_tolerance, time_shift_s), as the FMI cross-check's comparison has it.
A train model's signals are named as GearTrain.fmu names them: input_speed and <body>.torque in;
<mesh>.dte (.dte_velocity, .mesh_force, .mesh_stiffness, .contact_state), <shaft>.torque,
<body>.angle and <body>.speed out (names with spaces as identifiers: stage_1.dte).
Targets: core (the in-process model); fmu:PATH.fmu: any FMI 2.0 Co-Simulation FMU for Linux
x86-64, whose variables are then the inputs, signals and set names (each setting checked
against its variable's type before anything runs), a call the FMU refuses is its case's error;
each case runs in a worker process of its own, so that a crash, a signal, an exit or a call
that does not return (--call-timeout, default 60 s; --case-timeout, default 1800 s) is that
case's error and the report is written all the same;
ros (gear_pair_node beside gearphase, or GEARPHASE_ROS_NODE) or ros:PATH: a paused node process
per case, commanded on its topics and stepped through ~/step_simulation over DDS in domain
ROS_DOMAIN_ID (run it inside the network namespace the DDS traffic belongs in); signals dte,
mesh_force and contact_state. (The fmu and ros targets are cargo features of gearphase-cli, on
by default.)

Examples: gearphase scenario run examples/scenarios/phasing-acceptance.toml --junit report.xml \\
                                 --out scenario-out
          gearphase scenario run examples/scenarios/two-stage-train.toml \\
                                 --target fmu:target/fmu/GearTrain.fmu")]
pub struct Args {
    #[command(subcommand)]
    action: Action,
}

#[derive(Debug, clap::Subcommand)]
enum Action {
    /// Run every case and judge it.
    Run {
        #[command(flatten)]
        on: On,
        /// JUnit XML report.
        #[arg(long, value_name = "FILE.xml")]
        junit: Option<PathBuf>,
        /// Directory for each case's CSV and plot (PNG and SVG).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Directory for each case's FMI cross-check files: CASE_ref.csv (the recorded
        /// outputs), CASE_in.csv (the inputs) and CASE_ref.opt (start, stop, step, tolerance).
        #[arg(long, value_name = "DIR")]
        cross_check: Option<PathBuf>,
        /// Cases run in parallel (default: one per core).
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=256))]
        jobs: Option<u16>,
        /// With an FMU target: the longest one FMI call may take, s; a call still running then
        /// ends its case's worker process and is the case's error.
        #[arg(long, value_name = "SECONDS", default_value_t = DEFAULT_CALL_TIMEOUT_S,
              value_parser = timeout_s)]
        call_timeout: f64,
        /// With an FMU target: the longest a case may take, s; its worker process is then
        /// killed and the case is an error.
        #[arg(long, value_name = "SECONDS", default_value_t = DEFAULT_CASE_TIMEOUT_S,
              value_parser = timeout_s)]
        case_timeout: f64,
        #[command(flatten)]
        common: args::CommonArgs,
    },
    /// One case on an unpacked FMU, in a process of its own (started by `scenario run`).
    #[cfg(feature = "fmu")]
    #[command(hide = true)]
    Worker {
        /// Only load the FMU's binary (is it usable?), then report.
        #[arg(long)]
        probe: bool,
        file: Option<PathBuf>,
        #[arg(long)]
        fmu_dir: PathBuf,
        #[arg(long)]
        fmu_name: String,
        #[arg(long, default_value_t = 0)]
        case: usize,
        #[arg(long, default_value = "")]
        name: String,
        #[arg(long, value_parser = timeout_s, default_value_t = DEFAULT_CALL_TIMEOUT_S)]
        call_timeout: f64,
        #[arg(long)]
        result: PathBuf,
    },
    /// Validate a scenario file without running it.
    Check {
        #[command(flatten)]
        on: On,
    },
}

/// A scenario file and the target it runs on (or is validated for).
#[derive(Debug, clap::Args)]
struct On {
    /// Scenario file (TOML).
    #[arg(value_name = "FILE.toml")]
    file: PathBuf,
    /// The target the cases run on (`run`) or are validated for (`check`): core (the
    /// in-process model), fmu:PATH.fmu (any FMI 2.0 Co-Simulation FMU for Linux x86-64:
    /// inputs, signals and `set` names are then its variables' names, checked before anything
    /// runs) or ros[:PATH] (gear_pair_node over DDS, one paused node per case: inputs and
    /// signals are what it subscribes and publishes).
    #[arg(
        long,
        default_value = "core",
        value_name = "core|fmu:PATH.fmu|ros[:PATH]"
    )]
    target: String,
}

/// A wall-clock limit in seconds: more than 0, at most a week.
fn timeout_s(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x > 0.0 && x <= 604_800.0 => Ok(x),
        _ => Err(format!(
            "{s:?} is not a time limit in seconds (more than 0, at most 604800)"
        )),
    }
}

/// Runs the command.
pub fn run(a: Args) -> anyhow::Result<()> {
    match a.action {
        Action::Run {
            on: On { file, target },
            junit,
            out,
            cross_check,
            jobs,
            call_timeout,
            case_timeout,
            common,
        } => scenario::run_command(
            &file,
            &target,
            junit.as_deref(),
            out.as_deref(),
            cross_check.as_deref(),
            jobs.map(usize::from),
            common.quiet,
            Limits {
                call_s: call_timeout,
                case_s: case_timeout,
            },
        ),
        #[cfg(feature = "fmu")]
        Action::Worker {
            probe: true,
            fmu_dir,
            fmu_name,
            result,
            ..
        } => crate::worker::probe(&fmu_dir, &fmu_name, &result),
        #[cfg(feature = "fmu")]
        Action::Worker {
            file,
            fmu_dir,
            fmu_name,
            case,
            name,
            call_timeout,
            result,
            ..
        } => crate::worker::worker(
            &file.ok_or_else(|| anyhow::anyhow!("scenario worker: no scenario file"))?,
            &fmu_dir,
            &fmu_name,
            case,
            &name,
            call_timeout,
            &result,
        ),
        Action::Check {
            on: On { file, target },
        } => {
            let tg = scenario::open_target(&target)?;
            let sc = scenario::load_for_target(&file, &tg)?;
            scenario::warn_train(&sc);
            println!(
                "{}: {} cases, valid for {}",
                sc.origin,
                sc.cases.len(),
                tg.describe()
            );
            Ok(())
        }
    }
}
