//! Gear trains, first part: the lumped torsional description of a drivetrain (bodies, shafts,
//! meshes) and its linear modes at mean mesh stiffness. The paper's pair is the smallest
//! train: two bodies (pinion with the driver, gear with the load) and one mesh
//! ([`Train::from_pair`]), whose one elastic mode is the pair's f_n.
//!
//! Coordinates are the bodies' total angles phi_i (rad). A shaft between bodies i and j adds
//! `k (phi_i - phi_j)^2 / 2` to the potential energy. A mesh between a driving gear a and a
//! driven gear b has the dynamic transmission error `x = r_a phi_a - r_b phi_b` (the paper's
//! sign convention: the driven gear's angle is counted in its own sense of rotation, so the
//! rigid rotation has `x = 0`) and adds `k0 x^2 / 2` at mean mesh stiffness. With the inertia
//! matrix `M = diag(J)` and the stiffness matrix `K`, the modes solve `K v = omega^2 M v`,
//! solved as the symmetric problem `M^-1/2 K M^-1/2` (nalgebra's symmetric eigensolver).
//! Every train has at least one rigid-body mode (omega = 0), reported as such.

use nalgebra::{DMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use crate::params::Config;

/// Most bodies a train may have (the eigenproblem is dense).
pub const MAX_BODIES: usize = 256;

/// A rotating inertia: a motor rotor, a gear, a coupling, a load.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    /// Name, for outputs.
    pub name: String,
    /// Mass moment of inertia, kg m^2.
    pub inertia_kg_m2: f64,
}

/// A torsional spring and damper between two bodies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shaft {
    /// Index of one body (0-based).
    pub from: usize,
    /// Index of the other body.
    pub to: usize,
    /// Torsional stiffness, N m/rad.
    pub stiffness_n_m_rad: f64,
    /// Torsional damping, N m s/rad.
    pub damping_n_m_s_rad: f64,
}

/// A gear mesh between a driving and a driven gear body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mesh {
    /// Index of the driving gear's body.
    pub driver: usize,
    /// Index of the driven gear's body.
    pub driven: usize,
    /// Base radius of the driving gear, m.
    pub base_radius_driver_m: f64,
    /// Base radius of the driven gear, m.
    pub base_radius_driven_m: f64,
    /// Teeth of the driving gear (the mesh frequency is `teeth * speed / 2 pi`).
    pub teeth_driver: u32,
    /// Mean mesh stiffness k0, N/m.
    pub mean_stiffness_n_m: f64,
}

/// A lumped torsional drivetrain (in TOML: `[[body]]`, `[[shaft]]`, `[[mesh]]`, each list
/// optional).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Train {
    /// Rotating inertias.
    pub body: Vec<Body>,
    /// Shafts between bodies.
    pub shaft: Vec<Shaft>,
    /// Gear meshes between bodies.
    pub mesh: Vec<Mesh>,
}

/// A train description that cannot be analysed, naming the element and field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid {element}: {reason}")]
pub struct TrainError {
    /// The element and field, e.g. `train.shaft[2].to` (indices from 1, as in the schema).
    pub element: String,
    /// What is wrong, with the value and what is allowed.
    pub reason: String,
}

/// One mode of a train.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mode {
    /// Natural frequency, Hz (0 for a rigid-body mode).
    pub frequency_hz: f64,
    /// Whether it is a rigid-body mode (no elastic energy).
    pub rigid: bool,
    /// Mode shape: the bodies' angles, mass-normalised (`v^T M v = 1`), rad.
    pub shape: Vec<f64>,
}

fn bad(element: String, reason: String) -> TrainError {
    TrainError { element, reason }
}

fn positive(element: String, x: f64, hi: f64) -> Result<(), TrainError> {
    if x.is_finite() && x > 0.0 && x <= hi {
        Ok(())
    } else {
        Err(bad(element, format!("{x} is outside (0, {hi:e}]")))
    }
}

impl Train {
    /// The paper's pair as a train: the pinion with the driver's inertia (I1 + Ii), the gear
    /// with the load's (I2 + Io), and one mesh at the mean stiffness k0.
    pub fn from_pair(cfg: &Config) -> Train {
        let g = &cfg.gear;
        Train {
            body: vec![
                Body {
                    name: "pinion".into(),
                    inertia_kg_m2: g.inertia_pinion_kg_m2 + g.inertia_driver_kg_m2,
                },
                Body {
                    name: "gear".into(),
                    inertia_kg_m2: g.inertia_gear_kg_m2 + g.inertia_load_kg_m2,
                },
            ],
            shaft: Vec::new(),
            mesh: vec![Mesh {
                driver: 0,
                driven: 1,
                base_radius_driver_m: g.base_radius_pinion_m,
                base_radius_driven_m: g.base_radius_gear_m,
                teeth_driver: g.teeth_pinion,
                mean_stiffness_n_m: cfg.mesh.mean_stiffness_n_m,
            }],
        }
    }

    /// Checks every element, naming the first bad one (`train.mesh[1].driven`, indices from 1).
    pub fn validate(&self) -> Result<(), TrainError> {
        let n = self.body.len();
        if n == 0 || n > MAX_BODIES {
            return Err(bad(
                "train.body".into(),
                format!("{n} bodies, allowed 1..={MAX_BODIES}"),
            ));
        }
        for (i, b) in self.body.iter().enumerate() {
            positive(
                format!("train.body[{}].inertia_kg_m2", i + 1),
                b.inertia_kg_m2,
                1e9,
            )?;
        }
        let index = |element: String, j: usize| {
            if j < n {
                Ok(())
            } else {
                Err(bad(
                    element,
                    format!("body index {j} does not exist (indices 0..={})", n - 1),
                ))
            }
        };
        for (i, s) in self.shaft.iter().enumerate() {
            let e = |f: &str| format!("train.shaft[{}].{f}", i + 1);
            index(e("from"), s.from)?;
            index(e("to"), s.to)?;
            if s.from == s.to {
                return Err(bad(e("to"), "a shaft joins two different bodies".into()));
            }
            positive(e("stiffness_n_m_rad"), s.stiffness_n_m_rad, 1e13)?;
            if !(s.damping_n_m_s_rad.is_finite() && (0.0..=1e9).contains(&s.damping_n_m_s_rad)) {
                return Err(bad(
                    e("damping_n_m_s_rad"),
                    format!("{} is outside [0, 1e9]", s.damping_n_m_s_rad),
                ));
            }
        }
        for (i, m) in self.mesh.iter().enumerate() {
            let e = |f: &str| format!("train.mesh[{}].{f}", i + 1);
            index(e("driver"), m.driver)?;
            index(e("driven"), m.driven)?;
            if m.driver == m.driven {
                return Err(bad(e("driven"), "a mesh joins two different bodies".into()));
            }
            positive(e("base_radius_driver_m"), m.base_radius_driver_m, 100.0)?;
            positive(e("base_radius_driven_m"), m.base_radius_driven_m, 100.0)?;
            positive(e("mean_stiffness_n_m"), m.mean_stiffness_n_m, 1e13)?;
            if !(5..=1000).contains(&m.teeth_driver) {
                return Err(bad(
                    e("teeth_driver"),
                    format!("{} is outside 5..=1000", m.teeth_driver),
                ));
            }
        }
        Ok(())
    }

    /// The inertia matrix `diag(J)` and the stiffness matrix at mean mesh stiffness.
    pub fn matrices(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.body.len();
        let m = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
            n,
            self.body.iter().map(|b| b.inertia_kg_m2),
        ));
        let mut k = DMatrix::zeros(n, n);
        for s in &self.shaft {
            let (i, j, c) = (s.from, s.to, s.stiffness_n_m_rad);
            k[(i, i)] += c;
            k[(j, j)] += c;
            k[(i, j)] -= c;
            k[(j, i)] -= c;
        }
        for g in &self.mesh {
            // x = r_a phi_a - r_b phi_b: K += k0 g g^T with g = r_a e_a - r_b e_b.
            let (a, b) = (g.driver, g.driven);
            let (ra, rb, c) = (
                g.base_radius_driver_m,
                g.base_radius_driven_m,
                g.mean_stiffness_n_m,
            );
            k[(a, a)] += c * ra * ra;
            k[(b, b)] += c * rb * rb;
            k[(a, b)] -= c * ra * rb;
            k[(b, a)] -= c * ra * rb;
        }
        (m, k)
    }

    /// The modes at mean mesh stiffness, lowest first. A mode is rigid when its omega^2 is
    /// below 1e-9 of the largest (round-off of the eigensolver), and its frequency is then 0.
    pub fn modes(&self) -> Result<Vec<Mode>, TrainError> {
        self.validate()?;
        let (m, k) = self.matrices();
        let n = m.nrows();
        let s: Vec<f64> = (0..n).map(|i| 1.0 / m[(i, i)].sqrt()).collect();
        let a = DMatrix::from_fn(n, n, |i, j| s[i] * k[(i, j)] * s[j]);
        let eig = SymmetricEigen::new(a);
        let largest = eig.eigenvalues.iter().fold(0.0_f64, |x, &l| x.max(l.abs()));
        let mut modes: Vec<Mode> = (0..n)
            .map(|c| {
                let lambda = eig.eigenvalues[c];
                let rigid = lambda.abs() <= 1e-9 * largest.max(f64::MIN_POSITIVE);
                let shape = (0..n).map(|i| s[i] * eig.eigenvectors[(i, c)]).collect();
                Mode {
                    frequency_hz: if rigid {
                        0.0
                    } else {
                        lambda.max(0.0).sqrt() / (2.0 * PI)
                    },
                    rigid,
                    shape,
                }
            })
            .collect();
        modes.sort_by(|x, y| x.frequency_hz.total_cmp(&y.frequency_hz));
        Ok(modes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's pair as a train: one rigid mode and one elastic mode at the pair's
    /// f_n = sqrt(k0 / m_e) / 2 pi (2716.86 Hz, `Derived::natural_frequency_hz`), to 1e-12.
    #[test]
    fn a_pair_is_the_pair() {
        let cfg = Config::default();
        let modes = Train::from_pair(&cfg).modes().unwrap();
        assert_eq!(modes.len(), 2);
        assert!(modes[0].rigid && modes[0].frequency_hz == 0.0);
        let f_n = cfg.derived().natural_frequency_hz;
        assert!(
            (modes[1].frequency_hz - f_n).abs() < 1e-12 * f_n,
            "{} vs {f_n}",
            modes[1].frequency_hz
        );
        // The rigid mode turns both gears together: r1 phi1 = r2 phi2 (x = 0).
        let v = &modes[0].shape;
        let r = cfg.gear.base_radius_pinion_m;
        assert!((r * v[0] - r * v[1]).abs() < 1e-9 * v[0].abs());
    }

    /// Two inertias on a shaft: omega^2 = k (1/J1 + 1/J2). A free-free chain of three equal
    /// inertias J on equal shafts k: omega^2 = 0, k/J, 3 k/J (closed forms).
    #[test]
    fn chains_match_closed_forms() {
        let body = |j: f64| Body {
            name: String::new(),
            inertia_kg_m2: j,
        };
        let shaft = |from, to, k| Shaft {
            from,
            to,
            stiffness_n_m_rad: k,
            damping_n_m_s_rad: 0.0,
        };
        let t = Train {
            body: vec![body(0.2), body(0.05)],
            shaft: vec![shaft(0, 1, 3.0e4)],
            mesh: vec![],
        };
        let m = t.modes().unwrap();
        let want = (3.0e4_f64 * (1.0 / 0.2 + 1.0 / 0.05)).sqrt() / (2.0 * PI);
        assert!(m[0].rigid);
        assert!((m[1].frequency_hz - want).abs() < 1e-12 * want);
        let (j, k) = (0.01, 5.0e3);
        let t = Train {
            body: vec![body(j), body(j), body(j)],
            shaft: vec![shaft(0, 1, k), shaft(1, 2, k)],
            mesh: vec![],
        };
        let m = t.modes().unwrap();
        let f = |w2: f64| w2.sqrt() / (2.0 * PI);
        assert!(m[0].rigid);
        assert!((m[1].frequency_hz - f(k / j)).abs() < 1e-12 * f(k / j));
        assert!((m[2].frequency_hz - f(3.0 * k / j)).abs() < 1e-12 * f(3.0 * k / j));
        // Mode shapes are M-orthonormal.
        for a in &m {
            for b in &m {
                let dot: f64 = a.shape.iter().zip(&b.shape).map(|(x, y)| j * x * y).sum();
                let want = if std::ptr::eq(a, b) { 1.0 } else { 0.0 };
                assert!((dot - want).abs() < 1e-9, "{dot}");
            }
        }
    }

    /// Two disconnected stages have two rigid modes.
    #[test]
    fn disconnected_parts_are_rigid_modes() {
        let mut t = Train::from_pair(&Config::default());
        t.body.push(Body {
            name: "spare".into(),
            inertia_kg_m2: 1.0,
        });
        let m = t.modes().unwrap();
        assert_eq!(m.iter().filter(|m| m.rigid).count(), 2);
    }

    #[test]
    fn bad_elements_are_named() {
        let mut t = Train::from_pair(&Config::default());
        t.mesh[0].driven = 7;
        let e = t.modes().unwrap_err();
        assert_eq!(e.element, "train.mesh[1].driven");
        let mut t = Train::from_pair(&Config::default());
        t.body[1].inertia_kg_m2 = f64::NAN;
        assert_eq!(
            t.validate().unwrap_err().element,
            "train.body[2].inertia_kg_m2"
        );
        let t = Train::default();
        assert_eq!(t.validate().unwrap_err().element, "train.body");
    }
}
