//! Reducing a long signal to what a figure can show without hiding anything.
//!
//! M4 decimation: the time axis is cut into buckets about one pixel wide, and each bucket
//! keeps its first, minimum, maximum and last sample (in time order; the first is left out
//! when it is next to the previous bucket's last in time and value). A line through
//! those points covers exactly the pixels the full signal would, so a chattering torque
//! keeps its envelope while a 40 s x 4 kHz trace (160 000 samples) draws from at most
//! 4 points per bucket.

/// The samples of `(t, y)` to draw over `[t0, t1]`: all of them when there are at most
/// `4 * buckets`, else the M4 reduction. One sample either side of the window is kept so
/// the line reaches the edges. Non-finite values are dropped (a figure cannot place them).
///
/// ```
/// use teleop::plot::decimate::m4;
/// let t: Vec<f64> = (0..100_000).map(|i| i as f64 * 1e-4).collect();
/// let y: Vec<f64> = (0..100_000).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
/// let p = m4(&t, &y, (0.0, 10.0), 500);
/// assert!(p.len() <= 4 * 500 + 2);
/// // the chattering envelope survives
/// assert_eq!(p.iter().map(|p| p.1).fold(f64::MIN, f64::max), 1.0);
/// assert_eq!(p.iter().map(|p| p.1).fold(f64::MAX, f64::min), -1.0);
/// ```
pub fn m4(t: &[f64], y: &[f64], window: (f64, f64), buckets: usize) -> Vec<(f64, f64)> {
    let (t0, t1) = window;
    let n = t.len().min(y.len());
    let start = t[..n].partition_point(|&v| v < t0).saturating_sub(1);
    let end = (t[..n].partition_point(|&v| v <= t1) + 1).min(n);
    let idx: Vec<usize> = (start..end).filter(|&i| y[i].is_finite()).collect();
    let buckets = buckets.max(1);
    if idx.len() <= 4 * buckets || t1.partial_cmp(&t0) != Some(std::cmp::Ordering::Greater) {
        return idx.iter().map(|&i| (t[i], y[i])).collect();
    }
    let width = (t1 - t0) / buckets as f64;
    let bucket_of = |i: usize| (((t[i] - t0) / width).floor().max(-1.0) as i64).min(buckets as i64);
    let mut out = Vec::with_capacity(4 * buckets + 8);
    let mut k = 0;
    let mut previous_last: Option<usize> = None;
    while k < idx.len() {
        let b = bucket_of(idx[k]);
        let first = idx[k];
        let (mut lo, mut hi, mut last) = (first, first, first);
        while k < idx.len() && bucket_of(idx[k]) == b {
            let i = idx[k];
            if y[i] < y[lo] {
                lo = i;
            }
            if y[i] > y[hi] {
                hi = i;
            }
            last = i;
            k += 1;
        }
        // A bucket's first sample directly after the previous bucket's last one, and within
        // 5 % of this bucket's extent of it, adds nothing the line does not already pass
        // through; kept, the two round to neighbouring pixels and draw a one-pixel jog (a
        // notch in a thick stroke). A chattering step is never that small, so it stays.
        let redundant_first = previous_last
            .is_some_and(|p| p + 1 == first && (y[first] - y[p]).abs() <= 0.05 * (y[hi] - y[lo]));
        let mut keep = [first, lo, hi, last];
        keep.sort_unstable();
        let mut prev = usize::MAX;
        for i in keep {
            if i != prev && !(redundant_first && i == first) {
                out.push((t[i], y[i]));
                prev = i;
            }
        }
        previous_last = Some(last);
    }
    out
}

/// A zero-order-hold staircase through the samples: each value is held until the next
/// sample time, which is how the controller applied it.
///
/// ```
/// let s = teleop::plot::decimate::staircase(&[(0.0, 1.0), (1.0, 2.0)]);
/// assert_eq!(s, vec![(0.0, 1.0), (1.0, 1.0), (1.0, 2.0)]);
/// ```
pub fn staircase(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(points.len() * 2);
    for (i, &(t, y)) in points.iter().enumerate() {
        if i > 0 {
            out.push((t, points[i - 1].1));
        }
        out.push((t, y));
    }
    out
}
