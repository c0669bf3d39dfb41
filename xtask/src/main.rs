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

const USAGE: &str = "usage: cargo xtask fmu [--out PATH] [--train FILE.toml [--name ID]]\n\n  fmu   build the release cdylib and package target/fmu/GearPair.fmu\n        (modelDescription.xml, binaries/linux64/GearPair.so, documentation/,\n        sources/GearPair.h, extra/reference/ with a reference result), then\n        target/fmu/TwoStage.ssp (examples/trains/gearbox.toml as two chained\n        GearPair.fmu stages) and target/fmu/GearTrain.fmu (the same train as one FMU);\n        their FMI 3.0 versions go to target/fmu/fmi3/ under the same names\n\n  --train FILE.toml   package only the gear train FILE as target/fmu/ID.fmu (and fmi3/ID.fmu)\n  --name ID           its model identifier (default GearTrain)\n  --out PATH          where the one FMU goes";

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
    if args.first().map(String::as_str) != Some("fmu") {
        eprintln!("{USAGE}");
        std::process::exit(2);
    }
    let (mut out, mut train, mut name) = (None, None, "GearTrain".to_string());
    let mut it = args[1..].iter();
    while let Some(a) = it.next() {
        let mut value = || {
            it.next()
                .with_context(|| format!("{a} needs a value\n{USAGE}"))
        };
        match a.as_str() {
            "--out" => out = Some(PathBuf::from(value()?)),
            "--train" => train = Some(PathBuf::from(value()?)),
            "--name" => name = value()?.clone(),
            other => bail!("unknown argument {other:?}\n{USAGE}"),
        }
    }
    if !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        || name.is_empty()
        || name.starts_with(|c: char| c.is_ascii_digit())
    {
        bail!("--name {name:?}: a model identifier is letters, digits and '_', not starting with a digit");
    }
    let binary = build("gearphase-fmu", "libgearphase_fmu.so")?;
    let binary3 = build("gearphase-fmu3", "libgearphase_fmu3.so")?;
    let dir = target_dir().join("fmu");
    match train {
        Some(file) => {
            let out = out.unwrap_or_else(|| dir.join(format!("{name}.fmu")));
            train_fmu(&out, &file, &name, &binary)?;
            let out3 = out
                .parent()
                .unwrap_or(Path::new("."))
                .join("fmi3")
                .join(out.file_name().unwrap_or_default());
            train_fmu3(&out3, &file, &name, &binary3)
        }
        None => {
            let out = out.unwrap_or_else(|| dir.join("GearPair.fmu"));
            fmu(&out, &binary)?;
            let fmu_bytes = std::fs::read(&out)?;
            two_stage_ssp(&out.with_file_name("TwoStage.ssp"), &fmu_bytes)?;
            let gearbox = root().join("examples/trains/gearbox.toml");
            train_fmu(
                &out.with_file_name("GearTrain.fmu"),
                &gearbox,
                "GearTrain",
                &binary,
            )?;
            let dir3 = out.parent().unwrap_or(Path::new(".")).join("fmi3");
            fmu3(&dir3.join("GearPair.fmu"), &binary3)?;
            train_fmu3(&dir3.join("GearTrain.fmu"), &gearbox, "GearTrain", &binary3)
        }
    }
}

/// Builds `package`'s library with the `fmu` profile (alone, so that the FMI 3.0 library gets
/// none of the FMI 2.0 crate's ABI) and returns the bytes of `file`.
fn build(package: &str, file: &str) -> Result<Vec<u8>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .current_dir(root())
        .args(["build", "--profile", "fmu", "--package", package])
        .status()
        .context("running cargo build")?;
    if !status.success() {
        bail!("cargo build of {package} failed");
    }
    let so = target_dir().join("fmu").join(file);
    std::fs::read(&so).with_context(|| format!("reading {}", so.display()))
}

/// FMI 3.0 documentation: what differs from the FMI 2.0 FMU, then the variables.
fn documentation3(id: &str, vars: &[gearphase_fmu::vars::Var], what: &str) -> String {
    documentation_of(
        id,
        vars,
        &format!(
            "<p>FMI 3.0 Co-Simulation unit of {what}, from gearphase: the same model, variables, \
             value references, ranges and checks as the FMI 2.0 FMU of the same name, with \
             results equal to it at the same communication steps. Float64, Int32 and Boolean \
             variables; the enumeration parameters are Enumerations of declared types, read and \
             written with fmi3GetInt64 and fmi3SetInt64. No event mode (eventModeUsed must be \
             false), no clocks, no Model Exchange; the FMU state can be saved, restored and \
             serialized.</p>"
        ),
    )
}

/// The FMI 3.0 GearPair.fmu.
fn fmu3(out: &Path, binary: &[u8]) -> Result<()> {
    let md = gearphase_fmu3::xml::model_description();
    let doc = documentation3(
        "GearPair",
        &VARIABLES,
        "a torsional spur gear pair with time-varying mesh stiffness, backlash and mesh damping",
    );
    let header = std::fs::read_to_string(root().join("fmu3/include/GearPair3.h"))
        .context("reading fmu3/include/GearPair3.h")?;
    let terminals = gearphase_fmu3::xml::terminals_of(&gearphase_fmu::spec::PAIR);
    write_zip(
        out,
        &[
            ("modelDescription.xml", md.as_bytes()),
            ("binaries/x86_64-linux/GearPair.so", binary),
            ("documentation/index.html", doc.as_bytes()),
            ("sources/GearPair3.h", header.as_bytes()),
            (
                "terminalsAndIcons/terminalsAndIcons.xml",
                terminals.as_bytes(),
            ),
        ],
    )
}

/// The FMI 3.0 GearTrain.fmu of the train in `file`.
fn train_fmu3(out: &Path, file: &Path, id: &str, binary: &[u8]) -> Result<()> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let spec = gearphase_fmu::spec::Spec::train(&text, id)
        .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let md = gearphase_fmu3::xml::model_description_of(&spec);
    let terminals = gearphase_fmu3::xml::terminals_of(&spec);
    let doc = documentation3(id, &spec.variables, "a gear train (resources/train.toml)");
    let so = format!("binaries/x86_64-linux/{id}.so");
    write_zip(
        out,
        &[
            ("modelDescription.xml", md.as_bytes()),
            (&so, binary),
            ("resources/train.toml", text.as_bytes()),
            ("resources/model_identifier.txt", id.as_bytes()),
            ("documentation/index.html", doc.as_bytes()),
            (
                "terminalsAndIcons/terminalsAndIcons.xml",
                terminals.as_bytes(),
            ),
        ],
    )
}

/// Writes a zip archive of `files` (name, bytes) at `out`, atomically.
fn write_zip(out: &Path, files: &[(&str, &[u8])]) -> Result<()> {
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let tmp = out.with_extension("partial");
    {
        let file =
            std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        let mut zip = zip::ZipWriter::new(file);
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated);
        for (name, data) in files {
            zip.start_file(*name, opts)?;
            zip.write_all(data)?;
        }
        zip.finish()?;
    }
    std::fs::rename(&tmp, out)?;
    println!("wrote {}", out.display());
    Ok(())
}

/// GearTrain.fmu of the train in `file`: the same library under the name `id`, the train in
/// resources/train.toml, a description generated from the train.
fn train_fmu(out: &Path, file: &Path, id: &str, binary: &[u8]) -> Result<()> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let spec = gearphase_fmu::spec::Spec::train(&text, id)
        .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let md = gearphase_fmu::xml::model_description_of(&spec);
    let doc = documentation_of(
        id,
        &spec.variables,
        &format!(
            "<p>FMI 2.0 Co-Simulation unit of the gear train of <code>{}</code> (in \
         <code>resources/train.toml</code>), from gearphase. Inputs hold over each doStep \
         (<code>coupling.torque_extrapolation = linear</code> extrapolates the torque inputs \
         from the last two communication points). <code>coupling.mode</code>: \
         <code>prescribed-speed</code> (default: <code>input_speed</code> is the input \
         body's commanded speed) or <code>flange</code> (the input body, which must be at \
         prescribed speed in the file, follows <code>input_angle</code> and \
         <code>input_speed</code> from upstream: a new <code>input_angle</code> is taken at \
         once, and the angle is integrated from the speed while none comes; \
         <code>input_flange_torque</code> is the torque delivered into the train there). \
         Each body with a constant torque in the file has a torque input; the file's value is \
         its start value. Angles and speeds are total.</p>",
            file.file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default()
        ),
    );
    let so = format!("binaries/linux64/{id}.so");
    write_zip(
        out,
        &[
            ("modelDescription.xml", md.as_bytes()),
            (&so, binary),
            ("resources/train.toml", text.as_bytes()),
            ("resources/model_identifier.txt", id.as_bytes()),
            ("documentation/index.html", doc.as_bytes()),
        ],
    )
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target"))
}

fn fmu(out: &Path, binary: &[u8]) -> Result<()> {
    let shipped = std::fs::read_to_string(root().join("modelDescription.xml"))
        .context("reading modelDescription.xml")?;
    if shipped != gearphase_fmu::xml::model_description() {
        bail!("modelDescription.xml is stale: run GEARPHASE_BLESS=1 cargo test -p gearphase-fmu --test model_description");
    }
    let header = std::fs::read_to_string(root().join("fmu/include/GearPair.h"))
        .context("reading fmu/include/GearPair.h")?;
    let (ref_csv, ref_in, ref_opt) = reference_result()?;
    write_zip(
        out,
        &[
            ("modelDescription.xml", shipped.as_bytes()),
            ("binaries/linux64/GearPair.so", binary),
            ("documentation/index.html", documentation().as_bytes()),
            ("sources/GearPair.h", header.as_bytes()),
            ("extra/reference/GearPair_ref.csv", ref_csv.as_bytes()),
            ("extra/reference/GearPair_in.csv", ref_in.as_bytes()),
            ("extra/reference/GearPair_ref.opt", ref_opt.as_bytes()),
        ],
    )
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
    write_zip(
        out,
        &[
            ("SystemStructure.ssd", ssd.as_bytes()),
            ("resources/GearPair.fmu", fmu),
        ],
    )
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

/// documentation/index.html of an FMU: `intro` (HTML), then its variables.
fn documentation_of(id: &str, vars: &[gearphase_fmu::vars::Var], intro: &str) -> String {
    let mut rows = String::new();
    for v in vars {
        rows.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{:?}</td><td>{:?}</td><td>{}</td><td>{}</td></tr>\n",
            v.name.replace('<', "&lt;"),
            v.vr,
            v.kind,
            v.causality,
            v.unit.unwrap_or(""),
            v.description.replace('<', "&lt;")
        ));
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{id}.fmu</title>\n<style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto}}td,th{{border:1px solid #bbb;padding:3px 6px}}table{{border-collapse:collapse}}</style></head><body>\n<h1>{id}.fmu</h1>\n{intro}\n<p>FMU states are owned data, serializable (versioned, checked whole on load: a refused state leaves the instance unchanged). Many instances may live in one process. One <code>fmi2DoStep</code> takes at most 1e7 internal solver steps; a longer communication step is refused at once with a logged reason and the instance unchanged.</p>\n<table><tr><th>name</th><th>value reference</th><th>type</th><th>causality</th><th>unit</th><th>description</th></tr>\n{rows}</table>\n</body></html>\n"
    )
}

fn documentation() -> String {
    documentation_of("GearPair", &VARIABLES, "<p>FMI 2.0 Co-Simulation unit of a torsional spur gear pair with time-varying rectangular mesh stiffness, backlash and mesh damping (the gearphase model), optionally a half-pitch phasing gear. Inputs hold over each doStep; the internal solver advances at <code>solver.step_s</code> (<code>solver.method</code>: the fixed-step RK5, the reference mode or the exact event-driven solver) with a last partial step when the communication step is not a multiple. Parameters are the rows of the gearphase parameter schema, named by their TOML paths (same units and ranges as the command line and the ROS node); they are fixed after initialization; the start state is static equilibrium under the input torques. Enumeration parameters also have an Integer twin <code>NAME_code</code> (items numbered from 1) for masters without FMI Enumerations.</p>\n<h2>Coupling modes (<code>coupling.mode</code>)</h2>\n<table><tr><th>mode</th><th>inputs read</th><th>model</th></tr>\n<tr><td>prescribed-speed (default)</td><td>input_speed, input_torque, load_torque</td><td>The paper's pair: the speed is commanded, the mesh phase integrates it, the angles are vibrations about the rigid rotation.</td></tr>\n<tr><td>flange</td><td>input_angle, input_speed, load_torque</td><td>Input flange kinematic: an input shaft (coupling.shaft_stiffness_n_m_rad, coupling.shaft_damping_n_m_s_rad) from the flange to the pinion (I1 + Ii); its torque is input_flange_torque (a direct feedthrough of input_angle and input_speed). Output flange torque-driven: load_torque against the gear (I2 + Io); output_angle, output_speed out. The mesh phase follows the pinion's actual angle. Set Ii or Io to 0 when a neighbour owns that inertia. A new input_angle starts the next step's flange there; while none comes the FMU integrates input_speed, so the head of a chain needs only a constant input_speed.</td></tr>\n<tr><td>torque-driven</td><td>input_torque, load_torque</td><td>Torque in at both flanges, angles and speeds out (input_speed is only the initial speed); the mesh phase follows the pinion's actual angle.</td></tr></table>\n<p>Chain stages with plain connections: <code>s1.output_angle -> s2.input_angle</code>, <code>s1.output_speed -> s2.input_speed</code>, <code>s2.input_flange_torque -> s1.load_torque</code>. With <code>coupling.torque_extrapolation = linear</code> the torque inputs are extrapolated from the last two communication points (second-order coupling). Setting an input the mode does not read to a new value after initialization is refused with fmi2Error (it would be ignored silently otherwise); setting it to the value it holds is accepted.</p>\n<p>A reference result (3000 rpm from rest, 0.1 s, 1e-4 s communication step) is in <code>extra/reference/</code>.</p>")
}
