//! Amplitude spectra of sampled signals (realfft over rustfft), with a mesh-order axis.

use realfft::{num_complex::Complex, RealFftPlanner};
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
        let df = match self.frequency_hz.get(1) {
            Some(f1) => f1 - self.frequency_hz[0],
            None => return None,
        };
        dominant_peak(&self.amplitude, df)
    }
}

/// The refined frequency of the largest non-DC amplitude, for bins `df` apart.
fn dominant_peak(a: &[f64], df: f64) -> Option<f64> {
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
    Some(refine_peak(i, a.len(), |j| a[j], df))
}

/// The frequency of bin `i` (of `bins`, `df` apart), moved to the vertex of the parabola through
/// the amplitudes `amp` of it and its neighbours when that is a maximum.
fn refine_peak(i: usize, bins: usize, amp: impl Fn(usize) -> f64, df: f64) -> f64 {
    let mut f = i as f64 * df;
    if i + 1 < bins {
        let (l, c, r) = (amp(i - 1), amp(i), amp(i + 1));
        let den = l - 2.0 * c + r;
        if den < 0.0 {
            f += 0.5 * (l - r) / den * df;
        }
    }
    f
}

/// The single-sided peak amplitude of bin `i` of an `n`-sample real FFT.
#[inline]
fn bin_amplitude(i: usize, z: Complex<f64>, n: usize) -> f64 {
    let scale = if i == 0 || (n % 2 == 0 && i == n / 2) {
        1.0
    } else {
        2.0
    };
    scale * (z.re * z.re + z.im * z.im).sqrt() / n as f64
}

/// The sum of `xs` over eight independent partial sums (one running sum is bound by the
/// latency of an addition).
fn sum(xs: &[f64]) -> f64 {
    let mut acc = [0.0; 8];
    let mut chunks = xs.chunks_exact(8);
    for c in &mut chunks {
        for (a, x) in acc.iter_mut().zip(c) {
            *a += x;
        }
    }
    acc.iter().sum::<f64>() + chunks.remainder().iter().sum::<f64>()
}

/// Amplitude spectrum of `samples` taken every `dt_s` seconds, mean removed.
pub fn amplitude_spectrum(samples: &[f64], dt_s: f64, window: Window) -> Spectrum {
    SpectrumWorkspace::default().spectrum(samples, dt_s, window)
}

/// Reusable real-input FFT plans, taper and buffers, for many spectra of the same length.
pub struct SpectrumWorkspace {
    planner: RealFftPlanner<f64>,
    taper: Vec<f64>,
    taper_kind: Option<Window>,
    input: Vec<f64>,
    output: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
    amplitude: Vec<f64>,
}

impl Default for SpectrumWorkspace {
    fn default() -> Self {
        SpectrumWorkspace {
            planner: RealFftPlanner::new(),
            taper: Vec::new(),
            taper_kind: None,
            input: Vec::new(),
            output: Vec::new(),
            scratch: Vec::new(),
            amplitude: Vec::new(),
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
    /// As [`amplitude_spectrum`], reusing plans, taper and buffers.
    pub fn spectrum(&mut self, samples: &[f64], dt_s: f64, window: Window) -> Spectrum {
        let n = samples.len();
        self.amplitudes(samples, window);
        let df = 1.0 / (n as f64 * dt_s);
        Spectrum {
            frequency_hz: (0..self.amplitude.len()).map(|i| i as f64 * df).collect(),
            amplitude: self.amplitude.clone(),
        }
    }

    /// The same as `self.spectrum(samples, dt_s, window).dominant_frequency_hz()`, without
    /// building the spectrum.
    pub fn dominant_frequency_hz(
        &mut self,
        samples: &[f64],
        dt_s: f64,
        window: Window,
    ) -> Option<f64> {
        let n = samples.len();
        let mean = self.transform(samples, window);
        let bins = &self.output;
        if bins.len() < 3 || !mean.is_finite() {
            return None;
        }
        let nyquist = if n % 2 == 0 { n / 2 } else { usize::MAX };
        let scale = |i: usize| if i == nyquist { 1.0 } else { 2.0 };
        // The largest amplitude is the largest scaled power: no square root per bin, and the
        // maximum over independent lanes. Ties go to the last bin, as in
        // `Spectrum::dominant_frequency_hz`.
        let power = |i: usize| {
            let z = bins[i];
            scale(i) * scale(i) * (z.re * z.re + z.im * z.im)
        };
        let interior = &bins[1..nyquist.min(bins.len())];
        // Per lane the largest |z|^2 and its last index, then the last of the lanes' best.
        let mut lanes = [(f64::NEG_INFINITY, 0usize); 4];
        let mut chunks = interior.chunks_exact(4);
        for (c_i, c) in (&mut chunks).enumerate() {
            for (l, (m, z)) in lanes.iter_mut().zip(c).enumerate() {
                let p = z.re * z.re + z.im * z.im;
                if p >= m.0 {
                    *m = (p, 1 + 4 * c_i + l);
                }
            }
        }
        let (mut best_p, mut best) = lanes.iter().fold((f64::NEG_INFINITY, 0), |a, &(p, i)| {
            if p > a.0 || (p == a.0 && i > a.1) {
                (p, i)
            } else {
                a
            }
        });
        // The lanes hold |z|^2 of two-sided bins: times 4. The rest (and Nyquist) one by one.
        best_p *= 4.0;
        for i in 1 + interior.len() - chunks.remainder().len()..bins.len() {
            let p = power(i);
            if p >= best_p {
                (best_p, best) = (p, i);
            }
        }
        if !(best_p > 0.0 && best_p.is_finite()) {
            return None;
        }
        let df = 1.0 / (n as f64 * dt_s);
        Some(refine_peak(
            best,
            bins.len(),
            |i| bin_amplitude(i, bins[i], n),
            df,
        ))
    }

    /// The single-sided amplitudes of `samples` (mean removed, tapered) into `self.amplitude`.
    fn amplitudes(&mut self, samples: &[f64], window: Window) {
        let n = samples.len();
        self.transform(samples, window);
        self.amplitude.clear();
        self.amplitude.extend(
            self.output
                .iter()
                .enumerate()
                .map(|(i, &z)| bin_amplitude(i, z, n)),
        );
    }

    /// The real FFT of `samples` (mean removed, tapered) into `self.output`: n / 2 + 1 bins,
    /// none for no samples. Returns the mean.
    fn transform(&mut self, samples: &[f64], window: Window) -> f64 {
        let n = samples.len();
        self.output.clear();
        if n == 0 {
            return 0.0;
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
        let fft = self.planner.plan_fft_forward(n);
        let mean = sum(samples) / n as f64;
        self.input.clear();
        self.input.extend(
            samples
                .iter()
                .zip(&self.taper)
                .map(|(&x, &w)| (x - mean) * w),
        );
        self.output.resize(n / 2 + 1, Complex::new(0.0, 0.0));
        self.scratch
            .resize(fft.get_scratch_len(), Complex::new(0.0, 0.0));
        // The lengths are the plan's own, so the transform cannot fail; a zero spectrum is
        // the fallback all the same.
        if fft
            .process_with_scratch(&mut self.input, &mut self.output, &mut self.scratch)
            .is_err()
        {
            self.output.fill(Complex::new(0.0, 0.0));
        }
        mean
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

    /// The workspace's dominant frequency (no spectrum built) is the spectrum's, for even and
    /// odd lengths, a peak at Nyquist, ties, and a signal without oscillation.
    #[test]
    fn dominant_frequency_without_the_spectrum() {
        let dt = 1e-4;
        let mut ws = SpectrumWorkspace::default();
        let signals: Vec<Vec<f64>> = vec![
            (0..4000)
                .map(|i| (2.0 * PI * 1234.56 * i as f64 * dt).cos() + 0.3 * (i as f64).sin())
                .collect(),
            (0..3999)
                .map(|i| (2.0 * PI * 777.0 * i as f64 * dt).sin())
                .collect(),
            (0..1000)
                .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
                .collect(),
            (0..1000).map(|_| 2.5).collect(),
            vec![1.0, 2.0],
        ];
        for (i, x) in signals.iter().enumerate() {
            for w in [Window::Rectangular, Window::Hann] {
                let full = ws.spectrum(x, dt, w).dominant_frequency_hz();
                let fast = ws.dominant_frequency_hz(x, dt, w);
                assert_eq!(full, fast, "signal {i}, {w:?}");
            }
        }
        let mut nan = signals[0].clone();
        nan[7] = f64::NAN;
        assert_eq!(ws.dominant_frequency_hz(&nan, dt, Window::Hann), None);
    }
}
