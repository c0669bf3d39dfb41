//! Run-up analysis: order tracking (the amplitude of each mesh order against speed) and the
//! speed at which the response jumps, from a record of a run-up or a coast-down.

/// Mesh cycles per block of the scenarios' order tracks and jump detection.
pub const BLOCK_CYCLES: f64 = 20.0;

/// Smallest change of the AC RMS between neighbouring blocks that counts as a jump.
pub const JUMP_RATIO: f64 = 1.5;

/// The order track of a record: per block of whole mesh cycles, the mean speed, the amplitude
/// of each asked order and the AC RMS.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderTrack {
    /// The orders tracked (multiples of the mesh frequency).
    pub orders: Vec<f64>,
    /// Mean input speed of each block, rpm.
    pub rpm: Vec<f64>,
    /// Amplitude of each order per block (`amplitude[block][order]`), in the signal's unit.
    pub amplitude: Vec<Vec<f64>>,
    /// AC RMS per block.
    pub ac_rms: Vec<f64>,
}

/// Tracks `orders` of signal `x` sampled at `time` while the input turns at `speed` (rad/s),
/// for a pinion of `teeth` teeth, in blocks of `cycles` mesh cycles. The phase of order q is q
/// times the mesh phase integrated from the speed (order tracking by phase, exact for a
/// varying speed), and its amplitude in a block is 2 |mean((x - mean x) exp(-i 2 pi q phase))|.
pub fn order_track(
    time: &[f64],
    x: &[f64],
    speed: &[f64],
    teeth: f64,
    orders: &[f64],
    cycles: f64,
) -> OrderTrack {
    let mut out = OrderTrack {
        orders: orders.to_vec(),
        rpm: Vec::new(),
        amplitude: Vec::new(),
        ac_rms: Vec::new(),
    };
    let n = time.len().min(x.len()).min(speed.len());
    if n < 2 || cycles.is_nan() || cycles <= 0.0 {
        return out;
    }
    let mut phase = vec![0.0; n];
    for k in 1..n {
        let w = 0.5 * (speed[k] + speed[k - 1]);
        phase[k] = phase[k - 1] + teeth * w / std::f64::consts::TAU * (time[k] - time[k - 1]);
    }
    let mut start = 0;
    let mut next = cycles;
    for k in 1..n {
        if phase[k] < next && k + 1 < n {
            continue;
        }
        let (a, b) = (start, k);
        start = k;
        next = phase[k] + cycles;
        let m = b - a;
        if m < 4 {
            continue;
        }
        let xs = &x[a..b];
        let mean = xs.iter().sum::<f64>() / m as f64;
        let ac = (xs.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / m as f64).sqrt();
        let w = speed[a..b].iter().sum::<f64>() / m as f64;
        if w.is_nan() || w <= 0.0 || !ac.is_finite() {
            continue;
        }
        let amps = orders
            .iter()
            .map(|q| {
                let (mut re, mut im) = (0.0, 0.0);
                for j in a..b {
                    let th = std::f64::consts::TAU * q * phase[j];
                    re += (x[j] - mean) * th.cos();
                    im -= (x[j] - mean) * th.sin();
                }
                2.0 * (re * re + im * im).sqrt() / m as f64
            })
            .collect();
        out.rpm.push(crate::params::rad_s_to_rpm(w));
        out.amplitude.push(amps);
        out.ac_rms.push(ac);
    }
    out
}

/// The speed of the largest jump of the AC RMS between neighbouring blocks, rpm (the mean of
/// the two blocks' speeds), with the ratio of the jump; `None` without two blocks or when no
/// change reaches `min_ratio`.
pub fn jump(track: &OrderTrack, min_ratio: f64) -> Option<(f64, f64)> {
    let mut best: Option<(f64, f64)> = None;
    for i in 1..track.ac_rms.len() {
        let (a, b) = (track.ac_rms[i - 1], track.ac_rms[i]);
        if a.is_nan() || b.is_nan() || a <= 0.0 || b <= 0.0 {
            continue;
        }
        let r = (a / b).max(b / a);
        if r >= min_ratio && best.is_none_or(|(_, rb)| r > rb) {
            best = Some((0.5 * (track.rpm[i - 1] + track.rpm[i]), r));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference: a synthetic run-up whose order 1 has amplitude 2 and order 2 amplitude 0.5
    /// (in the tracked phase), stepping down by 4x at 3000 rpm: the track reads the amplitudes
    /// to 1e-3 and the jump at 3000 rpm within one block.
    #[test]
    fn synthetic_run_up() {
        let teeth = 50.0;
        let dt = 1e-5;
        let n = 300_000;
        let rpm0 = 2000.0;
        let rate = 2000.0; // rpm/s: 2000 to 8000 rpm
        let mut time = Vec::new();
        let mut speed = Vec::new();
        let mut x = Vec::new();
        let mut phase = 0.0;
        for k in 0..n {
            let t = k as f64 * dt;
            let rpm = rpm0 + rate * t;
            let w = rpm * std::f64::consts::PI / 30.0;
            if k > 0 {
                let wp = (rpm0 + rate * (t - dt)) * std::f64::consts::PI / 30.0;
                phase += teeth * 0.5 * (w + wp) / std::f64::consts::TAU * dt;
            }
            let g = if rpm < 3000.0 { 1.0 } else { 0.25 };
            let th = std::f64::consts::TAU * phase;
            time.push(t);
            speed.push(w);
            x.push(1.0 + g * (2.0 * th.cos() + 0.5 * (2.0 * th).sin()));
        }
        let tr = order_track(&time, &x, &speed, teeth, &[1.0, 2.0], 20.0);
        let i = tr.rpm.iter().position(|r| *r > 2300.0).unwrap();
        assert!(
            (tr.amplitude[i][0] - 2.0).abs() < 1e-3,
            "{:?}",
            tr.amplitude[i]
        );
        assert!(
            (tr.amplitude[i][1] - 0.5).abs() < 1e-3,
            "{:?}",
            tr.amplitude[i]
        );
        let j = tr.rpm.iter().position(|r| *r > 5000.0).unwrap();
        assert!((tr.amplitude[j][0] - 0.5).abs() < 1e-3);
        let (at, ratio) = jump(&tr, 2.0).unwrap();
        let block_rpm = tr.rpm[1] - tr.rpm[0];
        assert!(
            (at - 3000.0).abs() < block_rpm,
            "{at} ({block_rpm} rpm per block)"
        );
        assert!(ratio > 3.0);
    }
}
