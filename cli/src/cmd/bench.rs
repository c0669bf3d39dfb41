//! `gearphase bench`: one timed sweep.

use anyhow::Context;
use std::io::Write;
use std::time::Instant;

use crate::args::{self, ModelArgs};
use gearphase::sweep::{sweep_with_threads, Direction};
use gearphase::Simulation;

/// Time one sweep (default: 121 points, 500..6500 rpm step 50, paper defaults: 1.45e7 RK5
/// steps) and report ns per step and peak memory. On one thread unless --sweep-threads 2,
/// which overlaps each point's metrics with the next point's simulation, as `sweep` does.
#[derive(Debug, clap::Args)]
pub struct Args {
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
}

/// Runs the command.
pub fn run(a: Args) -> anyhow::Result<()> {
    let cfg = a.model.config()?;
    let grid = a.rpm.grid()?;
    gearphase::sweep::check_step_for_speed(&cfg, grid.max_rpm())?;
    let points = grid.rpm().len() as f64;
    let steps = points * (cfg.sweep.discard + cfg.sweep.average) as f64;
    let mut best = f64::INFINITY;
    let mut maps = 0;
    let mut stdout = std::io::stdout();
    for i in 0..a.repeat.max(1) {
        let mut sim = Simulation::new(&cfg)?;
        let t = Instant::now();
        let mut last = 0.0;
        sweep_with_threads(
            &mut sim,
            &grid,
            Direction::Up,
            usize::from(a.sweep_threads),
            |p, _| {
                last = p.rpm;
                Ok::<(), gearphase::SimError>(())
            },
        )
        .context("benchmark sweep")?;
        let s = t.elapsed().as_secs_f64();
        best = best.min(s);
        maps = sim.cached_step_maps();
        writeln!(
            stdout,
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
        stdout,
        "best: {best:.3} s, {:.1} ns/step, {:.2e} steps/s; peak RSS {}",
        best / steps * 1e9,
        steps / best,
        crate::output::peak_rss().unwrap_or_else(|| "unknown".into())
    )?;
    let st = Simulation::new(&cfg)?.model_arc();
    let st = st.stiffness();
    writeln!(
        stdout,
        "table: {} segments ({} a mesh cycle over a tooth period of {} cycles), {} distinct values, {} spring regions; RK5 maps cached at the end: {maps}",
        st.segments().len(),
        st.segments_per_cycle(),
        st.period_cycles(),
        st.value_count(),
        st.springs().map_or(0, |sp| sp.region_count()),
    )?;
    Ok(())
}
