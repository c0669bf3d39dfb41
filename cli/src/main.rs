//! `gearphase`: spur-gear-pair vibration with time-varying mesh stiffness, backlash and
//! phasing gears, from the command line.

mod args;
mod branch;
mod output;
mod paper;
mod plot;
mod scenario;
mod trains;
mod worker;

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use args::ModelArgs;
use gearphase::sweep::{sweep_with, sweep_with_threads, Direction, SpeedGrid, POINT_COLUMNS};
use gearphase::trace::{trace, Approach, TRACE_COLUMNS};
use gearphase::{spectrum::Window, ConfigError, Simulation};
use output::Output;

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
  gearphase train-sweep --train examples/trains/two-stage.toml --rpm 500:6000:50 --plot t
                                                     a gear train's sweep, every mesh
  gearphase bench                                    time one 121-point sweep";

const TRAIN_FILE_HELP: &str = "\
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

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Format {
    /// Comma-separated values with a header row.
    Csv,
    /// One JSON document with the configuration, derived quantities and results.
    Json,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum ParamsFormat {
    /// An aligned table for people.
    Text,
    /// JSON with the configuration and the derived quantities.
    Json,
    /// The full configuration as a TOML file for --config.
    Toml,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum DirectionFlag {
    Up,
    Down,
    Both,
}

impl From<DirectionFlag> for Direction {
    fn from(d: DirectionFlag) -> Direction {
        match d {
            DirectionFlag::Up => Direction::Up,
            DirectionFlag::Down => Direction::Down,
            DirectionFlag::Both => Direction::Both,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum ApproachFlag {
    /// Start at the speed from static equilibrium.
    Direct,
    /// Sweep up through the grid's lower speeds first (the paper's Figs. 11 and 12).
    Up,
    /// Sweep down through the grid's higher speeds first.
    Down,
}

#[derive(Debug, Subcommand)]
enum ScenarioAction {
    /// Run every case and judge it.
    Run {
        /// Scenario file (TOML).
        #[arg(value_name = "FILE.toml")]
        file: PathBuf,
        /// What runs the cases: core (the in-process model), fmu:PATH.fmu (any FMI 2.0
        /// Co-Simulation FMU for Linux x86-64: inputs, signals and `set` names are then its
        /// variables' names, checked before anything runs) or ros[:PATH] (gear_pair_node over
        /// DDS, one paused node per case).
        #[arg(
            long,
            default_value = "core",
            value_name = "core|fmu:PATH.fmu|ros[:PATH]"
        )]
        target: String,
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
        #[arg(long, value_name = "SECONDS", default_value_t = worker::DEFAULT_CALL_TIMEOUT_S,
              value_parser = timeout_s)]
        call_timeout: f64,
        /// With an FMU target: the longest a case may take, s; its worker process is then
        /// killed and the case is an error.
        #[arg(long, value_name = "SECONDS", default_value_t = worker::DEFAULT_CASE_TIMEOUT_S,
              value_parser = timeout_s)]
        case_timeout: f64,
        #[command(flatten)]
        common: args::CommonArgs,
    },
    /// One case on an unpacked FMU, in a process of its own (started by `scenario run`).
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
        #[arg(long, value_parser = timeout_s, default_value_t = worker::DEFAULT_CALL_TIMEOUT_S)]
        call_timeout: f64,
        #[arg(long)]
        result: PathBuf,
    },
    /// Validate a scenario file without running it.
    Check {
        /// Scenario file (TOML).
        #[arg(value_name = "FILE.toml")]
        file: PathBuf,
        /// The target to validate it for: core, fmu:PATH.fmu (its variables' names) or
        /// ros[:PATH] (what gear_pair_node subscribes and publishes).
        #[arg(
            long,
            default_value = "core",
            value_name = "core|fmu:PATH.fmu|ros[:PATH]"
        )]
        target: String,
    },
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Regenerate the paper's whole numerical study (Figs. 6 to 17, waterfall maps, the
    /// unequal-pair suggestion) and judge each of its eleven claims: figures as PNG and SVG,
    /// their data as CSV and JSON, and report.md / report.html.
    #[command(after_help = "\
The full run uses the paper's protocol (500..6500 rpm every 50 rpm, up then down, 1e5 samples
discarded and 2e4 averaged per speed, RK5 at 1e-5 s); independent curves run in parallel on all
cores. --quick previews the same study on a coarse grid in seconds. The exit status is 0 whether
or not the claims are reproduced (that is a finding); it is non-zero only when something could
not be computed or written.

Example: gearphase paper --out out/paper && xdg-open out/paper/report.html")]
    Paper {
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
    },
    /// Sweep the input speed up and/or down, carrying the state from speed to speed, and
    /// write RDTE, ODTE and the other metrics per speed.
    #[command(after_help = "\
Columns (SI units): direction,rpm,rdte_m,odte_m,odte_rate_m_s,dte_rms_ac_m,dte_p2p_m,dte_min_m,
dte_max_m,dte_mean_m,mean_stiffness_n_m,contact_mean_stiffness_n_m,separated_fraction,
back_side_fraction,dominant_order. RDTE and ODTE are Eq. 7; DTE carries the backlash offset b,
so the vibration is in dte_rms_ac_m and dte_p2p_m; dominant_order is the strongest spectral
line over the mesh frequency.

Example: gearphase sweep --gear phasing --rpm 500:6500:50 --direction both --out phasing.csv")]
    Sweep {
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
        #[command(flatten)]
        common: args::CommonArgs,
        #[command(flatten)]
        model: ModelArgs,
    },
    /// Record the DTE time series at one speed (phase plane x, x'), with its amplitude spectrum
    /// on a mesh-order axis.
    #[command(after_help = "\
Trace columns: t_s,dte_m,dte_velocity_m_s,mesh_force_n,mesh_stiffness_n_m,contact_state,
mesh_phase (contact_state 1 drive side, 0 separated, -1 back side; mesh_phase in cycles).
Spectrum columns: frequency_hz,mesh_order,amplitude_m.

Example (Fig. 11): gearphase trace --gear phasing --cr 1.25 --rpm 1565 --approach up \\
                   --out fig11.csv --spectrum fig11-spectrum.csv")]
    Trace {
        /// Speed, rpm.
        #[arg(long, allow_hyphen_values = true, value_name = "RPM")]
        rpm: f64,
        /// How the speed is reached: directly, or by sweeping up or down the --grid first.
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
        /// Samples to record after the discarded transient (default: --average).
        #[arg(long, allow_hyphen_values = true)]
        samples: Option<usize>,
        /// Output format of the trace.
        #[arg(long, value_enum, default_value = "csv")]
        format: Format,
        /// Trace output file; standard output if absent.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// Also write the amplitude spectrum (CSV) to this file.
        #[arg(long, value_name = "FILE")]
        spectrum: Option<PathBuf>,
        #[command(flatten)]
        common: args::CommonArgs,
        #[command(flatten)]
        model: ModelArgs,
    },
    /// Natural frequencies and mode shapes of a gear train at mean mesh stiffness (the pair of
    /// the model flags, or a train file); rigid-body modes are marked, bodies at prescribed
    /// speed held.
    #[command(after_help = TRAIN_FILE_HELP)]
    Modes {
        /// Train file (TOML); the pair of the model flags if absent.
        #[arg(long, value_name = "FILE")]
        train: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value = "csv")]
        format: Format,
        #[command(flatten)]
        model: ModelArgs,
    },
    /// Campbell diagram of a gear train: its natural frequencies against every mesh's
    /// frequency and harmonics over speed, and the predicted resonance speeds.
    #[command(after_help = "\
Columns: rpm,kind,mesh,harmonic,mode,frequency_hz, one row per crossing up to --max-rpm, by
speed. kind is primary (f_m = f_n), superharmonic (h f_m = f_n, h >= 2) or parametric
(f_m = 2 f_n). Modes are those of `gearphase modes` (mean mesh stiffness, flat in speed).

Examples: gearphase campbell                  # the paper pair: primary resonance at 3260 rpm
          gearphase campbell --train examples/trains/two-stage.toml --max-rpm 6000 \\
                             --plot campbell     # campbell.png and campbell.svg")]
    Campbell {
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
    },
    /// Record a gear train's time series at one speed: every mesh's DTE, force, stiffness,
    /// contact and phase, every shaft's torque and every body's speed.
    #[command(after_help = "\
Columns: t_s, then per mesh i (from 1, in the file's order) mesh[i].dte_m, mesh[i].force_n,
mesh[i].stiffness_n_m, mesh[i].contact_state (1 drive side, 0 separated, -1 back side),
mesh[i].phase (cycles); per shaft shaft[i].torque_n_m; per body body[i].speed_rad_s. The run
starts in static equilibrium at the speed (or sweeps up to it with --approach up over --grid),
discards the file's sweep.discard steps, then records --samples steps.

Example: gearphase train-trace --train examples/trains/two-stage.toml --rpm 6000 \\
                               --samples 2000 --out trace.csv")]
    TrainTrace {
        /// Train file (TOML).
        #[arg(long, value_name = "FILE")]
        train: PathBuf,
        /// Input speed, rpm.
        #[arg(long, allow_hyphen_values = true, value_name = "RPM")]
        rpm: f64,
        /// How the speed is reached: directly, or by sweeping up the --grid's lower speeds.
        #[arg(long, value_enum, default_value = "direct")]
        approach: ApproachFlag,
        /// Grid swept by --approach up, FROM:TO:STEP rpm.
        #[arg(
            long,
            allow_hyphen_values = true,
            default_value = "500:6500:50",
            value_name = "FROM:TO:STEP"
        )]
        grid: String,
        /// Samples to record (default: the file's sweep.average).
        #[arg(long, allow_hyphen_values = true)]
        samples: Option<u64>,
        /// Output file (written atomically); standard output if absent.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        #[command(flatten)]
        common: args::CommonArgs,
    },
    /// Sweep a gear train's input speed up and/or down (the pair's protocol) and write every
    /// mesh's metrics per speed, and every shaft's torque.
    #[command(after_help = "\
Columns (long form, one row per speed and mesh): direction,rpm,mesh, then the metrics of
`gearphase sweep` for that mesh (its dominant_order in its own mesh orders). --shafts writes
direction,rpm,shaft,mean_n_m,rms_ac_n_m,max_abs_n_m. --plot STEM draws STEM.png (the Campbell
diagram over the swept speeds above every mesh's AC RMS DTE, predicted resonances marked),
STEM-metrics.png (Fig. 6's four panels, every mesh a curve) and STEM-waterfall-mesh-N.png (each
mesh's DTE spectrum over speed), each also as SVG.

Example: gearphase train-sweep --train examples/trains/two-stage.toml --rpm 500:6000:50 \\
                               --out two-stage.csv --shafts shafts.csv --plot two-stage")]
    TrainSweep {
        /// Train file (TOML).
        #[arg(long, value_name = "FILE")]
        train: PathBuf,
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
        /// Also write the shaft torques (CSV) to this file.
        #[arg(long, value_name = "FILE")]
        shafts: Option<PathBuf>,
        /// Also draw the figure to STEM.png and STEM.svg.
        #[arg(long, value_name = "STEM")]
        plot: Option<PathBuf>,
        #[command(flatten)]
        common: args::CommonArgs,
    },
    /// Print the parameters and every derived quantity (p_b, s1, s2, s_b, s_c, s_d, k_min,
    /// k_max, k_m, c, m_e, f_n, resonance speeds, ...).
    Params {
        /// Output format.
        #[arg(long, value_enum, default_value = "text")]
        format: ParamsFormat,
        #[command(flatten)]
        model: ModelArgs,
    },
    /// Follow the periodic orbits in speed (shooting on the mesh period with the exact solver,
    /// pseudo-arclength continuation around folds), with their Floquet stability, the fold
    /// speeds where sweeps jump, and the period-two branches born at period doublings.
    #[command(after_help = "\
Branch columns: rpm,dte_p2p_m,dte_rms_m,stable,period,branch,spectral_radius (period in mesh
cycles; stable 1 when every Floquet multiplier is inside the unit circle; branch 0 is the
period-one branch, then one per period doubling switched to).
Folds columns: rpm,kind,period,dte_p2p_m (kind: fold, period_doubling, neimark_sacker).

Example: gearphase continue --rpm 500:6500 --out branch.csv --folds folds.csv \\
                            --plot branch.png --sweep 500:6500:50")]
    Continue {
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
        common: args::CommonArgs,
        #[command(flatten)]
        model: ModelArgs,
    },
    /// The linear parametric stability chart (no contact loss): the largest Floquet multiplier
    /// of the piecewise-constant k(t) over speed and contact ratio (or damping ratio). The
    /// instability tongues sit near f_m = 2 f_n / r; the phasing gear removes the odd ones.
    #[command(after_help = "\
Columns: rpm,contact_ratio|damping_ratio,spectral_radius,unstable.

Example: gearphase stability --rpm 1000:10000:20 --cr-axis 1.0:2.0:0.01 --out chart.csv \\
                           --plot chart.png")]
    #[command(mut_arg("grid", |a| a.default_value("1000:10000:20")))]
    Stability {
        #[command(flatten)]
        rpm: args::GridArg,
        /// Contact ratios, FROM:TO:STEP (the default axis, 1.0:2.0:0.02).
        #[arg(long, value_name = "FROM:TO:STEP", conflicts_with = "zeta_axis")]
        cr_axis: Option<String>,
        /// Damping ratios instead of contact ratios, FROM:TO:STEP.
        #[arg(long, value_name = "FROM:TO:STEP")]
        zeta_axis: Option<String>,
        /// Chart output (CSV); standard output if absent.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// Map (PNG and SVG beside it).
        #[arg(long, value_name = "FILE.png")]
        plot: Option<PathBuf>,
        #[command(flatten)]
        common: args::CommonArgs,
        #[command(flatten)]
        model: ModelArgs,
    },
    /// Design map for a gear of two half-width sub-pairs: the worst stable response over a
    /// speed range (period-one branch by continuation) as a function of the phase offset of the
    /// second sub-pair and the split CR1 + CR2 = CR_SUM.
    #[command(after_help = "\
Columns: phase_offset,cr1,cr2,peak_rms_m,peak_p2p_m,folds (folds: turning points of the branch;
each pair bounds a multiple-solution region with jumps).

Example: gearphase design --cr-sum 3.0 --cr1 1.0:1.5:0.05 --offset 0:0.95:0.05 \\
                          --out design.csv --plot design.png")]
    Design {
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
        /// Map output (CSV); standard output if absent.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// Map (PNG and SVG beside it).
        #[arg(long, value_name = "FILE.png")]
        plot: Option<PathBuf>,
        #[command(flatten)]
        common: args::CommonArgs,
        #[command(flatten)]
        model: ModelArgs,
    },
    /// Scenarios with verdicts: run every case of a scenario file (input timelines, recorded
    /// signals, assertions over time windows), print a summary, write per-case CSV and plots
    /// and a JUnit XML report. Exit status 0 when every case passes, 1 when any fails, 2 for a
    /// bad scenario (named by file, line and field before anything runs).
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
mesh_force and contact_state.

Examples: gearphase scenario run examples/scenarios/phasing-acceptance.toml --junit report.xml \\
                                 --out scenario-out
          gearphase scenario run examples/scenarios/two-stage-train.toml \\
                                 --target fmu:target/fmu/GearTrain.fmu")]
    Scenario {
        #[command(subcommand)]
        action: ScenarioAction,
    },
    /// Time one sweep (default: 121 points, 500..6500 rpm step 50, paper defaults: 1.45e7 RK5
    /// steps) and report ns per step and peak memory. On one thread unless --sweep-threads 2,
    /// which overlaps each point's metrics with the next point's simulation, as `sweep` does.
    Bench {
        #[command(flatten)]
        rpm: args::GridArg,
        /// Repetitions (the best is reported).
        #[arg(long, default_value_t = 3)]
        repeat: u32,
        /// Threads of the sweep: 1 (simulation, then metrics, point by point) or 2 (metrics of
        /// each point beside the simulation of the next).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=2))]
        sweep_threads: u8,
        #[command(flatten)]
        model: ModelArgs,
    },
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
                    || c.downcast_ref::<scenario::BadTarget>().is_some()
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

/// A wall-clock limit in seconds: more than 0, at most a week.
fn timeout_s(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x > 0.0 && x <= 604_800.0 => Ok(x),
        _ => Err(format!(
            "{s:?} is not a time limit in seconds (more than 0, at most 604800)"
        )),
    }
}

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

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Paper {
            out,
            quick,
            common: args::CommonArgs { quiet },
            solver,
        } => paper::run(&out, quick, solver.method(), |n| progress(n, quiet)),
        Command::Sweep {
            rpm,
            direction,
            format,
            out,
            common: args::CommonArgs { quiet },
            model,
        } => {
            let cfg = model.config()?;
            let grid = rpm.grid()?;
            let direction: Direction = direction.into();
            gearphase::sweep::check_step_for_speed(&cfg, grid.max_rpm())?;
            let total = grid.schedule(direction).len() as u64;
            let pb = progress(total, quiet);
            let mut sim = Simulation::new(&cfg)?;
            let mut sink = Output::create(out.as_deref())?;
            match format {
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
        Command::Trace {
            rpm,
            approach,
            grid,
            samples,
            format,
            out,
            spectrum,
            common: args::CommonArgs { quiet },
            model,
        } => {
            let cfg = model.config()?;
            let g = args::parse_grid(&grid, "--grid")?;
            SpeedGrid::from_points(vec![rpm])?;
            let approach = match approach {
                ApproachFlag::Direct => Approach::Direct,
                ApproachFlag::Up => Approach::Up(g),
                ApproachFlag::Down => Approach::Down(g),
            };
            let n = samples.unwrap_or(cfg.sweep.average as usize);
            if !(2..=100_000_000).contains(&n) {
                return Err(ConfigError::out_of_range("--samples", n, "2..=1e8").into());
            }
            if spectrum.is_some() && rpm <= 0.0 {
                return Err(ConfigError::out_of_range(
                    "--rpm",
                    rpm,
                    "a speed > 0 with --spectrum (its mesh-order axis divides by the mesh frequency)",
                )
                .into());
            }
            // Outputs are opened before the work, so that a bad path fails at once.
            let mut sink = Output::create(out.as_deref())?;
            let spectrum_sink = spectrum
                .as_deref()
                .map(|p| Output::create(Some(p)))
                .transpose()?;
            if !quiet && std::io::stderr().is_terminal() {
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
                match format {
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
        Command::Continue {
            rpm,
            out,
            folds,
            plot,
            sweep,
            no_switch,
            common: args::CommonArgs { quiet },
            model,
        } => {
            let cfg = model.config()?;
            let range = rpm.range()?;
            let grid = sweep
                .as_deref()
                .map(|s| args::parse_grid(s, "--sweep"))
                .transpose()?;
            let c = branch::run_continue(&cfg, range, !no_switch)?;
            branch::write_branch_csv(&c, out.as_deref())?;
            if let Some(f) = folds {
                branch::write_folds_csv(&c, &f)?;
            }
            if let Some(p) = plot {
                let sweeps = match &grid {
                    Some(g) => branch::overlay_sweeps(&cfg, g)?,
                    None => Vec::new(),
                };
                branch::plot_branch(
                    &branch::stem_of(&p),
                    &c,
                    &sweeps,
                    "Periodic orbits (shooting + continuation) and sweeps",
                )?;
            }
            if !quiet {
                eprintln!("gearphase: {}", branch::summary(&c));
            }
            Ok(())
        }
        Command::Stability {
            rpm,
            cr_axis,
            zeta_axis,
            out,
            plot,
            common: args::CommonArgs { quiet },
            model,
        } => {
            let cfg = model.config()?;
            let rpms = rpm.grid()?.rpm().to_vec();
            if rpms[0] < 1.0 {
                return Err(ConfigError::out_of_range(
                    "--rpm",
                    rpms[0],
                    "speeds of at least 1 rpm",
                )
                .into());
            }
            let (axis, values) = match (&cr_axis, &zeta_axis) {
                (_, Some(z)) => (
                    gearphase::periodic::ChartAxis::DampingRatio,
                    branch::parse_axis(z, "--zeta-axis", 0.0, 2.0)?,
                ),
                (Some(c), None) => (
                    gearphase::periodic::ChartAxis::ContactRatio,
                    branch::parse_axis(c, "--cr-axis", 1.0, 2.0)?,
                ),
                (None, None) => (
                    gearphase::periodic::ChartAxis::ContactRatio,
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
            branch::write_chart_csv(&cells, axis, out.as_deref())?;
            if let Some(p) = plot {
                branch::plot_chart(&branch::stem_of(&p), &cells, &rpms, &values, axis, "Linear parametric stability: unstable where coloured (log of the largest Floquet multiplier)")?;
            }
            let unstable = cells.iter().filter(|c| c.spectral_radius > 1.0).count();
            if !quiet {
                eprintln!("gearphase: {} cells, {unstable} unstable", cells.len());
            }
            Ok(())
        }
        Command::Design {
            cr_sum,
            cr1,
            offset,
            rpm,
            out,
            plot,
            common: args::CommonArgs { quiet },
            model,
        } => {
            let cfg = model.config()?;
            if !(2.0..=4.0).contains(&cr_sum) {
                return Err(ConfigError::out_of_range("--cr-sum", cr_sum, "[2, 4]").into());
            }
            let cr1s = branch::parse_axis(&cr1, "--cr1", 1.0, 2.0)?;
            let offsets = branch::parse_axis(&offset, "--offset", -1.0, 2.0)?;
            let range = rpm.range()?;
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
            branch::write_design_csv(&cells, out.as_deref())?;
            if let Some(p) = plot {
                branch::plot_design(&branch::stem_of(&p), &cells, &offsets, &cr1s, &format!("Two half-width sub-pairs, CR1 + CR2 = {cr_sum}: worst stable AC RMS DTE over {}..{} rpm", range.0, range.1))?;
            }
            if let Some(best) = cells
                .iter()
                .filter(|_| !quiet)
                .filter(|c| c.peak_rms_m.is_finite())
                .min_by(|a, b| a.peak_rms_m.total_cmp(&b.peak_rms_m))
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
        Command::Modes {
            train,
            format,
            model,
        } => {
            let cfg = trains::load(train.as_deref(), &model)?;
            trains::modes(&cfg, matches!(format, Format::Json))
        }
        Command::Campbell {
            train,
            max_rpm,
            harmonics,
            format,
            out,
            plot,
            model,
        } => {
            let cfg = trains::load(train.as_deref(), &model)?;
            trains::campbell_command(
                &cfg,
                max_rpm,
                harmonics,
                matches!(format, Format::Json),
                out.as_deref(),
                plot.as_deref(),
            )
        }
        Command::Scenario { action } => match action {
            ScenarioAction::Run {
                file,
                target,
                junit,
                out,
                cross_check,
                jobs,
                call_timeout,
                case_timeout,
                common: args::CommonArgs { quiet },
            } => scenario::run_command(
                &file,
                &target,
                junit.as_deref(),
                out.as_deref(),
                cross_check.as_deref(),
                jobs.map(usize::from),
                quiet,
                worker::Limits {
                    call_s: call_timeout,
                    case_s: case_timeout,
                },
            ),
            ScenarioAction::Worker {
                probe: true,
                fmu_dir,
                fmu_name,
                result,
                ..
            } => worker::probe(&fmu_dir, &fmu_name, &result),
            ScenarioAction::Worker {
                file,
                fmu_dir,
                fmu_name,
                case,
                name,
                call_timeout,
                result,
                ..
            } => worker::worker(
                &file.ok_or_else(|| anyhow::anyhow!("scenario worker: no scenario file"))?,
                &fmu_dir,
                &fmu_name,
                case,
                &name,
                call_timeout,
                &result,
            ),
            ScenarioAction::Check { file, target } => {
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
        },
        Command::TrainTrace {
            train,
            rpm,
            approach,
            grid,
            samples,
            out,
            common: args::CommonArgs { quiet },
        } => {
            let text = args::read_config(&train)?;
            let cfg =
                gearphase::train::TrainConfig::from_toml_str(&text, &train.display().to_string())?;
            let point = SpeedGrid::from_points(vec![rpm])?;
            let approach = match approach {
                ApproachFlag::Direct => None,
                ApproachFlag::Up => Some(args::parse_grid(&grid, "--grid")?),
                ApproachFlag::Down => anyhow::bail!(ConfigError::out_of_range(
                    "--approach",
                    "down",
                    "direct or up for a train trace"
                )),
            };
            trains::trace_command(
                &cfg,
                point.rpm()[0],
                approach.as_ref(),
                samples.unwrap_or(cfg.sweep.average),
                out.as_deref(),
                quiet,
            )
        }
        Command::TrainSweep {
            train,
            rpm,
            direction,
            format,
            out,
            shafts,
            plot,
            common: args::CommonArgs { quiet },
        } => {
            let text = args::read_config(&train)?;
            let cfg =
                gearphase::train::TrainConfig::from_toml_str(&text, &train.display().to_string())?;
            trains::sweep_command(
                &cfg,
                trains::SweepOptions {
                    grid: rpm.grid()?,
                    direction: direction.into(),
                    json: matches!(format, Format::Json),
                    out: out.as_deref(),
                    shafts: shafts.as_deref(),
                    plot: plot.as_deref(),
                    quiet,
                },
            )
        }
        Command::Params { format, model } => {
            let cfg = model.config()?;
            let d = cfg.derived();
            let stdout = std::io::stdout();
            let mut o = stdout.lock();
            match format {
                ParamsFormat::Json => {
                    let k = gearphase::stiffness::MeshStiffness::new(&cfg);
                    let doc = serde_json::json!({
                        "config": cfg,
                        "derived": d,
                        "stiffness_segments": k.segments(),
                    });
                    serde_json::to_writer_pretty(&mut o, &doc)?;
                    writeln!(o)?;
                }
                ParamsFormat::Toml => write!(o, "{}", cfg.to_toml_string())?,
                ParamsFormat::Text => output::print_params(&mut o, &cfg)?,
            }
            Ok(())
        }
        Command::Bench {
            rpm,
            repeat,
            sweep_threads,
            model,
        } => {
            let cfg = model.config()?;
            let grid = rpm.grid()?;
            gearphase::sweep::check_step_for_speed(&cfg, grid.max_rpm())?;
            let points = grid.rpm().len() as f64;
            let steps = points * (cfg.sweep.discard + cfg.sweep.average) as f64;
            let mut best = f64::INFINITY;
            for i in 0..repeat.max(1) {
                let mut sim = Simulation::new(&cfg)?;
                let t = Instant::now();
                let mut last = 0.0;
                sweep_with_threads(
                    &mut sim,
                    &grid,
                    Direction::Up,
                    usize::from(sweep_threads),
                    |p, _| {
                        last = p.rpm;
                        Ok::<(), gearphase::SimError>(())
                    },
                )
                .context("benchmark sweep")?;
                let s = t.elapsed().as_secs_f64();
                best = best.min(s);
                writeln!(
                    std::io::stdout(),
                    "run {}: {:.3} s for {} points ({:.3e} steps, last {:.0} rpm) = {:.1} ns/step",
                    i + 1,
                    s,
                    points,
                    steps,
                    last,
                    s / steps * 1e9
                )?;
            }
            writeln!(
                std::io::stdout(),
                "best: {best:.3} s, {:.1} ns/step, {:.2e} steps/s; peak RSS {}",
                best / steps * 1e9,
                steps / best,
                output::peak_rss().unwrap_or_else(|| "unknown".into())
            )?;
            Ok(())
        }
    }
}
