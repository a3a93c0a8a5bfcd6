//! SIGINT / SIGTERM to a process-wide stop flag, async-signal-safe.
//!
//! [`install`] registers a `sigaction` handler for SIGINT and SIGTERM whose only work is
//! an atomic store (async-signal-safe: no allocation, no lock, no I/O). The executor's
//! loop reads [`requested`] once per cycle and ends cleanly, so the statistics of the
//! cycles that ran are still reported. A *second* signal while the first is pending
//! exits at once (`_exit(128 + signal)`), for a loop that does not come back.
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
use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(signal: libc::c_int) {
    if REQUESTED.swap(true, Ordering::SeqCst) {
        // SAFETY: _exit is async-signal-safe.
        unsafe { libc::_exit(128 + signal) };
    }
}

/// Installs the SIGINT and SIGTERM handlers (idempotent).
///
/// # Errors
/// The OS error of `sigaction` (it does not fail for these two signals on Linux).
pub fn install() -> io::Result<()> {
    for signal in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a zeroed sigaction is a valid "no flags, empty mask" value; the handler
        // is an `extern "C" fn(c_int)` that only touches an atomic.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
            libc::sigemptyset(&mut action.sa_mask);
            // SA_RESTART: ordinary blocking I/O on other threads is not disturbed.
            action.sa_flags = libc::SA_RESTART;
            if libc::sigaction(signal, &action, std::ptr::null_mut()) != 0 {
                return Err(io::Error::last_os_error());
            }
        }
    }
    Ok(())
}

/// True once SIGINT or SIGTERM arrived (after [`install`]).
#[inline]
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}
