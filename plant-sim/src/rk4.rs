//! The one classical RK4 step of a second-order system `q'' = a(t, q, q')`: the plant's
//! true arm and the surgeon's master arm both integrate with it.

use rt_core::Vector;

/// One classical RK4 step of `x' = (q', q'')` from `(t, q, qd)` with step `h`, given the
/// first stage's acceleration `a1 = a(t, q, qd)` (the caller often needs it itself); `a`
/// gives the other three stages, or the error that stops the step. Returns `(q, q')` at
/// `t + h`.
///
/// The weights sum as `k1 + (k2 + k3) * 2 + k4`, in this order (the plant's golden
/// traces are bit for bit).
pub(crate) fn rk4_step<const N: usize, E>(
    t: f64,
    q: &Vector<N>,
    qd: &Vector<N>,
    a1: &Vector<N>,
    h: f64,
    mut a: impl FnMut(f64, &Vector<N>, &Vector<N>) -> Result<Vector<N>, E>,
) -> Result<(Vector<N>, Vector<N>), E> {
    let half = 0.5 * h;
    let (k1q, k1v) = (*qd, *a1);
    let (q2, v2) = (q + k1q * half, qd + k1v * half);
    let (k2q, k2v) = (v2, a(t + half, &q2, &v2)?);
    let (q3, v3) = (q + k2q * half, qd + k2v * half);
    let (k3q, k3v) = (v3, a(t + half, &q3, &v3)?);
    let (q4, v4) = (q + k3q * h, qd + k3v * h);
    let (k4q, k4v) = (v4, a(t + h, &q4, &v4)?);
    let sixth = h / 6.0;
    Ok((
        q + (k1q + (k2q + k3q) * 2.0 + k4q) * sixth,
        qd + (k1v + (k2v + k3v) * 2.0 + k4v) * sixth,
    ))
}
