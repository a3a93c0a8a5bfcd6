//! The one clock of the crate: `CLOCK_MONOTONIC` in i64 nanoseconds ([`now_ns`]), and
//! the absolute-deadline sleep that cyclictest uses.
//!
//! Sleeping until an *absolute* deadline (`TIMER_ABSTIME`) instead of for a relative
//! interval is what keeps a periodic loop on its grid: the time spent computing, and the
//! wake-up latency of the previous cycle, do not shift the next deadline.
//!
//! ```
//! use teleop::executor::clock;
//!
//! let t0 = clock::now_ns();
//! clock::sleep_until_ns(t0 + 200_000); // 200 µs from t0
//! assert!(clock::now_ns() >= t0 + 200_000);
//! ```

/// `CLOCK_MONOTONIC` now, in nanoseconds. Through the vDSO on Linux: no system call, no
/// allocation, safe on the real-time thread.
///
/// The crate's one monotonic clock: the executor, the processes, `teleop run` and the
/// bridge's sample stamps (`t_send_ns`) all read this function, which lives in
/// `shm_bridge` because the bridge (a crate below this one) stamps with it.
pub use shm_bridge::monotonic_ns as now_ns;

/// Sleeps until `CLOCK_MONOTONIC` reaches `deadline_ns` (`clock_nanosleep` with
/// `TIMER_ABSTIME`). Returns at once if the deadline has passed. An interrupting signal
/// (`EINTR`) just sleeps again to the same absolute deadline, so a Ctrl-C never shortens a
/// period; the caller checks its stop flag once per cycle.
pub fn sleep_until_ns(deadline_ns: i64) {
    let ts = libc::timespec {
        tv_sec: deadline_ns.div_euclid(1_000_000_000),
        tv_nsec: deadline_ns.rem_euclid(1_000_000_000),
    };
    loop {
        // SAFETY: `ts` is a valid normalised timespec; the remainder pointer may be null
        // with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}
