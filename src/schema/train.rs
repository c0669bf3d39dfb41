//! Schema rows of the gear-train elements ([`crate::train`]): one row per numeric or choice
//! field of a body, a boundary law, a shaft and a mesh, with unit, closed range and
//! description, as [`super::FIELDS`] has for the pair. A train's element paths are
//! `train.body[i].FIELD`, `train.body[i].boundary.FIELD`, `train.shaft[i].FIELD` and
//! `train.mesh[i].FIELD`, indices from 1; a mesh's stage tables (`train.mesh[i].gear.*`,
//! `train.mesh[i].mesh.*`) are the pair's rows themselves.

use super::{real, Choice, Field, Kind, Live, Scope, Value, MAX_SPEED_RAD_S, MAX_TORQUE_N_M};
use crate::train::coupling::{Coupling, CouplingMode, Extrapolation};
use crate::train::{Body, Boundary, Law, Mesh, PhaseSource, Shaft};

/// Most bodies a train may have (its eigenproblems are dense).
pub const MAX_BODIES: usize = 256;
/// Most shafts or meshes a train may have.
pub const MAX_ELEMENTS: usize = 1024;
/// Most points of a torque schedule.
pub const MAX_SCHEDULE_POINTS: usize = 10_000;
/// Longest element name, bytes.
pub const MAX_NAME_BYTES: usize = 64;

/// An optional real field of an element (`None` is unset).
macro_rules! opt_real {
    ($t:ty, $name:literal, $unit:literal, [$min:expr, $max:expr], $desc:literal, $f:ident) => {
        Field {
            name: $name,
            symbol: "",
            unit: $unit,
            kind: Kind::OptionalReal,
            min: $min,
            max: $max,
            description: $desc,
            live: Live::Start,
            scope: Scope::Model,
            get: |e: &$t| e.$f.map_or(Value::Unset, Value::Real),
            set: |e: &mut $t, v| {
                e.$f = match v {
                    Value::Unset => None,
                    v => Some(real(v)),
                }
            },
        }
    };
}

/// A real field of an element.
macro_rules! el_real {
    ($t:ty, $name:literal, $unit:literal, [$min:expr, $max:expr], $desc:literal, $f:ident) => {
        Field {
            name: $name,
            symbol: "",
            unit: $unit,
            kind: Kind::Real,
            min: $min,
            max: $max,
            description: $desc,
            live: Live::Start,
            scope: Scope::Model,
            get: |e: &$t| Value::Real(e.$f),
            set: |e: &mut $t, v| e.$f = real(v),
        }
    };
}

/// The numeric fields of a `[[train.body]]`.
pub static BODY: &[Field<Body>] = &[el_real!(
    Body,
    "inertia_kg_m2",
    "kg.m2",
    [1e-12, 1e9],
    "Mass moment of inertia of the body",
    inertia_kg_m2
)];

/// The fields of a body's `boundary` table (which apply depends on its `law`).
pub static BOUNDARY: &[Field<Boundary>] = &[
    Field {
        name: "law",
        symbol: "",
        unit: "",
        kind: Kind::Choice(<Law as Choice>::NAMES),
        min: 0.0,
        max: 0.0,
        description: "What acts on the body: a constant or scheduled torque, a linear motor \
                      curve, a quadratic (fan) load, or a prescribed speed",
        live: Live::Start,
        scope: Scope::Model,
        get: |b: &Boundary| Value::Choice(b.law.name().to_string()),
        set: |b: &mut Boundary, v| {
            if let Value::Choice(s) = v {
                b.law = Law::from_name(s).unwrap_or(b.law);
            }
        },
    },
    opt_real!(
        Boundary,
        "torque_n_m",
        "N.m",
        [-MAX_TORQUE_N_M, MAX_TORQUE_N_M],
        "Constant torque, positive in the body's sense of rotation (law torque)",
        torque_n_m
    ),
    opt_real!(
        Boundary,
        "stall_torque_n_m",
        "N.m",
        [-MAX_TORQUE_N_M, MAX_TORQUE_N_M],
        "Motor torque at standstill T0 of T0 (1 - w / w0) (law motor)",
        stall_torque_n_m
    ),
    opt_real!(
        Boundary,
        "no_load_speed_rad_s",
        "rad/s",
        [1e-3, MAX_SPEED_RAD_S],
        "Motor speed w0 at which its torque falls to zero (law motor)",
        no_load_speed_rad_s
    ),
    opt_real!(
        Boundary,
        "coefficient_n_m_s2",
        "N.m.s2",
        [0.0, 1e6],
        "Coefficient c of the load torque -c w |w| (law quadratic: fans, propellers)",
        coefficient_n_m_s2
    ),
];

/// The numeric fields of a `[[train.shaft]]`.
pub static SHAFT: &[Field<Shaft>] = &[
    el_real!(
        Shaft,
        "stiffness_n_m_rad",
        "N.m/rad",
        [1e-3, 1e13],
        "Torsional stiffness",
        stiffness_n_m_rad
    ),
    opt_real!(
        Shaft,
        "damping_n_m_s_rad",
        "N.m.s/rad",
        [0.0, 1e9],
        "Torsional damping coefficient (or give damping_ratio)",
        damping_n_m_s_rad
    ),
    opt_real!(
        Shaft,
        "damping_ratio",
        "",
        [0.0, 2.0],
        "Damping ratio of the shaft's own two-inertia mode, c = 2 zeta sqrt(k J1 J2 / (J1 + J2))",
        damping_ratio
    ),
];

/// The train's own fields of a `[[train.mesh]]` (its `gear` and `mesh` tables are the pair's
/// rows, [`super::FIELDS`]).
pub static MESH: &[Field<Mesh>] = &[Field {
    name: "phase",
    symbol: "",
    unit: "",
    kind: Kind::Choice(<PhaseSource as Choice>::NAMES),
    min: 0.0,
    max: 0.0,
    description: "What the mesh phase follows: the nominal rotation at the commanded speed \
                  (the paper's reading) or the driving gear's actual angle",
    live: Live::Start,
    scope: Scope::Model,
    get: |m: &Mesh| Value::Choice(m.phase.name().to_string()),
    set: |m: &mut Mesh, v| {
        if let Value::Choice(s) = v {
            m.phase = PhaseSource::from_name(s).unwrap_or(m.phase);
        }
    },
}];

/// Checks every row of `rows` on `item`, naming fields `PREFIX.FIELD`.
pub fn check_rows<T>(
    rows: &'static [Field<T>],
    prefix: &str,
    item: &T,
) -> Result<(), crate::ConfigError> {
    for f in rows {
        f.check(&format!("{prefix}.{}", f.name), &f.get(item))?;
    }
    Ok(())
}

choice!(
    Law,
    [
        Torque = "torque",
        Schedule = "schedule",
        Motor = "motor",
        Quadratic = "quadratic",
        Speed = "speed"
    ]
);
choice!(
    PhaseSource,
    [Nominal = "nominal", DriverAngle = "driver-angle"]
);
choice!(Extrapolation, [Hold = "hold", Linear = "linear"]);
choice!(
    CouplingMode,
    [
        PrescribedSpeed = "prescribed-speed",
        Flange = "flange",
        TorqueDriven = "torque-driven"
    ]
);

/// The fields of a stage's coupling to its neighbours ([`Coupling`]), named `coupling.FIELD`
/// in the FMU and the node.
pub static COUPLING: &[Field<Coupling>] = &[
    Field {
        name: "mode",
        symbol: "",
        unit: "",
        kind: Kind::Choice(<CouplingMode as Choice>::NAMES),
        min: 0.0,
        max: 0.0,
        description: "How the stage couples: prescribed-speed (the paper: input speed \
                      commanded, torques in), flange (input flange kinematic through an input \
                      shaft, output flange torque-driven) or torque-driven (torque in at both \
                      flanges)",
        live: Live::Start,
        scope: Scope::Model,
        get: |c: &Coupling| Value::Choice(c.mode.name().to_string()),
        set: |c: &mut Coupling, v| {
            if let Value::Choice(s) = v {
                c.mode = CouplingMode::from_name(s).unwrap_or(c.mode);
            }
        },
    },
    el_real!(
        Coupling,
        "shaft_stiffness_n_m_rad",
        "N.m/rad",
        [1e-6, 1e12],
        "Torsional stiffness of the input shaft between the input flange and the pinion \
         (flange mode)",
        shaft_stiffness_n_m_rad
    ),
    el_real!(
        Coupling,
        "shaft_damping_n_m_s_rad",
        "N.m.s/rad",
        [0.0, 1e9],
        "Damping of the input shaft between the input flange and the pinion (flange mode)",
        shaft_damping_n_m_s_rad
    ),
    Field {
        name: "torque_extrapolation",
        symbol: "",
        unit: "",
        kind: Kind::Choice(<Extrapolation as Choice>::NAMES),
        min: 0.0,
        max: 0.0,
        description: "How torque inputs vary within a communication step (flange and \
                      torque-driven modes): hold (FMI's convention) or linear (extrapolated \
                      from the last two communication points: second-order coupling for \
                      chains)",
        live: Live::Start,
        scope: Scope::Model,
        get: |c: &Coupling| Value::Choice(c.torque_extrapolation.name().to_string()),
        set: |c: &mut Coupling, v| {
            if let Value::Choice(s) = v {
                c.torque_extrapolation =
                    Extrapolation::from_name(s).unwrap_or(c.torque_extrapolation);
            }
        },
    },
];
