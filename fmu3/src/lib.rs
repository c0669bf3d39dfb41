//! GearPair.fmu and GearTrain.fmu for FMI 3.0 Co-Simulation: the FMI 2.0 FMU's safe instance,
//! variable table and specs (crate `gearphase-fmu`) behind the fmi3 C ABI ([`ffi`]), and
//! modelDescription.xml for FMI 3.0 generated from the same table ([`xml`]). The library
//! exports fmi3 symbols only (`gearphase-fmu` is used without its FMI 2.0 ABI).

#![warn(missing_docs)]

pub mod ffi;
pub mod instance;
pub mod refused;
pub mod xml;
