//! The one lifecycle of a process, as in copper-rs: [`Process::set_up`] before tick 0,
//! [`Process::tick`] on the real-time thread, [`Process::finish`] after the last tick;
//! [`run`] drives the three and does what every process does around them.
//!
//! [`run`], for a process `P` and its [`Setup`]:
//!
//! 1. `P::set_up`: build everything the cycle touches (ports connected, delay lines,
//!    guards, histograms) and the executor's configuration (its first deadline on the
//!    tick grid, its number of slots, its overrun policy); a refusal is the exit code,
//!    the reason printed;
//! 2. open `ROLE.csv` with the header of `P::Row` ([`CsvRow`]), the last check that tick
//!    0 has not passed; allocate the executor and a telemetry queue of
//!    [`TELEMETRY_SLOTS`] rows;
//! 3. run the executor: every cycle calls `P::tick` with its slot `k` and the queue's
//!    producer end (from the tick of `--fault exit@S` on, it fails with
//!    [`Failure::Injected`] instead); an `Err` stops the run and is its failure (the first
//!    one recorded stays, [`RunEnd::record_failure`]); the executor's overrun escalation
//!    is handed once to `P::escalated`. The monitor thread writes the rows
//!    ([`CsvRow::write`]) and, when the process records its run ([`Process::recording`]:
//!    `teleop controller --record`), the recording's entries, which the tick pushes
//!    through the same queue ([`Telemetry`]);
//! 4. the executor's report (its error is the exit code), `ROLE.csv` closed, the
//!    recording closed with its end record (an incomplete recording is a write error);
//! 5. `P::finish` turns the process's counters into its typed results (and may put a
//!    failure of its own first), and drops its iceoryx2 node and ports, so that peers see
//!    it leave before the results are written;
//! 6. `ROLE.json` written ([`write_json`], the one JSON writer), and the exit code
//!    ([`finish`]): 0, or 1 with the failure or a write error printed.

use std::io;
use std::path::Path;
use std::process::ExitCode;

use serde::Serialize;

use super::report::{ExecutorRecord, InjectedRecord, ProcessRecord, StreamIn, StreamOut};
use super::{CycleThreadOnly, Failure, ProcessArgs, Setup, finish};
use crate::atomic_file::{AtomicFile, write_json};
use crate::executor::{
    CycleControl, Escalation, Executor, ExecutorConfig, ExecutorReport, TelemetryProducer,
    TelemetryQueue,
};
use crate::recording::header::{RunIdentity, header_of};
use crate::recording::{Entry, RecordWriter};
use crate::scenario::{ArmDynamics, JOINTS};

/// Items (rows and recording entries) the telemetry queue between a process's tick and
/// the monitor thread holds: at 4 kHz with a recording (a row and three entries a tick),
/// a second of them.
pub const TELEMETRY_SLOTS: usize = 16_384;

/// A process's part of the lifecycle: what it builds, does each tick, and reports, for a
/// scenario of `N` joints on the arm model `D`.
pub(crate) trait Process<const N: usize = JOINTS, D = rt_core::TwoLinkArm>: Sized {
    /// The process's own arguments (with the shared [`super::ProcessArgs`] inside).
    type Args;
    /// One row of `ROLE.csv`, pushed by the tick, written by the monitor thread.
    type Row: CsvRow;
    /// What `ROLE.json` holds.
    type Results: Serialize;

    /// Everything allocated and connected before tick 0, and the executor's
    /// configuration. `Err` is the exit code, the reason already printed.
    fn set_up(args: &Self::Args, setup: &Setup<N, D>) -> Result<(Self, ExecutorConfig), ExitCode>;

    /// The hot cycle of tick `k` (the executor's grid slot; after an overrun the skipped
    /// ticks are not called): allocation-free, no locks; its rows go to `rows`. `Err`
    /// ends the run with that failure.
    fn tick(&mut self, k: u64, out: &mut Telemetry<'_, '_, Self::Row, N>) -> Result<(), Failure>;

    /// Where the run is recorded (`--record FILE`), with the arguments the scenario was
    /// loaded from (the recording's header holds them); `None`, the default: not recorded.
    fn recording(_args: &Self::Args) -> Option<(&Path, &ProcessArgs)> {
        None
    }

    /// The executor's overrun escalation, once, on the real-time thread, before the tick
    /// of the cycle that first sees it: put the process into its safe state, and return
    /// the failure it means for the run. Called only for an executor configured with
    /// `OverrunPolicy::Escalate`; the default (the other policies) does nothing.
    fn escalated(&mut self, _escalation: &Escalation) -> Option<Failure> {
        None
    }

    /// The results of a run that ended as `end` says, `report` its executor's; may put a
    /// failure of the process's own in `end` first. Drops the process's ports.
    fn finish(
        self,
        setup: &Setup<N, D>,
        report: &ExecutorReport,
        end: &mut RunEnd,
    ) -> Self::Results;
}

/// A row of a process's `ROLE.csv`: the file's header, and how one row is written.
pub(crate) trait CsvRow: Send {
    /// The header line (built once, before tick 0).
    fn header() -> String;

    /// Formats the row into `line` (cleared first) and writes it to `out`.
    fn write(&self, out: &mut AtomicFile, line: &mut String) -> io::Result<()>;
}

/// One item of the telemetry queue: a `ROLE.csv` row, or an entry of the recording.
pub(crate) enum Item<R, const N: usize = JOINTS> {
    /// A row of `ROLE.csv`.
    Row(R),
    /// An entry of the recording.
    Record(Entry<N>),
}

/// What a recording's ticks pushed: the counts its end record gives.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct RecordCounts {
    /// Entries pushed.
    pub pushed: u64,
    /// Entries the full queue dropped.
    pub lost: u64,
    /// `Step` entries pushed (lost or not).
    pub steps: u64,
}

/// The tick's way out to the monitor thread: its `ROLE.csv` rows and, when the run is
/// recorded, the recording's entries, both by copy into the one telemetry queue (two
/// atomic loads, a copy and an atomic store per item; a full queue drops the item and
/// counts it, never blocks).
pub(crate) struct Telemetry<'a, 'q, R, const N: usize = JOINTS> {
    queue: &'a mut TelemetryProducer<'q, Item<R, N>>,
    counts: &'a mut RecordCounts,
    recording: bool,
}

impl<'a, 'q, R, const N: usize> Telemetry<'a, 'q, R, N> {
    /// `queue`'s producer end; entries are pushed only when `recording`.
    pub(crate) fn new(
        queue: &'a mut TelemetryProducer<'q, Item<R, N>>,
        counts: &'a mut RecordCounts,
        recording: bool,
    ) -> Self {
        Self {
            queue,
            counts,
            recording,
        }
    }

    /// Pushes a `ROLE.csv` row (a loss shows in the executor's `telemetry_lost`).
    pub(crate) fn row(&mut self, row: R) {
        let _ = self.queue.push(Item::Row(row));
    }

    /// Pushes an entry of the recording, if the run is recorded, and counts it.
    pub(crate) fn record(&mut self, entry: Entry<N>) {
        if !self.recording {
            return;
        }
        self.counts.pushed += 1;
        if matches!(entry, Entry::Step { .. }) {
            self.counts.steps += 1;
        }
        if self.queue.push(Item::Record(entry)).is_err() {
            self.counts.lost += 1;
        }
    }
}

/// How the cycle loop ended.
#[derive(Debug, Default)]
pub(crate) struct RunEnd {
    /// The last slot run plus one.
    pub ticks_run: u64,
    /// Rows written to `ROLE.csv`.
    pub csv_rows: u64,
    /// The run's failure, if any.
    pub failure: Option<Failure>,
    /// The tick at which it was detected.
    pub failed_at: Option<u64>,
}

impl RunEnd {
    /// Records `failure` at tick `k` unless one was recorded before (e.g. the
    /// controller's overrun escalation, which does not stop the run).
    pub(crate) fn record_failure(&mut self, failure: Failure, k: u64) {
        if self.failure.is_none() {
            self.failure = Some(failure);
            self.failed_at = Some(k);
        }
    }

    /// The end of `ROLE.json`: the process's streams and injected samples, the
    /// executor's `report`, and this failure.
    pub(crate) fn record(
        &self,
        report: &ExecutorReport,
        streams: (Vec<StreamIn>, Vec<StreamOut>),
        injected: Vec<InjectedRecord>,
    ) -> ProcessRecord {
        ProcessRecord {
            streams_in: streams.0,
            streams_out: streams.1,
            injected,
            executor: ExecutorRecord::of(report),
            failure: self.failure.as_ref().map(ToString::to_string),
            failed_at_tick: self.failed_at,
        }
    }
}

/// The lifecycle of process `P` (see the module docs); returns its exit code.
pub(crate) fn run<const N: usize, D: ArmDynamics<N>, P: Process<N, D>>(
    args: &P::Args,
    setup: Setup<N, D>,
) -> ExitCode {
    let (process, config) = match P::set_up(args, &setup) {
        Ok(ready) => ready,
        Err(code) => return code,
    };
    let mut process = CycleThreadOnly::new(process);
    let (mut csv, mut write_errors) = match setup.open_csv(&P::Row::header()) {
        Ok(opened) => opened,
        Err(code) => return code,
    };
    let executor = match Executor::new(config) {
        Ok(e) => e,
        Err(e) => {
            setup.say(e);
            return ExitCode::from(2);
        }
    };
    let mut recording = match open_recording::<N, D, P>(args, &setup) {
        Ok(r) => r,
        Err(code) => return code,
    };
    let recorded = recording.is_some();
    let mut counts = RecordCounts::default();
    let mut queue: Box<TelemetryQueue<Item<P::Row, N>, TELEMETRY_SLOTS>> = Box::default();
    let mut end = RunEnd::default();
    let mut escalated = false;
    let faults = setup.faults;
    let result = executor.run_with_telemetry(
        &mut queue,
        |item: Item<P::Row, N>| match item {
            Item::Row(row) => csv.write(|out, line| row.write(out, line)),
            Item::Record(entry) => {
                if let Some((_, w)) = recording.as_mut() {
                    w.write(&entry);
                }
            }
        },
        |cycle, rows| {
            let mut out = Telemetry::new(rows, &mut counts, recorded);
            let k = cycle.slot;
            if let Some(esc) = cycle.escalated
                && !escalated
            {
                escalated = true;
                if let Some(f) = process.get().escalated(&esc) {
                    end.record_failure(f, esc.slot);
                }
            }
            let step = if faults.exits(k) {
                Err(Failure::Injected { tick: k })
            } else {
                process.get().tick(k, &mut out)
            };
            end.ticks_run = k + 1;
            match step {
                Ok(()) => CycleControl::Continue,
                Err(f) => {
                    end.record_failure(f, k);
                    CycleControl::Stop
                }
            }
        },
    );
    let report = match setup.executor_report(result) {
        Ok(r) => r,
        Err(code) => return code,
    };
    end.csv_rows = csv.rows();
    csv.close(&mut write_errors);
    if let Some((path, w)) = recording {
        close_recording(&setup, &path, w, counts, &mut write_errors);
    }
    let results = process.into_inner().finish(&setup, &report, &mut end);
    let json = setup.out_file("json");
    if let Err(e) = write_json(&json, &results) {
        write_errors.push(format!("{}.json: {e}", setup.role.name()));
    }
    finish(&setup, end.failure.as_ref(), &write_errors)
}

/// The recording `P` asked for, created with its header; exit 2 when it cannot be.
#[allow(clippy::type_complexity)]
fn open_recording<const N: usize, D, P: Process<N, D>>(
    args: &P::Args,
    setup: &Setup<N, D>,
) -> Result<Option<(std::path::PathBuf, RecordWriter<N>)>, ExitCode> {
    let Some((path, common)) = P::recording(args) else {
        return Ok(None);
    };
    let overrides = common.overrides();
    let header = header_of(&RunIdentity {
        source: &setup.source,
        overrides: &overrides,
        scenario: &setup.scenario,
        t0_ns: setup.t0_ns,
        ticks: setup.ticks,
        instance: &common.instance,
    });
    match RecordWriter::create(path, &header) {
        Ok(w) => Ok(Some((path.to_path_buf(), w))),
        Err(e) => {
            setup.say(format!("--record: {e}"));
            Err(ExitCode::from(2))
        }
    }
}

/// Writes the recording's end record and says what it holds; a write error or a loss
/// (an incomplete recording) goes to `write_errors`, which fails the run.
fn close_recording<const N: usize, D>(
    setup: &Setup<N, D>,
    path: &Path,
    w: RecordWriter<N>,
    c: RecordCounts,
    write_errors: &mut Vec<String>,
) {
    match w.finish(c.pushed, c.lost, c.steps) {
        Ok(bytes) if c.lost == 0 => setup.say(format!(
            "recorded {} entries ({} steps, {bytes} bytes) to {}",
            c.pushed,
            c.steps,
            path.display()
        )),
        Ok(_) => write_errors.push(format!(
            "the recording {} is incomplete: {} of {} entries lost (the telemetry queue was \
             full)",
            path.display(),
            c.lost,
            c.pushed
        )),
        Err(e) => write_errors.push(format!("--record: {e}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_failure_recorded_stays_with_its_tick() {
        // The controller's escalation is recorded without stopping the run; the failure
        // that stops it later must not replace it.
        let mut end = RunEnd::default();
        end.record_failure(
            Failure::DeadlineOverruns {
                tick: 7,
                missed: 12,
            },
            7,
        );
        end.record_failure(Failure::PlantLost { tick: 9, limit: 3 }, 9);
        assert_eq!(end.failed_at, Some(7));
        assert!(
            matches!(end.failure, Some(Failure::DeadlineOverruns { tick: 7, .. })),
            "{:?}",
            end.failure
        );
    }
}
