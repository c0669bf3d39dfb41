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

/// Why a reference CSV was refused (lines count from 1, the header's included).
#[derive(Debug, Clone, PartialEq)]
pub enum ReferenceCsvError {
    /// No header line.
    Empty,
    /// The named column is not there after the time column.
    NoColumn {
        /// The column asked for.
        name: String,
        /// The header's columns.
        columns: Vec<String>,
    },
    /// A cell of the time or the named column is not a finite number.
    NotANumber {
        /// The line.
        line: u64,
        /// The column, from 1.
        column: usize,
    },
    /// A time before the previous line's.
    TimeGoesBack {
        /// The line.
        line: u64,
        /// The time there, s.
        time_s: f64,
    },
    /// Fewer than two data lines.
    TooFewRows,
    /// Not CSV (the reader's error, with its line).
    Malformed {
        /// The line, if known.
        line: Option<u64>,
        /// The reader's reason.
        reason: String,
    },
}

impl std::fmt::Display for ReferenceCsvError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReferenceCsvError::Empty => write!(f, "the file is empty"),
            ReferenceCsvError::NoColumn { name, columns } => write!(
                f,
                "no column {name:?} after the time column; columns: {}",
                columns.join(", ")
            ),
            ReferenceCsvError::NotANumber { line, column } => {
                write!(f, "line {line}: column {column} is not a finite number")
            }
            ReferenceCsvError::TimeGoesBack { line, time_s } => {
                write!(f, "line {line}: time {} goes back", fmt_number(*time_s))
            }
            ReferenceCsvError::TooFewRows => write!(f, "needs at least two data lines"),
            ReferenceCsvError::Malformed { line, reason } => match line {
                Some(l) => write!(f, "line {l}: {reason}"),
                None => write!(f, "{reason}"),
            },
        }
    }
}

impl std::error::Error for ReferenceCsvError {}

/// The time column (the first) and column `name` of a CSV with a header line (RFC 4180, read by
/// the `csv` crate: quoted names and cells, surrounding spaces trimmed, blank lines skipped), as
/// the FMI cross-check's `_ref.csv` files are. Lines may have more or fewer cells than the
/// header, as long as the two columns are there.
pub fn parse_reference_csv(
    text: &str,
    name: &str,
) -> Result<(Vec<f64>, Vec<f64>), ReferenceCsvError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    // The physical line of a record (the reader's own count skips blank lines, and a record's
    // position is where the reader began, before the blank lines it skipped).
    let line_of = |p: &csv::Position| {
        let bytes = text.as_bytes();
        let mut end = usize::try_from(p.byte()).map_or(bytes.len(), |b| b.min(bytes.len()));
        while end < bytes.len() && matches!(bytes[end], b'\n' | b'\r') {
            end += 1;
        }
        bytes[..end].iter().filter(|b| **b == b'\n').count() as u64 + 1
    };
    let malformed = |e: csv::Error| ReferenceCsvError::Malformed {
        line: e.position().map(line_of),
        reason: match e.kind() {
            csv::ErrorKind::Utf8 { .. } => "not UTF-8".into(),
            _ => e.to_string(),
        },
    };
    let mut records = reader.records().filter(|r| match r {
        Ok(r) => r.iter().any(|c| !c.is_empty()),
        Err(_) => true,
    });
    let header: Vec<String> = match records.next() {
        None => return Err(ReferenceCsvError::Empty),
        Some(r) => r.map_err(malformed)?.iter().map(str::to_owned).collect(),
    };
    let col = header
        .iter()
        .position(|h| h == name)
        .filter(|&c| c > 0)
        .ok_or_else(|| ReferenceCsvError::NoColumn {
            name: name.to_owned(),
            columns: header.clone(),
        })?;
    let (mut t, mut v) = (Vec::new(), Vec::new());
    for r in records {
        let r = r.map_err(malformed)?;
        let line = || r.position().map_or(0, line_of);
        let num = |i: usize| {
            r.get(i)
                .and_then(|c| c.parse::<f64>().ok())
                .filter(|x| x.is_finite())
                .ok_or_else(|| ReferenceCsvError::NotANumber {
                    line: line(),
                    column: i + 1,
                })
        };
        let (ti, vi) = (num(0)?, num(col)?);
        if t.last().is_some_and(|p| ti < *p) {
            return Err(ReferenceCsvError::TimeGoesBack {
                line: line(),
                time_s: ti,
            });
        }
        t.push(ti);
        v.push(vi);
    }
    if t.len() < 2 {
        return Err(ReferenceCsvError::TooFewRows);
    }
    Ok((t, v))
}
