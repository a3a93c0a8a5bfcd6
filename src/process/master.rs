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

use crate::wiring::{
    FaultLink, FeedbackLink, MasterMode, MasterMotion, Offered, TASK_DIM, feedback_link, resize,
};
use rt_core::MasterSample;
use rt_core::safety::{RejectCounters, RejectReason};
use shm_bridge::{ForceFeedback, MasterCommand, Message};

use super::report::{InjectedRecord, MasterResults, RejectRecord, StreamIn, StreamOut};
use super::{
    CsvRow, Failure, FaultPlan, Freshness, Ports, Process, ProcessArgs, Role, RunEnd, Setup,
    Telemetry, csv_fields, joint_columns,
};
use crate::atomic_file::AtomicFile;
use crate::executor::clock::now_ns;
use crate::executor::{ExecutorConfig, ExecutorReport};
use crate::scenario::{ArmDynamics, JOINTS};
use crate::wiring::by_reason;

/// Arguments of `teleop master`.
#[derive(Debug, Clone, clap::Args)]
pub struct MasterArgs {
    #[command(flatten)]
    pub common: ProcessArgs,
    /// How the master moves.
    #[arg(long, value_enum, default_value_t = MasterMode::Scripted)]
    pub mode: MasterMode,
}

/// Header of `master.csv` for the paper's arm: tick, master position, and the force
/// feedback as the master receives it, delayed by `T_s(t_k)` (the wire's `force`: the
/// task-frame force in its first two entries). An `N`-joint run has `q_m_1..q_m_N` and
/// `f_fb_1..f_fb_N`.
pub const CSV_HEADER: &str = "k,q_m_1,q_m_2,f_fb_1,f_fb_2";

/// One tick of the master: a row of `master.csv`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Row<const N: usize = JOINTS> {
    k: u64,
    q_m: [f64; N],
    f_fb: [f64; N],
}

impl<const N: usize> CsvRow for Row<N> {
    fn header() -> String {
        format!("k,{},{}", joint_columns("q_m", N), joint_columns("f_fb", N))
    }

    fn write(&self, out: &mut AtomicFile, line: &mut String) -> std::io::Result<()> {
        line.clear();
        let _ = write!(line, "{}", self.k);
        csv_fields(line, &self.q_m);
        csv_fields(line, &self.f_fb);
        out.write_line(line)
    }
}

/// The master's link: the scenario's faults ([`FaultLink`], the same as `teleop sim`'s)
/// and the record of every corrupted sample queued for sending (scenario faults and
/// `--fault`).
struct InjectedLink<const N: usize> {
    link: FaultLink<MasterCommand<N>>,
    injected: InjectedRecord,
}

impl<const N: usize> InjectedLink<N> {
    fn new(faults: Option<&crate::scenario::FaultSettings>) -> Self {
        Self {
            link: FaultLink::new(faults),
            injected: InjectedRecord::new(MasterCommand::<N>::STREAM),
        }
    }

    /// Queues the sample of tick `k` (simulated time `t_ns`, wall clock `now_ns`) and
    /// sends, through `send`, every command released by now, oldest first.
    fn offer(
        &mut self,
        k: u64,
        t_ns: i64,
        now_ns: i64,
        cmd: MasterCommand<N>,
        mut send: impl FnMut(MasterCommand<N>) -> Result<(), Failure>,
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
    fn check<const N: usize>(&mut self, f: &ForceFeedback<N>) -> bool {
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
type MasterPorts<const N: usize> = Ports<MasterCommand<N>, ForceFeedback<N>>;

/// The master's work for one tick (see the module docs), with everything it touches
/// allocated and its ports connected before tick 0: [`MasterCycle::tick`] allocates
/// nothing.
pub(crate) struct MasterCycle<const N: usize = JOINTS> {
    ports: MasterPorts<N>,
    mode: MasterMode,
    motion: MasterMotion<N>,
    /// The feedback acting on the master arm: what the last cycle read (task frame).
    feedback_held: rt_core::Vector<TASK_DIM>,
    /// The force feedback's delay line.
    link: Box<FeedbackLink<N>>,
    t0_ns: i64,
    period_ns: i64,
    faults: FaultPlan,
    feedback: Freshness,
    injected: InjectedLink<N>,
    guard: FeedbackGuard,
    /// Periods without a new feedback sample, the longest such run, and whether any came.
    silent: u64,
    longest_silence: u64,
    heard: bool,
}

impl<const N: usize, D: ArmDynamics<N>> Process<N, D> for MasterCycle<N> {
    type Args = MasterArgs;
    type Row = Row<N>;
    type Results = MasterResults;

    fn set_up(args: &MasterArgs, setup: &Setup<N, D>) -> Result<(Self, ExecutorConfig), ExitCode> {
        let sc = &setup.scenario;
        let motion = MasterMotion::new(sc, args.mode).map_err(|e| {
            setup.say(format!("master arm: {e}"));
            ExitCode::from(2)
        })?;
        let link = feedback_link(sc, setup.period_ns, setup.t0_ns).map_err(|e| {
            setup.say(format!("delay emulation: {e}"));
            ExitCode::from(2)
        })?;
        // Every port connected before tick 0, so the first cycles allocate nothing.
        let ports = MasterPorts::connected(setup)?;
        let cycle = Self {
            ports,
            mode: args.mode,
            motion,
            feedback_held: rt_core::Vector::<TASK_DIM>::zeros(),
            link,
            t0_ns: setup.t0_ns,
            period_ns: setup.period_ns,
            faults: setup.faults,
            feedback: Freshness::new("force_feedback", "controller", setup.stale_periods),
            injected: InjectedLink::new(sc.faults.as_ref()),
            guard: FeedbackGuard {
                force_max_n: sc.limits.force_max_n,
                last_seq: None,
                rejected: RejectCounters::new(),
            },
            silent: 0,
            longest_silence: 0,
            heard: false,
        };
        Ok((cycle, setup.executor_config(setup.t0_ns, setup.ticks)))
    }

    /// Tick `k`: move the master to `t_k`, send its command, take the force feedback and
    /// record it delayed (see the module docs).
    fn tick(&mut self, k: u64, out: &mut Telemetry<'_, '_, Row<N>, N>) -> Result<(), Failure> {
        // Every tick up to this one, also ticks whose cycle was skipped, with the
        // feedback of the last cycle held.
        let sample = self
            .motion
            .step_to(k, &self.feedback_held)
            .map_err(Failure::Master)?;
        if !self.faults.stalls(k) {
            self.send(k, &sample)?;
        }
        self.receive_feedback()?;
        self.feedback.check(k)?;
        let delayed = self.link.output_at(self.t0_ns + k as i64 * self.period_ns);
        self.feedback_held = resize(&delayed.force());
        out.row(Row {
            k,
            q_m: sample.q.into(),
            f_fb: delayed.force,
        });
        Ok(())
    }

    fn finish(
        self,
        setup: &Setup<N, D>,
        report: &ExecutorReport,
        end: &mut RunEnd,
    ) -> MasterResults {
        MasterResults {
            role: Role::Master.name().into(),
            mode: self.mode.as_str().into(),
            ticks_planned: setup.ticks,
            ticks_run: end.ticks_run,
            feedback_rejected: RejectRecord {
                total: self.guard.rejected.total(),
                by_reason: by_reason(&self.guard.rejected),
            },
            injected_not_sent: self.injected.link.not_sent,
            injected_corrupted: self.injected.link.corrupted,
            csv_rows: end.csv_rows,
            record: end.record(
                report,
                (
                    vec![StreamIn::of(
                        ForceFeedback::<N>::STREAM,
                        Role::Controller,
                        &self.ports.rx.stats(),
                        self.longest_silence,
                    )],
                    vec![StreamOut::of(
                        MasterCommand::<N>::STREAM,
                        self.ports.tx.sent(),
                    )],
                ),
                vec![self.injected.injected.clone()],
            ),
        }
    }
}

impl<const N: usize> MasterCycle<N> {
    /// Sends `MasterCommand(seq = k)` of `sample` through the scenario's faults (and
    /// `--fault`'s corruption).
    fn send(&mut self, k: u64, sample: &MasterSample<N>) -> Result<(), Failure> {
        let mut cmd = MasterCommand::from_sample(sample);
        if let Some(bad) = self.faults.corrupts(k) {
            cmd.q[0] = bad;
        }
        cmd.set_stamp(k, 0);
        let tx = &self.ports.tx;
        self.injected
            .offer(k, k as i64 * self.period_ns, now_ns(), cmd, |mut c| {
                let seq = c.seq;
                c.set_stamp(seq, now_ns());
                tx.send_as_is(c).map_err(Failure::Bridge)
            })
    }

    /// Takes every force-feedback sample that came into the delay emulation, keyed by the
    /// tick it represents.
    fn receive_feedback(&mut self) -> Result<(), Failure> {
        self.silent += 1;
        while let Some(mut f) = self.ports.rx.receive().map_err(Failure::Bridge)? {
            self.silent = 0;
            self.heard = true;
            self.feedback.saw(f.seq);
            if !self.guard.check(&f) {
                continue;
            }
            let seq = f.seq;
            f.set_stamp(seq, self.t0_ns + seq as i64 * self.period_ns);
            self.link.arrive(f);
        }
        if self.heard {
            self.longest_silence = self.longest_silence.max(self.silent);
        }
        Ok(())
    }
}
