//! The one parameter schema: every field of a [`Config`], with its TOML path, symbol, SI unit,
//! allowed range or set of choices, description and whether a running simulation may take a
//! change, plus typed get and set.
//!
//! Every face reads its parameters from here: [`Config::validate`] walks [`FIELDS`] and
//! [`SUB_PAIRS`]; the FMU's variable table and the ROS 2 node's parameter table take name,
//! unit, range, description, start value and the live flag from the rows. No model range is
//! written anywhere else.
//!
//! Scalar fields are rows of [`FIELDS`] (`mesh.contact_ratio`). Lists of elements are a
//! [`List`] of element rows: the sub-pairs of a generalised phasing gear are
//! `mesh.sub_pairs[i].contact_ratio`, with the element rows in [`SUB_PAIRS`]`.fields`.
//! Indices in paths count from 1, as FMI's structured names and Modelica arrays do, so one
//! name serves every face: `mesh.sub_pairs[1]` is the first sub-pair. Cross-field rules (a step small enough for the stiffest mode, shares
//! that sum to one) are checked by [`Config::validate`] after the walk.
//!
//! Ranges are closed intervals, so the FMU's `min`/`max` and ROS 2's range descriptors state
//! them exactly.

use crate::error::ConfigError;
use crate::params::{
    BacklashFrom, Config, DampingBasis, DampingWhen, FaultGear, FaultKind, GearKind, Method,
    ReliefShape, StiffnessModel, SubPair, ToothStiffnessBasis,
};

/// Largest input speed magnitude any face accepts, rad/s (about 955 000 rpm).
pub const MAX_SPEED_RAD_S: f64 = 1.0e5;
/// Largest torque magnitude any face accepts, N m.
pub const MAX_TORQUE_N_M: f64 = 1.0e9;
/// Largest input (flange or rigid-rotation) angle magnitude any face accepts, rad: about
/// 1.6e11 turns, where an f64 angle still resolves 1e-4 rad.
pub const MAX_ANGLE_RAD: f64 = 1.0e12;
/// Smallest solver step, s: below it a second of simulated time is more than 1e9 steps.
pub const MIN_STEP_S: f64 = 1.0e-9;
/// Largest solver step, s.
pub const MAX_STEP_S: f64 = 1.0e-2;
/// Most solver steps one [`crate::Simulation::advance`] call may take (the work bound of an
/// FMU `doStep`): 1e7 steps, 100 s of simulated time at the paper's step, well under a second
/// of computing.
pub const MAX_ADVANCE_STEPS: f64 = 1.0e7;
/// Most work one [`crate::train::TrainSim::advance`] call may take, in units of a body or mesh
/// stepped once ([`crate::train::TrainModel::step_work`]: bodies + meshes per RK5 step, bodies
/// cubed per exact step, whose maps are dense). The paper's pair (3 units) may take
/// [`MAX_ADVANCE_STEPS`]; a 256-body chain some 4e5 RK5 steps or 12 exact ones: of the order
/// of 10 s of computing at most.
pub const MAX_ADVANCE_WORK: f64 = 2.0e8;
/// Largest number of Fourier terms accepted for s(t).
pub const MAX_FOURIER_TERMS: u32 = 2000;
/// Largest number of sub-pairs of a generalised phasing gear.
pub const MAX_SUB_PAIRS: usize = 16;
/// Most cells per base pitch of the `tooth-contact` stiffness table.
pub const MAX_STIFFNESS_CELLS: u32 = 4096;
/// Most slices of a helical face width with `tooth-contact`.
pub const MAX_HELIX_SLICES: u32 = 64;
/// Most work of one `tooth-contact` table: sub-pairs x (cells + 2 slices) x slices x (pairs in
/// contact + 1) evaluations (about 0.1 s; the defaults take 390, 16 helical slices 7 680).
pub const MAX_TOOTH_CONTACT_WORK: f64 = 2.0e6;

/// The value of one field, typed.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A real number (SI unit of the field).
    Real(f64),
    /// An integer.
    Integer(i64),
    /// One of the field's choices, by its name as written in TOML (`"phasing"`).
    Choice(String),
    /// No value: an optional field left to its derived default.
    Unset,
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Real(x) => write!(f, "{x}"),
            Value::Integer(i) => write!(f, "{i}"),
            Value::Choice(s) => write!(f, "{s:?}"),
            Value::Unset => write!(f, "unset"),
        }
    }
}

/// The type of a field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A real number in `[min, max]`.
    Real,
    /// An integer in `[min, max]`.
    Integer,
    /// One name of a fixed list (the first is the default of a new config).
    Choice(&'static [&'static str]),
    /// A real number in `[min, max]`, or unset (a derived default applies).
    OptionalReal,
}

/// How a running simulation treats a change of a field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Live {
    /// Can change while running: the model is rebuilt and the state carries over.
    Yes,
    /// Changes the meaning of the state's coordinates (inertias, radii, tooth counts, module):
    /// only at the start of a simulation.
    Start,
}

/// What a field is for, which decides where each face shows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// A model parameter: an FMU parameter and a ROS 2 parameter.
    Model,
    /// A model input with a configured default: an FMU input, a command of the ROS 2 node.
    Input,
    /// The sweep protocol of the command line (sample counts), not part of the model.
    Protocol,
}

/// One row of the schema: a field of `T` (a [`Config`], or an element of a [`List`]).
pub struct Field<T: 'static> {
    /// Path: the TOML path for a [`Config`] field (`mesh.contact_ratio`), the key inside the
    /// element for a list element field (`contact_ratio`).
    pub name: &'static str,
    /// Symbol in the paper and `docs/MODEL.md` (`CR`, `k0`), or `""`.
    pub symbol: &'static str,
    /// SI unit in FMI notation (`N/m`, `kg.m2`, `N.m`), `deg` for the pressure angle, `""` for
    /// dimensionless quantities and choices.
    pub unit: &'static str,
    /// Type.
    pub kind: Kind,
    /// Smallest allowed value (Real, Integer, OptionalReal).
    pub min: f64,
    /// Largest allowed value (Real, Integer, OptionalReal).
    pub max: f64,
    /// What it is, in one sentence without the unit.
    pub description: &'static str,
    /// Whether a running simulation can take a change.
    pub live: Live,
    /// Where the faces show it.
    pub scope: Scope,
    get: fn(&T) -> Value,
    set: fn(&mut T, &Value),
}

impl<T> std::fmt::Debug for Field<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Field")
            .field("name", &self.name)
            .field("kind", &self.kind)
            .field("min", &self.min)
            .field("max", &self.max)
            .finish_non_exhaustive()
    }
}

/// A number for humans: plain for ordinary magnitudes, exponent form for very large or small
/// ones (`1e9`, `1e-9`).
pub fn fmt_number(x: f64) -> String {
    let a = x.abs();
    if a.is_finite() && a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

impl<T> Field<T> {
    /// The allowed values in words: `[1, 2]`, `one of: normal, phasing, sub-pairs`.
    pub fn allowed(&self) -> String {
        match self.kind {
            Kind::Choice(names) => format!("one of: {}", names.join(", ")),
            Kind::OptionalReal => format!(
                "[{}, {}] or unset",
                fmt_number(self.min),
                fmt_number(self.max)
            ),
            Kind::Real | Kind::Integer => {
                format!("[{}, {}]", fmt_number(self.min), fmt_number(self.max))
            }
        }
    }

    /// The field's value in `t`.
    pub fn get(&self, t: &T) -> Value {
        (self.get)(t)
    }

    /// `value` as this field's type (an integer is accepted for a real), checked against the
    /// range or choices; `path` names the field in the error.
    pub fn check(&self, path: &str, value: &Value) -> Result<Value, ConfigError> {
        let range = |x: f64| {
            if x.is_finite() && x >= self.min && x <= self.max {
                Ok(())
            } else {
                Err(ConfigError::out_of_range(
                    path,
                    fmt_number(x),
                    self.allowed(),
                ))
            }
        };
        match (self.kind, value) {
            (Kind::Real | Kind::OptionalReal, Value::Real(x)) => range(*x).map(|_| value.clone()),
            (Kind::Real | Kind::OptionalReal, Value::Integer(i)) => {
                let x = *i as f64;
                range(x).map(|_| Value::Real(x))
            }
            (Kind::OptionalReal, Value::Unset) => Ok(Value::Unset),
            (Kind::Integer, Value::Integer(i)) => {
                if (*i as f64) >= self.min && (*i as f64) <= self.max {
                    Ok(value.clone())
                } else {
                    Err(ConfigError::out_of_range(path, i, self.allowed()))
                }
            }
            (Kind::Choice(names), Value::Choice(s)) => {
                if names.contains(&s.as_str()) {
                    Ok(value.clone())
                } else {
                    Err(ConfigError::out_of_range(
                        path,
                        format!("{s:?}"),
                        self.allowed(),
                    ))
                }
            }
            _ => Err(ConfigError::WrongType {
                field: path.to_string(),
                expected: self.type_name(),
                value: value.to_string(),
            }),
        }
    }

    /// Sets the field after [`Field::check`]; `t` is unchanged when the value is refused.
    pub fn set(&self, path: &str, t: &mut T, value: &Value) -> Result<(), ConfigError> {
        let v = self.check(path, value)?;
        (self.set)(t, &v);
        Ok(())
    }

    /// The name of the field's type in messages.
    pub fn type_name(&self) -> &'static str {
        match self.kind {
            Kind::Real => "a real number",
            Kind::Integer => "an integer",
            Kind::Choice(_) => "a name",
            Kind::OptionalReal => "a real number or unset",
        }
    }
}

/// A list of elements of type `T` inside a [`Config`], each element's fields a row of
/// `fields`, addressed as `NAME[i].FIELD`.
pub struct List<T: 'static> {
    /// TOML path of the list (`mesh.sub_pairs`).
    pub name: &'static str,
    /// Largest number of elements.
    pub max_len: usize,
    /// What an element is.
    pub description: &'static str,
    /// The fields of one element.
    pub fields: &'static [Field<T>],
    /// Whether a running simulation can take a change of the list.
    pub live: Live,
    items: fn(&Config) -> &[T],
    items_mut: fn(&mut Config) -> &mut Vec<T>,
    new_item: fn() -> T,
}

impl<T> std::fmt::Debug for List<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("List")
            .field("name", &self.name)
            .field("max_len", &self.max_len)
            .field("fields", &self.fields)
            .finish_non_exhaustive()
    }
}

impl<T> List<T> {
    /// The elements in `cfg`.
    pub fn items<'a>(&self, cfg: &'a Config) -> &'a [T] {
        (self.items)(cfg)
    }

    /// The path of field `f` of the element at 0-based position `i`: `mesh.sub_pairs[1].phase`
    /// for `i = 0` (paths count from 1).
    pub fn path(&self, i: usize, f: &Field<T>) -> String {
        format!("{}[{}].{}", self.name, i + 1, f.name)
    }

    /// Field `name` of the element rows.
    pub fn field(&self, name: &str) -> Option<&'static Field<T>> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// Checks every field of every element.
    pub fn check_all(&self, cfg: &Config) -> Result<(), ConfigError> {
        for (i, item) in self.items(cfg).iter().enumerate() {
            for f in self.fields {
                f.check(&self.path(i, f), &f.get(item))?;
            }
        }
        Ok(())
    }

    /// Sets the list's length to `len` (new elements take the element defaults).
    pub fn resize(&self, cfg: &mut Config, len: usize) -> Result<(), ConfigError> {
        if len > self.max_len {
            return Err(ConfigError::out_of_range(
                self.name,
                format!("{len} elements"),
                format!("at most {}", self.max_len),
            ));
        }
        let v = (self.items_mut)(cfg);
        v.truncate(len);
        while v.len() < len {
            v.push((self.new_item)());
        }
        Ok(())
    }

    fn element_mut<'a>(&self, cfg: &'a mut Config, i: usize) -> Option<&'a mut T> {
        (self.items_mut)(cfg).get_mut(i)
    }
}

/// An address in the schema: a scalar field, or a field of one list element.
#[derive(Debug, Clone, Copy)]
pub enum Path<'a> {
    /// A row of [`FIELDS`].
    Scalar(&'static Field<Config>),
    /// Field `field` of element `index` of [`SUB_PAIRS`].
    SubPair {
        /// 0-based element position (the path's index minus one).
        index: usize,
        /// The element row.
        field: &'static Field<SubPair>,
        /// The path as given.
        path: &'a str,
    },
}

/// The row of scalar field `name` (`mesh.contact_ratio`).
pub fn field(name: &str) -> Option<&'static Field<Config>> {
    FIELDS.iter().find(|f| f.name == name)
}

/// Resolves a path: `mesh.contact_ratio` or `mesh.sub_pairs[2].phase`.
pub fn resolve(path: &str) -> Option<Path<'_>> {
    if let Some(f) = field(path) {
        return Some(Path::Scalar(f));
    }
    let rest = path.strip_prefix(SUB_PAIRS.name)?.strip_prefix('[')?;
    let (index, rest) = rest.split_once(']')?;
    let name = rest.strip_prefix('.')?;
    if index.is_empty() || !index.bytes().all(|b| b.is_ascii_digit()) || index.len() > 6 {
        return None;
    }
    let index: usize = index.parse().ok()?;
    Some(Path::SubPair {
        index: index.checked_sub(1)?,
        field: SUB_PAIRS.field(name)?,
        path,
    })
}

impl Config {
    /// The value at `path` (`mesh.contact_ratio`, `mesh.sub_pairs[0].phase`), or `None` for a
    /// path the schema does not know or an element past the list's end.
    pub fn get(&self, path: &str) -> Option<Value> {
        match resolve(path)? {
            Path::Scalar(f) => Some(f.get(self)),
            Path::SubPair { index, field, .. } => {
                SUB_PAIRS.items(self).get(index).map(|p| field.get(p))
            }
        }
    }

    /// Sets the value at `path` after checking its type and range (cross-field rules are left
    /// to [`Config::validate`]); on error `self` is unchanged. A list element past the end is
    /// refused: resize the list first ([`List::resize`]).
    pub fn set(&mut self, path: &str, value: &Value) -> Result<(), ConfigError> {
        match resolve(path).ok_or_else(|| ConfigError::UnknownField {
            field: path.to_string(),
        })? {
            Path::Scalar(f) => f.set(path, self, value),
            Path::SubPair { index, field, path } => {
                let n = SUB_PAIRS.items(self).len();
                let item = SUB_PAIRS.element_mut(self, index).ok_or_else(|| {
                    ConfigError::out_of_range(
                        path,
                        value,
                        format!("an element of {} ({n} elements)", SUB_PAIRS.name),
                    )
                })?;
                field.set(path, item, value)
            }
        }
    }

    /// A copy with every change applied and the whole result validated; `self` is untouched
    /// and nothing is half-applied.
    pub fn with(&self, changes: &[(&str, Value)]) -> Result<Config, ConfigError> {
        let mut c = self.clone();
        for (path, v) in changes {
            c.set(path, v)?;
        }
        c.validate()?;
        Ok(c)
    }
}

/// A kebab-case enumeration of the config, named as in TOML.
pub trait Choice: Sized + Copy + 'static {
    /// Every variant, in declaration order.
    const ALL: &'static [Self];
    /// Every variant's name, in declaration order.
    const NAMES: &'static [&'static str];
    /// The variant's name.
    fn name(self) -> &'static str {
        Self::NAMES[self.name_index()]
    }
    /// The variant of `name`.
    fn from_name(name: &str) -> Option<Self> {
        Self::NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| Self::ALL[i])
    }
    /// The variant's position in [`Choice::ALL`].
    fn name_index(self) -> usize;
}

macro_rules! choice {
    ($t:ty, [$($v:ident = $n:literal),+ $(,)?]) => {
        impl Choice for $t {
            const ALL: &'static [Self] = &[$(<$t>::$v),+];
            const NAMES: &'static [&'static str] = &[$($n),+];
            fn name_index(self) -> usize {
                Self::ALL.iter().position(|v| *v == self).unwrap_or(0)
            }
        }
    };
}

choice!(
    GearKind,
    [
        Normal = "normal",
        Phasing = "phasing",
        SubPairs = "sub-pairs"
    ]
);
choice!(
    DampingBasis,
    [
        GearInertias = "gear-inertias",
        SystemInertias = "system-inertias"
    ]
);
choice!(DampingWhen, [Always = "always", InContact = "in-contact"]);
choice!(BacklashFrom, [Given = "given", Geometry = "geometry"]);
choice!(
    StiffnessModel,
    [
        Rectangular = "rectangular",
        Iso6336 = "iso6336",
        ToothContact = "tooth-contact"
    ]
);
choice!(
    ToothStiffnessBasis,
    [
        MeanPerSubPair = "mean-per-sub-pair",
        EqualToothStiffness = "equal-tooth-stiffness"
    ]
);
choice!(ReliefShape, [Linear = "linear", Parabolic = "parabolic"]);
choice!(FaultGear, [None = "none", Pinion = "pinion", Gear = "gear"]);
choice!(
    FaultKind,
    [
        Crack = "crack",
        Spall = "spall",
        Chip = "chip",
        Missing = "missing"
    ]
);
choice!(
    Method,
    [Rk5 = "rk5", Reference = "reference", Exact = "exact"]
);

fn real(v: &Value) -> f64 {
    match v {
        Value::Real(x) => *x,
        Value::Integer(i) => *i as f64,
        _ => f64::NAN,
    }
}

fn int(v: &Value) -> i64 {
    match v {
        Value::Integer(i) => *i,
        _ => 0,
    }
}

fn pick<C: Choice>(v: &Value, current: C) -> C {
    match v {
        Value::Choice(s) => C::from_name(s).unwrap_or(current),
        _ => current,
    }
}

/// A real field of `Config` at `$($f).+`.
macro_rules! real {
    ($name:literal, $sym:literal, $unit:literal, [$min:expr, $max:expr], $live:ident, $scope:ident,
     $desc:literal, $($f:ident).+) => {
        Field {
            name: $name,
            symbol: $sym,
            unit: $unit,
            kind: Kind::Real,
            min: $min,
            max: $max,
            description: $desc,
            live: Live::$live,
            scope: Scope::$scope,
            get: |c| Value::Real(c.$($f).+),
            set: |c, v| c.$($f).+ = real(v),
        }
    };
}

/// An integer field of `Config` at `$($f).+` (stored as `$t`; the range fits it, a test checks).
macro_rules! integer {
    ($name:literal, $sym:literal, [$min:expr, $max:expr], $live:ident, $scope:ident, $desc:literal,
     $t:ty, $($f:ident).+) => {
        Field {
            name: $name,
            symbol: $sym,
            unit: "",
            kind: Kind::Integer,
            min: $min as f64,
            max: $max as f64,
            description: $desc,
            live: Live::$live,
            scope: Scope::$scope,
            get: |c| Value::Integer(c.$($f).+ as i64),
            set: |c, v| c.$($f).+ = int(v) as $t,
        }
    };
}

/// A choice field of `Config` at `$($f).+` of enumeration `$t`.
macro_rules! choice_field {
    ($name:literal, $live:ident, $desc:literal, $t:ty, $($f:ident).+) => {
        Field {
            name: $name,
            symbol: "",
            unit: "",
            kind: Kind::Choice(<$t as Choice>::NAMES),
            min: 0.0,
            max: 0.0,
            description: $desc,
            live: Live::$live,
            scope: Scope::Model,
            get: |c| Value::Choice(c.$($f).+.name().to_string()),
            set: |c, v| c.$($f).+ = pick(v, c.$($f).+),
        }
    };
}

/// Every scalar field of [`Config`], in TOML order.
pub static FIELDS: &[Field<Config>] = &[
    integer!("gear.teeth_pinion", "z1", [5, 1000], Start, Model,
        "Teeth of the pinion (gear 1); sets the tooth mesh frequency z1 n / 60", u32, gear.teeth_pinion),
    integer!("gear.teeth_gear", "z2", [5, 1000], Start, Model,
        "Teeth of gear 2", u32, gear.teeth_gear),
    real!("gear.module_m", "m", "m", [1e-6, 1.0], Start, Model,
        "Module", gear.module_m),
    real!("gear.pressure_angle_deg", "alpha", "deg", [1.0, 44.0], Start, Model,
        "Pressure angle", gear.pressure_angle_deg),
    real!("gear.face_width_m", "w", "m", [1e-6, 10.0], Yes, Model,
        "Face width of the normal gear (Table 1; the dynamics use it with mesh.stiffness_model = iso6336 or tooth-contact)", gear.face_width_m),
    real!("gear.helix_angle_deg", "beta", "deg", [0.0, 45.0], Start, Model,
        "Helix angle at the reference circle (0: spur); module and pressure angle are normal (iso6336, tooth-contact)", gear.helix_angle_deg),
    real!("gear.profile_shift_pinion", "x1", "", [-1.0, 2.0], Start, Model,
        "Profile shift coefficient of the pinion (iso6336, tooth-contact)", gear.profile_shift_pinion),
    real!("gear.profile_shift_gear", "x2", "", [-1.0, 2.0], Start, Model,
        "Profile shift coefficient of gear 2 (iso6336, tooth-contact)", gear.profile_shift_gear),
    real!("gear.addendum_factor", "h_aP*", "", [0.5, 1.5], Start, Model,
        "Addendum of the basic rack per module: the tip radii (iso6336, tooth-contact)", gear.addendum_factor),
    real!("gear.dedendum_factor", "h_fP*", "", [0.8, 1.6], Start, Model,
        "Dedendum of the basic rack per module: root radii, ISO 6336's C_B (iso6336, tooth-contact)", gear.dedendum_factor),
    real!("gear.root_radius_factor", "rho_fP*", "", [0.0, 0.6], Start, Model,
        "Tip radius of the basic rack per module: the undercut limit (iso6336, tooth-contact)", gear.root_radius_factor),
    real!("gear.tip_diameter_pinion_m", "d_a1", "m", [0.0, 200.0], Start, Model,
        "Tip diameter of the pinion as made; 0 is the basic rack's, d + 2 m_n (h_aP* + x) (iso6336, tooth-contact)", gear.tip_diameter_pinion_m),
    real!("gear.tip_diameter_gear_m", "d_a2", "m", [0.0, 200.0], Start, Model,
        "Tip diameter of gear 2 as made; 0 is the basic rack's (iso6336, tooth-contact)", gear.tip_diameter_gear_m),
    real!("gear.centre_distance_m", "a_w", "m", [0.0, 200.0], Start, Model,
        "Working centre distance; 0 is the zero-backlash distance of the profile shifts, a larger one opens backlash (iso6336, tooth-contact)", gear.centre_distance_m),
    real!("gear.thickness_allowance_pinion_m", "A_sn1", "m", [0.0, 0.01], Start, Model,
        "Normal tooth thickness allowance of the pinion at its reference circle: how much thinner than nominal its teeth are made (iso6336, tooth-contact)", gear.thickness_allowance_pinion_m),
    real!("gear.thickness_allowance_gear_m", "A_sn2", "m", [0.0, 0.01], Start, Model,
        "Normal tooth thickness allowance of gear 2 at its reference circle (iso6336, tooth-contact)", gear.thickness_allowance_gear_m),
    real!("gear.youngs_modulus_pa", "E", "Pa", [1.0, 1e13], Yes, Model,
        "Young's modulus (Table 1; the dynamics use it with mesh.stiffness_model = iso6336 or tooth-contact)", gear.youngs_modulus_pa),
    real!("gear.poisson_ratio", "nu", "", [0.0, 0.49], Yes, Model,
        "Poisson's ratio: shear and Hertzian contact of the tooth pair (tooth-contact)", gear.poisson_ratio),
    real!("gear.bore_radius_pinion_m", "r_int1", "m", [1e-6, 100.0], Yes, Model,
        "Bore radius of the pinion: the fillet foundation under its teeth (tooth-contact; the paper gives none, 25 mm assumed)", gear.bore_radius_pinion_m),
    real!("gear.bore_radius_gear_m", "r_int2", "m", [1e-6, 100.0], Yes, Model,
        "Bore radius of gear 2: the fillet foundation under its teeth (tooth-contact; the paper gives none, 25 mm assumed)", gear.bore_radius_gear_m),
    real!("gear.density_kg_m3", "rho", "kg/m3", [1e-3, 1e5], Yes, Model,
        "Density (Table 1; not used by the dynamics)", gear.density_kg_m3),
    real!("gear.gear_mass_kg", "m_g", "kg", [1e-6, 1e6], Yes, Model,
        "Mass of one gear (Table 1; not used by the dynamics)", gear.gear_mass_kg),
    real!("gear.base_radius_pinion_m", "r1", "m", [1e-6, 100.0], Start, Model,
        "Base radius of the pinion", gear.base_radius_pinion_m),
    real!("gear.base_radius_gear_m", "r2", "m", [1e-6, 100.0], Start, Model,
        "Base radius of gear 2", gear.base_radius_gear_m),
    real!("gear.inertia_pinion_kg_m2", "I1", "kg.m2", [1e-12, 1e9], Start, Model,
        "Mass moment of inertia of the pinion", gear.inertia_pinion_kg_m2),
    real!("gear.inertia_gear_kg_m2", "I2", "kg.m2", [1e-12, 1e9], Start, Model,
        "Mass moment of inertia of gear 2", gear.inertia_gear_kg_m2),
    real!("gear.inertia_driver_kg_m2", "Ii", "kg.m2", [0.0, 1e9], Start, Model,
        "Inertia of the driver lumped on the input shaft", gear.inertia_driver_kg_m2),
    real!("gear.inertia_load_kg_m2", "Io", "kg.m2", [0.0, 1e9], Start, Model,
        "Inertia of the load lumped on the output shaft", gear.inertia_load_kg_m2),
    real!("gear.backlash_m", "2b", "m", [0.0, 0.1], Yes, Model,
        "Total backlash along the line of action (Eq. 4 uses half of it, b); with gear.backlash_from = geometry the geometry's replaces it", gear.backlash_m),
    choice_field!("gear.backlash_from", Yes,
        "Where the backlash comes from: gear.backlash_m as given, or the geometry, from the centre distance and the tooth thickness allowances (iso6336, tooth-contact)",
        BacklashFrom, gear.backlash_from),
    choice_field!("mesh.gear", Yes,
        "Mesh stiffness function: one full-width pair, the half-pitch phasing gear (Eq. 1), or general sub-pairs",
        GearKind, mesh.gear),
    choice_field!("mesh.stiffness_model", Yes,
        "Where the mesh stiffness comes from: k0 and CR as given (rectangular), the geometry by ISO 6336-1 method B (iso6336), or tooth pairs along the path of contact by the potential energy method (tooth-contact)",
        StiffnessModel, mesh.stiffness_model),
    real!("mesh.unit_load_n_per_m", "w_t", "N/m", [1e2, 1e9], Start, Model,
        "Unit load F_t K_A / b at which ISO 6336-1 evaluates the single stiffness (its load correction applies below 1e5 N/m; iso6336)", mesh.unit_load_n_per_m),
    real!("mesh.mean_stiffness_n_m", "k0", "N/m", [1.0, 1e13], Yes, Model,
        "Mean mesh stiffness over a mesh cycle (rectangular model)", mesh.mean_stiffness_n_m),
    real!("mesh.contact_ratio", "CR", "", [1.0, 2.0], Yes, Model,
        "Contact ratio (normal and phasing gears, rectangular model)", mesh.contact_ratio),
    real!("mesh.damping_ratio", "zeta", "", [0.0, 2.0], Yes, Model,
        "Mesh damping ratio of Eq. 5", mesh.damping_ratio),
    choice_field!("mesh.damping_basis", Yes,
        "Inertias Eq. 5 uses to turn the damping ratio into a coefficient", DampingBasis, mesh.damping_basis),
    choice_field!("mesh.damping_when", Yes,
        "When the mesh damping force acts", DampingWhen, mesh.damping_when),
    integer!("mesh.fourier_terms", "L", [0, MAX_FOURIER_TERMS], Yes, Model,
        "Fourier terms of s(t) in Eq. 6; 0 is the exact sawtooth", u32, mesh.fourier_terms),
    integer!("mesh.stiffness_cells", "N_c", [4, MAX_STIFFNESS_CELLS], Yes, Model,
        "Cells per base pitch of the tooth-contact stiffness table (also cut where a pair enters or leaves)", u32, mesh.stiffness_cells),
    integer!("mesh.helix_slices", "n_s", [1, MAX_HELIX_SLICES], Yes, Model,
        "Slices of the face width of a helical gear (tooth-contact; a spur gear is one slice)", u32, mesh.helix_slices),
    choice_field!("mesh.tooth_stiffness_basis", Yes,
        "How each sub-pair's single-tooth stiffness is set (sub-pairs only)",
        ToothStiffnessBasis, mesh.tooth_stiffness_basis),
    real!("load.input_torque_n_m", "Ti", "N.m", [-MAX_TORQUE_N_M, MAX_TORQUE_N_M], Yes, Input,
        "Input torque on the pinion", load.input_torque_n_m),
    Field {
        name: "load.load_torque_n_m",
        symbol: "To",
        unit: "N.m",
        kind: Kind::OptionalReal,
        min: -MAX_TORQUE_N_M,
        max: MAX_TORQUE_N_M,
        description: "Load torque on gear 2; unset means (r2 / r1) Ti, the paper's choice",
        live: Live::Yes,
        scope: Scope::Input,
        get: |c| c.load.load_torque_n_m.map_or(Value::Unset, Value::Real),
        set: |c, v| {
            c.load.load_torque_n_m = match v {
                Value::Unset => None,
                v => Some(real(v)),
            }
        },
    },
    choice_field!("solver.method", Yes,
        "Time integration: the paper's fixed-step RK5, a reference mode cut at every event, or the exact event-driven solver",
        Method, solver.method),
    real!("solver.step_s", "h", "s", [MIN_STEP_S, MAX_STEP_S], Yes, Model,
        "Time step: the RK5 step and the sample interval of every output (at most 1/omega_max)", solver.step_s),
    integer!("solver.reference_substeps", "", [1, 1000], Yes, Model,
        "RK5 sub-steps per step in the reference mode", u32, solver.reference_substeps),
    integer!("sweep.discard", "", [0, 1_000_000_000u64], Yes, Protocol,
        "Samples discarded after each speed change of a sweep", u64, sweep.discard),
    integer!("sweep.average", "", [2, 100_000_000u64], Yes, Protocol,
        "Samples averaged at each speed of a sweep", u64, sweep.average),
    integer!("teeth.pitch_grade_pinion", "A_1", [0, 11], Yes, Model,
        "ISO 1328-1 flank tolerance class of the pinion's single pitch deviations, drawn at random within it (0: no pitch errors)", u32, teeth.pitch_grade_pinion),
    integer!("teeth.pitch_grade_gear", "A_2", [0, 11], Yes, Model,
        "ISO 1328-1 flank tolerance class of gear 2's single pitch deviations (0: no pitch errors)", u32, teeth.pitch_grade_gear),
    integer!("teeth.pitch_seed", "", [0, 1_000_000_000u64], Yes, Model,
        "Seed of the random pitch deviations: one seed, the same teeth on every face", u64, teeth.pitch_seed),
    real!("teeth.runout_pinion_m", "e_1", "m", [0.0, 1e-3], Yes, Model,
        "Eccentricity of the pinion: a transmission error of this amplitude at its shaft order", teeth.runout_pinion_m),
    real!("teeth.runout_gear_m", "e_2", "m", [0.0, 1e-3], Yes, Model,
        "Eccentricity of gear 2: a transmission error of this amplitude at its shaft order", teeth.runout_gear_m),
    real!("teeth.runout_phase_pinion_deg", "", "deg", [-360.0, 360.0], Yes, Model,
        "Angle of the pinion's eccentricity, from its tooth 1 in its direction of rotation", teeth.runout_phase_pinion_deg),
    real!("teeth.runout_phase_gear_deg", "", "deg", [-360.0, 360.0], Yes, Model,
        "Angle of gear 2's eccentricity, from its tooth 1 in its direction of rotation", teeth.runout_phase_gear_deg),
    real!("teeth.tip_relief_pinion_m", "C_a1", "m", [0.0, 1e-3], Yes, Model,
        "Tip relief of every pinion tooth at its tip, along the line of action (at most 5 % of the module)", teeth.tip_relief_pinion_m),
    real!("teeth.tip_relief_gear_m", "C_a2", "m", [0.0, 1e-3], Yes, Model,
        "Tip relief of every tooth of gear 2 at its tip (at most 5 % of the module)", teeth.tip_relief_gear_m),
    real!("teeth.tip_relief_extent_pinion", "L_a1", "", [0.0, 1.0], Yes, Model,
        "Share of the path of contact the pinion's tip relief covers, from its tip end (E)", teeth.tip_relief_extent_pinion),
    real!("teeth.tip_relief_extent_gear", "L_a2", "", [0.0, 1.0], Yes, Model,
        "Share of the path of contact gear 2's tip relief covers, from its tip end (A)", teeth.tip_relief_extent_gear),
    real!("teeth.root_relief_pinion_m", "C_f1", "m", [0.0, 1e-3], Yes, Model,
        "Root relief of every pinion tooth at its root end of the path (A) (at most 5 % of the module)", teeth.root_relief_pinion_m),
    real!("teeth.root_relief_gear_m", "C_f2", "m", [0.0, 1e-3], Yes, Model,
        "Root relief of every tooth of gear 2 at its root end of the path (E) (at most 5 % of the module)", teeth.root_relief_gear_m),
    real!("teeth.root_relief_extent_pinion", "L_f1", "", [0.0, 1.0], Yes, Model,
        "Share of the path the pinion's root relief covers, from its root end (with its tip relief at most the whole path)", teeth.root_relief_extent_pinion),
    real!("teeth.root_relief_extent_gear", "L_f2", "", [0.0, 1.0], Yes, Model,
        "Share of the path gear 2's root relief covers, from its root end (with its tip relief at most the whole path)", teeth.root_relief_extent_gear),
    choice_field!("teeth.relief_shape", Yes,
        "How every relief grows over its extent: linearly or with the square of the distance from its start",
        ReliefShape, teeth.relief_shape),
    real!("teeth.wear_pinion_m", "", "m", [0.0, 1e-3], Yes, Model,
        "Uniform wear of every pinion tooth: its depth at the end of the path farthest from the pitch point, none at the pitch point, growing with the square of the distance (at most 5 % of the module)", teeth.wear_pinion_m),
    real!("teeth.wear_gear_m", "", "m", [0.0, 1e-3], Yes, Model,
        "Uniform wear of every tooth of gear 2 (at most 5 % of the module)", teeth.wear_gear_m),
    real!("teeth.crowning_pinion_m", "C_b1", "m", [0.0, 1e-3], Yes, Model,
        "Lead crowning of every pinion tooth: removed at each end of the face width, growing with the square of the distance from its middle (tooth-contact, over mesh.helix_slices slices; at most 5 % of the module)", teeth.crowning_pinion_m),
    real!("teeth.crowning_gear_m", "C_b2", "m", [0.0, 1e-3], Yes, Model,
        "Lead crowning of every tooth of gear 2 (tooth-contact; at most 5 % of the module)", teeth.crowning_gear_m),
    choice_field!("fault.gear", Yes,
        "The gear with the seeded tooth fault (none: every tooth healthy)",
        FaultGear, fault.gear),
    choice_field!("fault.kind", Yes,
        "The fault: a root crack (stiffness times 1 - severity), a spall (contact width times 1 - severity over fault.path_start..path_end), a chipped tip (that share of the path lost at the tip end), a missing tooth",
        FaultKind, fault.kind),
    integer!("fault.tooth", "", [1, 1000], Yes, Model,
        "The faulty tooth, from 1 (tooth 1 of each gear meet in the first mesh cycle); at most the gear's teeth", u32, fault.tooth),
    real!("fault.severity", "", "", [0.0, 1.0], Yes, Model,
        "How bad the fault is: 0 the healthy tooth, 1 a crack or chip that takes the whole tooth", fault.severity),
    real!("fault.path_start", "", "", [0.0, 1.0], Yes, Model,
        "Start of a spall on the path of contact, share of the path from its start A", fault.path_start),
    real!("fault.path_end", "", "", [0.0, 1.0], Yes, Model,
        "End of a spall on the path of contact, share of the path from A (above fault.path_start)", fault.path_end),
    real!("fault.onset_s", "", "s", [0.0, 1e9], Yes, Model,
        "When the fault appears (0: from the start): the tooth is healthy before, faulty from the first solver step that starts at or after it", fault.onset_s),
];

mod sub_pairs;
pub use sub_pairs::SUB_PAIRS;

mod pairs;
pub(crate) use pairs::exact_pairs;
pub use pairs::Two;

pub mod train;

#[cfg(test)]
mod tests;
