//! CLOCK_MONOTONIC in nanoseconds: the time base of every `t_send_ns`, and the one
//! monotonic clock of the workspace (`teleop` reads it as `executor::clock::now_ns`).
//!
//! ```
//! let a = shm_bridge::monotonic_ns();
//! let b = shm_bridge::monotonic_ns();
//! assert!(b >= a && a > 0);
//! ```

/// CLOCK_MONOTONIC, ns. One vDSO call, no allocation, no lock.
pub fn monotonic_ns() -> i64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    debug_assert_eq!(rc, 0, "clock_gettime(CLOCK_MONOTONIC) cannot fail");
    ts.tv_sec * 1_000_000_000 + ts.tv_nsec
}
