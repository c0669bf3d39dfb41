//! GearPair.fmu: the gearphase model as an FMI 2.0 Co-Simulation unit.
//!
//! - [`vars`]: the one variable table; dispatch, modelDescription.xml and the GUID follow it;
//! - [`xml`]: modelDescription.xml generated from the table;
//! - [`instance`]: one instance in safe Rust (state machine, values, FMU states);
//! - [`spec`]: what the FMU is (GearPair, or a GearTrain of one train file);
//! - [`plant`]: what an instance simulates, by coupling mode;
//! - [`chain`]: an in-process master for chained flange stages;
//! - `ffi`: the C ABI, every body inside a panic boundary.

pub mod cabi;
pub mod chain;
#[cfg(feature = "fmi2-abi")]
pub mod ffi;
pub mod instance;
pub mod plant;
pub mod saved;
pub mod spec;
pub mod vars;
pub mod xml;
