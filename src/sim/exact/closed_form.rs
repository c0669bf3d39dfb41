//! Exact, event-driven propagation of the DTE equation.
//!
//! Between events the model is linear with constant coefficients: in contact (|x| > b) it is a
//! damped oscillator about `x_eq = +-b + F/k`, in separation (|x| <= b) a mass under constant
//! force with viscous damping (or none). Both have closed-form solutions, so the state is
//! carried exactly from event to event. The events are
//! - stiffness switches, at phases known from the stiffness table (including every extra
//!   crossing the truncated Fourier series creates), hence at known times for a given speed;
//! - backlash boundary crossings x = +-b, located on the closed-form solution: each piece is cut
//!   at the zeros of its velocity (closed form), between which x is monotone, so every crossing
//!   is bracketed (a graze is found unless it is an exact tangency) and refined by safeguarded
//!   Newton to round-off.
//!
//! Propagators over a whole stiffness segment and over one sample interval are cached per
//! (segment, contact side) for the current speed and force, so a steady sweep costs a 2 x 2
//! matrix product per segment and per sample when no crossing is possible (checked with the
//! energy bound of the damped oscillator).

/// Contact side or separation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Side {
    /// x < -b.
    Back,
    /// |x| <= b.
    Flight,
    /// x > b.
    Drive,
}

impl Side {
    pub(crate) fn of(x: f64, b: f64) -> Side {
        if x > b {
            Side::Drive
        } else if x < -b {
            Side::Back
        } else {
            Side::Flight
        }
    }
}

/// An affine map of the state (x, v): `m (x, v) + c`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Affine {
    pub(crate) m: [[f64; 2]; 2],
    pub(crate) c: [f64; 2],
}

impl Affine {
    /// The image of (x, v).
    #[inline(always)]
    pub(crate) fn apply(&self, x: f64, v: f64) -> (f64, f64) {
        (
            self.m[0][0] * x + self.m[0][1] * v + self.c[0],
            self.m[1][0] * x + self.m[1][1] * v + self.c[1],
        )
    }
}

/// The constant-coefficient dynamics of one (stiffness, side) piece.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Piece {
    side: Side,
    /// Equilibrium in contact, m.
    xeq: f64,
    /// c / (2 m), 1/s.
    alpha: f64,
    /// k / m, 1/s^2 (0 in flight).
    w0sq: f64,
    /// Damped frequency (underdamped) or sqrt(alpha^2 - w0^2) (overdamped), rad/s.
    w: f64,
    /// F / m, m/s^2 (flight only).
    acc: f64,
    /// Half backlash, m.
    b: f64,
}

const CRITICAL_TOL: f64 = 1e-12;

impl Piece {
    /// The dynamics of `m x'' + c x' + k beta(x) = F` on `side`.
    pub(crate) fn new(side: Side, k: f64, c: f64, inv_m: f64, force: f64, b: f64) -> Piece {
        let alpha = 0.5 * c * inv_m;
        match side {
            Side::Flight => Piece {
                side,
                xeq: 0.0,
                alpha,
                w0sq: 0.0,
                w: 0.0,
                acc: force * inv_m,
                b,
            },
            Side::Drive | Side::Back => {
                let w0sq = k * inv_m;
                let s = if side == Side::Drive { b } else { -b };
                let d = w0sq - alpha * alpha;
                Piece {
                    side,
                    xeq: s + force / k,
                    alpha,
                    w0sq,
                    w: d.abs().sqrt(),
                    acc: 0.0,
                    b,
                }
            }
        }
    }

    /// The contact equilibrium +-b + F/k, m (0 in flight).
    pub(crate) fn xeq(&self) -> f64 {
        self.xeq
    }

    fn underdamped(&self) -> bool {
        self.w0sq - self.alpha * self.alpha > CRITICAL_TOL * self.w0sq
    }

    fn overdamped(&self) -> bool {
        self.alpha * self.alpha - self.w0sq > CRITICAL_TOL * self.w0sq
    }

    /// The linear propagator over `t` in contact: (y, v) -> M (y, v) with y = x - xeq.
    pub(crate) fn contact_matrix(&self, t: f64) -> [[f64; 2]; 2] {
        let (a, w, w0sq) = (self.alpha, self.w, self.w0sq);
        let e = (-a * t).exp();
        let (c, s) = if self.underdamped() {
            let (sn, cs) = (w * t).sin_cos();
            (cs, sn / w)
        } else if self.overdamped() {
            ((w * t).cosh(), (w * t).sinh() / w)
        } else {
            (1.0, t)
        };
        [[e * (c + a * s), e * s], [-e * w0sq * s, e * (c - a * s)]]
    }

    /// The propagator over `t` (either sign) as an affine map of (x, v): exact, since each
    /// piece is linear.
    pub(crate) fn affine(&self, t: f64) -> Affine {
        match self.side {
            Side::Flight => {
                let g = 2.0 * self.alpha;
                if (g * t).abs() < 1e-8 {
                    Affine {
                        m: [[1.0, t - 0.5 * g * t * t], [0.0, 1.0 - g * t]],
                        c: [0.5 * self.acc * t * t, self.acc * t],
                    }
                } else {
                    let e = (-g * t).exp();
                    let vinf = self.acc / g;
                    let s = (1.0 - e) / g;
                    Affine {
                        m: [[1.0, s], [0.0, e]],
                        c: [vinf * (t - s), vinf * (1.0 - e)],
                    }
                }
            }
            _ => {
                let m = self.contact_matrix(t);
                let xeq = self.xeq;
                Affine {
                    m,
                    c: [xeq - m[0][0] * xeq, -m[1][0] * xeq],
                }
            }
        }
    }

    /// State after `t` from (x, v).
    pub(crate) fn propagate(&self, x: f64, v: f64, t: f64) -> (f64, f64) {
        match self.side {
            Side::Flight => {
                let g = 2.0 * self.alpha; // c / m
                if g * t < 1e-8 {
                    // Series of the exponential forms (c -> 0 limit included).
                    let x1 = x + v * t + 0.5 * (self.acc - g * v) * t * t;
                    let v1 = v + (self.acc - g * v) * t;
                    (x1, v1)
                } else {
                    let e = (-g * t).exp();
                    let vinf = self.acc / g;
                    let v1 = vinf + (v - vinf) * e;
                    let x1 = x + vinf * t + (v - vinf) * (1.0 - e) / g;
                    (x1, v1)
                }
            }
            _ => {
                let m = self.contact_matrix(t);
                let y = x - self.xeq;
                (
                    self.xeq + m[0][0] * y + m[0][1] * v,
                    m[1][0] * y + m[1][1] * v,
                )
            }
        }
    }

    /// Times in (0, t_end) where the velocity from (x, v) vanishes, ascending, into `out`.
    fn velocity_zeros(&self, x: f64, v: f64, t_end: f64, out: &mut Vec<f64>) {
        out.clear();
        match self.side {
            Side::Flight => {
                let g = 2.0 * self.alpha;
                let t = if g > 0.0 {
                    let vinf = self.acc / g;
                    // v(t) = vinf + (v - vinf) e^{-g t} = 0
                    let r = -vinf / (v - vinf);
                    if r > 0.0 && r < 1.0 {
                        -r.ln() / g
                    } else {
                        f64::NAN
                    }
                } else if self.acc != 0.0 {
                    -v / self.acc
                } else {
                    f64::NAN
                };
                if t > 0.0 && t < t_end {
                    out.push(t);
                }
            }
            _ => {
                let y = x - self.xeq;
                let d = self.w0sq * y + self.alpha * v;
                if self.underdamped() {
                    // v(t) = e^{-a t} (v cos(w t) - d/w sin(w t)) = e^{-a t} R cos(w t + phi)
                    let phi = (d / self.w).atan2(v);
                    let mut theta = std::f64::consts::FRAC_PI_2 - phi;
                    theta = theta.rem_euclid(std::f64::consts::PI);
                    if theta == 0.0 {
                        theta = std::f64::consts::PI;
                    }
                    let mut t = theta / self.w;
                    while t < t_end {
                        out.push(t);
                        t += std::f64::consts::PI / self.w;
                        if out.len() > 100_000 {
                            break;
                        }
                    }
                } else if self.overdamped() {
                    // v(t) = e^{-a t} (v cosh(w t) - d/w sinh(w t)): tanh(w t) = v w / d
                    let r = v * self.w / d;
                    if r > 0.0 && r < 1.0 {
                        let t = r.atanh() / self.w;
                        if t < t_end {
                            out.push(t);
                        }
                    }
                } else {
                    // critical: v(t) = e^{-a t} (v - d t)
                    if d != 0.0 {
                        let t = v / d;
                        if t > 0.0 && t < t_end {
                            out.push(t);
                        }
                    }
                }
            }
        }
    }

    /// Whether no boundary can be reached from (x, v) at any time: the energy of the damped
    /// oscillator never grows, so |x - xeq| stays below sqrt(y^2 + v^2 / w0^2).
    pub(crate) fn surely_stays(&self, x: f64, v: f64) -> bool {
        match self.side {
            Side::Flight => false,
            Side::Drive => {
                let y = x - self.xeq;
                let amp2 = y * y + v * v / self.w0sq;
                let gap = self.xeq - self.b;
                gap > 0.0 && amp2 < gap * gap * (1.0 - 1e-12)
            }
            Side::Back => {
                let y = x - self.xeq;
                let amp2 = y * y + v * v / self.w0sq;
                let gap = -self.b - self.xeq;
                gap > 0.0 && amp2 < gap * gap * (1.0 - 1e-12)
            }
        }
    }

    /// The first boundary crossing within (0, t_end] from (x, v): its time and the side
    /// entered. `zeros` is scratch space.
    #[cfg(test)]
    pub(crate) fn first_crossing(
        &self,
        x: f64,
        v: f64,
        t_end: f64,
        zeros: &mut Vec<f64>,
    ) -> Option<(f64, Side)> {
        let (x1, v1) = self.propagate(x, v, t_end);
        self.first_crossing_to(x, v, t_end, x1, v1, zeros)
    }

    /// As [`Piece::first_crossing`], given the state (x1, v1) at `t_end`. When the velocity can
    /// vanish at most once in the interval (always in flight and when overdamped; when
    /// underdamped if the interval is shorter than half a damped period) and has the same sign
    /// at both ends, x is monotone and only the end state needs checking.
    pub(crate) fn first_crossing_to(
        &self,
        x: f64,
        v: f64,
        t_end: f64,
        x1: f64,
        v1: f64,
        zeros: &mut Vec<f64>,
    ) -> Option<(f64, Side)> {
        if self.surely_stays(x, v) {
            return None;
        }
        let at_most_one_zero = match self.side {
            Side::Flight => true,
            _ => !self.underdamped() || t_end * self.w < std::f64::consts::PI,
        };
        if at_most_one_zero && (v > 0.0) == (v1 > 0.0) && (v < 0.0) == (v1 < 0.0) {
            let (level, side) = match self.side {
                Side::Drive if x1 <= self.b => (self.b, Side::Flight),
                Side::Back if x1 >= -self.b => (-self.b, Side::Flight),
                Side::Flight if x1 > self.b => (self.b, Side::Drive),
                Side::Flight if x1 < -self.b => (-self.b, Side::Back),
                _ => return None,
            };
            return Some((self.refine(x, v, level, (0.0, x), (t_end, x1)), side));
        }
        self.velocity_zeros(x, v, t_end, zeros);
        let (mut t_prev, mut x_prev) = (0.0, x);
        for &t_next in zeros.iter().chain(std::iter::once(&t_end)) {
            let x_next = if t_next == t_end {
                x1
            } else {
                self.propagate(x, v, t_next).0
            };
            // x is monotone on [t_prev, t_next]: the side is left in it iff it is left at its
            // end (the start is still inside).
            let hit = match self.side {
                Side::Drive => (x_next <= self.b).then_some((self.b, Side::Flight)),
                Side::Back => (x_next >= -self.b).then_some((-self.b, Side::Flight)),
                Side::Flight => {
                    if x_next > self.b {
                        Some((self.b, Side::Drive))
                    } else if x_next < -self.b {
                        Some((-self.b, Side::Back))
                    } else {
                        None
                    }
                }
            };
            if let Some((level, side)) = hit {
                return Some((
                    self.refine(x, v, level, (t_prev, x_prev), (t_next, x_next)),
                    side,
                ));
            }
            t_prev = t_next;
            x_prev = x_next;
        }
        None
    }

    /// The state on the boundary of `side`, snapped just inside it (one ulp), so that
    /// [`Side::of`] agrees with the side entered.
    pub(crate) fn snap(x: f64, b: f64, side: Side) -> f64 {
        match side {
            Side::Drive => b.next_up(),
            Side::Back => (-b).next_down(),
            Side::Flight => x.clamp(-b, b),
        }
    }

    /// The root of x(t) = level in [lo, hi], where x is monotone and changes sign: Newton
    /// steps kept inside the bracket, bisection when a step would leave it.
    /// `lo` and `hi` are (time, x) at the bracket's ends.
    fn refine(&self, x0: f64, v0: f64, level: f64, lo: (f64, f64), hi: (f64, f64)) -> f64 {
        let (mut g_lo, mut g_hi) = (lo.1 - level, hi.1 - level);
        let (mut lo, mut hi) = (lo.0, hi.0);
        if g_hi == 0.0 {
            return hi;
        }
        let rising = g_lo < 0.0;
        // Start from the secant of the bracket, then Newton steps (the derivative is the
        // velocity, which the closed form gives for free), kept inside the bracket.
        let mut t = lo + (hi - lo) * (g_lo / (g_lo - g_hi)).clamp(0.0, 1.0);
        for _ in 0..100 {
            let (x, v) = self.propagate(x0, v0, t);
            let g = x - level;
            // Within a few ulps of the boundary is the root: the state is snapped onto it.
            if g.abs() <= 4.0 * f64::EPSILON * level.abs() {
                return t;
            }
            if (g < 0.0) == rising {
                lo = t;
                g_lo = g;
            } else {
                hi = t;
                g_hi = g;
            }
            let newton = if v != 0.0 { t - g / v } else { f64::NAN };
            let next = if newton > lo && newton < hi {
                newton
            } else {
                lo + (hi - lo) * (g_lo / (g_lo - g_hi)).clamp(0.25, 0.75)
            };
            if (next - t).abs() <= 2.0 * f64::EPSILON * t.abs()
                || hi - lo <= 2.0 * f64::EPSILON * hi
            {
                return if (next - t).abs() <= 2.0 * f64::EPSILON * t.abs() {
                    next.clamp(lo, hi)
                } else {
                    hi
                };
            }
            t = next;
        }
        hi
    }
}

/// Longest steady-state period, in mesh cycles, that [`CycleWatch`] recognises.
pub(crate) const MAX_STEADY_PERIOD: usize = 4;

/// How closely a steady state repeats, relative to the size of the state, before the rest of a
/// discarded transient is skipped: a few tens of ulps.
pub(crate) const STEADY_TOL: f64 = 1e-14;

/// Watches the state at the start of successive mesh cycles for a periodic steady state.
///
/// Over one mesh cycle the exact solver is a fixed map of the state (the same pieces in the same
/// order, at a fixed speed and force). Once the state at a cycle start repeats the one `p`
/// cycles earlier to [`STEADY_TOL`] for `2 p` cycles running, the motion is a period-`p` orbit
/// to within round-off, and whole multiples of `p` cycles leave it unchanged: a transient that
/// nobody samples can then jump over them. Quasi-periodic and chaotic motion never repeats, so
/// it is never skipped.
#[derive(Debug, Clone)]
pub(crate) struct CycleWatch {
    ring: [[f64; 2]; MAX_STEADY_PERIOD + 1],
    pushed: usize,
    streak: [usize; MAX_STEADY_PERIOD + 1],
    b: f64,
    omega: f64,
}

impl CycleWatch {
    /// A watch for a model with half backlash `b` whose fastest natural angular frequency is
    /// `omega` (it scales velocities to displacements).
    pub(crate) fn new(b: f64, omega: f64) -> CycleWatch {
        CycleWatch {
            ring: [[0.0; 2]; MAX_STEADY_PERIOD + 1],
            pushed: 0,
            streak: [0; MAX_STEADY_PERIOD + 1],
            b,
            omega,
        }
    }

    /// Records the state at the start of a mesh cycle. Returns the period, in cycles, once the
    /// motion has settled on a periodic orbit.
    pub(crate) fn push(&mut self, x: f64, v: f64) -> Option<usize> {
        let n = self.pushed;
        let scale = x.abs().max(self.b).max(v.abs() / self.omega);
        let (tol_x, tol_v) = (STEADY_TOL * scale, STEADY_TOL * scale * self.omega);
        let mut found = None;
        for p in 1..=MAX_STEADY_PERIOD.min(n) {
            let [x_old, v_old] = self.ring[(n - p) % (MAX_STEADY_PERIOD + 1)];
            if (x - x_old).abs() <= tol_x && (v - v_old).abs() <= tol_v {
                self.streak[p] += 1;
            } else {
                self.streak[p] = 0;
            }
            if found.is_none() && self.streak[p] >= 2 * p {
                found = Some(p);
            }
        }
        self.ring[n % (MAX_STEADY_PERIOD + 1)] = [x, v];
        self.pushed += 1;
        found
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contact() -> Piece {
        // The reference mesh: m_e = 1.5858 kg, k0 = 462.1e6 N/m, c = 2679.8 N s/m.
        Piece::new(Side::Drive, 462.1e6, 2679.8, 1.0 / 1.5858, 2128.6, 200e-6)
    }

    /// The closed form satisfies the ODE: its RK5 integration at a tiny step agrees to 1e-12.
    #[test]
    fn closed_form_matches_integration() {
        use crate::rk5::{dp5_step, System};
        struct Ode(f64, f64, f64, f64, f64);
        impl System<2> for Ode {
            fn rhs(&mut self, _: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
                let (k, c, inv_m, f, b) = (self.0, self.1, self.2, self.3, self.4);
                let beta = if y[0] > b {
                    y[0] - b
                } else if y[0] < -b {
                    y[0] + b
                } else {
                    0.0
                };
                dy[0] = y[1];
                dy[1] = (f - k * beta - c * y[1]) * inv_m;
            }
        }
        for (side, k, c, x0, v0) in [
            (Side::Drive, 462.1e6, 2679.8, 204e-6, 0.02),
            (Side::Drive, 462.1e6, 60_000.0, 204e-6, 0.02), // overdamped
            (Side::Back, 300e6, 100.0, -204e-6, -0.01),
            (Side::Flight, 0.0, 2679.8, 0.0, 0.1),
            (Side::Flight, 0.0, 0.0, 0.0, -0.1),
        ] {
            let p = Piece::new(side, k, c, 1.0 / 1.5858, 2128.6, 200e-6);
            let t = 2e-5;
            let (x1, v1) = p.propagate(x0, v0, t);
            let mut y = [x0, v0];
            let mut ode = Ode(k, c, 1.0 / 1.5858, 2128.6, 200e-6);
            for _ in 0..1000 {
                dp5_step(&mut ode, &mut y, t / 1000.0);
            }
            assert!((x1 - y[0]).abs() < 1e-15, "{side:?}: x {x1} vs {}", y[0]);
            assert!(
                (v1 - y[1]).abs() < 1e-11 * v0.abs().max(1e-3),
                "{side:?}: v {v1} vs {}",
                y[1]
            );
        }
    }

    /// Crossings are found where the closed form reaches the boundary, to round-off, including
    /// a near-graze; a trajectory that stays in contact has none.
    #[test]
    fn crossings_are_bracketed_and_refined() {
        let p = contact();
        let mut z = Vec::new();
        // From equilibrium + 1 µm at rest: amplitude 1 µm < xeq - b = 4.6 µm: stays.
        assert!(p.first_crossing(p.xeq + 1e-6, 0.0, 1.0, &mut z).is_none());
        // A large downward velocity leaves contact.
        let (t, side) = p.first_crossing(p.xeq, -0.5, 1e-3, &mut z).unwrap();
        assert_eq!(side, Side::Flight);
        let (x, _) = p.propagate(p.xeq, -0.5, t);
        assert!((x - 200e-6).abs() < 1e-18, "x at crossing {x}");
        // A graze: 1e-16 m above b, moving down at 1 µm/s against F/m = 1342 m/s^2: it dips
        // 3.7e-16 m, so below b by 2.7e-16 m for about a nanosecond, and is found.
        let (x0, v0) = (200e-6 + 1e-16, -1e-6);
        let (t, side) = p.first_crossing(x0, v0, 1e-3, &mut z).unwrap();
        assert_eq!(side, Side::Flight);
        assert!(t > 0.0 && t < 7.5e-10, "graze at {t}");
        let (x, _) = p.propagate(x0, v0, t);
        assert!((x - 200e-6).abs() < 1e-19, "{x}");
        // Flight from the drive boundary upward... falls back: the force pushes x up to b.
        let f = Piece::new(Side::Flight, 0.0, 2679.8, 1.0 / 1.5858, 2128.6, 200e-6);
        let (t, side) = f.first_crossing(200e-6, -0.05, 1e-2, &mut z).unwrap();
        assert_eq!(side, Side::Drive);
        let (x, v) = f.propagate(200e-6, -0.05, t);
        assert!((x - 200e-6).abs() < 1e-18 && v > 0.0);
    }

    /// The affine form of a piece is its propagator (to round-off), for either sign of t, and
    /// forward then backward is the identity.
    #[test]
    fn affine_maps_are_the_propagators() {
        for p in [
            contact(),
            Piece::new(Side::Back, 300e6, 100.0, 1.0 / 1.5858, 2128.6, 200e-6),
            Piece::new(Side::Flight, 0.0, 2679.8, 1.0 / 1.5858, 2128.6, 200e-6),
            Piece::new(Side::Flight, 0.0, 0.0, 1.0 / 1.5858, 2128.6, 200e-6),
        ] {
            let (x0, v0) = (201e-6, -0.02);
            for t in [1e-5, 3.7e-4] {
                let (x1, v1) = p.affine(t).apply(x0, v0);
                let (xp, vp) = p.propagate(x0, v0, t);
                assert!(
                    (x1 - xp).abs() < 1e-18 && (v1 - vp).abs() < 1e-14,
                    "{p:?} {t}"
                );
                let (xb, vb) = p.affine(-t).apply(x1, v1);
                assert!(
                    (xb - x0).abs() < 1e-18 && (vb - v0).abs() < 1e-14,
                    "{p:?} -{t}"
                );
            }
        }
    }

    /// The watch reports a period-1 orbit once successive cycle starts repeat, a period-2
    /// orbit when only every other one does, and nothing for motion that never repeats or
    /// repeats once by chance.
    #[test]
    fn cycle_watch_recognises_periodic_states_only() {
        let (b, omega) = (200e-6, 2e4);
        // Converging geometrically onto (x*, v*) with multiplier 0.5: the repetition falls
        // below 1e-14 of 2e-4 after about 35 cycles, and is confirmed on the next.
        let mut w = CycleWatch::new(b, omega);
        let found = (0..200).find_map(|n| {
            let d = 1e-6 * 0.5f64.powi(n);
            w.push(2.1e-4 + d, 0.01 + omega * d).map(|p| (n, p))
        });
        let (n, p) = found.expect("period 1 found");
        assert_eq!(p, 1);
        assert!((30..50).contains(&n), "after {n} cycles");
        // Alternating between two states, converging: period 2.
        let mut w = CycleWatch::new(b, omega);
        let found = (0..200).find_map(|n| {
            let d = 1e-6 * 0.5f64.powi(n);
            let s = if n % 2 == 0 { 1.0 } else { -1.0 };
            w.push(2.1e-4 + s * 3e-6 + d, 0.0).map(|p| (n, p))
        });
        assert_eq!(found.map(|f| f.1), Some(2));
        // Quasi-periodic: a rotation by an irrational angle never repeats.
        let mut w = CycleWatch::new(b, omega);
        for n in 0..10_000 {
            let a = n as f64 * std::f64::consts::SQRT_2;
            assert!(w.push(2.1e-4 + 1e-6 * a.cos(), 0.02 * a.sin()).is_none());
        }
        // One chance repetition is not a steady state.
        let mut w = CycleWatch::new(b, omega);
        for x in [2.1e-4, 2.2e-4, 2.2e-4, 2.3e-4, 2.4e-4] {
            assert!(w.push(x, 0.0).is_none());
        }
    }
}
