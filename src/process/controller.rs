//! `teleop controller`: the SMC-DOB (or SMC) of the scenario in the real-time executor.
//!
//! Cycle `k` runs at `t0 + k * period + offset` (offset a quarter period by default, so
//! the plant's state of tick `k` has arrived), and mirrors one tick of `teleop sim`:
//!
//! 1. offer every new `MasterCommand` to the slave-side safety pipeline
//!    (`rt_core::pipeline::SlavePipeline`, built as `teleop sim` builds it), whose delay
//!    line keys it by the tick time it represents (`t0 + seq * period`), so the emulated
//!    delay is exact;
//! 2. offer the newest `SlaveState` if it is new (it should be seq `k`; if it is not, the
//!    tick counts as a stale state and the pipeline's plant watchdog extrapolates, then
//!    stops commanding after `safety.plant_missed_periods`);
//! 3. step the pipeline at the tick time: reference `q_m(t_k - T_m(t_k))` (eq. 7) through
//!    the master watchdog, the tracking law (eq. 14 with the observer of eqs. 11-13, or
//!    eq. 10) or the safe stop, the torque sanitizer;
//! 4. publish `TorqueCommand(seq = k)` answering the newest state when the pipeline
//!    commands a torque, or a brake request (`tau = 0`, `TorqueCommand::BRAKE_REQUEST`)
//!    once it has lost the plant state (nothing before the first state), and
//!    `ForceFeedback(seq = k)` with the state's measured force, to the master;
//! 5. push the tick's row to the telemetry queue, which the executor's non-real-time
//!    monitor thread writes to `controller.csv`.
//!
//! The executor's overrun escalation (a burst of more missed deadlines than
//! `--stale-periods`, or more than 10 % sustained) requests the pipeline's safe stop
//! (`StopCause::DeadlineOverruns`), publishes its torque once more and exits 1. A dead
//! master is declared only after the emulated delay plus the master watchdog's hold and
//! stop timeouts, so that the arm is first held and brought into the safe stop.
//!
//! The cycle allocates nothing: the ports poll `receive()` (no WaitSet), the delay line
//! is a fixed-capacity ring allocated before the loop, the controller is plain math, and
//! a telemetry row that does not fit the queue is counted, not waited for.

use std::fmt::Write as _;
use std::process::ExitCode;

use rt_core::pipeline::{
    MasterArrival, PipelineCounters, Publish, SlavePipeline, StateArrival, TrackingController,
};
use rt_core::safety::{SafetyEvent, StopCause};
use rt_core::{Controller, TwoLinkArm, Vector};
use serde::Serialize;
use shm_bridge::{
    Bridge, ForceFeedback, LinkCounters, MasterCommand, Message, Publisher, SlaveState, Subscriber,
    TorqueCommand, monotonic_ns,
};

use super::results::AtomicFile;
use super::{
    CycleThreadOnly, ExecutorRecord, Failure, FaultPlan, Freshness, LINK_CAPACITY, ProcessArgs,
    Role, Setup, csv_fields, finish, write_json,
};
use crate::executor::{CycleControl, Executor, TelemetryQueue};
use crate::scenario::JOINTS;
use crate::scenario::Scenario;
use shm_bridge::Instance;

/// Arguments of `teleop controller`.
#[derive(Debug, Clone, clap::Args)]
pub struct ControllerArgs {
    #[command(flatten)]
    pub common: ProcessArgs,
    /// Phase of the controller's cycle after the tick, as a fraction of the period.
    #[arg(long, value_name = "FRACTION", default_value_t = 0.25)]
    pub offset: f64,
}

/// One tick as the controller saw it: a row of `controller.csv`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    /// Tick index.
    pub k: u64,
    /// Sequence number of the plant state used (`k` unless the state was stale).
    pub state_seq: u64,
    /// The measured slave position, rad.
    pub q_s: [f64; JOINTS],
    /// The delayed master position `q_m(t_k - T_m(t_k))`, rad.
    pub q_ref: [f64; JOINTS],
    /// The tracking error the controller computed, rad.
    pub e: [f64; JOINTS],
    /// The torque sent, N m.
    pub tau: [f64; JOINTS],
    /// The observer's estimate, N m (SMC-DOB only).
    pub d_hat: Option<[f64; JOINTS]>,
    /// The pipeline's mode (`rt_core::pipeline::SlaveMode::code`).
    pub mode: u8,
    /// Whether the brake was requested (plant state lost).
    pub brake: bool,
}

/// Header of `controller.csv`.
pub const CSV_HEADER: &str =
    "k,state_seq,q_s_1,q_s_2,q_ref_1,q_ref_2,e_1,e_2,tau_1,tau_2,d_hat_1,d_hat_2,mode,brake";

fn write_row(out: &mut AtomicFile, line: &mut String, row: &Row) -> std::io::Result<()> {
    line.clear();
    let _ = write!(line, "{},{}", row.k, row.state_seq);
    csv_fields(line, &row.q_s);
    csv_fields(line, &row.q_ref);
    csv_fields(line, &row.e);
    csv_fields(line, &row.tau);
    match row.d_hat {
        Some(d) => csv_fields(line, &d),
        None => line.push_str(",,"),
    }
    let _ = write!(line, ",{},{}", row.mode, u8::from(row.brake));
    out.write_line(line)
}

/// What `controller.json` holds.
#[derive(Debug, Serialize)]
struct ControllerResults {
    role: &'static str,
    ticks_planned: u64,
    ticks_run: u64,
    /// Cycles whose newest plant state was not the tick's own.
    stale_states: u64,
    /// Master commands: sequence gaps (samples never seen) and other link counts.
    master_link: LinkCountersJson,
    /// The safety pipeline's counters, with the names of `teleop sim`'s `safety` object.
    safety: SafetyJson,
    torque_limit_hits: u64,
    controller_faults: u64,
    csv_rows: u64,
    /// The executor's overrun escalation, if it happened: `{tick, missed_total}`.
    escalation: Option<serde_json::Value>,
    executor: ExecutorRecord,
    failure: Option<String>,
    /// The tick at which the failure was detected.
    failed_at_tick: Option<u64>,
}

#[derive(Debug, Serialize)]
pub(crate) struct LinkCountersJson {
    pub(crate) received: u64,
    pub(crate) lost: u64,
    pub(crate) duplicates: u64,
    pub(crate) out_of_order: u64,
    pub(crate) overflows: u64,
}

/// The pipeline's counters under the keys of `sim::SafetySummary`.
#[derive(Debug, Serialize)]
struct SafetyJson {
    master_accepted: u64,
    master_rejected: u64,
    master_rejected_by_reason: std::collections::BTreeMap<&'static str, u64>,
    states_rejected: u64,
    states_rejected_by_reason: std::collections::BTreeMap<&'static str, u64>,
    states_missed: u64,
    states_extrapolated: u64,
    safe_stop_ticks: u64,
    brake_ticks: u64,
    torque_clamped: u64,
    torque_replaced: u64,
    /// Safety events (master watchdog modes, plant state lost, safe stops), oldest first.
    events: Vec<EventJson>,
    events_dropped: u64,
}

/// One safety event at simulated time `t_s` (tick `tick`).
#[derive(Clone, Debug, Serialize)]
struct EventJson {
    tick: i64,
    t_s: f64,
    event: String,
}

/// A safety event in words, with its time on the tick grid.
fn describe_event(e: &SafetyEvent, t0_ns: i64, period_ns: i64) -> EventJson {
    use rt_core::safety::PlantTransition;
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
    };
    EventJson {
        tick: (t_ns - t0_ns).div_euclid(period_ns.max(1)),
        t_s: (t_ns - t0_ns) as f64 * 1e-9,
        event,
    }
}

impl SafetyJson {
    fn of(c: &PipelineCounters, events: Vec<EventJson>, events_dropped: u64) -> Self {
        Self {
            master_accepted: c.master_accepted,
            master_rejected: c.master_rejected.total(),
            master_rejected_by_reason: c
                .master_rejected
                .iter()
                .filter(|(_, n)| *n > 0)
                .map(|(r, n)| (r.name(), n))
                .collect(),
            states_rejected: c.states_rejected.total(),
            states_rejected_by_reason: c
                .states_rejected
                .iter()
                .filter(|(_, n)| *n > 0)
                .map(|(r, n)| (r.name(), n))
                .collect(),
            states_missed: c.states_missed,
            states_extrapolated: c.states_extrapolated,
            safe_stop_ticks: c.safe_stop_ticks,
            brake_ticks: c.brake_ticks,
            torque_clamped: c.torque_clamped,
            torque_replaced: c.torque_replaced,
            events,
            events_dropped,
        }
    }
}

impl From<LinkCounters> for LinkCountersJson {
    fn from(c: LinkCounters) -> Self {
        Self {
            received: c.received,
            lost: c.lost + c.dropped_by_emulation,
            duplicates: c.duplicates,
            out_of_order: c.out_of_order,
            overflows: c.overflows,
        }
    }
}

struct Ports {
    master_rx: Subscriber<MasterCommand<JOINTS>>,
    state_rx: Subscriber<SlaveState<JOINTS>>,
    torque_tx: Publisher<TorqueCommand<JOINTS>>,
    feedback_tx: Publisher<ForceFeedback<JOINTS>>,
    /// Last: dropped after its ports.
    _bridge: Bridge,
}

fn open_ports(instance: &Instance) -> Result<Ports, shm_bridge::BridgeError> {
    let bridge = Bridge::open(instance, Role::Controller.name())?;
    Ok(Ports {
        master_rx: bridge.subscriber()?,
        state_rx: bridge.subscriber()?,
        torque_tx: bridge.publisher()?,
        feedback_tx: bridge.publisher()?,
        _bridge: bridge,
    })
}

/// Sequence bookkeeping of the master stream: gaps are samples never seen (e.g. a
/// skipped master cycle), repeats and older numbers are counted and not offered.
#[derive(Clone, Copy, Debug, Default)]
struct SeqCounters {
    newest: Option<u64>,
    received: u64,
    lost: u64,
    duplicates: u64,
    out_of_order: u64,
}

impl SeqCounters {
    /// Counts `seq`; `false` if it is not newer than the newest seen.
    fn accept(&mut self, seq: u64) -> bool {
        self.received += 1;
        match self.newest {
            Some(n) if seq == n => {
                self.duplicates += 1;
                false
            }
            Some(n) if seq < n => {
                self.out_of_order += 1;
                false
            }
            Some(n) => {
                self.lost += seq - n - 1;
                self.newest = Some(seq);
                true
            }
            None => {
                self.newest = Some(seq);
                true
            }
        }
    }
}

type Pipeline =
    SlavePipeline<TrackingController<TwoLinkArm, JOINTS>, TwoLinkArm, JOINTS, LINK_CAPACITY>;

/// The controller's work for one tick, with everything it touches allocated up front:
/// the ports and the slave-side safety pipeline of `rt_core::pipeline` (sample guards,
/// delay line keyed by tick time, plant and master watchdogs, the tracking law, safe
/// stop, torque sanitizer), built exactly as `teleop sim` builds it
/// (`sim::pipeline_config`). [`ControllerCycle::step`] allocates nothing
/// (`tests/run_controller_alloc.rs` counts).
pub struct ControllerCycle {
    ports: Ports,
    pipeline: Box<Pipeline>,
    t0_ns: i64,
    period_ns: i64,
    faults: FaultPlan,
    states: Freshness,
    masters: Freshness,
    master_seq: SeqCounters,
    newest_state: Option<SlaveState<JOINTS>>,
    stale_states: u64,
    plant_missed_periods: u32,
}

impl ControllerCycle {
    /// The cycle of `scenario`'s controller in `instance`, with tick 0 at `t0_ns` and peers
    /// declared dead after `stale_periods` periods without a fresh sample. Opens the
    /// iceoryx2 node `controller` and its four ports.
    pub fn new(
        scenario: &Scenario,
        instance: &Instance,
        t0_ns: i64,
        stale_periods: u64,
    ) -> Result<Self, String> {
        Self::with_faults(
            scenario,
            instance,
            t0_ns,
            stale_periods,
            FaultPlan::default(),
        )
    }

    fn with_faults(
        sc: &Scenario,
        instance: &Instance,
        t0_ns: i64,
        stale_periods: u64,
        faults: FaultPlan,
    ) -> Result<Self, String> {
        let controller = crate::sim::build_controller(sc).map_err(|e| e.to_string())?;
        let pipeline = Pipeline::new(
            crate::sim::pipeline_config(sc, t0_ns),
            controller,
            sc.arm_nominal,
        )
        .map_err(|e| format!("safety pipeline: {e}"))?;
        // A silent master is held, then safe-stopped by the pipeline; only after that (the
        // emulated delay plus the hold and stop timeouts) is it declared dead.
        let wd = sc.safety.master_watchdog;
        let grace_ns = sc.delay.max_delay_ns() + wd.hold_timeout_ns + wd.stop_timeout_ns;
        let master_periods = stale_periods + (grace_ns / sc.run.period_ns.max(1)) as u64;
        let ports = open_ports(instance).map_err(|e| e.to_string())?;
        Ok(Self {
            ports,
            pipeline: Box::new(pipeline),
            t0_ns,
            period_ns: sc.run.period_ns,
            faults,
            states: Freshness::new("slave_state", "plant", stale_periods),
            masters: Freshness::new("master_cmd", "master", master_periods),
            master_seq: SeqCounters::default(),
            newest_state: None,
            stale_states: 0,
            plant_missed_periods: sc.safety.plant_missed_periods,
        })
    }

    /// Tick `k`: receive, step the pipeline, publish (see the module docs). `Ok(None)`
    /// while the pipeline waits for its first plant state (nothing is published).
    pub fn step(&mut self, k: u64) -> Result<Option<Row>, Failure> {
        if self.faults.exits(k) {
            return Err(Failure::Injected { tick: k });
        }
        let tick_ns = |seq: u64| self.t0_ns + seq as i64 * self.period_ns;
        let p = &mut self.ports;
        while let Some(m) = p.master_rx.receive().map_err(Failure::Bridge)? {
            self.masters.saw(m.seq);
            if self.master_seq.accept(m.seq) {
                let arrival = MasterArrival {
                    seq: m.seq,
                    t_send_ns: m.t_send_ns,
                    t_tick_ns: tick_ns(m.seq),
                    sample: m.sample(),
                };
                // Rejections are counted by the pipeline.
                let _ = self.pipeline.offer_master(monotonic_ns(), &arrival);
            }
        }
        if let Some(s) = p.state_rx.latest().map_err(Failure::Bridge)? {
            self.states.saw(s.seq);
            if self.newest_state.is_none_or(|n| s.seq > n.seq) {
                self.newest_state = Some(s);
                let arrival = StateArrival {
                    seq: s.seq,
                    t_send_ns: s.t_send_ns,
                    t_tick_ns: tick_ns(s.seq),
                    state: s.state(),
                    force_n: s.force().norm(),
                };
                let _ = self.pipeline.offer_state(monotonic_ns(), &arrival);
            }
        }
        self.states.check(k)?;
        self.masters.check(k)?;
        if self.newest_state.is_none_or(|s| s.seq != k) {
            self.stale_states += 1;
        }
        let out = self.pipeline.step(tick_ns(k));
        let Some(state_msg) = self.newest_state else {
            return Ok(None);
        };
        let torque = match out.publish {
            Publish::Torque => Some(TorqueCommand::answering(&state_msg, &out.tau)),
            Publish::Brake => Some(TorqueCommand::brake_request(&state_msg)),
            Publish::Nothing => None,
        };
        if !self.faults.stalls(k)
            && let Some(mut torque) = torque
        {
            // An injected corruption of the torque stream (after the sanitizer, as a
            // corrupted link would do it): the plant's guard must reject it.
            if let Some(bad) = self.faults.corrupts(k) {
                torque.tau[0] = bad;
            }
            torque.set_stamp(k, monotonic_ns());
            p.torque_tx.send_as_is(torque).map_err(Failure::Bridge)?;
        }
        if !self.faults.stalls(k) {
            let mut feedback = ForceFeedback::from_force(&state_msg.force());
            if let Some(bad) = self.faults.corrupts(k) {
                feedback.force[0] = bad;
            }
            feedback.set_stamp(k, monotonic_ns());
            p.feedback_tx
                .send_as_is(feedback)
                .map_err(Failure::Bridge)?;
        }
        if out.publish == Publish::Brake {
            // Latched in the pipeline: the brake request went out; this run cannot go on
            // commanding the plant.
            return Err(Failure::PlantLost {
                tick: k,
                limit: self.plant_missed_periods,
            });
        }
        let q_s = out.state.map_or(state_msg.state().q, |s| s.q);
        Ok(Some(Row {
            k,
            state_seq: state_msg.seq,
            q_s: q_s.into(),
            q_ref: out.reference.q.into(),
            e: out.e.into(),
            tau: out.tau.into(),
            d_hat: out.d_hat.map(Vector::into),
            mode: out.mode.code(),
            brake: out.brake_request,
        }))
    }

    /// Cycles whose newest plant state was not the tick's own.
    pub fn stale_states(&self) -> u64 {
        self.stale_states
    }

    /// The master stream's counters: `(received, lost, duplicates, out_of_order)`.
    pub fn master_link(&self) -> (u64, u64, u64, u64) {
        let c = self.master_seq;
        (c.received, c.lost, c.duplicates, c.out_of_order)
    }

    /// The safety pipeline's counters.
    pub fn pipeline_counters(&self) -> PipelineCounters {
        self.pipeline.counters()
    }

    /// Puts the arm into the safe stop from the next step on.
    pub fn request_safe_stop(&mut self, cause: StopCause) {
        self.pipeline.request_safe_stop(cause);
    }

    /// The next safety event, oldest first (the log keeps the first 64).
    pub fn pop_event(&mut self) -> Option<SafetyEvent> {
        self.pipeline.pop_event()
    }

    /// Safety events the log had to drop.
    pub fn events_dropped(&self) -> u64 {
        self.pipeline.events_dropped()
    }

    /// Steps in which the torque limit clamped.
    pub fn torque_limit_hits(&self) -> u64 {
        self.pipeline.controller().torque_limit_hits()
    }

    /// Steps the control law faulted on.
    pub fn controller_faults(&self) -> u64 {
        self.pipeline.controller().fault_count()
    }
}

/// `teleop controller`.
pub fn main(args: &ControllerArgs) -> ExitCode {
    super::on_big_stack(Role::Controller, || run(args))
}

fn run(args: &ControllerArgs) -> ExitCode {
    let _ = crate::executor::shutdown::install();
    let setup = match Setup::load(Role::Controller, &args.common) {
        Ok(s) => s,
        Err(code) => return code,
    };
    if !(0.0..0.9).contains(&args.offset) {
        setup.say(format!(
            "--offset {}: allowed is 0 <= offset < 0.9 (fraction of the period)",
            args.offset
        ));
        return ExitCode::from(2);
    }
    let cycle = ControllerCycle::with_faults(
        &setup.scenario,
        &setup.instance,
        setup.t0_ns,
        setup.stale_periods,
        setup.faults,
    );
    let mut cycle = match cycle {
        Ok(c) => CycleThreadOnly::new(c),
        Err(e) => {
            setup.say(e);
            return ExitCode::from(2);
        }
    };
    let (mut csv, csv_path, mut write_errors) = match setup.open_csv(CSV_HEADER) {
        Ok(opened) => opened,
        Err(code) => return code,
    };

    let ticks = setup.ticks;
    let offset_ns = (args.offset * setup.period_ns as f64).round() as i64;
    let t0_ns = setup.t0_ns;
    let mut ticks_run = 0u64;
    let mut failure: Option<Failure> = None;
    let mut failed_at: Option<u64> = None;
    let mut queue: Box<TelemetryQueue<Row, 8192>> = Box::default();
    let mut rows = 0u64;
    let mut line = String::with_capacity(512);
    let mut row_error: Option<String> = None;

    // Overrun escalation: more missed deadlines in a burst than a peer may be silent
    // (`--stale-periods`), or a sustained rate above 10 %, puts the arm into the safe stop.
    let max_misses = u32::try_from(setup.stale_periods)
        .unwrap_or(u32::MAX)
        .max(1);
    let mut config = setup.executor_config(t0_ns + offset_ns, ticks);
    config.overrun = crate::executor::OverrunPolicy::Escalate {
        max_misses,
        window_cycles: max_misses.saturating_mul(10),
    };
    // The handler runs on the cycle thread, which then stops; the safe stop is requested
    // and published below, once the executor has returned the cycle.
    let executor = match Executor::new(config) {
        Ok(e) => e.on_safe_state(|_| {}),
        Err(e) => {
            setup.say(e);
            return ExitCode::from(2);
        }
    };
    let result = executor.run_with_telemetry(
        &mut queue,
        |row: Row| {
            if row_error.is_none() {
                match write_row(&mut csv, &mut line, &row) {
                    Ok(()) => rows += 1,
                    Err(e) => row_error = Some(e.to_string()),
                }
            }
        },
        |info, tx| {
            let k = info.slot;
            let step = cycle.get().step(k).map(|row| {
                if let Some(row) = row {
                    let _ = tx.push(row);
                }
            });
            ticks_run = k + 1;
            match step {
                Ok(()) => CycleControl::Continue,
                Err(f) => {
                    failure = Some(f);
                    failed_at = Some(k);
                    CycleControl::Stop
                }
            }
        },
    );
    let report = match result {
        Ok(r) => r,
        Err(e) => {
            setup.say(format!("executor: {e}"));
            return ExitCode::from(e.exit_code());
        }
    };
    let escalation = report.escalation();
    if let Some(esc) = escalation {
        let c = cycle.get();
        c.request_safe_stop(StopCause::DeadlineOverruns);
        if let Ok(Some(row)) = c.step(esc.slot + 1)
            && row_error.is_none()
        {
            match write_row(&mut csv, &mut line, &row) {
                Ok(()) => rows += 1,
                Err(e) => row_error = Some(e.to_string()),
            }
        }
        if failure.is_none() {
            failure = Some(Failure::DeadlineOverruns {
                tick: esc.slot,
                missed: esc.missed_total,
            });
            failed_at = Some(esc.slot);
        }
    }
    Setup::close_csv(csv, &csv_path, row_error, &mut write_errors);
    let results = ControllerResults {
        role: Role::Controller.name(),
        ticks_planned: ticks,
        ticks_run,
        stale_states: cycle.get().stale_states(),
        master_link: {
            let (received, lost, duplicates, out_of_order) = cycle.get().master_link();
            LinkCountersJson {
                received,
                lost,
                duplicates,
                out_of_order,
                overflows: 0,
            }
        },
        safety: {
            let c = cycle.get();
            let mut events = Vec::new();
            while let Some(e) = c.pop_event() {
                events.push(describe_event(&e, t0_ns, setup.period_ns));
            }
            SafetyJson::of(&c.pipeline_counters(), events, c.events_dropped())
        },
        torque_limit_hits: cycle.get().torque_limit_hits(),
        controller_faults: cycle.get().controller_faults(),
        csv_rows: rows,
        escalation: escalation
            .map(|e| serde_json::json!({"tick": e.slot, "missed_total": e.missed_total})),
        executor: ExecutorRecord::of(&report),
        failure: failure.as_ref().map(ToString::to_string),
        failed_at_tick: failed_at,
    };
    // The node and ports go before the results are written: peers see us leave.
    drop(cycle);
    if let Err(e) = write_json(&setup.out_file("json"), &results) {
        write_errors.push(format!("controller.json: {e}"));
    }
    finish(&setup, failure.as_ref(), &write_errors)
}
