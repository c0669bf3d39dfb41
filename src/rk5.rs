//! Fixed-step fifth-order Runge-Kutta (Dormand-Prince 5(4), fifth-order weights).
//!
//! A [`System`] writes its right-hand side into an out-parameter; [`dp5_step`] allocates
//! nothing. The stage offsets `c_i h` are passed to the system, so time-varying coefficients
//! (the mesh phase) are evaluated at the right instant of each stage.

use nalgebra::{DMatrix, DVector};

/// A first-order ODE system `y' = f(t0 + tau, y)` of dimension `N`.
pub trait System<const N: usize> {
    /// Writes `f(t0 + tau, y)` into `dy`; `tau` is the offset from the start of the step, s.
    fn rhs(&mut self, tau: f64, y: &[f64; N], dy: &mut [f64; N]);
}

// Dormand & Prince (1980), "A family of embedded Runge-Kutta formulae", Table 2 (RK5(4)7M).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;

/// The stage nodes as fractions of the step: stage `i` (1 to 6) of a step of length `h` is
/// evaluated `STAGE_NODES[i - 1] * h` into it, as [`dp5_step`] and [`dp5_step_dyn`] pass it.
pub const STAGE_NODES: [f64; 6] = [0.0, C2, C3, C4, C5, 1.0];

const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;

/// Advances `y` by one step `h` of the fifth-order Dormand-Prince formula (six evaluations).
#[inline(always)]
pub fn dp5_step<const N: usize, S: System<N>>(sys: &mut S, y: &mut [f64; N], h: f64) {
    let mut k1 = [0.0; N];
    let mut k2 = [0.0; N];
    let mut k3 = [0.0; N];
    let mut k4 = [0.0; N];
    let mut k5 = [0.0; N];
    let mut k6 = [0.0; N];
    let mut t = [0.0; N];
    sys.rhs(0.0, y, &mut k1);
    for i in 0..N {
        t[i] = y[i] + h * A21 * k1[i];
    }
    sys.rhs(C2 * h, &t, &mut k2);
    for i in 0..N {
        t[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
    }
    sys.rhs(C3 * h, &t, &mut k3);
    for i in 0..N {
        t[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
    }
    sys.rhs(C4 * h, &t, &mut k4);
    for i in 0..N {
        t[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
    }
    sys.rhs(C5 * h, &t, &mut k5);
    for i in 0..N {
        t[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
    }
    sys.rhs(h, &t, &mut k6);
    for i in 0..N {
        y[i] += h * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i]);
    }
}

/// A first-order ODE system of any dimension (a gear train's), for [`dp5_step_dyn`].
pub trait DynSystem {
    /// Writes `f(t0 + tau, y)` into `dy` (both of the system's dimension).
    fn rhs(&mut self, tau: f64, y: &[f64], dy: &mut [f64]);
}

/// Scratch of [`dp5_step_dyn`]: the six stage derivatives and the stage state.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Dp5Work {
    k: [Vec<f64>; 6],
    t: Vec<f64>,
}

/// As [`dp5_step`] for a system whose dimension is `y.len()`; `work` is resized as needed and
/// nothing is allocated once it has the size. The same formula, coefficient for coefficient.
pub fn dp5_step_dyn<S: DynSystem + ?Sized>(sys: &mut S, y: &mut [f64], h: f64, work: &mut Dp5Work) {
    let n = y.len();
    for k in work.k.iter_mut() {
        k.resize(n, 0.0);
    }
    work.t.resize(n, 0.0);
    let [k1, k2, k3, k4, k5, k6] = &mut work.k;
    let t = &mut work.t;
    sys.rhs(0.0, y, k1);
    for i in 0..n {
        t[i] = y[i] + h * A21 * k1[i];
    }
    sys.rhs(C2 * h, t, k2);
    for i in 0..n {
        t[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
    }
    sys.rhs(C3 * h, t, k3);
    for i in 0..n {
        t[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
    }
    sys.rhs(C4 * h, t, k4);
    for i in 0..n {
        t[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
    }
    sys.rhs(C5 * h, t, k5);
    for i in 0..n {
        t[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
    }
    sys.rhs(h, t, k6);
    for i in 0..n {
        y[i] += h * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i]);
    }
}

/// An affine map `y -> M y + v`.
pub type AffineMap = (DMatrix<f64>, DVector<f64>);

/// An affine RK5 step: its map `(M, g)` and the maps of its stages 2 to 6.
pub type AffineStep = (DMatrix<f64>, DVector<f64>, Vec<AffineMap>);

/// The fifth-order Dormand-Prince step of length `h` of the affine system `y' = A y + c`,
/// itself affine: `y1 = M y0 + g`. Also returns the stage states' maps `(S_i, s_i)` of stages
/// 2 to 6 (stage i is evaluated at `S_i y0 + s_i`), so a caller can check that every stage of a
/// step stays where the affine form holds. The same formula as [`dp5_step`], applied to the
/// maps instead of to one state (so the results agree to round-off).
pub fn dp5_affine(a: &DMatrix<f64>, c: &DVector<f64>, h: f64) -> AffineStep {
    dp5_affine_staged(&[(a, c); 6], h)
}

/// As [`dp5_affine`] for a system whose affine form changes within the step: stage `i`
/// (1 to 6, at `tau = 0, C2 h, C3 h, C4 h, C5 h, h`) evaluates `y' = A_i y + c_i` with
/// `(A_i, c_i) = systems[i - 1]` (a coefficient that switches at a known instant inside the
/// step, as a mesh stiffness does, gives each stage the value the six-stage step would see).
pub fn dp5_affine_staged(systems: &[(&DMatrix<f64>, &DVector<f64>); 6], h: f64) -> AffineStep {
    let n = systems[0].0.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let zero = DVector::<f64>::zeros(n);
    // k_i = A_i Y_i + c_i as the map (A_i S_i, A_i s_i + c_i).
    let k = |i: usize, s: &DMatrix<f64>, v: &DVector<f64>| {
        let (a, c) = systems[i];
        (a * s, a * v + c)
    };
    let (k1m, k1v) = k(0, &eye, &zero);
    let s2 = (&eye + &k1m * (h * A21), &k1v * (h * A21));
    let (k2m, k2v) = k(1, &s2.0, &s2.1);
    let s3 = (
        &eye + (&k1m * A31 + &k2m * A32) * h,
        (&k1v * A31 + &k2v * A32) * h,
    );
    let (k3m, k3v) = k(2, &s3.0, &s3.1);
    let s4 = (
        &eye + (&k1m * A41 + &k2m * A42 + &k3m * A43) * h,
        (&k1v * A41 + &k2v * A42 + &k3v * A43) * h,
    );
    let (k4m, k4v) = k(3, &s4.0, &s4.1);
    let s5 = (
        &eye + (&k1m * A51 + &k2m * A52 + &k3m * A53 + &k4m * A54) * h,
        (&k1v * A51 + &k2v * A52 + &k3v * A53 + &k4v * A54) * h,
    );
    let (k5m, k5v) = k(4, &s5.0, &s5.1);
    let s6 = (
        &eye + (&k1m * A61 + &k2m * A62 + &k3m * A63 + &k4m * A64 + &k5m * A65) * h,
        (&k1v * A61 + &k2v * A62 + &k3v * A63 + &k4v * A64 + &k5v * A65) * h,
    );
    let (k6m, k6v) = k(5, &s6.0, &s6.1);
    let m = &eye + (&k1m * B1 + &k3m * B3 + &k4m * B4 + &k5m * B5 + &k6m * B6) * h;
    let g = (&k1v * B1 + &k3v * B3 + &k4v * B4 + &k5v * B5 + &k6v * B6) * h;
    (m, g, vec![s2, s3, s4, s5, s6])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y'' + 2 zeta w y' + w^2 y = 0, a smooth problem with a closed-form solution.
    struct Oscillator {
        w: f64,
        zeta: f64,
    }
    impl System<2> for Oscillator {
        fn rhs(&mut self, _tau: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
            dy[0] = y[1];
            dy[1] = -2.0 * self.zeta * self.w * y[1] - self.w * self.w * y[0];
        }
    }

    fn error_at(h: f64) -> f64 {
        let (w, zeta) = (3.0, 0.1);
        let mut sys = Oscillator { w, zeta };
        let mut y = [1.0, 0.0];
        let t_end = 2.0;
        let n = (t_end / h).round() as usize;
        for _ in 0..n {
            dp5_step(&mut sys, &mut y, h);
        }
        let wd = w * (1.0 - zeta * zeta).sqrt();
        let exact =
            (-zeta * w * t_end).exp() * ((wd * t_end).cos() + zeta * w / wd * (wd * t_end).sin());
        (y[0] - exact).abs()
    }

    /// Observed order of the stepper on a smooth problem: halving h divides the global error
    /// by 2^5 (order 5 within 0.3).
    #[test]
    fn observed_order_is_five() {
        let e: Vec<f64> = [0.1, 0.05, 0.025].iter().map(|&h| error_at(h)).collect();
        for w in e.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(
                (order - 5.0).abs() < 0.3,
                "observed order {order} from {e:?}"
            );
        }
    }

    /// The affine step map is the six-stage step (reference: `dp5_step_dyn` on the same affine
    /// system), to round-off, for a damped 2-DOF system with a constant load.
    #[test]
    fn affine_map_is_the_step() {
        struct Affine(DMatrix<f64>, DVector<f64>);
        impl DynSystem for Affine {
            fn rhs(&mut self, _tau: f64, y: &[f64], dy: &mut [f64]) {
                let v = &self.0 * DVector::from_column_slice(y) + &self.1;
                dy.copy_from_slice(v.as_slice());
            }
        }
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, -3e6, 1e6, -40.0, 10.0, 2e6, -2e6, 20.0,
                -30.0,
            ],
        );
        let c = DVector::from_column_slice(&[0.0, 0.0, 5.0, -1.0]);
        let h = 2e-4;
        let (m, g, stages) = dp5_affine(&a, &c, h);
        assert_eq!(stages.len(), 5);
        let y0 = [1e-3, -2e-3, 0.3, -0.1];
        let mut y = y0;
        dp5_step_dyn(&mut Affine(a, c), &mut y, h, &mut Dp5Work::default());
        let want = &m * DVector::from_column_slice(&y0) + g;
        for i in 0..4 {
            assert!(
                (y[i] - want[i]).abs() <= 1e-13 * want.amax(),
                "{y:?} vs {want}"
            );
        }
    }
}
