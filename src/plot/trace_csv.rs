//! Reader for the Trace CSV that `teleop sim` writes (format in `HELPERS.md`).
//!
//! Lines that are empty or start with `#` are skipped (room for metadata comments); the
//! first other line is the header. Every error names the file, the 1-based line and, for a
//! bad cell, the column by its header name.
//!
//! ```
//! let csv = "t,q_s_1,q_ref_1,tau_1,d_1\n0,0,0,0,0\n0.001,0.1,oops,0,0\n";
//! let err = teleop::plot::parse_trace(csv, "run.csv").unwrap_err().to_string();
//! assert_eq!(err, "run.csv:3: column `q_ref_1`: `oops` is not a number");
//! ```
use std::path::Path;

use super::PlotError;
use super::trace::{Layout, Trace};

/// Reads and validates a Trace CSV file.
pub fn read_trace(path: &Path) -> Result<Trace, PlotError> {
    let text = std::fs::read_to_string(path).map_err(|source| PlotError::Io {
        path: path.to_path_buf(),
        action: "read",
        source,
    })?;
    parse_trace(&text, &path.display().to_string())
}

/// Parses Trace CSV text; `source` names it in errors (usually the file path).
pub fn parse_trace(text: &str, source: &str) -> Result<Trace, PlotError> {
    let err = |line: usize, column: Option<&str>, message: String| PlotError::Parse {
        file: source.to_string(),
        line,
        column: column.map(str::to_string),
        message,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));

    let (header_line, header) = lines.next().ok_or_else(|| {
        err(
            text.lines().count().max(1),
            None,
            "the file has no header: expected `t,q_s_1..q_s_N,q_ref_1..q_ref_N,tau_1..tau_N,d_1..d_N[,d_hat_1..d_hat_N]`".into(),
        )
    })?;
    let names: Vec<String> = header.split(',').map(|f| f.trim().to_string()).collect();
    let layout = Layout::from_header(&names).map_err(|m| err(header_line, None, m))?;

    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut previous_t: Option<f64> = None;
    for (line, row) in lines {
        let fields = row.split(',').count();
        if fields != names.len() {
            return Err(err(
                line,
                None,
                format!(
                    "{fields} fields, but the header (line {header_line}) has {} columns",
                    names.len()
                ),
            ));
        }
        for ((cell, name), column) in row.split(',').zip(&names).zip(&mut columns) {
            let cell = cell.trim();
            if cell.is_empty() {
                return Err(err(line, Some(name), "the cell is empty".into()));
            }
            let value: f64 = cell
                .parse()
                .map_err(|_| err(line, Some(name), format!("`{cell}` is not a number")))?;
            column.push(value);
        }
        let t = columns[layout.t][columns[layout.t].len() - 1];
        if !t.is_finite() {
            return Err(err(
                line,
                Some("t"),
                format!("t = {t} is not a finite time"),
            ));
        }
        if let Some(prev) = previous_t.filter(|&p| t <= p) {
            return Err(err(
                line,
                Some("t"),
                format!(
                    "t = {t} s does not come after the previous row's t = {prev} s (times must increase)"
                ),
            ));
        }
        previous_t = Some(t);
    }
    if previous_t.is_none() {
        return Err(err(
            header_line,
            None,
            "the header is followed by no data rows".into(),
        ));
    }
    Trace::from_columns(names.into_iter().zip(columns).collect())
}
