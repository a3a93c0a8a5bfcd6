//! Deployed runs that the host's timing may stop (`common::host_timing`; test binaries
//! without `mod common;` include this file by path).
//!
//! A run whose controller escalated deadline overruns into the safe stop (its JSON's
//! `escalation`, its verdict FAILED, as it must be) was stopped by the host, not by the
//! code under test: CI's 2-vCPU VM once stalled all three processes for 232 ms at 4 kHz
//! (928 deadlines missed, over the non-rt profile's 150 ms) in a run that was otherwise
//! clean, in another hour escalated four runs in a row while the hypervisor took 10 % of
//! the CPU time (`steal` in /proc/stat), and in a rehearsal made a zenoh patient miss
//! 1685 deadlines with a wake-up p99 of 4 ms. Such an attempt is reported and the run made
//! again, [`PAUSE`] later, up to [`ATTEMPTS`] in all; the caller fails any other failure at
//! once.
#![allow(dead_code)] // each includer uses a different subset

use std::time::Duration;

/// Attempts at a run before the test settles for checking the safe stops it got.
pub const ATTEMPTS: usize = 4;

/// The pause between two attempts, so that a second one does not fall into the same stall.
pub const PAUSE: Duration = Duration::from_secs(5);

/// Calls `attempt(1)`, `attempt(2)`, ... until one returns `Ok` (a run the host's timing
/// did not stop), at most [`ATTEMPTS`] times with [`PAUSE`] between them: that `Ok`, or
/// the last attempt's `Err` when the host's timing stopped every one.
pub fn retried<T, E>(mut attempt: impl FnMut(usize) -> Result<T, E>) -> Result<T, E> {
    let mut k = 1;
    loop {
        match attempt(k) {
            Err(stopped) if k == ATTEMPTS => return Err(stopped),
            Err(_) => {
                k += 1;
                std::thread::sleep(PAUSE);
            }
            done => return done,
        }
    }
}
