//! The latency picture a real-time engineer expects: percentile distributions on
//! HdrHistogram's log "1/(1-percentile)" axis (ticks 0 %, 90 %, 99 %, 99.9 %, ...), latency
//! in µs, and the control period drawn as the deadline.
//!
//! ```no_run
//! use teleop::plot::{ImageFormat, latency::write_percentile_plot};
//!
//! let mut wake = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 1_000_000_000, 3).unwrap();
//! wake.record(12_345).unwrap(); // ns
//! write_percentile_plot(&[("wake-up", &wake)], Some(250.0), "latency, 4 kHz", "latency.svg".as_ref(), ImageFormat::Svg)?;
//! # Ok::<(), teleop::plot::PlotError>(())
//! ```
use std::path::Path;

use super::PlotError;
use super::axis::Ticks;
use super::chart::{Chart, DEADLINE, Line, PALETTE, render_svg};
use super::hgrm::{LatencyHistogram, PercentileCurve};
use super::image_file::{self, ImageFormat};
use super::time_chart::significant;

/// Plots histograms of nanosecond values, each with its label, into `path`: HdrHistogram's
/// or the executor's ([`CycleHistogram`](crate::executor::CycleHistogram)), whose samples clamped at its bound are counted in
/// the legend with their exact maximum.
///
/// ```no_run
/// use teleop::executor::CycleHistogram;
/// use teleop::plot::{ImageFormat, latency::write_percentile_plot};
///
/// let mut wake = CycleHistogram::new(100_000_000).expect("valid bound");
/// wake.record(12_345);
/// write_percentile_plot(&[("wake-up", &wake)], Some(1000.0), "latency, 1 kHz", "latency.svg".as_ref(), ImageFormat::Svg)?;
/// # Ok::<(), teleop::plot::PlotError>(())
/// ```
pub fn write_percentile_plot<H: LatencyHistogram>(
    series: &[(&str, &H)],
    deadline_us: Option<f64>,
    title: &str,
    path: &Path,
    format: ImageFormat,
) -> Result<(), PlotError> {
    let curves: Vec<PercentileCurve> = series
        .iter()
        .map(|(label, h)| h.percentile_curve(label))
        .collect();
    write_curves_plot(&curves, deadline_us, title, path, format)
}

/// [`write_percentile_plot`] under the name for the executor's histograms
/// ([`CycleHistogram`](crate::executor::CycleHistogram)).
pub use self::write_percentile_plot as write_cycle_histogram_plot;

/// Plots percentile curves (e.g. read from `.hgrm` files) into `path`.
pub fn write_curves_plot(
    curves: &[PercentileCurve],
    deadline_us: Option<f64>,
    title: &str,
    path: &Path,
    format: ImageFormat,
) -> Result<(), PlotError> {
    if let Some(d) = deadline_us.filter(|d| !(d.is_finite() && *d > 0.0)) {
        return Err(PlotError::option(
            "deadline-us",
            d,
            "a positive number of microseconds",
        ));
    }
    if let Some(c) = curves.iter().find(|c| c.points.is_empty()) {
        return Err(PlotError::option(
            "histogram",
            &c.label,
            "at least one recorded value",
        ));
    }
    if curves.is_empty() {
        return Err(PlotError::option(
            "histograms",
            "",
            "at least one distribution",
        ));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        image_file::create_dir(dir)?;
    }
    let chart = percentile_chart(curves, deadline_us, title);
    image_file::write(&render_svg(&chart)?, path, format)
}

/// x position of a percentile: log10(1 / (1 - p)); 100 % sits at log10(total count), the
/// resolution of the measurement, or just after the previous point.
fn x_of(p: f64, total_count: u64, previous_x: f64) -> f64 {
    if p < 1.0 {
        (1.0 / (1.0 - p)).log10()
    } else {
        (total_count.max(1) as f64).log10().max(previous_x)
    }
}

/// "0%", "90%", "99%", "99.9%", ... for x = 0, 1, 2, 3, ...
fn percentile_label(nines: usize) -> String {
    match nines {
        0 => "0%".into(),
        1 => "90%".into(),
        k => format!("99.{}%", "9".repeat(k - 2)).replace(".%", "%"),
    }
}

fn percentile_chart(curves: &[PercentileCurve], deadline_us: Option<f64>, title: &str) -> Chart {
    let mut lines = Vec::new();
    let mut notes = Vec::new();
    let mut x_max: f64 = 2.0;
    let mut y_max = deadline_us.unwrap_or(0.0);
    for (i, c) in curves.iter().enumerate() {
        let mut previous = 0.0;
        let points: Vec<(f64, f64)> = c
            .points
            .iter()
            .map(|&(p, v)| {
                previous = x_of(p, c.total_count, previous);
                (previous, v)
            })
            .collect();
        x_max = x_max.max(previous);
        y_max = y_max.max(c.max_us());
        let max = match c.above_range {
            Some(a) => format!(
                "max {} µs ({} above the {} µs range, drawn at it)",
                significant(c.largest_us(), 3),
                a.count,
                a.bound_us
            ),
            None => format!("max {} µs", significant(c.max_us(), 3)),
        };
        let label = format!(
            "{}: median {} µs, p99.9 {} µs, {max} (n = {})",
            c.label,
            significant(c.value_at(0.5), 3),
            significant(c.value_at(0.999), 3),
            c.total_count
        );
        if let Some(d) = deadline_us.filter(|d| c.largest_us() > *d) {
            let on_time = c
                .points
                .iter()
                .filter(|p| p.1 <= d)
                .map(|p| p.0)
                .fold(0.0, f64::max);
            // Samples clamped below the deadline could each be late or not: only their
            // count bounds the late fraction.
            let late = match c.above_range {
                Some(a) if a.bound_us <= d => a.count as f64 / c.total_count.max(1) as f64,
                _ => 1.0 - on_time,
            };
            notes.push(format!(
                "{}: over the deadline; at most {}% of the samples are late (resolution of the distribution)",
                c.label,
                significant(late * 100.0, 3)
            ));
        }
        lines.push(Line::new(label, points, PALETTE[i % PALETTE.len()]).width(2));
    }
    let x_max = x_max.ceil();
    if let Some(d) = deadline_us {
        lines.push(
            Line::new(
                format!("deadline: control period {d} µs"),
                vec![(0.0, d), (x_max, d)],
                DEADLINE,
            )
            .width(2)
            .dashed(),
        );
    }
    let nines = x_max as usize;
    let mut values: Vec<f64> = (0..=nines).map(|k| k as f64).collect();
    let mut labels: Vec<String> = (0..=nines).map(percentile_label).collect();
    values.insert(1, 2f64.log10());
    labels.insert(1, "50%".into());
    let y_hi = if y_max > 0.0 { y_max * 1.08 } else { 1.0 };
    Chart {
        title: title.to_string(),
        x_desc: "Percentile (log scale of 1/(1 − percentile))".into(),
        y_desc: "Latency [µs]".into(),
        x: (0.0, x_max),
        y: (0.0, y_hi),
        x_ticks: Ticks { values, labels },
        y_ticks: Ticks::nice(0.0, y_hi, 7),
        lines,
        notes,
        band: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_ticks_read_like_hdrhistogram() {
        let l: Vec<String> = (0..6).map(percentile_label).collect();
        assert_eq!(l, ["0%", "90%", "99%", "99.9%", "99.99%", "99.999%"]);
        assert!((x_of(0.999, 10, 0.0) - 3.0).abs() < 1e-9);
        assert_eq!(x_of(1.0, 10_000, 2.0), 4.0);
    }

    #[test]
    fn clamped_samples_bound_the_late_fraction_and_give_the_exact_max() {
        use crate::plot::hgrm::AboveRange;
        // 8 of 300 samples clamped at a 200 µs bound, below the 1000 µs deadline: they may
        // or may not be late, so at most 8/300 are.
        let mut points: Vec<(f64, f64)> = (0..=20).map(|i| (i as f64 / 25.0, 100.0)).collect();
        points.push((1.0, 200.0));
        let curve = PercentileCurve {
            label: "wake-up".into(),
            points,
            total_count: 300,
            above_range: Some(AboveRange {
                count: 8,
                bound_us: 200.0,
                exact_max_us: 3855.0,
            }),
        };
        let chart = percentile_chart(&[curve], Some(1000.0), "t");
        assert!(
            chart.lines[0]
                .label
                .contains("max 3855 µs (8 above the 200 µs range, drawn at it)"),
            "{}",
            chart.lines[0].label
        );
        assert_eq!(chart.notes.len(), 1);
        assert!(
            chart.notes[0].contains("at most 2.67% of the samples are late"),
            "{}",
            chart.notes[0]
        );
    }
}
