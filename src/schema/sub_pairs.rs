//! The sub-pairs of a generalised phasing gear: the element rows of `mesh.sub_pairs[i]`.

use super::{real, Field, Kind, List, Live, Scope, Value, MAX_SUB_PAIRS};
use crate::params::SubPair;

/// A real field of a [`SubPair`].
macro_rules! sub_real {
    ($name:literal, [$min:expr, $max:expr], $desc:literal, $f:ident) => {
        Field {
            name: $name,
            symbol: "",
            unit: "",
            kind: Kind::Real,
            min: $min,
            max: $max,
            description: $desc,
            live: Live::Yes,
            scope: Scope::Model,
            get: |p: &SubPair| Value::Real(p.$f),
            set: |p: &mut SubPair, v| p.$f = real(v),
        }
    };
}

/// The sub-pairs of a `sub-pairs` gear (`mesh.sub_pairs[i].*`).
pub static SUB_PAIRS: List<SubPair> = List {
    name: "mesh.sub_pairs",
    max_len: MAX_SUB_PAIRS,
    description: "Sub-pairs of a generalised phasing gear (mesh.gear = sub-pairs)",
    fields: &[
        sub_real!(
            "width_share",
            [1e-6, 1.0],
            "Share of the total face width (the shares sum to 1)",
            width_share
        ),
        sub_real!(
            "contact_ratio",
            [1.0, 2.0],
            "Contact ratio of this sub-pair",
            contact_ratio
        ),
        sub_real!(
            "phase",
            [-1e6, 1e6],
            "Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)",
            phase
        ),
    ],
    live: Live::Yes,
    items: |c| &c.mesh.sub_pairs,
    items_mut: |c| &mut c.mesh.sub_pairs,
    new_item: || SubPair {
        width_share: 1.0,
        contact_ratio: 1.5,
        phase: 0.0,
    },
};
