//! HdrHistogram's percentile-distribution text (".hgrm"): reading it, and writing it from
//! an `hdrhistogram::Histogram<u64>` of nanoseconds ([`write_hgrm`], the executor's writer).
//!
//! The classic layout is a header `Value Percentile TotalCount 1/(1-Percentile)`, one row
//! per percentile step, and footer lines beginning with `#[`. The header decides which
//! column is which, so the Rust CLI's `Value QuantileValue QuantileIteration TotalCount
//! 1/(1-Quantile)` reads too. The last column is only checked (it is `inf`, `∞` or missing
//! on the final row).
//!
//! ```
//! use teleop::plot::hgrm;
//!
//! let mut h = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 10_000_000, 3).unwrap();
//! for ns in [12_000u64, 13_000, 15_000, 40_000] { h.record(ns).unwrap(); }
//! let mut text = Vec::new();
//! hgrm::write_hgrm(&h, &mut text).unwrap();
//! let curve = hgrm::parse_hgrm(std::str::from_utf8(&text).unwrap(), "x.hgrm", "wake-up", 1.0).unwrap();
//! assert_eq!(curve.total_count, 4);
//! assert!((curve.max_us() - 40.0).abs() < 0.05);
//! ```
use std::path::Path;

use hdrhistogram::Histogram;

use super::PlotError;
use crate::executor::CycleHistogram;

/// A latency distribution: (percentile in [0, 1], latency in µs), both non-decreasing.
#[derive(Debug, Clone, PartialEq)]
pub struct PercentileCurve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub total_count: u64,
    /// Samples that were above the histogram's range and are drawn at its bound (the last
    /// point), with the exact largest of them in µs; `None` when nothing was clamped.
    pub above_range: Option<AboveRange>,
}

/// Samples a fixed-range histogram clamped at its upper bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AboveRange {
    /// How many samples were above the bound.
    pub count: u64,
    /// The bound they are recorded at, µs.
    pub bound_us: f64,
    /// The exact largest sample, µs.
    pub exact_max_us: f64,
}

impl PercentileCurve {
    /// The distribution of a histogram whose values are nanoseconds, sampled the way
    /// HdrHistogram prints it (5 ticks per half distance to 100 %).
    pub fn from_histogram(label: impl Into<String>, hist_ns: &Histogram<u64>) -> Self {
        let points = hist_ns
            .iter_quantiles(5)
            .map(|v| {
                (
                    v.quantile_iterated_to(),
                    v.value_iterated_to() as f64 / 1000.0,
                )
            })
            .collect();
        PercentileCurve {
            label: label.into(),
            points,
            total_count: hist_ns.len(),
            above_range: None,
        }
    }

    /// The distribution of an executor histogram; samples it clamped at its bound are
    /// counted in [`above_range`](Self::above_range) with their exact maximum.
    ///
    /// ```
    /// use teleop::executor::CycleHistogram;
    /// use teleop::plot::hgrm::PercentileCurve;
    ///
    /// let mut h = CycleHistogram::new(100_000).expect("valid bound"); // 100 µs
    /// h.record(20_000);
    /// h.record(2_500_000); // 2.5 ms, recorded at 100 µs
    /// let c = PercentileCurve::from_cycle_histogram("wake-up", &h);
    /// let above = c.above_range.expect("one sample was clamped");
    /// assert_eq!((above.count, above.exact_max_us), (1, 2500.0));
    /// assert!((c.max_us() - 100.0).abs() < 0.1);
    /// ```
    pub fn from_cycle_histogram(label: impl Into<String>, hist: &CycleHistogram) -> Self {
        let mut curve = Self::from_histogram(label, hist.histogram());
        if hist.clamped_high() > 0 {
            curve.above_range = Some(AboveRange {
                count: hist.clamped_high(),
                bound_us: hist.upper_ns() as f64 / 1000.0,
                exact_max_us: hist.max_ns().unwrap_or(0) as f64 / 1000.0,
            });
        }
        curve
    }

    /// The largest latency in µs (0 for an empty curve).
    pub fn max_us(&self) -> f64 {
        self.points.iter().map(|p| p.1).fold(0.0, f64::max)
    }

    /// The exact largest sample in µs: [`AboveRange::exact_max_us`] when samples were
    /// clamped, else [`max_us`](Self::max_us).
    pub fn largest_us(&self) -> f64 {
        self.above_range
            .map_or_else(|| self.max_us(), |a| a.exact_max_us.max(self.max_us()))
    }

    /// The latency in µs at `percentile` (the first point at or above it).
    pub fn value_at(&self, percentile: f64) -> f64 {
        self.points
            .iter()
            .find(|p| p.0 >= percentile)
            .or(self.points.last())
            .map_or(0.0, |p| p.1)
    }
}

/// A histogram of nanosecond latencies that can be drawn as a [`PercentileCurve`]: what
/// [`write_percentile_plot`](super::latency::write_percentile_plot) plots.
pub trait LatencyHistogram {
    /// Its distribution under `label`.
    fn percentile_curve(&self, label: &str) -> PercentileCurve;
}

/// [`PercentileCurve::from_histogram`].
impl LatencyHistogram for Histogram<u64> {
    fn percentile_curve(&self, label: &str) -> PercentileCurve {
        PercentileCurve::from_histogram(label, self)
    }
}

/// [`PercentileCurve::from_cycle_histogram`]: clamped samples are kept in
/// [`above_range`](PercentileCurve::above_range).
impl LatencyHistogram for CycleHistogram {
    fn percentile_curve(&self, label: &str) -> PercentileCurve {
        PercentileCurve::from_cycle_histogram(label, self)
    }
}

/// Writes a histogram of nanoseconds as `.hgrm` text with values in microseconds: the
/// executor's writer, re-exported so the format's reader and writer are found together.
pub use crate::executor::write_hgrm;

/// Reads a `.hgrm` file whose values are in units of `us_per_value` microseconds (1 for
/// µs files, 0.001 for ns); the label is the file stem.
pub fn read_hgrm(path: &Path, us_per_value: f64) -> Result<PercentileCurve, PlotError> {
    let text = std::fs::read_to_string(path).map_err(|source| PlotError::Io {
        path: path.to_path_buf(),
        action: "read",
        source,
    })?;
    let label = path.file_stem().map_or_else(
        || path.display().to_string(),
        |s| s.to_string_lossy().into_owned(),
    );
    parse_hgrm(&text, &path.display().to_string(), &label, us_per_value)
}

/// Parses `.hgrm` text; `source` names it in errors.
pub fn parse_hgrm(
    text: &str,
    source: &str,
    label: &str,
    us_per_value: f64,
) -> Result<PercentileCurve, PlotError> {
    let mut header: Option<Header> = None;
    let mut rows: Vec<Row> = Vec::new();
    let mut footer_count: Option<u64> = None;
    let mut last_line = 0;
    for (i, raw) in text.lines().enumerate() {
        let at = Line {
            source,
            line: i + 1,
        };
        last_line = at.line;
        let trimmed = raw.trim();
        if trimmed.is_empty() {
            continue;
        }
        if trimmed.starts_with("#[") {
            if let Some(n) = footer_total_count(trimmed, at)? {
                footer_count = Some(n);
            }
            continue;
        }
        let fields: Vec<&str> = trimmed.split_whitespace().collect();
        let Some(h) = &header else {
            header = Some(Header::find(&fields).ok_or_else(|| {
                at.error(
                    None,
                    format!(
                        "expected the header `Value Percentile TotalCount 1/(1-Percentile)`, found `{trimmed}`"
                    ),
                )
            })?);
            continue;
        };
        let row = h.row(&fields, us_per_value, at)?;
        h.check_order(&row, rows.last(), at)?;
        rows.push(row);
    }
    let end = Line {
        source,
        line: last_line.max(1),
    };
    if header.is_none() {
        return Err(end.error(
            None,
            "the file has no `Value Percentile TotalCount 1/(1-Percentile)` header".into(),
        ));
    }
    let Some(last_count) = rows.last().map(|r| r.count) else {
        return Err(end.error(None, "the header is followed by no rows".into()));
    };
    Ok(PercentileCurve {
        label: label.to_string(),
        points: rows.iter().map(|r| (r.pct, r.value_us)).collect(),
        total_count: footer_count.unwrap_or(last_count),
        above_range: None,
    })
}

/// A line of the text, to name in an error.
#[derive(Clone, Copy)]
struct Line<'a> {
    source: &'a str,
    line: usize,
}

impl Line<'_> {
    /// The parse error `message` at this line, in `column` if it is about one cell.
    fn error(self, column: Option<&str>, message: String) -> PlotError {
        PlotError::Parse {
            file: self.source.to_string(),
            line: self.line,
            column: column.map(str::to_string),
            message,
        }
    }
}

/// The count of a footer line's `Total count`, if the line has one.
fn footer_total_count(footer: &str, at: Line) -> Result<Option<u64>, PlotError> {
    let Some(rest) = footer.split("Total count").nth(1) else {
        return Ok(None);
    };
    let n = rest
        .trim_start_matches([' ', '='])
        .trim_end_matches(']')
        .trim();
    n.parse()
        .map(Some)
        .map_err(|_| at.error(None, format!("footer `Total count` is `{n}`, not a count")))
}

/// The header's column names, and which of them hold the value, the percentile and the
/// total count.
struct Header {
    names: Vec<String>,
    value_col: usize,
    pct_col: usize,
    count_col: usize,
}

/// One row of the distribution.
struct Row {
    pct: f64,
    value_us: f64,
    count: u64,
}

impl Header {
    /// The header, if `fields` are one (classic or Rust CLI names).
    fn find(fields: &[&str]) -> Option<Self> {
        let find = |want: &[&str]| fields.iter().position(|f| want.contains(f));
        Some(Header {
            value_col: find(&["Value"])?,
            pct_col: find(&["Percentile", "QuantileIteration", "Quantile"])?,
            count_col: find(&["TotalCount"])?,
            names: fields.iter().map(|s| s.to_string()).collect(),
        })
    }

    /// The row of `fields`: every cell a number (the last may be `∞`, and may be missing),
    /// the percentile in `0..=1`, the count whole.
    fn row(&self, fields: &[&str], us_per_value: f64, at: Line) -> Result<Row, PlotError> {
        let names = &self.names;
        let needed = names.len() - 1;
        if fields.len() < needed || fields.len() > names.len() {
            return Err(at.error(
                None,
                format!(
                    "{} fields, but the header has {} ({} allowed on the last row)",
                    fields.len(),
                    names.len(),
                    needed
                ),
            ));
        }
        let number = |col: usize| -> Result<f64, PlotError> {
            let cell = fields[col];
            cell.parse::<f64>()
                .ok()
                .filter(|v| !v.is_nan())
                .ok_or_else(|| at.error(Some(&names[col]), format!("`{cell}` is not a number")))
        };
        for (col, cell) in fields.iter().enumerate() {
            let infinite_ok = col == names.len() - 1 && *cell == "∞";
            if !infinite_ok {
                number(col)?;
            }
        }
        let value_us = number(self.value_col)? * us_per_value;
        let pct = number(self.pct_col)?;
        let count_cell = fields[self.count_col];
        let count: u64 = count_cell.parse().map_err(|_| {
            at.error(
                Some(&names[self.count_col]),
                format!("`{count_cell}` is not a whole count"),
            )
        })?;
        if !(0.0..=1.0).contains(&pct) {
            return Err(at.error(
                Some(&names[self.pct_col]),
                format!("{pct} is outside 0..=1"),
            ));
        }
        Ok(Row {
            pct,
            value_us,
            count,
        })
    }

    /// Checks that percentile, value and count do not fall below the previous row's.
    fn check_order(&self, row: &Row, previous: Option<&Row>, at: Line) -> Result<(), PlotError> {
        if let Some(prev) = previous {
            let (pct, p_prev) = (row.pct, prev.pct);
            if pct < p_prev {
                return Err(at.error(
                    Some(&self.names[self.pct_col]),
                    format!("{pct} is below the previous row's {p_prev}"),
                ));
            }
            let (value, v_prev) = (row.value_us, prev.value_us);
            if value < v_prev {
                return Err(at.error(
                    Some(&self.names[self.value_col]),
                    format!("{value} is below the previous row's {v_prev}"),
                ));
            }
        }
        let (count, last_count) = (row.count, previous.map_or(0, |p| p.count));
        if count < last_count {
            return Err(at.error(
                Some(&self.names[self.count_col]),
                format!("{count} is below the previous row's {last_count}"),
            ));
        }
        Ok(())
    }
}
