use super::*;

fn body(name: &str, j: f64) -> Body {
    Body {
        name: name.into(),
        inertia_kg_m2: j,
        boundary: None,
    }
}

fn shaft(from: &str, to: &str, k: f64) -> Shaft {
    Shaft {
        name: None,
        from: from.into(),
        to: to.into(),
        stiffness_n_m_rad: k,
        damping_n_m_s_rad: None,
        damping_ratio: None,
    }
}

/// The paper's pair as a train: one rigid mode and one elastic mode at the pair's
/// f_n = sqrt(k0 / m_e) / 2 pi (2716.86 Hz, `Derived::natural_frequency_hz`), to 1e-12.
#[test]
fn a_pair_is_the_pair() {
    let cfg = Config::default();
    let modes = Train::from_pair(&cfg).modes().unwrap();
    assert_eq!(modes.len(), 2);
    assert!(modes[0].rigid && modes[0].frequency_hz == 0.0);
    let f_n = cfg.derived().natural_frequency_hz;
    assert!(
        (modes[1].frequency_hz - f_n).abs() < 1e-12 * f_n,
        "{} vs {f_n}",
        modes[1].frequency_hz
    );
    // The rigid mode turns both gears together: r1 phi1 = r2 phi2 (x = 0).
    let v = &modes[0].shape;
    let r = cfg.gear.base_radius_pinion_m;
    assert!((r * v[0] - r * v[1]).abs() < 1e-9 * v[0].abs());
}

/// Two inertias on a shaft: omega^2 = k (1/J1 + 1/J2). A free-free chain of three equal
/// inertias J on equal shafts k: omega^2 = 0, k/J, 3 k/J (closed forms).
#[test]
fn chains_match_closed_forms() {
    let t = Train {
        body: vec![body("a", 0.2), body("b", 0.05)],
        shaft: vec![shaft("a", "b", 3.0e4)],
        ..Train::default()
    };
    let m = t.modes().unwrap();
    let want = (3.0e4_f64 * (1.0 / 0.2 + 1.0 / 0.05)).sqrt() / (2.0 * PI);
    assert!(m[0].rigid);
    assert!((m[1].frequency_hz - want).abs() < 1e-12 * want);
    let (j, k) = (0.01, 5.0e3);
    let t = Train {
        body: vec![body("a", j), body("b", j), body("c", j)],
        shaft: vec![shaft("a", "b", k), shaft("b", "c", k)],
        ..Train::default()
    };
    let m = t.modes().unwrap();
    let f = |w2: f64| w2.sqrt() / (2.0 * PI);
    assert!(m[0].rigid);
    assert!((m[1].frequency_hz - f(k / j)).abs() < 1e-12 * f(k / j));
    assert!((m[2].frequency_hz - f(3.0 * k / j)).abs() < 1e-12 * f(3.0 * k / j));
    // Mode shapes are M-orthonormal.
    for a in &m {
        for b in &m {
            let dot: f64 = a.shape.iter().zip(&b.shape).map(|(x, y)| j * x * y).sum();
            let want = if std::ptr::eq(a, b) { 1.0 } else { 0.0 };
            assert!((dot - want).abs() < 1e-9, "{dot}");
        }
    }
}

/// A body at prescribed speed is held in the modes: one inertia J on a shaft k to a held body
/// has omega^2 = k / J (closed form) and no rigid mode.
#[test]
fn prescribed_speed_holds_the_body() {
    let mut t = Train {
        body: vec![body("motor", 1.0), body("load", 0.04)],
        shaft: vec![shaft("motor", "load", 1.0e4)],
        ..Train::default()
    };
    t.body[0].boundary = Some(Boundary {
        law: Law::Speed,
        ..Boundary::default()
    });
    let m = t.modes().unwrap();
    assert_eq!(m.len(), 1);
    let want = (1.0e4_f64 / 0.04).sqrt() / (2.0 * PI);
    assert!(!m[0].rigid && (m[0].frequency_hz - want).abs() < 1e-12 * want);
    assert_eq!(m[0].shape[0], 0.0);
}

/// Two disconnected stages have two rigid modes.
#[test]
fn disconnected_parts_are_rigid_modes() {
    let mut t = Train::from_pair(&Config::default());
    t.body.push(body("spare", 1.0));
    let m = t.modes().unwrap();
    assert_eq!(m.iter().filter(|m| m.rigid).count(), 2);
}

#[test]
fn bad_elements_are_named() {
    let field = |t: &Train| t.validate().unwrap_err().field().unwrap().to_string();
    let mut t = Train::from_pair(&Config::default());
    t.mesh[0].driven = "nowhere".into();
    assert_eq!(field(&t), "train.mesh[1].driven");
    let mut t = Train::from_pair(&Config::default());
    t.body[1].inertia_kg_m2 = f64::NAN;
    assert_eq!(field(&t), "train.body[2].inertia_kg_m2");
    let mut t = Train::from_pair(&Config::default());
    t.mesh[0].mesh.contact_ratio = 2.5;
    assert_eq!(field(&t), "train.mesh[1].mesh.contact_ratio");
    let mut t = Train::from_pair(&Config::default());
    t.body[0].boundary = Some(Boundary {
        law: Law::Motor,
        stall_torque_n_m: Some(10.0),
        ..Boundary::default()
    });
    assert_eq!(field(&t), "train.body[1].boundary.no_load_speed_rad_s");
    let mut t = Train::from_pair(&Config::default());
    t.body[1].name = "pinion".into();
    assert_eq!(field(&t), "train.body[2].name");
    assert_eq!(field(&Train::default()), "train.body");
}

/// A loop whose speed ratios disagree cannot turn: the element closing it is named.
#[test]
fn inconsistent_loops_are_refused() {
    let mut t = Train::from_pair(&Config::default());
    // Ratio 0.1 / 0.07047 with the base pitch kept (71 teeth).
    t.mesh[0].gear.base_radius_gear_m = 0.1;
    t.mesh[0].gear.teeth_gear = 71;
    t.shaft.push(shaft("pinion", "gear", 1e4));
    assert_eq!(
        t.validate().unwrap_err().field(),
        Some("train.mesh[1]"),
        "{:?}",
        t.validate()
    );
    // At the ratio 1 the loop is consistent.
    t.mesh[0].gear.base_radius_gear_m = t.mesh[0].gear.base_radius_pinion_m;
    t.mesh[0].gear.teeth_gear = 50;
    t.validate().unwrap();
}

/// Reference: involute geometry, base pitch 2 pi r_b / z equal on both gears of a mesh.
/// Base pitches of 22 mm and 8.9 mm in a train file are refused naming both; 0.5 % apart
/// passes. A pair's stage (teeth and radii independent parameters of the pair) is not held
/// to it.
#[test]
fn base_pitches_must_agree() {
    let mut t = TrainConfig::from_pair(&Config::default());
    t.train.mesh[0].gear.teeth_pinion = 20; // 2 pi 0.07047 / 20 = 22 mm against 8.9 mm
    t.validate().unwrap();
    let text = toml::to_string(&t).unwrap();
    let e = TrainConfig::from_toml_str(&text, "t.toml").unwrap_err();
    assert_eq!(
        e.field(),
        Some("train.mesh[1].gear.base_radius_gear_m"),
        "{e}"
    );
    assert!(e.to_string().contains("2.2139e-2 m"), "{e}");
    t.train.mesh[0].gear.teeth_pinion = 50;
    t.train.mesh[0].gear.base_radius_gear_m *= 1.005;
    t.train.check_base_pitches().unwrap();
}

#[test]
fn train_files_parse_and_reject_unknown_keys() {
    let text = r#"
        [train]
        input = "motor"
        [[train.body]]
        name = "motor"
        inertia_kg_m2 = 0.02
        boundary = { law = "motor", stall_torque_n_m = 300.0, no_load_speed_rad_s = 400.0 }
        [[train.body]]
        name = "pinion"
        inertia_kg_m2 = 0.01
        [[train.body]]
        name = "gear"
        inertia_kg_m2 = 0.01
        boundary = { law = "quadratic", coefficient_n_m_s2 = 1e-3 }
        [[train.shaft]]
        from = "motor"
        to = "pinion"
        stiffness_n_m_rad = 1e5
        damping_ratio = 0.02
        [[train.mesh]]
        driver = "pinion"
        driven = "gear"
        [train.mesh.mesh]
        gear = "phasing"
    "#;
    let c = TrainConfig::from_toml_str(text, "t.toml").unwrap();
    assert_eq!(c.train.mesh[0].mesh.gear, crate::params::GearKind::Phasing);
    assert_eq!(c.train.input_index(), 0);
    let bad = text.replace("damping_ratio", "damping_ratoi");
    let e = TrainConfig::from_toml_str(&bad, "t.toml").unwrap_err();
    assert!(e.to_string().contains("damping_ratoi"), "{e}");
}

/// Every bound of a train file is refused with the element's path: schedules (order, values,
/// size), names (length, control characters), sizes, shaft damping given twice, an exact run.
#[test]
fn hostile_trains_are_refused_by_path() {
    let field = |t: &Train| t.validate().unwrap_err().field().unwrap().to_string();
    let with_schedule = |pts: Vec<[f64; 2]>| {
        let mut t = Train::from_pair(&Config::default());
        t.body[0].boundary = Some(Boundary {
            law: Law::Schedule,
            schedule: pts,
            ..Boundary::default()
        });
        t
    };
    assert_eq!(
        field(&with_schedule(vec![[1.0, 0.0], [0.5, 1.0]])),
        "train.body[1].boundary.schedule[2]"
    );
    assert_eq!(
        field(&with_schedule(vec![[0.0, f64::INFINITY]])),
        "train.body[1].boundary.schedule[1]"
    );
    assert_eq!(
        field(&with_schedule(vec![])),
        "train.body[1].boundary.schedule"
    );
    assert_eq!(
        field(&with_schedule(
            (0..=MAX_SCHEDULE_POINTS).map(|i| [i as f64, 0.0]).collect()
        )),
        "train.body[1].boundary.schedule"
    );
    let mut t = Train::from_pair(&Config::default());
    t.body[0].name = "x".repeat(MAX_NAME_BYTES + 1);
    assert_eq!(field(&t), "train.body[1].name");
    t.body[0].name = "a\nb".into();
    assert_eq!(field(&t), "train.body[1].name");
    let mut t = Train::from_pair(&Config::default());
    t.body = (0..=MAX_BODIES)
        .map(|i| body(&format!("b{i}"), 1.0))
        .collect();
    assert_eq!(field(&t), "train.body");
    let mut t = Train::from_pair(&Config::default());
    let mut s = shaft("pinion", "gear", 1e4);
    s.damping_n_m_s_rad = Some(1.0);
    s.damping_ratio = Some(0.1);
    t.shaft.push(s);
    assert_eq!(field(&t), "train.shaft[1].damping_ratio");
    let mut t = Train::from_pair(&Config::default());
    t.shaft.push(shaft("pinion", "gear", -1.0));
    assert_eq!(field(&t), "train.shaft[1].stiffness_n_m_rad");
    // The exact solver takes the laws linear between events only, and nominal phases.
    let mut c = TrainConfig::from_pair(&Config::default());
    c.solver.method = crate::params::Method::Exact;
    c.validate().unwrap();
    c.train.body[1].boundary = Some(Boundary {
        law: Law::Quadratic,
        coefficient_n_m_s2: Some(1e-3),
        ..Boundary::default()
    });
    assert_eq!(
        c.validate().unwrap_err().field(),
        Some("train.body[2].boundary.law")
    );
    let mut c = TrainConfig::from_pair(&Config::default());
    c.solver.method = crate::params::Method::Exact;
    c.train.mesh[0].phase = PhaseSource::DriverAngle;
    assert_eq!(
        c.validate().unwrap_err().field(),
        Some("train.mesh[1].phase")
    );
    let mut c = TrainConfig::from_pair(&Config::default());
    c.solver.step_s = 1e-4;
    assert_eq!(c.validate().unwrap_err().field(), Some("solver.step_s"));
}

/// Reference: the bound's own arithmetic. One call's work is steps x `step_work` (bodies +
/// meshes for RK5, bodies cubed for the exact solver): the paper's pair as a train takes the
/// step bound's 1e7 steps (3 units each); a 202-body train (the pair and a 200-body chain
/// behind its gear) may take 2e8 / 203 steps, and one more is refused before any work, with
/// the estimate in the message and the state unchanged.
#[test]
fn work_per_call_is_bounded_by_an_estimate() {
    let pair = TrainConfig::from_pair(&crate::Config::default());
    let sim = TrainSim::new(&pair).unwrap();
    assert_eq!(sim.model().step_work(), 3.0);
    let h = pair.solver.step_s;
    assert!(sim.check_advance(1e7 * h).is_ok());
    let mut big = pair.clone();
    let gear = big.train.body[1].name.clone();
    let mut prev = gear;
    for i in 0..200 {
        let name = format!("c{i}");
        big.train.body.push(body(&name, 1.0));
        big.train.shaft.push(shaft(&prev, &name, 1.0e3));
        prev = name;
    }
    let mut sim = TrainSim::new(&big).unwrap();
    let per = sim.model().step_work();
    assert_eq!(per, 202.0 + 1.0);
    let most = (crate::schema::MAX_ADVANCE_WORK / per).floor();
    assert!(sim.check_advance(most * h).is_ok());
    let before = sim.state().clone();
    let e = sim.advance((most + 1.0) * h).unwrap_err().to_string();
    assert!(
        e.contains("units of work") && e.contains("202 bodies"),
        "{e}"
    );
    assert_eq!(sim.state().time_s, before.time_s);
    let e = sim.advance_steps(most as u64 + 1).unwrap_err().to_string();
    assert!(e.contains("units of work"), "{e}");
    let mut exact = big;
    exact.solver.method = crate::params::Method::Exact;
    let sim = TrainSim::new(&exact).unwrap();
    assert_eq!(sim.model().step_work(), 202f64.powi(3));
    assert!(sim.check_advance(0.01).is_err());
}

/// Names that make one signal name are refused, naming the second element and the first:
/// bodies `gear 2` and `gear_2`, a shaft named as a body (both have `.torque`), two meshes of
/// one name. A body and a mesh may share a name (their signals differ).
#[test]
fn colliding_signal_names_are_refused() {
    let base = TrainConfig::from_pair(&crate::Config::default());
    let mut t = base.clone();
    t.train.body.push(body("gear 2", 1.0));
    t.train.body.push(body("gear_2", 1.0));
    t.train.shaft.push(shaft("gear 2", "gear_2", 1.0e3));
    let e = t.validate().unwrap_err().to_string();
    assert!(
        e.contains("train.body[4].name") && e.contains("train.body[3].name"),
        "{e}"
    );
    let mut t = base.clone();
    let first = t.train.body[0].name.clone();
    t.train.body.push(body("x", 1.0));
    let mut s = shaft(&first, "x", 1.0e3);
    s.name = Some(first.clone());
    t.train.shaft.push(s);
    let e = t.validate().unwrap_err().to_string();
    assert!(e.contains("train.shaft[1].name"), "{e}");
    let mut t = base;
    let mut m = t.train.mesh[0].clone();
    m.name = Some(t.train.mesh_name(0));
    t.train.mesh.push(m);
    let e = t.validate().unwrap_err().to_string();
    assert!(e.contains("train.mesh[2].name"), "{e}");
}

/// A study's work is estimated before it starts: the paper's pair as a train sweeps 121
/// speeds at the defaults (some 5e7 units), while a 256-body chain under the exact solver,
/// some 8 hours per speed, is refused with the estimate.
#[test]
fn study_work_is_bounded() {
    let pair = TrainConfig::from_pair(&crate::Config::default());
    let per_point = (pair.sweep.discard + pair.sweep.average) as f64;
    let sim = TrainSim::new(&pair).unwrap();
    assert!(sweep::check_study_work(&sim, 121.0 * per_point).is_ok());
    let mut big = pair.clone();
    let mut prev = big.train.body[1].name.clone();
    for i in 0..254 {
        let name = format!("c{i}");
        big.train.body.push(body(&name, 1.0));
        big.train.shaft.push(shaft(&prev, &name, 1.0e3));
        prev = name;
    }
    big.solver.method = crate::params::Method::Exact;
    let sim = TrainSim::new(&big).unwrap();
    let e = sweep::check_study_work(&sim, per_point)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("256 bodies") && e.contains("units of work"),
        "{e}"
    );
}

/// Trains that are valid but likely not meant are warned of, one sentence each, naming the
/// bodies; the shipped gearbox draws no warning.
#[test]
fn topology_warnings() {
    let gearbox = TrainConfig::from_toml_str(
        include_str!("../../examples/trains/gearbox.toml"),
        "gearbox.toml",
    )
    .unwrap();
    assert_eq!(gearbox.train.warnings(), Vec::<String>::new());
    let t = Train {
        body: vec![
            body("a", 0.2),
            body("b", 0.05),
            body("c", 0.1),
            body("d", 0.1),
        ],
        shaft: vec![shaft("a", "b", 3.0e4), shaft("c", "d", 1.0e4)],
        ..Train::default()
    };
    let w = t.warnings().join("\n");
    assert!(w.contains("train.input is not given"), "{w}");
    assert!(w.contains("no meshes"), "{w}");
    assert!(
        w.contains("2 bodies are not joined to the input") && w.contains("\"c\", \"d\""),
        "{w}"
    );
    let mut t = t;
    t.body.push(body("e", 1.0));
    t.input = Some("a".into());
    t.body[2].boundary = Some(Boundary {
        law: Law::Speed,
        ..Boundary::default()
    });
    let w = t.warnings().join("\n");
    assert!(!w.contains("train.input"), "{w}");
    assert!(w.contains("1 body is joined to nothing: \"e\""), "{w}");
    assert!(
        w.contains("body \"c\" has a prescribed speed but is not the input"),
        "{w}"
    );
}
