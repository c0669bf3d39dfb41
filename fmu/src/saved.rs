//! Owned, pointer-free FMU states: what [`Saved`] holds, its serialized form (magic, version,
//! CRC-32, JSON) and the checks a state passes before an instance takes it.
//!
//! Invariant: a state is checked whole (parameters, inputs, times, the plant it describes)
//! before anything of it is used; a refused one names what was wrong ([`SavedError`]).

use serde::{Deserialize, Serialize};

use crate::instance::{default_torques, Phase, MAX_TIME_S};
use crate::plant::{Inputs, Plant, PlantState};
use crate::spec::Spec;
use crate::vars::Params;
use gearphase::schema::{MAX_SPEED_RAD_S, MAX_TORQUE_N_M};

/// Magic and version at the start of a serialized FMU state.
pub const STATE_MAGIC: &[u8; 8] = b"GEARPAIR";
/// Version of the serialized state format (3: the coupling, the input angle and the plant of
/// the coupling mode; 4: a CRC-32 of the JSON after the version).
pub const STATE_VERSION: u32 = 4;

/// Largest body rate in a restored state, rad/s (ten times the input speed bound).
const MAX_STATE_RATE_RAD_S: f64 = 10.0 * MAX_SPEED_RAD_S;

/// An FMU state: everything needed to continue, as owned data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Saved {
    pub(crate) phase: Phase,
    pub(crate) params: Params,
    pub(crate) inputs: Inputs,
    /// A train FMU's torque inputs, per body (0 for a body without a torque law).
    #[serde(default)]
    pub(crate) torques: Vec<f64>,
    pub(crate) angle_fresh: bool,
    pub(crate) start_time: f64,
    pub(crate) time: f64,
    pub(crate) sim: Option<PlantState>,
}

/// Why a serialized FMU state was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum SavedError {
    /// Not this FMU's state format (the magic bytes).
    BadMagic,
    /// Another version of the format.
    Version(u32),
    /// Too short to hold its checksum.
    NoChecksum,
    /// The contents do not match their checksum.
    Checksum,
    /// The contents are not a state (the JSON reader's reason).
    Json(String),
    /// A part of the state does not fit this FMU or is out of range (which, and why).
    Invalid(String),
}

impl std::fmt::Display for SavedError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SavedError::BadMagic => write!(f, "not a GearPair FMU state (bad magic)"),
            SavedError::Version(v) => {
                write!(
                    f,
                    "FMU state format version {v}, this FMU reads {STATE_VERSION}"
                )
            }
            SavedError::NoChecksum => write!(f, "corrupt FMU state: no checksum"),
            SavedError::Checksum => write!(
                f,
                "corrupt FMU state: its checksum does not match its contents"
            ),
            SavedError::Json(e) => write!(f, "corrupt FMU state: {e}"),
            SavedError::Invalid(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SavedError {}

impl Saved {
    /// The serialized form: magic, version (u32 LE), CRC-32 (IEEE, u32 LE) of the JSON, JSON.
    pub fn to_bytes(&self) -> Vec<u8> {
        let json = serde_json::to_vec(self).unwrap_or_default();
        let mut out = STATE_MAGIC.to_vec();
        out.extend_from_slice(&STATE_VERSION.to_le_bytes());
        out.extend_from_slice(&crc32fast::hash(&json).to_le_bytes());
        out.extend(json);
        out
    }

    /// Parses and checks a serialized state of GearPair.fmu.
    pub fn from_bytes(bytes: &[u8]) -> Result<Saved, SavedError> {
        Self::from_bytes_for(bytes, &crate::spec::PAIR)
    }

    /// Parses and checks a serialized state of the FMU `spec`.
    pub fn from_bytes_for(bytes: &[u8], spec: &Spec) -> Result<Saved, SavedError> {
        if bytes.len() < 12 || &bytes[..8] != STATE_MAGIC {
            return Err(SavedError::BadMagic);
        }
        let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
        if version != STATE_VERSION {
            return Err(SavedError::Version(version));
        }
        if bytes.len() < 16 {
            return Err(SavedError::NoChecksum);
        }
        let crc = u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]);
        if crc32fast::hash(&bytes[16..]) != crc {
            return Err(SavedError::Checksum);
        }
        let saved: Saved =
            serde_json::from_slice(&bytes[16..]).map_err(|e| SavedError::Json(e.to_string()))?;
        saved.check(spec).map_err(SavedError::Invalid)?;
        Ok(saved)
    }

    /// Checks every part of the state and builds the simulation it describes (`None` where
    /// the phase has none).
    pub(crate) fn check(&self, spec: &Spec) -> Result<Option<Plant>, String> {
        if self.torques.len() != default_torques(spec).len()
            || self
                .torques
                .iter()
                .any(|x| !(x.is_finite() && x.abs() <= MAX_TORQUE_N_M))
        {
            return Err("the body torque inputs do not fit this FMU or are out of range".into());
        }
        if !self.params.well_formed() {
            return Err("the sub-pair slots are malformed".into());
        }
        self.params
            .config()
            .map_err(|e| format!("invalid parameters: {e}"))?;
        for (name, x, lim) in [
            ("input_speed", self.inputs[0], MAX_SPEED_RAD_S),
            ("input_torque", self.inputs[1], MAX_TORQUE_N_M),
            ("load_torque", self.inputs[2], MAX_TORQUE_N_M),
            (
                "input_angle",
                self.inputs[3],
                gearphase::schema::MAX_ANGLE_RAD,
            ),
        ] {
            if !(x.is_finite() && x.abs() <= lim) {
                return Err(format!("{name} = {x}: allowed [{:e}, {lim:e}]", -lim));
            }
        }
        let ok = |t: f64| t.is_finite() && t.abs() <= MAX_TIME_S;
        if !(ok(self.start_time) && ok(self.time) && self.time >= self.start_time) {
            return Err(format!(
                "times: start {} and current {} must be finite, in [{:e}, {MAX_TIME_S:e}] s, \
                 current not before start",
                gearphase::schema::fmt_number(self.start_time),
                gearphase::schema::fmt_number(self.time),
                -MAX_TIME_S
            ));
        }
        if let Some(st) = &self.sim {
            // The simulation's own time is the FMU's since the start, to round-off.
            // Beyond these no run of this FMU goes: a DTE of a metre, a DTE rate of 1e4 m/s
            // (the pitch-line speed of a 0.1 m radius at the speed bound), body rates ten
            // times the speed bound.
            let (sim_t, beyond) = match st {
                PlantState::Pair { state, .. } => (
                    state.time_s,
                    state
                        .pair
                        .iter()
                        .flat_map(|p| [(p.dte_m, 1.0), (p.dte_velocity_m_s, 1e4)])
                        .chain(state.rate_rad_s.iter().map(|x| (*x, MAX_STATE_RATE_RAD_S)))
                        .find(|(x, lim)| x.abs() > *lim),
                ),
                PlantState::Stage { state, .. } | PlantState::Train { state, .. } => (
                    state.time_s,
                    state
                        .rate_rad_s
                        .iter()
                        .map(|x| (*x, MAX_STATE_RATE_RAD_S))
                        .find(|(x, lim)| x.abs() > *lim),
                ),
            };
            if let Some((x, lim)) = beyond {
                return Err(format!(
                    "a value of the simulation state ({}) is beyond {lim:e}, more than any run \
                     of this FMU reaches",
                    gearphase::schema::fmt_number(x)
                ));
            }
            // Both are sums of steps (the master's and the solver's), so they part by round-off
            // that grows with the step count: 1e-6 of the time holds any run of fewer than some
            // 1e10 steps, and still tells a state whose times do not belong together.
            let want = self.time - self.start_time;
            if (sim_t - want).abs() > 1e-6 * want.abs().max(1e-3) {
                return Err(format!(
                    "the simulation's time {} s is not the FMU's time since the start ({} s)",
                    gearphase::schema::fmt_number(sim_t),
                    gearphase::schema::fmt_number(want)
                ));
            }
        }
        let needs_sim = matches!(self.phase, Phase::StepComplete | Phase::Terminated);
        match (&self.sim, needs_sim) {
            (None, true) => Err(format!(
                "phase {:?} needs a simulation state and the FMU state has none",
                self.phase
            )),
            (None, false) => Ok(None),
            (Some(st), _) => Ok(Some(
                Plant::restore(spec, &self.params, self.inputs, &self.torques, st)
                    .map_err(|e| e.to_string())?,
            )),
        }
    }
}
