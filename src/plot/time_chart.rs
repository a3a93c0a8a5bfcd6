//! A chart of signals against time, from full-rate samples: picks the window, decimates
//! (M4, about one bucket per pixel), chooses an SI prefix and round ticks, and names what
//! it had to leave off the scale.
use plotters::style::RGBColor;

use super::axis::{Ticks, UnitScale, y_range};
use super::chart::{Chart, Line};
use super::decimate::{m4, staircase};

/// Decimation buckets: about the plot area's width in pixels.
const BUCKETS: usize = 850;

/// One signal sampled at `t`, and how its line is drawn (a [`Line`] whose points
/// [`time_chart`] fills in).
pub(crate) struct Signal<'a> {
    pub(crate) line: Line,
    pub(crate) t: &'a [f64],
    pub(crate) y: &'a [f64],
}

impl<'a> Signal<'a> {
    pub(crate) fn new(
        label: impl Into<String>,
        t: &'a [f64],
        y: &'a [f64],
        color: RGBColor,
    ) -> Self {
        Signal {
            line: Line::new(label, Vec::new(), color),
            t,
            y,
        }
    }

    pub(crate) fn width(mut self, width: u32) -> Self {
        self.line = self.line.width(width);
        self
    }

    pub(crate) fn dashed(mut self) -> Self {
        self.line = self.line.dashed();
        self
    }

    /// Indices of the samples within `[t0, t1]`.
    fn window(&self, (t0, t1): (f64, f64)) -> std::ops::Range<usize> {
        let n = self.t.len().min(self.y.len());
        self.t[..n].partition_point(|&v| v < t0)..self.t[..n].partition_point(|&v| v <= t1)
    }
}

/// What the chart is of.
pub(crate) struct TimeChartSpec<'a> {
    pub(crate) title: String,
    /// Axis description without the unit, e.g. "Control torque τ1".
    pub(crate) y_name: String,
    /// Base unit, e.g. "Nm"; empty for a unitless extra column.
    pub(crate) unit: &'a str,
    pub(crate) window: (f64, f64),
    /// Draw the samples as a zero-order hold (for a zoom where single ticks are visible).
    pub(crate) hold: bool,
    pub(crate) band: Option<(f64, f64, String)>,
}

/// Builds the chart of `signals` over `spec.window`.
pub(crate) fn time_chart(spec: TimeChartSpec<'_>, signals: &[Signal<'_>]) -> Chart {
    let window = spec.window;
    let in_window: Vec<&[f64]> = signals.iter().map(|s| &s.y[s.window(window)]).collect();
    let range = y_range(&in_window);
    let scale = if spec.unit.is_empty() {
        UnitScale::ONE
    } else {
        UnitScale::for_magnitude(range.lo.abs().max(range.hi.abs()))
    };
    let unit = format!("{}{}", scale.prefix, spec.unit);
    let (lo, hi) = (range.lo * scale.factor, range.hi * scale.factor);

    let mut notes = Vec::new();
    let mut lines = Vec::new();
    for (s, y) in signals.iter().zip(&in_window) {
        let dropped = y.iter().filter(|v| !v.is_finite()).count();
        if dropped > 0 {
            notes.push(format!(
                "{}: {dropped} non-finite samples (NaN/inf) not drawn",
                s.line.label
            ));
        }
        if range.clipped {
            let start = s.window(window).start;
            let arg = |better: fn(f64, f64) -> bool| {
                y.iter().enumerate().filter(|(_, v)| v.is_finite()).fold(
                    None,
                    |acc: Option<(usize, f64)>, (i, &v)| match acc {
                        Some((_, b)) if !better(v, b) => acc,
                        _ => Some((i, v)),
                    },
                )
            };
            for (extreme, beyond) in [(arg(|a, b| a > b), hi), (arg(|a, b| a < b), lo)] {
                if let Some((i, v)) = extreme {
                    let shown = v * scale.factor;
                    if (beyond == hi && shown > hi) || (beyond == lo && shown < lo) {
                        notes.push(format!(
                            "off scale: {} reaches {} {unit} at t = {:.4} s",
                            s.line.label,
                            significant(shown, 4),
                            s.t[start + i]
                        ));
                    }
                }
            }
        }
        let range_idx = s.window(window);
        let decimated = range_idx.len() > 4 * BUCKETS;
        let mut points: Vec<(f64, f64)> = m4(s.t, s.y, window, BUCKETS)
            .into_iter()
            .map(|(t, v)| (t, v * scale.factor))
            .collect();
        if spec.hold && !decimated {
            points = staircase(&points);
        }
        lines.push(Line {
            points,
            ..s.line.clone()
        });
    }

    let y_desc = if unit.is_empty() {
        spec.y_name
    } else {
        format!("{} [{unit}]", spec.y_name)
    };
    Chart {
        title: spec.title,
        x_desc: "Time t [s]".into(),
        y_desc,
        x: window,
        y: (lo, hi),
        x_ticks: Ticks::nice(window.0, window.1, 10),
        y_ticks: Ticks::nice(lo, hi, 7),
        lines,
        notes,
        band: spec.band,
    }
}

/// `v` rounded to `digits` significant digits, without exponent for everyday magnitudes.
pub(crate) fn significant(v: f64, digits: i32) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let magnitude = v.abs().log10().floor() as i32;
    let decimals = (digits - 1 - magnitude).max(0) as usize;
    super::axis::format_fixed(v, decimals)
}
