//! A trace in memory: named, equally long columns of samples, one row per control tick.
//!
//! The columns of the Trace CSV (`t`, `q_s_k`, `q_ref_k`, `tau_k`, `d_k`, optional
//! `d_hat_k`, k = 1..N) are found by name, so their order does not matter and any extra
//! column (e.g. a force `f_z`) rides along and stays reachable with [`Trace::column`].
//!
//! ```
//! use teleop::plot::{Quantity, TraceBuilder};
//!
//! let mut b = TraceBuilder::new(1, false);
//! //          t     q_s   q_ref tau   d
//! b.push_row(&[0.0, 0.00, 0.00, 1.0, 0.0]).unwrap();
//! b.push_row(&[0.1, 0.02, 0.05, 1.5, 0.3]).unwrap();
//! let trace = b.build().unwrap();
//! assert_eq!(trace.joints(), 1);
//! assert!(!trace.has_d_hat());
//! let e = trace.quantity(Quantity::Error, 1).unwrap();
//! assert!((e[1] - (0.02 - 0.05)).abs() < 1e-12);
//! ```
use std::borrow::Cow;

use super::PlotError;
use crate::trace::TraceRow;

/// One of the per-joint signals a figure can show.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Quantity {
    /// Slave position `q_s` (rad).
    #[value(name = "q")]
    Q,
    /// Delayed master position the controller used, `q_ref` (rad).
    #[value(name = "q_ref")]
    QRef,
    /// Tracking error `e = q_s - q_ref` (rad).
    #[value(name = "error")]
    Error,
    /// Applied control torque `tau` (Nm).
    #[value(name = "tau")]
    Tau,
    /// Lumped disturbance acting on the plant, `d` (Nm).
    #[value(name = "d")]
    D,
    /// DOB estimate `d_hat` (Nm; needs an observer in the run).
    #[value(name = "d_hat")]
    DHat,
    /// DOB estimation error `d - d_hat` (Nm; needs an observer in the run).
    #[value(name = "dob_error")]
    DobError,
}

impl Quantity {
    /// The name used on the command line and in file names.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Q => "q",
            Quantity::QRef => "q_ref",
            Quantity::Error => "error",
            Quantity::Tau => "tau",
            Quantity::D => "d",
            Quantity::DHat => "d_hat",
            Quantity::DobError => "dob_error",
        }
    }

    /// Base SI unit of the quantity.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Q | Quantity::QRef | Quantity::Error => "rad",
            Quantity::Tau | Quantity::D | Quantity::DHat | Quantity::DobError => "Nm",
        }
    }

    /// Axis description without the unit (the joint is in the title).
    pub(crate) fn axis_name(self) -> &'static str {
        match self {
            Quantity::Q => "Slave position q_s",
            Quantity::QRef => "Delayed master position q_ref",
            Quantity::Error => "Tracking error e = q_s − q_ref",
            Quantity::Tau => "Control torque τ",
            Quantity::D => "Disturbance d",
            Quantity::DHat => "DOB estimate d_hat",
            Quantity::DobError => "DOB estimation error d − d_hat",
        }
    }

    fn needs_observer(self) -> bool {
        matches!(self, Quantity::DHat | Quantity::DobError)
    }
}

/// The standard per-joint column prefixes, in the order `teleop sim` writes them.
const PREFIXES: [&str; 5] = ["q_s_", "q_ref_", "tau_", "d_", "d_hat_"];

/// A validated trace: `t` strictly increasing, the standard columns for joints 1..=N.
#[derive(Debug, Clone)]
pub struct Trace {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
    joints: usize,
    has_d_hat: bool,
}

impl Trace {
    /// The Trace CSV header for `joints` joints, with or without the observer columns:
    /// `t,q_s_1..q_s_N,q_ref_1..q_ref_N,tau_1..tau_N,d_1..d_N[,d_hat_1..d_hat_N]`.
    ///
    /// ```
    /// let h = teleop::plot::Trace::standard_header(2, true);
    /// assert_eq!(h.join(","), "t,q_s_1,q_s_2,q_ref_1,q_ref_2,tau_1,tau_2,d_1,d_2,d_hat_1,d_hat_2");
    /// ```
    pub fn standard_header(joints: usize, with_d_hat: bool) -> Vec<String> {
        let prefixes = if with_d_hat {
            &PREFIXES[..]
        } else {
            &PREFIXES[..4]
        };
        let mut names = vec!["t".to_string()];
        for prefix in prefixes {
            names.extend((1..=joints).map(|k| format!("{prefix}{k}")));
        }
        names
    }

    /// Builds a trace from named columns (any order, extra columns allowed).
    ///
    /// ```
    /// let trace = teleop::plot::Trace::from_columns(vec![
    ///     ("t".into(), vec![0.0, 0.001]),
    ///     ("q_s_1".into(), vec![0.0, 0.1]),
    ///     ("q_ref_1".into(), vec![0.0, 0.2]),
    ///     ("tau_1".into(), vec![0.0, 3.0]),
    ///     ("d_1".into(), vec![0.0, 0.5]),
    ///     ("f_z".into(), vec![1.0, 2.0]),
    /// ]).unwrap();
    /// assert_eq!(trace.column("f_z"), Some(&[1.0, 2.0][..]));
    /// ```
    pub fn from_columns(columns: Vec<(String, Vec<f64>)>) -> Result<Self, PlotError> {
        let (names, columns): (Vec<String>, Vec<Vec<f64>>) = columns.into_iter().unzip();
        let layout = Layout::from_header(&names).map_err(|message| PlotError::Trace { message })?;
        let rows = columns[layout.t].len();
        if rows == 0 {
            return Err(PlotError::Trace {
                message: "it has no samples".into(),
            });
        }
        if let Some((name, c)) = names.iter().zip(&columns).find(|(_, c)| c.len() != rows) {
            return Err(PlotError::Trace {
                message: format!("column `{name}` has {} samples but `t` has {rows}", c.len()),
            });
        }
        let t = &columns[layout.t];
        for (i, pair) in t.windows(2).enumerate() {
            if !pair[0].is_finite()
                || pair[1].partial_cmp(&pair[0]) != Some(std::cmp::Ordering::Greater)
            {
                return Err(PlotError::Trace {
                    message: format!(
                        "t must be finite and strictly increasing, but t[{i}] = {} and t[{}] = {}",
                        pair[0],
                        i + 1,
                        pair[1]
                    ),
                });
            }
        }
        Ok(Trace {
            names,
            columns,
            joints: layout.joints,
            has_d_hat: layout.has_d_hat,
        })
    }

    /// Number of joints N.
    pub fn joints(&self) -> usize {
        self.joints
    }

    /// Whether the run had an observer (the `d_hat_k` columns exist).
    pub fn has_d_hat(&self) -> bool {
        self.has_d_hat
    }

    /// Number of rows (ticks).
    pub fn len(&self) -> usize {
        self.columns[0].len()
    }

    /// Always false: a trace has at least one row.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Time stamps (s).
    pub fn t(&self) -> &[f64] {
        self.column("t").unwrap_or(&[])
    }

    /// Column names in file order.
    pub fn column_names(&self) -> impl Iterator<Item = &str> {
        self.names.iter().map(String::as_str)
    }

    /// A column by its header name, standard or extra.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// A per-joint signal; `joint` counts from 1 as in the column names.
    pub fn quantity(&self, quantity: Quantity, joint: usize) -> Result<Cow<'_, [f64]>, PlotError> {
        if joint == 0 || joint > self.joints {
            return Err(PlotError::option(
                "joint",
                joint,
                format!("the trace has joints 1..={}", self.joints),
            ));
        }
        if quantity.needs_observer() && !self.has_d_hat {
            return Err(PlotError::option(
                "quantity",
                quantity.name(),
                "the trace has no d_hat columns (the run had no observer)",
            ));
        }
        let col =
            |prefix: &str| -> &[f64] { self.column(&format!("{prefix}{joint}")).unwrap_or(&[]) };
        let diff =
            |a: &[f64], b: &[f64]| -> Vec<f64> { a.iter().zip(b).map(|(a, b)| a - b).collect() };
        Ok(match quantity {
            Quantity::Q => Cow::Borrowed(col("q_s_")),
            Quantity::QRef => Cow::Borrowed(col("q_ref_")),
            Quantity::Tau => Cow::Borrowed(col("tau_")),
            Quantity::D => Cow::Borrowed(col("d_")),
            Quantity::DHat => Cow::Borrowed(col("d_hat_")),
            Quantity::Error => Cow::Owned(diff(col("q_s_"), col("q_ref_"))),
            Quantity::DobError => Cow::Owned(diff(col("d_"), col("d_hat_"))),
        })
    }
}

/// Where the standard columns are, checked against the header alone.
pub(crate) struct Layout {
    pub(crate) t: usize,
    pub(crate) joints: usize,
    pub(crate) has_d_hat: bool,
}

impl Layout {
    /// Checks a header: `t` once, `q_s_1..q_s_N` with N >= 1, then `q_ref_k`, `tau_k`, `d_k`
    /// for every k <= N and `d_hat_k` for all of them or none; no standard column beyond N.
    /// The error is a sentence naming the missing or offending column.
    pub(crate) fn from_header(names: &[String]) -> Result<Layout, String> {
        for (i, name) in names.iter().enumerate() {
            if name.is_empty() {
                return Err(format!("header field {} is empty", i + 1));
            }
            if names[..i].contains(name) {
                return Err(format!("column `{name}` appears twice in the header"));
            }
        }
        let has = |name: &str| names.iter().any(|n| n == name);
        let t = names
            .iter()
            .position(|n| n == "t")
            .ok_or_else(|| missing("t", names))?;
        let joints = (1..).take_while(|k| has(&format!("q_s_{k}"))).count();
        if joints == 0 {
            return Err(missing("q_s_1", names));
        }
        for prefix in &PREFIXES[1..4] {
            for k in 1..=joints {
                let name = format!("{prefix}{k}");
                if !has(&name) {
                    return Err(missing(&name, names));
                }
            }
        }
        let d_hat = (1..=joints).filter(|k| has(&format!("d_hat_{k}"))).count();
        if d_hat != 0 && d_hat != joints {
            let k = (1..=joints)
                .find(|k| !has(&format!("d_hat_{k}")))
                .unwrap_or(joints);
            return Err(format!(
                "missing column `d_hat_{k}`: the d_hat columns must be there for all {joints} joints or for none"
            ));
        }
        for name in names {
            for prefix in PREFIXES {
                let index = name
                    .strip_prefix(prefix)
                    .and_then(|k| k.parse::<usize>().ok());
                if let Some(k) = index.filter(|&k| k == 0 || k > joints) {
                    return Err(format!(
                        "column `{name}` is for joint {k}, but the q_s columns give joints 1..={joints}"
                    ));
                }
            }
        }
        Ok(Layout {
            t,
            joints,
            has_d_hat: d_hat == joints,
        })
    }
}

fn missing(name: &str, names: &[String]) -> String {
    format!(
        "missing column `{name}` (header has: {}; expected t,q_s_1..q_s_N,q_ref_1..q_ref_N,tau_1..tau_N,d_1..d_N[,d_hat_1..d_hat_N])",
        names.join(",")
    )
}

/// Builds a [`Trace`] row by row in the order of [`Trace::standard_header`] (plus any extra
/// columns), so a simulator can plot what it ran without writing and re-reading a CSV.
#[derive(Debug, Clone)]
pub struct TraceBuilder {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl TraceBuilder {
    /// Columns of [`Trace::standard_header`]`(joints, with_d_hat)`.
    pub fn new(joints: usize, with_d_hat: bool) -> Self {
        Self::with_header(Trace::standard_header(joints, with_d_hat))
    }

    /// Any header; it is checked by [`TraceBuilder::build`].
    pub fn with_header(names: Vec<String>) -> Self {
        let columns = vec![Vec::new(); names.len()];
        TraceBuilder { names, columns }
    }

    /// Appends extra columns (e.g. `f_z`) after the existing ones; rows then carry them last.
    pub fn extra_columns(mut self, names: &[&str]) -> Self {
        for name in names {
            self.names.push((*name).to_string());
            self.columns.push(Vec::new());
        }
        self
    }

    /// Reserves room for `rows` more rows (40 s at 4 kHz is 160 000 rows).
    pub fn reserve(&mut self, rows: usize) {
        self.columns.iter_mut().for_each(|c| c.reserve(rows));
    }

    /// Appends one row; its values are in header order.
    pub fn push_row(&mut self, row: &[f64]) -> Result<(), PlotError> {
        if row.len() != self.names.len() {
            return Err(PlotError::Trace {
                message: format!(
                    "a row has {} values but the header has {} columns ({})",
                    row.len(),
                    self.names.len(),
                    self.names.join(",")
                ),
            });
        }
        self.columns
            .iter_mut()
            .zip(row)
            .for_each(|(c, v)| c.push(*v));
        Ok(())
    }

    /// Appends one tick of a standard trace built with [`TraceBuilder::new`]: the row the
    /// simulator's CSV writer writes ([`crate::trace::TraceWriter::write_row_with_mode`]).
    /// Each slice has one value per joint and `d_hat` is given exactly when the builder has
    /// the observer columns.
    ///
    /// ```
    /// use teleop::trace::TraceRow;
    /// let mut b = teleop::plot::TraceBuilder::new(2, true);
    /// let (zero, tau) = ([0.0, 0.0], [1.0, 2.0]);
    /// let row = TraceRow { t_s: 0.0, q_s: &zero, q_ref: &zero, tau: &tau, d: &zero, d_hat: Some(&zero) };
    /// b.push(&row).unwrap();
    /// let short = TraceRow { t_s: 0.001, q_s: &[0.0], q_ref: &[0.0], tau: &[1.0], d: &[0.0], d_hat: None };
    /// assert!(b.push(&short).is_err());
    /// assert_eq!(b.build().unwrap().len(), 1);
    /// ```
    pub fn push(&mut self, tick: &TraceRow) -> Result<(), PlotError> {
        let mut row = Vec::with_capacity(self.names.len());
        row.push(tick.t_s);
        row.extend(tick.values());
        let joints = tick.q_s.len();
        if !tick.groups_have(joints) {
            return Err(PlotError::Trace {
                message: format!(
                    "a row's groups (q_s, q_ref, tau, d, d_hat) must all have {joints} values"
                ),
            });
        }
        self.push_row(&row)
    }

    /// Validates and returns the trace.
    pub fn build(self) -> Result<Trace, PlotError> {
        Trace::from_columns(self.names.into_iter().zip(self.columns).collect())
    }
}
