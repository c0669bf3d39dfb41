use super::*;

fn err(text: &str) -> ScenarioError {
    Scenario::from_toml_str(text, "s.toml").unwrap_err()
}

const OK_CASE: &str = r#"
[[case]]
name = "rest"
duration_s = 0.01
record = ["dte"]
assert = [{ signal = "dte", stat = "mean", expected = 0.0, tolerance = 1.0 }]
"#;

/// Every error names the file, the line and the field, before anything runs.
#[test]
fn errors_name_file_line_and_field() {
    assert!(Scenario::from_toml_str(OK_CASE, "s.toml").is_ok());
    let e = err(&OK_CASE.replace("record = [\"dte\"]", "record = [\"dtee\"]"));
    assert_eq!((e.line, e.field.as_str()), (5, "case[1].record[1]"), "{e}");
    assert!(
        e.to_string()
            .starts_with("s.toml:5: case[1].record[1]: unknown signal \"dtee\""),
        "{e}"
    );
    let e = err(&OK_CASE.replace("stat = \"mean\"", "stat = \"median\""));
    assert_eq!(
        (e.line, e.field.as_str()),
        (6, "case[1].assert[1].stat"),
        "{e}"
    );
    let e = err(&OK_CASE.replace("stat = \"mean\",", "stat = \"mean\", window = [0.0, 0.5],"));
    assert_eq!(e.field, "case[1].assert[1].window", "{e}");
    assert!(e.reason.contains("not inside the run"), "{e}");
    let e = err(&OK_CASE.replace("tolerance = 1.0", "tolerance = -1.0"));
    assert_eq!(e.field, "case[1].assert[1].tolerance", "{e}");
    let e = err(&OK_CASE.replace("duration_s = 0.01", "duration_s = 0.01\nstep_s = 3e-6"));
    assert_eq!(e.field, "case[1].step_s", "{e}");
    let e = err(&OK_CASE.replace(
        "name = \"rest\"",
        "name = \"rest\"\nset = { \"mesh.contact_ratio\" = 9.0 }",
    ));
    assert_eq!(
        (e.line, e.field.as_str()),
        (4, "case[1].set.mesh.contact_ratio"),
        "{e}"
    );
    let e = err(&format!(
        "{OK_CASE}\n[[case]]\nname = \"rest\"\nduration_s = 1.0\n"
    ));
    assert!(e.reason.contains("another case"), "{e}");
    let e = err("[[case]]\nname = \"x\"\nduration_s = 1.0\nbogus = 1\n");
    assert_eq!(e.line, 4, "{e}");
    let e = err("[[case]\n");
    assert_eq!((e.line, e.field.as_str()), (1, "(syntax)"), "{e}");
    let e = err(&OK_CASE.replace(
        "record = [\"dte\"]",
        "record = [\"dte\"]\ninput = [{ signal = \"input_speed\", kind = \"ramp\", t0_s = 1.0, t1_s = 0.5, from = 0.0, to = 1.0 }]",
    ));
    assert_eq!(e.field, "case[1].input[1].t1_s", "{e}");
    assert!(err("").reason.contains("at least one"));
}

/// Closed forms of the timelines, and the run-up in rpm/s as a ramp in rad/s.
#[test]
fn timelines() {
    assert_eq!(Timeline::Hold(3.0).at(1e9), 3.0);
    let s = Timeline::Step {
        t_s: 1.0,
        before: 1.0,
        after: 2.0,
    };
    assert_eq!((s.at(0.999), s.at(1.0)), (1.0, 2.0));
    let r = Timeline::Ramp {
        t0_s: 1.0,
        t1_s: 3.0,
        from: 0.0,
        to: 10.0,
    };
    assert_eq!((r.at(0.0), r.at(2.0), r.at(9.0)), (0.0, 5.0, 10.0));
    let t = Timeline::Table(vec![(0.0, 0.0), (1.0, 2.0), (2.0, 0.0)]);
    assert_eq!(
        (t.at(-1.0), t.at(0.5), t.at(1.5), t.at(5.0)),
        (0.0, 1.0, 1.0, 0.0)
    );
    let sc = Scenario::from_toml_str(
        r#"[[case]]
name = "run-up"
duration_s = 2.0
input = [{ signal = "input_speed", kind = "runup", from_rpm = 1000.0, to = 2000.0, rate_rpm_s = 1000.0 }]
"#,
        "s.toml",
    )
    .unwrap();
    let tl = &sc.cases[0].inputs[0].1;
    let rpm = |x: f64| x * 30.0 / std::f64::consts::PI;
    assert!((rpm(tl.at(0.0)) - 1000.0).abs() < 1e-9);
    assert!((rpm(tl.at(0.5)) - 1500.0).abs() < 1e-9);
    assert!((rpm(tl.at(1.5)) - 2000.0).abs() < 1e-9);
}

/// Reference: the static equilibrium of Eq. 3 at zero speed, x = b + F/k(0) with F = Ti/r1
/// (docs/MODEL.md), to 1e-12 relative. The right expectation passes, a wrong one fails with
/// the measured value in its verdict.
#[test]
fn core_run_judges_against_a_closed_form() {
    let d = crate::params::Derived::of(&Config::default());
    let want = d.half_backlash_m + d.static_force_n / d.k_max_n_m;
    let text = format!(
        r#"[[case]]
name = "rest"
duration_s = 0.002
record = ["dte", "contact_state"]
assert = [
  {{ signal = "dte", stat = "mean", expected = {want:e}, rel_tolerance = 1e-12 }},
  {{ signal = "dte", stat = "mean", expected = {wrong:e}, rel_tolerance = 1e-12 }},
  {{ signal = "contact_state", stat = "contact_loss_fraction", max = 0.0 }},
  {{ signal = "dte", stat = "no_divergence", min = 1.0 }},
]
"#,
        wrong = want * 1.001
    );
    let sc = Scenario::from_toml_str(&text, "s.toml").unwrap();
    let r = run(&sc.cases[0]);
    assert!(r.error.is_none(), "{:?}", r.error);
    assert_eq!(r.rows.len(), 201, "samples at 0, h, ..., 200 h");
    let v = &r.verdicts;
    assert!(v[0].pass && !v[1].pass && v[2].pass && v[3].pass, "{v:?}");
    assert!((v[1].measured - want).abs() < 1e-12 * want);
    assert!(!r.passed());
}

/// Reference: synthetic signals with known statistics (a sine of amplitude A over whole
/// periods: AC RMS A/sqrt 2, p2p 2A; order 2 of a 50-tooth pinion at 2 pi rad/s is 100 Hz; a
/// decay settles into its band at the closed-form time).
#[test]
fn statistics_of_known_signals() {
    let n = 20_000;
    let dt = 1e-5;
    let time: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
    let speed = vec![std::f64::consts::TAU; n];
    let f = 100.0;
    let x: Vec<f64> = time
        .iter()
        .map(|t| 3.0 * (std::f64::consts::TAU * f * t).sin())
        .collect();
    let a = |stat, band| Assertion {
        signal: "dte".into(),
        stat,
        window: (0.0, 0.2),
        band,
        check: Check::Within {
            lo: f64::NEG_INFINITY,
            hi: f64::INFINITY,
        },
        reference: None,
        line: 1,
    };
    let m = |stat| a(stat, None).judge(&time, &x, &speed, 50.0, false).measured;
    assert!(
        (m(Stat::AcRms) - 3.0 / 2f64.sqrt()).abs() < 1e-9,
        "{}",
        m(Stat::AcRms)
    );
    assert!((m(Stat::P2p) - 6.0).abs() < 1e-6);
    assert!(
        (m(Stat::DominantOrder) - 2.0).abs() < 1e-3,
        "{}",
        m(Stat::DominantOrder)
    );
    let decay: Vec<f64> = time.iter().map(|t| (-t / 0.01).exp()).collect();
    let s = a(Stat::SettlingTime, Some((-0.05, 0.05))).judge(&time, &decay, &speed, 50.0, false);
    // exp(-t/0.01) = 0.05 at t = 0.01 ln 20 = 0.029957 s; the first sample inside after it.
    assert!(
        (s.measured - 0.01 * 20f64.ln()).abs() < 2e-5,
        "{}",
        s.measured
    );
    assert!(
        a(Stat::NoDivergence, None)
            .judge(&time, &x, &speed, 50.0, true)
            .measured
            == 0.0
    );
}

/// Reference: the tube's closed form. A sine against itself shifted by 0.1 ms: outside a
/// tube without time shift by about A w dt (the slope times the shift), inside once the shift
/// is allowed; a constant offset leaves the tube by the offset less the tolerance.
#[test]
fn reference_tube() {
    let dt = 1e-5;
    let t: Vec<f64> = (0..20_000).map(|k| k as f64 * dt).collect();
    let w = std::f64::consts::TAU * 100.0;
    let ref_v: Vec<f64> = t.iter().map(|t| (w * t).sin()).collect();
    let x: Vec<f64> = t.iter().map(|t| (w * (t - 1e-4)).sin()).collect();
    let tube = |shift_s: f64, abs: f64| Reference {
        time: t.clone(),
        value: ref_v.clone(),
        abs,
        rel: 0.0,
        shift_s,
    };
    // From 0.2 ms on: before, the shifted signal's past lies before the reference's start.
    let worst = |r: &Reference, x: &[f64]| {
        t.iter()
            .zip(x)
            .filter(|(t, _)| **t >= 2e-4)
            .filter_map(|(t, x)| r.excess(*t, *x))
            .fold(0.0, f64::max)
    };
    let e = worst(&tube(0.0, 1e-3), &x);
    assert!((e - (w * 1e-4 - 1e-3)).abs() < 2e-3, "{e}");
    assert_eq!(worst(&tube(1.2e-4, 1e-9), &x), 0.0);
    let off: Vec<f64> = ref_v.iter().map(|v| v + 0.01).collect();
    assert!((worst(&tube(0.0, 0.004), &off) - 0.006).abs() < 1e-12);
    // Parsing: quoted header, the named column, errors with the row.
    let (tt, vv) = parse_reference_csv("\"time\",\"dte\"\n0,1\n1,2\n", "dte").unwrap();
    assert_eq!((tt, vv), (vec![0.0, 1.0], vec![1.0, 2.0]));
    assert_eq!(
        parse_reference_csv("time,dte\n0,1\n\n1,x\n", "dte"),
        Err(ReferenceCsvError::NotANumber { line: 4, column: 2 })
    );
    assert!(parse_reference_csv("time,dte\n0,1\n1,2\n", "force")
        .unwrap_err()
        .to_string()
        .contains("no column"));
    // Quoted cells may hold the separator; the other columns need not be numbers; lines may be
    // ragged where the two columns are there.
    let (tt, vv) = parse_reference_csv(
        "time,\"a, b\",dte\n0,\"x, y\",1\n 1 , z , 2 ,extra\n",
        "dte",
    )
    .unwrap();
    assert_eq!((tt, vv), (vec![0.0, 1.0], vec![1.0, 2.0]));
    for (text, want) in [
        ("", "empty"),
        ("time,dte\n0,1\n", "two data lines"),
        ("time,dte\n1,1\n0,2\n", "line 3: time 0 goes back"),
        ("time,dte\n0,1\n1,inf\n", "line 3: column 2"),
        ("time,dte\n0,1\n1\n", "line 3: column 2"),
        ("time,dte\n0,\"1\n", "line"),
    ] {
        let e = parse_reference_csv(text, "dte").unwrap_err().to_string();
        assert!(e.contains(want), "{text:?}: {e}");
    }
}

/// A train of one pair is the pair: `examples/trains/paper-pair.toml` as a scenario's model
/// (signals named as GearTrain.fmu names them) gives the pair scenario's DTE and mesh force at
/// 3000 rpm to 1e-12 of their largest magnitude, and the train's vocabulary is checked.
#[test]
fn a_train_of_one_pair_is_the_pair() {
    let train = include_str!("../../examples/trains/paper-pair.toml");
    let read = |name: &str| -> Result<String, String> {
        if name == "paper-pair.toml" {
            Ok(train.to_string())
        } else {
            Err(format!("{name}: not here"))
        }
    };
    let case = |model: &str, prefix: &str| {
        format!(
            r#"{model}
[[case]]
name = "3000 rpm"
duration_s = 0.05
record = ["{prefix}dte", "{prefix}mesh_force"]
input = [{{ signal = "input_speed", kind = "hold", value = 314.159265 }}]
"#
        )
    };
    let pair = Scenario::from_toml_str(&case("", ""), "pair.toml").unwrap();
    let as_train = Scenario::parse(
        &case("[model]\ntrain = \"paper-pair.toml\"", "mesh."),
        "t.toml",
        &read,
    )
    .unwrap();
    let (a, b) = (run(&pair.cases[0]), run(&as_train.cases[0]));
    assert!(
        a.error.is_none() && b.error.is_none(),
        "{:?} {:?}",
        a.error,
        b.error
    );
    assert_eq!(a.rows.len(), b.rows.len());
    for (ca, cb) in [(1, 1), (2, 2)] {
        let scale = a.rows.iter().map(|r| r[ca].abs()).fold(0.0, f64::max);
        let worst = a
            .rows
            .iter()
            .zip(&b.rows)
            .map(|(x, y)| (x[ca] - y[cb]).abs())
            .fold(0.0, f64::max);
        assert!(
            worst <= 1e-12 * scale,
            "column {ca}: {worst:e} of {scale:e}"
        );
    }
    // The train's names: a pair signal is unknown there, and a train has no `set`.
    let e = Scenario::parse(
        &case("[model]\ntrain = \"paper-pair.toml\"", ""),
        "t.toml",
        &read,
    )
    .unwrap_err();
    assert!(e.to_string().contains("unknown signal \"dte\""), "{e}");
    assert!(e.to_string().contains("mesh.dte"), "{e}");
    let e = Scenario::parse(
        "[model]\ntrain = \"paper-pair.toml\"\nset = { \"mesh.gear\" = \"phasing\" }\n[[case]]\nname = \"a\"\nduration_s = 0.01\n",
        "t.toml",
        &read,
    )
    .unwrap_err();
    assert!(e.to_string().contains("t.toml:3: model.set.mesh.gear: the core's train model takes its parameters from its file"), "{e}");
}

/// A scenario's model names a config file or a train file, not both, and a bad train file is
/// named with its line and field.
#[test]
fn model_train_errors() {
    let read = |name: &str| -> Result<String, String> {
        match name {
            "bad.toml" => Ok("[train]\ninput = \"nobody\"\n".into()),
            "pair.toml" => Ok(String::new()),
            _ => Err(format!("{name}: not here")),
        }
    };
    let case = "[[case]]\nname = \"a\"\nduration_s = 0.01\n";
    let e = Scenario::parse(
        &format!("[model]\nconfig = \"pair.toml\"\ntrain = \"bad.toml\"\n{case}"),
        "s.toml",
        &read,
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .starts_with("s.toml:3: model.train: give a config file or a train file, not both"),
        "{e}"
    );
    let e = Scenario::parse(
        &format!("[model]\ntrain = \"bad.toml\"\n{case}"),
        "s.toml",
        &read,
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("s.toml:2: model.train: "), "{e}");
    let e = Scenario::parse(
        &format!("[model]\ntrain = \"gone.toml\"\n{case}"),
        "s.toml",
        &read,
    )
    .unwrap_err();
    assert!(e.to_string().contains("gone.toml: not here"), "{e}");
}

/// A non-finite sample anywhere in a window fails every statistic, whatever its bounds, and
/// the verdict names the first such time; a window with no sample fails too. (Folds with
/// `f64::max` skip NaN, a tube skips it, a band never contains it: each would otherwise pass.)
#[test]
fn non_finite_samples_fail_every_assertion() {
    let time: Vec<f64> = (0..100).map(|k| k as f64 * 1e-3).collect();
    let speed = vec![1.0; time.len()];
    let mut x: Vec<f64> = time.iter().map(|t| t.sin()).collect();
    x[40] = f64::NAN;
    x[70] = f64::INFINITY;
    let all_nan = vec![f64::NAN; time.len()];
    let reference = Reference {
        time: time.clone(),
        value: time.iter().map(|t| t.sin()).collect(),
        abs: 1.0,
        rel: 0.0,
        shift_s: 0.0,
    };
    let any = Check::Within {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };
    for stat in [
        Stat::Max,
        Stat::Min,
        Stat::Mean,
        Stat::Rms,
        Stat::AcRms,
        Stat::P2p,
        Stat::ContactLossFraction,
        Stat::SettlingTime,
        Stat::Reference,
        Stat::NoDivergence,
    ] {
        let a = Assertion {
            signal: "dte".into(),
            stat,
            window: (0.0, 0.099),
            band: (stat == Stat::SettlingTime).then_some((-10.0, 10.0)),
            check: any,
            reference: (stat == Stat::Reference).then(|| reference.clone()),
            line: 3,
        };
        for signal in [&x, &all_nan] {
            let v = a.judge(&time, signal, &speed, 20.0, false);
            assert!(!v.pass, "{stat:?}: {v:?}");
            let at = if signal[0].is_nan() { "0" } else { "0.04" };
            let want = format!("non-finite sample (NaN) at t = {at} s");
            assert_eq!(v.note.as_deref(), Some(want.as_str()), "{stat:?}");
            assert!(v.describe().contains(&want), "{}", v.describe());
        }
        // The same window before the bad samples passes (the check is of the window only,
        // but for no_divergence, which judges the whole run).
        let early = Assertion {
            window: (0.0, 0.03),
            ..a.clone()
        };
        let v = early.judge(&time, &x, &speed, 20.0, false);
        assert_eq!(v.pass, stat != Stat::NoDivergence, "{stat:?}: {v:?}");
        let empty = Assertion {
            window: (0.5, 0.6),
            ..a
        };
        if stat != Stat::NoDivergence {
            let v = empty.judge(&time, &x, &speed, 20.0, false);
            assert!(!v.pass && v.note.as_deref() == Some("no sample in the window"));
        }
    }
}

/// A signal still outside its band at the window's end never settles: the assertion fails
/// even with bounds the window's length would meet (it measured that length before).
#[test]
fn never_settling_fails() {
    let time: Vec<f64> = (0..100).map(|k| k as f64 * 1e-3).collect();
    let speed = vec![1.0; time.len()];
    let grow: Vec<f64> = time.iter().map(|t| t * 100.0).collect();
    let a = Assertion {
        signal: "dte".into(),
        stat: Stat::SettlingTime,
        window: (0.0, 0.099),
        band: Some((-1.0, 1.0)),
        check: Check::Within {
            lo: 0.0,
            hi: f64::INFINITY,
        },
        reference: None,
        line: 1,
    };
    let v = a.judge(&time, &grow, &speed, 20.0, false);
    assert!(!v.pass && v.measured == f64::INFINITY, "{v:?}");
    assert!(
        v.note.as_deref().unwrap().starts_with("never settles"),
        "{v:?}"
    );
    // Settling inside the window still measures the closed-form time: max(2 - 100 t, 0.5)
    // enters the band at t = 0.01 s and stays.
    let fall: Vec<f64> = time.iter().map(|t| (2.0 - 100.0 * t).max(0.5)).collect();
    let v = a.judge(&time, &fall, &speed, 20.0, false);
    assert!(v.pass && (v.measured - 0.01).abs() < 1e-12, "{v:?}");
}

/// Case names with control characters, and names that make one file stem (ignoring case),
/// are refused with the line and both names.
#[test]
fn case_names_that_break_outputs_are_refused() {
    let two = |a: &str, b: &str| {
        format!(
            "[[case]]\nname = \"{a}\"\nduration_s = 0.001\n[[case]]\nname = \"{b}\"\nduration_s = 0.001\n"
        )
    };
    let e = Scenario::from_toml_str(&two("a b", "a_b"), "s.toml").unwrap_err();
    assert!(
        e.to_string()
            .contains("\"a_b\" and \"a b\" make one file name"),
        "{e}"
    );
    let e = Scenario::from_toml_str(&two("Run", "run"), "s.toml").unwrap_err();
    assert_eq!(e.line, 5, "{e}");
    // Names in other scripts keep their letters, so they stay apart.
    assert!(Scenario::from_toml_str(&two("一号", "二号"), "s.toml").is_ok());
    let e = Scenario::from_toml_str(&two("bell\\u0007", "x"), "s.toml").unwrap_err();
    assert!(e.to_string().contains("control character U+0007"), "{e}");
}

/// Values and times that would only fail, or do nothing, once the run reaches them are
/// refused when the scenario is read (line and field named): inputs beyond the schema's
/// bounds, a change after the run's end, a negative run-up rate, a third number in a pair.
#[test]
fn run_time_problems_are_found_when_read() {
    let case = |input: &str, assert: &str| {
        format!(
            "[[case]]\nname = \"c\"\nduration_s = 0.01\nrecord = [\"dte\"]\ninput = [{input}]\nassert = [{assert}]\n"
        )
    };
    let ok_assert = r#"{ signal = "dte", stat = "max", max = 1.0 }"#;
    for (input, assert, field, why) in [
        (
            r#"{ signal = "input_speed", kind = "hold", value = 1e300 }"#,
            ok_assert,
            "case[1].input[1]",
            "input_speed reaches 1e300 rad/s; the model takes magnitudes up to 1e5 rad/s",
        ),
        (
            r#"{ signal = "input_speed", kind = "runup", from_rpm = 1000, to = 1e6, rate_rpm_s = 1e9 }"#,
            ok_assert,
            "case[1].input[1]",
            "input_speed reaches 1.04719755119659",
        ),
        (
            r#"{ signal = "load_torque", kind = "ramp", t0_s = 0, t1_s = 0.01, from = 0, to = -2e9 }"#,
            ok_assert,
            "case[1].input[1]",
            "load_torque reaches -2e9 N m",
        ),
        (
            r#"{ signal = "input_torque", kind = "step", t_s = 100, before = 0, after = 10 }"#,
            ok_assert,
            "case[1].input[1].t_s",
            "100 s is after the run's end (0.01 s): it would never act",
        ),
        (
            r#"{ signal = "input_speed", kind = "runup", from_rpm = 1000, to = 2000, rate_rpm_s = -100 }"#,
            ok_assert,
            "case[1].input[1].rate_rpm_s",
            "-100 rpm/s: a rate is positive",
        ),
        (
            r#"{ signal = "input_speed", kind = "table", points = [[0, 1, 3]] }"#,
            ok_assert,
            "(syntax)",
            "exactly two numbers",
        ),
        (
            r#"{ signal = "input_speed", kind = "hold", value = 100 }"#,
            r#"{ signal = "dte", stat = "max", max = 1.0, window = [0, 0.005, 0.01] }"#,
            "(syntax)",
            "exactly two numbers",
        ),
    ] {
        let e = Scenario::from_toml_str(&case(input, assert), "s.toml").unwrap_err();
        assert_eq!(e.field, field, "{e}");
        assert!(e.to_string().contains(why), "{why}: {e}");
    }
}
