//! Speed sweeps (section 4): step the speed up and/or down, carry the state from point to
//! point, discard a transient, then average the metrics of Eq. 7 and more.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::str::FromStr;
use std::sync::mpsc;
use std::sync::Arc;

use crate::error::{ConfigError, SimError};
use crate::model::Model;
use crate::params::{rpm_to_rad_s, Config};
use crate::sim::Simulation;
use crate::spectrum::{SpectrumWorkspace, Window};

/// Largest speed a grid may hold, rpm.
pub const MAX_RPM: f64 = 100_000.0;
/// Fewest solver steps per mesh period a sweep accepts.
pub const MIN_STEPS_PER_MESH_PERIOD: f64 = 10.0;

/// Order in which a sweep visits its grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Direction {
    /// Low to high speed.
    Up,
    /// High to low speed.
    Down,
    /// Up, then down again, continuing from the state at the top.
    Both,
}

impl Direction {
    /// Name used in files: `up` or `down` (`both` never labels a point).
    pub fn as_str(self) -> &'static str {
        match self {
            Direction::Up => "up",
            Direction::Down => "down",
            Direction::Both => "both",
        }
    }
}

/// A grid of input speeds, rpm, ascending.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeedGrid {
    rpm: Vec<f64>,
}

impl SpeedGrid {
    /// `from..=to` in steps of `step` rpm, both ends included; `from == to` is one point.
    pub fn range(from: f64, to: f64, step: f64) -> Result<SpeedGrid, ConfigError> {
        let field = "rpm";
        for (what, v) in [("FROM", from), ("TO", to)] {
            if !v.is_finite() || !(0.0..=MAX_RPM).contains(&v) {
                return Err(ConfigError::out_of_range(
                    format!("{field} {what}"),
                    v,
                    format!("[0, {MAX_RPM}] rpm"),
                ));
            }
        }
        if to < from {
            return Err(ConfigError::out_of_range(
                field,
                format!("{from}:{to}"),
                "FROM <= TO (grids are listed low to high; --direction sets the order)",
            ));
        }
        if from == to {
            return Ok(SpeedGrid { rpm: vec![from] });
        }
        if !step.is_finite() || step <= 0.0 {
            return Err(ConfigError::out_of_range(
                format!("{field} STEP"),
                step,
                "> 0 rpm",
            ));
        }
        let n = (to - from) / step;
        let whole = n.round();
        if (n - whole).abs() > 1e-6 * whole.max(1.0) {
            return Err(ConfigError::out_of_range(
                format!("{field} STEP"),
                step,
                format!(
                    "a step that divides TO - FROM = {} rpm into whole steps",
                    to - from
                ),
            ));
        }
        if whole > 1e6 {
            return Err(ConfigError::out_of_range(
                format!("{field} STEP"),
                step,
                "at most 1e6 points in a grid",
            ));
        }
        let count = whole as usize + 1;
        let rpm = (0..count)
            .map(|i| {
                if i + 1 == count {
                    to
                } else {
                    from + i as f64 * step
                }
            })
            .collect();
        Ok(SpeedGrid { rpm })
    }

    /// A grid from explicit speeds (sorted ascending, each in [0, MAX_RPM]).
    pub fn from_points(mut rpm: Vec<f64>) -> Result<SpeedGrid, ConfigError> {
        if rpm.is_empty() {
            return Err(ConfigError::out_of_range("rpm", "[]", "at least one speed"));
        }
        for &v in &rpm {
            if !v.is_finite() || !(0.0..=MAX_RPM).contains(&v) {
                return Err(ConfigError::out_of_range(
                    "rpm",
                    v,
                    format!("[0, {MAX_RPM}] rpm"),
                ));
            }
        }
        rpm.sort_by(f64::total_cmp);
        Ok(SpeedGrid { rpm })
    }

    /// The speeds, ascending, rpm.
    pub fn rpm(&self) -> &[f64] {
        &self.rpm
    }

    /// Highest speed, rpm.
    pub fn max_rpm(&self) -> f64 {
        *self.rpm.last().unwrap_or(&0.0)
    }

    /// The speeds in visiting order for `direction`, each with its direction label.
    pub fn schedule(&self, direction: Direction) -> Vec<(Direction, f64)> {
        let up = self.rpm.iter().map(|&r| (Direction::Up, r));
        let down = self.rpm.iter().rev().map(|&r| (Direction::Down, r));
        match direction {
            Direction::Up => up.collect(),
            Direction::Down => down.collect(),
            Direction::Both => up.chain(down).collect(),
        }
    }
}

impl FromStr for SpeedGrid {
    type Err = ConfigError;
    /// `FROM:TO:STEP`, `FROM:TO` (TO - FROM must then be the step, two points) or `RPM`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let parts: Vec<&str> = s.split(':').collect();
        let num = |p: &str| -> Result<f64, ConfigError> {
            p.trim().parse::<f64>().map_err(|_| {
                ConfigError::out_of_range(
                    "rpm",
                    format!("{s:?}"),
                    "FROM:TO:STEP in rpm, e.g. 500:6500:50",
                )
            })
        };
        match parts.as_slice() {
            [one] => {
                let v = num(one)?;
                SpeedGrid::range(v, v, 1.0)
            }
            [a, b, c] => SpeedGrid::range(num(a)?, num(b)?, num(c)?),
            _ => Err(ConfigError::out_of_range(
                "rpm",
                format!("{s:?}"),
                "FROM:TO:STEP in rpm, e.g. 500:6500:50 (or a single speed)",
            )),
        }
    }
}

/// Checks that the solver step resolves the mesh period at `max_rpm`.
pub fn check_step_for_speed(cfg: &Config, max_rpm: f64) -> Result<(), ConfigError> {
    let fm = f64::from(cfg.gear.teeth_pinion) * max_rpm / 60.0;
    let h = cfg.solver.step_s;
    if fm * h * MIN_STEPS_PER_MESH_PERIOD > 1.0 {
        return Err(ConfigError::out_of_range(
            "solver.step_s",
            h,
            format!(
                "at most {:.3e} s: {MIN_STEPS_PER_MESH_PERIOD} steps per mesh period at {max_rpm} rpm (f_m = {fm:.1} Hz)",
                1.0 / (fm * MIN_STEPS_PER_MESH_PERIOD)
            ),
        ));
    }
    Ok(())
}

/// Metrics at one speed of a sweep, over the averaging window. Lengths in m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointResult {
    /// `up` or `down`.
    pub direction: Direction,
    /// Input speed, rpm.
    pub rpm: f64,
    /// RDTE, Eq. 7: RMS of the DTE samples (includes the backlash offset b), m.
    pub rdte_m: f64,
    /// ODTE, Eq. 7: RMS of successive sample differences, m.
    pub odte_m: f64,
    /// ODTE / dt: an RMS DTE rate, m/s.
    pub odte_rate_m_s: f64,
    /// RMS of x - mean(x): the vibration, m.
    pub dte_rms_ac_m: f64,
    /// Peak-to-peak DTE, m.
    pub dte_p2p_m: f64,
    /// Smallest DTE sample, m.
    pub dte_min_m: f64,
    /// Largest DTE sample, m.
    pub dte_max_m: f64,
    /// Mean DTE, m.
    pub dte_mean_m: f64,
    /// Mean of k(t) over the window, N/m.
    pub mean_stiffness_n_m: f64,
    /// Mean of k(t) counted only while in contact (|x| > b), N/m.
    pub contact_mean_stiffness_n_m: f64,
    /// Fraction of samples with the teeth separated (|x| <= b).
    pub separated_fraction: f64,
    /// Fraction of samples in back-side contact (x < -b).
    pub back_side_fraction: f64,
    /// Frequency of the largest spectral peak of x, in mesh orders (f / f_m); `None` at 0 rpm
    /// or without oscillation.
    pub dominant_order: Option<f64>,
}

/// Column names of the CSV form of [`PointResult`], in order.
pub const POINT_COLUMNS: &[&str] = &[
    "direction",
    "rpm",
    "rdte_m",
    "odte_m",
    "odte_rate_m_s",
    "dte_rms_ac_m",
    "dte_p2p_m",
    "dte_min_m",
    "dte_max_m",
    "dte_mean_m",
    "mean_stiffness_n_m",
    "contact_mean_stiffness_n_m",
    "separated_fraction",
    "back_side_fraction",
    "dominant_order",
];

/// Sums, extremes and the squared increments of a sample record, in one pass.
struct Moments {
    mean: f64,
    /// Mean of the squares.
    mean_sq: f64,
    /// Variance about the mean.
    variance: f64,
    min: f64,
    max: f64,
    /// Sum of squared differences of consecutive samples, the first taken from `before`.
    sum_dx2: f64,
}

/// Lanes of the accumulators: independent sums that the compiler can keep in vector registers
/// (a single running sum is bound by the latency of one addition per sample).
const LANES: usize = 8;

impl Moments {
    /// The moments of `xs` (not empty). The variance is accumulated about the first sample,
    /// which lies within the signal's range of its mean, so the shift loses nothing to
    /// cancellation.
    fn of(xs: &[f64], before: f64) -> Moments {
        let c = xs[0];
        let mut sum = [0.0; LANES];
        let mut sq = [0.0; LANES];
        let mut dsq = [0.0; LANES];
        let mut dx2 = [0.0; LANES];
        let mut lo = [f64::INFINITY; LANES];
        let mut hi = [f64::NEG_INFINITY; LANES];
        let mut prev = before;
        let mut chunks = xs.chunks_exact(LANES);
        for ch in &mut chunks {
            let mut p = [0.0; LANES];
            p[0] = prev;
            p[1..].copy_from_slice(&ch[..LANES - 1]);
            for l in 0..LANES {
                let x = ch[l];
                let d = x - c;
                sum[l] += d;
                dsq[l] += d * d;
                sq[l] += x * x;
                let dx = x - p[l];
                dx2[l] += dx * dx;
                lo[l] = if x < lo[l] { x } else { lo[l] };
                hi[l] = if x > hi[l] { x } else { hi[l] };
            }
            prev = ch[LANES - 1];
        }
        for &x in chunks.remainder() {
            let d = x - c;
            sum[0] += d;
            dsq[0] += d * d;
            sq[0] += x * x;
            dx2[0] += (x - prev) * (x - prev);
            lo[0] = lo[0].min(x);
            hi[0] = hi[0].max(x);
            prev = x;
        }
        let n = xs.len() as f64;
        let mean_d = sum.iter().sum::<f64>() / n;
        Moments {
            mean: c + mean_d,
            mean_sq: sq.iter().sum::<f64>() / n,
            variance: (dsq.iter().sum::<f64>() / n - mean_d * mean_d).max(0.0),
            min: lo.iter().fold(f64::INFINITY, |a, &b| a.min(b)),
            max: hi.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b)),
            sum_dx2: dx2.iter().sum(),
        }
    }
}

/// What the simulation side of one point hands to its metrics: the averaged samples and the
/// sums taken while sampling.
pub(crate) struct RawPoint {
    pub(crate) direction: Direction,
    pub(crate) rpm: f64,
    /// Mesh frequency, Hz.
    pub(crate) fm: f64,
    /// Sample interval, s.
    pub(crate) h: f64,
    /// DTE just before the first sample, m.
    pub(crate) x_before: f64,
    pub(crate) sum_k: f64,
    pub(crate) sum_kc: f64,
    pub(crate) n_sep: usize,
    pub(crate) n_back: usize,
    pub(crate) samples: Vec<f64>,
}

/// Runs the sweep protocol at one speed on `sim`: set the speed, discard, sample (into
/// `samples`, cleared first).
fn simulate_point(
    sim: &mut Simulation,
    direction: Direction,
    rpm: f64,
    mut samples: Vec<f64>,
) -> Result<RawPoint, SimError> {
    let cfg = sim.model().config();
    let (discard, average) = (cfg.sweep.discard, cfg.sweep.average);
    let h = cfg.solver.step_s;
    let b = sim.model().half_backlash_m();
    sim.set_speed_rad_s(rpm_to_rad_s(rpm))?;
    sim.advance_steps(discard)?;
    samples.clear();
    let x_before = sim.state().dte_m;
    let (mut sum_k, mut sum_kc) = (0.0, 0.0);
    let (mut n_sep, mut n_back) = (0usize, 0usize);
    if sim.model().stiffness().springs().is_some() {
        // Teeth that differ: contact is the pairs' (each about its own error), not |x| <= b.
        for _ in 0..average {
            sim.step()?;
            let (k, contact) = sim.mesh_contact();
            let sep = usize::from(contact == crate::model::Contact::Separated);
            sum_k += k;
            sum_kc += k * (1 - sep) as f64;
            n_sep += sep;
            n_back += usize::from(contact == crate::model::Contact::BackSide);
            samples.push(sim.state().dte_m);
        }
    } else {
        sim.sample_into(average, &mut samples, |xs, k| {
            let (mut sep, mut back) = (0usize, 0usize);
            for &x in xs {
                sep += usize::from(x.abs() <= b);
                back += usize::from(x < -b);
            }
            sum_k += k * xs.len() as f64;
            sum_kc += k * (xs.len() - sep) as f64;
            n_sep += sep;
            n_back += back;
        })?;
    }
    Ok(RawPoint {
        direction,
        rpm,
        fm: sim.mesh_frequency_hz(),
        h,
        x_before,
        sum_k,
        sum_kc,
        n_sep,
        n_back,
        samples,
    })
}

/// The metrics of one point from its samples (the FFT of the dominant order included).
pub(crate) fn finish_point(raw: &RawPoint, spectrum: &mut SpectrumWorkspace) -> PointResult {
    let xs = &raw.samples;
    let n = xs.len() as f64;
    let h = raw.h;
    let m = Moments::of(xs, raw.x_before);
    let (mean, rdte, ac) = (m.mean, m.mean_sq.sqrt(), m.variance.sqrt());
    let odte = (m.sum_dx2 / n).sqrt();
    let dominant_order = if raw.fm > 0.0 && ac > 0.0 {
        spectrum
            .dominant_frequency_hz(xs, h, Window::Hann)
            .map(|f| f / raw.fm)
    } else {
        None
    };
    PointResult {
        direction: raw.direction,
        rpm: raw.rpm,
        rdte_m: rdte,
        odte_m: odte,
        odte_rate_m_s: odte / h,
        dte_rms_ac_m: ac,
        dte_p2p_m: m.max - m.min,
        dte_min_m: m.min,
        dte_max_m: m.max,
        dte_mean_m: mean,
        mean_stiffness_n_m: raw.sum_k / n,
        contact_mean_stiffness_n_m: raw.sum_kc / n,
        separated_fraction: raw.n_sep as f64 / n,
        back_side_fraction: raw.n_back as f64 / n,
        dominant_order,
    }
}

/// Sweeps `sim` over `grid` in `direction`, calling `on_point` with each point as soon as it is
/// done (so results stream and memory stays flat). The state carries over from point to point;
/// `on_point` may stop the sweep by returning an error. Uses [`default_sweep_threads`].
pub fn sweep_with<E: From<SimError>>(
    sim: &mut Simulation,
    grid: &SpeedGrid,
    direction: Direction,
    mut on_point: impl FnMut(PointResult) -> Result<(), E>,
) -> Result<(), E> {
    sweep_with_samples(sim, grid, direction, |p, _| on_point(p))
}

/// As [`sweep_with`], also handing `on_point` the averaged DTE samples of each point (one every
/// solver step), e.g. for spectra.
pub fn sweep_with_samples<E: From<SimError>>(
    sim: &mut Simulation,
    grid: &SpeedGrid,
    direction: Direction,
    on_point: impl FnMut(PointResult, &[f64]) -> Result<(), E>,
) -> Result<(), E> {
    sweep_with_threads(sim, grid, direction, default_sweep_threads(), on_point)
}

/// Threads one sweep uses unless told: two (see [`sweep_with_threads`]) when the machine has
/// them and the sweep is not itself one of many run in parallel (on a rayon worker, as in
/// [`sweep_many`]), otherwise one.
pub fn default_sweep_threads() -> usize {
    if rayon::current_thread_index().is_some() {
        1
    } else {
        std::thread::available_parallelism().map_or(1, |n| n.get().min(2))
    }
}

/// As [`sweep_with_samples`] on `threads` threads. With one, each point is simulated and then
/// measured. With two (or more), the metrics of a finished point (moments and the FFT of its
/// dominant order) are computed, and `on_point` called, on the calling thread while the
/// simulation goes on to the next points on a second one (at most two points ahead). Either
/// way the results are the same, bit for bit, and arrive in visiting order.
pub fn sweep_with_threads<E: From<SimError>>(
    sim: &mut Simulation,
    grid: &SpeedGrid,
    direction: Direction,
    threads: usize,
    mut on_point: impl FnMut(PointResult, &[f64]) -> Result<(), E>,
) -> Result<(), E> {
    check_step_for_speed(sim.model().config(), grid.max_rpm()).map_err(SimError::from)?;
    let average = sim.model().config().sweep.average as usize;
    let schedule = grid.schedule(direction);
    let mut spectrum = SpectrumWorkspace::default();
    if threads < 2 || schedule.len() < 2 {
        let mut samples = Vec::with_capacity(average);
        for (dir, rpm) in schedule {
            let raw = simulate_point(sim, dir, rpm, samples)?;
            on_point(finish_point(&raw, &mut spectrum), &raw.samples)?;
            samples = raw.samples;
        }
        return Ok(());
    }
    std::thread::scope(|scope| {
        let (points_tx, points_rx) = mpsc::sync_channel::<Result<RawPoint, SimError>>(1);
        let (spare_tx, spare_rx) = mpsc::channel::<Vec<f64>>();
        scope.spawn(move || {
            for (dir, rpm) in schedule {
                let samples = spare_rx
                    .try_recv()
                    .unwrap_or_else(|_| Vec::with_capacity(average));
                let raw = simulate_point(sim, dir, rpm, samples);
                let failed = raw.is_err();
                // A closed channel means the receiving side stopped: stop too.
                if points_tx.send(raw).is_err() || failed {
                    return;
                }
            }
        });
        // Returning (on an error) drops the receiver, which ends the simulating thread.
        for raw in points_rx {
            let raw = raw?;
            on_point(finish_point(&raw, &mut spectrum), &raw.samples)?;
            // The simulating thread may have finished: then the buffer is not needed.
            let _ = spare_tx.send(raw.samples);
        }
        Ok(())
    })
}

/// Sweeps a fresh simulation of `cfg` (from static equilibrium) and collects the points.
pub fn sweep(
    cfg: &Config,
    grid: &SpeedGrid,
    direction: Direction,
) -> Result<Vec<PointResult>, SimError> {
    let mut sim = Simulation::new(cfg)?;
    let mut out = Vec::new();
    sweep_with(&mut sim, grid, direction, |p| {
        out.push(p);
        Ok::<(), SimError>(())
    })?;
    Ok(out)
}

/// Spectra to keep per point of a sweep: amplitude on a uniform mesh-order axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OrderAxis {
    /// Highest mesh order kept.
    pub max_order: f64,
    /// Number of order bins from 0 to `max_order`.
    pub bins: usize,
}

impl OrderAxis {
    /// The largest amplitude of the Hann-windowed spectrum of `xs` (sampled every `h` s) in
    /// each order bin of mesh frequency `fm` Hz (all zero at `fm = 0`), m.
    pub fn bin(&self, ws: &mut SpectrumWorkspace, xs: &[f64], h: f64, fm: f64) -> Vec<f64> {
        let mut bins = vec![0.0; self.bins];
        if fm > 0.0 {
            let sp = ws.spectrum(xs, h, Window::Hann);
            for (f, a) in sp.frequency_hz.iter().zip(&sp.amplitude) {
                let i = (f / fm / self.max_order * self.bins as f64) as usize;
                if i < self.bins {
                    bins[i] = f64::max(bins[i], *a);
                }
            }
        }
        bins
    }

    /// The bin centres, mesh orders.
    pub fn orders(&self) -> Vec<f64> {
        (0..self.bins)
            .map(|i| (i as f64 + 0.5) * self.max_order / self.bins as f64)
            .collect()
    }
}

/// One sweep curve of a parallel study.
#[derive(Debug, Clone)]
pub struct SweepJob {
    /// A label for the curve (e.g. `normal CR 1.75`).
    pub label: String,
    /// The model configuration.
    pub config: Config,
    /// Speeds.
    pub grid: SpeedGrid,
    /// Order of the speeds.
    pub direction: Direction,
    /// Keep each point's DTE spectrum on this order axis (for waterfall maps).
    pub spectra: Option<OrderAxis>,
}

impl SweepJob {
    /// Number of speed points this job computes.
    pub fn points(&self) -> usize {
        self.grid.schedule(self.direction).len()
    }
}

/// What a sweep job produced: every point computed, and the error that stopped it, if any.
#[derive(Debug, Clone)]
pub struct SweepOutcome {
    /// Points in visiting order (all of them, or those before a failure).
    pub points: Vec<PointResult>,
    /// Per point, the largest spectral amplitude in each order bin, m (when asked for).
    pub spectra: Vec<Vec<f64>>,
    /// Why the sweep stopped early.
    pub error: Option<SimError>,
}

/// Runs independent sweep curves in parallel across cores (each curve is sequential by
/// nature). `progress` is called once per finished point, from any thread. Outcomes come back
/// in job order; a curve that fails keeps the points it computed.
pub fn sweep_many(jobs: &[SweepJob], progress: &(dyn Fn() + Sync)) -> Vec<SweepOutcome> {
    jobs.par_iter()
        .map(|job| {
            let mut out = SweepOutcome {
                points: Vec::with_capacity(job.points()),
                spectra: Vec::new(),
                error: None,
            };
            let mut sim = match Model::new(&job.config) {
                Ok(m) => Simulation::from_model(Arc::new(m)),
                Err(e) => {
                    out.error = Some(e.into());
                    return out;
                }
            };
            let h = job.config.solver.step_s;
            let mut ws = SpectrumWorkspace::default();
            let res = sweep_with_samples(&mut sim, &job.grid, job.direction, |p, xs| {
                if let Some(axis) = job.spectra {
                    let fm = f64::from(job.config.gear.teeth_pinion) * p.rpm / 60.0;
                    out.spectra.push(axis.bin(&mut ws, xs, h, fm));
                }
                out.points.push(p);
                progress();
                Ok::<(), SimError>(())
            });
            out.error = res.err();
            out
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_parsing() {
        let g: SpeedGrid = "500:6500:50".parse().unwrap();
        assert_eq!(g.rpm().len(), 121);
        assert_eq!(g.rpm()[0], 500.0);
        assert_eq!(*g.rpm().last().unwrap(), 6500.0);
        let g: SpeedGrid = "3000:3000:50".parse().unwrap();
        assert_eq!(g.rpm(), &[3000.0]);
        let g: SpeedGrid = "1565".parse().unwrap();
        assert_eq!(g.rpm(), &[1565.0]);
        assert!("6500:500:50"
            .parse::<SpeedGrid>()
            .unwrap_err()
            .to_string()
            .contains("FROM <= TO"));
        assert!("500:6500:70"
            .parse::<SpeedGrid>()
            .unwrap_err()
            .to_string()
            .contains("whole steps"));
        assert!("500:x:50".parse::<SpeedGrid>().is_err());
        assert!("-5:10:5".parse::<SpeedGrid>().is_err());
        assert!("0:10:0".parse::<SpeedGrid>().is_err());
        let both = "1:3:1"
            .parse::<SpeedGrid>()
            .unwrap()
            .schedule(Direction::Both);
        let rpms: Vec<f64> = both.iter().map(|p| p.1).collect();
        assert_eq!(rpms, vec![1.0, 2.0, 3.0, 3.0, 2.0, 1.0]);
    }

    /// The one-pass moments equal the textbook two-pass sums (1e-13 relative) on a record with
    /// a large offset, an odd length and spikes.
    #[test]
    fn moments_in_one_pass() {
        let xs: Vec<f64> = (0..20_003)
            .map(|i| {
                let t = i as f64 * 1e-5;
                2.03e-4
                    + 1e-6 * (2.0 * std::f64::consts::PI * 2500.0 * t).sin()
                    + if i % 997 == 0 { 4e-6 } else { 0.0 }
            })
            .collect();
        let before = 2.02e-4;
        let m = Moments::of(&xs, before);
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
        let sq = xs.iter().map(|x| x * x).sum::<f64>() / n;
        let mut prev = before;
        let dx2: f64 = xs
            .iter()
            .map(|&x| {
                let d = x - prev;
                prev = x;
                d * d
            })
            .sum();
        // The sequential reference sums are good to n eps = 2.2e-12 (relative), the two-pass
        // variance too.
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        assert!(rel(m.mean, mean) < 3e-12);
        assert!(rel(m.mean_sq, sq) < 3e-12);
        assert!(rel(m.sum_dx2, dx2) < 3e-12);
        assert!(rel(m.variance, var) < 3e-12, "{:e}", rel(m.variance, var));
        let (lo, hi) = xs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        assert_eq!((m.min, m.max), (lo, hi));
    }

    /// One or two threads: the same points bit for bit, in order, with the same samples and
    /// the same final state; an error from `on_point` or a divergence stops both after the same
    /// points.
    #[test]
    fn two_threads_give_the_same_sweep() {
        use crate::params::Method;
        let mut cfg = Config::default();
        cfg.sweep.discard = 5_000;
        cfg.sweep.average = 2_000;
        let grid = SpeedGrid::range(1000.0, 4000.0, 250.0).unwrap();
        for method in [Method::Rk5, Method::Exact] {
            cfg.solver.method = method;
            let run = |threads: usize, stop_after: usize| {
                let mut sim = Simulation::new(&cfg).unwrap();
                let mut seen = Vec::new();
                let res = sweep_with_threads(&mut sim, &grid, Direction::Both, threads, |p, xs| {
                    seen.push((p, xs.to_vec()));
                    if seen.len() == stop_after {
                        Err(SimError::BadInput {
                            name: "stop",
                            value: 0.0,
                            reason: "enough".into(),
                        })
                    } else {
                        Ok(())
                    }
                });
                (res.is_ok(), seen, *sim.state())
            };
            let one = run(1, usize::MAX);
            assert!(one.0 && one.1.len() == 2 * grid.rpm().len());
            assert_eq!(one, run(2, usize::MAX), "{method:?}");
            let (ok, seen, _) = run(2, 5);
            assert!(!ok && seen.len() == 5);
            assert_eq!(seen, run(1, 5).1);
        }
        // No damping, no backlash, at the f_m = 2 f_n parametric resonance: the second point
        // diverges.
        cfg.mesh.damping_ratio = 0.0;
        cfg.gear.backlash_m = 0.0;
        let resonance = cfg.derived().parametric_resonance_rpm;
        let grid = SpeedGrid::from_points(vec![1000.0, resonance, resonance + 100.0]).unwrap();
        for threads in [1, 2] {
            let mut sim = Simulation::new(&cfg).unwrap();
            let mut points = 0;
            let res = sweep_with_threads(&mut sim, &grid, Direction::Up, threads, |_, _| {
                points += 1;
                Ok::<(), SimError>(())
            });
            assert!(matches!(res, Err(SimError::Diverged { .. })), "{res:?}");
            assert_eq!(points, 1);
        }
    }
}
