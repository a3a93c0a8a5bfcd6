//! `teleop master`: the operator's side. Cycle `k` at `t0 + k * period` publishes
//! `MasterCommand(seq = k)` with the master's `q_m, q'_m, q''_m` at `t_k`, receives the
//! force feedback into the delay emulation (keyed by the tick time each sample
//! represents) and records the feedback delayed by `T_s(t_k)` in `master.csv`.
//!
//! Mode `scripted` (the paper's simulation): `q_m = q_d`, the scenario's trajectory.
//! Mode `surgeon`: a simulated master arm (`plant_sim::MasterArm`, the paper's arm, eq. 1)
//! held by the surgeon model of eq. 17 that wants to follow the scenario's trajectory,
//! with the delayed measured force (task frame, N) acting on it through `J_m^T`. Tick `k`
//! integrates the arm from `t_{k-1}` to `t_k` with the feedback read at tick `k - 1` held
//! (every tick, also after a skipped cycle), then publishes its state at `t_k`. The
//! motion and the feedback link are [`crate::wiring`]'s (`MasterMotion`, `feedback_link`),
//! the ones `teleop sim --master-mode` and the timing replay step.

use std::fmt::Write as _;
use std::process::ExitCode;

use crate::wiring::{FaultLink, MasterMode, MasterMotion, Offered, feedback_link};
use rt_core::safety::{RejectCounters, RejectReason};
use shm_bridge::{ForceFeedback, MasterCommand, Message};

use super::report::{InjectedRecord, MasterResults, RejectRecord, StreamIn, StreamOut, by_reason};
use super::{
    ExecutorRecord, Failure, Freshness, Ports, ProcessArgs, Role, Setup, continue_or_stop,
    csv_fields, finish, write_json,
};
use crate::atomic_file::AtomicFile;
use crate::executor::clock::now_ns;
use crate::executor::{Executor, TelemetryQueue};
use crate::scenario::JOINTS;

/// Arguments of `teleop master`.
#[derive(Debug, Clone, clap::Args)]
pub struct MasterArgs {
    #[command(flatten)]
    pub common: ProcessArgs,
    /// How the master moves.
    #[arg(long, value_enum, default_value_t = MasterMode::Scripted)]
    pub mode: MasterMode,
}

/// Header of `master.csv`: tick, master position, and the force feedback as the master
/// receives it, delayed by `T_s(t_k)` (joint space, N m).
pub const CSV_HEADER: &str = "k,q_m_1,q_m_2,f_fb_1,f_fb_2";

#[derive(Clone, Copy, Debug)]
struct Row {
    k: u64,
    q_m: [f64; JOINTS],
    f_fb: [f64; JOINTS],
}

fn write_row(out: &mut AtomicFile, line: &mut String, r: &Row) -> std::io::Result<()> {
    line.clear();
    let _ = write!(line, "{}", r.k);
    csv_fields(line, &r.q_m);
    csv_fields(line, &r.f_fb);
    out.write_line(line)
}

/// The master's link: the scenario's faults ([`FaultLink`], the same as `teleop sim`'s)
/// and the record of every corrupted sample queued for sending (scenario faults and
/// `--fault`).
struct InjectedLink {
    link: FaultLink<MasterCommand<JOINTS>>,
    injected: InjectedRecord,
}

impl InjectedLink {
    fn new(faults: Option<&crate::scenario::FaultSettings>) -> Self {
        Self {
            link: FaultLink::new(faults),
            injected: InjectedRecord::new(MasterCommand::<JOINTS>::STREAM),
        }
    }

    /// Queues the sample of tick `k` (simulated time `t_ns`, wall clock `now_ns`) and
    /// sends, through `send`, every command released by now, oldest first.
    fn offer(
        &mut self,
        k: u64,
        t_ns: i64,
        now_ns: i64,
        cmd: MasterCommand<JOINTS>,
        mut send: impl FnMut(MasterCommand<JOINTS>) -> Result<(), Failure>,
    ) -> Result<(), Failure> {
        if let Offered::Queued { q0 } = self.link.send(k, t_ns, now_ns, cmd) {
            if q0.is_nan() {
                self.injected.count(f64::NAN);
            } else if q0 == crate::scenario::OUT_OF_RANGE_Q_RAD {
                self.injected.count(q0);
            }
        }
        while let Some(c) = self.link.receive(now_ns) {
            send(c)?;
        }
        Ok(())
    }
}

/// The master's check of the force feedback: finite, within `[limits] force_n`, and in
/// sequence; rejections counted per reason.
struct FeedbackGuard {
    force_max_n: f64,
    last_seq: Option<u64>,
    rejected: RejectCounters,
}

impl FeedbackGuard {
    fn check(&mut self, f: &ForceFeedback<JOINTS>) -> bool {
        let reason = if f.force.iter().any(|v| !v.is_finite()) {
            Some(RejectReason::NonFinite)
        } else if f.force().norm() > self.force_max_n {
            Some(RejectReason::ForceOutOfRange)
        } else {
            match self.last_seq {
                Some(l) if f.seq == l => Some(RejectReason::DuplicateSequence),
                Some(l) if f.seq < l => Some(RejectReason::OutOfOrderSequence),
                _ => None,
            }
        };
        match reason {
            Some(r) => {
                self.rejected.record(r);
                false
            }
            None => {
                self.last_seq = Some(f.seq);
                true
            }
        }
    }
}

/// What the master publishes and receives.
type MasterPorts = Ports<MasterCommand<JOINTS>, ForceFeedback<JOINTS>>;

/// `teleop master`.
pub fn main(args: &MasterArgs) -> ExitCode {
    super::start(Role::Master, &args.common, |setup| run(args, setup))
}

fn run(args: &MasterArgs, setup: Setup) -> ExitCode {
    let sc = &setup.scenario;
    let mut motion = match MasterMotion::new(sc, args.mode) {
        Ok(m) => m,
        Err(e) => {
            setup.say(format!("master arm: {e}"));
            return ExitCode::from(2);
        }
    };
    // The feedback acting on the master arm: what the last cycle read.
    let mut feedback_held = rt_core::Vector::<JOINTS>::zeros();
    let mut link = match feedback_link(sc, setup.period_ns, setup.t0_ns) {
        Ok(l) => l,
        Err(e) => {
            setup.say(format!("delay emulation: {e}"));
            return ExitCode::from(2);
        }
    };
    // Every port connected before tick 0, so the first cycles allocate nothing.
    let ports = match MasterPorts::connected(&setup) {
        Ok(p) => p,
        Err(code) => return code,
    };
    let (mut csv, mut write_errors) = match setup.open_csv(CSV_HEADER) {
        Ok(opened) => opened,
        Err(code) => return code,
    };

    let period_ns = setup.period_ns;
    let mut silent = 0u64;
    let mut longest_silence = 0u64;
    let mut heard = false;
    let t0_ns = setup.t0_ns;
    let ticks = setup.ticks;
    let faults = setup.faults;
    let mut feedback = Freshness::new("force_feedback", "controller", setup.stale_periods);
    let mut injected = InjectedLink::new(sc.faults.as_ref());
    let mut guard = FeedbackGuard {
        force_max_n: sc.limits.force_max_n,
        last_seq: None,
        rejected: RejectCounters::new(),
    };
    let mut ticks_run = 0u64;
    let mut failure: Option<Failure> = None;
    let mut failed_at: Option<u64> = None;
    let mut queue: Box<TelemetryQueue<Row, 8192>> = Box::default();

    let executor = match Executor::new(setup.executor_config(t0_ns, ticks)) {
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
                // Every tick up to this one, also ticks whose cycle was skipped, with the
                // feedback of the last cycle held.
                let sample = motion.step_to(k, &feedback_held).map_err(Failure::Master)?;
                if !faults.stalls(k) {
                    let mut cmd = MasterCommand::from_sample(&sample);
                    if let Some(bad) = faults.corrupts(k) {
                        cmd.q[0] = bad;
                    }
                    cmd.set_stamp(k, 0);
                    let tx = &p.tx;
                    injected.offer(k, k as i64 * period_ns, now_ns(), cmd, |mut c| {
                        let seq = c.seq;
                        c.set_stamp(seq, now_ns());
                        tx.send_as_is(c).map_err(Failure::Bridge)
                    })?;
                }
                silent += 1;
                while let Some(mut f) = p.rx.receive().map_err(Failure::Bridge)? {
                    silent = 0;
                    heard = true;
                    feedback.saw(f.seq);
                    if !guard.check(&f) {
                        continue;
                    }
                    let seq = f.seq;
                    f.set_stamp(seq, t0_ns + seq as i64 * period_ns);
                    link.arrive(f);
                }
                if heard {
                    longest_silence = longest_silence.max(silent);
                }
                feedback.check(k)?;
                let delayed = link.output_at(t0_ns + k as i64 * period_ns);
                feedback_held = delayed.force();
                let _ = tx.push(Row {
                    k,
                    q_m: sample.q.into(),
                    f_fb: delayed.force,
                });
                Ok(())
            })();
            ticks_run = k + 1;
            continue_or_stop(step, k, &mut failure, &mut failed_at)
        },
    );
    let report = match setup.executor_report(result) {
        Ok(r) => r,
        Err(code) => return code,
    };
    let feedback_stats = ports.get().rx.stats();
    let commands_sent = ports.get().tx.sent();
    drop(ports);
    let rows = csv.rows();
    csv.close(&mut write_errors);
    let results = MasterResults {
        role: Role::Master.name().into(),
        mode: args.mode.as_str().into(),
        ticks_planned: ticks,
        ticks_run,
        feedback_rejected: RejectRecord {
            total: guard.rejected.total(),
            by_reason: by_reason(&guard.rejected),
        },
        streams_in: vec![StreamIn {
            stream: ForceFeedback::<JOINTS>::STREAM.into(),
            from: Role::Controller.name().into(),
            received: feedback_stats.received,
            lost: feedback_stats.lost,
            reordered: feedback_stats.reordered,
            longest_silence_periods: longest_silence,
        }],
        streams_out: vec![StreamOut {
            stream: MasterCommand::<JOINTS>::STREAM.into(),
            sent: commands_sent,
        }],
        injected: vec![injected.injected.clone()],
        injected_not_sent: injected.link.not_sent,
        injected_corrupted: injected.link.corrupted,
        csv_rows: rows,
        executor: ExecutorRecord::of(&report),
        failure: failure.as_ref().map(ToString::to_string),
        failed_at_tick: failed_at,
    };
    if let Err(e) = write_json(&setup.out_file("json"), &results) {
        write_errors.push(format!("master.json: {e}"));
    }
    finish(&setup, failure.as_ref(), &write_errors)
}
