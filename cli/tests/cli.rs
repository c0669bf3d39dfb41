//! The `gearphase` command line: documented columns, formats, and errors for bad input.

use std::process::{Command, Output};

fn gearphase(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gearphase"))
        .args(args)
        .output()
        .expect("run gearphase")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Each bad value exits with status 2 and one line naming the field, value and allowed range.
#[test]
fn bad_values_exit_2_with_one_line() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["sweep", "--cr", "2.5"],
            "mesh.contact_ratio = 2.5: allowed [1, 2]",
        ),
        (&["sweep", "--cr", "NaN"], "mesh.contact_ratio = NaN"),
        (&["sweep", "--zeta", "-0.1"], "mesh.damping_ratio = -0.1"),
        (&["sweep", "--backlash-um", "-3"], "gear.backlash_m"),
        (&["sweep", "--dt", "0"], "solver.step_s = 0"),
        (&["sweep", "--dt", "1e-3"], "solver.step_s"),
        (
            &["sweep", "--dt", "5e-5", "--rpm", "6000"],
            "steps per mesh period",
        ),
        (&["sweep", "--average", "1"], "sweep.average = 1"),
        (&["sweep", "--rpm", "6500:500:50"], "FROM <= TO"),
        (&["sweep", "--rpm", "500:6500:70"], "whole steps"),
        (&["sweep", "--rpm", "fast"], "FROM:TO:STEP"),
        (&["sweep", "--rpm", "-100"], "rpm FROM = -100"),
        (&["sweep", "--fourier-terms", "many"], "--fourier-terms"),
        (&["sweep", "--fourier-terms", "0"], "--fourier-terms"),
        (&["sweep", "--sub-pair", "0.5:1.4"], "--sub-pair"),
        (
            &[
                "sweep",
                "--sub-pair",
                "0.5:1.4:0",
                "--sub-pair",
                "0.4:1.6:0.6",
            ],
            "sum",
        ),
        (&["sweep", "--torque", "inf"], "load.input_torque_n_m"),
        (&["trace", "--rpm", "-5"], "rpm = -5"),
        (&["trace", "--rpm", "3000", "--samples", "1"], "--samples"),
        (&["params", "--k0", "0"], "mesh.mean_stiffness_n_m = 0"),
        (&["sweep", "--gear", "helical"], "helical"),
        (&["sweep", "--no-such-flag"], "--no-such-flag"),
    ];
    for (args, needle) in cases {
        let o = gearphase(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(err.contains(needle), "{args:?}: {err}");
        if !args
            .iter()
            .any(|a| a.starts_with("--no-such") || *a == "helical")
        {
            assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        }
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// A malformed or mistyped TOML config names line and key, with status 2.
#[test]
fn bad_config_file_names_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, "[mesh]\ncontact_ratio = 1.5\ndampnig_ratio = 0.1\n").unwrap();
    let o = gearphase(&["params", "--config", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("line 3") && e.contains("dampnig_ratio"), "{e}");

    std::fs::write(&path, "[mesh]\ncontact_ratio = \"high\"\n").unwrap();
    let o = gearphase(&["params", "--config", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("line 2"), "{}", stderr(&o));

    std::fs::write(&path, "[solver]\nstep_s = -1\n").unwrap();
    let o = gearphase(&["params", "--config", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("solver.step_s = -1"), "{}", stderr(&o));

    // A config that cannot be read is bad input too.
    let o = gearphase(&["params", "--config", "/no/such/file.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/no/such/file.toml"));
}

/// `params --format toml` writes a complete config that `--config` reads back unchanged.
#[test]
fn params_toml_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let o = gearphase(&[
        "params", "--format", "toml", "--gear", "phasing", "--cr", "1.25",
    ]);
    assert!(o.status.success());
    let path = dir.path().join("cfg.toml");
    std::fs::write(&path, &o.stdout).unwrap();
    let o2 = gearphase(&[
        "params",
        "--format",
        "toml",
        "--config",
        path.to_str().unwrap(),
    ]);
    assert!(o2.status.success(), "{}", stderr(&o2));
    assert_eq!(o.stdout, o2.stdout);
    let text = gearphase(&["params"]);
    let text = String::from_utf8(text.stdout).unwrap();
    for needle in ["2716.86 Hz", "3260.2 rpm", "8.856394e-3 m", "204.6063 µm"] {
        assert!(text.contains(needle), "params lacks {needle}:\n{text}");
    }
}

/// A small sweep writes the documented columns, one row per point, in visiting order.
#[test]
fn sweep_writes_documented_columns() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.csv");
    let o = gearphase(&[
        "sweep",
        "--rpm",
        "1000:1200:100",
        "--direction",
        "both",
        "--discard",
        "500",
        "--average",
        "400",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("direction,rpm,rdte_m,odte_m,"),
        "{header}"
    );
    for col in [
        "dte_min_m",
        "dte_max_m",
        "odte_rate_m_s",
        "dte_rms_ac_m",
        "dte_p2p_m",
        "mean_stiffness_n_m",
        "contact_mean_stiffness_n_m",
        "separated_fraction",
        "back_side_fraction",
        "dominant_order",
    ] {
        assert!(header.split(',').any(|c| c == col), "missing {col}");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let order: Vec<(&str, &str)> = rows.iter().map(|r| (r[0], r[1])).collect();
    assert_eq!(
        order,
        vec![
            ("up", "1000.0"),
            ("up", "1100.0"),
            ("up", "1200.0"),
            ("down", "1200.0"),
            ("down", "1100.0"),
            ("down", "1000.0")
        ]
    );
    for r in &rows {
        assert_eq!(r.len(), header.split(',').count());
        let rdte: f64 = r[2].parse().unwrap();
        assert!(rdte > 1.9e-4 && rdte < 2.2e-4, "RDTE {rdte}");
    }
    assert!(!dir.path().join("s.csv.partial").exists());

    let o = gearphase(&[
        "sweep",
        "--rpm",
        "1000",
        "--direction",
        "up",
        "--discard",
        "100",
        "--average",
        "100",
        "--format",
        "json",
    ]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["points"].as_array().unwrap().len(), 1);
    assert_eq!(v["points"][0]["direction"], "up");
    assert!(v["derived"]["natural_frequency_hz"].as_f64().unwrap() > 2716.0);
}

/// A sweep that diverges stops with status 1, an error naming time and speed, and leaves the
/// points computed so far in FILE.partial, never a truncated FILE.
#[test]
fn divergence_stops_with_time_and_speed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.csv");
    let o = gearphase(&[
        "sweep",
        "--backlash-um",
        "0",
        "--rpm",
        "3000:3250:250",
        "--direction",
        "up",
        "--discard",
        "100000",
        "--average",
        "1000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("diverged") && e.contains("3250.0 rpm") && e.contains("t = "),
        "{e}"
    );
    assert!(!out.exists());
    // The partial results stay under their temporary name, which the message gives.
    let kept = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| {
            let n = p.file_name().unwrap().to_string_lossy().into_owned();
            n.starts_with(".d.csv.") && n.ends_with(".partial")
        })
        .expect("a kept partial file");
    assert!(e.contains(&kept.display().to_string()), "{e}");
    let partial = std::fs::read_to_string(&kept).unwrap();
    assert_eq!(partial.lines().count(), 2, "{partial}");
    assert!(!partial.contains("NaN") && !partial.contains("inf"));
}

/// `trace` writes the time series and the spectrum with a mesh-order axis.
#[test]
fn trace_writes_series_and_spectrum() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.csv");
    let spec = dir.path().join("sp.csv");
    let o = gearphase(&[
        "trace",
        "--rpm",
        "3000",
        "--discard",
        "20000",
        "--samples",
        "4000",
        "--out",
        out.to_str().unwrap(),
        "--spectrum",
        spec.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = std::fs::read_to_string(&out).unwrap();
    assert!(t.starts_with(
        "t_s,dte_m,dte_velocity_m_s,mesh_force_n,mesh_stiffness_n_m,contact_state,mesh_phase\n"
    ));
    assert_eq!(t.lines().count(), 4001);
    let s = std::fs::read_to_string(&spec).unwrap();
    assert!(s.starts_with("frequency_hz,mesh_order,amplitude_m\n"));
    // Strongest line at mesh order 1 near the primary resonance.
    let best = s
        .lines()
        .skip(2)
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().unwrap())
                .collect::<Vec<_>>()
        })
        .max_by(|a, b| a[2].total_cmp(&b[2]))
        .unwrap();
    assert!((best[1] - 1.0).abs() < 0.02, "peak order {}", best[1]);
}

#[test]
fn help_teaches() {
    let o = gearphase(&["--help"]);
    let h = String::from_utf8(o.stdout).unwrap();
    assert!(h.contains("Examples:") && h.contains("sweep") && h.contains("trace"));
    let o = gearphase(&["sweep", "--help"]);
    let h = String::from_utf8(o.stdout).unwrap();
    for flag in [
        "--gear",
        "--cr",
        "--zeta",
        "--backlash-um",
        "--torque",
        "--rpm",
        "--direction",
        "--dt",
        "--discard",
        "--average",
        "--fourier-terms",
        "--format",
        "--out",
        "--quiet",
        "--config",
    ] {
        assert!(h.contains(flag), "sweep --help lacks {flag}");
    }
    for (cmd, words) in [
        (
            "continue",
            &[
                "--rpm",
                "--folds",
                "--plot",
                "--sweep",
                "Branch columns",
                "Example",
            ][..],
        ),
        (
            "stability",
            &["--cr-axis", "--zeta-axis", "tongues", "Columns", "Example"][..],
        ),
        (
            "design",
            &["--cr-sum", "--offset", "Columns", "Example"][..],
        ),
    ] {
        let o = gearphase(&[cmd, "--help"]);
        let h = String::from_utf8(o.stdout).unwrap();
        for w in words {
            assert!(h.contains(w), "{cmd} --help lacks {w}");
        }
    }
}

/// `continue`, `stability` and `design` write their documented columns, plots beside, and
/// refuse bad ranges with status 2.
#[test]
fn branch_commands_write_documented_files() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).display().to_string();
    let o = gearphase(&[
        "continue",
        "--rpm",
        "2000:3000",
        "--out",
        &p("b.csv"),
        "--folds",
        &p("f.csv"),
        "--plot",
        &p("b.png"),
        "--sweep",
        "2000:3000:100",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let b = std::fs::read_to_string(p("b.csv")).unwrap();
    assert!(
        b.starts_with("rpm,dte_p2p_m,dte_rms_m,stable,period,"),
        "{b}"
    );
    assert!(b.lines().count() > 20);
    let f = std::fs::read_to_string(p("f.csv")).unwrap();
    assert!(f.starts_with("rpm,kind"), "{f}");
    assert!(
        f.contains(",fold,"),
        "the primary resonance fold near 2670 rpm: {f}"
    );
    assert!(std::fs::metadata(p("b.png")).unwrap().len() > 10_000);
    assert!(std::fs::metadata(p("b.svg")).is_ok());

    let o = gearphase(&[
        "stability",
        "--rpm",
        "5000:8000:100",
        "--cr-axis",
        "1.2:1.8:0.2",
        "--out",
        &p("c.csv"),
        "--plot",
        &p("c.png"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let c = std::fs::read_to_string(p("c.csv")).unwrap();
    assert!(
        c.starts_with("rpm,contact_ratio,spectral_radius,unstable"),
        "{c}"
    );
    assert_eq!(c.lines().count(), 1 + 31 * 4);
    assert!(
        c.lines().any(|l| l.ends_with(",1")),
        "the f_m = 2 f_n tongue is in range"
    );

    let o = gearphase(&[
        "design",
        "--cr1",
        "1.0:1.5:0.5",
        "--offset",
        "0:0.5:0.5",
        "--rpm",
        "1000:2000",
        "--out",
        &p("d.csv"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let d = std::fs::read_to_string(p("d.csv")).unwrap();
    assert!(
        d.starts_with("phase_offset,cr1,cr2,peak_rms_m,peak_p2p_m,folds,complete"),
        "{d}"
    );
    assert_eq!(d.lines().count(), 1 + 4);

    for (args, needle) in [
        (&["continue", "--rpm", "3000:1000"][..], "--rpm"),
        (&["continue", "--rpm", "fast"][..], "--rpm"),
        (&["stability", "--cr-axis", "0.5:1.5:0.1"][..], "--cr-axis"),
        (&["stability", "--rpm", "1000:2000:0"][..], "--rpm"),
        (&["design", "--cr-sum", "9"][..], "--cr-sum"),
        (
            &["design", "--cr-sum", "3.5", "--cr1", "1.0:1.2:0.1"][..],
            "mesh.sub_pairs[2].contact_ratio",
        ),
    ] {
        let o = gearphase(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
}

/// An output that is not a regular file (a FIFO here; `/dev/null` alike) is written in place:
/// the atomic write-then-rename of regular files must not replace it.
#[test]
fn special_file_outputs_are_written_in_place() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    // The reader reports through a channel: were the FIFO replaced, its open would block.
    let (tx, rx) = std::sync::mpsc::channel();
    {
        let fifo = fifo.clone();
        std::thread::spawn(move || tx.send(std::fs::read_to_string(fifo)));
    }
    let o = gearphase(&[
        "stability",
        "--rpm",
        "5000:5100:100",
        "--cr-axis",
        "1.5:1.5:0.1",
        "--out",
        fifo.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = rx
        .recv_timeout(std::time::Duration::from_secs(20))
        .expect("nothing was written to the FIFO")
        .unwrap();
    assert!(text.starts_with("rpm,contact_ratio"), "{text}");
    assert!(
        std::fs::metadata(&fifo).unwrap().file_type().is_fifo(),
        "the FIFO was replaced"
    );
    assert!(!dir.path().join("pipe.partial").exists());
}

/// The common flags are the same on every subcommand that reports progress, and the speed
/// flags are one shared declaration (same wording and defaults where they mean the same).
#[test]
fn common_flags_everywhere() {
    for cmd in ["paper", "sweep", "trace", "continue", "stability", "design"] {
        let o = gearphase(&[cmd, "--help"]);
        let help = String::from_utf8_lossy(&o.stdout);
        assert!(
            help.contains("--quiet")
                && help.contains("No progress bar, progress messages or summary line"),
            "{cmd}: {help}"
        );
    }
    let grid = "Speed grid FROM:TO:STEP in rpm, both ends included";
    for (cmd, default) in [
        ("sweep", "500:6500:50"),
        ("bench", "500:6500:50"),
        ("stability", "1000:10000:20"),
    ] {
        let help = String::from_utf8_lossy(&gearphase(&[cmd, "--help"]).stdout).into_owned();
        assert!(
            help.contains(grid) && help.contains(&format!("[default: {default}]")),
            "{cmd}: {help}"
        );
    }
    for cmd in ["continue", "design"] {
        let help = String::from_utf8_lossy(&gearphase(&[cmd, "--help"]).stdout).into_owned();
        assert!(
            help.contains("Speed range FROM:TO in rpm") && help.contains("[default: 500:6500]"),
            "{cmd}: {help}"
        );
    }
}

/// Hostile and careless input: every case exits 2 with one line naming the flag or field, and
/// nothing is computed first.
#[test]
fn hostile_input_exits_2_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display().to_string();
    let spec = format!("{d}/s.csv");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["sweep", "--dt", "-1e-5"], "solver.step_s = -1e-5"),
        (vec!["sweep", "--dt", "1e-12"], "solver.step_s"),
        (vec!["sweep", "--dt", "5e-324"], "solver.step_s"),
        (
            vec!["sweep", "--fourier-terms", "-3"],
            "--fourier-terms = -3",
        ),
        (
            vec!["sweep", "--config", "/nonexistent/x.toml"],
            "/nonexistent/x.toml",
        ),
        (
            vec!["sweep", "--config", "/dev/zero"],
            "/dev/zero: a device: only regular files are read",
        ),
        (vec!["continue", "--rpm", "0.001:1"], "--rpm = 0.001:1"),
        (vec!["continue", "--rpm", "0.3:1"], "--rpm"),
        (vec!["continue", "--rpm", "90000:1e12"], "--rpm"),
        (vec!["design", "--rpm", "500:1e9"], "--rpm"),
        (
            vec!["trace", "--rpm", "0", "--spectrum", &spec],
            "--rpm = 0",
        ),
        (vec!["sweep", "--out", &d], "--out"),
        (vec!["trace", "--rpm", "3000", "--out", &d], "--out"),
    ];
    for (args, needle) in cases {
        let o = gearphase(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(needle), "{args:?}: {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{args:?}: {e}");
    }
    // A config line of 10 MB with an unknown key is named, not echoed.
    let big = dir.path().join("big.toml");
    std::fs::write(&big, format!("[mesh]\n{} = 1\n", "k".repeat(10_000_000))).unwrap();
    let o = gearphase(&["params", "--config", big.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(o.stderr.len() < 4_000, "{} bytes on stderr", o.stderr.len());
    assert!(std::fs::read_dir(dir.path()).unwrap().all(|e| {
        let n = e.unwrap().file_name();
        !n.to_string_lossy().contains("partial")
    }));
}

/// Outputs are exclusive temporaries renamed into place: two runs writing one file at once
/// leave one run's whole output, and a link where a temporary used to be named is not
/// followed.
#[test]
fn outputs_are_exclusive_and_whole() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.csv");
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, "keep me").unwrap();
    std::os::unix::fs::symlink(&victim, dir.path().join("o.csv.partial")).unwrap();
    let args = |rpm: &'static str| {
        vec![
            "sweep".to_string(),
            "--rpm".into(),
            rpm.into(),
            "--discard".into(),
            "2000".into(),
            "--average".into(),
            "1000".into(),
            "--quiet".into(),
            "--out".into(),
            out.display().to_string(),
        ]
    };
    let bin = env!("CARGO_BIN_EXE_gearphase");
    let a = std::process::Command::new(bin)
        .args(args("500:6500:100"))
        .spawn()
        .unwrap();
    let b = std::process::Command::new(bin)
        .args(args("1000:2000:500"))
        .spawn()
        .unwrap();
    assert!(a.wait_with_output().unwrap().status.success());
    assert!(b.wait_with_output().unwrap().status.success());
    let text = std::fs::read_to_string(&out).unwrap();
    let rows = text.lines().count() - 1;
    assert!(
        rows == 2 * 61 || rows == 2 * 3,
        "{rows} rows: a mix of two runs"
    );
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep me");
    let mode =
        std::os::unix::fs::PermissionsExt::mode(&std::fs::metadata(&out).unwrap().permissions());
    assert_ne!(
        mode & 0o044,
        0,
        "mode {mode:o}: outputs are readable as File::create makes them"
    );
}

/// A reader that goes away is not an error: no panic, exit 0.
#[test]
fn broken_pipe_is_quiet() {
    use std::process::Stdio;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_gearphase"))
        .args([
            "bench",
            "--rpm",
            "1000:1500:500",
            "--repeat",
            "3",
            "--discard",
            "2000",
            "--average",
            "1000",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(o.status.code(), Some(0), "{e}");
}

/// `trace --format json` is serialized straight from the trace, without a document tree: two
/// million samples fit in an address space of 1.5 GB (the tree took ~930 bytes a sample).
#[test]
fn json_trace_is_streamed() {
    if std::process::Command::new("prlimit")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!("prlimit not installed; skipped");
        return;
    }
    let o = std::process::Command::new("prlimit")
        .arg("--as=1500000000")
        .arg(env!("CARGO_BIN_EXE_gearphase"))
        .args([
            "trace",
            "--rpm",
            "3000",
            "--discard",
            "1000",
            "--samples",
            "2000000",
            "--format",
            "json",
            "--quiet",
            "--out",
            "/dev/null",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A continuation reports only what lies inside the requested range.
#[test]
fn continuation_stays_in_its_range() {
    let o = gearphase(&["continue", "--rpm", "2000:2600", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    let mut rows = 0;
    for line in text.lines().skip(1) {
        let rpm: f64 = line.split(',').next().unwrap().parse().unwrap();
        assert!((2000.0..=2600.0).contains(&rpm), "{line}");
        rows += 1;
    }
    assert!(rows > 5, "{text}");
}

/// The model flags' help comes from the schema: each names its config path and the schema's
/// range (no range is written in the CLI).
#[test]
fn flag_help_is_the_schema() {
    let help = String::from_utf8_lossy(&gearphase(&["sweep", "--help"]).stdout).into_owned();
    let flat = help.split_whitespace().collect::<Vec<_>>().join(" ");
    for f in gearphase::schema::FIELDS {
        let path = f.name;
        let used = [
            "mesh.contact_ratio",
            "mesh.damping_ratio",
            "mesh.mean_stiffness_n_m",
            "solver.step_s",
            "sweep.discard",
            "sweep.average",
        ];
        if used.contains(&path) {
            let range = format!(
                "in [{}, {}]",
                gearphase::schema::fmt_number(f.min),
                gearphase::schema::fmt_number(f.max)
            );
            assert!(
                flat.contains(&format!("{range} (paper: ")),
                "{path}: {range}"
            );
            assert!(flat.contains(&format!("config {path})")), "{path}");
        }
    }
    assert!(
        flat.contains("(2b, µm); in [0, 1e5] (paper: 400; config gear.backlash_m)"),
        "{flat}"
    );
}

/// `gearphase modes` of the paper pair: a rigid mode and f_n (reference: `params`' f_n), and a
/// bad train file is named with its element.
#[test]
fn modes_of_the_pair_and_bad_trains() {
    let o = gearphase(&["modes"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows[0], "mode,frequency_hz,rigid,shape");
    assert!(rows[1].starts_with("1,0,true,"), "{text}");
    let f: f64 = rows[2].split(',').nth(1).unwrap().parse().unwrap();
    assert!((f - 2716.859).abs() < 1e-3, "{f}");
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("t.toml");
    std::fs::write(&bad, "[[train.body]]\nname = \"a\"\ninertia_kg_m2 = 1.0\n[[train.shaft]]\nfrom = \"a\"\nto = \"b\"\nstiffness_n_m_rad = 1.0\n").unwrap();
    let o = gearphase(&["modes", "--train", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("train.shaft[1].to"), "{}", stderr(&o));
    // A stage's pair keys are checked by the pair's schema rows, named in the train.
    std::fs::write(&bad, "[[train.body]]\nname = \"a\"\ninertia_kg_m2 = 1.0\n[[train.body]]\nname = \"b\"\ninertia_kg_m2 = 1.0\n[[train.mesh]]\ndriver = \"a\"\ndriven = \"b\"\n[train.mesh.mesh]\ncontact_ratio = 3.0\n").unwrap();
    for cmd in ["modes", "campbell", "sweep"] {
        let o = gearphase(&[cmd, "--train", bad.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{cmd}");
        assert!(
            stderr(&o).contains("train.mesh[1].mesh.contact_ratio"),
            "{cmd}: {}",
            stderr(&o)
        );
    }
}

/// `gearphase sweep --train FILE --plot STEM` draws the Campbell-over-sweep figure, Fig. 6's panels
/// with every mesh a curve, and one waterfall map per mesh, each as PNG and SVG.
#[test]
fn train_sweep_plots_every_figure() {
    let train = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/trains/two-stage.toml"
    );
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("t");
    let o = gearphase(&[
        "sweep",
        "--train",
        train,
        "--rpm",
        "1000:2000:500",
        "--direction",
        "up",
        "--out",
        dir.path().join("t.csv").to_str().unwrap(),
        "--plot",
        stem.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for name in ["t", "t-metrics", "t-waterfall-mesh-1", "t-waterfall-mesh-2"] {
        for ext in ["png", "svg"] {
            let p = dir.path().join(format!("{name}.{ext}"));
            assert!(
                std::fs::metadata(&p)
                    .map(|m| m.len() > 1000)
                    .unwrap_or(false),
                "{p:?}"
            );
        }
    }
}

/// `gearphase trace --train`: one column per mesh quantity, shaft and body, one row per step;
/// the DTE column is mesh 1's DTE (reference: the pair's trace at the same speed, which the
/// pair as a train reproduces), and bad --samples are refused.
#[test]
fn train_trace_writes_every_element() {
    let train = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/trains/two-stage.toml"
    );
    let o = gearphase(&["trace", "--train", train, "--rpm", "3000", "--samples", "5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows.len(), 6);
    let head: Vec<&str> = rows[0].split(',').collect();
    assert_eq!(head.len(), 1 + 2 * 5 + 3 + 6, "{}", rows[0]);
    assert_eq!(head[1], "mesh[1].dte_m");
    assert_eq!(head[19], "body[6].speed_rad_s");
    // The motor is held at the commanded speed: 3000 rpm.
    let motor: f64 = rows[1].split(',').nth(14).unwrap().parse().unwrap();
    assert!(
        (motor - 3000.0 * std::f64::consts::TAU / 60.0).abs() < 1e-9,
        "{motor}"
    );
    let pair = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/trains/paper-pair.toml"
    );
    let t = gearphase(&["trace", "--train", pair, "--rpm", "3000", "--samples", "3"]);
    let p = gearphase(&["trace", "--rpm", "3000", "--samples", "3"]);
    let (t, p) = (
        String::from_utf8_lossy(&t.stdout).into_owned(),
        String::from_utf8_lossy(&p.stdout).into_owned(),
    );
    for (a, b) in t.lines().skip(1).zip(p.lines().skip(1)) {
        let x: f64 = a.split(',').nth(1).unwrap().parse().unwrap();
        let y: f64 = b.split(',').nth(1).unwrap().parse().unwrap();
        assert!((x - y).abs() < 1e-12 * y.abs(), "{x} vs {y}");
    }
    for bad in ["0", "-1", "20000000"] {
        let o = gearphase(&["trace", "--train", train, "--rpm", "3000", "--samples", bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
    }
}

/// The gear-train commands' own flags are bounded and named when refused (exit 2).
#[test]
fn train_command_flags_are_bounded() {
    for (args, name) in [
        (&["campbell", "--max-rpm", "-5"][..], "max_rpm"),
        (&["campbell", "--max-rpm", "1e6"][..], "max_rpm"),
        (&["campbell", "--harmonics", "0"][..], "harmonics"),
        (&["campbell", "--harmonics", "65"][..], "harmonics"),
        (
            &[
                "sweep",
                "--train",
                concat!(
                    env!("CARGO_MANIFEST_DIR"),
                    "/../examples/trains/paper-pair.toml"
                ),
                "--rpm",
                "0:99000:1000",
            ][..],
            "solver.step_s",
        ),
    ] {
        let o = gearphase(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains(name), "{args:?}: {}", stderr(&o));
    }
}

/// `gearphase sweep --train` of the paper pair as a train writes the pair's metrics, one row per
/// speed and mesh (reference: `gearphase sweep` on the same grid, the same numbers to 1e-12).
#[test]
fn train_sweep_of_the_pair_file_is_the_pair_sweep() {
    let train = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/trains/paper-pair.toml"
    );
    let flags = ["--rpm", "3000:3400:200", "--direction", "up"];
    let t = gearphase(&[&["sweep", "--train", train][..], &flags[..]].concat());
    assert!(t.status.success(), "{}", stderr(&t));
    let p = gearphase(&[&["sweep"][..], &flags[..]].concat());
    let (t, p) = (
        String::from_utf8_lossy(&t.stdout).into_owned(),
        String::from_utf8_lossy(&p.stdout).into_owned(),
    );
    let (tr, pr): (Vec<&str>, Vec<&str>) = (t.lines().collect(), p.lines().collect());
    assert_eq!(tr.len(), pr.len());
    assert!(tr[0].starts_with("direction,rpm,mesh,rdte_m"), "{}", tr[0]);
    for (a, b) in tr[1..].iter().zip(&pr[1..]) {
        let a: Vec<&str> = a.split(',').collect();
        let b: Vec<&str> = b.split(',').collect();
        assert_eq!(a[2], "mesh");
        for (x, y) in a[3..].iter().zip(&b[2..]) {
            let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
            assert!(
                (x - y).abs() <= 1e-12 * x.abs().max(y.abs()) + 1e-18,
                "{x} vs {y}"
            );
        }
    }
}

/// `sweep` and `trace` take `--train FILE`: the file is the model, so the pair's model flags
/// are refused and named; the protocol flags apply to it; the pair-only outputs and the
/// train-only ones are refused where they do not fit (exit 2 each).
#[test]
fn train_files_in_sweep_and_trace_take_only_the_flags_that_fit() {
    let train = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/trains/paper-pair.toml"
    );
    for (args, name) in [
        (&["sweep", "--train", train, "--cr", "1.5"][..], "--cr"),
        (
            &["sweep", "--train", train, "--gear", "phasing"][..],
            "--gear",
        ),
        (
            &["trace", "--train", train, "--rpm", "3000", "--torque", "50"][..],
            "--torque",
        ),
        (&["modes", "--train", train, "--k0", "1e8"][..], "--k0"),
        (
            &[
                "trace", "--train", train, "--rpm", "3000", "--format", "json",
            ][..],
            "--format",
        ),
        (
            &[
                "trace",
                "--train",
                train,
                "--rpm",
                "3000",
                "--approach",
                "down",
            ][..],
            "--approach",
        ),
        (
            &[
                "trace",
                "--train",
                train,
                "--rpm",
                "3000",
                "--spectrum",
                "s.csv",
            ][..],
            "--spectrum",
        ),
        (&["sweep", "--shafts", "s.csv"][..], "--train"),
        (&["sweep", "--plot", "p"][..], "--train"),
        (
            &["sweep", "--train", train, "--dt", "1e-2"][..],
            "solver.step_s",
        ),
        (
            &["trace", "--train", train, "--rpm", "3000", "--grid", "x"][..],
            "--grid",
        ),
    ] {
        let o = gearphase(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(name), "{args:?}: {}", stderr(&o));
    }
    let o = gearphase(&["sweep", "--train", train, "--cr", "1.5"]);
    assert!(
        stderr(&o).contains("--cr is a flag of the pair's model, not taken with --train"),
        "{}",
        stderr(&o)
    );
    // --discard and --samples reach the train: the pair's trace and the pair file's trace with
    // the same protocol flags agree (reference: the pair's own solver, to 1e-12), and a
    // shorter transient gives another trace.
    let flags = ["--rpm", "3000", "--samples", "3", "--discard", "200"];
    let t = gearphase(&[&["trace", "--train", train][..], &flags[..]].concat());
    let p = gearphase(&[&["trace"][..], &flags[..]].concat());
    let d = gearphase(&["trace", "--train", train, "--rpm", "3000", "--samples", "3"]);
    assert!(t.status.success(), "{}", stderr(&t));
    let col = |o: &Output| -> Vec<f64> {
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
            .collect()
    };
    let (t, p, d) = (col(&t), col(&p), col(&d));
    assert_eq!((t.len(), p.len()), (3, 3));
    for (x, y) in t.iter().zip(&p) {
        assert!((x - y).abs() <= 1e-12 * y.abs(), "{x} vs {y}");
    }
    assert!(
        t.iter().zip(&d).any(|(x, y)| x != y),
        "--discard did not apply"
    );
}

/// The FMU and ROS 2 scenario targets are cargo features: without them the command line
/// depends on the core alone (`cargo tree`, which reads the lock file only).
#[test]
fn without_default_features_the_cli_depends_on_the_core_alone() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let o = Command::new(cargo)
        .args([
            "tree",
            "--offline",
            "--locked",
            "-p",
            "gearphase-cli",
            "--no-default-features",
            "-e",
            "normal",
            "--prefix",
            "none",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo tree");
    assert!(o.status.success(), "{}", stderr(&o));
    let tree = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(tree.contains("gearphase v"), "{tree}");
    for face in [
        "gearphase-master",
        "gearphase-ros",
        "gearphase-fmu",
        "ros2-client",
    ] {
        assert!(!tree.contains(face), "{face} in:\n{tree}");
    }
}

/// A train sweep's outputs are all checked before the work: a bad --shafts leaves no --out,
/// names --shafts, and may not be --out's file; a plot stem with a dot keeps it.
#[test]
fn train_sweep_outputs_are_checked_first_and_named() {
    let train = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/trains/two-stage.toml"
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("a.csv");
    let fast = [
        "--rpm",
        "1000:1500:500",
        "--discard",
        "100",
        "--average",
        "100",
    ];
    let run =
        |extra: &[&str]| gearphase(&[&["sweep", "--train", train][..], &fast[..], extra].concat());
    let o = run(&[
        "--out",
        out.to_str().unwrap(),
        "--shafts",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--shafts"), "{}", stderr(&o));
    assert!(!out.exists(), "--out written although --shafts was refused");
    let o = run(&[
        "--out",
        out.to_str().unwrap(),
        "--shafts",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!out.exists());
    let stem = dir.path().join("run.v1");
    let o = run(&["--direction", "up", "--plot", stem.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for name in [
        "run.v1.png",
        "run.v1-metrics.svg",
        "run.v1-waterfall-mesh-2.png",
    ] {
        assert!(dir.path().join(name).is_file(), "{name} missing");
    }
    assert!(!dir.path().join("run.png").exists());
}
