//! The same quantity from several runs on one figure, the way the paper holds its
//! experiments against each other (e.g. SMC against SMC-DOB torque).
//!
//! ```no_run
//! use teleop::plot::{FigureOptions, Quantity, read_trace, write_comparison};
//!
//! let smc = read_trace("exp2.csv".as_ref())?;
//! let dob = read_trace("exp3.csv".as_ref())?;
//! let written = write_comparison(
//!     &[("SMC β = 7", &smc), ("SMC-DOB δ = 0.2", &dob)],
//!     Quantity::Tau,
//!     1,
//!     "figures".as_ref(),
//!     &FigureOptions::new("SMC vs SMC-DOB"),
//! )?;
//! # Ok::<(), teleop::plot::PlotError>(())
//! ```
use std::borrow::Cow;
use std::path::{Path, PathBuf};

use super::axis::snap_to_ticks;
use super::chart::PALETTE;
use super::figures::{FigureOptions, check_zoom, default_zoom};
use super::image_file::FigureDir;
use super::time_chart::{Signal, TimeChartSpec, time_chart};
use super::{PlotError, Quantity, Trace};

/// Writes `compare_joint{joint}_{quantity}` into `out_dir` with one line per run, plus
/// `compare_joint{joint}_{quantity}_zoom` for the torque or when `options.zoom` is set.
/// The time axis spans all runs; the zoom defaults to [`default_zoom`] of the first run.
pub fn write_comparison(
    runs: &[(&str, &Trace)],
    quantity: Quantity,
    joint: usize,
    out_dir: &Path,
    options: &FigureOptions,
) -> Result<Vec<PathBuf>, PlotError> {
    let Some((_, first)) = runs.first() else {
        return Err(PlotError::option("traces", "", "at least one trace"));
    };
    let data = runs
        .iter()
        .map(|(label, trace)| {
            trace
                .quantity(quantity, joint)
                .map_err(|e| PlotError::option("trace", *label, e.to_string()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let reference = match quantity {
        Quantity::Q => Some(first.quantity(Quantity::QRef, joint)?),
        _ => None,
    };
    if let Some((label, r)) = runs.iter().find(|(_, r)| r.len() < 2) {
        return Err(PlotError::option(
            "trace",
            *label,
            format!("at least two rows (it has {})", r.len()),
        ));
    }
    let full = full_span(runs);
    let lines = Lines {
        runs,
        data: &data,
        reference: reference.as_deref(),
    };
    let mut out = FigureDir::create(out_dir, options.format)?;
    let stem = format!("compare_joint{joint}_{}", quantity.name());
    let title = format!(
        "{} — joint {joint}: {}",
        options.title,
        quantity.axis_name()
    );
    let spec = |title: String, window: (f64, f64), hold: bool| TimeChartSpec {
        title,
        y_name: quantity.axis_name().to_string(),
        unit: quantity.unit(),
        window,
        hold,
        band: None,
    };
    let chart = time_chart(spec(title.clone(), full, false), &lines.signals(false));
    out.emit(&stem, &chart)?;

    if options.zoom.is_some() || quantity == Quantity::Tau {
        let zoom = check_zoom(
            first.t(),
            options
                .zoom
                .unwrap_or_else(|| default_zoom(first.t()[0], first.t()[first.len() - 1])),
        )?;
        let chart = time_chart(
            spec(
                format!("{title}, t = {:.2}–{:.2} s", zoom.0, zoom.1),
                zoom,
                true,
            ),
            &lines.signals(true),
        );
        out.emit(&format!("{stem}_zoom"), &chart)?;
    }
    Ok(out.written())
}

/// The time axis over all runs, snapped to round ticks.
fn full_span(runs: &[(&str, &Trace)]) -> (f64, f64) {
    let t_first = runs
        .iter()
        .map(|(_, r)| r.t()[0])
        .fold(f64::INFINITY, f64::min);
    let t_last = runs
        .iter()
        .map(|(_, r)| r.t()[r.len() - 1])
        .fold(f64::NEG_INFINITY, f64::max);
    snap_to_ticks(t_first, t_last, 10)
}

/// The lines of a comparison: each run's quantity (`data`, in the order of `runs`), and
/// for positions the first run's delayed reference.
struct Lines<'a> {
    runs: &'a [(&'a str, &'a Trace)],
    data: &'a [Cow<'a, [f64]>],
    reference: Option<&'a [f64]>,
}

impl Lines<'_> {
    /// The signals, the reference first (dashed); `hold` labels them for the zoom.
    fn signals(&self, hold: bool) -> Vec<Signal<'_>> {
        let mut s: Vec<Signal<'_>> = self
            .runs
            .iter()
            .zip(self.data)
            .enumerate()
            .map(|(i, ((label, trace), y))| {
                let label = if hold {
                    format!("{label} (held for one tick)")
                } else {
                    (*label).to_string()
                };
                Signal::new(label, trace.t(), y, PALETTE[i % PALETTE.len()])
            })
            .collect();
        if let Some(q_ref) = self.reference {
            let (label, first) = self.runs[0];
            let label = format!("master, delayed: q_ref ({label})");
            s.insert(
                0,
                Signal::new(label, first.t(), q_ref, PALETTE[6])
                    .width(2)
                    .dashed(),
            );
        }
        s
    }
}
