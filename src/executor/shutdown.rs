//! SIGINT / SIGTERM to a process-wide stop flag, async-signal-safe.
//!
//! [`install`] registers a `sigaction` handler ([`crate::signals`]) for SIGINT and SIGTERM
//! whose only work is
//! an atomic store (async-signal-safe: no allocation, no lock, no I/O). The executor's
//! loop reads [`requested`] once per cycle and ends cleanly, so the statistics of the
//! cycles that ran are still reported. A *second* SIGINT while the first is pending
//! exits at once (`_exit(128 + signal)`), for a loop that does not come back (a second
//! Ctrl-C). A repeated SIGTERM is ignored: a supervisor that wants a process gone sends
//! SIGKILL after its grace period, and the kernel's parent-death SIGTERM comes more than
//! once, the second possibly before the orphan is reparented (its parent dying thread by
//! thread: measured with strace on `teleop console`, whose zenoh runtime has many
//! threads, killed by SIGKILL: two SIGTERMs to two threads of its master, both seeing
//! the old parent, and `_exit(143)` without results in 2 of 4 runs).
//!
//! If the process's parent has died by the time the signal arrives (a child of
//! `teleop run` gets SIGTERM through `PR_SET_PDEATHSIG` when `teleop run` is killed), its
//! stdout and stderr are pipes nobody reads: the handler points them at `/dev/null`
//! (`open` and `dup2` are async-signal-safe), so that the clean shutdown that follows is
//! not cut short by `eprintln!` panicking on EPIPE. Such an orphan also ignores repeated
//! signals instead of exiting at once: the kernel delivers the parent-death signal more
//! than once (measured with strace: two SIGTERMs per child when `teleop run` is
//! SIGKILLed, which made every child `_exit(143)` without writing its results).
//!
//! ```no_run
//! use teleop::executor::shutdown;
//!
//! shutdown::install().expect("sigaction for SIGINT/SIGTERM");
//! while !shutdown::requested() {
//!     // work
//! #   break;
//! }
//! ```

use std::io;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);
/// The parent's pid when [`install`] ran.
static PARENT: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(signal: libc::c_int) {
    let parent = PARENT.load(Ordering::Relaxed);
    // SAFETY: getppid has no preconditions.
    let orphaned = parent != 0 && unsafe { libc::getppid() } != parent;
    // SAFETY: open and dup2 are async-signal-safe; the path is a NUL-terminated static
    // string; a failure leaves the descriptors as they were.
    unsafe {
        if orphaned {
            let null = libc::open(c"/dev/null".as_ptr(), libc::O_WRONLY);
            if null >= 0 {
                libc::dup2(null, libc::STDOUT_FILENO);
                libc::dup2(null, libc::STDERR_FILENO);
                libc::close(null);
            }
        }
    }
    if REQUESTED.swap(true, Ordering::SeqCst) && !orphaned && signal == libc::SIGINT {
        // SAFETY: _exit is async-signal-safe.
        unsafe { libc::_exit(128 + signal) };
    }
}

/// Installs the SIGINT and SIGTERM handlers (idempotent).
///
/// # Errors
/// The OS error of `sigaction` (it does not fail for these two signals on Linux).
pub fn install() -> io::Result<()> {
    // SAFETY: getppid has no preconditions.
    PARENT.store(unsafe { libc::getppid() }, Ordering::Relaxed);
    crate::signals::install_handler(&[libc::SIGINT, libc::SIGTERM], on_signal)
}

/// True once SIGINT or SIGTERM arrived (after [`install`]).
#[inline]
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}
