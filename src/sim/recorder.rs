//! Where the lockstep loop's ticks go ([`Recorder`]): the [`Record`] the metrics are
//! computed from, the trace CSV, and the in-memory trace of `--plot`.

use rt_core::pipeline::SlaveOutput;
use rt_core::{JointState, Vector};

use crate::plot::TraceBuilder;
use crate::scenario::Scenario;
use crate::trace::{TraceRow, TraceWriter};
use crate::wiring::{ContactKind, Record, SimError, TASK_DIM};

/// One tick of the lockstep loop, as it is recorded.
pub(super) struct Tick<'a, const N: usize> {
    pub(super) t_s: f64,
    /// The plant's state at `t_k`.
    pub(super) state: &'a JointState<N>,
    pub(super) out: &'a SlaveOutput<N>,
    /// The torque applied on `[t_k, t_{k+1}]`.
    pub(super) applied: &'a Vector<N>,
    /// The lumped disturbance at `t_k`.
    pub(super) d: &'a Vector<N>,
    /// `q_m(view)` of [`super::lockstep`]'s target view (zero without it).
    pub(super) target_q: &'a Vector<N>,
    /// `F_e` and its measurement at `t_k` (task frame).
    pub(super) force: &'a (Vector<TASK_DIM>, Vector<TASK_DIM>),
}

/// Where the lockstep loop's ticks go: the [`Record`], the trace CSV and the in-memory
/// trace of the figures.
pub(super) struct Recorder<'a, const N: usize> {
    pub(super) record: Record<N>,
    trace: Option<&'a mut TraceWriter>,
    figures: Option<&'a mut TraceBuilder>,
    /// The figures' row, reused.
    row: Vec<f64>,
    observer: bool,
    with_target: bool,
    with_mode: bool,
    with_force: bool,
}

impl<'a, const N: usize> Recorder<'a, N> {
    pub(super) fn new<D>(
        sc: &Scenario<N, D>,
        ticks: usize,
        contact: ContactKind,
        trace: Option<&'a mut TraceWriter>,
        mut figures: Option<&'a mut TraceBuilder>,
    ) -> Self {
        let observer = sc.controller.observer_x.is_some();
        let with_target = sc.delay_change_settle_s.is_some();
        let with_force = contact != ContactKind::None;
        let mut row = Vec::new();
        if let Some(b) = figures.as_deref_mut() {
            b.reserve(ticks);
            row.reserve(1 + 5 * N + 2);
        }
        Self {
            record: Record::with_capacity(ticks, observer, with_target, with_force),
            trace,
            figures,
            row,
            observer,
            with_target,
            with_mode: sc.faults.is_some(),
            with_force,
        }
    }

    pub(super) fn push(&mut self, t: &Tick<'_, N>) -> Result<(), SimError> {
        let (state, out, applied, d) = (t.state, t.out, t.applied, t.d);
        let d_hat = if self.observer {
            Some(out.d_hat.unwrap_or_else(Vector::zeros))
        } else {
            None
        };
        // The true error: the pipeline's own on a measured tick (bit for bit what it
        // computed); on a blind tick its `e` is against the prediction, so the plant's.
        let e = match out.state {
            Some(_) if !out.blind => out.e,
            _ => state.q - out.reference.q,
        };
        let record = &mut self.record;
        for j in 0..N {
            record.e_rad[j].push(e[j]);
            if self.with_target {
                record.e_target_rad[j].push(state.q[j] - t.target_q[j]);
            }
            record.tau_nm[j].push(applied[j]);
            record.d_nm[j].push(d[j]);
            if let Some(d_hat) = &d_hat {
                record.d_hat_nm[j].push(d_hat[j]);
            }
        }
        if self.with_force {
            for j in 0..TASK_DIM {
                record.f_e_n[j].push(t.force.0[j]);
                record.f_meas_n[j].push(t.force.1[j]);
            }
        }
        record.mode.push(out.mode.code());
        record.brake.push(out.brake_request);
        if let Some(w) = self.trace.as_deref_mut() {
            let row = TraceRow {
                t_s: t.t_s,
                q_s: state.q.as_slice(),
                q_ref: out.reference.q.as_slice(),
                tau: applied.as_slice(),
                d: d.as_slice(),
                d_hat: d_hat.as_ref().map(|v| v.as_slice()),
            };
            w.write_row_with_mode(&row, out.mode.code(), out.brake_request)
                .map_err(SimError::Trace)?;
        }
        if let Some(b) = self.figures.as_deref_mut() {
            // The trace CSV's row, values and column order (see `figure_builder`).
            let row = &mut self.row;
            row.clear();
            row.push(t.t_s);
            for v in [&state.q, &out.reference.q, applied, d] {
                row.extend(v.iter());
            }
            if let Some(d_hat) = &d_hat {
                row.extend(d_hat.iter());
            }
            if self.with_mode {
                row.extend([
                    f64::from(out.mode.code()),
                    f64::from(u8::from(out.brake_request)),
                ]);
            }
            b.push_row(row)
                .map_err(|e| SimError::Setup(format!("figure trace: {e}")))?;
        }
        Ok(())
    }
}
