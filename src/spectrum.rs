//! Amplitude spectra of sampled signals (rustfft), with a mesh-order axis.

use rustfft::{num_complex::Complex, FftPlanner};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Taper applied before the FFT.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Window {
    /// No taper: exact amplitudes for components periodic in the record.
    Rectangular,
    /// Hann taper (amplitudes corrected for its coherent gain of 1/2): less leakage.
    #[default]
    Hann,
}

/// A single-sided amplitude spectrum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Spectrum {
    /// Bin frequencies, Hz (bin 0 is DC).
    pub frequency_hz: Vec<f64>,
    /// Amplitude of a sinusoid at each bin (peak, not RMS), in the signal's unit; DC is the
    /// mean removed before the transform, so it is 0.
    pub amplitude: Vec<f64>,
}

impl Spectrum {
    /// Frequencies divided by the mesh frequency `f_m` (mesh orders).
    pub fn mesh_orders(&self, mesh_frequency_hz: f64) -> Vec<f64> {
        self.frequency_hz
            .iter()
            .map(|f| f / mesh_frequency_hz)
            .collect()
    }

    /// Frequency of the largest non-DC peak, refined by a parabola through its neighbours, Hz.
    /// `None` for fewer than 3 bins or a signal without any oscillation.
    pub fn dominant_frequency_hz(&self) -> Option<f64> {
        let a = &self.amplitude;
        if a.len() < 3 {
            return None;
        }
        let (i, &peak) = a
            .iter()
            .enumerate()
            .skip(1)
            .max_by(|x, y| x.1.total_cmp(y.1))?;
        if peak <= 0.0 || !peak.is_finite() {
            return None;
        }
        let df = self.frequency_hz[1] - self.frequency_hz[0];
        let mut f = self.frequency_hz[i];
        if i + 1 < a.len() {
            let (l, c, r) = (a[i - 1], a[i], a[i + 1]);
            let den = l - 2.0 * c + r;
            if den < 0.0 {
                f += 0.5 * (l - r) / den * df;
            }
        }
        Some(f)
    }
}

/// Amplitude spectrum of `samples` taken every `dt_s` seconds, mean removed.
pub fn amplitude_spectrum(samples: &[f64], dt_s: f64, window: Window) -> Spectrum {
    SpectrumWorkspace::default().spectrum(samples, dt_s, window)
}

/// Reusable FFT plans, taper and buffer, for many spectra of the same length.
pub struct SpectrumWorkspace {
    planner: FftPlanner<f64>,
    taper: Vec<f64>,
    taper_kind: Option<Window>,
    buf: Vec<Complex<f64>>,
}

impl Default for SpectrumWorkspace {
    fn default() -> Self {
        SpectrumWorkspace {
            planner: FftPlanner::new(),
            taper: Vec::new(),
            taper_kind: None,
            buf: Vec::new(),
        }
    }
}

impl std::fmt::Debug for SpectrumWorkspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SpectrumWorkspace")
            .field("len", &self.taper.len())
            .finish()
    }
}

impl SpectrumWorkspace {
    /// As [`amplitude_spectrum`], reusing plans, taper and buffer.
    pub fn spectrum(&mut self, samples: &[f64], dt_s: f64, window: Window) -> Spectrum {
        let n = samples.len();
        if n == 0 {
            return Spectrum {
                frequency_hz: vec![],
                amplitude: vec![],
            };
        }
        if self.taper.len() != n || self.taper_kind != Some(window) {
            self.taper = (0..n)
                .map(|i| match window {
                    Window::Rectangular => 1.0,
                    Window::Hann => 1.0 - (2.0 * PI * i as f64 / n as f64).cos(),
                })
                .collect();
            self.taper_kind = Some(window);
        }
        let mean = samples.iter().sum::<f64>() / n as f64;
        self.buf.clear();
        self.buf.extend(
            samples
                .iter()
                .zip(&self.taper)
                .map(|(&x, &w)| Complex::new((x - mean) * w, 0.0)),
        );
        self.planner.plan_fft_forward(n).process(&mut self.buf);
        let bins = n / 2 + 1;
        let df = 1.0 / (n as f64 * dt_s);
        let frequency_hz = (0..bins).map(|i| i as f64 * df).collect();
        let amplitude = self.buf[..bins]
            .iter()
            .enumerate()
            .map(|(i, z)| {
                let scale = if i == 0 || (n % 2 == 0 && i == n / 2) {
                    1.0
                } else {
                    2.0
                };
                scale * (z.re * z.re + z.im * z.im).sqrt() / n as f64
            })
            .collect();
        Spectrum {
            frequency_hz,
            amplitude,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sinusoid of amplitude A at an exact bin shows amplitude A there, with either window.
    #[test]
    fn sinusoid_amplitude_and_frequency() {
        let dt = 1e-4;
        let n = 10_000;
        let f = 250.0; // 250 cycles in the 1 s record: an exact bin
        let x: Vec<f64> = (0..n)
            .map(|i| 3.0 + 2.0 * (2.0 * PI * f * i as f64 * dt + 0.3).sin())
            .collect();
        for w in [Window::Rectangular, Window::Hann] {
            let s = amplitude_spectrum(&x, dt, w);
            let peak = s.dominant_frequency_hz().unwrap();
            assert!((peak - f).abs() < 1e-6, "{w:?} peak {peak}");
            let i = (f / (s.frequency_hz[1])).round() as usize;
            assert!(
                (s.amplitude[i] - 2.0).abs() < 1e-9,
                "{w:?} amp {}",
                s.amplitude[i]
            );
            assert!(s.amplitude[0].abs() < 1e-9);
        }
    }

    /// Off-bin frequencies are located by the parabolic refinement within a tenth of a bin.
    #[test]
    fn off_bin_peak_is_refined() {
        let dt = 1e-4;
        let n = 4000; // 2.5 Hz bins
        let f = 1234.56;
        let x: Vec<f64> = (0..n)
            .map(|i| (2.0 * PI * f * i as f64 * dt).cos())
            .collect();
        let s = amplitude_spectrum(&x, dt, Window::Hann);
        let peak = s.dominant_frequency_hz().unwrap();
        assert!((peak - f).abs() < 0.25, "peak {peak}");
    }
}
