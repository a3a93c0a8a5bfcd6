//! The figures of the paper's Section IV, per joint, from a trace: trajectory tracking
//! (Figs. 3, 6, 9), tracking error (Figs. 4, 7, 10), control torque with a zoom that shows
//! the chattering (Figs. 5, 8, 11), disturbance against the DOB estimate (Fig. 12) and the
//! DOB estimation error (Fig. 13); the last two only when the run had an observer.
//!
//! ```no_run
//! use teleop::plot::{FigureOptions, ImageFormat, read_trace, write_trace_figures};
//!
//! let trace = read_trace("exp3.csv".as_ref())?;
//! let options = FigureOptions::new("exp3").format(ImageFormat::Png);
//! for path in write_trace_figures(&trace, "figures".as_ref(), &options)? {
//!     println!("{}", path.display());
//! }
//! # Ok::<(), teleop::plot::PlotError>(())
//! ```
use std::path::{Path, PathBuf};

use super::axis::snap_to_ticks;
use super::chart::{PALETTE, render_svg};
use super::image_file::{self, ImageFormat};
use super::time_chart::{Signal, TimeChartSpec, time_chart};
use super::{PlotError, Quantity, Trace};

/// How to draw a trace's figures.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureOptions {
    /// Scenario name, shown in every title.
    pub title: String,
    pub format: ImageFormat,
    /// Time window (s) of the torque zoom; `None` picks [`default_zoom`].
    pub zoom: Option<(f64, f64)>,
    /// Extra (non-standard) columns to plot against time, one figure each.
    pub extra_columns: Vec<String>,
}

impl FigureOptions {
    /// SVG, default zoom, no extra columns.
    pub fn new(title: impl Into<String>) -> Self {
        FigureOptions {
            title: title.into(),
            format: ImageFormat::Svg,
            zoom: None,
            extra_columns: Vec::new(),
        }
    }

    pub fn format(mut self, format: ImageFormat) -> Self {
        self.format = format;
        self
    }

    pub fn zoom(mut self, t0_s: f64, t1_s: f64) -> Self {
        self.zoom = Some((t0_s, t1_s));
        self
    }

    pub fn extra_column(mut self, name: impl Into<String>) -> Self {
        self.extra_columns.push(name.into());
        self
    }
}

/// The zoom window used when none is given: 0.2 s (or a tenth of a shorter run) starting
/// at three quarters of the run, late enough that start-up transients are over; the start
/// is rounded to half the window's length when that keeps it inside the run.
///
/// ```
/// assert_eq!(teleop::plot::default_zoom(0.0, 40.0), (30.0, 30.2));
/// assert_eq!(teleop::plot::default_zoom(0.0, 19.999), (15.0, 15.2));
/// ```
pub fn default_zoom(t_first_s: f64, t_last_s: f64) -> (f64, f64) {
    let duration = t_last_s - t_first_s;
    let length = 0.2f64.min(duration / 10.0);
    let start = t_first_s + 0.75 * duration;
    let grid = length / 2.0;
    let rounded = (start / grid).round() * grid;
    let start = if grid > 0.0 && rounded >= t_first_s && rounded + length <= t_last_s {
        rounded
    } else {
        start
    };
    (start, (start + length).min(t_last_s))
}

/// Checks a zoom window against the trace's time span.
pub(crate) fn check_zoom(trace_t: &[f64], zoom: (f64, f64)) -> Result<(f64, f64), PlotError> {
    let (first, last) = (trace_t[0], trace_t[trace_t.len() - 1]);
    let inside = trace_t
        .iter()
        .filter(|&&t| t >= zoom.0 && t <= zoom.1)
        .count();
    if zoom.1.partial_cmp(&zoom.0) != Some(std::cmp::Ordering::Greater) || inside < 2 {
        return Err(PlotError::option(
            "zoom",
            format!("{}:{}", zoom.0, zoom.1),
            format!("T0 < T1 with at least two samples inside; the trace spans {first}..{last} s"),
        ));
    }
    Ok(zoom)
}

/// Writes every figure of `trace` into `out_dir` (created if needed) and returns their
/// paths: per joint `j`, `joint{j}_tracking`, `joint{j}_error`, `joint{j}_torque`,
/// `joint{j}_torque_zoom` and, with an observer, `joint{j}_disturbance` and
/// `joint{j}_dob_error`; then `column_{name}` per extra column. The extension is the
/// format's (`.svg`, `.png`).
pub fn write_trace_figures(
    trace: &Trace,
    out_dir: &Path,
    options: &FigureOptions,
) -> Result<Vec<PathBuf>, PlotError> {
    let t = trace.t();
    if t.len() < 2 {
        return Err(PlotError::Trace {
            message: format!(
                "a figure needs at least two rows, the trace has {}",
                t.len()
            ),
        });
    }
    let full = snap_to_ticks(t[0], t[t.len() - 1], 10);
    let zoom = check_zoom(
        t,
        options.zoom.unwrap_or_else(|| default_zoom(full.0, full.1)),
    )?;
    for name in &options.extra_columns {
        if trace.column(name).is_none() {
            return Err(PlotError::option(
                "column",
                name,
                format!(
                    "one of the trace's columns: {}",
                    trace.column_names().collect::<Vec<_>>().join(",")
                ),
            ));
        }
    }
    image_file::create_dir(out_dir)?;
    let name = &options.title;
    let mut written = Vec::new();
    let mut emit = |stem: String, chart| -> Result<(), PlotError> {
        let path = image_file::path_in(out_dir, &stem, options.format);
        image_file::write(&render_svg(&chart)?, &path, options.format)?;
        written.push(path);
        Ok(())
    };
    let spec = |title: String, q: Quantity, window, hold, band| TimeChartSpec {
        title,
        y_name: q.axis_name().to_string(),
        unit: q.unit(),
        window,
        hold,
        band,
    };
    for j in 1..=trace.joints() {
        let q_s = trace.quantity(Quantity::Q, j)?;
        let q_ref = trace.quantity(Quantity::QRef, j)?;
        let chart = time_chart(
            TimeChartSpec {
                y_name: format!("Joint {j} position"),
                ..spec(
                    format!("{name} — joint {j}: trajectory tracking"),
                    Quantity::Q,
                    full,
                    false,
                    None,
                )
            },
            &[
                Signal::new("master, delayed: q_ref = q_m(t − T)", t, &q_ref, PALETTE[0]).width(3),
                Signal::new("slave: q_s", t, &q_s, PALETTE[1]),
            ],
        );
        emit(format!("joint{j}_tracking"), chart)?;

        let e = trace.quantity(Quantity::Error, j)?;
        let chart = time_chart(
            spec(
                format!("{name} — joint {j}: tracking error"),
                Quantity::Error,
                full,
                false,
                None,
            ),
            &[Signal::new("e = q_s − q_ref", t, &e, PALETTE[0])],
        );
        emit(format!("joint{j}_error"), chart)?;

        let tau = trace.quantity(Quantity::Tau, j)?;
        let band = Some((zoom.0, zoom.1, "zoom".to_string()));
        let chart = time_chart(
            spec(
                format!("{name} — joint {j}: control torque"),
                Quantity::Tau,
                full,
                false,
                band,
            ),
            &[Signal::new("τ (applied)", t, &tau, PALETTE[0])],
        );
        emit(format!("joint{j}_torque"), chart)?;
        let chart = time_chart(
            spec(
                format!(
                    "{name} — joint {j}: control torque, t = {:.2}–{:.2} s",
                    zoom.0, zoom.1
                ),
                Quantity::Tau,
                zoom,
                true,
                None,
            ),
            &[Signal::new(
                "τ (applied, held for one tick)",
                t,
                &tau,
                PALETTE[0],
            )],
        );
        emit(format!("joint{j}_torque_zoom"), chart)?;

        if trace.has_d_hat() {
            let d = trace.quantity(Quantity::D, j)?;
            let d_hat = trace.quantity(Quantity::DHat, j)?;
            let chart = time_chart(
                TimeChartSpec {
                    y_name: format!("Joint {j} disturbance"),
                    ..spec(
                        format!("{name} — joint {j}: disturbance and DOB estimate"),
                        Quantity::D,
                        full,
                        false,
                        None,
                    )
                },
                &[
                    Signal::new("disturbance d", t, &d, PALETTE[0]).width(3),
                    Signal::new("DOB estimate d_hat", t, &d_hat, PALETTE[1]),
                ],
            );
            emit(format!("joint{j}_disturbance"), chart)?;
            let err = trace.quantity(Quantity::DobError, j)?;
            let chart = time_chart(
                spec(
                    format!("{name} — joint {j}: DOB estimation error"),
                    Quantity::DobError,
                    full,
                    false,
                    None,
                ),
                &[Signal::new("d − d_hat", t, &err, PALETTE[0])],
            );
            emit(format!("joint{j}_dob_error"), chart)?;
        }
    }
    for column in &options.extra_columns {
        let y = trace.column(column).unwrap_or(&[]);
        let chart = time_chart(
            TimeChartSpec {
                title: format!("{name} — {column}"),
                y_name: column.clone(),
                unit: "",
                window: full,
                hold: false,
                band: None,
            },
            &[Signal::new(column.clone(), t, y, PALETTE[0])],
        );
        emit(format!("column_{}", file_safe(column)), chart)?;
    }
    Ok(written)
}

/// `name` with everything but ASCII letters, digits, `_` and `-` replaced by `_`.
pub(crate) fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}
