//! Judging: an assertion's statistic over its window of the recorded samples, and its verdict.
//!
//! Invariant: no verdict on a signal that is not there, and a non-finite sample in a window
//! fails the assertion, naming the first such time.

use super::{runup, Assertion, Stat, Verdict};

impl Verdict {
    /// `dte max over [0, 1] s: measured 2e-6, expected <= 1e-6`, and why it failed whatever
    /// the expectation when it did (`; non-finite sample (NaN) at t = 0.5 s`).
    pub fn describe(&self) -> String {
        let mut s = format!(
            "{}: measured {:e}, expected {}",
            self.what, self.measured, self.expected
        );
        if let Some(n) = &self.note {
            s += "; ";
            s += n;
        }
        s
    }
}

impl Assertion {
    /// `dte ac_rms over [0.3, 0.4] s`.
    pub fn what(&self) -> String {
        format!(
            "{} {} over [{}, {}] s",
            self.signal,
            self.stat.name(),
            self.window.0,
            self.window.1
        )
    }

    /// The verdict on a run: `time` and `values` the samples of the signal, `diverged` whether
    /// the run ended early, `teeth` and `speed` (rad/s samples) for the dominant order.
    pub fn judge(
        &self,
        time: &[f64],
        values: &[f64],
        speed: &[f64],
        teeth: f64,
        diverged: bool,
    ) -> Verdict {
        let (t0, t1) = self.window;
        let eps = 1e-9 * t1.abs().max(1.0);
        let idx: Vec<usize> = (0..time.len())
            .filter(|&k| time[k] >= t0 - eps && time[k] <= t1 + eps)
            .collect();
        let x: Vec<f64> = idx.iter().map(|&k| values[k]).collect();
        let n = x.len() as f64;
        // Any non-finite sample in the window fails the assertion (a statistic that skipped
        // it, as a max or min fold does, would judge a signal that is not there); the whole
        // run for `no_divergence`.
        let bad = if self.stat == Stat::NoDivergence {
            values.iter().position(|v| !v.is_finite())
        } else {
            idx.iter().copied().find(|&k| !values[k].is_finite())
        };
        let mut note = bad.map(|k| {
            format!(
                "non-finite sample ({}) at t = {} s",
                values[k],
                crate::schema::fmt_number(time.get(k).copied().unwrap_or(f64::NAN))
            )
        });
        if note.is_none() && x.is_empty() && self.stat != Stat::NoDivergence {
            note = Some("no sample in the window".into());
        }
        let mean = x.iter().sum::<f64>() / n;
        let measured = if self.stat == Stat::NoDivergence {
            if !diverged && values.iter().all(|v| v.is_finite()) {
                1.0
            } else {
                0.0
            }
        } else if x.is_empty() {
            f64::NAN
        } else {
            match self.stat {
                Stat::Max => x.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                Stat::Min => x.iter().copied().fold(f64::INFINITY, f64::min),
                Stat::Mean => mean,
                Stat::Rms => (x.iter().map(|v| v * v).sum::<f64>() / n).sqrt(),
                Stat::AcRms => (x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n).sqrt(),
                Stat::P2p => {
                    x.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                        - x.iter().copied().fold(f64::INFINITY, f64::min)
                }
                Stat::ContactLossFraction => x.iter().filter(|v| **v != 1.0).count() as f64 / n,
                Stat::SettlingTime => {
                    let (lo, hi) = self.band.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                    match x.iter().rposition(|v| !(*v >= lo && *v <= hi)) {
                        None => 0.0,
                        Some(k) if k + 1 == x.len() => {
                            note.get_or_insert_with(|| {
                                format!(
                                    "never settles: outside the band at the window's end ({})",
                                    crate::schema::fmt_number(x[k])
                                )
                            });
                            f64::INFINITY
                        }
                        Some(k) => time[idx[k + 1]] - t0,
                    }
                }
                Stat::DominantOrder => {
                    let dt = if idx.len() > 1 {
                        time[idx[1]] - time[idx[0]]
                    } else {
                        f64::NAN
                    };
                    let w: f64 = idx.iter().map(|&k| speed[k]).sum::<f64>() / n;
                    let fm = teeth * w / std::f64::consts::TAU;
                    let s =
                        crate::spectrum::amplitude_spectrum(&x, dt, crate::spectrum::Window::Hann);
                    match s.dominant_frequency_hz() {
                        Some(f) if fm > 0.0 => f / fm,
                        _ => f64::NAN,
                    }
                }
                Stat::JumpRpm => {
                    let t: Vec<f64> = idx.iter().map(|&k| time[k]).collect();
                    let w: Vec<f64> = idx.iter().map(|&k| speed[k]).collect();
                    let tr = runup::order_track(&t, &x, &w, teeth, &[], runup::BLOCK_CYCLES);
                    runup::jump(&tr, runup::JUMP_RATIO).map_or(f64::NAN, |j| j.0)
                }
                Stat::Reference => match &self.reference {
                    Some(r) => {
                        let ex: Vec<f64> = idx
                            .iter()
                            .filter_map(|&k| r.excess(time[k], values[k]))
                            .collect();
                        if ex.is_empty() {
                            note.get_or_insert_with(|| {
                                "no sample of the window lies in the reference's time range".into()
                            });
                            f64::NAN
                        } else {
                            ex.into_iter().fold(0.0, f64::max)
                        }
                    }
                    None => f64::NAN,
                },
                Stat::NoDivergence => unreachable!("handled above"),
            }
        };
        let expected = match &self.reference {
            Some(r) => format!(
                "0 (inside the reference's tube: +- {:e} + {:e} |ref|, +- {} s)",
                r.abs, r.rel, r.shift_s
            ),
            None => self.check.describe(),
        };
        Verdict {
            what: self.what(),
            measured,
            expected,
            pass: note.is_none() && measured.is_finite() && self.check.passes(measured),
            line: self.line,
            note,
        }
    }
}
