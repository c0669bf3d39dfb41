//! The one variable table behind the FMU: get/set dispatch, modelDescription.xml and the GUID
//! all come from [`VARIABLES`].

use gearphase::Config;

/// FMI base type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// fmi2Real.
    Real,
    /// fmi2Integer.
    Integer,
    /// fmi2Boolean.
    Boolean,
}

/// FMI causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Time.
    Independent,
    /// Set by the master between steps.
    Input,
    /// Computed.
    Output,
    /// Fixed before initialisation ends.
    Parameter,
}

/// What a value reference means to the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Simulation time.
    Time,
    /// Input speed, rad/s.
    InputSpeed,
    /// Input torque, N m.
    InputTorque,
    /// Load torque, N m.
    LoadTorque,
    /// DTE, m.
    Dte,
    /// DTE rate, m/s.
    DteVelocity,
    /// Mesh force, N.
    MeshForce,
    /// Mesh stiffness, N/m.
    MeshStiffness,
    /// Contact state code.
    ContactState,
    /// Pinion angle about rigid rotation, rad.
    Theta1,
    /// Gear angle about rigid rotation, rad.
    Theta2,
    /// Pinion vibration rate, rad/s.
    Omega1,
    /// Gear vibration rate, rad/s.
    Omega2,
    /// Fractional mesh phase, cycles.
    MeshPhase,
    /// A model parameter stored in the core [`Config`].
    Param(Param),
}

/// Parameters, each a field of the core configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    /// Half-pitch phasing gear instead of the normal gear.
    Phasing,
    /// Contact ratio.
    ContactRatio,
    /// Mean mesh stiffness k0.
    MeanStiffness,
    /// Mesh damping ratio.
    DampingRatio,
    /// Total backlash 2b.
    Backlash,
    /// Fourier terms of s(t), 0 = exact sawtooth.
    FourierTerms,
    /// Solver step.
    SolverStep,
    /// 0 = RK5 (the paper's), 1 = exact event-driven.
    Solver,
    /// Teeth of the pinion.
    TeethPinion,
    /// Teeth of gear 2.
    TeethGear,
    /// Module.
    Module,
    /// Pressure angle, degrees.
    PressureAngle,
    /// Base radius r1.
    BaseRadiusPinion,
    /// Base radius r2.
    BaseRadiusGear,
    /// I1.
    InertiaPinion,
    /// I2.
    InertiaGear,
    /// Ii.
    InertiaDriver,
    /// Io.
    InertiaLoad,
}

/// One row of the table.
#[derive(Debug, Clone, Copy)]
pub struct Var {
    /// Name in modelDescription.xml.
    pub name: &'static str,
    /// Value reference.
    pub vr: u32,
    /// Base type.
    pub kind: Kind,
    /// Causality.
    pub causality: Causality,
    /// Model meaning.
    pub role: Role,
    /// Unit name (declared in UnitDefinitions), if any.
    pub unit: Option<&'static str>,
    /// Display unit, if any.
    pub display_unit: Option<&'static str>,
    /// Allowed range (Real and Integer).
    pub min: Option<f64>,
    /// Allowed range (Real and Integer).
    pub max: Option<f64>,
    /// Description.
    pub description: &'static str,
}

#[allow(clippy::too_many_arguments)] // a table row constructor: one argument per column
const fn v(
    name: &'static str,
    vr: u32,
    kind: Kind,
    causality: Causality,
    role: Role,
    unit: Option<&'static str>,
    min: Option<f64>,
    max: Option<f64>,
    description: &'static str,
) -> Var {
    Var {
        name,
        vr,
        kind,
        causality,
        role,
        unit,
        display_unit: None,
        min,
        max,
        description,
    }
}

use Causality::*;
use Kind::*;

/// Every variable of GearPair.fmu, in modelDescription order.
pub const VARIABLES: &[Var] = &[
    v(
        "time",
        0,
        Real,
        Independent,
        Role::Time,
        Some("s"),
        None,
        None,
        "Simulation time",
    ),
    Var {
        display_unit: Some("rpm"),
        ..v(
            "input_speed",
            1,
            Real,
            Input,
            Role::InputSpeed,
            Some("rad/s"),
            Some(-1.0e5),
            Some(1.0e5),
            "Input (pinion) speed; the mesh phase integrates it",
        )
    },
    v(
        "input_torque",
        2,
        Real,
        Input,
        Role::InputTorque,
        Some("N.m"),
        Some(-1.0e9),
        Some(1.0e9),
        "Input torque Ti on the pinion",
    ),
    v(
        "load_torque",
        3,
        Real,
        Input,
        Role::LoadTorque,
        Some("N.m"),
        Some(-1.0e9),
        Some(1.0e9),
        "Load torque To on gear 2 (the paper: (r2/r1) Ti)",
    ),
    v(
        "dte",
        10,
        Real,
        Output,
        Role::Dte,
        Some("m"),
        None,
        None,
        "Dynamic transmission error x = r1 theta1 - r2 theta2 (includes the backlash offset b)",
    ),
    v(
        "dte_velocity",
        11,
        Real,
        Output,
        Role::DteVelocity,
        Some("m/s"),
        None,
        None,
        "Rate of the DTE",
    ),
    v(
        "mesh_force",
        12,
        Real,
        Output,
        Role::MeshForce,
        Some("N"),
        None,
        None,
        "Mesh force k(t) beta(x) + c x'",
    ),
    v(
        "mesh_stiffness",
        13,
        Real,
        Output,
        Role::MeshStiffness,
        Some("N/m"),
        None,
        None,
        "Mesh stiffness k(t)",
    ),
    v(
        "contact_state",
        14,
        Integer,
        Output,
        Role::ContactState,
        None,
        Some(-1.0),
        Some(1.0),
        "1 drive-side contact, 0 separated, -1 back-side contact",
    ),
    v(
        "theta1",
        15,
        Real,
        Output,
        Role::Theta1,
        Some("rad"),
        None,
        None,
        "Pinion vibration angle about rigid rotation",
    ),
    v(
        "theta2",
        16,
        Real,
        Output,
        Role::Theta2,
        Some("rad"),
        None,
        None,
        "Gear 2 vibration angle about rigid rotation",
    ),
    v(
        "omega1",
        17,
        Real,
        Output,
        Role::Omega1,
        Some("rad/s"),
        None,
        None,
        "Pinion vibration rate about rigid rotation",
    ),
    v(
        "omega2",
        18,
        Real,
        Output,
        Role::Omega2,
        Some("rad/s"),
        None,
        None,
        "Gear 2 vibration rate about rigid rotation",
    ),
    v(
        "mesh_phase",
        19,
        Real,
        Output,
        Role::MeshPhase,
        None,
        Some(0.0),
        Some(1.0),
        "Fractional mesh phase, mesh cycles",
    ),
    v(
        "phasing",
        100,
        Boolean,
        Parameter,
        Role::Param(Param::Phasing),
        None,
        None,
        None,
        "Half-pitch phasing gear (two half-width pairs) instead of the normal gear",
    ),
    v(
        "contact_ratio",
        101,
        Real,
        Parameter,
        Role::Param(Param::ContactRatio),
        None,
        Some(1.0),
        Some(2.0),
        "Contact ratio CR",
    ),
    v(
        "mesh_stiffness_mean",
        102,
        Real,
        Parameter,
        Role::Param(Param::MeanStiffness),
        Some("N/m"),
        Some(1.0),
        Some(1.0e13),
        "Mean mesh stiffness k0",
    ),
    v(
        "damping_ratio",
        103,
        Real,
        Parameter,
        Role::Param(Param::DampingRatio),
        None,
        Some(0.0),
        Some(2.0),
        "Mesh damping ratio zeta (Eq. 5, gear inertias)",
    ),
    v(
        "backlash",
        104,
        Real,
        Parameter,
        Role::Param(Param::Backlash),
        Some("m"),
        Some(0.0),
        Some(0.1),
        "Total backlash 2b",
    ),
    v(
        "fourier_terms",
        105,
        Integer,
        Parameter,
        Role::Param(Param::FourierTerms),
        None,
        Some(0.0),
        Some(2000.0),
        "Fourier terms L of s(t) (Eq. 6); 0 = exact sawtooth",
    ),
    v(
        "solver_step",
        106,
        Real,
        Parameter,
        Role::Param(Param::SolverStep),
        Some("s"),
        Some(1.0e-9),
        Some(1.0e-2),
        "Internal solver step",
    ),
    v(
        "solver",
        107,
        Integer,
        Parameter,
        Role::Param(Param::Solver),
        None,
        Some(0.0),
        Some(1.0),
        "0 = fixed-step RK5 (the paper's), 1 = exact event-driven",
    ),
    v(
        "teeth_pinion",
        108,
        Integer,
        Parameter,
        Role::Param(Param::TeethPinion),
        None,
        Some(5.0),
        Some(1000.0),
        "Teeth of the pinion (sets the mesh frequency)",
    ),
    v(
        "teeth_gear",
        109,
        Integer,
        Parameter,
        Role::Param(Param::TeethGear),
        None,
        Some(5.0),
        Some(1000.0),
        "Teeth of gear 2",
    ),
    v(
        "module",
        110,
        Real,
        Parameter,
        Role::Param(Param::Module),
        Some("m"),
        Some(1.0e-6),
        Some(1.0),
        "Module",
    ),
    v(
        "pressure_angle",
        111,
        Real,
        Parameter,
        Role::Param(Param::PressureAngle),
        Some("deg"),
        Some(1.0),
        Some(44.0),
        "Pressure angle",
    ),
    v(
        "base_radius_pinion",
        112,
        Real,
        Parameter,
        Role::Param(Param::BaseRadiusPinion),
        Some("m"),
        Some(1.0e-6),
        Some(100.0),
        "Base radius r1",
    ),
    v(
        "base_radius_gear",
        113,
        Real,
        Parameter,
        Role::Param(Param::BaseRadiusGear),
        Some("m"),
        Some(1.0e-6),
        Some(100.0),
        "Base radius r2",
    ),
    v(
        "inertia_pinion",
        114,
        Real,
        Parameter,
        Role::Param(Param::InertiaPinion),
        Some("kg.m2"),
        Some(1.0e-12),
        Some(1.0e9),
        "Pinion inertia I1",
    ),
    v(
        "inertia_gear",
        115,
        Real,
        Parameter,
        Role::Param(Param::InertiaGear),
        Some("kg.m2"),
        Some(1.0e-12),
        Some(1.0e9),
        "Gear 2 inertia I2",
    ),
    v(
        "inertia_driver",
        116,
        Real,
        Parameter,
        Role::Param(Param::InertiaDriver),
        Some("kg.m2"),
        Some(0.0),
        Some(1.0e9),
        "Driver inertia Ii lumped on the input shaft",
    ),
    v(
        "inertia_load",
        117,
        Real,
        Parameter,
        Role::Param(Param::InertiaLoad),
        Some("kg.m2"),
        Some(0.0),
        Some(1.0e9),
        "Load inertia Io lumped on the output shaft",
    ),
];

/// The row of value reference `vr`.
pub fn by_vr(vr: u32) -> Option<&'static Var> {
    VARIABLES.iter().find(|v| v.vr == vr)
}

/// A parameter's value in `cfg`, as f64 (Booleans 0/1).
pub fn param_get(cfg: &Config, p: Param) -> f64 {
    use gearphase::params::{GearKind, Method};
    let g = &cfg.gear;
    let m = &cfg.mesh;
    match p {
        Param::Phasing => f64::from(u8::from(m.gear == GearKind::Phasing)),
        Param::ContactRatio => m.contact_ratio,
        Param::MeanStiffness => m.mean_stiffness_n_m,
        Param::DampingRatio => m.damping_ratio,
        Param::Backlash => g.backlash_m,
        Param::FourierTerms => f64::from(m.fourier_terms),
        Param::SolverStep => cfg.solver.step_s,
        Param::Solver => f64::from(u8::from(cfg.solver.method == Method::Exact)),
        Param::TeethPinion => f64::from(g.teeth_pinion),
        Param::TeethGear => f64::from(g.teeth_gear),
        Param::Module => g.module_m,
        Param::PressureAngle => g.pressure_angle_deg,
        Param::BaseRadiusPinion => g.base_radius_pinion_m,
        Param::BaseRadiusGear => g.base_radius_gear_m,
        Param::InertiaPinion => g.inertia_pinion_kg_m2,
        Param::InertiaGear => g.inertia_gear_kg_m2,
        Param::InertiaDriver => g.inertia_driver_kg_m2,
        Param::InertiaLoad => g.inertia_load_kg_m2,
    }
}

/// Sets a parameter in `cfg` (range checks happen when the configuration is validated; the
/// table's min/max are checked by the caller first).
pub fn param_set(cfg: &mut Config, p: Param, x: f64) {
    use gearphase::params::{GearKind, Method};
    let g = &mut cfg.gear;
    let m = &mut cfg.mesh;
    match p {
        Param::Phasing => {
            m.gear = if x != 0.0 {
                GearKind::Phasing
            } else {
                GearKind::Normal
            }
        }
        Param::ContactRatio => m.contact_ratio = x,
        Param::MeanStiffness => m.mean_stiffness_n_m = x,
        Param::DampingRatio => m.damping_ratio = x,
        Param::Backlash => g.backlash_m = x,
        Param::FourierTerms => m.fourier_terms = x as u32,
        Param::SolverStep => cfg.solver.step_s = x,
        Param::Solver => cfg.solver.method = if x != 0.0 { Method::Exact } else { Method::Rk5 },
        Param::TeethPinion => g.teeth_pinion = x as u32,
        Param::TeethGear => g.teeth_gear = x as u32,
        Param::Module => g.module_m = x,
        Param::PressureAngle => g.pressure_angle_deg = x,
        Param::BaseRadiusPinion => g.base_radius_pinion_m = x,
        Param::BaseRadiusGear => g.base_radius_gear_m = x,
        Param::InertiaPinion => g.inertia_pinion_kg_m2 = x,
        Param::InertiaGear => g.inertia_gear_kg_m2 = x,
        Param::InertiaDriver => g.inertia_driver_kg_m2 = x,
        Param::InertiaLoad => g.inertia_load_kg_m2 = x,
    }
}

/// A unit: name, base-unit exponents (kg, m, s, rad), factor to the base unit, display units
/// (name, factor from the unit).
pub type UnitDef = (&'static str, [i32; 4], f64, &'static [(&'static str, f64)]);

/// Units used by the table.
pub const UNITS: &[UnitDef] = &[
    ("s", [0, 0, 1, 0], 1.0, &[]),
    ("rad/s", [0, 0, -1, 1], 1.0, &[("rpm", 9.549296585513721)]),
    ("N.m", [1, 2, -2, 0], 1.0, &[]),
    ("m", [0, 1, 0, 0], 1.0, &[("um", 1.0e6)]),
    ("m/s", [0, 1, -1, 0], 1.0, &[]),
    ("N", [1, 1, -2, 0], 1.0, &[]),
    ("N/m", [1, 0, -2, 0], 1.0, &[]),
    ("rad", [0, 0, 0, 1], 1.0, &[]),
    ("deg", [0, 0, 0, 1], 0.017453292519943295, &[]),
    ("kg.m2", [1, 2, 0, 0], 1.0, &[]),
];

/// The start value of a variable for the reference configuration, formatted for the XML.
pub fn start_text(var: &Var, cfg: &Config) -> Option<String> {
    let x = match var.role {
        Role::InputSpeed => 0.0,
        Role::InputTorque => cfg.load.input_torque_n_m,
        Role::LoadTorque => cfg.load_torque_n_m(),
        Role::Param(p) => param_get(cfg, p),
        _ => return None,
    };
    Some(match var.kind {
        Kind::Real => format!("{x:?}"),
        Kind::Integer => format!("{}", x as i64),
        Kind::Boolean => (if x != 0.0 { "true" } else { "false" }).to_string(),
    })
}
