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
use super::chart::{Chart, PALETTE};
use super::image_file::{FigureDir, ImageFormat};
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
    let mut out = FigureDir::create(out_dir, options.format)?;
    let frame = Frame {
        name: &options.title,
        t,
        full,
        zoom,
    };
    for j in 1..=trace.joints() {
        frame.following(trace, j, &TRACKING, &mut out)?;
        frame.torque_figures(trace, j, &mut out)?;
        if trace.has_d_hat() {
            frame.following(trace, j, &OBSERVER, &mut out)?;
        }
    }
    for column in &options.extra_columns {
        let y = trace.column(column).unwrap_or(&[]);
        let chart = time_chart(
            TimeChartSpec {
                title: format!("{} — {column}", frame.name),
                y_name: column.clone(),
                unit: "",
                window: full,
                hold: false,
                band: None,
            },
            &[Signal::new(column.clone(), t, y, PALETTE[0])],
        );
        out.emit(&format!("column_{}", file_safe(column)), &chart)?;
    }
    Ok(out.written())
}

/// A pair of figures of one joint: a reference and the signal that follows it, on an axis
/// in the follower's unit, then the error between them. Labels are the legend's.
struct Following {
    /// The first figure's file stem (after `joint{j}_`) and title (after `joint {j}: `).
    stem: &'static str,
    what: &'static str,
    /// The first figure's axis name, after `Joint {j} `.
    axis: &'static str,
    reference: (&'static str, Quantity),
    follower: (&'static str, Quantity),
    /// The error figure's file stem, title and signal.
    error_stem: &'static str,
    error_what: &'static str,
    error: (&'static str, Quantity),
}

/// Trajectory tracking (Figs. 3, 6, 9) and the tracking error (Figs. 4, 7, 10).
const TRACKING: Following = Following {
    stem: "tracking",
    what: "trajectory tracking",
    axis: "position",
    reference: ("master, delayed: q_ref = q_m(t − T)", Quantity::QRef),
    follower: ("slave: q_s", Quantity::Q),
    error_stem: "error",
    error_what: "tracking error",
    error: ("e = q_s − q_ref", Quantity::Error),
};

/// The disturbance against the DOB estimate (Fig. 12) and the estimation error (Fig. 13).
const OBSERVER: Following = Following {
    stem: "disturbance",
    what: "disturbance and DOB estimate",
    axis: "disturbance",
    reference: ("disturbance d", Quantity::D),
    follower: ("DOB estimate d_hat", Quantity::DHat),
    error_stem: "dob_error",
    error_what: "DOB estimation error",
    error: ("d − d_hat", Quantity::DobError),
};

/// What every figure of one trace shares: the scenario name in the titles, the time axis,
/// the whole run's window (snapped to round ticks) and the torque zoom's.
struct Frame<'a> {
    name: &'a str,
    t: &'a [f64],
    full: (f64, f64),
    zoom: (f64, f64),
}

impl Frame<'_> {
    /// A chart titled `{name} — {what}` with `q`'s axis over `window`.
    fn spec(
        &self,
        what: &str,
        q: Quantity,
        window: (f64, f64),
        hold: bool,
        band: Option<(f64, f64, String)>,
    ) -> TimeChartSpec<'static> {
        TimeChartSpec {
            title: format!("{} — {what}", self.name),
            y_name: q.axis_name().to_string(),
            unit: q.unit(),
            window,
            hold,
            band,
        }
    }

    /// The whole run of one signal `y` of quantity `q`.
    fn single(&self, what: &str, q: Quantity, label: &str, y: &[f64]) -> Chart {
        time_chart(
            self.spec(what, q, self.full, false, None),
            &[Signal::new(label, self.t, y, PALETTE[0])],
        )
    }

    /// The whole run of a reference (drawn wide) and the signal that should follow it, on
    /// an axis called `y_name`.
    fn pair(
        &self,
        what: &str,
        q: Quantity,
        y_name: String,
        reference: (&str, &[f64]),
        follower: (&str, &[f64]),
    ) -> Chart {
        time_chart(
            TimeChartSpec {
                y_name,
                ..self.spec(what, q, self.full, false, None)
            },
            &[
                Signal::new(reference.0, self.t, reference.1, PALETTE[0]).width(3),
                Signal::new(follower.0, self.t, follower.1, PALETTE[1]),
            ],
        )
    }

    /// A reference and the signal that follows it (`joint{j}_{stem}`), then the error
    /// between them (`joint{j}_{error_stem}`), as `figures` describes them.
    fn following(
        &self,
        trace: &Trace,
        j: usize,
        figures: &Following,
        out: &mut FigureDir,
    ) -> Result<(), PlotError> {
        let (reference_label, reference) = figures.reference;
        let (follower_label, follower) = figures.follower;
        let reference = trace.quantity(reference, j)?;
        let follower = trace.quantity(follower, j)?;
        let chart = self.pair(
            &format!("joint {j}: {}", figures.what),
            figures.follower.1,
            format!("Joint {j} {}", figures.axis),
            (reference_label, &reference),
            (follower_label, &follower),
        );
        out.emit(&format!("joint{j}_{}", figures.stem), &chart)?;
        let (error_label, error) = figures.error;
        let chart = self.single(
            &format!("joint {j}: {}", figures.error_what),
            error,
            error_label,
            &trace.quantity(error, j)?,
        );
        out.emit(&format!("joint{j}_{}", figures.error_stem), &chart)
    }

    /// Joint `j`'s torque (Figs. 5, 8, 11), with the zoom band, and the zoom itself.
    fn torque_figures(
        &self,
        trace: &Trace,
        j: usize,
        out: &mut FigureDir,
    ) -> Result<(), PlotError> {
        let tau = trace.quantity(Quantity::Tau, j)?;
        let (z0, z1) = self.zoom;
        let chart = time_chart(
            self.spec(
                &format!("joint {j}: control torque"),
                Quantity::Tau,
                self.full,
                false,
                Some((z0, z1, "zoom".to_string())),
            ),
            &[Signal::new("τ (applied)", self.t, &tau, PALETTE[0])],
        );
        out.emit(&format!("joint{j}_torque"), &chart)?;
        let chart = time_chart(
            self.spec(
                &format!("joint {j}: control torque, t = {z0:.2}–{z1:.2} s"),
                Quantity::Tau,
                self.zoom,
                true,
                None,
            ),
            &[Signal::new(
                "τ (applied, held for one tick)",
                self.t,
                &tau,
                PALETTE[0],
            )],
        );
        out.emit(&format!("joint{j}_torque_zoom"), &chart)
    }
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
