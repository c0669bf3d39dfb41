//! What teeth a configuration may have: refusals naming the field and its range.

use super::Teeth;
use crate::error::ConfigError;
use crate::params::{Config, FaultGear, FaultKind, StiffnessModel};
use crate::schema::Choice;

/// Refuses teeth that differ or are modified for `what`, a study over one mesh cycle of
/// identical teeth (periodic orbits, stability charts), naming the field that makes them so.
pub fn require_identical(cfg: &Config, what: &str) -> Result<(), ConfigError> {
    let teeth = Teeth::of(cfg);
    if teeth.uniform() {
        return Ok(());
    }
    let field = Teeth::cause(cfg);
    Err(ConfigError::Geometry {
        field: field.into(),
        value: cfg.get(field).map_or(String::new(), |v| v.to_string()),
        reason: format!(
            "{what} take one mesh cycle of identical, unmodified teeth (these repeat every {} mesh cycles or are modified): leave the teeth and the fault at their defaults",
            teeth.period
        ),
    })
}

/// Refuses a fault whose onset `fault.onset_s` lies beyond a run of `run_s` seconds (it
/// would never appear), naming the field and the run's length.
pub fn check_onset(cfg: &Config, run_s: f64) -> Result<(), ConfigError> {
    let f = &cfg.fault;
    let active = f.gear != FaultGear::None && (f.severity > 0.0 || f.kind == FaultKind::Missing);
    if active && f.onset_s > run_s {
        return Err(ConfigError::out_of_range(
            "fault.onset_s",
            f.onset_s,
            format!("[0, {run_s}] s (within the run, which lasts {run_s} s)"),
        ));
    }
    Ok(())
}

/// Why `cfg`'s teeth cannot be simulated, if they cannot: a fault on a tooth that does not
/// exist, a spall that covers nothing, pitch deviations that would make teeth overlap, or a
/// solver that models identical teeth only.
pub fn check(cfg: &Config) -> Result<(), ConfigError> {
    let f = &cfg.fault;
    if f.gear != FaultGear::None {
        let z = match f.gear {
            FaultGear::Pinion => cfg.gear.teeth_pinion,
            _ => cfg.gear.teeth_gear,
        };
        if f.tooth > z {
            return Err(ConfigError::out_of_range(
                "fault.tooth",
                f.tooth,
                format!("[1, {z}] (the teeth of the {} gear)", f.gear_name()),
            ));
        }
        if f.kind == FaultKind::Spall && f.path_start >= f.path_end {
            return Err(ConfigError::out_of_range(
                "fault.path_end",
                f.path_end,
                format!(
                    "({}, 1] (above fault.path_start: a spall covers part of the path, so fault.path_start is below 1)",
                    f.path_start
                ),
            ));
        }
    }
    let t = &cfg.teeth;
    let depth_limit = 0.05 * cfg.gear.module_m;
    for (field, v) in [
        ("teeth.tip_relief_pinion_m", t.tip_relief_pinion_m),
        ("teeth.tip_relief_gear_m", t.tip_relief_gear_m),
        ("teeth.root_relief_pinion_m", t.root_relief_pinion_m),
        ("teeth.root_relief_gear_m", t.root_relief_gear_m),
        ("teeth.wear_pinion_m", t.wear_pinion_m),
        ("teeth.wear_gear_m", t.wear_gear_m),
        ("teeth.crowning_pinion_m", t.crowning_pinion_m),
        ("teeth.crowning_gear_m", t.crowning_gear_m),
    ] {
        if v > depth_limit {
            return Err(ConfigError::out_of_range(
                field,
                v,
                format!("[0, {depth_limit:e}] m (at most 5 % of the module gear.module_m)"),
            ));
        }
    }
    for (gear, tip, root) in [
        (
            "pinion",
            t.tip_relief_extent_pinion,
            t.root_relief_extent_pinion,
        ),
        ("gear", t.tip_relief_extent_gear, t.root_relief_extent_gear),
    ] {
        let (tip_amount, root_amount) = if gear == "pinion" {
            (t.tip_relief_pinion_m, t.root_relief_pinion_m)
        } else {
            (t.tip_relief_gear_m, t.root_relief_gear_m)
        };
        if tip_amount > 0.0 && root_amount > 0.0 && tip + root > 1.0 {
            return Err(ConfigError::out_of_range(
                format!("teeth.root_relief_extent_{gear}"),
                root,
                format!("[0, {}] (with the tip relief's {tip} of the path, at most the whole active profile)", 1.0 - tip),
            ));
        }
    }
    if (t.crowning_pinion_m > 0.0 || t.crowning_gear_m > 0.0)
        && cfg.mesh.stiffness_model != StiffnessModel::ToothContact
    {
        let field = if t.crowning_pinion_m > 0.0 {
            "teeth.crowning_pinion_m"
        } else {
            "teeth.crowning_gear_m"
        };
        return Err(ConfigError::Geometry {
            field: field.into(),
            value: cfg.get(field).map_or(String::new(), |v| v.to_string()),
            reason: "lead crowning acts across the face width: it needs mesh.stiffness_model = \"tooth-contact\" (slices of the face, mesh.helix_slices)".into(),
        });
    }
    if t.pitch_grade_pinion == 0
        && t.pitch_grade_gear == 0
        && t.runout_pinion_m == 0.0
        && t.runout_gear_m == 0.0
        && [
            t.tip_relief_pinion_m,
            t.tip_relief_gear_m,
            t.root_relief_pinion_m,
            t.root_relief_gear_m,
            t.wear_pinion_m,
            t.wear_gear_m,
            t.crowning_pinion_m,
            t.crowning_gear_m,
        ]
        .iter()
        .all(|&v| v == 0.0)
        && (f.gear == FaultGear::None || (f.severity == 0.0 && f.kind != FaultKind::Missing))
    {
        return Ok(());
    }
    let teeth = Teeth::of(cfg);
    let geo = cfg.geometry();
    for (i, (g, field)) in [
        (&teeth.pinion, "teeth.pitch_grade_pinion"),
        (&teeth.gear, "teeth.pitch_grade_gear"),
    ]
    .into_iter()
    .enumerate()
    {
        let pitch = std::f64::consts::TAU * geo.reference_radius_m[i] / g.pitch_m.len() as f64;
        let worst = g.pitch_m.iter().fold(0.0f64, |a, p| a.max(p.abs()));
        if worst >= 0.5 * pitch {
            return Err(ConfigError::Geometry {
                field: field.into(),
                value: cfg.get(field).map_or(String::new(), |v| v.to_string()),
                reason: format!("a single pitch deviation of {:.4e} m is half the pitch {pitch:.4e} m or more: the teeth would overlap", worst),
            });
        }
    }
    if cfg.solver.method != crate::params::Method::Rk5 {
        return Err(ConfigError::Geometry {
            field: "solver.method".into(),
            value: cfg.solver.method.name().into(),
            reason: format!(
                "teeth that differ or are modified ({} is set) need rk5: the exact solver, the reference mode and periodic orbits model identical, unmodified teeth only",
                Teeth::cause(cfg)
            ),
        });
    }
    Ok(())
}

impl crate::params::FaultParams {
    /// The faulty gear's name in messages.
    fn gear_name(&self) -> &'static str {
        match self.gear {
            FaultGear::Pinion => "pinion",
            FaultGear::Gear => "second",
            FaultGear::None => "no",
        }
    }
}
