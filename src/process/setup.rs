//! What every process does before and after its cycle: [`start`] (its `main` on a big
//! stack, the stop flag, [`Setup::load`]), the result files it opens and closes, and
//! [`finish`] (the exit code).

use std::fmt;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use shm_bridge::{Bridge, BridgeError, Instance, Message, Publisher, Subscriber};

use super::{Failure, FaultPlan, Launch, ProcessArgs, Role};
use crate::atomic_file::AtomicFile;
use crate::executor::{ExecutorConfig, ExecutorError, ExecutorReport, clock};
use crate::scenario::{self, JOINTS, Scenario};
use crate::wiring::LINK_CAPACITY;

/// The two ports of the master or of the plant on its own bridge node: the stream it
/// publishes and the one it receives.
pub(crate) struct Ports<Out: Message, In: Message> {
    pub tx: Publisher<Out>,
    pub rx: Subscriber<In>,
    /// Last: dropped after its ports.
    _bridge: Bridge,
}

impl<Out: Message, In: Message> Ports<Out, In> {
    /// Opens the node of `setup.role` and its two ports.
    pub(crate) fn open<const N: usize, D>(setup: &Setup<N, D>) -> Result<Self, BridgeError> {
        let bridge = Bridge::open(&setup.instance, setup.role.name())?;
        Ok(Self {
            tx: bridge.publisher()?,
            rx: bridge.subscriber()?,
            _bridge: bridge,
        })
    }

    /// Opens the ports ([`Ports::open`]; exit 1, the reason printed, when that fails) and
    /// connects both before tick 0 ([`Setup::connect`]), so that the first cycles
    /// allocate nothing.
    pub(crate) fn connected<const N: usize, D>(setup: &Setup<N, D>) -> Result<Self, ExitCode> {
        let ports = Self::open(setup).map_err(|e| {
            setup.say(e);
            ExitCode::from(1)
        })?;
        setup.connect(&[&ports.tx, &ports.rx])?;
        Ok(ports)
    }
}

/// A process's `ROLE.csv` fed from its telemetry ([`Setup::open_csv`]): rows are written
/// until the first one that fails, whose error [`CsvRows::close`] reports.
pub(crate) struct CsvRows {
    file: AtomicFile,
    path: PathBuf,
    line: String,
    rows: u64,
    row_error: Option<String>,
}

impl CsvRows {
    /// Writes one row with `write` (the role's row formatter, given the file and a line
    /// buffer) unless a row failed before.
    pub(crate) fn write(
        &mut self,
        write: impl FnOnce(&mut AtomicFile, &mut String) -> std::io::Result<()>,
    ) {
        if self.row_error.is_none() {
            match write(&mut self.file, &mut self.line) {
                Ok(()) => self.rows += 1,
                Err(e) => self.row_error = Some(e.to_string()),
            }
        }
    }

    /// Rows written.
    pub(crate) fn rows(&self) -> u64 {
        self.rows
    }

    /// Publishes the file (renames the `.tmp`); a row that could not be written and a
    /// failed rename are added to `write_errors`.
    pub(crate) fn close(self, write_errors: &mut Vec<String>) {
        if let Some(e) = self.row_error {
            write_errors.push(format!("{}: {e}", self.path.display()));
        }
        if let Err(e) = self.file.finish() {
            write_errors.push(format!("{}: {e}", self.path.display()));
        }
    }
}

/// A process's `main`: on a thread with a big stack ([`on_big_stack`]), with the
/// SIGINT/SIGTERM stop flag installed and its [`Setup`] loaded (exit 2, the reason
/// printed, when the arguments are unusable), runs `launch`'s cycle for the scenario's
/// arm.
pub(crate) fn start(launch: Launch<'_>) -> ExitCode {
    let (role, args) = (launch.role(), launch.common());
    // SAFETY: getppid cannot fail.
    let parent = unsafe { libc::getppid() };
    let code = on_big_stack(role, || {
        let _ = crate::executor::shutdown::install();
        let fail = |msg: String| {
            eprintln!("teleop {}: {msg}", role.name());
            ExitCode::from(2)
        };
        let loaded = scenario::Source::read(&args.scenario.name)
            .and_then(|source| Ok((source.parse_any(&args.overrides())?, source)));
        let (any, source) = match loaded {
            Ok(loaded) => loaded,
            Err(e) => return fail(e.to_string()),
        };
        crate::with_scenario!(&any, sc => match Setup::load(role, args, sc.clone(), source) {
            Ok(setup) => launch.run(setup),
            Err(code) => code,
        })
    });
    // An orphan (its supervisor died, even by SIGKILL, and PR_SET_PDEATHSIG stopped it)
    // may be the last of its host's run: nobody else will remove what iceoryx2 keeps of
    // the instance (the dead supervisor's nodes, the node counter). `remove` leaves
    // everything while another node of the instance lives.
    // SAFETY: getppid cannot fail.
    if unsafe { libc::getppid() } != parent
        && let Ok(instance) = Instance::new(&args.instance)
    {
        let _ = instance.remove();
    }
    code
}

/// What a process works from, prepared before its cycle starts.
pub(crate) struct Setup<const N: usize = JOINTS, D = rt_core::TwoLinkArm> {
    pub role: Role,
    pub scenario: Scenario<N, D>,
    /// The scenario's TOML as read, which `scenario` was parsed from.
    pub source: scenario::Source,
    pub instance: Instance,
    pub t0_ns: i64,
    pub period_ns: i64,
    pub ticks: u64,
    pub out_dir: PathBuf,
    pub stale_periods: u64,
    pub faults: FaultPlan,
    priority: Option<u8>,
}

impl<const N: usize, D> Setup<N, D> {
    /// Checks the arguments against the loaded `scenario` (parsed from `source`); prints
    /// the reason and returns exit code 2 when they are unusable.
    pub(crate) fn load(
        role: Role,
        args: &ProcessArgs,
        scenario: Scenario<N, D>,
        source: scenario::Source,
    ) -> Result<Self, ExitCode> {
        let fail = |msg: String| {
            eprintln!("teleop {}: {msg}", role.name());
            ExitCode::from(2)
        };
        let instance = Instance::new(&args.instance).map_err(|e| fail(e.to_string()))?;
        let period_ns = scenario.run.period_ns;
        check_rate(&scenario).map_err(fail)?;
        let stale_periods = args.safety.stale_periods(&scenario);
        if stale_periods == 0 {
            return Err(fail("--stale-periods 0: allowed is 1 or more".into()));
        }
        if let Some(p) = args.priority
            && p > 99
        {
            return Err(fail(format!(
                "--priority {p}: allowed is 1..=99, or 0 for a normal thread"
            )));
        }
        std::fs::create_dir_all(&args.out_dir).map_err(|e| {
            fail(format!(
                "cannot create --out-dir {}: {e}",
                args.out_dir.display()
            ))
        })?;
        Ok(Self {
            role,
            ticks: scenario.run.ticks,
            scenario,
            source,
            instance,
            t0_ns: args.t0_ns,
            period_ns,
            out_dir: args.out_dir.clone(),
            stale_periods,
            faults: FaultPlan::new(args.fault, period_ns),
            priority: match args.priority {
                Some(0) => None,
                Some(p) => Some(p),
                None => Some(role.default_priority()),
            },
        })
    }

    /// The executor configuration of this process: its rate, its priority, the first
    /// deadline `start_ns`, and `slots` periods from there.
    pub(crate) fn executor_config(&self, start_ns: i64, slots: u64) -> ExecutorConfig {
        let rate_hz = (1e9 / self.period_ns as f64).round() as u32;
        ExecutorConfig {
            priority: self.priority,
            start_ns: Some(start_ns),
            duration: Some(Duration::from_nanos(slots * self.period_ns as u64)),
            // 10 s bounds cover a stalled peer or a start-up hiccup without clamping.
            histogram_max_ns: 10_000_000_000,
            ..ExecutorConfig::new(rate_hz)
        }
    }

    /// The report of the executor's run, or the exit code of its error (printed).
    pub(crate) fn executor_report(
        &self,
        result: Result<ExecutorReport, ExecutorError>,
    ) -> Result<ExecutorReport, ExitCode> {
        result.map_err(|e| {
            self.say(format!("executor: {e}"));
            ExitCode::from(e.exit_code())
        })
    }

    /// `OUT_DIR/ROLE.EXT`.
    pub(crate) fn out_file(&self, ext: &str) -> PathBuf {
        self.out_dir.join(format!("{}.{ext}", self.role.name()))
    }

    /// Prints `msg` prefixed with the process name.
    pub(crate) fn say(&self, msg: impl fmt::Display) {
        eprintln!("teleop {}: {msg}", self.role.name());
    }

    /// The process's `ROLE.csv` (written as `.tmp` until finished) with `header` written,
    /// and the write errors so far; checked last, before the first cycle, that tick 0 has
    /// not passed. `Err` is the exit code, the reason already printed.
    pub(crate) fn open_csv(&self, header: &str) -> Result<(CsvRows, Vec<String>), ExitCode> {
        let path = self.out_file("csv");
        let mut file = AtomicFile::create(&path).map_err(|e| {
            self.say(format!("cannot create {}: {e}", path.display()));
            ExitCode::from(1)
        })?;
        let mut write_errors = Vec::new();
        if let Err(e) = file.write_line(header) {
            write_errors.push(format!("{}: {e}", path.display()));
        }
        if let Err(f) = self.check_not_late() {
            return Err(finish(self, Some(&f), &write_errors));
        }
        let csv = CsvRows {
            file,
            path,
            line: String::with_capacity(512),
            rows: 0,
            row_error: None,
        };
        Ok((csv, write_errors))
    }

    /// Waits until every port in `ports` has its peer (up to one period before tick 0)
    /// and builds their iceoryx2 connections, so that the first cycles allocate nothing
    /// (`shm_bridge::connect_all`); a port still without a peer is named in a warning (the
    /// peer's late start is caught by staleness). `Err` is the exit code, the reason
    /// printed.
    pub(crate) fn connect(&self, ports: &[&dyn shm_bridge::Port]) -> Result<(), ExitCode> {
        match shm_bridge::connect_all(ports, self.t0_ns - self.period_ns) {
            Ok(missing) if !missing.is_empty() => {
                self.say(format!(
                    "warning: no peer by tick 0 on {}; its first cycles connect lazily",
                    missing.join(", ")
                ));
                Ok(())
            }
            Ok(_) => Ok(()),
            Err(e) => {
                self.say(e);
                Err(ExitCode::from(1))
            }
        }
    }

    /// `Err` if tick 0 has already passed (the start-up margin was too short).
    pub(crate) fn check_not_late(&self) -> Result<(), Failure> {
        let late_ns = clock::now_ns() - self.t0_ns;
        if late_ns > 0 {
            Err(Failure::LateStart { late_ns })
        } else {
            Ok(())
        }
    }
}

/// The executor's period must equal the scenario's, so the rate must be a whole number
/// of Hz within the executor's range.
pub(crate) fn check_rate<const N: usize, D>(scenario: &Scenario<N, D>) -> Result<(), String> {
    let rate = scenario.run.rate_hz;
    let whole = rate.round();
    if (rate - whole).abs() > 1e-9
        || !(1.0..=f64::from(crate::executor::MAX_RATE_HZ)).contains(&whole)
    {
        return Err(format!(
            "run.rate_hz = {rate}: teleop run needs a whole number of Hz in 1..={} \
             (the real-time executor's period is 1e9 / rate ns)",
            crate::executor::MAX_RATE_HZ
        ));
    }
    let period = ExecutorConfig::new(whole as u32).period_ns();
    if period != scenario.run.period_ns {
        return Err(format!(
            "run.rate_hz = {rate}: the executor's period {period} ns differs from the \
             scenario's {} ns",
            scenario.run.period_ns
        ));
    }
    let required = scenario.delay_line_samples();
    if required > LINK_CAPACITY {
        return Err(format!(
            "delay {} at {rate} Hz needs a delay line of {required} samples; teleop run holds \
             at most {LINK_CAPACITY} (use a shorter delay or a lower rate, or teleop sim)",
            scenario.delay.label
        ));
    }
    Ok(())
}

/// Stack of the thread each process's `main` runs on. The delay lines and telemetry
/// queues (about 1 MB each) are built on the stack before they are boxed, and an
/// unoptimised build copies them more than once: more than the 8 MB of a main thread.
const MAIN_STACK_BYTES: usize = 32 << 20;

/// Runs a process's `main` on a thread with a [`MAIN_STACK_BYTES`] stack.
fn on_big_stack<F>(role: Role, body: F) -> ExitCode
where
    F: FnOnce() -> ExitCode + Send,
{
    std::thread::scope(|scope| {
        let spawned = std::thread::Builder::new()
            .name(format!("teleop-{}", role.name()))
            .stack_size(MAIN_STACK_BYTES)
            .spawn_scoped(scope, body);
        match spawned {
            Ok(handle) => handle.join().unwrap_or(ExitCode::from(1)),
            Err(e) => {
                eprintln!("teleop {}: cannot start its main thread: {e}", role.name());
                ExitCode::from(1)
            }
        }
    })
}

/// The outcome of a process: exit code 0, or 1 with the failure printed.
pub(crate) fn finish<const N: usize, D>(
    setup: &Setup<N, D>,
    failure: Option<&Failure>,
    write_errors: &[String],
) -> ExitCode {
    for e in write_errors {
        setup.say(format!("writing results: {e}"));
    }
    match failure {
        Some(f) => {
            setup.say(format!("FAILED: {f}"));
            ExitCode::from(1)
        }
        None if !write_errors.is_empty() => ExitCode::from(1),
        None => ExitCode::SUCCESS,
    }
}
