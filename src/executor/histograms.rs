//! Fixed-size latency histograms that are safe to record into on the real-time thread.
//!
//! A [`CycleHistogram`] wraps an [`hdrhistogram::Histogram`] created with fixed bounds
//! (auto-resize off) and 3 significant digits, and touched once at creation so its
//! pages are resident. [`CycleHistogram::record`] never allocates and never loses a
//! sample: a value above the upper bound is recorded *at* the bound and counted in
//! [`clamped_high`](CycleHistogram::clamped_high), a negative one at 0 and counted in
//! [`clamped_low`](CycleHistogram::clamped_low). The exact minimum and maximum seen
//! (before clamping) are kept beside the histogram.
//!
//! ```
//! use teleop::executor::CycleHistogram;
//!
//! let mut h = CycleHistogram::new(1_000_000).expect("1 ms upper bound is valid");
//! h.record(12_000); // 12 µs
//! h.record(5_000_000); // 5 ms: above the bound, clamped and counted
//! assert_eq!(h.len(), 2);
//! assert_eq!(h.clamped_high(), 1);
//! assert_eq!(h.max_ns(), Some(5_000_000)); // the exact value is not lost
//! let s = h.summary_us();
//! assert!((s.min - 12.0).abs() < 0.1);
//! ```

use std::io::{self, Write};

use hdrhistogram::Histogram;
use serde::Serialize;

use super::ExecutorError;

/// Significant decimal digits kept by every histogram (0.1 % resolution).
pub const SIGNIFICANT_DIGITS: u8 = 3;

/// A pre-sized, never-allocating nanosecond histogram for one per-cycle quantity.
#[derive(Debug, Clone)]
pub struct CycleHistogram {
    hist: Histogram<u64>,
    upper_ns: u64,
    clamped_high: u64,
    clamped_low: u64,
    min_ns: i64,
    max_ns: i64,
}

/// Percentiles of a histogram in microseconds: the keys of `wakeup_us` in the JSON output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct PercentileSummary {
    /// Exact smallest value seen.
    pub min: f64,
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// 99.9th percentile.
    pub p999: f64,
    /// 99.99th percentile.
    pub p9999: f64,
    /// Exact largest value seen (also when it was above the histogram's bound).
    pub max: f64,
}

impl CycleHistogram {
    /// A histogram for values in `0..=upper_ns` nanoseconds. Allocates (about 200 KiB for a
    /// 1 s bound) and writes every counter once, so that recording later touches only
    /// resident memory.
    ///
    /// # Errors
    /// [`ExecutorError::Config`] if `upper_ns < 2` (hdrhistogram needs `high >= 2 * low`).
    pub fn new(upper_ns: u64) -> Result<Self, ExecutorError> {
        let mut hist = Histogram::<u64>::new_with_bounds(1, upper_ns.max(1), SIGNIFICANT_DIGITS)
            .map_err(|e| ExecutorError::Config {
                field: "histogram_max_ns",
                value: upper_ns.to_string(),
                allowed: format!(">= 2 ({e:?})"),
            })?;
        hist.auto(false);
        // `reset` writes every counter: the pages are faulted in now, not on the RT thread.
        hist.reset();
        Ok(Self {
            hist,
            upper_ns,
            clamped_high: 0,
            clamped_low: 0,
            min_ns: i64::MAX,
            max_ns: i64::MIN,
        })
    }

    /// Records one value in nanoseconds. Never allocates, never fails: out-of-range values
    /// are clamped to `0..=upper_ns` and counted.
    #[inline]
    pub fn record(&mut self, value_ns: i64) {
        self.min_ns = self.min_ns.min(value_ns);
        self.max_ns = self.max_ns.max(value_ns);
        let clamped = if value_ns < 0 {
            self.clamped_low += 1;
            0
        } else if value_ns as u64 > self.upper_ns {
            self.clamped_high += 1;
            self.upper_ns
        } else {
            value_ns as u64
        };
        // In range by construction, and auto-resize is off: this cannot allocate. The
        // saturating form makes even a logic error here a clamp, not a panic.
        self.hist.saturating_record(clamped);
    }

    /// Forgets all samples (keeps the bound and the memory).
    pub fn reset(&mut self) {
        self.hist.reset();
        self.clamped_high = 0;
        self.clamped_low = 0;
        self.min_ns = i64::MAX;
        self.max_ns = i64::MIN;
    }

    /// Number of samples recorded (clamped ones included).
    pub fn len(&self) -> u64 {
        self.hist.len()
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.hist.is_empty()
    }

    /// The upper bound given at creation, in nanoseconds.
    pub fn upper_ns(&self) -> u64 {
        self.upper_ns
    }

    /// Samples above the upper bound (recorded at the bound).
    pub fn clamped_high(&self) -> u64 {
        self.clamped_high
    }

    /// Negative samples (recorded as 0).
    pub fn clamped_low(&self) -> u64 {
        self.clamped_low
    }

    /// Exact smallest sample, `None` when empty.
    pub fn min_ns(&self) -> Option<i64> {
        (!self.is_empty()).then_some(self.min_ns)
    }

    /// Exact largest sample, `None` when empty.
    pub fn max_ns(&self) -> Option<i64> {
        (!self.is_empty()).then_some(self.max_ns)
    }

    /// Value at `quantile` (0..=1) in nanoseconds, within 0.1 %, of the clamped samples
    /// (so at most `upper_ns`), limited to the exact min/max seen; 0 when empty.
    pub fn value_at_quantile_ns(&self, quantile: f64) -> i64 {
        if self.is_empty() {
            return 0;
        }
        // Limit to the exact extremes, themselves clamped like the samples (min <= max
        // keeps lo <= hi).
        let upper = i64::try_from(self.upper_ns).unwrap_or(i64::MAX);
        let lo = self.min_ns.clamp(0, upper);
        let hi = self.max_ns.clamp(0, upper);
        let v = i64::try_from(self.hist.value_at_quantile(quantile)).unwrap_or(i64::MAX);
        v.clamp(lo, hi)
    }

    /// Mean in nanoseconds (of the clamped values).
    pub fn mean_ns(&self) -> f64 {
        self.hist.mean()
    }

    /// min / p50 / p99 / p99.9 / p99.99 / max in microseconds (all 0 when empty).
    pub fn summary_us(&self) -> PercentileSummary {
        let us = |ns: i64| ns as f64 / 1_000.0;
        PercentileSummary {
            min: us(self.min_ns().unwrap_or(0)),
            p50: us(self.value_at_quantile_ns(0.5)),
            p99: us(self.value_at_quantile_ns(0.99)),
            p999: us(self.value_at_quantile_ns(0.999)),
            p9999: us(self.value_at_quantile_ns(0.9999)),
            max: us(self.max_ns().unwrap_or(0)),
        }
    }

    /// The underlying hdrhistogram (nanoseconds), e.g. to merge or serialise it.
    pub fn histogram(&self) -> &Histogram<u64> {
        &self.hist
    }

    /// Writes the HdrHistogram *percentile distribution* text (`.hgrm`, values in
    /// microseconds); see [`write_hgrm`]. The exact maximum of clamped samples is not in
    /// the file (its rows and footer are the histogram's, at most the bound).
    ///
    /// ```
    /// use teleop::executor::CycleHistogram;
    ///
    /// let mut h = CycleHistogram::new(1_000_000).expect("valid bound");
    /// for v in [10_000, 20_000, 30_000] {
    ///     h.record(v);
    /// }
    /// let mut out = Vec::new();
    /// h.write_hgrm(&mut out).expect("writing to a Vec cannot fail");
    /// let text = String::from_utf8(out).expect("ASCII");
    /// assert!(text.starts_with("       Value     Percentile TotalCount 1/(1-Percentile)\n\n"));
    /// assert!(text.contains("#[Max     =       30.015, Total count    =            3]"));
    /// ```
    pub fn write_hgrm(&self, out: &mut impl Write) -> io::Result<()> {
        write_hgrm(&self.hist, out)
    }
}

/// Writes a histogram of nanoseconds as HdrHistogram's *percentile distribution* text
/// (`.hgrm`), the format of Java's `Histogram.outputPercentileDistribution(out, 5, 1000.0)`
/// that `HistogramLogProcessor` writes and the HdrHistogram plotter reads: values in
/// **microseconds** (nanoseconds / 1000), 5 percentile ticks per half distance, the
/// `#[Mean`, `#[Max` and `#[Buckets` footer. An empty histogram gives the header and the
/// footer only. This is the one `.hgrm` writer of the crate (also
/// `teleop::plot::hgrm::write_hgrm`).
///
/// ```
/// let mut h = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 1_000_000, 3).expect("bounds");
/// h.record(12_000).expect("in range");
/// let mut out = Vec::new();
/// teleop::executor::write_hgrm(&h, &mut out).expect("writing to a Vec cannot fail");
/// let text = String::from_utf8(out).expect("ASCII");
/// let last_row = text.lines().filter(|l| !l.starts_with('#')).last().expect("a row");
/// assert_eq!(last_row.split_whitespace().collect::<Vec<_>>(), ["12.007", "1.000000000000", "1"]);
/// ```
pub fn write_hgrm(hist_ns: &Histogram<u64>, out: &mut impl Write) -> io::Result<()> {
    const TICKS_PER_HALF_DISTANCE: u32 = 5;
    const SCALE: f64 = 1_000.0;
    writeln!(
        out,
        "{:>12} {:>14} {:>10} {:>14}\n",
        "Value", "Percentile", "TotalCount", "1/(1-Percentile)"
    )?;
    let mut total = 0u64;
    if !hist_ns.is_empty() {
        for v in hist_ns.iter_quantiles(TICKS_PER_HALF_DISTANCE) {
            total += v.count_since_last_iteration();
            let value = v.value_iterated_to() as f64 / SCALE;
            let q = v.quantile_iterated_to();
            if q < 1.0 {
                writeln!(
                    out,
                    "{value:12.3} {q:2.12} {total:10} {:14.2}",
                    1.0 / (1.0 - q)
                )?;
            } else {
                writeln!(out, "{value:12.3} {q:2.12} {total:10}")?;
            }
        }
    }
    let (mean, stdev, max) = if hist_ns.is_empty() {
        (0.0, 0.0, 0.0)
    } else {
        (
            hist_ns.mean() / SCALE,
            hist_ns.stdev() / SCALE,
            hist_ns.max() as f64 / SCALE,
        )
    };
    let sub_buckets = (2 * 10u64.pow(u32::from(hist_ns.sigfig()))).next_power_of_two();
    writeln!(
        out,
        "#[Mean    = {mean:12.3}, StdDeviation   = {stdev:12.3}]"
    )?;
    writeln!(
        out,
        "#[Max     = {max:12.3}, Total count    = {:12}]",
        hist_ns.len()
    )?;
    writeln!(
        out,
        "#[Buckets = {:12}, SubBuckets     = {sub_buckets:12}]",
        hist_ns.buckets()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hgrm_has_header_monotonic_rows_last_row_at_100_percent_and_footer() {
        let mut h = CycleHistogram::new(10_000_000).expect("valid bound");
        for i in 1..=10_000 {
            h.record(i * 100); // 0.1 µs .. 1000 µs, uniform
        }
        let mut out = Vec::new();
        h.write_hgrm(&mut out).expect("Vec write");
        let text = String::from_utf8(out).expect("ASCII");
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "       Value     Percentile TotalCount 1/(1-Percentile)"
        );
        assert_eq!(lines[1], "");
        let rows: Vec<Vec<&str>> = lines[2..]
            .iter()
            .take_while(|l| !l.starts_with('#'))
            .map(|l| l.split_whitespace().collect())
            .collect();
        assert!(
            rows.len() > 20,
            "expected many percentile rows, got {}",
            rows.len()
        );
        let mut last_value = 0.0;
        let mut last_count = 0;
        for r in &rows[..rows.len() - 1] {
            assert_eq!(r.len(), 4, "row {r:?}");
            let value: f64 = r[0].parse().expect("value");
            let count: u64 = r[2].parse().expect("count");
            assert!(value >= last_value && count >= last_count);
            (last_value, last_count) = (value, count);
        }
        let last = rows.last().expect("a last row");
        assert_eq!(
            last.len(),
            3,
            "the 100 % row has no 1/(1-p) column: {last:?}"
        );
        assert_eq!(last[1], "1.000000000000");
        assert_eq!(last[2], "10000");
        let median_row = rows
            .iter()
            .find(|r| r[1] == "0.500000000000")
            .expect("a 50 % row");
        let median: f64 = median_row[0].parse().expect("value");
        assert!((median - 500.0).abs() < 1.0, "median {median} µs");
        let footer: Vec<&str> = lines
            .iter()
            .filter(|l| l.starts_with("#["))
            .copied()
            .collect();
        assert_eq!(footer.len(), 3);
        assert!(footer[0].starts_with("#[Mean    = ") && footer[0].contains("StdDeviation   = "));
        assert!(footer[1].contains("Total count    =        10000]"));
        assert!(footer[2].contains("SubBuckets     =         2048]"));
    }

    #[test]
    fn empty_histogram_writes_header_and_footer_only() {
        let h = CycleHistogram::new(1_000).expect("valid bound");
        let mut out = Vec::new();
        h.write_hgrm(&mut out).expect("Vec write");
        let text = String::from_utf8(out).expect("ASCII");
        assert_eq!(text.lines().filter(|l| !l.is_empty()).count(), 4);
        assert_eq!(h.summary_us().max, 0.0);
    }

    #[test]
    fn out_of_range_values_are_clamped_and_counted() {
        let mut h = CycleHistogram::new(1_000).expect("valid bound");
        h.record(-5);
        h.record(500);
        h.record(1_000);
        h.record(1_001);
        h.record(i64::MAX);
        assert_eq!(h.len(), 5);
        assert_eq!(h.clamped_low(), 1);
        assert_eq!(h.clamped_high(), 2);
        assert_eq!(h.min_ns(), Some(-5));
        assert_eq!(h.max_ns(), Some(i64::MAX));
        assert_eq!(h.histogram().count_at(0), 1);
        assert!(h.histogram().count_between(1_000, 1_001) >= 3);
    }

    #[test]
    fn a_bound_below_two_is_a_config_error_naming_the_field() {
        let err = CycleHistogram::new(1).expect_err("1 ns is not a valid bound");
        assert!(err.to_string().contains("histogram_max_ns"), "{err}");
    }
}
