//! Reference signals for `reference` assertions: a CSV of time and value, read with its bounds
//! (size, points, ascending finite times) checked.
//!
//! Invariant: a parsed reference has at least two points, finite, times strictly ascending.

use crate::schema::fmt_number;

/// A reference signal and its tube.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// Sample times, s (non-decreasing).
    pub time: Vec<f64>,
    /// Values.
    pub value: Vec<f64>,
    /// Absolute half-width.
    pub abs: f64,
    /// Relative half-width.
    pub rel: f64,
    /// Time shift allowed either way, s.
    pub shift_s: f64,
}

impl Reference {
    /// How far `x` at time `t` lies outside the tube (0 inside); `None` outside the
    /// reference's time range.
    pub fn excess(&self, t: f64, x: f64) -> Option<f64> {
        let (t0, t1) = (*self.time.first()?, *self.time.last()?);
        if t < t0 || t > t1 {
            return None;
        }
        let at = |tq: f64| -> f64 {
            let i = self.time.partition_point(|v| *v <= tq);
            if i == 0 {
                self.value[0]
            } else if i == self.time.len() {
                self.value[i - 1]
            } else {
                let (ta, tb) = (self.time[i - 1], self.time[i]);
                let (va, vb) = (self.value[i - 1], self.value[i]);
                if tb > ta {
                    va + (vb - va) * (tq - ta) / (tb - ta)
                } else {
                    vb
                }
            }
        };
        let (a, b) = ((t - self.shift_s).max(t0), (t + self.shift_s).min(t1));
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut take = |v: f64| {
            let w = self.abs + self.rel * v.abs();
            lo = lo.min(v - w);
            hi = hi.max(v + w);
        };
        take(at(a));
        take(at(b));
        let i = self.time.partition_point(|v| *v < a);
        for k in i..self.time.len() {
            if self.time[k] > b {
                break;
            }
            take(self.value[k]);
        }
        Some((lo - x).max(x - hi).max(0.0))
    }
}

/// Most bytes of a reference CSV.
pub const MAX_REFERENCE_BYTES: usize = 256 << 20;

/// The time column (the first) and column `name` of a CSV with a header line (names may be
/// quoted), as the FMI cross-check's `_ref.csv` files are.
pub fn parse_reference_csv(text: &str, name: &str) -> Result<(Vec<f64>, Vec<f64>), String> {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<String> = lines
        .next()
        .ok_or("the file is empty")?
        .split(',')
        .map(|h| h.trim().trim_matches('"').to_owned())
        .collect();
    let col = header
        .iter()
        .position(|h| h == name)
        .filter(|&c| c > 0)
        .ok_or_else(|| {
            format!(
                "no column {name:?} after the time column; columns: {}",
                header.join(", ")
            )
        })?;
    let (mut t, mut v) = (Vec::new(), Vec::new());
    for (k, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let num = |i: usize| -> Result<f64, String> {
            cells
                .get(i)
                .and_then(|c| c.trim().parse::<f64>().ok())
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("row {}: column {} is not a finite number", k + 2, i + 1))
        };
        let (ti, vi) = (num(0)?, num(col)?);
        if t.last().is_some_and(|p| ti < *p) {
            return Err(format!("row {}: time {} goes back", k + 2, fmt_number(ti)));
        }
        t.push(ti);
        v.push(vi);
    }
    if t.len() < 2 {
        return Err("needs at least two rows".into());
    }
    Ok((t, v))
}
