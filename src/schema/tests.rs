//! The schema against the config it describes.

use super::*;

/// Every choice's names are the names serde reads and writes.
#[test]
fn choice_names_match_serde() {
    fn check<C: Choice + serde::Serialize + serde::de::DeserializeOwned>() {
        for (&v, &n) in C::ALL.iter().zip(C::NAMES) {
            assert_eq!(serde_json::to_value(v).unwrap(), serde_json::json!(n));
            assert_eq!(v.name(), n);
            let back: C = serde_json::from_value(serde_json::json!(n)).unwrap();
            assert_eq!(back.name(), n);
        }
    }
    check::<GearKind>();
    check::<DampingBasis>();
    check::<DampingWhen>();
    check::<ToothStiffnessBasis>();
    check::<Method>();
}

/// The rows cover the config's serde form exactly: every TOML leaf is a row and every row
/// is a leaf, so nothing escapes validation.
#[test]
fn rows_cover_every_config_field() {
    fn leaves(prefix: &str, v: &serde_json::Value, out: &mut Vec<String>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, v) in m {
                    let p = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    leaves(&p, v, out);
                }
            }
            _ => out.push(prefix.to_owned()),
        }
    }
    let mut names = Vec::new();
    leaves(
        "",
        &serde_json::to_value(Config::default()).unwrap(),
        &mut names,
    );
    let lists = [SUB_PAIRS.name];
    let mut rows: Vec<String> = FIELDS.iter().map(|f| f.name.to_string()).collect();
    rows.extend(lists.iter().map(|s| s.to_string()));
    names.sort();
    rows.sort();
    assert_eq!(names, rows);
    let p = serde_json::to_value((SUB_PAIRS.new_item)()).unwrap();
    let mut keys: Vec<&str> = p.as_object().unwrap().keys().map(|k| k.as_str()).collect();
    let mut fields: Vec<&str> = SUB_PAIRS.fields.iter().map(|f| f.name).collect();
    keys.sort();
    fields.sort();
    assert_eq!(keys, fields);
}

/// Each row's bounds are accepted by set and read back unchanged (so integer ranges fit
/// their storage), one ulp or one unit beyond is refused naming the field, and a refused set
/// leaves the config unchanged.
#[test]
fn bounds_round_trip_and_refusals_change_nothing() {
    for f in FIELDS {
        let mut c = Config::default();
        match f.kind {
            Kind::Real | Kind::OptionalReal => {
                for x in [f.min, f.max] {
                    c.set(f.name, &Value::Real(x)).unwrap();
                    assert_eq!(c.get(f.name), Some(Value::Real(x)), "{}", f.name);
                }
                let before = c.clone();
                for x in [
                    f.min - f.min.abs().max(1e-300) * 1e-12,
                    f.max + f.max.abs().max(1e-300) * 1e-12,
                    f64::NAN,
                    f64::INFINITY,
                ] {
                    let e = c.set(f.name, &Value::Real(x)).unwrap_err();
                    assert!(e.to_string().contains(f.name), "{e}");
                }
                assert_eq!(c, before);
            }
            Kind::Integer => {
                for x in [f.min as i64, f.max as i64] {
                    c.set(f.name, &Value::Integer(x)).unwrap();
                    assert_eq!(c.get(f.name), Some(Value::Integer(x)), "{}", f.name);
                }
                let before = c.clone();
                for x in [f.min as i64 - 1, f.max as i64 + 1, i64::MIN, i64::MAX] {
                    assert!(c.set(f.name, &Value::Integer(x)).is_err(), "{} {x}", f.name);
                }
                assert!(c.set(f.name, &Value::Real(1.5)).is_err());
                assert_eq!(c, before);
            }
            Kind::Choice(names) => {
                for n in names {
                    c.set(f.name, &Value::Choice(n.to_string())).unwrap();
                    assert_eq!(c.get(f.name), Some(Value::Choice(n.to_string())));
                }
                let before = c.clone();
                assert!(c.set(f.name, &Value::Choice("helical".into())).is_err());
                assert!(c.set(f.name, &Value::Real(1.0)).is_err());
                assert_eq!(c, before);
            }
        }
    }
}

#[test]
fn paths_and_lists() {
    let mut c = Config::default();
    assert!(matches!(
        c.set("mesh.sub_pairs[1].phase", &Value::Real(0.5)),
        Err(ConfigError::OutOfRange { .. })
    ));
    SUB_PAIRS.resize(&mut c, 2).unwrap();
    c.set("mesh.sub_pairs[2].phase", &Value::Real(0.5)).unwrap();
    assert_eq!(c.mesh.sub_pairs[1].phase, 0.5);
    assert_eq!(c.get("mesh.sub_pairs[2].phase"), Some(Value::Real(0.5)));
    assert_eq!(c.get("mesh.sub_pairs[3].phase"), None);
    assert_eq!(
        SUB_PAIRS.path(0, &SUB_PAIRS.fields[2]),
        "mesh.sub_pairs[1].phase"
    );
    for bad in [
        "mesh.sub_pairs[0].phase",
        "mesh.sub_pairs[x].phase",
        "mesh.sub_pairs[].phase",
        "mesh.sub_pairs[0]phase",
        "mesh.sub_pairs[0].nope",
        "mesh.nope",
        "mesh.sub_pairs[99999999999999999999].phase",
    ] {
        assert!(resolve(bad).is_none(), "{bad}");
        assert!(matches!(
            c.set(bad, &Value::Real(0.0)),
            Err(ConfigError::UnknownField { .. })
        ));
    }
    assert!(SUB_PAIRS.resize(&mut c, MAX_SUB_PAIRS + 1).is_err());
    assert_eq!(c.mesh.sub_pairs.len(), 2);
    let e = c
        .with(&[("mesh.contact_ratio", Value::Real(2.5))])
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid mesh.contact_ratio = 2.5: allowed [1, 2]"
    );
    let d = Config::default()
        .with(&[
            ("mesh.gear", Value::Choice("phasing".into())),
            ("gear.backlash_m", Value::Integer(0)),
        ])
        .unwrap();
    assert_eq!(d.mesh.gear, GearKind::Phasing);
    assert_eq!(d.gear.backlash_m, 0.0);
}

#[test]
fn numbers_for_humans() {
    assert_eq!(fmt_number(1e9), "1e9");
    assert_eq!(fmt_number(-1e9), "-1e9");
    assert_eq!(fmt_number(1e-9), "1e-9");
    assert_eq!(fmt_number(2.0), "2");
    assert_eq!(fmt_number(0.0), "0");
    assert_eq!(fmt_number(0.07), "0.07");
}
