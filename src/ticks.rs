//! The tick grid: tick `k` of a run at `period_ns` is at `t_k = k * period_ns` ns, in
//! seconds `(t_k as f64) / 1e9`. `teleop sim`, the three processes, the run's join and
//! the timing replay all convert with these two functions, so that they compute the
//! same floating-point times (`k as f64 * dt_s` differs from `t_k / 1e9` in the last
//! bit for many `k`, e.g. `9 * 0.001 = 0.009000000000000001`), and therefore the same
//! master samples, disturbances and trace times, bit for bit.

/// The time of tick `k`, s.
///
/// ```
/// assert_eq!(teleop::ticks::tick_s(9, 1_000_000), 0.009);
/// assert_ne!(9.0 * teleop::ticks::period_s(1_000_000), 0.009);
/// ```
pub fn tick_s(k: u64, period_ns: i64) -> f64 {
    (k as i64).saturating_mul(period_ns) as f64 / 1e9
}

/// The period, s.
pub fn period_s(period_ns: i64) -> f64 {
    period_ns as f64 / 1e9
}
