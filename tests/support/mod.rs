//! Helpers shared by the tooth tests (`tests/teeth.rs`, `tests/ste.rs`).

use gearphase::{Config, ConfigError, Model};

/// The paper's pair with `z1`/`z2` teeth (base radii kept: the dynamics read them), the exact
/// sawtooth so that switch phases are closed-form.
pub fn pair(z1: u32, z2: u32) -> Config {
    let mut c = Config::default();
    c.gear.teeth_pinion = z1;
    c.gear.teeth_gear = z2;
    c.mesh.fourier_terms = 0;
    c
}

/// The error `c` is refused with when a model is built from it.
pub fn refused(c: &Config) -> ConfigError {
    match Model::new(c) {
        Err(e) => e,
        Ok(_) => panic!("accepted"),
    }
}
