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
//!    tick counts as a stale state; with no new state at all it is a blind tick, on which
//!    the pipeline commands from its nominal model's prediction with the observer frozen,
//!    and it stops commanding after `safety.plant_missed_periods`);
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
//! `[safety] escalation_periods`, or more than 10 % sustained) switches the cycle to the
//! pipeline's safe stop (`StopCause::DeadlineOverruns`) at the next cycle, on the
//! real-time thread; the cycle keeps publishing the safe-stop torque (or the brake
//! request) every period until the run ends, and the process exits 1. When a
//! `SlaveState` reports the plant's brake engaged, the pipeline stops commanding and
//! freezes the observer, the event is logged, and the process ends with exit 1. A dead
//! master is declared only after the emulated delay plus the master watchdog's hold and
//! stop timeouts, so that the arm is first held and brought into the safe stop.
//!
//! Before tick 0 every port waits for its peer and builds its iceoryx2 connections
//! ([`ControllerCycle::connect`]), so that even the first cycles allocate nothing.
//!
//! The cycle allocates nothing: the ports poll `receive()` (no WaitSet), the delay line
//! is a fixed-capacity ring allocated before the loop, the controller is plain math, and
//! a telemetry row that does not fit the queue is counted, not waited for.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use rt_core::pipeline::{
    MasterArrival, PipelineCounters, Publish, SlaveOutput, SlavePipeline, StateArrival,
    TrackingController,
};
use rt_core::safety::{SafetyEvent, StopCause};
use rt_core::{Controller, TwoLinkArm, Vector};
use shm_bridge::{
    Bridge, ForceFeedback, MasterCommand, Message, Port, Publisher, SlaveState, Subscriber,
    TorqueCommand,
};

use super::delay_meter::DelayMeter;
use super::master_seq::SeqCounters;
use super::report::{
    BrakeSeen, ControllerResults, EscalationRecord, InjectedRecord, LatencyRecord, SeqRecord,
    StreamIn, StreamOut, describe_event, safety_record,
};
use super::{
    CsvRow, Failure, FaultPlan, Freshness, Process, ProcessArgs, Role, RunEnd, Setup, Telemetry,
    csv_fields, joint_columns,
};
use crate::atomic_file::AtomicFile;
use crate::executor::clock::now_ns;
use crate::executor::{Escalation, ExecutorConfig, ExecutorReport};
use crate::recording::Entry;
use crate::recording::replay::step_events;
use crate::scenario::{ArmDynamics, DelayMode, JOINTS, Scenario};
use crate::wiring::LINK_CAPACITY;
use shm_bridge::Instance;

/// Arguments of `teleop controller`.
#[derive(Debug, Clone, clap::Args)]
pub struct ControllerArgs {
    #[command(flatten)]
    pub common: ProcessArgs,
    /// Phase of the controller's cycle after the tick, as a fraction of the period.
    #[arg(long, value_name = "FRACTION", default_value_t = 0.25)]
    pub offset: f64,
    /// Record every input of the controller's pipeline, and each step, to FILE
    /// (docs/recording.md; `teleop replay FILE` replays it).
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
}

/// One tick as the controller saw it: a row of `controller.csv`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row<const N: usize = JOINTS> {
    /// Tick index.
    pub k: u64,
    /// Sequence number of the plant state used (`k` unless the state was stale).
    pub state_seq: u64,
    /// The measured slave position, rad.
    pub q_s: [f64; N],
    /// The delayed master position `q_m(t_k - T_m(t_k))`, rad.
    pub q_ref: [f64; N],
    /// The tracking error the controller computed, rad.
    pub e: [f64; N],
    /// The torque sent, N m.
    pub tau: [f64; N],
    /// The observer's estimate, N m (SMC-DOB only).
    pub d_hat: Option<[f64; N]>,
    /// The pipeline's mode (`rt_core::pipeline::SlaveMode::code`).
    pub mode: u8,
    /// Whether the brake was requested (plant state lost).
    pub brake: bool,
}

/// Header of `controller.csv` for the paper's arm (an `N`-joint run has `N` columns per
/// joint group).
pub const CSV_HEADER: &str =
    "k,state_seq,q_s_1,q_s_2,q_ref_1,q_ref_2,e_1,e_2,tau_1,tau_2,d_hat_1,d_hat_2,mode,brake";

impl<const N: usize> CsvRow for Row<N> {
    fn header() -> String {
        let groups: Vec<String> = ["q_s", "q_ref", "e", "tau", "d_hat"]
            .iter()
            .map(|g| joint_columns(g, N))
            .collect();
        format!("k,state_seq,{},mode,brake", groups.join(","))
    }

    fn write(&self, out: &mut AtomicFile, line: &mut String) -> std::io::Result<()> {
        line.clear();
        let _ = write!(line, "{},{}", self.k, self.state_seq);
        csv_fields(line, &self.q_s);
        csv_fields(line, &self.q_ref);
        csv_fields(line, &self.e);
        csv_fields(line, &self.tau);
        match self.d_hat {
            Some(d) => csv_fields(line, &d),
            None => (0..N).for_each(|_| line.push(',')),
        }
        let _ = write!(line, ",{},{}", self.mode, u8::from(self.brake));
        out.write_line(line)
    }
}

struct Ports<const N: usize> {
    master_rx: Subscriber<MasterCommand<N>>,
    state_rx: Subscriber<SlaveState<N>>,
    torque_tx: Publisher<TorqueCommand<N>>,
    feedback_tx: Publisher<ForceFeedback<N>>,
    /// Last: dropped after its ports.
    _bridge: Bridge,
}

fn open_ports<const N: usize>(instance: &Instance) -> Result<Ports<N>, shm_bridge::BridgeError> {
    let bridge = Bridge::open(instance, Role::Controller.name())?;
    Ok(Ports {
        master_rx: bridge.subscriber()?,
        state_rx: bridge.subscriber()?,
        torque_tx: bridge.publisher()?,
        feedback_tx: bridge.publisher()?,
        _bridge: bridge,
    })
}

type Pipeline<const N: usize, D> = SlavePipeline<TrackingController<D, N>, D, N, LINK_CAPACITY>;

/// The controller's work for one tick, with everything it touches allocated up front:
/// the ports and the slave-side safety pipeline of `rt_core::pipeline` (sample guards,
/// delay line keyed by tick time, plant and master watchdogs, the tracking law, safe
/// stop, torque sanitizer), built exactly as `teleop sim` builds it
/// (`sim::pipeline_config`). [`ControllerCycle::step`] allocates nothing
/// (`tests/run_controller_alloc.rs` counts).
pub struct ControllerCycle<const N: usize = JOINTS, D = TwoLinkArm> {
    ports: Ports<N>,
    pipeline: Box<Pipeline<N, D>>,
    t0_ns: i64,
    period_ns: i64,
    faults: FaultPlan,
    states: Freshness,
    masters: Freshness,
    master_seq: SeqCounters,
    newest_state: Option<SlaveState<N>>,
    stale_states: u64,
    /// Periods without a new plant state, and the longest such run.
    states_silent: u64,
    longest_state_silence: u64,
    masters_silent: u64,
    longest_master_silence: u64,
    plant_missed_periods: u32,
    brake_seen: Option<BrakeSeen>,
    brake_cause: &'static str,
    /// Corrupted torque commands and force feedback sent (`--fault controller:...`).
    injected: [InjectedRecord; 2],
    /// A safe stop requested since the last step, for the recording.
    stop_requested: Option<StopCause>,
    /// `T(t)` measured, with `[delay] kind = "network"`.
    delay_meter: Option<Box<DelayMeter>>,
}

impl<const N: usize, D: ArmDynamics<N>> ControllerCycle<N, D> {
    /// The cycle of `scenario`'s controller in `instance`, with tick 0 at `t0_ns` and peers
    /// declared dead after `stale_periods` periods without a fresh sample. Opens the
    /// iceoryx2 node `controller` and its four ports.
    pub fn new(
        scenario: &Scenario<N, D>,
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
        sc: &Scenario<N, D>,
        instance: &Instance,
        t0_ns: i64,
        stale_periods: u64,
        faults: FaultPlan,
    ) -> Result<Self, String> {
        let controller = crate::wiring::build_controller(sc).map_err(|e| e.to_string())?;
        let pipeline = Pipeline::new(
            crate::wiring::pipeline_config(sc, t0_ns),
            controller,
            sc.arm.nominal,
        )
        .map_err(|e| format!("safety pipeline: {e}"))?;
        // A silent master is held, then safe-stopped by the pipeline; only after that (the
        // emulated delay plus the hold and stop timeouts) is it declared dead.
        let wd = sc.safety.master_watchdog;
        let grace_ns = sc.delay.profile.max_delay_ns() + wd.hold_timeout_ns + wd.stop_timeout_ns;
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
            states_silent: 0,
            longest_state_silence: 0,
            masters_silent: 0,
            longest_master_silence: 0,
            plant_missed_periods: sc.safety.plant_missed_periods,
            brake_seen: None,
            brake_cause: "none",
            injected: [
                InjectedRecord::new(TorqueCommand::<N>::STREAM),
                InjectedRecord::new(ForceFeedback::<N>::STREAM),
            ],
            stop_requested: None,
            delay_meter: match sc.delay.mode {
                DelayMode::Network => Some(Box::new(DelayMeter::new()?)),
                DelayMode::Emulated => None,
            },
        })
    }

    /// Waits until every port has its peer (or CLOCK_MONOTONIC `deadline_ns`) and builds
    /// the iceoryx2 connections, so the first [`step`](Self::step) allocates nothing.
    /// Returns the services that had no peer by the deadline.
    pub fn connect(&self, deadline_ns: i64) -> Result<Vec<String>, Failure> {
        shm_bridge::connect_all(&self.ports(), deadline_ns).map_err(Failure::Bridge)
    }

    /// Its four ports.
    fn ports(&self) -> [&dyn Port; 4] {
        let p = &self.ports;
        [&p.master_rx, &p.state_rx, &p.torque_tx, &p.feedback_tx]
    }

    /// Tick `k`: receive, step the pipeline, publish (see the module docs). `Ok(None)`
    /// while the pipeline waits for its first plant state (nothing is published).
    pub fn step(&mut self, k: u64) -> Result<Option<Row<N>>, Failure> {
        self.step_recorded(k, &mut |_| {})
    }

    /// [`step`](Self::step), handing `record` every input given to the pipeline and the
    /// step's result and safety events ([`Entry`], in the order the pipeline saw them):
    /// what `teleop run --record` writes. `record` runs on the cycle's thread: it must
    /// not allocate or block (the controller pushes into its telemetry queue).
    pub fn step_recorded(
        &mut self,
        k: u64,
        record: &mut impl FnMut(Entry<N>),
    ) -> Result<Option<Row<N>>, Failure> {
        if let Some(cause) = self.stop_requested.take() {
            record(Entry::SafeStop { k, cause });
        }
        self.receive_masters(k, record)?;
        self.receive_state(k, record)?;
        if self.newest_state.is_some() {
            self.longest_state_silence = self.longest_state_silence.max(self.states_silent);
        }
        if self.master_seq.newest.is_some() {
            self.longest_master_silence = self.longest_master_silence.max(self.masters_silent);
        }
        self.states.check(k)?;
        self.masters.check(k)?;
        if self.newest_state.is_none_or(|s| s.seq != k) {
            self.stale_states += 1;
        }
        let out = self.pipeline.step(self.tick_ns(k));
        if let Some(meter) = &mut self.delay_meter {
            meter.at_step(k, now_ns());
        }
        record(Entry::step(k, &out));
        for event in step_events(&out) {
            record(Entry::Event { k, event });
        }
        let Some(state_msg) = self.newest_state else {
            return Ok(None);
        };
        if !self.faults.stalls(k) {
            self.publish(k, &out, &state_msg)?;
        }
        if let Some(b) = &self.brake_seen {
            // Logged and latched in the pipeline, which publishes nothing from now on.
            return Err(Failure::PlantBraked {
                tick: b.tick,
                plant_tick: b.plant_tick,
                cause: self.brake_cause,
            });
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

    /// The time of tick `seq` on the run's grid, ns.
    fn tick_ns(&self, seq: u64) -> i64 {
        self.t0_ns + seq as i64 * self.period_ns
    }

    /// Offers every new master sample to the pipeline (in sequence: duplicates and
    /// older ones are counted and dropped before it), recording each.
    fn receive_masters(
        &mut self,
        k: u64,
        record: &mut impl FnMut(Entry<N>),
    ) -> Result<(), Failure> {
        self.masters_silent += 1;
        while let Some(m) = self.ports.master_rx.receive().map_err(Failure::Bridge)? {
            self.masters_silent = 0;
            self.masters.saw(m.seq);
            if self.master_seq.accept(m.seq) {
                let arrival = MasterArrival {
                    seq: m.seq,
                    t_send_ns: m.t_send_ns,
                    t_tick_ns: self.tick_ns(m.seq),
                    sample: m.sample(),
                };
                // Rejections are counted by the pipeline.
                let now_ns = now_ns();
                let accepted = self.pipeline.offer_master(now_ns, &arrival).is_ok();
                if let (true, Some(meter)) = (accepted, &mut self.delay_meter) {
                    meter.accepted(m.seq, m.t_send_ns);
                }
                record(Entry::Master { k, now_ns, arrival });
            }
        }
        Ok(())
    }

    /// Offers the newest plant state, if newer than the last, to the pipeline, and the
    /// plant's first brake report; records both.
    fn receive_state(&mut self, k: u64, record: &mut impl FnMut(Entry<N>)) -> Result<(), Failure> {
        self.states_silent += 1;
        let Some(s) = self.ports.state_rx.latest().map_err(Failure::Bridge)? else {
            return Ok(());
        };
        self.states.saw(s.seq);
        if self.newest_state.is_some_and(|n| s.seq <= n.seq) {
            return Ok(());
        }
        self.states_silent = 0;
        if let Some((cause, plant_tick)) = s.brake_status()
            && self.brake_seen.is_none()
        {
            let t_ns = self.tick_ns(k);
            self.pipeline.plant_braked(t_ns, plant_tick);
            record(Entry::PlantBraked {
                k,
                t_ns,
                plant_tick,
            });
            self.brake_cause = cause.name();
            self.brake_seen = Some(BrakeSeen {
                tick: k,
                plant_tick,
                cause: cause.name().into(),
            });
        }
        self.newest_state = Some(s);
        let arrival = StateArrival {
            seq: s.seq,
            t_send_ns: s.t_send_ns,
            t_tick_ns: self.tick_ns(s.seq),
            state: s.state(),
            force_n: s.force().norm(),
        };
        let now_ns = now_ns();
        let _ = self.pipeline.offer_state(now_ns, &arrival);
        record(Entry::State { k, now_ns, arrival });
        Ok(())
    }

    /// Publishes the step's torque command (if any) and the force feedback of
    /// `state_msg`, with `--fault`'s corruptions.
    fn publish(
        &mut self,
        k: u64,
        out: &SlaveOutput<N>,
        state_msg: &SlaveState<N>,
    ) -> Result<(), Failure> {
        let torque = match out.publish {
            Publish::Torque => Some(TorqueCommand::answering(state_msg, &out.tau)),
            Publish::Brake => Some(TorqueCommand::brake_request(state_msg)),
            Publish::Nothing => None,
        };
        if let Some(mut torque) = torque {
            // An injected corruption of the torque stream (after the sanitizer, as a
            // corrupted link would do it): the plant's guard must reject it.
            self.inject(k, 0, &mut torque.tau[0]);
            torque.set_stamp(k, now_ns());
            self.ports
                .torque_tx
                .send_as_is(torque)
                .map_err(Failure::Bridge)?;
        }
        let mut feedback = ForceFeedback::from_force(&state_msg.force());
        self.inject(k, 1, &mut feedback.force[0]);
        feedback.set_stamp(k, now_ns());
        self.ports
            .feedback_tx
            .send_as_is(feedback)
            .map_err(Failure::Bridge)
    }

    /// `--fault controller:...`: replaces `value` with the plan's corruption if tick `k`
    /// has one, counting it for stream `stream` (0 torque, 1 force feedback).
    fn inject(&mut self, k: u64, stream: usize, value: &mut f64) {
        if let Some(bad) = self.faults.corrupts(k) {
            *value = bad;
            self.injected[stream].count(bad);
        }
    }

    /// Cycles whose newest plant state was not the tick's own.
    pub fn stale_states(&self) -> u64 {
        self.stale_states
    }

    /// The master stream's sequence counters.
    pub fn master_seq(&self) -> SeqRecord {
        let c = self.master_seq;
        SeqRecord {
            received: c.received,
            gaps: c.lost,
            duplicates: c.duplicates,
            out_of_order: c.out_of_order,
        }
    }

    /// The streams as this process's ports counted them.
    pub fn streams(&self) -> (Vec<StreamIn>, Vec<StreamOut>) {
        let p = &self.ports;
        (
            vec![
                StreamIn::of(
                    MasterCommand::<N>::STREAM,
                    Role::Master,
                    &p.master_rx.stats(),
                    self.longest_master_silence,
                ),
                StreamIn::of(
                    SlaveState::<N>::STREAM,
                    Role::Plant,
                    &p.state_rx.stats(),
                    self.longest_state_silence,
                ),
            ],
            vec![
                StreamOut::of(TorqueCommand::<N>::STREAM, p.torque_tx.sent()),
                StreamOut::of(ForceFeedback::<N>::STREAM, p.feedback_tx.sent()),
            ],
        )
    }

    /// The corrupted samples this cycle sent (`--fault controller:nan@S|range@S`).
    pub fn injected(&self) -> Vec<InjectedRecord> {
        self.injected.to_vec()
    }

    /// The plant's brake, if a state reported it.
    pub fn brake_seen(&self) -> Option<&BrakeSeen> {
        self.brake_seen.as_ref()
    }

    /// The safety pipeline's counters.
    pub fn pipeline_counters(&self) -> PipelineCounters {
        self.pipeline.counters()
    }

    /// Puts the arm into the safe stop from the next step on.
    pub fn request_safe_stop(&mut self, cause: StopCause) {
        self.pipeline.request_safe_stop(cause);
        self.stop_requested = Some(cause);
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

/// The controller in the process lifecycle: [`ControllerCycle::step`] is its tick.
impl<const N: usize, D: ArmDynamics<N>> Process<N, D> for ControllerCycle<N, D> {
    type Args = ControllerArgs;
    type Row = Row<N>;
    type Results = ControllerResults;

    fn set_up(
        args: &ControllerArgs,
        setup: &Setup<N, D>,
    ) -> Result<(Self, ExecutorConfig), ExitCode> {
        if !(0.0..0.9).contains(&args.offset) {
            setup.say(format!(
                "--offset {}: allowed is 0 <= offset < 0.9 (fraction of the period)",
                args.offset
            ));
            return Err(ExitCode::from(2));
        }
        let cycle = Self::with_faults(
            &setup.scenario,
            &setup.instance,
            setup.t0_ns,
            setup.stale_periods,
            setup.faults,
        )
        .map_err(|e| {
            setup.say(e);
            ExitCode::from(2)
        })?;
        // Every port connected before tick 0 (a peer not up by then is caught by staleness).
        setup.connect(&cycle.ports())?;
        let offset_ns = (args.offset * setup.period_ns as f64).round() as i64;
        Ok((cycle, escalating_config(setup, setup.t0_ns + offset_ns)))
    }

    fn tick(&mut self, k: u64, out: &mut Telemetry<'_, '_, Row<N>, N>) -> Result<(), Failure> {
        if let Some(row) = self.step_recorded(k, &mut |e| out.record(e))? {
            out.row(row);
        }
        Ok(())
    }

    fn recording(args: &ControllerArgs) -> Option<(&Path, &ProcessArgs)> {
        args.record.as_deref().map(|p| (p, &args.common))
    }

    /// From the next step on the cycle runs and publishes the safe stop until the run
    /// ends.
    fn escalated(&mut self, esc: &Escalation) -> Option<Failure> {
        self.request_safe_stop(StopCause::DeadlineOverruns);
        Some(Failure::DeadlineOverruns {
            tick: esc.slot,
            missed: esc.missed_total,
        })
    }

    fn finish(
        mut self,
        setup: &Setup<N, D>,
        report: &ExecutorReport,
        end: &mut RunEnd,
    ) -> ControllerResults {
        let mut events = Vec::new();
        while let Some(e) = self.pop_event() {
            events.push(describe_event(&e, setup.t0_ns, setup.period_ns));
        }
        ControllerResults {
            role: Role::Controller.name().into(),
            safety_profile: setup.scenario.safety.describe(setup.scenario.run.rate_hz),
            profile: setup.scenario.safety.profile.name().into(),
            ticks_planned: setup.ticks,
            ticks_run: end.ticks_run,
            stale_states: self.stale_states(),
            master_seq: self.master_seq(),
            safety: safety_record(&self.pipeline, events, self.events_dropped()),
            torque_limit_hits: self.torque_limit_hits(),
            controller_faults: self.controller_faults(),
            csv_rows: end.csv_rows,
            escalation: report.escalation().map(|e| EscalationRecord {
                tick: e.slot,
                missed_total: e.missed_total,
            }),
            plant_brake: self.brake_seen().cloned(),
            measured_delay: self
                .delay_meter
                .as_ref()
                .map(|m| LatencyRecord::of(m.histogram())),
            record: end.record(report, self.streams(), self.injected()),
        }
    }
}

/// The controller's executor configuration, its first deadline at `start_ns`.
fn escalating_config<const N: usize, D>(setup: &Setup<N, D>, start_ns: i64) -> ExecutorConfig {
    // Overrun escalation: more missed deadlines in a burst than `[safety]
    // escalation_periods`, or a sustained rate above 10 %, puts the arm into the safe stop.
    let max_misses = setup.scenario.safety.escalation_periods.max(1);
    let mut config = setup.executor_config(start_ns, setup.ticks);
    config.overrun = crate::executor::OverrunPolicy::Escalate {
        max_misses,
        window_cycles: max_misses.saturating_mul(10),
    };
    // The cycle itself reacts to the escalation (`CycleInfo::escalated`, handed to
    // `Process::escalated`): from the next cycle on it runs and publishes the safe stop.
    config
}
