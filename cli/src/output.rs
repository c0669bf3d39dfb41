//! Output files written atomically, and the `params` table.

use anyhow::Context;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use gearphase::schema::Choice;
use gearphase::stiffness::MeshStiffness;
use gearphase::{Config, ConfigError};

/// Standard output, or a file written under a unique temporary name in the destination's
/// directory (created exclusively, so two runs never share it and no existing file or link is
/// followed) and renamed into place only when everything succeeded: the final file is always
/// one run's whole output, and a failed run leaves its partial results under their temporary
/// name, never a truncated `FILE`. A destination that exists and is not a regular file
/// (`/dev/null`, a FIFO, a terminal) is written in place: renaming over it would replace the
/// device. A destination that is a directory is bad input, found before any work.
pub enum Output {
    Stdout(BufWriter<std::io::Stdout>),
    Special(BufWriter<File>),
    File {
        w: BufWriter<tempfile::NamedTempFile>,
        dest: PathBuf,
    },
}

impl Output {
    pub fn create(path: Option<&Path>) -> anyhow::Result<Output> {
        Self::create_for("--out", path)
    }

    /// [`Output::create`] for the file of option `flag` (named in its errors).
    pub fn create_for(flag: &str, path: Option<&Path>) -> anyhow::Result<Output> {
        match path {
            None => Ok(Output::Stdout(BufWriter::new(std::io::stdout()))),
            Some(dest) if std::fs::metadata(dest).is_ok_and(|m| !m.is_file() && !m.is_dir()) => {
                let f = std::fs::OpenOptions::new()
                    .write(true)
                    .open(dest)
                    .with_context(|| format!("cannot open {}", dest.display()))?;
                Ok(Output::Special(BufWriter::new(f)))
            }
            Some(dest) if dest.is_dir() || dest.as_os_str().to_string_lossy().ends_with('/') => {
                Err(ConfigError::out_of_range(
                    flag,
                    dest.display(),
                    "a file to write, not a directory",
                )
                .into())
            }
            Some(dest) => {
                let dir = match dest.parent().filter(|d| !d.as_os_str().is_empty()) {
                    Some(dir) => {
                        std::fs::create_dir_all(dir).with_context(|| {
                            format!("cannot create directory {}", dir.display())
                        })?;
                        dir.to_path_buf()
                    }
                    None => PathBuf::from("."),
                };
                let name = dest
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let mut b = tempfile::Builder::new();
                // As File::create would (0666 less the umask), not the temporary's 0600.
                #[cfg(unix)]
                b.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
                let tmp = b
                    .prefix(&format!(".{name}."))
                    .suffix(".partial")
                    .tempfile_in(&dir)
                    .with_context(|| format!("cannot create a file in {}", dir.display()))?;
                Ok(Output::File {
                    w: BufWriter::new(tmp),
                    dest: dest.to_path_buf(),
                })
            }
        }
    }

    /// Drops the output unwritten (the work failed before anything was written): a temporary
    /// file is removed, the destination left as it was.
    pub fn discard(self) {
        drop(self);
    }

    pub fn writer(&mut self) -> &mut dyn Write {
        match self {
            Output::Stdout(w) => w,
            Output::Special(w) => w,
            Output::File { w, .. } => w,
        }
    }

    /// Completes the output: renames into place when `res` is Ok, otherwise keeps the partial
    /// file and returns the error with a note of where the partial results are.
    pub fn finish(self, res: anyhow::Result<()>) -> anyhow::Result<()> {
        match self {
            Output::Stdout(mut w) => {
                let flushed = w.flush();
                res?;
                flushed.context("cannot write standard output")
            }
            Output::Special(mut w) => {
                let flushed = w.flush();
                res?;
                flushed.context("cannot write the output")
            }
            Output::File { mut w, dest } => {
                let flushed = w.flush();
                let (tmp, _) = w.into_parts();
                match res.and_then(|()| flushed.map_err(Into::into)) {
                    Ok(()) => {
                        let path = tmp.path().to_path_buf();
                        tmp.persist(&dest).map(drop).with_context(|| {
                            format!("cannot rename {} to {}", path.display(), dest.display())
                        })
                    }
                    Err(e) => {
                        let kept = tmp
                            .keep()
                            .map(|(_, p)| p.display().to_string())
                            .unwrap_or_else(|k| format!("nowhere ({})", k.error));
                        Err(e.context(format!(
                            "{} not written; results up to the failure are in {kept}",
                            dest.display()
                        )))
                    }
                }
            }
        }
    }
}

/// Peak resident set size of this process, from /proc (Linux), formatted.
pub fn peak_rss() -> Option<String> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    Some(line.trim_start_matches("VmHWM:").trim().to_string())
}

/// The human-readable `params` table.
pub fn print_params(o: &mut dyn Write, cfg: &Config) -> std::io::Result<()> {
    let d = cfg.derived();
    let g = &cfg.gear;
    let m = &cfg.mesh;
    let k = MeshStiffness::new(cfg);
    let um = |x: f64| format!("{:.4} µm", x * 1e6);
    let rows: Vec<(&str, String)> = vec![
        ("gear", m.gear.name().to_string()),
        (
            "teeth z1, z2",
            format!("{}, {}", g.teeth_pinion, g.teeth_gear),
        ),
        ("module m", format!("{} m", g.module_m)),
        ("pressure angle", format!("{} deg", g.pressure_angle_deg)),
        ("face width", format!("{} m", g.face_width_m)),
        (
            "base radii r1, r2",
            format!("{} m, {} m", g.base_radius_pinion_m, g.base_radius_gear_m),
        ),
        (
            "inertias I1, I2",
            format!(
                "{:e}, {:e} kg m^2",
                g.inertia_pinion_kg_m2, g.inertia_gear_kg_m2
            ),
        ),
        (
            "inertias Ii, Io",
            format!(
                "{:e}, {:e} kg m^2",
                g.inertia_driver_kg_m2, g.inertia_load_kg_m2
            ),
        ),
        ("total backlash 2b", um(g.backlash_m)),
        ("contact ratio CR", format!("{}", m.contact_ratio)),
        (
            "damping ratio zeta",
            format!("{} ({})", m.damping_ratio, m.damping_basis.name()),
        ),
        (
            "Fourier terms L",
            if m.fourier_terms == 0 {
                "exact sawtooth".into()
            } else {
                m.fourier_terms.to_string()
            },
        ),
        (
            "torques Ti, To",
            format!(
                "{} N m, {} N m",
                cfg.load.input_torque_n_m, d.load_torque_n_m
            ),
        ),
        (
            "solver",
            format!(
                "{}, step {:e} s",
                cfg.solver.method.name(),
                cfg.solver.step_s
            ),
        ),
        (
            "discard / average",
            format!("{} / {} samples", cfg.sweep.discard, cfg.sweep.average),
        ),
        ("", String::new()),
        (
            "base pitch p_b",
            format!(
                "{:.6e} m (2 pi r1 / z1 = {:.6e} m)",
                d.base_pitch_m, d.base_pitch_from_radius_m
            ),
        ),
        ("s1 = (CR-1) p_b", format!("{:.6e} m", d.s1_m)),
        ("s2 = p_b", format!("{:.6e} m", d.s2_m)),
        ("s_b = s2/2", format!("{:.6e} m", d.sb_m)),
        ("s_c = s1 - s2/2", format!("{:.6e} m", d.sc_m)),
        ("s_d = s1 + s2/2", format!("{:.6e} m", d.sd_m)),
        ("k0 (mean)", format!("{:.6e} N/m", d.k0_n_m)),
        ("k_min = k0/CR", format!("{:.6e} N/m", d.k_min_n_m)),
        ("k_max = 2 k_min", format!("{:.6e} N/m", d.k_max_n_m)),
        ("k_m", format!("{:.6e} N/m", d.k_m_n_m)),
        (
            "k(t): min, max, cycle mean",
            format!(
                "{:.6e}, {:.6e}, {:.6e} N/m ({} switches/cycle)",
                k.min(),
                k.max(),
                k.cycle_mean(),
                k.switch_phases().len()
            ),
        ),
        (
            "damping c (Eq. 5)",
            format!("{:.6e} N s/m", d.damping_n_s_m),
        ),
        (
            "system damping ratio",
            format!("{:.5}", d.effective_damping_ratio),
        ),
        (
            "equivalent mass m_e",
            format!("{:.6e} kg", d.equivalent_mass_kg),
        ),
        ("static force F", format!("{:.6e} N", d.static_force_n)),
        ("static deflection F/k0", um(d.static_deflection_m)),
        (
            "static DTE b + F/k0",
            um(d.half_backlash_m + d.static_deflection_m),
        ),
        (
            "natural frequency f_n",
            format!("{:.2} Hz", d.natural_frequency_hz),
        ),
        (
            "primary resonance f_m = f_n",
            format!("{:.1} rpm", d.primary_resonance_rpm),
        ),
        (
            "superharmonic 2 f_m = f_n",
            format!("{:.1} rpm", d.superharmonic_resonance_rpm),
        ),
        (
            "parametric f_m = 2 f_n",
            format!("{:.1} rpm", d.parametric_resonance_rpm),
        ),
    ];
    let width = rows.iter().map(|r| r.0.chars().count()).max().unwrap_or(0);
    for (name, value) in rows {
        if name.is_empty() {
            writeln!(o)?;
        } else {
            writeln!(o, "{name:<width$}  {value}")?;
        }
    }
    Ok(())
}
