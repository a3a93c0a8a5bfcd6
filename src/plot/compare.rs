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
use std::path::{Path, PathBuf};

use super::axis::snap_to_ticks;
use super::chart::{PALETTE, render_svg};
use super::figures::{FigureOptions, check_zoom, default_zoom};
use super::image_file;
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
    let t_first = runs
        .iter()
        .map(|(_, r)| r.t()[0])
        .fold(f64::INFINITY, f64::min);
    let t_last = runs
        .iter()
        .map(|(_, r)| r.t()[r.len() - 1])
        .fold(f64::NEG_INFINITY, f64::max);
    let full = snap_to_ticks(t_first, t_last, 10);

    let signals = |hold: bool| -> Vec<Signal<'_>> {
        let mut s: Vec<Signal<'_>> = runs
            .iter()
            .zip(&data)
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
        if let Some(q_ref) = &reference {
            let label = format!("master, delayed: q_ref ({})", runs[0].0);
            s.insert(
                0,
                Signal::new(label, first.t(), q_ref, PALETTE[6])
                    .width(2)
                    .dashed(),
            );
        }
        s
    };
    image_file::create_dir(out_dir)?;
    let stem = format!("compare_joint{joint}_{}", quantity.name());
    let title = format!(
        "{} — joint {joint}: {}",
        options.title,
        quantity.axis_name()
    );
    let mut written = Vec::new();

    let path = image_file::path_in(out_dir, &stem, options.format);
    let chart = time_chart(
        TimeChartSpec {
            title: title.clone(),
            y_name: quantity.axis_name().to_string(),
            unit: quantity.unit(),
            window: full,
            hold: false,
            band: None,
        },
        &signals(false),
    );
    image_file::write(&render_svg(&chart)?, &path, options.format)?;
    written.push(path);

    if options.zoom.is_some() || quantity == Quantity::Tau {
        let zoom = check_zoom(
            first.t(),
            options
                .zoom
                .unwrap_or_else(|| default_zoom(first.t()[0], first.t()[first.len() - 1])),
        )?;
        let path = image_file::path_in(out_dir, &format!("{stem}_zoom"), options.format);
        let chart = time_chart(
            TimeChartSpec {
                title: format!("{title}, t = {:.2}–{:.2} s", zoom.0, zoom.1),
                y_name: quantity.axis_name().to_string(),
                unit: quantity.unit(),
                window: zoom,
                hold: true,
                band: None,
            },
            &signals(true),
        );
        image_file::write(&render_svg(&chart)?, &path, options.format)?;
        written.push(path);
    }
    Ok(written)
}
