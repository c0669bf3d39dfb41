use super::*;

fn quiet() -> LogFn {
    Box::new(|_, _, _| {})
}

/// The serialized state reproduces every float exactly (JSON with round-trip parsing) and
/// refuses wrong magic, wrong version, truncated or invalid content.
#[test]
fn serialized_state_round_trips_exactly() {
    let mut i = Instance::new("t", quiet(), false);
    assert_eq!(i.setup_experiment(0.0, None), Status::Ok);
    assert_eq!(i.enter_initialization(), Status::Ok);
    assert_eq!(
        i.set(&[1], Kind::Real, &[123.456_789_012_345_67]),
        Status::Ok
    );
    assert_eq!(i.exit_initialization(), Status::Ok);
    for k in 0..37 {
        assert_eq!(i.do_step(k as f64 * 1.3e-4, 1.3e-4), Status::Ok);
    }
    let saved = i.save();
    let bytes = saved.to_bytes();
    assert_eq!(Saved::from_bytes(&bytes).unwrap(), saved);
    let mut v = bytes.clone();
    v[8] = 9;
    assert_eq!(Saved::from_bytes(&v), Err(SavedError::Version(9)));
    assert_eq!(
        Saved::from_bytes(&bytes[..bytes.len() - 3]),
        Err(SavedError::Checksum)
    );
    assert!(Saved::from_bytes(b"GEARPAIR").is_err());
    // Any change of the contents fails the checksum: every single-bit flip of the JSON.
    for k in 16..bytes.len() {
        for bit in 0..8 {
            let mut v = bytes.clone();
            v[k] ^= 1 << bit;
            let e = Saved::from_bytes(&v).unwrap_err();
            assert_eq!(e, SavedError::Checksum, "byte {k} bit {bit}: {e}");
        }
    }
    // With a right checksum, the contents are still checked field by field.
    let text = String::from_utf8_lossy(&bytes[16..])
        .replace("\"contact_ratio\":1.75", "\"contact_ratio\":7.5");
    assert!(Saved::from_bytes(&framed(text.as_bytes()))
        .unwrap_err()
        .to_string()
        .contains("contact_ratio"));
}

/// Magic, version and checksum before `json`, as `Saved::to_bytes` frames it.
fn framed(json: &[u8]) -> Vec<u8> {
    let mut out = STATE_MAGIC.to_vec();
    out.extend_from_slice(&STATE_VERSION.to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(json).to_le_bytes());
    out.extend_from_slice(json);
    out
}

fn every_value(i: &mut Instance) -> Vec<f64> {
    let mut out = Vec::new();
    for v in crate::vars::VARIABLES.iter() {
        let mut x = [f64::NAN];
        let st = i.get(&[v.vr], v.kind, &mut x);
        out.push(if st == Status::Ok { x[0] } else { -1e300 });
    }
    out
}

fn stepped() -> Instance {
    let mut i = Instance::new("t", quiet(), false);
    assert_eq!(i.setup_experiment(0.0, None), Status::Ok);
    assert_eq!(i.enter_initialization(), Status::Ok);
    assert_eq!(i.set(&[1], Kind::Real, &[314.0]), Status::Ok);
    assert_eq!(i.exit_initialization(), Status::Ok);
    for k in 0..10 {
        assert_eq!(i.do_step(k as f64 * 1e-4, 1e-4), Status::Ok);
    }
    i
}

/// One doStep does bounded work: a step of more than MAX_ADVANCE_STEPS solver steps is
/// refused at once with a logged reason, and the instance is exactly as before and usable.
#[test]
fn do_step_work_is_bounded() {
    let log = std::rc::Rc::new(std::cell::RefCell::new(Vec::<String>::new()));
    let l = log.clone();
    let mut i = stepped();
    i.log = Box::new(move |_, _, m| l.borrow_mut().push(m.to_string()));
    let before = every_value(&mut i);
    for h in [1e300, 1e6, 101.0] {
        let t0 = std::time::Instant::now();
        assert_eq!(i.do_step(i.time(), h), Status::Error);
        assert!(t0.elapsed().as_secs_f64() < 1.0);
        assert!(
            log.borrow().last().unwrap().contains("refused"),
            "{:?}",
            log.borrow()
        );
        assert_eq!(every_value(&mut i), before);
        assert_eq!(i.phase(), Phase::StepComplete);
    }
    assert_eq!(i.do_step(i.time(), 1e-4), Status::Ok);
}

/// A state that parses but is invalid anywhere (simulation part, inputs, phase without a
/// simulation) is refused whole: every variable reads the same before and after.
#[test]
fn refused_states_change_nothing() {
    let mut i = stepped();
    let good = i.save();
    let mut other = stepped();
    assert_eq!(other.do_step(other.time(), 1e-4), Status::Ok);
    let json = |s: &Saved| serde_json::to_value(s).unwrap();
    let mut cases = Vec::new();
    let mut v = json(&good);
    v["sim"]["Pair"]["state"]["mesh_phase"] = serde_json::json!([7.5]);
    v["time"] = serde_json::json!(123.0);
    v["params"]["cfg"]["mesh"]["contact_ratio"] = serde_json::json!(1.2);
    cases.push(v);
    let mut v = json(&good);
    v["inputs"][0] = serde_json::json!(1e300);
    cases.push(v);
    let mut v = json(&good);
    v["sim"] = serde_json::Value::Null;
    cases.push(v);
    let mut v = json(&good);
    v["params"]["slots"] = serde_json::json!([]);
    cases.push(v);
    let mut v = json(&good);
    v["time"] = serde_json::json!(-1.0);
    cases.push(v);
    // Times past the bound, a simulation time that is not the FMU's, a rate no run has.
    let mut v = json(&good);
    v["time"] = serde_json::json!(1e300);
    cases.push(v);
    let mut v = json(&good);
    v["time"] = serde_json::json!(0.5);
    cases.push(v);
    let mut v = json(&good);
    v["sim"]["Pair"]["state"]["pair"]["dte_velocity_m_s"] = serde_json::json!(1e300);
    cases.push(v);
    let mut v = json(&good);
    v["sim"]["Pair"]["state"]["rate_rad_s"][1] = serde_json::json!(1e300);
    cases.push(v);
    // Sizes that are not the pair's.
    let mut v = json(&good);
    v["sim"]["Pair"]["state"]["angle_rad"] = serde_json::json!([0.0]);
    cases.push(v);
    for v in cases {
        let saved: Saved = serde_json::from_value(v.clone()).unwrap();
        let before = every_value(&mut i);
        assert_eq!(i.restore(&saved), Status::Error, "{v}");
        assert_eq!(every_value(&mut i), before, "{v}");
        let bytes = framed(&serde_json::to_vec(&v).unwrap());
        let e = Saved::from_bytes(&bytes).unwrap_err();
        assert!(matches!(e, SavedError::Invalid(_)), "{e}");
    }
    // A good state from another instance is taken whole.
    assert_eq!(i.restore(&other.save()), Status::Ok);
    assert_eq!(every_value(&mut i), every_value(&mut other));
}

/// Times are bounded where an f64 still resolves the finest step: a start at 1e12 s (where
/// the FMU's time drifted from the simulation's) is refused, and so is a step past the
/// bound; a start just under it works.
#[test]
fn times_are_bounded() {
    let mut i = Instance::new("t", quiet(), false);
    for (start, stop) in [
        (1e12, None),
        (-1e12, None),
        (0.0, Some(1e300)),
        (f64::NAN, None),
    ] {
        assert_eq!(i.setup_experiment(start, stop), Status::Error, "{start}");
    }
    let start = MAX_TIME_S - 1e-3;
    assert_eq!(i.setup_experiment(start, None), Status::Ok);
    assert_eq!(i.enter_initialization(), Status::Ok);
    assert_eq!(i.exit_initialization(), Status::Ok);
    assert_eq!(i.do_step(start, 1e-4), Status::Ok);
    assert_eq!(i.time(), start + 1e-4);
    assert_eq!(i.do_step(i.time(), 1e-2), Status::Error);
    assert_eq!(i.time(), start + 1e-4);
}

/// A state saved far from time zero restores: the FMU's time (the master's summed
/// communication points) and the simulation's (summed solver steps) part by round-off
/// only, which the check allows. Reference: 1e3 steps of 1 ms from a start of 1e6 s, where
/// each sum rounds by up to 6e-11 s a step.
#[test]
fn states_far_from_zero_restore() {
    let mut i = Instance::new("t", quiet(), false);
    assert_eq!(i.setup_experiment(1e6, None), Status::Ok);
    assert_eq!(i.enter_initialization(), Status::Ok);
    assert_eq!(i.exit_initialization(), Status::Ok);
    let mut t = 1e6;
    for _ in 0..1000 {
        assert_eq!(i.do_step(t, 1e-3), Status::Ok);
        t += 1e-3;
    }
    let saved = i.save();
    assert_eq!(i.restore(&saved), Status::Ok);
    assert!(Saved::from_bytes(&saved.to_bytes()).is_ok());
}
