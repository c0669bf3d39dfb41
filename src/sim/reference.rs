//! The reference mode, for checking the paper's method: RK5 sub-steps of `step /
//! reference_substeps`, cut exactly at every stiffness switch and at every backlash crossing
//! (located by bisection), so that no sub-step straddles a discontinuity.

use super::Core;

impl Core {
    /// Reference integration over `dt`: RK5 sub-steps of `step / reference_substeps`, cut at
    /// every stiffness switch and at every crossing of a backlash boundary x = +-b, so that
    /// each sub-step sees a smooth right-hand side.
    pub(super) fn advance_reference(&mut self, dt: f64) {
        let n_sub = self.model.config().solver.reference_substeps;
        let h_max = self.step_s() / f64::from(n_sub);
        let b = self.model.half_backlash_m();
        let region = |x: f64| (x > b) as i8 - (x < -b) as i8;
        let mut remaining = dt;
        while remaining > h_max * 1e-12 && self.state.dte_m.is_finite() {
            let mut h = remaining.min(h_max);
            // Cut at the end of the current stiffness segment (in the direction of travel),
            // landing exactly on the switch phase.
            let seg = self.current_segment();
            let mut phase_end = self.state.mesh_phase + self.fm * h;
            if self.fm > 0.0 && (seg.end - self.state.mesh_phase) / self.fm <= h {
                h = (seg.end - self.state.mesh_phase) / self.fm;
                phase_end = seg.end;
            } else if self.fm < 0.0 && (self.state.mesh_phase - seg.start) / -self.fm <= h {
                h = (self.state.mesh_phase - seg.start) / -self.fm;
                phase_end = seg.start - 1e-15;
            }
            let r0 = region(self.state.dte_m);
            let start = (self.state, self.hint);
            self.rk5_substep_in_segment(h, phase_end);
            if region(self.state.dte_m) != r0 {
                // Bisect for the step that ends on the boundary: lo stays in r0, hi leaves it.
                let (mut lo, mut hi) = (0.0, h);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    (self.state, self.hint) = start;
                    self.rk5_substep_in_segment(mid, self.state.mesh_phase + self.fm * mid);
                    if region(self.state.dte_m) == r0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                (self.state, self.hint) = start;
                let end = if hi == h {
                    phase_end
                } else {
                    self.state.mesh_phase + self.fm * hi
                };
                self.rk5_substep_in_segment(hi, end);
                h = hi;
            }
            remaining -= h;
        }
    }
}
