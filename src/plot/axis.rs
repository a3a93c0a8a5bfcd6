//! Axis ranges, ticks and units a reader can trust: round tick values with a fixed number
//! of decimals, SI prefixes instead of long decimals, and a y range that is not flattened by
//! a single spike (what is left off the scale is named on the figure).

/// Tick positions and their labels.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Ticks {
    pub(crate) values: Vec<f64>,
    pub(crate) labels: Vec<String>,
}

impl Ticks {
    /// Round ticks (1, 2 or 5 times a power of ten) covering `[lo, hi]`, at most about
    /// `max_ticks`, all formatted with the same number of decimals.
    pub(crate) fn nice(lo: f64, hi: f64, max_ticks: usize) -> Ticks {
        let step = nice_step(lo, hi, max_ticks);
        // The fewest decimals that write every multiple of the step exactly (0.25 needs 2).
        let decimals = (0..=12)
            .find(|d| {
                let scaled = step * 10f64.powi(*d);
                (scaled - scaled.round()).abs() < 1e-6 * scaled.max(1.0)
            })
            .unwrap_or(12) as usize;
        let first = (lo / step - 1e-9).ceil() as i64;
        let last = (hi / step + 1e-9).floor() as i64;
        let values: Vec<f64> = (first..=last).map(|k| k as f64 * step).collect();
        let labels = values.iter().map(|v| format_fixed(*v, decimals)).collect();
        Ticks { values, labels }
    }

    /// The label of the tick nearest to `v` (plotters asks by value).
    pub(crate) fn label_for(&self, v: f64) -> String {
        self.values
            .iter()
            .zip(&self.labels)
            .min_by(|a, b| (a.0 - v).abs().total_cmp(&(b.0 - v).abs()))
            .map(|(_, l)| l.clone())
            .unwrap_or_default()
    }
}

/// The tick step [`Ticks::nice`] uses: 1, 2, 2.5 or 5 times a power of ten.
fn nice_step(lo: f64, hi: f64, max_ticks: usize) -> f64 {
    let span = (hi - lo).abs().max(f64::MIN_POSITIVE);
    let raw = span / max_ticks.max(1) as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|s| *s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * magnitude)
}

/// `[lo, hi]` widened to the neighbouring ticks when they are within 1 % of the span, so a
/// run from 0 to 19.999 s gets an axis from 0 to 20 s with its last tick labelled.
pub(crate) fn snap_to_ticks(lo: f64, hi: f64, max_ticks: usize) -> (f64, f64) {
    let step = nice_step(lo, hi, max_ticks);
    let slack = 0.01 * (hi - lo);
    let lo_tick = (lo / step + 1e-9).floor() * step;
    let hi_tick = (hi / step - 1e-9).ceil() * step;
    (
        if lo - lo_tick <= slack { lo_tick } else { lo },
        if hi_tick - hi <= slack { hi_tick } else { hi },
    )
}

/// `v` with `decimals` decimals, never "-0.0".
pub(crate) fn format_fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// An SI prefix that keeps tick labels short: values are multiplied by `factor` and the
/// unit is written `prefix` + unit (e.g. 0.0012 rad is shown as 1.2 mrad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct UnitScale {
    pub(crate) factor: f64,
    pub(crate) prefix: &'static str,
}

impl UnitScale {
    pub(crate) const ONE: UnitScale = UnitScale {
        factor: 1.0,
        prefix: "",
    };

    /// The prefix for data whose largest magnitude is `max_abs`.
    pub(crate) fn for_magnitude(max_abs: f64) -> UnitScale {
        let (factor, prefix) = match max_abs {
            m if !m.is_finite() || m == 0.0 => (1.0, ""),
            m if m >= 1e4 => (1e-3, "k"),
            m if m < 1e-4 => (1e6, "µ"),
            m if m < 0.05 => (1e3, "m"),
            _ => (1.0, ""),
        };
        UnitScale { factor, prefix }
    }
}

/// A y range for the finite values of `data`, with what fell outside it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct YRange {
    pub(crate) lo: f64,
    pub(crate) hi: f64,
    /// True when rare extreme samples lie outside `[lo, hi]`.
    pub(crate) clipped: bool,
}

/// The y range of the finite values in `data`. When fewer than 0.5 % of the samples reach
/// more than a whole robust span (0.1 % .. 99.9 % quantiles) beyond it, as with the
/// one-tick torque spike when the master starts, the range is the robust one and
/// `clipped` is set, so the rest of the run stays readable; the caller then names the
/// off-scale extremes on the figure.
pub(crate) fn y_range(data: &[&[f64]]) -> YRange {
    let mut v: Vec<f64> = data
        .iter()
        .flat_map(|d| d.iter().copied())
        .filter(|x| x.is_finite())
        .collect();
    if v.is_empty() {
        return YRange {
            lo: -1.0,
            hi: 1.0,
            clipped: false,
        };
    }
    v.sort_unstable_by(f64::total_cmp);
    let n = v.len();
    let (min, max) = (v[0], v[n - 1]);
    let q = |p: f64| v[((n - 1) as f64 * p).round() as usize];
    let (q_lo, q_hi) = (q(0.001), q(0.999));
    let span = q_hi - q_lo;
    let far = span > 0.0 && (max - q_hi > span || q_lo - min > span);
    let (lo, hi, clipped) = if far && n >= 1000 {
        let lo = if q_lo - min > span { q_lo } else { min };
        let hi = if max - q_hi > span { q_hi } else { max };
        (lo, hi, true)
    } else {
        (min, max, false)
    };
    let pad = if hi > lo {
        0.06 * (hi - lo)
    } else {
        0.1 * lo.abs().max(1e-9)
    };
    YRange {
        lo: lo - pad,
        hi: hi + pad,
        clipped,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_equally_formatted() {
        let t = Ticks::nice(-0.23, 0.41, 6);
        assert_eq!(t.labels, vec!["-0.2", "0.0", "0.2", "0.4"]);
        let t = Ticks::nice(0.0, 40.0, 8);
        assert_eq!(
            t.labels,
            vec!["0", "5", "10", "15", "20", "25", "30", "35", "40"]
        );
        let t = Ticks::nice(-0.6, 0.6, 5);
        assert_eq!(t.labels, vec!["-0.50", "-0.25", "0.00", "0.25", "0.50"]);
    }

    #[test]
    fn run_ends_snap_to_the_next_tick_only_when_close() {
        assert_eq!(snap_to_ticks(0.0, 19.999, 10), (0.0, 20.0));
        assert_eq!(snap_to_ticks(0.0, 18.7, 10), (0.0, 18.7));
    }

    #[test]
    fn a_single_spike_does_not_flatten_the_range() {
        let mut tau: Vec<f64> = (0..10_000)
            .map(|i| if i % 2 == 0 { 7.0 } else { -7.0 })
            .collect();
        tau[3] = 1300.0;
        let r = y_range(&[&tau]);
        assert!(r.clipped);
        assert!(r.hi < 10.0 && r.lo > -10.0, "{r:?}");
        let r = y_range(&[&tau[4..]]);
        assert!(!r.clipped);
    }

    #[test]
    fn prefixes_follow_magnitude() {
        assert_eq!(UnitScale::for_magnitude(0.002).prefix, "m");
        assert_eq!(UnitScale::for_magnitude(3e-5).prefix, "µ");
        assert_eq!(UnitScale::for_magnitude(0.5).prefix, "");
        assert_eq!(UnitScale::for_magnitude(2e4).prefix, "k");
    }
}
