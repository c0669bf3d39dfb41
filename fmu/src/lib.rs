//! GearPair.fmu: the gearphase model as an FMI 2.0 Co-Simulation unit (work in progress:
//! the C ABI is not written yet).
