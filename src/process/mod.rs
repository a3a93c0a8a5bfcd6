//! The three processes of a deployed run (`teleop master`, `teleop controller`,
//! `teleop plant`) and what they share: their command line ([`ProcessArgs`]), start-up
//! (scenario, shared-memory instance, tick grid), staleness detection and result files.
//!
//! Every process follows one lifecycle (see `docs/architecture.md`), the same code for all
//! three (`lifecycle.rs`: the `Process` trait, driven by `lifecycle::run`):
//!
//! 1. `start`: parse its arguments and load the scenario (the same file or name in all
//!    three) into a `Setup`;
//! 2. **set up** (`Process::set_up`): open its iceoryx2 node and services under
//!    `--instance`, connect them, and allocate everything its cycle uses;
//! 3. **tick** (`Process::tick`): its periodic cycle in the real-time executor on the
//!    shared tick grid, tick `k` at `--t0-ns + k * period` (the controller a quarter
//!    period later); allocation-free, no locks. Its rows go through a telemetry queue to
//!    `ROLE.csv`;
//! 4. stop after the scenario's duration, on SIGTERM/SIGINT (exit 0), or when a peer's
//!    samples go stale or the transport fails (exit 1, with a message naming the cause);
//! 5. **finish** (`Process::finish`): its typed results ([`report`]), written as
//!    `ROLE.json` (counters, latency percentiles and histograms) into `--out-dir`, and the
//!    exit code. The CSV is written as `ROLE.csv.tmp` while the run goes, flushed from
//!    the non-real-time side at least every [`crate::atomic_file::FLUSH_INTERVAL`], and
//!    renamed when complete: a killed process leaves its rows up to the last flush in the
//!    `.tmp`, which `teleop run` joins too.
//!
//! Each process file holds its cycle (`MasterCycle`, [`controller::ControllerCycle`],
//! `PlantCycle`) and its part of the lifecycle; [`Launch`] is the one place that picks
//! the cycle for the command and the scenario's arm; `setup.rs` holds the start-up, the
//! ports, the CSV and the exit code; `lifecycle.rs` the driver; `report.rs` the results.
//!
//! `teleop run` starts the three and gathers their files; the subcommands are hidden
//! from the top-level help but each has its own `--help`.

pub mod controller;
mod delay_meter;
mod lifecycle;
pub mod master;
mod master_seq;
pub mod plant;
pub mod report;
mod setup;

use std::fmt;
use std::path::PathBuf;
use std::process::ExitCode;
use std::str::FromStr;

use shm_bridge::BridgeError;

pub(crate) use lifecycle::{CsvRow, Process, RunEnd, Telemetry};
pub(crate) use setup::{Ports, Setup, check_rate, finish};

use crate::scenario::{ArmDynamics, JOINTS, Overrides, SafetyArgs, ScenarioArgs};

/// The arguments every process takes. `teleop run` passes the same values to all three.
#[derive(Debug, Clone, clap::Args)]
#[command(
    mut_arg("scenario", |a| a.help(
        "Built-in scenario name or scenario TOML file (the same in all three processes)"
    )),
    mut_arg("rate_hz", |a| a.help(
        "Rate, Hz [default: the scenario's run.rate_hz]; must be a whole number of Hz"
    )),
    mut_arg("delay", |a| a.help(
        "One-way delay override: `const:SECONDS` or `paper-piecewise`"
    )),
    mut_arg("safety_profile", |a| a.help(
        "Safety profile whose thresholds the scenario's `[safety]` defaults to \
         [default: the scenario's `[safety] profile`, else auto]"
    )),
)]
pub struct ProcessArgs {
    /// The run's shared-memory namespace (iceoryx2 services and files); A-Z a-z 0-9 '-'.
    #[arg(long, value_name = "NAME")]
    pub instance: String,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// CLOCK_MONOTONIC time of tick 0, ns: tick k is at t0 + k * period.
    #[arg(long, value_name = "NS", allow_hyphen_values = true)]
    pub t0_ns: i64,
    /// Directory for ROLE.json and ROLE.csv.
    #[arg(long, value_name = "DIR")]
    pub out_dir: PathBuf,
    /// SCHED_FIFO priority of the cycle thread, 1..=99; 0 runs it as a normal thread
    /// [default: plant 70, controller 80, master 60].
    #[arg(long, value_name = "P")]
    pub priority: Option<u8>,
    #[command(flatten)]
    pub safety: SafetyArgs,
    /// Test hook: `exit@SECONDS` (exit 1 at that tick), `stall@SECONDS` (stop
    /// publishing), `nan@SECONDS` / `range@SECONDS` (a NaN / out-of-range value in the
    /// process's output stream for [`CORRUPT_TICKS`] ticks from then).
    #[arg(long, value_name = "exit@S|stall@S|nan@S|range@S", hide = true)]
    pub fault: Option<Fault>,
}

impl ProcessArgs {
    /// The scenario overrides these arguments ask for.
    pub fn overrides(&self) -> Overrides {
        self.scenario.overrides(self.safety.overrides())
    }
}

/// The three processes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// `teleop master`.
    Master,
    /// `teleop controller`.
    Controller,
    /// `teleop plant`.
    Plant,
}

impl Role {
    /// `"master"`, `"controller"` or `"plant"`: the subcommand, node and file name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Master => "master",
            Self::Controller => "controller",
            Self::Plant => "plant",
        }
    }

    /// The SCHED_FIFO priority used when `--priority` is not given: the controller above
    /// the plant above the master, all below the kernel's threaded IRQs (50) + margin.
    fn default_priority(self) -> u8 {
        match self {
            Self::Master => 60,
            Self::Controller => 80,
            Self::Plant => 70,
        }
    }
}

/// `teleop master`, `teleop controller` or `teleop plant`, with its arguments: the one
/// dispatch of a process on its scenario's joint count and arm.
#[derive(Clone, Copy, Debug)]
pub enum Launch<'a> {
    /// `teleop master`: its `MasterCycle`.
    Master(&'a master::MasterArgs),
    /// `teleop controller`: [`controller::ControllerCycle`].
    Controller(&'a controller::ControllerArgs),
    /// `teleop plant`: its `PlantCycle`.
    Plant(&'a plant::PlantArgs),
}

impl<'a> Launch<'a> {
    /// The process this starts.
    pub fn role(self) -> Role {
        match self {
            Self::Master(_) => Role::Master,
            Self::Controller(_) => Role::Controller,
            Self::Plant(_) => Role::Plant,
        }
    }

    /// The arguments all three take.
    pub fn common(self) -> &'a ProcessArgs {
        match self {
            Self::Master(args) => &args.common,
            Self::Controller(args) => &args.common,
            Self::Plant(args) => &args.common,
        }
    }

    /// Runs the process's cycle in its lifecycle on the scenario's arm (a closure cannot
    /// be generic: this is where `N` and `D` meet the process).
    fn run<const N: usize, D: ArmDynamics<N>>(self, setup: Setup<N, D>) -> ExitCode {
        match self {
            Self::Master(args) => lifecycle::run::<N, D, master::MasterCycle<N>>(args, setup),
            Self::Controller(args) => {
                lifecycle::run::<N, D, controller::ControllerCycle<N, D>>(args, setup)
            }
            Self::Plant(args) => lifecycle::run::<N, D, plant::PlantCycle<N, D>>(args, setup),
        }
    }
}

/// Runs the process `launch` names until its run ends. The exit code is 0 for a run that
/// completed or was stopped by a signal, 1 for a failed one, and 2 for unusable
/// arguments.
pub fn main(launch: Launch<'_>) -> ExitCode {
    setup::start(launch)
}

/// Ticks a `nan@S` or `range@S` fault corrupts, from the first one at `S`.
pub const CORRUPT_TICKS: u64 = 2;

/// The value a `range@S` fault writes into the first joint of the stream (rad, rad/s or
/// N m: far outside any limit), as `teleop sim`'s `out_of_range_master_ticks` does.
pub const OUT_OF_RANGE_VALUE: f64 = crate::scenario::OUT_OF_RANGE_Q_RAD;

/// A fault injected for tests of the supervision and the guards (`--fault`, hidden).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// Exit with status 1 at this simulated time, s.
    ExitAt(f64),
    /// Stop publishing (but keep running) from this simulated time, s.
    StallAt(f64),
    /// Publish [`CORRUPT_TICKS`] samples with a NaN in joint 1 from this time, s.
    NanAt(f64),
    /// Publish [`CORRUPT_TICKS`] samples with [`OUT_OF_RANGE_VALUE`] in joint 1, s.
    OutOfRangeAt(f64),
}

impl FromStr for Fault {
    type Err = String;

    /// ```
    /// use teleop::process::Fault;
    /// assert_eq!("exit@0.5".parse(), Ok(Fault::ExitAt(0.5)));
    /// assert_eq!("stall@1".parse(), Ok(Fault::StallAt(1.0)));
    /// assert!("crash".parse::<Fault>().is_err());
    /// ```
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad =
            || format!("`{s}`: expected exit@SECONDS, stall@SECONDS, nan@SECONDS or range@SECONDS");
        let (kind, at) = s.split_once('@').ok_or_else(bad)?;
        let at: f64 = at.parse().map_err(|_| bad())?;
        if !(at.is_finite() && at >= 0.0) {
            return Err(bad());
        }
        match kind {
            "exit" => Ok(Self::ExitAt(at)),
            "stall" => Ok(Self::StallAt(at)),
            "nan" => Ok(Self::NanAt(at)),
            "range" => Ok(Self::OutOfRangeAt(at)),
            _ => Err(bad()),
        }
    }
}

impl Fault {
    /// The first tick the fault applies to, at `period_ns`.
    fn tick(self, period_ns: i64) -> u64 {
        let at = match self {
            Self::ExitAt(at) | Self::StallAt(at) | Self::NanAt(at) | Self::OutOfRangeAt(at) => at,
        };
        (at * 1e9 / period_ns as f64).round() as u64
    }
}

/// What the cycle of a process does about an injected fault at tick `k`.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct FaultPlan {
    exit_at: Option<u64>,
    stall_at: Option<u64>,
    /// First corrupted tick and the value written.
    corrupt: Option<(u64, f64)>,
}

impl FaultPlan {
    fn new(fault: Option<Fault>, period_ns: i64) -> Self {
        let Some(f) = fault else {
            return Self::default();
        };
        let k = f.tick(period_ns);
        match f {
            Fault::ExitAt(_) => Self {
                exit_at: Some(k),
                ..Self::default()
            },
            Fault::StallAt(_) => Self {
                stall_at: Some(k),
                ..Self::default()
            },
            Fault::NanAt(_) => Self {
                corrupt: Some((k, f64::NAN)),
                ..Self::default()
            },
            Fault::OutOfRangeAt(_) => Self {
                corrupt: Some((k, OUT_OF_RANGE_VALUE)),
                ..Self::default()
            },
        }
    }

    /// Whether the process must fail at tick `k`.
    pub(crate) fn exits(&self, k: u64) -> bool {
        self.exit_at.is_some_and(|at| k >= at)
    }

    /// Whether the process must stop publishing at tick `k`.
    pub(crate) fn stalls(&self, k: u64) -> bool {
        self.stall_at.is_some_and(|at| k >= at)
    }

    /// The value to write into joint 1 of the sample published at tick `k`, if any.
    pub(crate) fn corrupts(&self, k: u64) -> Option<f64> {
        self.corrupt
            .filter(|(at, _)| (*at..at + CORRUPT_TICKS).contains(&k))
            .map(|(_, v)| v)
    }
}

/// Why a process stopped with exit status 1. Built on the cycle thread without
/// allocating (except [`Failure::Bridge`], whose error already carries its text).
#[derive(Clone, Debug, PartialEq)]
pub enum Failure {
    /// A peer's stream brought nothing new for too long.
    Stale {
        /// The stream, e.g. `"slave_state"`.
        stream: &'static str,
        /// Who publishes it.
        peer: &'static str,
        /// The newest sequence number received, if any.
        newest_seq: Option<u64>,
        /// The tick at which staleness was declared.
        tick: u64,
        /// The limit, periods.
        limit: u64,
    },
    /// A send or receive failed.
    Bridge(BridgeError),
    /// The simulated arm diverged.
    Plant(plant_sim::PlantError),
    /// The simulated master arm diverged (mode `surgeon`).
    Master(plant_sim::PlantError),
    /// The controller's safety pipeline lost the plant state and stopped commanding.
    PlantLost {
        /// The tick.
        tick: u64,
        /// `safety.plant_missed_periods`.
        limit: u32,
    },
    /// `--fault exit@S`.
    Injected {
        /// The tick.
        tick: u64,
    },
    /// The executor's overrun escalation: too many deadlines missed; the safe stop was
    /// requested and published.
    DeadlineOverruns {
        /// The grid slot of the overrun that escalated.
        tick: u64,
        /// Deadlines missed since the start.
        missed: u64,
    },
    /// The plant reported its brake engaged (seen by the controller).
    PlantBraked {
        /// The controller's tick at which it saw the report.
        tick: u64,
        /// The plant's tick at which the brake engaged.
        plant_tick: u64,
        /// The brake's cause as the plant reported it (`shm_bridge::BrakeStatus::name`).
        cause: &'static str,
    },
    /// The plant's own brake engaged (the plant's account).
    Braked {
        /// The plant tick at which it engaged.
        tick: u64,
        /// `stale_command`, `requested` or `shutdown`.
        cause: &'static str,
        /// The tick of the last fresh torque command before it, if any.
        last_command_tick: Option<u64>,
        /// The period, ns (for the times in the message).
        period_ns: i64,
    },
    /// The process was not ready before tick 0.
    LateStart {
        /// How late, ns.
        late_ns: i64,
    },
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Stale {
                stream,
                peer,
                newest_seq,
                tick,
                limit,
            } => {
                write!(f, "{stream} stale at tick {tick}: ")?;
                match newest_seq {
                    Some(seq) => write!(f, "newest sample is seq {seq}")?,
                    None => write!(f, "no sample received at all")?,
                }
                write!(
                    f,
                    ", more than {limit} periods old; the {peer} process is dead or stalled"
                )
            }
            Self::Bridge(e) => write!(f, "shared-memory transport: {e}"),
            Self::Plant(e) => write!(f, "plant: {e}"),
            Self::Master(e) => write!(f, "master arm: {e}"),
            Self::Injected { tick } => write!(f, "injected fault (--fault exit) at tick {tick}"),
            Self::PlantLost { tick, limit } => write!(
                f,
                "safety pipeline: no fresh plant state for {limit} periods at tick {tick} \
                 (safety.plant_missed_periods); stopped commanding, the plant brakes; the \
                 plant process is late or stalled"
            ),
            Self::DeadlineOverruns { tick, missed } => write!(
                f,
                "deadline overruns escalated at tick {tick} ({missed} deadlines missed): \
                 safe stop requested"
            ),
            Self::PlantBraked {
                tick,
                plant_tick,
                cause,
            } => write!(
                f,
                "the plant reported its brake engaged at its tick {plant_tick} ({cause}); seen at \
                 tick {tick}: stopped commanding, observer frozen"
            ),
            Self::Braked {
                tick,
                cause,
                last_command_tick,
                period_ns,
            } => {
                let t_s = *tick as f64 * *period_ns as f64 * 1e-9;
                write!(f, "plant brake at t = {t_s:.3} s (tick {tick}): ")?;
                match (*cause, last_command_tick) {
                    ("stale_command", Some(last)) => write!(
                        f,
                        "no torque command for {:.1} ms (last at tick {last}; \
                         safety.brake_after_periods); the controller is dead or stalled",
                        (tick - last) as f64 * *period_ns as f64 * 1e-6
                    ),
                    ("stale_command", None) => write!(f, "no torque command ever arrived"),
                    ("requested", _) => {
                        write!(f, "the controller requested it (it lost the plant state)")
                    }
                    (cause, _) => write!(f, "{cause} (the plant was stopped)"),
                }
            }
            Self::LateStart { late_ns } => write!(
                f,
                "ready {:.1} ms after tick 0; start-up took longer than teleop run's \
                 start-up margin (--startup-margin)",
                *late_ns as f64 / 1e6
            ),
        }
    }
}

/// Staleness of one input stream: the newest sequence number seen, checked against the
/// tick the consumer is at.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Freshness {
    stream: &'static str,
    peer: &'static str,
    newest: Option<u64>,
    limit: u64,
    /// The first tick whose sample the stream is expected to carry.
    expected_from: u64,
}

impl Freshness {
    pub(crate) fn new(stream: &'static str, peer: &'static str, limit: u64) -> Self {
        Self {
            stream,
            peer,
            newest: None,
            limit,
            expected_from: 0,
        }
    }

    pub(crate) fn saw(&mut self, seq: u64) {
        self.newest = Some(self.newest.map_or(seq, |n| n.max(seq)));
    }

    /// `Err` when, at tick `k`, the newest sample is more than `limit` ticks old.
    pub(crate) fn check(&self, k: u64) -> Result<(), Failure> {
        let reference = self.newest.unwrap_or(self.expected_from);
        if k > reference + self.limit {
            Err(Failure::Stale {
                stream: self.stream,
                peer: self.peer,
                newest_seq: self.newest,
                tick: k,
                limit: self.limit,
            })
        } else {
            Ok(())
        }
    }
}

pub use report::{ExecutorRecord, LatencyRecord};

/// Joins numbers with commas in shortest round-trip form.
pub(crate) fn csv_fields(out: &mut String, values: &[f64]) {
    use std::fmt::Write as _;
    for v in values {
        let _ = write!(out, ",{v}");
    }
}

/// The joints of the paper's arm, the processes' default `N` (each process is built for
/// its scenario's joint count).
pub const PROCESS_JOINTS: usize = JOINTS;

/// `name_1,...,name_N`: a per-joint group of CSV columns.
pub(crate) fn joint_columns(name: &str, joints: usize) -> String {
    (1..=joints)
        .map(|j| format!("{name}_{j}"))
        .collect::<Vec<_>>()
        .join(",")
}

/// Moves a group of iceoryx2 objects (a node and its ports) onto the executor's cycle
/// thread.
///
/// iceoryx2's `ipc::Service` objects share their state through `Rc`, so they are not
/// `Send`: two threads must never touch clones of the same `Rc` at the same time. This
/// wrapper holds *all* iceoryx2 objects of the process (nothing else keeps a clone), is
/// created on the main thread before the cycle thread exists, used only by the cycle
/// thread while it runs, and taken back ([`into_inner`](Self::into_inner)) or dropped on
/// the main thread after that thread was joined (the executor joins it before `run`
/// returns). Exactly one thread touches the reference counts at any time, with the spawn
/// and the join ordering the accesses, which is what `Rc` needs.
pub(crate) struct CycleThreadOnly<T>(T);

impl<T> CycleThreadOnly<T> {
    pub(crate) fn new(value: T) -> Self {
        Self(value)
    }

    /// The value. A method, not field access, so that closures capture the whole
    /// wrapper (edition 2021+ closures capture disjoint fields).
    pub(crate) fn get(&mut self) -> &mut T {
        &mut self.0
    }

    /// The value, back on the main thread after the cycle thread was joined.
    pub(crate) fn into_inner(self) -> T {
        self.0
    }
}

// SAFETY: see the type's documentation: the value is moved, never shared, and the
// thread hand-overs are ordered by spawn and join.
unsafe impl<T> Send for CycleThreadOnly<T> {}
