//! The one place that installs signal handlers (`sigaction`).
//!
//! [`install_handler`] registers an `extern "C" fn(c_int)` for some signals with no
//! flags but `SA_RESTART` (ordinary blocking I/O on other threads is not disturbed) and
//! an empty mask. The handlers themselves stay with their owners, and must be
//! async-signal-safe (atomics, `open`/`dup2`, `_exit`): [`crate::executor::shutdown`]
//! (the processes' and `teleop soak`'s stop flag, with its orphan rules) and
//! [`crate::run::supervisor`] (`teleop run` counting the requests to stop its children).
//!
//! ```no_run
//! use std::sync::atomic::{AtomicBool, Ordering};
//! static HUP: AtomicBool = AtomicBool::new(false);
//! extern "C" fn on_hup(_: libc::c_int) {
//!     HUP.store(true, Ordering::SeqCst);
//! }
//! teleop::signals::install_handler(&[libc::SIGHUP], on_hup).expect("sigaction");
//! ```

use std::io;

/// Makes `handler` the handler of each of `signals` (`sigaction`, `SA_RESTART`, empty
/// mask). `handler` must be async-signal-safe.
///
/// # Errors
/// The OS error of `sigaction` (it does not fail for SIGINT/SIGTERM on Linux).
pub fn install_handler(
    signals: &[libc::c_int],
    handler: extern "C" fn(libc::c_int),
) -> io::Result<()> {
    for &signal in signals {
        // SAFETY: a zeroed sigaction is a valid "no flags, empty mask" value; the handler
        // is an `extern "C" fn(c_int)` the caller guarantees async-signal-safe.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = handler as libc::sighandler_t;
            libc::sigemptyset(&mut action.sa_mask);
            action.sa_flags = libc::SA_RESTART;
            if libc::sigaction(signal, &action, std::ptr::null_mut()) != 0 {
                return Err(io::Error::last_os_error());
            }
        }
    }
    Ok(())
}
