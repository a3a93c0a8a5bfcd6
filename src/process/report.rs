//! The processes' results as typed data: what `ROLE.json` holds, written by each process
//! with serde and read back with serde by `teleop run` (and through it `teleop soak`).
//! A missing or malformed field is an error when read, never a silent 0.
//!
//! ```
//! use teleop::process::report::StreamIn;
//! let s = StreamIn { stream: "torque_cmd".into(), from: "controller".into(), received: 10,
//!                    lost: 0, reordered: 0, longest_silence_periods: 1 };
//! let text = serde_json::to_string(&s).expect("serializes");
//! let back: StreamIn = serde_json::from_str(&text).expect("reads back");
//! assert_eq!(back, s);
//! assert!(serde_json::from_str::<StreamIn>(r#"{"stream": "x"}"#).is_err());
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::executor::{CycleHistogram, ExecutorReport, PercentileSummary};
use crate::wiring::{ByReason, SafetySummary, by_reason};

/// Percentiles (µs) and the full histogram (`.hgrm` text, µs) of one latency.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatencyRecord {
    /// min / p50 / p99 / p99.9 / p99.99 / max, µs.
    pub us: PercentileSummary,
    /// Samples.
    pub count: u64,
    /// Samples above the histogram's bound (recorded at the bound).
    pub clamped: u64,
    /// The HdrHistogram percentile distribution (`.hgrm`, values in µs).
    pub hgrm: String,
}

impl LatencyRecord {
    /// The record of `h`.
    pub fn of(h: &CycleHistogram) -> Self {
        let mut text = Vec::new();
        // Writing to a Vec cannot fail.
        let _ = h.write_hgrm(&mut text);
        Self {
            us: h.summary_us(),
            count: h.len(),
            clamped: h.clamped_high() + h.clamped_low(),
            hgrm: String::from_utf8_lossy(&text).into_owned(),
        }
    }
}

/// The executor's side of a process's results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExecutorRecord {
    /// What the real-time setup was granted.
    pub rt: String,
    /// Cycles executed.
    pub cycles: u64,
    /// Cycles that ended after the next deadline.
    pub overruns: u64,
    /// Periods skipped after overruns: missed deadlines.
    pub deadline_misses: u64,
    /// Telemetry rows dropped because the queue was full.
    pub telemetry_lost: u64,
    /// Why the loop ended.
    pub stop: String,
    /// Wake-up lateness.
    pub wakeup: LatencyRecord,
    /// Step compute time.
    pub compute: LatencyRecord,
}

impl ExecutorRecord {
    /// The record of `report`.
    pub fn of(report: &ExecutorReport) -> Self {
        Self {
            rt: report.rt.describe(),
            cycles: report.cycles,
            overruns: report.overruns,
            deadline_misses: report.skipped_periods,
            telemetry_lost: report.telemetry_lost,
            stop: format!("{:?}", report.stop),
            wakeup: LatencyRecord::of(&report.wakeup),
            compute: LatencyRecord::of(&report.compute),
        }
    }
}

/// One stream as its receiver counted it (`shm_bridge::StreamStats`).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct StreamIn {
    /// The stream, e.g. `torque_cmd`.
    pub stream: String,
    /// Who publishes it.
    pub from: String,
    /// Samples received.
    pub received: u64,
    /// Samples the publisher sent (between the first and the newest received) that never
    /// arrived: lost in transport.
    pub lost: u64,
    /// Samples that arrived repeated or out of order.
    pub reordered: u64,
    /// The longest run of consecutive periods in which nothing new arrived.
    pub longest_silence_periods: u64,
}

/// One stream as its publisher counted it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct StreamOut {
    /// The stream.
    pub stream: String,
    /// Samples published.
    pub sent: u64,
}

impl StreamIn {
    /// `stream` from `from` as its subscriber's `stats` counted it, with the longest
    /// silence the receiving cycle saw.
    pub(crate) fn of(
        stream: &str,
        from: super::Role,
        stats: &shm_bridge::StreamStats,
        longest_silence_periods: u64,
    ) -> Self {
        Self {
            stream: stream.into(),
            from: from.name().into(),
            received: stats.received,
            lost: stats.lost,
            reordered: stats.reordered,
            longest_silence_periods,
        }
    }
}

impl StreamOut {
    /// `stream`, `sent` samples published.
    pub(crate) fn of(stream: &str, sent: u64) -> Self {
        Self {
            stream: stream.into(),
            sent,
        }
    }
}

/// Corrupted samples a process injected into one of its output streams (test hooks:
/// `--fault ROLE:nan@S|range@S`, the scenario's `[faults]`), counted as sent: what the
/// receiver's guard must reject, exactly.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct InjectedRecord {
    /// The stream.
    pub stream: String,
    /// Samples sent with a NaN.
    pub nan: u64,
    /// Samples sent with a value far out of range.
    pub out_of_range: u64,
}

impl InjectedRecord {
    /// An empty record of `stream`.
    pub fn new(stream: &str) -> Self {
        Self {
            stream: stream.into(),
            ..Self::default()
        }
    }

    /// Counts one corrupted sample carrying `bad`.
    pub fn count(&mut self, bad: f64) {
        if bad.is_nan() {
            self.nan += 1;
        } else {
            self.out_of_range += 1;
        }
    }
}

/// One safety event at simulated time `t_s` (tick `tick`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EventRecord {
    /// Tick on the shared grid.
    pub tick: i64,
    /// Simulated time, s.
    pub t_s: f64,
    /// What happened, in words.
    pub event: String,
}

/// The controller's safety pipeline counters: `teleop sim`'s `safety` object (its fields
/// flattened in), and what only the process reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SafetyRecord {
    /// As `teleop sim` counts them; `brake_ticks` are the controller's brake requests.
    #[serde(flatten)]
    pub counters: SafetySummary,
    pub states_rejected_by_reason: ByReason,
    /// Ticks after the plant reported its brake (nothing commanded, observer frozen).
    pub plant_braked_ticks: u64,
    /// Safety events (master watchdog modes, plant state lost, safe stops, the plant's
    /// brake), oldest first.
    pub events: Vec<EventRecord>,
    pub events_dropped: u64,
}

/// What every process's results end with, written the same way by all three (their
/// `ROLE.json` holds these fields after its own).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProcessRecord {
    /// The streams it received.
    pub streams_in: Vec<StreamIn>,
    /// The streams it published.
    pub streams_out: Vec<StreamOut>,
    /// Corrupted samples this process sent (fault-injection test hooks).
    pub injected: Vec<InjectedRecord>,
    pub executor: ExecutorRecord,
    /// Why it failed, in words.
    pub failure: Option<String>,
    /// The tick at which the failure was detected.
    pub failed_at_tick: Option<u64>,
}

/// The executor's overrun escalation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct EscalationRecord {
    /// The grid slot of the overrun that escalated.
    pub tick: u64,
    /// Deadlines missed by then.
    pub missed_total: u64,
}

/// The plant's brake as the controller saw it reported on the wire.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BrakeSeen {
    /// The controller tick at which it saw the report.
    pub tick: u64,
    /// The plant tick at which the brake engaged.
    pub plant_tick: u64,
    /// The cause the plant reported.
    pub cause: String,
}

/// What `controller.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerResults {
    pub role: String,
    /// The safety profile in force, and its thresholds in words.
    pub safety_profile: String,
    /// Its name, `rt` or `non-rt` (what `teleop sim --timing-of` replays with).
    pub profile: String,
    pub ticks_planned: u64,
    pub ticks_run: u64,
    /// Cycles whose newest plant state was not the tick's own.
    pub stale_states: u64,
    /// Master commands: sequence gaps (the master's skipped ticks plus losses) and repeats.
    pub master_seq: SeqRecord,
    pub safety: SafetyRecord,
    pub torque_limit_hits: u64,
    pub controller_faults: u64,
    pub csv_rows: u64,
    pub escalation: Option<EscalationRecord>,
    pub plant_brake: Option<BrakeSeen>,
    /// With `[delay] kind = "network"`: `T(t)` at each cycle, the age of the master
    /// sample tracked (now minus its send stamp); absent for an emulated delay.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measured_delay: Option<LatencyRecord>,
    /// Streams, injected samples, executor and failure (last in the file).
    #[serde(flatten)]
    pub record: ProcessRecord,
}

/// Sequence-number bookkeeping of the master stream at the controller.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SeqRecord {
    pub received: u64,
    /// Sequence numbers never seen: ticks the master did not send plus transport losses.
    pub gaps: u64,
    pub duplicates: u64,
    pub out_of_order: u64,
}

/// The plant's brake: when and why it engaged.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BrakeRecord {
    /// The first plant tick it acted on (after the power-on release).
    pub engaged_at_tick: Option<u64>,
    /// `stale_command`, `requested` or `shutdown` (the plant stopped: SIGTERM or a
    /// peer's failure).
    pub cause: Option<String>,
    /// The controller tick (`seq`) of the last torque command the drive applied before
    /// it engaged: a stale-command brake engages `brake_after_periods` after it.
    pub last_command_tick: Option<u64>,
    /// Engagements after the power-on release.
    pub engagements: u64,
    /// Brake requests received from the controller.
    pub requests: u64,
    /// Ticks integrated with the brake engaged (after the power-on release).
    pub braked_ticks: u64,
    /// The configured `[safety] brake_after_periods`.
    pub brake_after_periods: u32,
}

/// The plant's drive: its reaction to a stale torque command before the brake, and the
/// history of commands it keeps until their tick.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DriveRecord {
    /// `[safety] drive_damping_after_periods`: from how many periods old a command is
    /// damped.
    pub damping_after_periods: u32,
    /// `[safety] drive_damping_nm_s_per_rad`, per joint.
    pub damping_nm_s_per_rad: Vec<f64>,
    /// Ticks on which the drive applied a stale command with its damping (brake
    /// released).
    pub damped_ticks: u64,
    /// Commands the history keeps at most until their tick.
    pub history_capacity: u64,
    /// Commands dropped from a full history (0 unless more arrived at once than the
    /// transport's queue holds).
    pub history_dropped: u64,
}

/// The sensor dropout the scenario's `[faults] plant_state_stall` injected: the ticks
/// whose state the plant integrated but did not publish.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct StateStallRecord {
    /// The first tick not published.
    pub first_tick: u64,
    /// The last tick not published.
    pub last_tick: u64,
    /// States not published.
    pub not_sent: u64,
}

/// Rejections of a guard.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RejectRecord {
    pub total: u64,
    pub by_reason: ByReason,
}

/// What `plant.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantResults {
    pub role: String,
    /// The tissue at the tip (`--contact`: `none`, `wall` or `needle`), which
    /// `teleop sim --timing-of` replays; read as absent from a file without it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact: Option<String>,
    pub ticks_planned: u64,
    /// Ticks integrated.
    pub ticks_integrated: u64,
    /// Ticks whose torque did not answer the tick's own state (ZOH of an older one).
    pub late_torques: u64,
    /// Torques that answered a state but arrived after the poll window.
    pub torques_after_window: u64,
    pub brake: BrakeRecord,
    /// The drive's stale-command reaction and command history; absent from the files of
    /// a teleop before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drive: Option<DriveRecord>,
    /// The injected sensor dropout (`[faults] plant_state_stall`), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub state_stall: Option<StateStallRecord>,
    /// Torque commands the guard rejected; the previous torque is held instead.
    pub torque_rejected: RejectRecord,
    pub csv_rows: u64,
    pub end_to_end: LatencyRecord,
    /// The resolution of `end_to_end`, µs.
    pub end_to_end_resolution_us: f64,
    /// Streams, injected samples, executor and failure (last in the file).
    #[serde(flatten)]
    pub record: ProcessRecord,
}

/// What `master.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MasterResults {
    pub role: String,
    pub mode: String,
    pub ticks_planned: u64,
    pub ticks_run: u64,
    /// Force-feedback samples rejected (non-finite, beyond `[limits] force_n`, repeated).
    pub feedback_rejected: RejectRecord,
    /// Master samples the scenario's `[faults]` kept from being sent (stall, loss).
    pub injected_not_sent: u64,
    /// Master samples the scenario's `[faults]` corrupted (NaN, out of range).
    pub injected_corrupted: u64,
    pub csv_rows: u64,
    /// Streams, injected samples, executor and failure (last in the file).
    #[serde(flatten)]
    pub record: ProcessRecord,
}

/// Reads `dir/ROLE.json` as `T`; the error names the file and what was wrong.
pub fn read<T: for<'de> Deserialize<'de>>(dir: &Path, role: &str) -> Result<T, String> {
    let path = dir.join(format!("{role}.json"));
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// A safety event in words, with its time on the tick grid.
pub(crate) fn describe_event(
    e: &rt_core::safety::SafetyEvent,
    t0_ns: i64,
    period_ns: i64,
) -> EventRecord {
    use rt_core::safety::{PlantTransition, SafetyEvent};
    let (t_ns, event) = match e {
        SafetyEvent::Master(m) => (m.t_ns, format!("master {:?} -> {:?}", m.from, m.to)),
        SafetyEvent::PlantState(p) => match p {
            PlantTransition::Started { t_ns } => (*t_ns, "plant state started".to_string()),
            PlantTransition::Lost {
                t_ns,
                missed_periods,
                ..
            } => (
                *t_ns,
                format!("plant state lost ({missed_periods} periods): brake requested"),
            ),
        },
        SafetyEvent::SafeStopEngaged { t_ns, cause } => {
            (*t_ns, format!("safe stop engaged ({cause:?})"))
        }
        SafetyEvent::PlantBraked { t_ns, plant_tick } => (
            *t_ns,
            format!(
                "the plant reported its brake engaged at its tick {plant_tick}: stopped \
                 commanding, observer frozen"
            ),
        ),
    };
    EventRecord {
        tick: (t_ns - t0_ns).div_euclid(period_ns.max(1)),
        t_s: (t_ns - t0_ns) as f64 * 1e-9,
        event,
    }
}

/// The controller's safety counters and events as recorded.
pub(crate) fn safety_record<C, D, const N: usize, const CAP: usize>(
    p: &rt_core::pipeline::SlavePipeline<C, D, N, CAP>,
    events: Vec<EventRecord>,
    events_dropped: u64,
) -> SafetyRecord
where
    C: rt_core::Controller<N>,
    D: rt_core::Dynamics<N>,
{
    let c = &p.counters();
    SafetyRecord {
        counters: SafetySummary::of(p),
        states_rejected_by_reason: by_reason(&c.states_rejected),
        plant_braked_ticks: c.plant_braked_ticks,
        events,
        events_dropped,
    }
}
