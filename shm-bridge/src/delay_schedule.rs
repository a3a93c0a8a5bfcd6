//! The emulated one-way delay `T(t)`: an rt-core [`DelayProfile`] (constant, the paper's
//! piecewise profile, steps) or a [`DelayTable`] loaded from a CSV file.
//!
//! ```
//! use shm_bridge::{DelaySchedule, DelayTable};
//! use rt_core::DelayProfile;
//! let paper = DelaySchedule::Profile(DelayProfile::PaperPiecewise);
//! assert_eq!(paper.delay_ns(12_000_000_000), 1_000_000_000);
//! assert_eq!((paper.min_delay_ns(), paper.max_delay_ns()), (600_000_000, 1_200_000_000));
//! let table = DelayTable::from_csv("t_s,delay_s\n0,0.1\n2.5,0.3\n", "inline").expect("valid");
//! let csv = DelaySchedule::Table(Box::new(table));
//! assert_eq!((csv.delay_ns(2_499_999_999), csv.delay_ns(2_500_000_000)), (100_000_000, 300_000_000));
//! assert_eq!(csv.min_delay_ns(), 100_000_000);
//! ```
use rt_core::DelayProfile;

use crate::BridgeError;

/// Most rows a [`DelayTable`] holds (64 KiB inline).
pub const MAX_DELAY_TABLE_ROWS: usize = 4096;
/// Largest delay a table row may give, s.
pub const MAX_TABLE_DELAY_S: f64 = 60.0;

const NS_PER_S: f64 = 1e9;

/// A delay as a function of time since the run's epoch, ns.
// Built once at startup; the profile's inline segments (~270 bytes) are not worth a box.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum DelaySchedule {
    /// Constant, the paper's piecewise profile, or steps (rt-core).
    Profile(DelayProfile),
    /// A table read from a CSV file at startup.
    Table(Box<DelayTable>),
}

impl DelaySchedule {
    /// `T(t)`, ns, at `t_ns` since the epoch.
    pub fn delay_ns(&self, t_ns: i64) -> i64 {
        match self {
            Self::Profile(p) => p.delay_ns(t_ns),
            Self::Table(t) => t.delay_ns(t_ns),
        }
    }

    /// The largest delay the schedule ever gives, ns.
    pub fn max_delay_ns(&self) -> i64 {
        match self {
            Self::Profile(p) => p.max_delay_ns(),
            Self::Table(t) => t.max_delay_ns(),
        }
    }

    /// The smallest delay the schedule ever gives, ns (a bound the jitter emulation uses to
    /// skip samples that cannot have arrived yet).
    pub fn min_delay_ns(&self) -> i64 {
        match self {
            Self::Profile(DelayProfile::Constant { delay_ns }) => *delay_ns,
            Self::Profile(DelayProfile::PaperPiecewise) => 600_000_000,
            Self::Profile(DelayProfile::Steps(segments)) => {
                segments.iter().map(|s| s.delay_ns).min().unwrap_or(0)
            }
            Self::Table(t) => t.min_delay_ns(),
        }
    }

    /// Checks the schedule's values (rt-core profile validation; a table is checked when
    /// loaded).
    pub fn validate(&self) -> Result<(), BridgeError> {
        match self {
            Self::Profile(p) => p.validate().map_err(BridgeError::from),
            Self::Table(_) => Ok(()),
        }
    }
}

/// Rows `(t, delay)` from a CSV file, held as steps: from each row's `t` on, its delay
/// applies until the next row's `t`; before the first row, the first row's delay.
#[derive(Clone, Debug, PartialEq)]
pub struct DelayTable {
    rows: heapless::Vec<(i64, i64), MAX_DELAY_TABLE_ROWS>,
    max_delay_ns: i64,
    min_delay_ns: i64,
}

impl DelayTable {
    /// Reads a CSV file: see [`DelayTable::from_csv`].
    pub fn load(path: &std::path::Path) -> Result<Self, BridgeError> {
        let text = std::fs::read_to_string(path).map_err(|e| BridgeError::DelayFile {
            path: path.display().to_string(),
            line: 0,
            reason: format!("cannot read it: {e}"),
        })?;
        Self::from_csv(&text, &path.display().to_string())
    }

    /// Parses `t_s,delay_s` rows (seconds; `t` since the run's epoch). Blank lines and lines
    /// starting with `#` are skipped; a first line that is not two numbers is a header.
    /// `t` must strictly increase, `0 <= delay <= 60 s`, 1 to [`MAX_DELAY_TABLE_ROWS`] rows.
    /// `source` names the file in error messages.
    pub fn from_csv(text: &str, source: &str) -> Result<Self, BridgeError> {
        let err = |line: usize, reason: String| BridgeError::DelayFile {
            path: source.to_owned(),
            line,
            reason,
        };
        let mut rows = heapless::Vec::new();
        let mut count = 0usize;
        let mut max_delay_ns = 0;
        let mut min_delay_ns = i64::MAX;
        let mut first_data_line = true;
        for (index, raw) in text.lines().enumerate() {
            let line_no = index + 1;
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let mut fields = line.split(',').map(str::trim);
            let (t, d) = match (fields.next(), fields.next(), fields.next()) {
                (Some(t), Some(d), None) => (t.parse::<f64>(), d.parse::<f64>()),
                _ => {
                    return Err(err(
                        line_no,
                        format!("expected two comma-separated values `t_s,delay_s`, got {line:?}"),
                    ));
                }
            };
            let (t_s, delay_s) = match (t, d) {
                (Ok(t), Ok(d)) => (t, d),
                _ if first_data_line => {
                    first_data_line = false;
                    continue; // header
                }
                _ => return Err(err(line_no, format!("not two numbers: {line:?}"))),
            };
            first_data_line = false;
            if !t_s.is_finite() || t_s.abs() > 1e9 {
                return Err(err(
                    line_no,
                    format!("t = {t_s} s is not a finite time (|t| <= 1e9 s)"),
                ));
            }
            if !(0.0..=MAX_TABLE_DELAY_S).contains(&delay_s) {
                return Err(err(
                    line_no,
                    format!(
                        "delay = {delay_s} s is out of range (allowed: 0 to {MAX_TABLE_DELAY_S} s)"
                    ),
                ));
            }
            let t_ns = (t_s * NS_PER_S).round() as i64;
            let delay_ns = (delay_s * NS_PER_S).round() as i64;
            if let Some(&(prev, _)) = rows.last()
                && t_ns <= prev
            {
                return Err(err(
                    line_no,
                    format!(
                        "t = {t_s} s does not increase (previous row: {} s)",
                        prev as f64 / NS_PER_S
                    ),
                ));
            }
            count += 1;
            if rows.push((t_ns, delay_ns)).is_err() {
                continue; // counted; reported below with the total
            }
            max_delay_ns = max_delay_ns.max(delay_ns);
            min_delay_ns = min_delay_ns.min(delay_ns);
        }
        if count > MAX_DELAY_TABLE_ROWS {
            return Err(err(
                0,
                format!(
                    "{count} rows, at most {MAX_DELAY_TABLE_ROWS} are supported; resample the profile"
                ),
            ));
        }
        if rows.is_empty() {
            return Err(err(0, "no `t_s,delay_s` rows".to_owned()));
        }
        Ok(Self {
            rows,
            max_delay_ns,
            min_delay_ns,
        })
    }

    /// The delay at `t_ns`, ns. `O(log rows)`, no allocation.
    pub fn delay_ns(&self, t_ns: i64) -> i64 {
        let after = self.rows.partition_point(|&(t, _)| t <= t_ns);
        let index = after.saturating_sub(1);
        self.rows.get(index).map_or(0, |&(_, d)| d)
    }

    /// The largest delay in the table, ns.
    pub fn max_delay_ns(&self) -> i64 {
        self.max_delay_ns
    }

    /// The smallest delay in the table, ns.
    pub fn min_delay_ns(&self) -> i64 {
        self.min_delay_ns
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Always `false`: a table has at least one row.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
}
