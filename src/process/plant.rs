//! `teleop plant`: the true arm, integrated in real time, with the torque held between
//! commands (zero-order hold).
//!
//! Cycle `k` runs at `t0 + k * period` and mirrors `teleop sim`, one period behind wall
//! time in simulated time:
//!
//! 1. take every `TorqueCommand` that came into the drive's history
//!    (`plant_sim::drive`): a fixed ring of [`COMMAND_HISTORY`] commands, allocated at
//!    set-up;
//! 2. integrate the arm from `t_{k-1}` to `t_k` (RK4 sub-steps, the scenario's
//!    disturbance inside the sub-steps) with the command **due at tick `k - 1`**: the
//!    newest one whose `seq` (the controller tick that computed it) is at most `k - 1`,
//!    as a drive would have applied it at that tick's time. If it does not answer state
//!    `k - 1` the tick counts as a **late torque**. A command
//!    `[safety] drive_damping_after_periods` or more periods old is applied with the
//!    drive's damping `-B_d q'` added, and one `brake_after_periods` old engages the
//!    brake (below).
//!    Record tick `k - 1`: the state at `t_{k-1}`, the torque applied and the lumped
//!    disturbance `d` (as `teleop sim` does). After a stall of the plant itself, the
//!    ticks it missed are integrated here one by one, each with the command due at it
//!    and the brake's watchdog on each: `plant.csv` has every tick, and its `tau_seq`
//!    names the command each one applied;
//! 3. publish `SlaveState(seq = k)` (not inside an injected sensor dropout, below);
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
//! When the command due at a tick is `[safety] brake_after_periods` or more old, the
//! controller is dead or stalled: the plant engages its brake at that tick (latched: the
//! drive's torque is off and the brake's `-B q'` acts), reports it in every later
//! `SlaveState` (`brake`, `brake_tick`) so the controller stops commanding, and the run
//! has failed (exit 1 with the brake's cause and time). A brake request engages it at
//! the tick the request is due. The plant goes on holding the arm until the
//! controller's stream is stale (`--stale-periods`), the run ends, or SIGTERM.
//!
//! The scenario's `[faults] plant_state_stall = { start_s, duration_s }` is a sensor
//! dropout: the arm is integrated as always, but the states of the ticks in the window
//! are not published (`state_stall` in plant.json names the ticks). The controller sees
//! a silent plant and rides it out on its plant watchdog, or stops commanding after
//! `plant_missed_periods`.

use std::fmt::Write as _;
use std::process::ExitCode;
use std::time::Duration;

use plant_sim::brake::{BrakeCause, BrakeConfig, BrakeEvent};
use plant_sim::drive::{Drive, DriveCommand, DriveTick, StaleDamping};
use plant_sim::{Plant, lumped_disturbance};
use rt_core::safety::{RejectCounters, TorqueCommandGuard};
use rt_core::{JointState, Vector};
use shm_bridge::BrakeStatus;
use shm_bridge::{Message, SlaveState, Subscriber, TorqueCommand};

use super::report::{
    BrakeRecord, DriveRecord, InjectedRecord, PlantResults, RejectRecord, StateStallRecord,
    StreamIn, StreamOut,
};
use super::{
    CsvRow, Failure, FaultPlan, Freshness, LatencyRecord, Ports, Process, ProcessArgs, Role,
    RunEnd, Setup, Telemetry, csv_fields, joint_columns,
};
use crate::atomic_file::AtomicFile;
use crate::executor::clock::now_ns;
use crate::executor::{CycleHistogram, ExecutorConfig, ExecutorReport};
use crate::scenario::{ArmDynamics, JOINTS, Window};
use crate::wiring::{ContactKind, ForceSensing, TASK_DIM, World, by_reason, resize};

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

/// One integrated tick: a row of `plant.csv`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Row<const N: usize = JOINTS> {
    k: u64,
    state: JointState<N>,
    tau: Vector<N>,
    d: Vector<N>,
    on_time: bool,
    tau_seq: Option<u64>,
    f_e: Vector<TASK_DIM>,
    f_meas: Vector<TASK_DIM>,
    brake: bool,
}

impl<const N: usize> CsvRow for Row<N> {
    /// [`CSV_HEADER`], with every joint group of `N` columns.
    fn header() -> String {
        let groups: Vec<String> = ["q_s", "qd_s", "tau", "d"]
            .iter()
            .map(|g| joint_columns(g, N))
            .collect();
        format!(
            "k,{},on_time,tau_seq,f_e_x,f_e_y,f_meas_x,f_meas_y,brake",
            groups.join(",")
        )
    }

    fn write(&self, out: &mut AtomicFile, line: &mut String) -> std::io::Result<()> {
        line.clear();
        let _ = write!(line, "{}", self.k);
        csv_fields(line, self.state.q.as_slice());
        csv_fields(line, self.state.qd.as_slice());
        csv_fields(line, self.tau.as_slice());
        csv_fields(line, self.d.as_slice());
        let _ = write!(line, ",{}", u8::from(self.on_time));
        match self.tau_seq {
            Some(seq) => {
                let _ = write!(line, ",{seq}");
            }
            None => line.push(','),
        }
        csv_fields(line, self.f_e.as_slice());
        csv_fields(line, self.f_meas.as_slice());
        let _ = write!(line, ",{}", u8::from(self.brake));
        out.write_line(line)
    }
}

/// How many received torque commands the drive keeps until their tick: twice the
/// subscriber's queue (`shm_bridge::SERVICE_SETTINGS`, 2048 samples), more than any
/// catch-up can bring. A plant that stalled finds at most a queue's worth of commands
/// (the oldest of a longer stall are lost in transport, and the run fails naming the
/// loss), plus the one or two of the current tick. So every command a stalled plant
/// receives is kept until the tick it was computed for: up to 2048 periods (512 ms at
/// 4 kHz, 2 s at 1 kHz), beyond the largest brake threshold the `non-rt` profile sets
/// (300 ms at most, 1200 periods at 4 kHz) and beyond the controller's `plant_missed`
/// threshold, after which its commands are brake requests. A full ring would drop its
/// oldest pending command (`drive.history_dropped` in plant.json).
pub const COMMAND_HISTORY: usize = 2 * shm_bridge::SERVICE_SETTINGS.subscriber_max_buffer_size;

/// The torques received so far, and the one being waited for.
struct Inbox {
    guard_rejected: RejectCounters,
    /// A fresh, accepted command (or brake request) arrived since the last tick.
    fresh: bool,
    brake_requests: u64,
    torques: Freshness,
    /// The state (seq, send time) whose torque is awaited.
    awaited: Option<(u64, i64)>,
    end_to_end: CycleHistogram,
}

impl Inbox {
    /// Takes every pending torque into the drive's history and times the awaited one;
    /// `true` if the awaited one came.
    fn receive<const N: usize>(
        &mut self,
        rx: &Subscriber<TorqueCommand<N>>,
        guard: &mut TorqueCommandGuard<N>,
        drive: &mut Drive<N, COMMAND_HISTORY>,
    ) -> Result<bool, Failure> {
        let mut answered = false;
        while let Some(t) = rx.receive().map_err(Failure::Bridge)? {
            // The controller is alive while it publishes, whatever state it answers (a
            // plant whose states did not get through is answered with extrapolations).
            self.torques.saw(t.seq);
            // A corrupted command (NaN, beyond the limit, out of order) is counted and
            // dropped: the previous torque stays held, and the brake's stale-command
            // watchdog keeps counting.
            if let Err(r) = guard.check(t.seq, t.t_send_ns, now_ns(), &t.tau()) {
                self.guard_rejected.record(r.reason);
                continue;
            }
            if t.requests_brake() {
                self.brake_requests += 1;
            }
            self.fresh = true;
            if let Some((seq, sent_ns)) = self.awaited
                && t.answers_seq == seq
            {
                self.end_to_end.record(now_ns() - sent_ns);
                self.awaited = None;
                answered = true;
            }
            drive.receive(DriveCommand {
                seq: t.seq,
                answers_seq: t.answers_seq,
                tau: t.tau(),
                brake_request: t.requests_brake(),
            });
        }
        Ok(answered)
    }
}

/// What the plant publishes and receives.
type PlantPorts<const N: usize> = Ports<SlaveState<N>, TorqueCommand<N>>;

/// The plant's times on the tick grid, ns.
#[derive(Clone, Copy, Debug)]
struct Timing {
    t0_ns: i64,
    period_ns: i64,
    dt_s: f64,
    ticks: u64,
    /// How long after the tick the plant waits for the torque answering its state.
    window_ns: i64,
    /// When, after the tick, it starts polling for it (`--poll-from`).
    poll_from_ns: i64,
    /// How long it spins on `receive()` before it sleeps between polls.
    spin_ns: i64,
    poll_ns: i64,
}

/// The brake as the plant accounts for it (the brake itself is the drive's).
struct BrakeState {
    info: BrakeRecord,
    /// Its cause and tick, once a fault (or the end of the run) engaged it: on the wire in
    /// every later state.
    status: Option<(BrakeStatus, u64)>,
    /// The plant's failure: the brake a fault engaged.
    braked: Option<Failure>,
    /// The controller tick (`seq`) of the newest command the drive applied.
    last_command_seq: Option<u64>,
    /// Whether a command has arrived yet; cycles without a fresh one since the last, and
    /// the longest such run (the torque stream's longest silence).
    heard: bool,
    silent: u64,
    longest_silence: u64,
}

/// The states the scenario's `[faults] plant_state_stall` kept from being published.
#[derive(Clone, Copy, Debug, Default)]
struct Withheld {
    /// First and last tick not published, and how many.
    ticks: Option<(u64, u64)>,
    count: u64,
}

impl Withheld {
    fn count(&mut self, k: u64) {
        self.ticks = Some(self.ticks.map_or((k, k), |(first, _)| (first, k)));
        self.count += 1;
    }
}

/// The plant's work for one tick (see the module docs), with everything it touches
/// allocated and its ports connected before tick 0: [`PlantCycle::tick`] allocates
/// nothing.
pub(crate) struct PlantCycle<const N: usize = JOINTS, D = rt_core::TwoLinkArm> {
    ports: PlantPorts<N>,
    plant: Plant<D, World<N>, N>,
    sensing: ForceSensing,
    contact: ContactKind,
    nominal: D,
    timing: Timing,
    faults: FaultPlan,
    state_stall: Option<Window>,
    withheld: Withheld,
    /// The commands received, the one due at each tick, the stale-command damping and
    /// the brake (boxed: the history is a fixed ring of [`COMMAND_HISTORY`] commands).
    drive: Box<Drive<N, COMMAND_HISTORY>>,
    drive_info: DriveRecord,
    guard: TorqueCommandGuard<N>,
    brake: BrakeState,
    inbox: Inbox,
    injected: InjectedRecord,
    /// The tick the plant's state belongs to.
    integrated: u64,
    late_torques: u64,
    after_window: u64,
    /// F_e and its measurement at the plant's current state (task frame).
    force: (Vector<TASK_DIM>, Vector<TASK_DIM>),
}

impl<const N: usize, D: ArmDynamics<N>> Process<N, D> for PlantCycle<N, D> {
    type Args = PlantArgs;
    type Row = Row<N>;
    type Results = PlantResults;

    fn set_up(args: &PlantArgs, setup: &Setup<N, D>) -> Result<(Self, ExecutorConfig), ExitCode> {
        let refuse = |what: String| {
            setup.say(what);
            ExitCode::from(2)
        };
        if !(0.0..0.9).contains(&args.poll_from) {
            return Err(refuse(format!(
                "--poll-from {}: allowed is 0 <= fraction < 0.9",
                args.poll_from
            )));
        }
        let sc = &setup.scenario;
        let contact = args
            .contact
            .model()
            .map_err(|e| refuse(format!("--contact: {e}")))?;
        let world = World::new(sc, contact).map_err(|e| refuse(e.to_string()))?;
        let sensing = ForceSensing::new(sc.run.period_ns, args.contact)
            .map_err(|e| refuse(format!("force sensor: {e}")))?;
        let plant = Plant::new(sc.arm.truth, world, sc.initial, sc.run.rk4_substeps)
            .map_err(|e| refuse(format!("plant: {e}")))?;
        let end_to_end = CycleHistogram::new(10_000_000_000).map_err(|e| refuse(e.to_string()))?;
        let safety = &sc.safety;
        let damping = StaleDamping::new(
            safety.drive_damping_after_periods,
            safety.drive_damping_nm_s_per_rad,
        )
        .map_err(|e| refuse(format!("drive: {e}")))?;
        let brake_config = BrakeConfig::viscous(
            safety.brake_after_periods,
            safety.brake_damping_nm_s_per_rad,
        );
        let drive =
            Box::new(Drive::new(brake_config, damping).map_err(|e| refuse(format!("brake: {e}")))?);
        let guard = TorqueCommandGuard::new(sc.limits, safety.future_tolerance_ns)
            .map_err(|e| refuse(format!("torque guard: {e}")))?;
        // Every port connected before tick 0, so the first cycles allocate nothing.
        let ports = PlantPorts::connected(setup)?;
        let period_ns = setup.period_ns;
        let timing = Timing {
            t0_ns: setup.t0_ns,
            period_ns,
            dt_s: crate::ticks::period_s(period_ns),
            ticks: setup.ticks,
            window_ns: period_ns * 9 / 10,
            poll_from_ns: (args.poll_from * period_ns as f64).round() as i64,
            // At most a fifth of the period, so that at 4 kHz the spin (50 µs) leaves the
            // CPU to the lower-priority master sharing it.
            spin_ns: (SPIN_LIMIT.as_nanos() as i64).min(period_ns / 5),
            poll_ns: POLL_STEP.as_nanos() as i64,
        };
        let mut cycle = Self {
            ports,
            plant,
            sensing,
            contact: args.contact,
            nominal: sc.arm.nominal,
            timing,
            faults: setup.faults,
            state_stall: sc.faults.as_ref().and_then(|f| f.plant_state_stall),
            withheld: Withheld::default(),
            drive,
            drive_info: DriveRecord {
                damping_after_periods: safety.drive_damping_after_periods,
                damping_nm_s_per_rad: safety.drive_damping_nm_s_per_rad.iter().copied().collect(),
                damped_ticks: 0,
                history_capacity: COMMAND_HISTORY as u64,
                history_dropped: 0,
            },
            guard,
            brake: BrakeState {
                info: BrakeRecord {
                    brake_after_periods: safety.brake_after_periods,
                    ..BrakeRecord::default()
                },
                status: None,
                braked: None,
                last_command_seq: None,
                heard: false,
                silent: 0,
                longest_silence: 0,
            },
            inbox: Inbox {
                guard_rejected: RejectCounters::new(),
                fresh: false,
                brake_requests: 0,
                torques: Freshness::new("torque_cmd", "controller", setup.stale_periods),
                awaited: None,
                end_to_end,
            },
            injected: InjectedRecord::new(SlaveState::<N>::STREAM),
            integrated: 0,
            late_torques: 0,
            after_window: 0,
            force: (Vector::zeros(), Vector::zeros()),
        };
        cycle.force = cycle.measure_force();
        // The plant runs `ticks + 1` cycles: the last one only integrates the final tick.
        let config = setup.executor_config(setup.t0_ns, setup.ticks + 1);
        Ok((cycle, config))
    }

    /// Tick `k`: take the torques, integrate up to `t_k`, publish the state of tick `k`
    /// and wait for the torque answering it (see the module docs).
    fn tick(&mut self, k: u64, out: &mut Telemetry<'_, '_, Row<N>, N>) -> Result<(), Failure> {
        self.take_commands()?;
        while self.integrated < k.min(self.timing.ticks) {
            let row = self.integrate()?;
            out.row(row);
        }
        if k >= self.timing.ticks {
            return Ok(());
        }
        // The controller is gone: hold the arm, apply nothing, stop.
        self.inbox.torques.check(k)?;
        if self.faults.stalls(k) {
            return Ok(());
        }
        // A sensor dropout: the arm moves on, its state is not published.
        if self
            .state_stall
            .is_some_and(|w| w.contains(k as i64 * self.timing.period_ns))
        {
            self.withheld.count(k);
            return Ok(());
        }
        self.publish(k)?;
        self.await_torque(k)
    }

    fn finish(
        mut self,
        setup: &Setup<N, D>,
        report: &ExecutorReport,
        end: &mut RunEnd,
    ) -> PlantResults {
        self.brake.on_stop(self.integrated, self.timing.ticks);
        self.brake.info.requests = self.inbox.brake_requests;
        self.brake.report(setup, end);
        self.drive_info.history_dropped = self.drive.history().dropped();
        PlantResults {
            role: Role::Plant.name().into(),
            contact: Some(self.contact.as_str().into()),
            ticks_planned: setup.ticks,
            ticks_integrated: self.integrated,
            late_torques: self.late_torques,
            torques_after_window: self.after_window,
            brake: self.brake.info,
            drive: Some(self.drive_info),
            state_stall: self.withheld.ticks.map(|(first, last)| StateStallRecord {
                first_tick: first,
                last_tick: last,
                not_sent: self.withheld.count,
            }),
            torque_rejected: RejectRecord {
                total: self.inbox.guard_rejected.total(),
                by_reason: by_reason(&self.inbox.guard_rejected),
            },
            csv_rows: end.csv_rows,
            end_to_end: LatencyRecord::of(&self.inbox.end_to_end),
            end_to_end_resolution_us: POLL_STEP.as_secs_f64() * 1e6,
            record: end.record(
                report,
                (
                    vec![StreamIn::of(
                        "torque_cmd",
                        Role::Controller,
                        &self.ports.rx.stats(),
                        self.brake.longest_silence,
                    )],
                    vec![StreamOut::of("slave_state", self.ports.tx.sent())],
                ),
                vec![self.injected],
            ),
        }
    }
}

impl<const N: usize, D: ArmDynamics<N>> PlantCycle<N, D> {
    /// `F_e` at the plant's current state (moving the contact model on to it) and its
    /// measurement (zero without contact).
    fn measure_force(&mut self) -> (Vector<TASK_DIM>, Vector<TASK_DIM>) {
        self.sensing
            .sense(self.plant.disturbance(), self.plant.state())
    }

    /// Takes every torque that came since the last tick into the drive's history
    /// (counting the awaited one that came after the window).
    fn take_commands(&mut self) -> Result<(), Failure> {
        if self
            .inbox
            .receive(&self.ports.rx, &mut self.guard, &mut self.drive)?
        {
            self.after_window += 1;
        }
        // A state whose torque never came is no longer awaited.
        self.inbox.awaited = None;
        let fresh = std::mem::take(&mut self.inbox.fresh);
        self.brake.count_silence(fresh);
        Ok(())
    }

    /// Integrates the arm over tick `integrated` with the drive's torque (the command
    /// due at that tick, damped when stale, or the brake's), and returns that tick's row.
    fn integrate(&mut self) -> Result<Row<N>, Failure> {
        let s = self.integrated;
        let before = *self.plant.state();
        // The command due at tick s and the brake's watchdog on its age, evaluated at the
        // start of the tick (docs/reliability.md).
        let drive = self.drive.tick(s, &before.qd);
        self.brake.on_drive_tick(&drive, self.timing.period_ns);
        let on_time = drive.applied.is_some_and(|c| c.answers_seq == s);
        if !on_time {
            self.late_torques += 1;
        }
        // After the power-on release: the brake a fault engaged.
        let fault_braked = drive.braked && self.brake.info.engaged_at_tick.is_some();
        if fault_braked {
            self.brake.info.braked_ticks += 1;
        }
        if drive.damped {
            self.drive_info.damped_ticks += 1;
        }
        let t = self.timing;
        let qdd = self
            .plant
            .advance(crate::ticks::tick_s(s, t.period_ns), &drive.tau, t.dt_s)
            .map_err(Failure::Plant)?;
        let row = Row {
            k: s,
            state: before,
            tau: drive.tau,
            d: lumped_disturbance(&self.nominal, &before, &qdd, &drive.tau),
            on_time,
            tau_seq: drive.applied.map(|c| c.seq),
            f_e: self.force.0,
            f_meas: self.force.1,
            brake: fault_braked,
        };
        self.force = self.measure_force();
        self.integrated += 1;
        Ok(row)
    }

    /// Publishes `SlaveState(seq = k)` (corrupted by `--fault`, with the brake once
    /// engaged) and awaits the torque answering it.
    fn publish(&mut self, k: u64) -> Result<(), Failure> {
        // The wire's `force`: the task-frame measurement in its first two entries.
        let mut state = SlaveState::from_state(self.plant.state(), &resize(&self.force.1));
        if let Some(bad) = self.faults.corrupts(k) {
            state.q[0] = bad;
            self.injected.count(bad);
        }
        if let Some((cause, at)) = self.brake.status {
            state.set_brake(cause, at);
        }
        let sent_ns = now_ns();
        state.set_stamp(k, sent_ns);
        self.ports.tx.send_as_is(state).map_err(Failure::Bridge)?;
        self.inbox.awaited = Some((k, sent_ns));
        Ok(())
    }

    /// Waits for the torque answering state `k`, within the poll window.
    fn await_torque(&mut self, k: u64) -> Result<(), Failure> {
        let t = self.timing;
        let tick_ns = t.t0_ns + k as i64 * t.period_ns;
        // The controller cannot answer before its own cycle (a quarter period after the
        // tick by default): sleep until shortly before, then poll.
        crate::executor::clock::sleep_until_ns(tick_ns + t.poll_from_ns);
        let window_end = tick_ns + t.window_ns;
        let spin_end = (now_ns() + t.spin_ns).min(window_end);
        // A bounded spin (no system call), then sleeps for a late answer.
        loop {
            if self
                .inbox
                .receive(&self.ports.rx, &mut self.guard, &mut self.drive)?
            {
                return Ok(());
            }
            let now = now_ns();
            if now >= window_end {
                return Ok(());
            }
            if now < spin_end {
                core::hint::spin_loop();
            } else if now + t.poll_ns < window_end {
                std::thread::sleep(POLL_STEP);
            } else {
                // A sleep now would end past the window (and with this host's wake-up
                // latency past the next deadline): the torque is late.
                return Ok(());
            }
        }
    }
}

impl BrakeState {
    /// Counts the cycles without a fresh command, from the first one on.
    fn count_silence(&mut self, fresh: bool) {
        if fresh {
            self.heard = true;
            self.silent = 0;
        } else if self.heard {
            self.silent += 1;
            self.longest_silence = self.longest_silence.max(self.silent);
        }
    }

    /// The drive's brake at one tick: the first engagement after the power-on release is
    /// the plant's failure.
    fn on_drive_tick<const N: usize>(&mut self, drive: &DriveTick<N>, period_ns: i64) {
        if let Some(c) = drive.applied {
            self.last_command_seq = Some(c.seq);
        }
        let Some(BrakeEvent::Engaged { tick, cause }) = drive.event else {
            return;
        };
        if cause == BrakeCause::PowerOn {
            return;
        }
        self.info.engagements += 1;
        if self.info.engaged_at_tick.is_none() {
            let status = match cause {
                BrakeCause::Requested => BrakeStatus::REQUESTED,
                _ => BrakeStatus::STALE_COMMAND,
            };
            self.info.engaged_at_tick = Some(tick);
            self.info.last_command_tick = self.last_command_seq;
            self.status = Some((status, tick));
            self.braked = Some(Failure::Braked {
                tick,
                cause: status.name(),
                last_command_tick: self.last_command_seq,
                period_ns,
            });
        }
    }

    /// The loop ended with `integrated` of `ticks` ticks integrated: stopped before the
    /// end (SIGTERM, a peer's failure), a drive whose process ends drops its brake.
    fn on_stop(&mut self, integrated: u64, ticks: u64) {
        if integrated < ticks && self.status.is_none() {
            self.status = Some((BrakeStatus::SHUTDOWN, integrated));
            self.info.engaged_at_tick = Some(integrated);
            self.info.last_command_tick = self.last_command_seq;
            self.info.engagements += 1;
        }
        self.info.cause = self.status.map(|(c, _)| c.name().to_string());
    }

    /// Says when the brake engaged, and puts its failure first in `end`: whatever ended
    /// the loop came after it.
    fn report<const N: usize, D>(&self, setup: &Setup<N, D>, end: &mut RunEnd) {
        if let Some((cause, k)) = self.status {
            setup.say(format!(
                "brake engaged at tick {k} ({}; last torque command: controller tick {}), arm held",
                cause.name(),
                self.last_command_seq
                    .map_or("none".to_string(), |t| t.to_string())
            ));
        }
        if let Some(b) = self.braked.clone() {
            if let Some(later) = end.failure.replace(b) {
                setup.say(format!("then: {later}"));
            }
            end.failed_at = self.info.engaged_at_tick;
        }
    }
}
