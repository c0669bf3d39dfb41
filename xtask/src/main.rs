//! Packaging tasks. `cargo xtask fmu` builds the release library and writes
//! `target/fmu/GearPair.fmu` and `target/fmu/TwoStage.ssp` (the two-stage gearbox of
//! `examples/trains/gearbox.toml` as two chained GearPair.fmu stages).

mod ssp;

use anyhow::{bail, Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use gearphase_fmu::instance::{Instance, Status};
use gearphase_fmu::vars::{Causality, Kind, VARIABLES};

const USAGE: &str = "usage: cargo xtask fmu [--out PATH]\n\n  fmu   build the release cdylib and package target/fmu/GearPair.fmu\n        (modelDescription.xml, binaries/linux64/GearPair.so, documentation/,\n        sources/GearPair.h, extra/reference/ with a reference result)";

fn main() {
    if let Err(e) = run() {
        eprintln!("xtask: error: {e:#}");
        std::process::exit(1);
    }
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

fn run() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("fmu") => {
            let out = match args.get(1).map(String::as_str) {
                Some("--out") => PathBuf::from(args.get(2).context("--out needs a path")?),
                Some(other) => bail!("unknown argument {other:?}\n{USAGE}"),
                None => target_dir().join("fmu/GearPair.fmu"),
            };
            fmu(&out)
        }
        _ => {
            eprintln!("{USAGE}");
            std::process::exit(2);
        }
    }
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target"))
}

fn fmu(out: &Path) -> Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .current_dir(root())
        .args(["build", "--profile", "fmu", "--package", "gearphase-fmu"])
        .status()
        .context("running cargo build")?;
    if !status.success() {
        bail!("cargo build of gearphase-fmu failed");
    }
    let so = target_dir().join("fmu/libgearphase_fmu.so");
    let binary = std::fs::read(&so).with_context(|| format!("reading {}", so.display()))?;
    let shipped = std::fs::read_to_string(root().join("modelDescription.xml"))
        .context("reading modelDescription.xml")?;
    if shipped != gearphase_fmu::xml::model_description() {
        bail!("modelDescription.xml is stale: run GEARPHASE_BLESS=1 cargo test -p gearphase-fmu --test model_description");
    }
    let header = std::fs::read_to_string(root().join("fmu/include/GearPair.h"))
        .context("reading fmu/include/GearPair.h")?;
    let (ref_csv, ref_in, ref_opt) = reference_result()?;

    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let tmp = out.with_extension("fmu.partial");
    {
        let file =
            std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        let mut zip = zip::ZipWriter::new(file);
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated);
        let mut add = |name: &str, data: &[u8]| -> Result<()> {
            zip.start_file(name, opts)?;
            zip.write_all(data)?;
            Ok(())
        };
        add("modelDescription.xml", shipped.as_bytes())?;
        add("binaries/linux64/GearPair.so", &binary)?;
        add("documentation/index.html", documentation().as_bytes())?;
        add("sources/GearPair.h", header.as_bytes())?;
        add("extra/reference/GearPair_ref.csv", ref_csv.as_bytes())?;
        add("extra/reference/GearPair_in.csv", ref_in.as_bytes())?;
        add("extra/reference/GearPair_ref.opt", ref_opt.as_bytes())?;
        zip.finish()?;
    }
    std::fs::rename(&tmp, out)?;
    println!("wrote {}", out.display());
    let fmu_bytes = std::fs::read(out)?;
    two_stage_ssp(&out.with_file_name("TwoStage.ssp"), &fmu_bytes)
}

/// Writes the SSP of the two-stage gearbox (examples/trains/gearbox.toml) at 3000 rpm and a
/// 1e-5 s communication step.
fn two_stage_ssp(out: &Path, fmu: &[u8]) -> Result<()> {
    let path = root().join("examples/trains/gearbox.toml");
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let train = gearphase::train::TrainConfig::from_toml_str(&text, &path.display().to_string())?;
    let speed = gearphase::params::rpm_to_rad_s(3000.0);
    let ssd = ssp::system_structure(&train, "TwoStage", speed, 1e-5)?;
    let tmp = out.with_extension("ssp.partial");
    {
        let file =
            std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        let mut zip = zip::ZipWriter::new(file);
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated);
        zip.start_file("SystemStructure.ssd", opts)?;
        zip.write_all(ssd.as_bytes())?;
        zip.start_file("resources/GearPair.fmu", opts)?;
        zip.write_all(fmu)?;
        zip.finish()?;
    }
    std::fs::rename(&tmp, out)?;
    println!("wrote {}", out.display());
    Ok(())
}

/// The reference result: 3000 rpm from rest, 0.1 s at a 1e-4 s communication step, computed
/// by the same instance code the shared library runs.
fn reference_result() -> Result<(String, String, String)> {
    let mut inst = Instance::new("reference", Box::new(|_, _, _| {}), false);
    let ok = |s: Status| {
        if s == Status::Ok {
            Ok(())
        } else {
            bail!("reference run failed: {s:?}")
        }
    };
    let omega = 3000.0 * std::f64::consts::TAU / 60.0;
    ok(inst.setup_experiment(0.0, Some(0.1)))?;
    ok(inst.enter_initialization())?;
    ok(inst.set(&[1], Kind::Real, &[omega]))?;
    ok(inst.exit_initialization())?;
    let outputs: Vec<_> = VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output && v.kind == Kind::Real)
        .collect();
    let mut csv = String::from("\"time\"");
    for v in &outputs {
        csv.push_str(&format!(",\"{}\"", v.name));
    }
    csv.push('\n');
    let step = 1e-4;
    let n = 1000;
    let vrs: Vec<u32> = outputs.iter().map(|v| v.vr).collect();
    let mut vals = vec![0.0; vrs.len()];
    for i in 0..=n {
        let t = i as f64 * step;
        if i > 0 {
            ok(inst.do_step((i - 1) as f64 * step, step))?;
        }
        ok(inst.get(&vrs, Kind::Real, &mut vals))?;
        csv.push_str(&format!("{t:?}"));
        for x in &vals {
            csv.push_str(&format!(",{x:?}"));
        }
        csv.push('\n');
    }
    let input = format!("\"time\",\"input_speed\"\n0.0,{omega:?}\n0.1,{omega:?}\n");
    let opt = "StartTime,0.0\nStopTime,0.1\nStepSize,0.0001\nRelTol,1e-6\n".to_string();
    Ok((csv, input, opt))
}

fn documentation() -> String {
    let mut rows = String::new();
    for v in VARIABLES.iter() {
        rows.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{:?}</td><td>{:?}</td><td>{}</td><td>{}</td></tr>\n",
            v.name,
            v.vr,
            v.kind,
            v.causality,
            v.unit.unwrap_or(""),
            v.description.replace('<', "&lt;")
        ));
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>GearPair.fmu</title>\n<style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto}}td,th{{border:1px solid #bbb;padding:3px 6px}}table{{border-collapse:collapse}}</style></head><body>\n<h1>GearPair.fmu</h1>\n<p>FMI 2.0 Co-Simulation unit of a torsional spur gear pair with time-varying rectangular mesh stiffness, backlash and mesh damping (the gearphase model), optionally a half-pitch phasing gear. Inputs hold over each doStep; the internal solver advances at <code>solver.step_s</code> (<code>solver.method</code>: the fixed-step RK5, the reference mode or the exact event-driven solver) with a last partial step when the communication step is not a multiple. The mesh phase integrates <code>input_speed</code>, so speed changes are continuous. Parameters are the rows of the gearphase parameter schema, named by their TOML paths (same units and ranges as the command line and the ROS node); they are fixed after initialization; the start state is static equilibrium under the input torques.</p>\n<p>FMU states are owned data, serializable (versioned, checked whole on load: a refused state leaves the instance unchanged). Many instances may live in one process. One <code>fmi2DoStep</code> takes at most 1e7 internal solver steps (100 s of simulated time at the default step); a longer communication step is refused at once with a logged reason and the instance unchanged.</p>\n<table><tr><th>name</th><th>value reference</th><th>type</th><th>causality</th><th>unit</th><th>description</th></tr>\n{rows}</table>\n<p>A reference result (3000 rpm from rest, 0.1 s, 1e-4 s communication step) is in <code>extra/reference/</code>.</p>\n</body></html>\n"
    )
}
