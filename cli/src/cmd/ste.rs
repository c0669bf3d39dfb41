//! `gearphase ste`: the loaded static transmission error over one tooth period, per load.

use std::path::PathBuf;

use crate::args::ModelArgs;
use crate::output::Output;
use gearphase::ste::{static_transmission_error, MAX_LOADS};
use gearphase::ConfigError;
use plotters::prelude::IntoDrawingArea;

/// The loaded static transmission error (STE): the DTE less the backlash under a steady
/// pinion torque, position by position over one tooth period (the pairs in contact as parallel
/// springs, each touching at its own unloaded error: relief, wear, pitch errors, runout), for
/// a list of torques, and its peak-to-peak per torque (the Harris map). Tip relief designed
/// for a load flattens the curve at that load.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
STE columns: torque_n_m,force_n,phase_start_cycles,phase_end_cycles,ste_m (one row per
interval of the mesh table over the tooth period, the STE constant on it; NaN where no pair is
in contact). Map columns: torque_n_m,force_n,ste_peak_to_peak_m,ste_mean_m.

Examples: gearphase ste --torque 50:500:25 --map harris.csv --plot harris.png
          gearphase ste --config examples/faults/tip-relief.toml --torque 100,200,300")]
pub struct Args {
    /// Pinion torques, N m: FROM:TO:STEP or a comma-separated list (each > 0).
    #[arg(
        long,
        allow_hyphen_values = true,
        value_name = "N_M",
        default_value = "50:500:50"
    )]
    torque: String,
    /// STE output file (CSV); standard output if absent.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Also write the peak-to-peak per torque (the Harris map, CSV) to this file.
    #[arg(long, value_name = "FILE")]
    map: Option<PathBuf>,
    /// Also draw the curves and the map (FILE.png and FILE.svg).
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    /// No progress or summary on standard error.
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    model: ModelArgs,
}

/// The torques of `--torque`: FROM:TO:STEP (inclusive, STEP > 0) or a list.
fn torques(text: &str) -> Result<Vec<f64>, ConfigError> {
    let bad = |why: &str| ConfigError::out_of_range("--torque", text, why.to_string());
    let num = |s: &str| -> Result<f64, ConfigError> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad("numbers, FROM:TO:STEP or a comma-separated list, N m"))
    };
    if text.contains(':') {
        let parts: Vec<&str> = text.split(':').collect();
        if parts.len() != 3 {
            return Err(bad("FROM:TO:STEP, N m"));
        }
        let (from, to, step) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
        if step <= 0.0 || to < from {
            return Err(bad("FROM <= TO and STEP > 0"));
        }
        let n = ((to - from) / step + 1e-9).floor() + 1.0;
        if n > MAX_LOADS as f64 {
            return Err(bad(&format!("at most {MAX_LOADS} torques")));
        }
        Ok((0..n as usize).map(|i| from + step * i as f64).collect())
    } else {
        let v: Result<Vec<f64>, _> = text.split(',').map(num).collect();
        let v = v?;
        if v.len() > MAX_LOADS {
            return Err(bad(&format!("at most {MAX_LOADS} torques")));
        }
        Ok(v)
    }
}

/// Runs the command.
pub fn run(a: Args) -> anyhow::Result<()> {
    let cfg = a.model.config()?;
    let loads = torques(&a.torque)?;
    let mut sink = Output::create(a.out.as_deref())?;
    let map_sink = a
        .map
        .as_deref()
        .map(|p| Output::create(Some(p)))
        .transpose()?;
    let curves = match static_transmission_error(&cfg, &loads) {
        Ok(c) => c,
        Err(e) => {
            sink.discard();
            if let Some(s) = map_sink {
                s.discard();
            }
            return Err(e.into());
        }
    };
    let res = (|| -> anyhow::Result<()> {
        let mut w = csv::Writer::from_writer(sink.writer());
        w.write_record([
            "torque_n_m",
            "force_n",
            "phase_start_cycles",
            "phase_end_cycles",
            "ste_m",
        ])?;
        for c in &curves {
            for i in 0..c.ste_m.len() {
                w.write_record(&[
                    c.torque_n_m.to_string(),
                    c.force_n.to_string(),
                    c.phase_cycles[i].to_string(),
                    c.phase_end_cycles[i].to_string(),
                    c.ste_m[i].to_string(),
                ])?;
            }
        }
        w.flush()?;
        Ok(())
    })();
    sink.finish(res)?;
    if let Some(mut sink) = map_sink {
        let res = (|| -> anyhow::Result<()> {
            let mut w = csv::Writer::from_writer(sink.writer());
            w.write_record(["torque_n_m", "force_n", "ste_peak_to_peak_m", "ste_mean_m"])?;
            for c in &curves {
                w.write_record(&[
                    c.torque_n_m.to_string(),
                    c.force_n.to_string(),
                    c.peak_to_peak_m.to_string(),
                    c.mean_m.to_string(),
                ])?;
            }
            w.flush()?;
            Ok(())
        })();
        sink.finish(res)?;
    }
    if let Some(p) = &a.plot {
        crate::plot::init_fonts()?;
        let stem = crate::branch::stem_of(p);
        crate::render!(&stem, (1500, 520), |root| crate::plot::ste_figure(
            &root, &curves
        ))?;
        if !a.quiet {
            eprintln!("gearphase: wrote {}", stem.with_extension("png").display());
        }
    }
    if !a.quiet {
        if let Some(best) = curves
            .iter()
            .min_by(|x, y| x.peak_to_peak_m.total_cmp(&y.peak_to_peak_m))
        {
            eprintln!(
                "gearphase: smallest STE peak-to-peak {:.3} µm at {} N m",
                best.peak_to_peak_m * 1e6,
                best.torque_n_m
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::torques;

    #[test]
    fn torque_lists_and_ranges() {
        assert_eq!(torques("50:150:50").unwrap(), vec![50.0, 100.0, 150.0]);
        assert_eq!(torques("10,20.5").unwrap(), vec![10.0, 20.5]);
        for bad in [
            "",
            "1:2",
            "5:1:1",
            "1:2:0",
            "a",
            "1,,2",
            "1:1e9:1e-3",
            "nan",
        ] {
            let e = torques(bad).unwrap_err();
            assert_eq!(e.field(), Some("--torque"), "{bad}");
        }
    }
}
