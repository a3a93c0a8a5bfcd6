//! The checks every section uses: a value against a [`Range`], a per-joint vector, a count
//! of periods, with the field named by its dotted path (and the flag that set it).

use rt_core::Vector;

use super::ScenarioError;

/// Fields set from the command line, to say so in messages.
#[derive(Default)]
pub(super) struct Labels(pub(super) Vec<(&'static str, &'static str)>);

impl Labels {
    pub(super) fn has(&self, field: &str) -> bool {
        self.0.iter().any(|(f, _)| *f == field)
    }

    pub(super) fn name(&self, field: &str) -> String {
        match self.0.iter().find(|(f, _)| *f == field) {
            Some((_, flag)) => format!("{field} (from {flag})"),
            None => field.to_string(),
        }
    }
}

/// An interval to check a value against, with how to say it.
#[derive(Clone, Copy, Debug)]
pub struct Range {
    min: f64,
    max: f64,
    min_open: bool,
    unit: &'static str,
}

impl Range {
    /// `[min, max] unit`.
    pub(super) const fn closed(min: f64, max: f64, unit: &'static str) -> Self {
        Self {
            min,
            max,
            min_open: false,
            unit,
        }
    }

    /// `(min, max] unit`.
    pub(super) const fn left_open(min: f64, max: f64, unit: &'static str) -> Self {
        Self {
            min,
            max,
            min_open: true,
            unit,
        }
    }

    fn contains(&self, v: f64) -> bool {
        let above = if self.min_open {
            v > self.min
        } else {
            v >= self.min
        };
        above && v <= self.max
    }

    /// `(0, 10] s`: how messages and `docs/scenario.md` say it.
    pub fn describe(&self) -> String {
        let open = if self.min_open { "(" } else { "[" };
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!("{open}{}, {}]{unit}", self.min, self.max)
    }
}

/// `value` if finite and in `range`.
pub(super) fn check(
    labels: &Labels,
    field: &str,
    value: f64,
    range: Range,
) -> Result<f64, ScenarioError> {
    if value.is_finite() && range.contains(value) {
        Ok(value)
    } else {
        Err(ScenarioError::OutOfRange {
            field: labels.name(field),
            value: value.to_string(),
            allowed: range.describe(),
        })
    }
}

/// The checked `value`, or `default` when the file leaves it out.
pub(super) fn check_or(
    labels: &Labels,
    field: &str,
    value: Option<f64>,
    range: Range,
    default: f64,
) -> Result<f64, ScenarioError> {
    value.map_or(Ok(default), |v| check(labels, field, v, range))
}

/// One value per joint of the `N`-joint arm, each in `range`.
pub(super) fn check_vector<const N: usize>(
    labels: &Labels,
    field: &str,
    values: &[f64],
    range: Range,
) -> Result<Vector<N>, ScenarioError> {
    if values.len() != N {
        return Err(ScenarioError::Invalid {
            field: labels.name(field),
            reason: format!(
                "has {} entries: exactly {N} are needed (one per joint: the arm has {N} joints)",
                values.len()
            ),
        });
    }
    let mut v = Vector::<N>::zeros();
    for (i, &x) in values.iter().enumerate() {
        v[i] = check(labels, &format!("{field}[{i}]"), x, range)?;
    }
    Ok(v)
}

/// The checked per-joint `values`, or `default` when the file leaves them out.
pub(super) fn check_vector_or<const N: usize>(
    labels: &Labels,
    field: &str,
    values: Option<&[f64]>,
    range: Range,
    default: Vector<N>,
) -> Result<Vector<N>, ScenarioError> {
    values.map_or(Ok(default), |v| check_vector(labels, field, v, range))
}

/// A duration in seconds, as ns (at least 1), or `default_ns` when left out.
pub(super) fn seconds_field(
    labels: &Labels,
    field: &str,
    value: Option<f64>,
    default_ns: i64,
    range: Range,
) -> Result<i64, ScenarioError> {
    match value {
        Some(v) => Ok(seconds_to_ns(check(labels, field, v, range)?).max(1)),
        None => Ok(default_ns),
    }
}

/// A count of periods in `[1, max]`, or `default` when left out.
pub(super) fn count_field(
    labels: &Labels,
    field: &str,
    value: Option<i64>,
    default: u32,
    max: u32,
) -> Result<u32, ScenarioError> {
    match value {
        Some(v) if (1..=i64::from(max)).contains(&v) => Ok(v as u32),
        Some(v) => Err(out_of_range(
            labels.name(field),
            v,
            format!("[1, {max}] periods"),
        )),
        None => Ok(default),
    }
}

/// `field = value is out of range: allowed is allowed`.
pub(super) fn out_of_range(
    field: String,
    value: impl ToString,
    allowed: impl Into<String>,
) -> ScenarioError {
    ScenarioError::OutOfRange {
        field,
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

/// `field: reason`.
pub(super) fn invalid(field: &str, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        field: field.to_string(),
        reason: reason.into(),
    }
}

/// `Err(invalid(field, reason))` for the first of `fields` that is present: fields the
/// chosen variant does not use, all refused for the same `reason`.
pub(super) fn refuse_present(fields: &[(bool, &str)], reason: &str) -> Result<(), ScenarioError> {
    match fields.iter().find(|(present, _)| *present) {
        Some((_, field)) => Err(invalid(field, reason)),
        None => Ok(()),
    }
}

/// `field: N what: at most max are allowed` (a list that is too long).
pub(super) fn too_many(field: &str, what: &str, n: usize, max: usize) -> ScenarioError {
    invalid(field, format!("{n} {what}: at most {max} are allowed"))
}

/// Seconds to ns, rounded.
pub(super) fn seconds_to_ns(s: f64) -> i64 {
    (s * 1e9).round() as i64
}
