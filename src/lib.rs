//! # gearphase
//!
//! Torsional vibration of a spur gear pair with time-varying rectangular mesh stiffness,
//! backlash and mesh damping, and of its "phasing gear" remedy: a second, half-pitch-phased
//! pair of half-width gears that cancels most of the stiffness variation.
//!
//! The model is the paper's (see `docs/MODEL.md` for how it is read):
//! - [`schema`]: the one parameter schema (path, unit, range, description, live flag of every
//!   field) that validation, the FMU's variables and the ROS 2 node's parameters all read;
//! - [`params`]: Table 1 and section 4 as one validated [`Config`], and the derived quantities;
//! - [`geometry`]: the involute geometry of the pair (radii, path of contact, contact ratios)
//!   and its ISO 6336-1 method B mesh stiffness;
//! - [`tooth_contact`]: the stiffness of tooth pairs along the path of contact by the potential
//!   energy method, summed over pairs and slices of a (helical) face width;
//! - [`stiffness`]: the rectangular stiffness of the normal gear, Eq. 1 for the phasing gear and
//!   general sub-pairs, driven by s(t) of Eq. 6 (L Fourier terms or the exact sawtooth);
//! - [`model`]: Eq. 3 with backlash (Eq. 4) and damping (Eq. 5);
//! - [`rk5`]: the fixed-step fifth-order Runge-Kutta stepper;
//! - [`sim`]: a [`Simulation`] that advances by any interval, for batch runs, co-simulation
//!   and real-time loops alike;
//! - [`sweep`]: the up/down speed sweeps of section 4 with the metrics of Eq. 7;
//! - [`trace`] and [`spectrum`]: time traces, phase planes and spectra (Figs. 11, 12);
//! - [`train`]: gear trains (bodies, shafts, meshes, boundary laws): modes, Campbell diagrams,
//!   time simulation and sweeps with per-mesh metrics; the pair is the
//!   smallest train;
//! - [`compare`]: the paper's pair against phasing, stepped and helical gears, all with
//!   tooth-contact stiffness (`gearphase compare`);
//! - [`mod@reference`]: closed-form solutions the tests and benchmarks check against;
//! - [`files`]: the one reader of user-named files (regular files only, capped), the core's
//!   only I/O.
//!
//! ```
//! use gearphase::{Config, SpeedGrid, Direction, sweep::sweep};
//! let mut cfg = Config::default();           // the paper's reference parameters
//! cfg.sweep.discard = 2_000;                 // a short run for the example
//! cfg.sweep.average = 1_000;
//! let grid: SpeedGrid = "3000:3100:100".parse().unwrap();
//! let points = sweep(&cfg, &grid, Direction::Up).unwrap();
//! assert_eq!(points.len(), 2);
//! assert!(points[0].rdte_m > 2.0e-4);        // DTE carries the backlash offset b = 200 µm
//! ```

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod analysis;
pub mod compare;
pub mod error;
pub mod files;
pub mod geometry;

pub mod model;
pub mod paper;
pub mod params;
pub mod periodic;
pub mod reference;
pub mod rk5;
pub mod scenario;
pub mod schema;
pub mod sim;
pub mod spectrum;
pub mod ste;
pub mod stiffness;
pub mod sweep;
pub mod teeth;
pub mod tooth_contact;
pub mod trace;
pub mod train;

pub use error::{ConfigError, SimError};
pub use model::{Contact, Model};
pub use params::Config;
pub use sim::{Inputs, Outputs, Simulation, State};
pub use sweep::{Direction, PointResult, SpeedGrid};
