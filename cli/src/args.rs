//! Command-line model flags shared by every subcommand, and their application to a Config.

use clap::{Args, ValueEnum};
use std::path::PathBuf;

use gearphase::params::{
    DampingBasis, DampingWhen, GearKind, Method, SolverParams, StiffnessModel, SubPair, SweepParams,
};
use gearphase::schema::Choice;
use gearphase::train::TrainConfig;
use gearphase::{Config, ConfigError, SpeedGrid};

/// `--rpm FROM:TO:STEP`, the speed grid of `sweep`, `bench` and `stability` (each sets its own
/// default with `mut_arg`). Read after the flags, so that a bad grid exits 2 with one line
/// naming the value and what is allowed, like every other bad value.
#[derive(Debug, Clone, Args)]
pub struct GridArg {
    /// Speed grid FROM:TO:STEP in rpm, both ends included, listed low to high (a single
    /// number is one speed).
    #[arg(
        id = "grid",
        long = "rpm",
        allow_hyphen_values = true,
        default_value = "500:6500:50",
        value_name = "FROM:TO:STEP"
    )]
    pub rpm: String,
}

impl GridArg {
    /// The grid.
    pub fn grid(&self) -> Result<SpeedGrid, ConfigError> {
        parse_grid(&self.rpm, "--rpm")
    }
}

/// A grid flag's value; errors name the flag (`--rpm`, `--grid`, `--sweep`).
pub fn parse_grid(text: &str, flag: &str) -> Result<SpeedGrid, ConfigError> {
    text.parse().map_err(|e| match e {
        ConfigError::OutOfRange {
            field,
            value,
            allowed,
        } => ConfigError::OutOfRange {
            field: field.replacen("rpm", flag, 1),
            value,
            allowed,
        },
        e => e,
    })
}

/// `--rpm FROM:TO`, the speed range of `continue` and `design`.
#[derive(Debug, Clone, Args)]
pub struct RangeArg {
    /// Speed range FROM:TO in rpm, 0 < FROM < TO (the branch starts at the orbit reached from
    /// rest at FROM).
    #[arg(
        id = "range",
        long = "rpm",
        allow_hyphen_values = true,
        default_value = "500:6500",
        value_name = "FROM:TO"
    )]
    pub rpm: String,
}

impl RangeArg {
    /// The range, rpm.
    pub fn range(&self) -> Result<(f64, f64), ConfigError> {
        crate::branch::parse_range(&self.rpm, "--rpm")
    }
}

/// Flags every subcommand that reports progress takes.
#[derive(Debug, Clone, Args)]
pub struct CommonArgs {
    /// No progress bar, progress messages or summary line on standard error.
    #[arg(long)]
    pub quiet: bool,
}

/// `--out FILE` and `--plot FILE.png` of the map commands (`stability`, `design`).
#[derive(Debug, Clone, Args)]
pub struct MapOutputs {
    /// Map output (CSV); standard output if absent.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Map (PNG and SVG beside it).
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<PathBuf>,
}

/// The flags of every study on the model: progress, then the model.
#[derive(Debug, Clone, Args)]
pub struct StudyArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    #[command(flatten)]
    pub model: ModelArgs,
}

/// The text of a config, train or scenario file (see [`gearphase::files`]: regular files
/// only, at most 16 MiB, UTF-8); anything else is bad input (exit 2), named with its path.
pub fn read_config(path: &std::path::Path) -> Result<String, ConfigError> {
    gearphase::files::read_config(path)
}

/// The help of a flag that sets schema field `path`, in the flag's unit (`scale` from SI):
/// the row's description and symbol, its range and the paper's value, so that no range is
/// written twice.
pub fn schema_help(path: &str, scale: f64, unit: &str) -> String {
    use gearphase::schema::{fmt_number, Value};
    let Some(f) = gearphase::schema::field(path) else {
        return String::new();
    };
    let paper = match f.get(&Config::default()) {
        Value::Real(x) => fmt_number(x * scale),
        Value::Integer(i) => i.to_string(),
        v => v.to_string(),
    };
    let what: Vec<&str> = [f.symbol, unit]
        .into_iter()
        .filter(|s| !s.is_empty())
        .collect();
    let what = if what.is_empty() {
        String::new()
    } else {
        format!(" ({})", what.join(", "))
    };
    format!(
        "{}{what}; in [{}, {}] (paper: {paper}; config {path})",
        f.description,
        fmt_number(f.min * scale),
        fmt_number(f.max * scale)
    )
}

/// Gear kinds as flags.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum GearFlag {
    /// One full-width pair with rectangular stiffness.
    Normal,
    /// Two half-width pairs phased by half a base pitch (Eq. 1).
    Phasing,
}

/// Solvers as flags.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum SolverFlag {
    /// Fixed-step RK5 at --dt (the paper's method).
    Rk5,
    /// RK5 sub-steps cut at every stiffness switch and backlash crossing (for checking).
    Reference,
    /// Exact closed-form propagation from event to event, samples every --dt; a discarded
    /// transient that settles on a periodic orbit skips whole periods of it (about 10x RK5).
    Exact,
}

impl SolverFlag {
    /// The core's method.
    pub fn method(self) -> Method {
        match self {
            SolverFlag::Rk5 => Method::Rk5,
            SolverFlag::Reference => Method::Reference,
            SolverFlag::Exact => Method::Exact,
        }
    }
}

/// Damping bases as flags.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum DampingBasisFlag {
    /// Eq. 5 as printed: gear inertias only.
    GearInertias,
    /// Inertias of the equations of motion (I1 + Ii, I2 + Io).
    SystemInertias,
}

/// When damping acts, as flags.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum DampingWhenFlag {
    /// Always (Eq. 3 as printed).
    Always,
    /// Only while the teeth touch.
    InContact,
}

/// Where the mesh stiffness comes from, as flags.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum StiffnessModelFlag {
    /// k0 and CR as given (--k0, --cr): the paper's rectangular wave.
    Rectangular,
    /// From the gears' geometry (the [gear] table of --config): ISO 6336-1 method B's
    /// c_gamma_alpha b and the geometric transverse contact ratio.
    Iso6336,
    /// From the gears' geometry: tooth pairs along the path of contact by the potential
    /// energy method (bending, shear, axial, fillet foundation, Hertz), summed over the
    /// pairs in contact and over slices of a helical face.
    ToothContact,
}

/// Model flags: each overrides the same setting of --config (or of the paper's defaults).
#[derive(Debug, Clone, Args)]
#[command(next_help_heading = "Model (defaults: the paper's reference case)")]
pub struct ModelArgs {
    /// TOML file with any of the tables [gear] [mesh] [load] [solver] [sweep] [teeth] [fault] (SI units;
    /// `gearphase params --format toml` prints a complete one). Flags override it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Gear: one normal pair, or the half-pitch phasing gear.
    #[arg(long, value_enum)]
    pub gear: Option<GearFlag>,
    /// A sub-pair of a general phasing gear, WIDTH_SHARE:CR:PHASE (phase as a fraction of the
    /// base pitch); repeat for each, e.g. --sub-pair 0.5:1.4:0 --sub-pair 0.5:1.6:0.6.
    #[arg(long, value_name = "W:CR:PHASE", conflicts_with = "gear")]
    pub sub_pair: Vec<String>,
    // Help texts of the model flags come from the schema (description, range, paper's value).
    #[arg(long, allow_hyphen_values = true, help = schema_help("mesh.contact_ratio", 1.0, ""))]
    pub cr: Option<f64>,
    #[arg(long, allow_hyphen_values = true, help = schema_help("mesh.damping_ratio", 1.0, ""))]
    pub zeta: Option<f64>,
    /// Which inertias turn zeta into a damping coefficient (Eq. 5 uses the gears').
    #[arg(long, value_enum)]
    pub damping_basis: Option<DampingBasisFlag>,
    /// When the damping force acts.
    #[arg(long, value_enum)]
    pub damping_when: Option<DampingWhenFlag>,
    /// Where k0 and the contact ratio come from (mesh.stiffness_model).
    #[arg(long, value_enum)]
    pub stiffness_model: Option<StiffnessModelFlag>,
    #[arg(long, allow_hyphen_values = true, value_name = "UM", help = schema_help("gear.backlash_m", 1e6, "µm"))]
    pub backlash_um: Option<f64>,
    #[arg(long, allow_hyphen_values = true, value_name = "N_M", help = schema_help("load.input_torque_n_m", 1.0, "N m; the load torque follows as (r2/r1) Ti"))]
    pub torque: Option<f64>,
    #[arg(long, allow_hyphen_values = true, value_name = "N_PER_M", help = schema_help("mesh.mean_stiffness_n_m", 1.0, "N/m"))]
    pub k0: Option<f64>,
    /// Terms L of the Fourier series of s(t) (Eq. 6), or `exact` for the true sawtooth
    /// (paper: 30).
    #[arg(long, allow_hyphen_values = true, value_name = "L|exact")]
    pub fourier_terms: Option<String>,
    #[arg(long, allow_hyphen_values = true, value_name = "S", help = schema_help("solver.step_s", 1.0, "s"))]
    pub dt: Option<f64>,
    /// Integrator.
    #[arg(long, value_enum)]
    pub solver: Option<SolverFlag>,
    #[arg(long, allow_hyphen_values = true, help = schema_help("sweep.discard", 1.0, ""))]
    pub discard: Option<u64>,
    #[arg(long, allow_hyphen_values = true, help = schema_help("sweep.average", 1.0, ""))]
    pub average: Option<u64>,
}

impl ModelArgs {
    /// The solver and protocol flags (`--dt`, `--solver`, `--discard`, `--average`) over a
    /// pair's or a train's `[solver]` and `[sweep]` tables.
    fn protocol(&self, solver: &mut SolverParams, sweep: &mut SweepParams) {
        if let Some(v) = self.dt {
            solver.step_s = v;
        }
        if let Some(v) = self.solver {
            solver.method = v.method();
        }
        if let Some(v) = self.discard {
            sweep.discard = v;
        }
        if let Some(v) = self.average {
            sweep.average = v;
        }
    }

    /// The configuration: paper defaults, then --config, then the flags; validated.
    pub fn config(&self) -> anyhow::Result<Config> {
        let mut cfg = match &self.config {
            Some(path) => {
                let text = read_config(path)?;
                Config::from_toml_str(&text, &path.display().to_string())?
            }
            None => Config::default(),
        };
        if let Some(g) = self.gear {
            cfg.mesh.gear = match g {
                GearFlag::Normal => GearKind::Normal,
                GearFlag::Phasing => GearKind::Phasing,
            };
        }
        if !self.sub_pair.is_empty() {
            cfg.mesh.gear = GearKind::SubPairs;
            cfg.mesh.sub_pairs = self
                .sub_pair
                .iter()
                .map(|s| parse_sub_pair(s))
                .collect::<Result<_, _>>()?;
        }
        if let Some(v) = self.cr {
            cfg.mesh.contact_ratio = v;
        }
        if let Some(v) = self.zeta {
            cfg.mesh.damping_ratio = v;
        }
        if let Some(v) = self.damping_basis {
            cfg.mesh.damping_basis = match v {
                DampingBasisFlag::GearInertias => DampingBasis::GearInertias,
                DampingBasisFlag::SystemInertias => DampingBasis::SystemInertias,
            };
        }
        if let Some(v) = self.stiffness_model {
            cfg.mesh.stiffness_model = match v {
                StiffnessModelFlag::Rectangular => StiffnessModel::Rectangular,
                StiffnessModelFlag::Iso6336 => StiffnessModel::Iso6336,
                StiffnessModelFlag::ToothContact => StiffnessModel::ToothContact,
            };
        }
        if let Some(v) = self.damping_when {
            cfg.mesh.damping_when = match v {
                DampingWhenFlag::Always => DampingWhen::Always,
                DampingWhenFlag::InContact => DampingWhen::InContact,
            };
        }
        if let Some(v) = self.backlash_um {
            // Checked by the schema as gear.backlash_m (a NaN stays NaN and is refused there).
            cfg.gear.backlash_m = v * 1e-6;
        }
        if let Some(v) = self.torque {
            cfg.load.input_torque_n_m = v;
            cfg.load.load_torque_n_m = None;
        }
        if let Some(v) = self.k0 {
            cfg.mesh.mean_stiffness_n_m = v;
        }
        if let Some(s) = &self.fourier_terms {
            cfg.mesh.fourier_terms = if s == "exact" {
                0
            } else {
                match s.parse::<u32>() {
                    Ok(n) if n > 0 => n,
                    _ => {
                        return Err(ConfigError::out_of_range(
                            "--fourier-terms",
                            s,
                            format!(
                                "an integer in 1..={} or `exact`",
                                gearphase::params::MAX_FOURIER_TERMS
                            ),
                        )
                        .into())
                    }
                }
            };
        }
        self.protocol(&mut cfg.solver, &mut cfg.sweep);
        if cfg.mesh.stiffness_model != StiffnessModel::Rectangular {
            let given = [
                ("--cr", "mesh.contact_ratio", self.cr),
                ("--k0", "mesh.mean_stiffness_n_m", self.k0),
            ];
            if let Some((flag, field, Some(v))) = given.into_iter().find(|g| g.2.is_some()) {
                return Err(ConfigError::Geometry {
                    field: field.into(),
                    value: format!("{v}"),
                    reason: format!(
                        "{flag} does not apply with mesh.stiffness_model = {}: k0 and the \
                         contact ratio come from the gears' geometry (--stiffness-model \
                         rectangular takes them as given)",
                        cfg.mesh.stiffness_model.name()
                    ),
                }
                .into());
            }
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

/// A flag of the pair's model given with `--train` (a usage error: exit status 2).
#[derive(Debug, thiserror::Error)]
#[error(
    "{flag} is a flag of the pair's model, not taken with --train: the train file describes its \
     bodies and meshes (of the model flags, --solver, --dt, --discard and --average apply)"
)]
pub struct NotWithTrain {
    /// The flag.
    pub flag: &'static str,
}

impl ModelArgs {
    /// The gear train of `path` for a command given `--train FILE`: the file is the model, so
    /// the pair's model flags are refused (named); the solver and protocol flags (`--solver`,
    /// `--dt`, `--discard`, `--average`) override the file's `[solver]` and `[sweep]` tables.
    /// The train's warnings go to standard error.
    pub fn train_config(&self, path: &std::path::Path) -> anyhow::Result<TrainConfig> {
        let pair_only = [
            ("--config", self.config.is_some()),
            ("--gear", self.gear.is_some()),
            ("--sub-pair", !self.sub_pair.is_empty()),
            ("--cr", self.cr.is_some()),
            ("--zeta", self.zeta.is_some()),
            ("--damping-basis", self.damping_basis.is_some()),
            ("--damping-when", self.damping_when.is_some()),
            ("--backlash-um", self.backlash_um.is_some()),
            ("--torque", self.torque.is_some()),
            ("--k0", self.k0.is_some()),
            ("--fourier-terms", self.fourier_terms.is_some()),
        ];
        if let Some((flag, _)) = pair_only.iter().find(|(_, given)| *given) {
            return Err(NotWithTrain { flag }.into());
        }
        let text = read_config(path)?;
        let origin = path.display().to_string();
        let mut cfg = TrainConfig::from_toml_str(&text, &origin)?;
        self.protocol(&mut cfg.solver, &mut cfg.sweep);
        cfg.validate()?;
        for w in cfg.train.warnings() {
            eprintln!("warning: {origin}: {w}");
        }
        Ok(cfg)
    }
}

fn parse_sub_pair(s: &str) -> Result<SubPair, ConfigError> {
    let bad = || {
        ConfigError::out_of_range(
            "--sub-pair",
            format!("{s:?}"),
            "WIDTH_SHARE:CR:PHASE, e.g. 0.5:1.4:0",
        )
    };
    let parts: Vec<f64> = s
        .split(':')
        .map(|p| p.trim().parse::<f64>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    match parts.as_slice() {
        [w, cr, ph] => Ok(SubPair {
            width_share: *w,
            contact_ratio: *cr,
            phase: *ph,
        }),
        _ => Err(bad()),
    }
}
