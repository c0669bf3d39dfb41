//! Reference problems with closed-form or independent solutions, shared by unit tests,
//! integration tests and benchmarks.

use crate::rk5::System;

/// Closed-form response of the linear, constant-stiffness mesh
/// `m x'' + c x' + k (x - b) = F` (teeth never separating), released at rest from `x0`:
/// an underdamped oscillation about the static deflection `b + F/k`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DampedOscillator {
    /// Equivalent mass m_e, kg.
    pub mass_kg: f64,
    /// Damping coefficient c, N s/m.
    pub damping_n_s_m: f64,
    /// Stiffness k, N/m.
    pub stiffness_n_m: f64,
    /// Static force F, N.
    pub force_n: f64,
    /// Half backlash b, m.
    pub half_backlash_m: f64,
    /// Initial DTE, m (initial velocity is zero).
    pub x0_m: f64,
}

impl DampedOscillator {
    /// The reference mesh of `cfg` at constant stiffness `k` (N/m), released at rest from `x0_m`.
    pub fn of_config(cfg: &crate::Config, k: f64, x0_m: f64) -> DampedOscillator {
        let d = cfg.derived();
        DampedOscillator {
            mass_kg: d.equivalent_mass_kg,
            damping_n_s_m: d.damping_n_s_m,
            stiffness_n_m: k,
            force_n: d.static_force_n,
            half_backlash_m: d.half_backlash_m,
            x0_m,
        }
    }

    /// Static equilibrium b + F/k, m.
    pub fn equilibrium_m(&self) -> f64 {
        self.half_backlash_m + self.force_n / self.stiffness_n_m
    }

    /// Undamped natural angular frequency sqrt(k/m), rad/s.
    pub fn omega_n(&self) -> f64 {
        (self.stiffness_n_m / self.mass_kg).sqrt()
    }

    /// Damping ratio c / (2 sqrt(k m)).
    pub fn zeta(&self) -> f64 {
        self.damping_n_s_m / (2.0 * (self.stiffness_n_m * self.mass_kg).sqrt())
    }

    /// Damped angular frequency omega_n sqrt(1 - zeta^2), rad/s.
    pub fn omega_d(&self) -> f64 {
        self.omega_n() * (1.0 - self.zeta().powi(2)).sqrt()
    }

    /// x(t), m.
    pub fn x(&self, t: f64) -> f64 {
        let (wn, z, wd) = (self.omega_n(), self.zeta(), self.omega_d());
        let a = self.x0_m - self.equilibrium_m();
        self.equilibrium_m()
            + a * (-z * wn * t).exp() * ((wd * t).cos() + z * wn / wd * (wd * t).sin())
    }
}

/// Eq. 3 exactly as printed: the two gears' angles and rates as a 4-state system, with a
/// given stiffness function of time. Independent of the modal reduction the simulator uses.
pub struct TwoGearEq3<K: FnMut(f64) -> f64> {
    /// I1 + Ii, kg m^2.
    pub j1: f64,
    /// I2 + Io, kg m^2.
    pub j2: f64,
    /// r1, m.
    pub r1: f64,
    /// r2, m.
    pub r2: f64,
    /// c, N s/m.
    pub c: f64,
    /// b, m.
    pub b: f64,
    /// Ti, N m.
    pub ti: f64,
    /// To, N m.
    pub to: f64,
    /// Time at the start of the current step, s.
    pub t0: f64,
    /// k(t), N/m.
    pub k: K,
}

impl<K: FnMut(f64) -> f64> System<4> for TwoGearEq3<K> {
    fn rhs(&mut self, tau: f64, y: &[f64; 4], dy: &mut [f64; 4]) {
        let (th1, th2, w1, w2) = (y[0], y[1], y[2], y[3]);
        let x = self.r1 * th1 - self.r2 * th2;
        let beta = if x > self.b {
            x - self.b
        } else if x < -self.b {
            x + self.b
        } else {
            0.0
        };
        let k = (self.k)(self.t0 + tau);
        let damp = self.c * (self.r1 * w1 - self.r2 * w2);
        dy[0] = w1;
        dy[1] = w2;
        dy[2] = (self.ti - self.r1 * damp - self.r1 * k * beta) / self.j1;
        dy[3] = (-self.to + self.r2 * damp + self.r2 * k * beta) / self.j2;
    }
}
