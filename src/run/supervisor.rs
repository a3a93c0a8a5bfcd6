//! Starting, watching and stopping the child processes of one run.
//!
//! Each child is started from the same binary, in its own process group (so the
//! terminal's Ctrl-C reaches only `teleop run`, which forwards it as SIGTERM) and with
//! `PR_SET_PDEATHSIG = SIGTERM` (so a child stops by itself if `teleop run` dies, even
//! by SIGKILL). Its stdout and stderr are read by one thread each, relayed line by line
//! with a `[role]` prefix, and the last lines kept to explain a failure.
//!
//! [`supervise`] polls the children every 10 ms. The first child that exits with a
//! non-zero status or by a signal is *the* failure. The others are first given `react`
//! to notice it themselves (their staleness watchdogs: the plant brakes, the controller
//! holds and safe-stops, each exits 1 with its own account); whatever is still running
//! then gets SIGTERM, and after the grace period SIGKILL. A SIGINT/SIGTERM to `teleop run`
//! is forwarded the same way (a second one sends SIGKILL at once). Every child is reaped
//! before [`supervise`] returns, so no process outlives the run.

use std::collections::VecDeque;
use std::ffi::OsString;
use std::io::{BufRead, BufReader, Read};
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Lines of each child's output kept for the failure report.
pub const TAIL_LINES: usize = 12;

/// How often the children are polled.
const POLL: Duration = Duration::from_millis(10);

/// One child to start: its role (the subcommand) and its arguments after it.
#[derive(Clone, Debug)]
pub struct ChildSpec {
    /// `"plant"`, `"controller"` or `"master"`.
    pub role: &'static str,
    /// Arguments after the subcommand.
    pub args: Vec<OsString>,
}

/// How one child ended.
#[derive(Clone, Debug)]
pub struct ChildOutcome {
    /// Its role.
    pub role: &'static str,
    /// Its pid.
    pub pid: u32,
    /// Its exit status (`None` only if it could not be started).
    pub status: Option<ExitStatus>,
    /// Why it could not be started.
    pub spawn_error: Option<String>,
    /// Whether `teleop run` sent it SIGTERM / SIGKILL.
    pub sent_sigterm: bool,
    /// Whether it needed SIGKILL.
    pub sent_sigkill: bool,
    /// Its last lines of output (stderr and stdout).
    pub tail: Vec<String>,
}

impl ChildOutcome {
    /// Whether it ended with status 0.
    pub fn succeeded(&self) -> bool {
        self.status.is_some_and(|s| s.success())
    }

    /// "exited with status 1", "killed by signal 9 (SIGKILL)", "could not be started: ...".
    pub fn describe(&self) -> String {
        if let Some(e) = &self.spawn_error {
            return format!("could not be started: {e}");
        }
        match self.status {
            Some(s) => describe_status(s),
            None => "did not end".into(),
        }
    }
}

/// A status in words.
pub fn describe_status(status: ExitStatus) -> String {
    if let Some(code) = status.code() {
        format!("exited with status {code}")
    } else if let Some(sig) = status.signal() {
        format!("killed by signal {sig} ({})", signal_name(sig))
    } else {
        format!("{status}")
    }
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGHUP => "SIGHUP",
        libc::SIGINT => "SIGINT",
        libc::SIGQUIT => "SIGQUIT",
        libc::SIGILL => "SIGILL",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGKILL => "SIGKILL",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGPIPE => "SIGPIPE",
        libc::SIGTERM => "SIGTERM",
        libc::SIGXCPU => "SIGXCPU",
        _ => "signal",
    }
}

/// Why the run ended the way it did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ending {
    /// Every child exited 0 on its own.
    Completed,
    /// Child `index` failed first; the others were stopped.
    ChildFailed(usize),
    /// `teleop run` got SIGINT/SIGTERM and stopped the children.
    Interrupted,
    /// The children did not finish by the deadline and were stopped.
    TimedOut,
}

/// What [`supervise`] saw.
#[derive(Debug)]
pub struct Supervision {
    /// One per child, in start order.
    pub children: Vec<ChildOutcome>,
    /// How it ended.
    pub ending: Ending,
}

static SIGNALS: AtomicUsize = AtomicUsize::new(0);

extern "C" fn on_signal(_: libc::c_int) {
    SIGNALS.fetch_add(1, Ordering::SeqCst);
}

/// Makes SIGINT and SIGTERM to `teleop run` requests to stop the children (counted; the
/// handler only increments an atomic).
pub fn install_signal_handlers() -> std::io::Result<()> {
    crate::signals::install_handler(&[libc::SIGINT, libc::SIGTERM], on_signal)
}

struct Running {
    role: &'static str,
    child: Option<Child>,
    pid: u32,
    status: Option<ExitStatus>,
    spawn_error: Option<String>,
    sent_sigterm: bool,
    sent_sigkill: bool,
    tail: Arc<Mutex<VecDeque<String>>>,
    relays: Vec<JoinHandle<()>>,
}

impl Running {
    fn alive(&self) -> bool {
        self.child.is_some() && self.status.is_none()
    }

    fn signal(&mut self, sig: i32) {
        if !self.alive() {
            return;
        }
        // The child is not reaped yet (status is None), so its pid cannot have been
        // reused by another process.
        // SAFETY: kill(2) with a pid we own.
        unsafe {
            libc::kill(self.pid as libc::pid_t, sig);
        }
        if sig == libc::SIGKILL {
            self.sent_sigkill = true;
        } else {
            self.sent_sigterm = true;
        }
    }

    fn poll(&mut self) {
        if let (Some(child), None) = (self.child.as_mut(), self.status) {
            match child.try_wait() {
                Ok(Some(status)) => self.status = Some(status),
                Ok(None) => {}
                Err(e) => {
                    self.spawn_error = Some(format!("waiting for it failed: {e}"));
                    self.status = Some(ExitStatus::from_raw(1 << 8));
                }
            }
        }
    }
}

/// Whether a progress line is on the terminal (relayed lines then clear it first).
static PROGRESS_VISIBLE: AtomicBool = AtomicBool::new(false);

/// Where the run is, for the progress line: tick 0 (`executor::clock::now_ns` time), the
/// run's length, and the directory of the children's `ROLE.json`, whose typed executor
/// records give the line's deadline-miss count once the children are done.
pub struct RunClock {
    pub t0_ns: i64,
    pub duration_s: f64,
    pub results_dir: PathBuf,
}

/// The deadline misses (periods the executors skipped) the children of `specs` reported
/// in their typed results (`ROLE.json`, `executor.deadline_misses`); a child that left
/// no results counts 0 (the run's report names it).
fn reported_deadline_misses(dir: &Path, specs: &[ChildSpec]) -> u64 {
    #[derive(serde::Deserialize)]
    struct WithExecutor {
        executor: crate::process::report::ExecutorRecord,
    }
    specs
        .iter()
        .filter_map(|s| crate::process::report::read::<WithExecutor>(dir, s.role).ok())
        .map(|r| r.executor.deadline_misses)
        .sum()
}

fn relay(
    role: &'static str,
    stream: impl Read + Send + 'static,
    tail: Arc<Mutex<VecDeque<String>>>,
) -> Option<JoinHandle<()>> {
    std::thread::Builder::new()
        .name(format!("relay-{role}"))
        .spawn(move || {
            for line in BufReader::new(stream).lines() {
                let Ok(line) = line else { break };
                // Clear a progress line first, so the relayed line does not run into it.
                if PROGRESS_VISIBLE.load(Ordering::Relaxed) {
                    eprint!("\r\x1b[2K");
                }
                eprintln!("[{role}] {line}");
                if let Ok(mut t) = tail.lock() {
                    if t.len() == TAIL_LINES {
                        t.pop_front();
                    }
                    t.push_back(line);
                }
            }
        })
        .ok()
}

fn spawn(exe: &Path, spec: &ChildSpec) -> Running {
    let mut cmd = Command::new(exe);
    cmd.arg(spec.role)
        .args(&spec.args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    crate::child_process::die_with_parent(&mut cmd, crate::child_process::Group::Own);
    let tail = Arc::new(Mutex::new(VecDeque::with_capacity(TAIL_LINES)));
    match cmd.spawn() {
        Ok(mut child) => {
            let mut relays = Vec::new();
            if let Some(err) = child.stderr.take() {
                relays.extend(relay(spec.role, err, Arc::clone(&tail)));
            }
            if let Some(out) = child.stdout.take() {
                relays.extend(relay(spec.role, out, Arc::clone(&tail)));
            }
            Running {
                role: spec.role,
                pid: child.id(),
                child: Some(child),
                status: None,
                spawn_error: None,
                sent_sigterm: false,
                sent_sigkill: false,
                tail,
                relays,
            }
        }
        Err(e) => Running {
            role: spec.role,
            child: None,
            pid: 0,
            status: None,
            spawn_error: Some(format!("{}: {e}", exe.display())),
            sent_sigterm: false,
            sent_sigkill: false,
            tail,
            relays: Vec::new(),
        },
    }
}

/// Starts `specs` in order from `exe`, waits for all of them, and stops them all as soon
/// as one fails, `teleop run` is interrupted, or `deadline` passes; SIGKILL follows
/// SIGTERM after `grace`. Returns when every child has been reaped.
pub fn supervise(
    exe: &Path,
    specs: &[ChildSpec],
    deadline: Instant,
    grace: Duration,
    react: Duration,
    clock: &RunClock,
) -> Supervision {
    let mut progress = crate::progress::Progress::new("run", clock.duration_s);
    PROGRESS_VISIBLE.store(progress.is_visible(), Ordering::Relaxed);
    let mut ending = Ending::Completed;
    let mut kill_at: Option<Instant> = None;
    let mut react_until: Option<Instant> = None;
    let mut running: Vec<Running> = Vec::with_capacity(specs.len());
    let signals_at_start = SIGNALS.load(Ordering::SeqCst);
    let mut signals_seen = signals_at_start;

    let stop_all = |running: &mut Vec<Running>, kill_at: &mut Option<Instant>| {
        for r in running.iter_mut() {
            r.signal(libc::SIGTERM);
        }
        kill_at.get_or_insert(Instant::now() + grace);
    };

    for (index, spec) in specs.iter().enumerate() {
        let r = spawn(exe, spec);
        let failed = r.spawn_error.is_some();
        running.push(r);
        if failed {
            ending = Ending::ChildFailed(index);
            stop_all(&mut running, &mut kill_at);
            break;
        }
    }

    loop {
        let signals = SIGNALS.load(Ordering::SeqCst);
        if signals > signals_seen {
            if signals_seen == signals_at_start && ending == Ending::Completed {
                ending = Ending::Interrupted;
            }
            if signals - signals_at_start >= 2 {
                for r in running.iter_mut() {
                    r.signal(libc::SIGKILL);
                }
            }
            signals_seen = signals;
            stop_all(&mut running, &mut kill_at);
        }
        for (index, r) in running.iter_mut().enumerate() {
            r.poll();
            if r.status.is_some_and(|s| !s.success())
                && ending == Ending::Completed
                && kill_at.is_none()
            {
                ending = Ending::ChildFailed(index);
                react_until = Some(Instant::now() + react);
            }
        }
        if react_until.is_some_and(|t| Instant::now() >= t) && kill_at.is_none() {
            stop_all(&mut running, &mut kill_at);
        }
        if running.iter().all(|r| !r.alive()) {
            break;
        }
        let now = Instant::now();
        if now >= deadline && kill_at.is_none() {
            if ending == Ending::Completed {
                ending = Ending::TimedOut;
            }
            stop_all(&mut running, &mut kill_at);
        }
        if kill_at.is_some_and(|t| now >= t) {
            for r in running.iter_mut() {
                r.signal(libc::SIGKILL);
            }
        }
        // Progress throttles its own redraws.
        progress.update(clock.elapsed_s(), 0);
        std::thread::sleep(POLL);
    }
    if progress.is_visible() {
        // The children are done: their results say how many periods they skipped.
        progress.update(
            clock.elapsed_s(),
            reported_deadline_misses(&clock.results_dir, specs),
        );
    }
    progress.finish();
    PROGRESS_VISIBLE.store(false, Ordering::Relaxed);

    let children = running
        .into_iter()
        .map(|mut r| {
            // The pipes close when the child exits; the relays then end.
            for h in r.relays.drain(..) {
                let _ = h.join();
            }
            let tail = r
                .tail
                .lock()
                .map(|t| t.iter().cloned().collect())
                .unwrap_or_default();
            ChildOutcome {
                role: r.role,
                pid: r.pid,
                status: r.status,
                spawn_error: r.spawn_error,
                sent_sigterm: r.sent_sigterm,
                sent_sigkill: r.sent_sigkill,
                tail,
            }
        })
        .collect();
    Supervision { children, ending }
}

impl RunClock {
    /// Run seconds since tick 0, within `0..=duration_s`.
    fn elapsed_s(&self) -> f64 {
        ((crate::executor::clock::now_ns() - self.t0_ns).max(0) as f64 * 1e-9).min(self.duration_s)
    }
}
