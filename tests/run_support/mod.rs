//! Helpers shared by the `teleop run` tests: launching the binary with a unique instance
//! and output directory, finding its children in /proc, and checking that nothing of a
//! run is left behind (processes or shared-memory files).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

pub const BIN: &str = env!("CARGO_BIN_EXE_teleop");

/// A unique instance name and a fresh output directory for one test.
///
/// While a test holds a `TestRun`, no other test of the same binary starts one: each run
/// is three SCHED_FIFO processes, and two tests' runs on a 2-core machine would starve
/// each other into (correct, but unwanted) safety stops. One test may hold several
/// (`two_runs_in_parallel...` does); the lock is taken per thread.
pub struct TestRun {
    pub instance: String,
    pub dir: PathBuf,
    _serial: SerialGuard,
}

/// Serializes the tests that start real-time processes (see [`TestRun`]).
struct SerialGuard;

static SERIAL: std::sync::Mutex<(Option<std::thread::ThreadId>, usize)> =
    std::sync::Mutex::new((None, 0));
static SERIAL_FREE: std::sync::Condvar = std::sync::Condvar::new();

impl SerialGuard {
    fn acquire() -> Self {
        let me = std::thread::current().id();
        let mut held = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
        while held.0.is_some_and(|owner| owner != me) {
            held = SERIAL_FREE.wait(held).unwrap_or_else(|e| e.into_inner());
        }
        held.0 = Some(me);
        held.1 += 1;
        SerialGuard
    }
}

impl Drop for SerialGuard {
    fn drop(&mut self) {
        let mut held = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
        held.1 -= 1;
        if held.1 == 0 {
            held.0 = None;
            SERIAL_FREE.notify_all();
        }
    }
}

impl TestRun {
    pub fn new(tag: &str) -> Self {
        let serial = SerialGuard::acquire();
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.subsec_nanos())
            .unwrap_or(0);
        let instance = format!("t-{tag}-{}-{nanos}", std::process::id());
        let dir = std::env::temp_dir().join(format!("teleop-test-{instance}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        Self {
            instance,
            dir,
            _serial: serial,
        }
    }

    /// `teleop run` of the default scenario, on its defaults (safety profile included),
    /// with this instance and directory, plus `extra` arguments.
    pub fn command(&self, extra: &[&str]) -> Command {
        let mut cmd = Command::new(BIN);
        cmd.arg("run")
            .args(["--instance", &self.instance])
            .arg("--out")
            .arg(self.dir.join("out"))
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        cmd
    }

    /// The default scenario, as a file (for `teleop sim` runs to compare with).
    pub fn default_scenario(&self) -> PathBuf {
        let path = self.dir.join("scenario.toml");
        let text = teleop::scenario::builtin_text(teleop::sim::DEFAULT_SCENARIO).expect("built-in");
        std::fs::write(&path, text).expect("scenario written");
        path
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Asserts that no file of the instance is left in /dev/shm or the iceoryx2 root.
    pub fn assert_no_shm_left(&self) {
        let instance = shm_bridge::Instance::new(&self.instance).expect("valid name");
        let left = instance.leftover_files();
        assert!(left.is_empty(), "shared-memory files left behind: {left:?}");
    }
}

impl Drop for TestRun {
    /// Removes the run's directory, except when the test failed: then what the run
    /// recorded is kept, and its path printed, for the post-mortem.
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept the failed run's files in {}", self.dir.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// Pids whose parent is `parent` (from /proc/PID/stat).
pub fn children_of(parent: u32) -> Vec<u32> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return found;
    };
    for e in entries.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // Field 4 (ppid) follows the parenthesised command name, which may hold spaces.
        let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else {
            continue;
        };
        let ppid = rest
            .split_whitespace()
            .nth(1)
            .and_then(|s| s.parse::<u32>().ok());
        if ppid == Some(parent) {
            found.push(pid);
        }
    }
    found
}

/// The subcommand (`plant`, `controller`, `master`) a pid runs, from its command line.
pub fn role_of(pid: u32) -> Option<String> {
    let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
    let args: Vec<String> = cmdline
        .split(|b| *b == 0)
        .map(|a| String::from_utf8_lossy(a).into_owned())
        .collect();
    args.get(1).cloned()
}

/// Waits until `run` has three children and returns them as (pid, role).
pub fn wait_for_children(run: &Child) -> Vec<(u32, String)> {
    let start = Instant::now();
    loop {
        let kids: Vec<(u32, String)> = children_of(run.id())
            .into_iter()
            .filter_map(|pid| role_of(pid).map(|r| (pid, r)))
            .filter(|(_, r)| ["plant", "controller", "master"].contains(&r.as_str()))
            .collect();
        if kids.len() == 3 {
            return kids;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "teleop run did not start its three processes: {kids:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Whether `pid` still exists as a process running `teleop` with `instance` in its
/// command line (a reused pid of an unrelated process does not count).
pub fn alive_in_run(pid: u32, instance: &str) -> bool {
    std::fs::read(format!("/proc/{pid}/cmdline"))
        .map(|c| String::from_utf8_lossy(&c).contains(instance))
        .unwrap_or(false)
}

/// Asserts that none of `pids` survives.
pub fn assert_gone(pids: &[(u32, String)], instance: &str) {
    for (pid, role) in pids {
        assert!(
            !alive_in_run(*pid, instance),
            "the {role} process (pid {pid}) outlived teleop run"
        );
    }
}

/// Runs to completion; returns the output with stdout and stderr as text.
pub fn finish(child: Child) -> (Output, String, String) {
    let out = child.wait_with_output().expect("teleop run ran");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    (out, stdout, stderr)
}

/// Reads a JSON file.
pub fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).expect("valid JSON")
}

/// The pid of the `role` process among `kids` (from [`wait_for_children`]).
pub fn pid_of(kids: &[(u32, String)], role: &str) -> u32 {
    kids.iter()
        .find(|(_, r)| r == role)
        .map(|(pid, _)| *pid)
        .unwrap_or_else(|| panic!("no {role} process among {kids:?}"))
}

/// Sends `sig` to `pid`, a process of the test's own run that is still running.
pub fn signal(pid: u32, sig: libc::c_int) {
    // SAFETY: kill(2) on a process this test started (directly or through teleop run).
    assert_eq!(
        unsafe { libc::kill(pid as libc::pid_t, sig) },
        0,
        "kill({pid}, {sig})"
    );
}

/// Nothing panicked: no process's output mentions a panic.
pub fn assert_no_panic(stderr: &str) {
    assert!(
        !stderr.contains("panicked"),
        "a process panicked:\n{stderr}"
    );
}

/// Waits for `teleop run` of `t` to end and asserts what every run must leave: exit
/// status `code`, no panic, none of `kids` alive, no shared-memory file of the run.
/// Returns its stdout and stderr.
pub fn finish_clean(
    t: &TestRun,
    child: Child,
    kids: &[(u32, String)],
    code: i32,
) -> (String, String) {
    let (out, stdout, stderr) = finish(child);
    assert_eq!(
        out.status.code(),
        Some(code),
        "stdout:\n{stdout}\nstderr:\n{stderr}"
    );
    assert_no_panic(&stderr);
    assert_gone(kids, &t.instance);
    t.assert_no_shm_left();
    (stdout, stderr)
}

/// Spawns `teleop run` (`cmd`, from [`TestRun::command`]) and waits for its three
/// processes ([`wait_for_children`]).
pub fn start(cmd: &mut Command) -> (Child, Vec<(u32, String)>) {
    let child = cmd.spawn().expect("spawn");
    let kids = wait_for_children(&child);
    (child, kids)
}

/// Runs `cmd` of `t` to its end, left alone, and asserts what [`finish_clean`] asserts:
/// exit status `code`, no panic, nothing of the run left. Returns its stdout and stderr.
pub fn run_clean(t: &TestRun, cmd: &mut Command, code: i32) -> (String, String) {
    let (child, kids) = start(cmd);
    finish_clean(t, child, &kids, code)
}
