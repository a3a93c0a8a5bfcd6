//! The trace CSV a run writes, one row per controller tick (read by `teleop plot`).
//!
//! Columns: `t,q_s_1..q_s_N,q_ref_1..q_ref_N,tau_1..tau_N,d_1..d_N[,d_hat_1..d_hat_N]`,
//! with `t` in seconds, `q_ref` the delayed master position the controller used, `d` the
//! lumped disturbance acting on the plant at that tick and `d_hat` the observer's estimate
//! (only when there is an observer). A run with fault injection (a `[faults]` section)
//! appends `mode,brake`: `mode` is the safety pipeline's numeric code
//! (`rt_core::pipeline::SlaveMode::code`: 0 waiting, 1 live, 2 holding, 3 resuming,
//! 4 safe stop (master lost), 5 safe stop (deadline overruns), 6 safe stop (requested),
//! 7 plant state lost) and `brake` is 1 when the brake was requested, else 0. Numbers are written in Rust's shortest round-trip
//! form, so the file reproduces the run's values exactly and identical runs give identical
//! bytes.
//!
//! The file is written through a buffer to `FILE.tmp` and renamed to `FILE` by
//! [`TraceWriter::finish`] ([`crate::atomic_file`]): a run that crashes leaves only the
//! `.tmp`, never a truncated file under the real name.
//!
//! ```
//! use teleop::trace::{TraceWriter, header};
//! assert_eq!(header(1, false), "t,q_s_1,q_ref_1,tau_1,d_1");
//! let path = std::env::temp_dir().join(format!("trace-doc-{}.csv", std::process::id()));
//! let mut w = TraceWriter::create(&path, 1, false).expect("writable temp dir");
//! w.write_row(0.001, &[0.5], &[0.25], &[-1.5], &[0.0], None).expect("write");
//! w.finish().expect("rename");
//! let text = std::fs::read_to_string(&path).expect("written");
//! assert_eq!(text, "t,q_s_1,q_ref_1,tau_1,d_1\n0.001,0.5,0.25,-1.5,0\n");
//! std::fs::remove_file(&path).expect("cleanup");
//! ```

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use crate::atomic_file::AtomicFile;

/// The header line (without the newline) for `joints` joints.
pub fn header(joints: usize, with_observer: bool) -> String {
    let mut groups = vec!["q_s", "q_ref", "tau", "d"];
    if with_observer {
        groups.push("d_hat");
    }
    let mut columns = vec!["t".to_string()];
    for g in groups {
        columns.extend((1..=joints).map(|j| format!("{g}_{j}")));
    }
    columns.join(",")
}

/// The columns [`TraceWriter::create_with_mode`] appends.
pub const MODE_COLUMNS: &str = "mode,brake";

/// One tick's standard columns, in the trace's column order: what
/// [`TraceWriter::write_row_with_mode`] writes and [`crate::plot::TraceBuilder::push`]
/// appends. Each slice has one value per joint; `d_hat` is the observer's estimate, given
/// exactly when the trace has the observer columns.
#[derive(Clone, Copy, Debug)]
pub struct TraceRow<'a> {
    /// The tick's time, s.
    pub t_s: f64,
    /// The slave's position, rad.
    pub q_s: &'a [f64],
    /// The delayed master position the controller used, rad.
    pub q_ref: &'a [f64],
    /// The torque, N m.
    pub tau: &'a [f64],
    /// The lumped disturbance acting on the plant, N m.
    pub d: &'a [f64],
    /// The observer's estimate, N m, when there is an observer.
    pub d_hat: Option<&'a [f64]>,
}

impl<'a> TraceRow<'a> {
    /// The groups present, in column order (`d_hat` last, when given).
    fn groups(self) -> impl Iterator<Item = &'a [f64]> {
        [
            Some(self.q_s),
            Some(self.q_ref),
            Some(self.tau),
            Some(self.d),
            self.d_hat,
        ]
        .into_iter()
        .flatten()
    }

    /// Whether every group present has `joints` values.
    pub fn groups_have(self, joints: usize) -> bool {
        self.groups().all(|g| g.len() == joints)
    }

    /// The values after `t`, in column order.
    pub fn values(self) -> impl Iterator<Item = f64> + 'a {
        self.groups().flat_map(|g| g.iter().copied())
    }
}

/// A trace being written.
#[derive(Debug)]
pub struct TraceWriter {
    out: AtomicFile,
    joints: usize,
    with_observer: bool,
    with_mode: bool,
    rows: u64,
}

impl TraceWriter {
    /// Creates `path.tmp` and writes the header.
    pub fn create(path: &Path, joints: usize, with_observer: bool) -> io::Result<Self> {
        Self::create_with_mode(path, joints, with_observer, false)
    }

    /// Like [`create`](Self::create), with the `mode,brake` columns after the standard
    /// ones when `with_mode`.
    pub fn create_with_mode(
        path: &Path,
        joints: usize,
        with_observer: bool,
        with_mode: bool,
    ) -> io::Result<Self> {
        let mut out = AtomicFile::create(path)?;
        let mut head = header(joints, with_observer);
        if with_mode {
            head.push(',');
            head.push_str(MODE_COLUMNS);
        }
        writeln!(out, "{head}")?;
        Ok(Self {
            out,
            joints,
            with_observer,
            with_mode,
            rows: 0,
        })
    }

    /// Appends `row` as [`write_row`](Self::write_row) does, plus the pipeline's mode code
    /// and the brake request, written only if the writer was created with the mode columns.
    pub fn write_row_with_mode(&mut self, row: &TraceRow, mode: u8, brake: bool) -> io::Result<()> {
        self.write_fields(row)?;
        if self.with_mode {
            write!(self.out, ",{mode},{}", u8::from(brake))?;
        }
        self.end_row()
    }

    /// Appends one row. Each slice has one value per joint; `d_hat` must be given exactly
    /// when the writer was created with an observer.
    pub fn write_row(
        &mut self,
        t_s: f64,
        q_s: &[f64],
        q_ref: &[f64],
        tau: &[f64],
        d: &[f64],
        d_hat: Option<&[f64]>,
    ) -> io::Result<()> {
        if self.with_mode {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "trace row: this trace has mode columns: use write_row_with_mode",
            ));
        }
        self.write_fields(&TraceRow {
            t_s,
            q_s,
            q_ref,
            tau,
            d,
            d_hat,
        })?;
        self.end_row()
    }

    fn end_row(&mut self) -> io::Result<()> {
        self.out.write_all(b"\n")?;
        self.rows += 1;
        Ok(())
    }

    fn write_fields(&mut self, row: &TraceRow) -> io::Result<()> {
        if row.d_hat.is_some() != self.with_observer {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "trace row: d_hat given without an observer column, or missing",
            ));
        }
        if !row.groups_have(self.joints) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("trace row: every group needs {} values", self.joints),
            ));
        }
        write_number(&mut self.out, row.t_s)?;
        for v in row.values() {
            self.out.write_all(b",")?;
            write_number(&mut self.out, v)?;
        }
        Ok(())
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Deletes `FILE.tmp` without renaming it: for a run that never started, whose trace
    /// would only hold the header.
    pub fn discard(self) -> io::Result<()> {
        self.out.discard()
    }

    /// Flushes, syncs and renames `FILE.tmp` to `FILE`; returns `FILE`.
    pub fn finish(self) -> io::Result<PathBuf> {
        self.out.finish()
    }
}

/// Shortest round-trip decimal; scientific notation only for very small or large
/// magnitudes, where plain decimals would run to hundreds of digits.
fn write_number(out: &mut impl Write, v: f64) -> io::Result<()> {
    let a = v.abs();
    if v == 0.0 || (1e-5..1e16).contains(&a) || !v.is_finite() {
        write!(out, "{v}")
    } else {
        write!(out, "{v:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip() {
        for v in [0.0, -0.0, 1e-300, 3.5e-7, 0.1, 127.4, 1e20, -2.5e-12] {
            let mut buf = Vec::new();
            write_number(&mut buf, v).expect("vec write");
            let text = String::from_utf8(buf).expect("ascii");
            assert_eq!(text.parse::<f64>().expect("parses"), v, "{text}");
            assert!(text.len() < 30, "{text}");
        }
    }

    #[test]
    fn header_with_observer() {
        assert_eq!(
            header(2, true),
            "t,q_s_1,q_s_2,q_ref_1,q_ref_2,tau_1,tau_2,d_1,d_2,d_hat_1,d_hat_2"
        );
    }
}
