//! `teleop plant`: the true arm, integrated in real time, with the torque held between
//! commands (zero-order hold).
//!
//! Cycle `k` runs at `t0 + k * period` and mirrors `teleop sim`, one period behind wall
//! time in simulated time:
//!
//! 1. take the newest `TorqueCommand`; if it answers state seq `k - 1` it is
//!    `tau_{k-1}`, otherwise the newest one held is applied and the tick counts as a
//!    **late torque**;
//! 2. integrate the arm from `t_{k-1}` to `t_k` with it (RK4 sub-steps, the scenario's
//!    disturbance inside the sub-steps), and record tick `k - 1`: the state at `t_{k-1}`,
//!    the torque applied and the lumped disturbance `d` (as `teleop sim` does);
//! 3. publish `SlaveState(seq = k)`;
//! 4. sleep until `0.2 * period` after the tick (the controller answers at `0.25 *
//!    period`), then wait for the torque answering seq `k` until `t0 + k * period + 0.9 *
//!    period`: a bounded spin on `receive()` for at most [`SPIN_LIMIT`] or a fifth of the
//!    period (no system call;
//!    the answer normally comes within it), then, for a late answer, sleeps of
//!    [`POLL_STEP`] between polls; and record the **end-to-end latency** = its arrival −
//!    the state's send time (sub-microsecond resolution inside the spin, [`POLL_STEP`]
//!    after it).
//!
//! So `tau_k`, computed from the state at `t_k`, acts on `[t_k, t_{k+1}]`, exactly the
//! simulator's semantics. The plant runs `ticks + 1` cycles: the last one only
//! integrates the final tick.
//!
//! With `--contact wall|needle` the instrument tip meets tissue at the documented site on
//! the paper's trajectory (docs/world-models.md, "A site for the paper's trajectory"):
//! the contact force `F_e` acts through `J(q)^T` inside the RK4 sub-steps (so it is part
//! of the lumped disturbance `d`), and a force sensor (`ForceSensorParams::NANO17_LIKE`,
//! seed 1) measures it once per tick. The measured force, in the task frame (N), is
//! published in `SlaveState::force` and fed back to the master. The contact, the world
//! and the sensor are [`crate::wiring`]'s (`ContactKind`, `World`, `ForceSensing`), the
//! ones `teleop sim --contact` and the timing replay build.
//!
//! When no fresh torque command has arrived for `[safety] brake_after_periods`, the
//! controller is dead or stalled: the plant engages its brake (latched: the arm is held
//! where it is and no torque is applied), reports it in every later `SlaveState`
//! (`brake`, `brake_tick`) so the controller stops commanding, and the run has failed
//! (exit 1 with the brake's cause and time). The plant goes on holding the arm until
//! the controller's stream is stale (`--stale-periods`), the run ends, or SIGTERM.

use std::fmt::Write as _;
use std::process::ExitCode;
use std::time::Duration;

use plant_sim::brake::{Brake, BrakeCause, BrakeConfig, BrakeEvent, CommandArrival};
use plant_sim::{Plant, lumped_disturbance};
use rt_core::safety::{RejectCounters, TorqueCommandGuard};
use rt_core::{JointState, Vector};
use shm_bridge::BrakeStatus;
use shm_bridge::{Message, SlaveState, Subscriber, TorqueCommand};

use super::report::{
    BrakeRecord, InjectedRecord, PlantResults, RejectRecord, StreamIn, StreamOut, by_reason,
};
use super::{
    ExecutorRecord, Failure, Freshness, LatencyRecord, Ports, ProcessArgs, Role, Setup,
    continue_or_stop, csv_fields, finish, write_json,
};
use crate::atomic_file::AtomicFile;
use crate::executor::clock::now_ns;
use crate::executor::{CycleHistogram, Executor, TelemetryQueue};
use crate::scenario::JOINTS;
use crate::wiring::{ContactKind, ForceSensing, World};

/// How long the plant spins on `receive()` for the awaited torque before it sleeps
/// between polls, at most (and at most a fifth of the period).
pub const SPIN_LIMIT: Duration = Duration::from_micros(150);

/// How long the plant sleeps between polls for a torque later than [`SPIN_LIMIT`]: the
/// end-to-end latency's resolution for those.
pub const POLL_STEP: Duration = Duration::from_micros(50);

/// Arguments of `teleop plant`.
#[derive(Debug, Clone, clap::Args)]
pub struct PlantArgs {
    #[command(flatten)]
    pub common: ProcessArgs,
    /// Tissue at the instrument tip.
    #[arg(long, value_enum, default_value_t = ContactKind::None)]
    pub contact: ContactKind,
    /// When to start polling for the torque, as a fraction of the period after the tick:
    /// just before the controller's cycle (its `--offset`, 0.25 by default).
    #[arg(long, value_name = "FRACTION", default_value_t = 0.2)]
    pub poll_from: f64,
}

/// Header of `plant.csv`: tick, state at `t_k`, torque applied on `[t_k, t_{k+1}]`,
/// lumped disturbance at `t_k`, whether that torque answered state `k`, the controller
/// tick whose command it was (`tau_seq`, the `TorqueCommand`'s seq; empty before the
/// first command), the contact force `F_e` at `t_k` and the force sensor's reading
/// (task frame, N).
/// `tau` is the torque at the joints: the command, or the brake's torque; `brake` = 1
/// from the tick a fault engaged the brake (not the power-on hold before the first
/// command, during which `tau` is the brake's too).
pub const CSV_HEADER: &str = "k,q_s_1,q_s_2,qd_s_1,qd_s_2,tau_1,tau_2,d_1,d_2,on_time,\
                              tau_seq,f_e_x,f_e_y,f_meas_x,f_meas_y,brake";

#[derive(Clone, Copy, Debug)]
struct Row {
    k: u64,
    state: JointState<JOINTS>,
    tau: Vector<JOINTS>,
    d: Vector<JOINTS>,
    on_time: bool,
    tau_seq: Option<u64>,
    f_e: Vector<JOINTS>,
    f_meas: Vector<JOINTS>,
    brake: bool,
}

fn write_row(out: &mut AtomicFile, line: &mut String, r: &Row) -> std::io::Result<()> {
    line.clear();
    let _ = write!(line, "{}", r.k);
    csv_fields(line, r.state.q.as_slice());
    csv_fields(line, r.state.qd.as_slice());
    csv_fields(line, r.tau.as_slice());
    csv_fields(line, r.d.as_slice());
    let _ = write!(line, ",{}", u8::from(r.on_time));
    match r.tau_seq {
        Some(seq) => {
            let _ = write!(line, ",{seq}");
        }
        None => line.push(','),
    }
    csv_fields(line, r.f_e.as_slice());
    csv_fields(line, r.f_meas.as_slice());
    let _ = write!(line, ",{}", u8::from(r.brake));
    out.write_line(line)
}

/// The torques received so far, and the one being waited for.
struct Inbox {
    guard: TorqueCommandGuard<JOINTS>,
    rejected: RejectCounters,
    /// A fresh, accepted command (or brake request) arrived since the last tick.
    fresh: Option<CommandArrival>,
    brake_requests: u64,
    torques: Freshness,
    newest: Option<TorqueCommand<JOINTS>>,
    /// The state (seq, send time) whose torque is awaited.
    awaited: Option<(u64, i64)>,
    end_to_end: CycleHistogram,
}

impl Inbox {
    /// Takes every pending torque, keeps the newest and times the awaited one; `true` if
    /// the awaited one came.
    fn receive(&mut self, rx: &Subscriber<TorqueCommand<JOINTS>>) -> Result<bool, Failure> {
        let mut answered = false;
        while let Some(t) = rx.receive().map_err(Failure::Bridge)? {
            self.torques.saw(t.answers_seq);
            // A corrupted command (NaN, beyond the limit, out of order) is counted and
            // dropped: the previous torque stays held, and the brake's stale-command
            // watchdog keeps counting.
            if let Err(r) = self.guard.check(t.seq, t.t_send_ns, now_ns(), &t.tau()) {
                self.rejected.record(r.reason);
                continue;
            }
            if t.requests_brake() {
                self.brake_requests += 1;
                self.fresh = Some(CommandArrival::BrakeRequest);
            } else if self.fresh.is_none() {
                self.fresh = Some(CommandArrival::Torque);
            }
            if let Some((seq, sent_ns)) = self.awaited
                && t.answers_seq == seq
            {
                self.end_to_end.record(now_ns() - sent_ns);
                self.awaited = None;
                answered = true;
            }
            if self.newest.is_none_or(|n| t.answers_seq > n.answers_seq) {
                self.newest = Some(t);
            }
        }
        Ok(answered)
    }
}

/// What the plant publishes and receives.
type PlantPorts = Ports<SlaveState<JOINTS>, TorqueCommand<JOINTS>>;

/// `teleop plant`.
pub fn main(args: &PlantArgs) -> ExitCode {
    super::start(Role::Plant, &args.common, |setup| run(args, setup))
}

fn run(args: &PlantArgs, setup: Setup) -> ExitCode {
    if !(0.0..0.9).contains(&args.poll_from) {
        setup.say(format!(
            "--poll-from {}: allowed is 0 <= fraction < 0.9",
            args.poll_from
        ));
        return ExitCode::from(2);
    }
    let sc = &setup.scenario;
    let contact = match args.contact.model() {
        Ok(c) => c,
        Err(e) => {
            setup.say(format!("--contact: {e}"));
            return ExitCode::from(2);
        }
    };
    let world = World::new(sc, contact);
    let mut sensing = match ForceSensing::new(sc.run.period_ns, args.contact) {
        Ok(s) => s,
        Err(e) => {
            setup.say(format!("force sensor: {e}"));
            return ExitCode::from(2);
        }
    };
    let mut plant = match Plant::new(sc.arm_true, world, sc.initial, sc.run.rk4_substeps) {
        Ok(p) => p,
        Err(e) => {
            setup.say(format!("plant: {e}"));
            return ExitCode::from(2);
        }
    };
    let nominal = sc.arm_nominal;
    let end_to_end = match CycleHistogram::new(10_000_000_000) {
        Ok(h) => h,
        Err(e) => {
            setup.say(e);
            return ExitCode::from(2);
        }
    };
    // Every port connected before tick 0, so the first cycles allocate nothing.
    let ports = match PlantPorts::connected(&setup) {
        Ok(p) => p,
        Err(code) => return code,
    };
    let (mut csv, mut write_errors) = match setup.open_csv(CSV_HEADER) {
        Ok(opened) => opened,
        Err(code) => return code,
    };

    let period_ns = setup.period_ns;
    let dt_s = crate::ticks::period_s(period_ns);
    let t0_ns = setup.t0_ns;
    let ticks = setup.ticks;
    let window_ns = period_ns * 9 / 10;
    let poll_from_ns = (args.poll_from * period_ns as f64).round() as i64;
    // At most a fifth of the period, so that at 4 kHz the spin (50 µs) leaves the CPU to
    // the lower-priority master sharing it.
    let spin_ns = (SPIN_LIMIT.as_nanos() as i64).min(period_ns / 5);
    let poll_ns = POLL_STEP.as_nanos() as i64;
    let faults = setup.faults;
    let brake_config = BrakeConfig::viscous(
        sc.safety.brake_after_periods,
        sc.safety.brake_damping_nm_s_per_rad,
    );
    let mut brake = match Brake::new(brake_config) {
        Ok(b) => b,
        Err(e) => {
            setup.say(format!("brake: {e}"));
            return ExitCode::from(2);
        }
    };
    let guard = match TorqueCommandGuard::new(sc.limits, sc.safety.future_tolerance_ns) {
        Ok(g) => g,
        Err(e) => {
            setup.say(format!("torque guard: {e}"));
            return ExitCode::from(2);
        }
    };
    let mut brake_info = BrakeRecord {
        brake_after_periods: sc.safety.brake_after_periods,
        ..BrakeRecord::default()
    };
    // The plant's own account of its brake, on the wire and as its failure.
    let mut brake_status: Option<(BrakeStatus, u64)> = None;
    let mut braked: Option<Failure> = None;
    let mut silent = 0u64;
    let mut longest_silence = 0u64;
    let mut injected = InjectedRecord::new(SlaveState::<JOINTS>::STREAM);
    let mut last_command_tick: Option<u64> = None;
    let state_stall = sc.faults.as_ref().and_then(|f| f.plant_state_stall);
    let mut inbox = Inbox {
        guard,
        rejected: RejectCounters::new(),
        fresh: None,
        brake_requests: 0,
        torques: Freshness::new("torque_cmd", "controller", setup.stale_periods),
        newest: None,
        awaited: None,
        end_to_end,
    };
    let mut integrated = 0u64; // the tick the plant's state belongs to
    let mut late_torques = 0u64;
    let mut after_window = 0u64;
    let mut failure: Option<Failure> = None;
    let mut failed_at: Option<u64> = None;
    let mut queue: Box<TelemetryQueue<Row, 8192>> = Box::default();
    let zero = Vector::<JOINTS>::zeros();
    // F_e and its measurement at the plant's current state.
    let mut force = sensing.sense(plant.disturbance(), plant.state());

    let executor = match Executor::new(setup.executor_config(t0_ns, ticks + 1)) {
        Ok(e) => e,
        Err(e) => {
            setup.say(e);
            return ExitCode::from(2);
        }
    };
    let mut ports = ports;
    let result = executor.run_with_telemetry(
        &mut queue,
        |row: Row| csv.write(|out, line| write_row(out, line, &row)),
        |cycle, tx| {
            let k = cycle.slot;
            let p = ports.get();
            let step = (|| -> Result<(), Failure> {
                if faults.exits(k) {
                    return Err(Failure::Injected { tick: k });
                }
                if inbox.receive(&p.rx)? {
                    after_window += 1;
                }
                // A state whose torque never came is no longer awaited.
                inbox.awaited = None;
                let arrival = inbox.fresh.take().unwrap_or(CommandArrival::Nothing);
                if arrival != CommandArrival::Nothing {
                    last_command_tick = Some(k);
                    silent = 0;
                } else if last_command_tick.is_some() {
                    // Periods without a fresh command, counted from the first one.
                    silent += 1;
                    longest_silence = longest_silence.max(silent);
                }
                match brake.on_tick(k, arrival) {
                    Some(BrakeEvent::Engaged { tick, cause }) if cause != BrakeCause::PowerOn => {
                        brake_info.engagements += 1;
                        if brake_info.engaged_at_tick.is_none() {
                            let status = match cause {
                                BrakeCause::Requested => BrakeStatus::REQUESTED,
                                _ => BrakeStatus::STALE_COMMAND,
                            };
                            brake_info.engaged_at_tick = Some(tick);
                            brake_info.last_command_tick = last_command_tick;
                            brake_status = Some((status, tick));
                            braked = Some(Failure::Braked {
                                tick,
                                cause: status.name(),
                                last_command_tick,
                                period_ns,
                            });
                        }
                    }
                    _ => {}
                }
                while integrated < k.min(ticks) {
                    let s = integrated;
                    let (commanded, on_time, tau_seq) = match inbox.newest {
                        Some(t) => (t.tau(), t.answers_seq == s, Some(t.seq)),
                        None => (zero, false, None),
                    };
                    if !on_time {
                        late_torques += 1;
                    }
                    let before = *plant.state();
                    // Engaged, the drive's torque is off and the brake's acts, evaluated
                    // at the start of the tick (docs/reliability.md).
                    let braked = brake.is_engaged();
                    // After the power-on release: the brake a fault engaged.
                    let fault_braked = braked && brake_info.engaged_at_tick.is_some();
                    if fault_braked {
                        brake_info.braked_ticks += 1;
                    }
                    let tau = if braked {
                        brake.joint_torque(&commanded, &before.qd)
                    } else {
                        commanded
                    };
                    let qdd = plant
                        .advance(crate::ticks::tick_s(s, period_ns), &tau, dt_s)
                        .map_err(Failure::Plant)?;
                    let d = lumped_disturbance(&nominal, &before, &qdd, &tau);
                    let _ = tx.push(Row {
                        k: s,
                        state: before,
                        tau,
                        d,
                        on_time,
                        tau_seq,
                        f_e: force.0,
                        f_meas: force.1,
                        brake: fault_braked,
                    });
                    force = sensing.sense(plant.disturbance(), plant.state());
                    integrated += 1;
                }
                if k >= ticks {
                    return Ok(());
                }
                // The controller is gone: hold the arm, apply nothing, stop.
                inbox.torques.check(k)?;
                if faults.stalls(k) || state_stall.is_some_and(|w| w.contains(k as i64 * period_ns))
                {
                    return Ok(());
                }
                let mut state = SlaveState::from_state(plant.state(), &force.1);
                if let Some(bad) = faults.corrupts(k) {
                    state.q[0] = bad;
                    injected.count(bad);
                }
                if let Some((cause, at)) = brake_status {
                    state.set_brake(cause, at);
                }
                let sent_ns = now_ns();
                state.set_stamp(k, sent_ns);
                p.tx.send_as_is(state).map_err(Failure::Bridge)?;
                inbox.awaited = Some((k, sent_ns));
                let tick_ns = t0_ns + k as i64 * period_ns;
                // The controller cannot answer before its own cycle (a quarter period
                // after the tick by default): sleep until shortly before, then poll.
                crate::executor::clock::sleep_until_ns(tick_ns + poll_from_ns);
                let window_end = tick_ns + window_ns;
                let spin_end = (now_ns() + spin_ns).min(window_end);
                // A bounded spin (no system call), then sleeps for a late answer.
                loop {
                    if inbox.receive(&p.rx)? {
                        break;
                    }
                    let now = now_ns();
                    if now >= window_end {
                        break;
                    }
                    if now < spin_end {
                        core::hint::spin_loop();
                    } else if now + poll_ns < window_end {
                        std::thread::sleep(POLL_STEP);
                    } else {
                        // A sleep now would end past the window (and with this host's
                        // wake-up latency past the next deadline): the torque is late.
                        break;
                    }
                }
                Ok(())
            })();
            continue_or_stop(step, k, &mut failure, &mut failed_at)
        },
    );
    let report = match setup.executor_report(result) {
        Ok(r) => r,
        Err(code) => return code,
    };
    let torque_stats = ports.get().rx.stats();
    let states_sent = ports.get().tx.sent();
    drop(ports);
    // Stopped before the end (SIGTERM, a peer's failure): a drive whose process ends
    // drops its brake.
    if integrated < ticks && brake_status.is_none() {
        brake_status = Some((BrakeStatus::SHUTDOWN, integrated));
        brake_info.engaged_at_tick = Some(integrated);
        brake_info.last_command_tick = last_command_tick;
        brake_info.engagements += 1;
    }
    brake_info.cause = brake_status.map(|(c, _)| c.name().to_string());
    brake_info.requests = inbox.brake_requests;
    if let Some((cause, k)) = brake_status {
        setup.say(format!(
            "brake engaged at tick {k} ({}; last torque command at tick {}), arm held",
            cause.name(),
            last_command_tick.map_or("none".to_string(), |t| t.to_string())
        ));
    }
    // The brake is the plant's first failure: whatever ended the loop came after it.
    if let Some(b) = braked {
        if let Some(later) = failure.replace(b) {
            setup.say(format!("then: {later}"));
        }
        failed_at = brake_info.engaged_at_tick;
    }
    let rows = csv.rows();
    csv.close(&mut write_errors);
    let results = PlantResults {
        role: Role::Plant.name().into(),
        contact: Some(args.contact.as_str().into()),
        ticks_planned: ticks,
        ticks_integrated: integrated,
        late_torques,
        torques_after_window: after_window,
        brake: brake_info,
        torque_rejected: RejectRecord {
            total: inbox.rejected.total(),
            by_reason: by_reason(&inbox.rejected),
        },
        csv_rows: rows,
        end_to_end: LatencyRecord::of(&inbox.end_to_end),
        end_to_end_resolution_us: POLL_STEP.as_secs_f64() * 1e6,
        streams_in: vec![StreamIn {
            stream: "torque_cmd".into(),
            from: Role::Controller.name().into(),
            received: torque_stats.received,
            lost: torque_stats.lost,
            reordered: torque_stats.reordered,
            longest_silence_periods: longest_silence,
        }],
        streams_out: vec![StreamOut {
            stream: "slave_state".into(),
            sent: states_sent,
        }],
        injected: vec![injected],
        executor: ExecutorRecord::of(&report),
        failure: failure.as_ref().map(ToString::to_string),
        failed_at_tick: failed_at,
    };
    if let Err(e) = write_json(&setup.out_file("json"), &results) {
        write_errors.push(format!("plant.json: {e}"));
    }
    finish(&setup, failure.as_ref(), &write_errors)
}
