//! `teleop controller`: the SMC-DOB (or SMC) of the scenario in the real-time executor.
//!
//! Cycle `k` runs at `t0 + k * period + offset` (offset a quarter period by default, so
//! the plant's state of tick `k` has arrived), and mirrors one tick of `teleop sim`:
//!
//! 1. receive every new `MasterCommand` into the delay emulation, keyed by the tick time
//!    it represents (`t0 + seq * period`), so the emulated delay is exact;
//! 2. take the newest `SlaveState` (it should be seq `k`; an older one is used and
//!    counted as a stale state);
//! 3. reference `q_m(t_k - T_m(t_k))` from the delay emulation (eq. 7);
//! 4. step the controller (eq. 14 with the observer of eqs. 11-13, or eq. 10);
//! 5. publish `TorqueCommand(seq = k)` answering the state, and `ForceFeedback(seq = k)`
//!    with the state's measured force, to the master;
//! 6. push the tick's row to the telemetry queue, which the executor's non-real-time
//!    monitor thread writes to `controller.csv`.
//!
//! The cycle allocates nothing: the ports poll `receive()` (no WaitSet), the delay line
//! is a fixed-capacity ring allocated before the loop, the controller is plain math, and
//! a telemetry row that does not fit the queue is counted, not waited for.

use std::fmt::Write as _;
use std::process::ExitCode;

use rt_core::{Controller, JointState, Smc, SmcDob, Vector};
use serde::Serialize;
use shm_bridge::{
    Bridge, DelaySchedule, DelayedLink, ForceFeedback, Impairment, LinkConfig, LinkCounters,
    MasterCommand, Message, Publisher, SlaveState, Subscriber, TorqueCommand, monotonic_ns,
};

use super::results::AtomicFile;
use super::{
    CycleThreadOnly, ExecutorRecord, Failure, Freshness, LINK_CAPACITY, ProcessArgs, Role, Setup,
    csv_fields, finish, write_json,
};
use crate::executor::{CycleControl, Executor, TelemetryQueue};
use crate::scenario::{ControllerKind, JOINTS};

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
#[derive(Clone, Copy, Debug)]
struct Row {
    k: u64,
    state_seq: u64,
    q_s: [f64; JOINTS],
    q_ref: [f64; JOINTS],
    e: [f64; JOINTS],
    tau: [f64; JOINTS],
    d_hat: Option<[f64; JOINTS]>,
}

/// Header of `controller.csv`.
pub const CSV_HEADER: &str =
    "k,state_seq,q_s_1,q_s_2,q_ref_1,q_ref_2,e_1,e_2,tau_1,tau_2,d_hat_1,d_hat_2";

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
    torque_limit_hits: u64,
    controller_faults: u64,
    csv_rows: u64,
    executor: ExecutorRecord,
    failure: Option<String>,
    /// The tick at which the failure was detected.
    failed_at_tick: Option<u64>,
}

#[derive(Debug, Serialize)]
pub(crate) struct LinkCountersJson {
    received: u64,
    lost: u64,
    duplicates: u64,
    out_of_order: u64,
    overflows: u64,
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

fn open_ports(setup: &Setup) -> Result<Ports, shm_bridge::BridgeError> {
    let bridge = Bridge::open(&setup.instance, Role::Controller.name())?;
    Ok(Ports {
        master_rx: bridge.subscriber()?,
        state_rx: bridge.subscriber()?,
        torque_tx: bridge.publisher()?,
        feedback_tx: bridge.publisher()?,
        _bridge: bridge,
    })
}

/// `teleop controller`.
pub fn main(args: &ControllerArgs) -> ExitCode {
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
    let sc = &setup.scenario;
    let c = &sc.controller;
    let dt_s = sc.run.period_ns as f64 * 1e-9;
    let built: Result<Box<dyn Controller<JOINTS> + Send>, String> = match (c.kind, c.observer_x) {
        (ControllerKind::Smc, _) => Smc::new(sc.arm_nominal, c.gains, c.torque_limit)
            .map(|x| Box::new(x) as Box<dyn Controller<JOINTS> + Send>)
            .map_err(|e| e.to_string()),
        (ControllerKind::SmcDob, Some(x)) => {
            SmcDob::new(sc.arm_nominal, c.gains, x, dt_s, c.torque_limit)
                .map(|x| Box::new(x) as Box<dyn Controller<JOINTS> + Send>)
                .map_err(|e| e.to_string())
        }
        (ControllerKind::SmcDob, None) => Err("controller.observer: required for smc-dob".into()),
    };
    let mut controller = match built {
        Ok(c) => c,
        Err(e) => {
            setup.say(format!("controller: {e}"));
            return ExitCode::from(2);
        }
    };
    controller.reset(&sc.initial);
    let observer = c.observer_x.is_some();

    let initial = MasterCommand::from_sample(&sc.master_rest);
    let link = DelayedLink::<MasterCommand<JOINTS>, LINK_CAPACITY>::new(
        initial,
        LinkConfig {
            schedule: DelaySchedule::Profile(sc.delay.clone()),
            impairment: Impairment::NONE,
            period_ns: setup.period_ns,
            epoch_ns: setup.t0_ns,
        },
    );
    let mut link = match link {
        Ok(l) => Box::new(l),
        Err(e) => {
            setup.say(format!("delay emulation: {e}"));
            return ExitCode::from(2);
        }
    };
    let ports = match open_ports(&setup) {
        Ok(p) => CycleThreadOnly::new(p),
        Err(e) => {
            setup.say(e);
            return ExitCode::from(1);
        }
    };
    let csv_path = setup.out_file("csv");
    let mut csv = match AtomicFile::create(&csv_path) {
        Ok(f) => f,
        Err(e) => {
            setup.say(format!("cannot create {}: {e}", csv_path.display()));
            return ExitCode::from(1);
        }
    };
    let mut write_errors = Vec::new();
    if let Err(e) = csv.write_line(CSV_HEADER) {
        write_errors.push(format!("{}: {e}", csv_path.display()));
    }
    if let Err(f) = setup.check_not_late() {
        return finish(&setup, Some(&f), &write_errors);
    }

    let period_ns = setup.period_ns;
    let t0_ns = setup.t0_ns;
    let ticks = setup.ticks;
    let offset_ns = (args.offset * period_ns as f64).round() as i64;
    let faults = setup.faults;
    let mut states = Freshness::new("slave_state", "plant", setup.stale_periods);
    let mut masters = Freshness::new("master_cmd", "master", setup.stale_periods);
    let mut latest: Option<SlaveState<JOINTS>> = None;
    let mut stale_states = 0u64;
    let mut ticks_run = 0u64;
    let mut failure: Option<Failure> = None;
    let mut failed_at: Option<u64> = None;
    let mut queue: Box<TelemetryQueue<Row, 8192>> = Box::default();
    let mut rows = 0u64;
    let mut line = String::with_capacity(512);
    let mut row_error: Option<String> = None;

    let executor = match Executor::new(setup.executor_config(t0_ns + offset_ns, ticks)) {
        Ok(e) => e,
        Err(e) => {
            setup.say(e);
            return ExitCode::from(2);
        }
    };
    let mut ports = ports;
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
        |cycle, tx| {
            let k = cycle.slot;
            let p = ports.get();
            let step = (|| -> Result<(), Failure> {
                if faults.exits(k) {
                    return Err(Failure::Injected { tick: k });
                }
                while let Some(mut m) = p.master_rx.receive().map_err(Failure::Bridge)? {
                    masters.saw(m.seq);
                    // Key the delay on the tick the sample represents (see module docs).
                    let seq = m.seq;
                    m.set_stamp(seq, t0_ns + seq as i64 * period_ns);
                    link.arrive(m);
                }
                if let Some(s) = p.state_rx.latest().map_err(Failure::Bridge)? {
                    states.saw(s.seq);
                    if latest.is_none_or(|l| s.seq > l.seq) {
                        latest = Some(s);
                    }
                }
                states.check(k)?;
                masters.check(k)?;
                let Some(state_msg) = latest else {
                    // Only possible within the staleness limit of tick 0.
                    stale_states += 1;
                    return Ok(());
                };
                if state_msg.seq != k {
                    stale_states += 1;
                }
                let state: JointState<JOINTS> = state_msg.state();
                let reference = link.output_at(t0_ns + k as i64 * period_ns).sample();
                let out = controller.step(&state, &reference);
                if !faults.stalls(k) {
                    let mut torque = TorqueCommand::answering(&state_msg, &out.tau);
                    torque.set_stamp(k, monotonic_ns());
                    p.torque_tx.send_as_is(torque).map_err(Failure::Bridge)?;
                    let mut feedback = ForceFeedback::from_force(&state_msg.force());
                    feedback.set_stamp(k, monotonic_ns());
                    p.feedback_tx
                        .send_as_is(feedback)
                        .map_err(Failure::Bridge)?;
                }
                let _ = tx.push(Row {
                    k,
                    state_seq: state_msg.seq,
                    q_s: state.q.into(),
                    q_ref: reference.q.into(),
                    e: out.e.into(),
                    tau: out.tau.into(),
                    d_hat: out.d_hat.map(Vector::into),
                });
                Ok(())
            })();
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
    drop(ports);
    if let Some(e) = row_error {
        write_errors.push(format!("{}: {e}", csv_path.display()));
    }
    if let Err(e) = csv.finish() {
        write_errors.push(format!("{}: {e}", csv_path.display()));
    }
    let results = ControllerResults {
        role: Role::Controller.name(),
        ticks_planned: ticks,
        ticks_run,
        stale_states,
        master_link: link.counters().into(),
        torque_limit_hits: controller.torque_limit_hits(),
        controller_faults: controller.fault_count(),
        csv_rows: rows,
        executor: ExecutorRecord::of(&report),
        failure: failure.as_ref().map(ToString::to_string),
        failed_at_tick: failed_at,
    };
    if let Err(e) = write_json(&setup.out_file("json"), &results) {
        write_errors.push(format!("controller.json: {e}"));
    }
    let _ = observer;
    finish(&setup, failure.as_ref(), &write_errors)
}
