//! `gearphase scenario run`: every case of a scenario file on the core, a summary table, per-case
//! CSV and plots, and a JUnit XML report as CI servers read it.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, Context};
use gearphase::scenario::{self, CaseRun, Scenario};
use plotters::prelude::*;
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, BytesText, Event};
use quick_xml::Writer;
use rayon::prelude::*;

use crate::plot::{self, Frame};

/// Default per-call limit of an FMU target, s (`--call-timeout`).
pub const DEFAULT_CALL_TIMEOUT_S: f64 = 60.0;
/// Default per-case limit of an FMU target, s (`--case-timeout`).
pub const DEFAULT_CASE_TIMEOUT_S: f64 = 1800.0;
/// The wall-clock limits of an FMU case, s.
#[derive(Debug, Clone, Copy)]
#[cfg_attr(not(feature = "fmu"), allow(dead_code))]
pub struct Limits {
    /// Longest one FMI call may take.
    pub call_s: f64,
    /// Longest a whole case (its worker process) may take.
    pub case_s: f64,
}

impl Default for Limits {
    fn default() -> Limits {
        Limits {
            call_s: DEFAULT_CALL_TIMEOUT_S,
            case_s: DEFAULT_CASE_TIMEOUT_S,
        }
    }
}

/// Some assertions failed (exit status 1, not a usage error).
#[derive(Debug, thiserror::Error)]
#[error("{failed} of {total} cases failed")]
pub struct Failed {
    /// Failed cases.
    pub failed: usize,
    /// All cases.
    pub total: usize,
}

/// One case's outcome, with its wall time. Its samples are dropped once its files are
/// written: a run holds the samples of the cases in progress only.
struct Outcome {
    run: CaseRun,
    wall_s: f64,
}

/// An output directory, made and checked writable before any case runs.
fn prepare_dir(flag: &str, dir: &Path) -> anyhow::Result<()> {
    let bad = |why: String| -> anyhow::Error {
        gearphase::ConfigError::out_of_range(flag, dir.display(), why).into()
    };
    if std::fs::metadata(dir).is_ok_and(|m| !m.is_dir()) {
        return Err(bad("exists and is not a directory".into()));
    }
    std::fs::create_dir_all(dir).map_err(|e| bad(format!("cannot be made: {e}")))?;
    tempfile::Builder::new()
        .prefix(".gearphase-probe")
        .tempfile_in(dir)
        .map(drop)
        .map_err(|e| bad(format!("cannot be written: {e}")))
}

/// Writes a case's CSV, plot and orders (`out`) and its cross-check files (`cross_check`).
fn write_case_files(
    out: Option<&Path>,
    cross_check: Option<&Path>,
    c: &scenario::Case,
    run: &CaseRun,
) -> anyhow::Result<()> {
    let stem_name = scenario::file_stem(&c.name);
    if let Some(dir) = out {
        let stem = dir.join(&stem_name);
        write_csv(&stem.with_extension("csv"), run)?;
        plot_case(&stem, c, run)?;
        write_orders(dir, &stem_name, c, run)?;
    }
    if let Some(dir) = cross_check {
        write_cross_check(dir, &stem_name, c, run)?;
    }
    Ok(())
}

/// Runs the scenario and reports; an error of the scenario itself is a `ScenarioError`.
/// Outputs are checked before any case runs; each case's files are written when it ends (and
/// its samples dropped); the summary and the JUnit report (written whole, then renamed into
/// place) cover every case, whatever happened to the others. Cases on an FMU run in worker
/// processes within `limits` (see [`crate::worker`]).
#[allow(clippy::too_many_arguments)]
pub fn run_command(
    file: &Path,
    target: &str,
    junit: Option<&Path>,
    out: Option<&Path>,
    cross_check: Option<&Path>,
    jobs: Option<usize>,
    quiet: bool,
    limits: Limits,
) -> anyhow::Result<()> {
    let tg = open_target(target)?;
    let sc = load_for_target(file, &tg)?;
    if !quiet {
        warn_train(&sc);
    }
    #[cfg(feature = "fmu")]
    if let RunTarget::Fmu(f) = &tg {
        if !quiet && sc.cases.iter().any(|c| c.train.is_some()) {
            eprintln!(
                "note: {} is the model: the scenario's model.train applies to --target core",
                f.path()
            );
        }
    }
    if let Some(p) = junit {
        if p.is_dir() {
            return Err(gearphase::ConfigError::out_of_range(
                "--junit",
                p.display(),
                "a file to write, not a directory",
            )
            .into());
        }
    }
    let mut report = junit
        .map(|p| crate::output::Output::create(Some(p)))
        .transpose()?;
    if let Some(dir) = out {
        prepare_dir("--out", dir)?;
    }
    if let Some(dir) = cross_check {
        prepare_dir("--cross-check", dir)?;
    }
    // The node's cases run one at a time unless told otherwise (one node process and DDS
    // participant each). An FMU's run in processes of their own, so an FMU that may be
    // instantiated only once per process runs them in parallel too.
    let jobs = match &tg {
        #[cfg(feature = "ros")]
        RunTarget::Ros(_) => Some(jobs.unwrap_or(1)),
        _ => jobs,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .context("thread pool")?;
    let pb = crate::progress(sc.cases.len() as u64, quiet);
    let t0 = Instant::now();
    let done: Vec<(Outcome, Option<anyhow::Error>)> = pool.install(|| {
        sc.cases
            .par_iter()
            .enumerate()
            .map(|(i, c)| {
                // The case's index names an FMU worker's case and a node's participant.
                #[cfg(not(all(feature = "fmu", feature = "ros")))]
                let _ = (i, limits);
                let t = Instant::now();
                let mut run = match &tg {
                    RunTarget::Core => scenario::run(c),
                    #[cfg(feature = "fmu")]
                    RunTarget::Fmu(f) => crate::worker::run_case(file, f, i, c, limits),
                    #[cfg(feature = "ros")]
                    RunTarget::Ros(o) => gearphase_ros::scenario::run(o, c, i),
                };
                let wall_s = t.elapsed().as_secs_f64();
                let written = write_case_files(out, cross_check, c, &run)
                    .with_context(|| format!("case {:?}", c.name))
                    .err();
                run.rows = Vec::new();
                pb.inc(1);
                (Outcome { run, wall_s }, written)
            })
            .collect()
    });
    pb.finish_and_clear();
    let total_s = t0.elapsed().as_secs_f64();
    let (outcomes, write_errors): (Vec<Outcome>, Vec<Option<anyhow::Error>>) =
        done.into_iter().unzip();
    print_summary(&sc, &outcomes)?;
    if let Some(mut r) = report.take() {
        let res = junit_xml(file, &sc, &outcomes, target, total_s)
            .and_then(|xml| r.writer().write_all(&xml).map_err(Into::into));
        r.finish(res)?;
    }
    if let Some(e) = write_errors.into_iter().flatten().next() {
        return Err(e);
    }
    let failed = outcomes.iter().filter(|o| !o.run.passed()).count();
    if failed > 0 {
        return Err(Failed {
            failed,
            total: outcomes.len(),
        }
        .into());
    }
    Ok(())
}

/// Prints the warnings of the scenario's train model, if it has one (see
/// `gearphase::train::Train::warnings`).
pub fn warn_train(sc: &Scenario) {
    if let Some(t) = sc.cases.first().and_then(|c| c.train.as_ref()) {
        for w in t.train.warnings() {
            eprintln!("warning: {}: model.train: {w}", sc.origin);
        }
    }
}

/// An FMU target that cannot be used (a usage error: exit status 2).
#[cfg(feature = "fmu")]
#[derive(Debug, thiserror::Error)]
pub enum BadTarget {
    /// The FMU could not be opened.
    #[error("--target: {0}")]
    Fmu(gearphase_master::Error),
    /// Its binary does not load (tried in a worker process).
    #[error("--target: {0}")]
    Load(String),
}

/// A scenario target.
pub enum RunTarget {
    /// The in-process core.
    Core,
    /// An FMU, unpacked (its cases load it in worker processes).
    #[cfg(feature = "fmu")]
    Fmu(gearphase_master::Unpacked),
    /// gear_pair_node over DDS.
    #[cfg(feature = "ros")]
    Ros(gearphase_ros::scenario::RosOptions),
}

impl RunTarget {
    fn vocabulary(&self) -> Option<scenario::Vocabulary> {
        match self {
            RunTarget::Core => None,
            #[cfg(feature = "fmu")]
            RunTarget::Fmu(f) => Some(gearphase_master::scenario::vocabulary(f)),
            #[cfg(feature = "ros")]
            RunTarget::Ros(_) => Some(gearphase_ros::scenario::vocabulary()),
        }
    }

    /// What it is, for messages.
    pub fn describe(&self) -> String {
        match self {
            RunTarget::Core => "the core".into(),
            #[cfg(feature = "fmu")]
            RunTarget::Fmu(f) => f.path().to_string(),
            #[cfg(feature = "ros")]
            RunTarget::Ros(o) => format!("gear_pair_node ({})", o.node_exe.display()),
        }
    }
}

/// The target of `--target`: `core`, `fmu:PATH.fmu`, `ros` (gear_pair_node beside this
/// program or in `GEARPHASE_ROS_NODE`) or `ros:PATH` (that node executable); anything else is a
/// usage error.
pub fn open_target(target: &str) -> anyhow::Result<RunTarget> {
    let bad = |why: &str| -> anyhow::Error {
        gearphase::ConfigError::out_of_range("--target", format!("{target:?}"), why).into()
    };
    match target.split_once(':') {
        _ if target == "core" => Ok(RunTarget::Core),
        _ if target == "ros" || target.starts_with("ros:") => ros_target(target, &bad),
        Some(("fmu", path)) if !path.is_empty() => fmu_target(path, &bad),
        _ => Err(bad("core, fmu:PATH.fmu, ros or ros:PATH_TO_NODE")),
    }
}

/// `ros` or `ros:PATH`.
#[cfg(feature = "ros")]
fn ros_target(target: &str, bad: &dyn Fn(&str) -> anyhow::Error) -> anyhow::Result<RunTarget> {
    let exe = match target.strip_prefix("ros:") {
        Some("") => return Err(bad("core, fmu:PATH.fmu, ros or ros:PATH_TO_NODE")),
        Some(path) => PathBuf::from(path),
        None => {
            let me = std::env::current_exe().context("locating this program")?;
            gearphase_ros::scenario::find_node(&me).ok_or_else(|| {
                bad(
                    "ros needs gear_pair_node beside gearphase (cargo build -p gearphase-ros) \
                     or its path in GEARPHASE_ROS_NODE, or ros:PATH",
                )
            })?
        }
    };
    if !exe.is_file() {
        return Err(bad(&format!("{} is not a file", exe.display())));
    }
    let domain = match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => 0,
        Ok(v) => v
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or_else(|| bad(&format!("ROS_DOMAIN_ID = {v:?} is not a domain (0 to 232)")))?,
    };
    Ok(RunTarget::Ros(gearphase_ros::scenario::RosOptions {
        node_exe: exe,
        domain,
    }))
}

/// Without the `ros` feature: refused, saying how to get it.
#[cfg(not(feature = "ros"))]
fn ros_target(_: &str, bad: &dyn Fn(&str) -> anyhow::Error) -> anyhow::Result<RunTarget> {
    Err(bad(
        "core or fmu:PATH.fmu: this gearphase was built without the ROS 2 target (cargo build \
         -p gearphase-cli --features ros)",
    ))
}

/// `fmu:PATH`: unpacked and its binary tried in a worker process.
#[cfg(feature = "fmu")]
fn fmu_target(path: &str, _bad: &dyn Fn(&str) -> anyhow::Error) -> anyhow::Result<RunTarget> {
    let u = gearphase_master::Unpacked::open(Path::new(path)).map_err(BadTarget::Fmu)?;
    crate::worker::check_loads(&u).map_err(BadTarget::Load)?;
    Ok(RunTarget::Fmu(u))
}

/// Without the `fmu` feature: refused, saying how to get it.
#[cfg(not(feature = "fmu"))]
fn fmu_target(_: &str, bad: &dyn Fn(&str) -> anyhow::Error) -> anyhow::Result<RunTarget> {
    Err(bad(
        "core or ros[:PATH]: this gearphase was built without the FMU target (cargo build -p \
         gearphase-cli --features fmu)",
    ))
}

/// Reads and validates a scenario file for `target`: an FMU's inputs, signals and settings by
/// its variables (every setting's value against its variable's type), the node's by what it
/// subscribes and publishes.
pub fn load_for_target(path: &Path, target: &RunTarget) -> anyhow::Result<Scenario> {
    let vocab = target.vocabulary();
    let sc = load_for(path, vocab.as_ref())?;
    #[cfg(feature = "fmu")]
    if let RunTarget::Fmu(f) = target {
        gearphase_master::scenario::check_settings(f, &sc)?;
    }
    Ok(sc)
}

/// Reads and validates a scenario file for a target with `vocab` (the core's models when
/// `None`); the config, train and reference files it names are read relative to it (at most
/// [`scenario::MAX_REFERENCE_BYTES`] each).
pub fn load_for(path: &Path, vocab: Option<&scenario::Vocabulary>) -> anyhow::Result<Scenario> {
    let origin = path.display().to_string();
    let text = crate::args::read_config(path)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let read = |name: &str| -> Result<String, String> {
        gearphase::files::read_text(&dir.join(name), scenario::MAX_REFERENCE_BYTES as u64).map_err(
            |e| match e {
                gearphase::ConfigError::Parse { origin, message } => format!("{origin}: {message}"),
                e => e.to_string(),
            },
        )
    };
    Ok(Scenario::parse_for(&text, &origin, &read, vocab)?)
}

/// The DTE a run-up's order track follows, and its mesh's teeth per input revolution: the
/// pair's `dte` (the pinion's teeth), or the first recorded `<mesh>.dte` of a train (its
/// driver's teeth times the driver's speed ratio to the input).
fn runup_dte(c: &scenario::Case) -> Option<(String, f64)> {
    match &c.train {
        None => c
            .record
            .iter()
            .any(|x| x == "dte")
            .then(|| ("dte".to_string(), c.config.gear.teeth_pinion as f64)),
        Some(t) => {
            let ratios = t.train.ratios().ok()?;
            (0..t.train.mesh.len()).find_map(|g| {
                let name = format!(
                    "{}.dte",
                    gearphase::train::identifier(&t.train.mesh_name(g))
                );
                let m = &t.train.mesh[g];
                let driver = t.train.body_index(&m.driver)?;
                c.record
                    .contains(&name)
                    .then(|| (name, m.gear.teeth_pinion as f64 * ratios[driver]))
            })
        }
    }
}

/// Orders of a run-up's waterfall map: 0 to 4 in steps of one block's resolution.
const WATERFALL_ORDERS: usize = 80;

/// A run-up or coast-down case's order track of its DTE (`CASE_orders.csv`: rpm, the AC RMS
/// and orders 0.5, 1, 2 and 3 per block of 20 mesh cycles) and its waterfall map
/// (`CASE_waterfall.png`/`.svg`: orders 0 to 4 against speed, those above the sampling's
/// Nyquist frequency left grey), when a DTE is recorded and the input speed ramps.
fn write_orders(dir: &Path, stem: &str, c: &scenario::Case, r: &CaseRun) -> anyhow::Result<()> {
    let ramped = c
        .inputs
        .iter()
        .any(|(n, t)| n == "input_speed" && matches!(t, scenario::Timeline::Ramp { .. }));
    let Some((dte, teeth)) = runup_dte(c) else {
        return Ok(());
    };
    let (Some(it), Some(ix), Some(iw)) = (
        r.columns.iter().position(|x| x == "time"),
        r.columns.iter().position(|x| *x == dte),
        r.columns.iter().position(|x| x == "input_speed"),
    ) else {
        return Ok(());
    };
    if !ramped {
        return Ok(());
    }
    let col = |i: usize| r.rows.iter().map(|row| row[i]).collect::<Vec<f64>>();
    let (time, x, speed) = (col(it), col(ix), col(iw));
    let orders = [0.5, 1.0, 2.0, 3.0];
    let tr = scenario::runup::order_track(
        &time,
        &x,
        &speed,
        teeth,
        &orders,
        scenario::runup::BLOCK_CYCLES,
    );
    let path = dir.join(format!("{stem}_orders.csv"));
    let mut w =
        csv::Writer::from_path(&path).with_context(|| format!("writing {}", path.display()))?;
    w.write_record([
        "rpm",
        "dte_ac_rms_m",
        "order_0.5_m",
        "order_1_m",
        "order_2_m",
        "order_3_m",
    ])?;
    for (k, rpm) in tr.rpm.iter().enumerate() {
        let mut rec = vec![format!("{rpm:.3}"), format!("{:e}", tr.ac_rms[k])];
        rec.extend(tr.amplitude[k].iter().map(|a| format!("{a:e}")));
        w.write_record(rec)?;
    }
    w.flush()?;
    let fine: Vec<f64> = (0..WATERFALL_ORDERS)
        .map(|i| (i as f64 + 0.5) * 4.0 / WATERFALL_ORDERS as f64)
        .collect();
    let mut map = scenario::runup::order_track(
        &time,
        &x,
        &speed,
        teeth,
        &fine,
        scenario::runup::BLOCK_CYCLES,
    );
    // Orders above the sampling's Nyquist frequency are aliases: left out of the map.
    let dt = c.step_s;
    for (rpm, amps) in map.rpm.iter().zip(map.amplitude.iter_mut()) {
        let fm = teeth * rpm / 60.0;
        for (q, a) in fine.iter().zip(amps.iter_mut()) {
            if q * fm > 0.5 / dt {
                *a = f64::NAN;
            }
        }
    }
    if map.rpm.len() >= 2 {
        let title = format!("{}: {dte} orders over the run", c.name);
        crate::render!(
            &dir.join(format!("{stem}_waterfall")),
            (1100, 600),
            |root| plot::runup_waterfall(&root, &title, &map, 4.0)
        )?;
    }
    Ok(())
}

/// The FMI cross-check files of a case: `STEM_ref.csv` (time and the recorded outputs),
/// `STEM_in.csv` (time and the inputs at every sample, when the case drives any) and
/// `STEM_ref.opt` (StartTime, StopTime, StepSize, RelTol), as the cross-check rules name them.
fn write_cross_check(
    dir: &Path,
    stem: &str,
    c: &scenario::Case,
    r: &CaseRun,
) -> anyhow::Result<()> {
    let inputs: Vec<&str> = scenario::INPUTS.iter().map(|x| x.0).collect();
    let write = |path: PathBuf, names: &[&str]| -> anyhow::Result<()> {
        let idx: Vec<usize> = names
            .iter()
            .filter_map(|n| r.columns.iter().position(|c| c == n))
            .collect();
        let mut f = std::io::BufWriter::new(
            std::fs::File::create(&path).with_context(|| format!("writing {}", path.display()))?,
        );
        let header: Vec<String> = std::iter::once(0)
            .chain(idx.iter().copied())
            .map(|i| format!("\"{}\"", r.columns[i]))
            .collect();
        writeln!(f, "{}", header.join(","))?;
        for row in &r.rows {
            let cells: Vec<String> = std::iter::once(0)
                .chain(idx.iter().copied())
                .map(|i| format!("{:e}", row[i]))
                .collect();
            writeln!(f, "{}", cells.join(","))?;
        }
        f.flush()?;
        Ok(())
    };
    let outputs: Vec<&str> = c
        .record
        .iter()
        .map(String::as_str)
        .filter(|n| !inputs.contains(n))
        .collect();
    write(dir.join(format!("{stem}_ref.csv")), &outputs)?;
    let driven: Vec<&str> = c.inputs.iter().map(|(n, _)| n.as_str()).collect();
    if !driven.is_empty() {
        write(dir.join(format!("{stem}_in.csv")), &driven)?;
    }
    let stop = c.duration_s;
    std::fs::write(
        dir.join(format!("{stem}_ref.opt")),
        format!(
            "StartTime,0.0\nStopTime,{stop:e}\nStepSize,{:e}\nRelTol,1e-4\n",
            c.step_s
        ),
    )
    .with_context(|| format!("writing {stem}_ref.opt"))?;
    Ok(())
}

fn write_csv(path: &Path, r: &CaseRun) -> anyhow::Result<()> {
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("writing {}", path.display()))?;
    w.write_record(&r.columns)?;
    for row in &r.rows {
        w.write_record(row.iter().map(|v| format!("{v:e}")))?;
    }
    w.flush()?;
    Ok(())
}

fn print_summary(sc: &Scenario, outcomes: &[Outcome]) -> anyhow::Result<()> {
    let mut o = std::io::stdout().lock();
    writeln!(o, "{}", sc.origin)?;
    for (c, out) in sc.cases.iter().zip(outcomes) {
        let r = &out.run;
        let mark = if r.passed() { "PASS" } else { "FAIL" };
        writeln!(o, "  {mark}  {}  ({:.3} s)", c.name, out.wall_s)?;
        if let Some(e) = &r.error {
            writeln!(o, "        error: {}", xml_safe(e))?;
        }
        for v in &r.verdicts {
            writeln!(
                o,
                "        {} {} (line {})",
                if v.pass { "ok  " } else { "FAIL" },
                v.describe(),
                v.line
            )?;
        }
    }
    let failed = outcomes.iter().filter(|o| !o.run.passed()).count();
    writeln!(
        o,
        "{} cases: {} passed, {failed} failed",
        outcomes.len(),
        outcomes.len() - failed
    )?;
    Ok(())
}

/// The JUnit XML of a run: one testsuite for the file, one testcase per case, a failure per
/// failed case listing its failed assertions (measured against expected), an error for a run
/// that stopped early, timings, and the model and target as properties.
fn junit_xml(
    file: &Path,
    sc: &Scenario,
    outcomes: &[Outcome],
    target: &str,
    total_s: f64,
) -> anyhow::Result<Vec<u8>> {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    let failures = outcomes
        .iter()
        .filter(|o| o.run.error.is_none() && !o.run.passed())
        .count();
    let errors = outcomes.iter().filter(|o| o.run.error.is_some()).count();
    let suite_name = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| sc.origin.clone());
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))
        .map_err(xml_err)?;
    let n = outcomes.len().to_string();
    let (f, e, t) = (
        failures.to_string(),
        errors.to_string(),
        format!("{total_s:.6}"),
    );
    let mut suites = BytesStart::new("testsuites");
    suites.push_attribute(("name", "gearphase scenario"));
    suites.push_attribute(("tests", n.as_str()));
    suites.push_attribute(("failures", f.as_str()));
    suites.push_attribute(("errors", e.as_str()));
    suites.push_attribute(("time", t.as_str()));
    w.write_event(Event::Start(suites)).map_err(xml_err)?;
    let mut suite = BytesStart::new("testsuite");
    suite.push_attribute(("name", suite_name.as_str()));
    suite.push_attribute(("tests", n.as_str()));
    suite.push_attribute(("failures", f.as_str()));
    suite.push_attribute(("errors", e.as_str()));
    suite.push_attribute(("skipped", "0"));
    suite.push_attribute(("time", t.as_str()));
    suite.push_attribute(("file", sc.origin.as_str()));
    w.write_event(Event::Start(suite)).map_err(xml_err)?;
    w.write_event(Event::Start(BytesStart::new("properties")))
        .map_err(xml_err)?;
    for (k, v) in [
        ("target", target.to_owned()),
        ("model", "gear pair (gearphase core)".to_owned()),
        ("gearphase.version", env!("CARGO_PKG_VERSION").to_owned()),
    ] {
        let mut p = BytesStart::new("property");
        p.push_attribute(("name", k));
        p.push_attribute(("value", v.as_str()));
        w.write_event(Event::Empty(p)).map_err(xml_err)?;
    }
    w.write_event(Event::End(BytesEnd::new("properties")))
        .map_err(xml_err)?;
    for (c, o) in sc.cases.iter().zip(outcomes) {
        let mut tc = BytesStart::new("testcase");
        let time = format!("{:.6}", o.wall_s);
        tc.push_attribute(("name", c.name.as_str()));
        tc.push_attribute(("classname", suite_name.as_str()));
        tc.push_attribute(("time", time.as_str()));
        w.write_event(Event::Start(tc)).map_err(xml_err)?;
        let r = &o.run;
        if let Some(err) = &r.error {
            let err = xml_safe(err);
            let mut el = BytesStart::new("error");
            el.push_attribute(("message", err.as_str()));
            el.push_attribute(("type", "RunError"));
            w.write_event(Event::Start(el)).map_err(xml_err)?;
            w.write_event(Event::Text(BytesText::new(&err)))
                .map_err(xml_err)?;
            w.write_event(Event::End(BytesEnd::new("error")))
                .map_err(xml_err)?;
        } else if !r.passed() {
            let lines: Vec<String> = r
                .verdicts
                .iter()
                .filter(|v| !v.pass)
                .map(|v| xml_safe(&format!("{} ({}:{})", v.describe(), sc.origin, v.line)))
                .collect();
            let mut el = BytesStart::new("failure");
            let msg = lines.first().cloned().unwrap_or_default();
            el.push_attribute(("message", msg.as_str()));
            el.push_attribute(("type", "AssertionError"));
            w.write_event(Event::Start(el)).map_err(xml_err)?;
            w.write_event(Event::Text(BytesText::new(&lines.join("\n"))))
                .map_err(xml_err)?;
            w.write_event(Event::End(BytesEnd::new("failure")))
                .map_err(xml_err)?;
        }
        let out: Vec<String> = r
            .verdicts
            .iter()
            .map(|v| {
                xml_safe(&format!(
                    "{} {}",
                    if v.pass { "ok" } else { "FAIL" },
                    v.describe()
                ))
            })
            .collect();
        w.write_event(Event::Start(BytesStart::new("system-out")))
            .map_err(xml_err)?;
        w.write_event(Event::Text(BytesText::new(&out.join("\n"))))
            .map_err(xml_err)?;
        w.write_event(Event::End(BytesEnd::new("system-out")))
            .map_err(xml_err)?;
        w.write_event(Event::End(BytesEnd::new("testcase")))
            .map_err(xml_err)?;
    }
    w.write_event(Event::End(BytesEnd::new("testsuite")))
        .map_err(xml_err)?;
    w.write_event(Event::End(BytesEnd::new("testsuites")))
        .map_err(xml_err)?;
    let mut v = w.into_inner();
    v.push(b'\n');
    Ok(v)
}

/// `s` with every control character but newline and tab escaped (`\u{1b}`), for the JUnit
/// XML and the terminal: XML 1.0 has no form for most of them, escaped or not, and an FMU's
/// log may hold any byte.
fn xml_safe(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c.is_control() && c != '\n' && c != '\t' {
            out.extend(c.escape_unicode());
        } else {
            out.push(c);
        }
    }
    out
}

fn xml_err(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("JUnit XML: {e}")
}

/// One panel per recorded signal against time, each assertion's window shaded on the panel of
/// its signal (green passed, red failed). `STEM.png` and `STEM.svg`.
fn plot_case(stem: &Path, c: &scenario::Case, r: &CaseRun) -> anyhow::Result<()> {
    plot::init_fonts()?;
    let signals: Vec<&String> = r
        .columns
        .iter()
        .skip(1)
        .filter(|s| c.record.contains(s))
        .collect();
    if signals.is_empty() || r.rows.is_empty() {
        return Ok(());
    }
    let h = 220 * signals.len() as u32 + 40;
    let stem: PathBuf = stem.to_path_buf();
    crate::render!(&stem, (900, h), |root| {
        root.fill(&WHITE).map_err(|e| anyhow!("{e:?}"))?;
        let root = root
            .titled(&c.name, ("sans-serif", 18))
            .map_err(|e| anyhow!("{e:?}"))?;
        let areas = root.split_evenly((signals.len(), 1));
        let t: Vec<f64> = r.rows.iter().map(|row| row[0]).collect();
        for (area, name) in areas.iter().zip(&signals) {
            let i = r.columns.iter().position(|x| x == *name).unwrap_or(0);
            let y: Vec<f64> = r.rows.iter().map(|row| row[i]).collect();
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for v in y.iter().filter(|v| v.is_finite()) {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
            if !lo.is_finite() {
                (lo, hi) = (0.0, 1.0);
            }
            let pad = ((hi - lo) * 0.05).max(hi.abs() * 1e-6).max(1e-15);
            let (lo, hi) = (lo - pad, hi + pad);
            let t1 = t.last().copied().unwrap_or(1.0).max(1e-12);
            let mut chart = plot::frame(
                area,
                &Frame {
                    x_desc: "time (s)",
                    y_desc: name.as_str(),
                    y_area: 80,
                    ..Frame::default()
                },
                0.0..t1,
                lo..hi,
            )?;
            for (a, v) in c.asserts.iter().zip(&r.verdicts) {
                if &&a.signal != name {
                    continue;
                }
                let col = if v.pass {
                    GREEN.mix(0.15)
                } else {
                    RED.mix(0.2)
                };
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(a.window.0, lo), (a.window.1, hi)],
                        col.filled(),
                    )))
                    .map_err(|e| anyhow!("{e:?}"))?;
            }
            chart
                .draw_series(LineSeries::new(
                    t.iter()
                        .copied()
                        .zip(y.iter().copied())
                        .filter(|p| p.1.is_finite()),
                    BLUE.stroke_width(1),
                ))
                .map_err(|e| anyhow!("{e:?}"))?;
        }
        anyhow::Ok(())
    })
}
