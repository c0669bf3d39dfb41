//! One module per subcommand: its flags and help (a clap `Args` struct) and its `run`.
//! `main.rs` lists the commands and dispatches, one line each; the work of the studies lives in
//! the core, their files and figures in the modules beside this one (`trains`, `branch`,
//! `paper`, `scenario`, `plot`, `output`).

pub mod bench;
pub mod campbell;
pub mod compare;
pub mod continuation;
pub mod design;
pub mod modes;
pub mod paper;
pub mod params;
pub mod scenario;
pub mod stability;
pub mod ste;
pub mod sweep;
pub mod trace;

use clap::ValueEnum;
use gearphase::sweep::Direction;

/// Output formats of the study commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Comma-separated values with a header row.
    Csv,
    /// One JSON document with the configuration, derived quantities and results.
    Json,
}

/// A sweep's visiting order.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum DirectionFlag {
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

/// How a trace reaches its speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ApproachFlag {
    /// Start at the speed from static equilibrium.
    Direct,
    /// Sweep up through the grid's lower speeds first (the paper's Figs. 11 and 12).
    Up,
    /// Sweep down through the grid's higher speeds first.
    Down,
}
