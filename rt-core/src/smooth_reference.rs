//! The online reference generator of the delay-robust SMC-DOB: a reference that never
//! jumps, following the delayed master stream `q_m(t - T(t))`.
//!
//! The paper's reference `q_m(t - T(t))` jumps whenever `T(t)` steps (back by
//! `q'_m ΔT` when the delay grows, forward when it shrinks) and its velocity steps when the
//! master starts from rest. Eqs. 10 and 14 turn such a jump into a one-tick torque spike
//! (`M Lambda e'`, about 1.3 kN m at Lambda = 150). This generator tracks
//! `r = q_target + c(t)` instead, where `q_target` is the delayed sample and `c` is a
//! correction that is zero in steady state.
//!
//! **Detecting a discontinuity.** A stream of samples of one smooth motion is consistent
//! with its own derivatives: with `h` the tick,
//! `q_k - q_{k-1} = h (q'_{k-1} + q'_k) / 2 + h^2 (q''_{k-1} - q''_k) / 12 + O(h^5)` and
//! `q'_k - q'_{k-1} = h (q''_{k-1} + q''_k) / 2 + O(h^3)`. A residual above
//! [`ReferenceShaping::jump_tolerance_rad`] (position) or
//! [`ReferenceShaping::jump_tolerance_rad_s`] (velocity) on any joint is a discontinuity.
//!
//! A sample given again means nothing new arrived (the arrival model's hold): the target
//! is then the held sample advanced with its own velocity and acceleration (dead
//! reckoning), consistent with the stream, so a hold starts no transition; when fresh
//! samples arrive again, the difference is an ordinary discontinuity.
//!
//! **Absorbing it.** At a discontinuity the correction takes the whole mismatch between
//! where the reference was going (the previous target advanced one tick, plus the running
//! correction) and the new target, in position, velocity and acceleration, so `r`, `r'`
//! and `r''` are continuous. It then decays over a transition of `D` seconds:
//!
//! `c(t0 + x) = (c0 + c1 x + c2 x^2 / 2) (1 - s(x / D))`,
//!
//! with `s` the C^5 smoothstep
//! `s(u) = u^6 (462 - 1980 u + 3465 u^2 - 3080 u^3 + 1386 u^4 - 252 u^5)`
//! (`s(0) = 0`, `s(1) = 1`, its first five derivatives zero at both ends). So
//! `c`, `c'`, `c''` start at the mismatch, and after `D` the correction is exactly zero and
//! the reference is the delayed master again. Its sixth derivative jumps at both ends;
//! the torque inherits the reference's acceleration, so its fourth derivative jumps,
//! which leaves almost nothing above 50 Hz (see docs/paper-reproduction.md).
//!
//! **Choosing `D`.** The shortest `D` in [`ReferenceShaping::min_transition_s`,
//! [`MAX_TRANSITION_S`]] for which `|c''| <= max_accel_rad_s2` on every joint, on a grid
//! of [`GRID`] points of the transition (bisection in `1/D`; the grid is held to 0.5 %
//! below the bound, which covers what it misses between its points). The `c2` term of `c''`
//! does not shrink with `D` (`c''(t0) = c2` whatever `D` is; it peaks at 2.275 `|c2|`),
//! and a long `D` only lets `c2 x^2 / 2` grow, so when an acceleration mismatch is large
//! (a discontinuity in the middle of a transition), the bound is raised to
//! `2 x 2.275 max |c2|` for that transition, half of it left to the `c0` and `c1` terms. The
//! velocity of the correction is bounded too (`|c'| <= |c1| + max_accel D`).
//!
//! ```
//! use rt_core::{MasterSample, ReferenceShaping, SmoothReference, Vector};
//! let h = 1e-3;
//! let mut shaper = SmoothReference::<1>::new(ReferenceShaping::DEFAULT, h).expect("valid");
//! // A stream at rest at 0, then at 0.2 rad from tick 10 on: a jump.
//! let mut peak_accel = 0.0_f64;
//! let mut last = 0.0;
//! for k in 0..3000 {
//!     let q = if k < 10 { 0.0 } else { 0.2 };
//!     let r = shaper.update(&MasterSample::at_rest(Vector::<1>::new(q)));
//!     assert!((r.q[0] - last).abs() < 1e-3); // never jumps
//!     last = r.q[0];
//!     peak_accel = peak_accel.max(r.qdd[0].abs());
//! }
//! assert!(peak_accel <= ReferenceShaping::DEFAULT.max_accel_rad_s2);
//! assert_eq!(last, 0.2); // back on the stream, exactly
//! assert_eq!(shaper.transitions(), 1);
//! ```

use crate::joint_state::all_finite;
use crate::{CoreError, JointState, MasterSample, Vector};

/// Points on which a transition's acceleration is checked when its length is chosen.
///
/// ```
/// assert_eq!(rt_core::smooth_reference::GRID, 65);
/// ```
pub const GRID: usize = 65;

/// The grid is checked against the bound times this: between grid points the correction's
/// acceleration can be a little higher (for `s''`, the largest term, the 65-point grid's
/// maximum is 0.11 % below the continuous one).
const GRID_MARGIN: f64 = 0.995;

/// The longest transition, s.
///
/// ```
/// use rt_core::{ReferenceShaping, smooth_reference::MAX_TRANSITION_S};
/// assert!(ReferenceShaping::DEFAULT.min_transition_s < MAX_TRANSITION_S);
/// ```
pub const MAX_TRANSITION_S: f64 = 10.0;

/// `max |g2(u)|` on `[0, 1]` for `g2 = 1 - s - 2 u s' - u^2 s'' / 2`, the shape of the
/// `c2` term of `c''` (rounded up; 2.2746 by a fine grid).
const G2: f64 = 2.275;

/// Bisection steps on `1/D` (the chosen `D` is within `2^-16` of the range of the
/// shortest one).
const BISECTION_STEPS: usize = 16;

/// Coefficients of the C^5 smoothstep `s(u)`, lowest degree first.
const SMOOTHSTEP: [f64; 12] = [
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 462.0, -1980.0, 3465.0, -3080.0, 1386.0, -252.0,
];

/// `s(u)`, `s'(u)`, `s''(u)` of the C^5 smoothstep on `[0, 1]` (Horner).
fn smoothstep(u: f64) -> (f64, f64, f64) {
    let (mut s, mut s1, mut s2) = (0.0, 0.0, 0.0);
    for &a in SMOOTHSTEP.iter().rev() {
        s2 = s2 * u + 2.0 * s1;
        s1 = s1 * u + s;
        s = s * u + a;
    }
    (s, s1, s2)
}

/// How the reference is shaped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceShaping {
    /// Bound on the correction's acceleration `|c''|`, rad/s^2, > 0. The reference's own
    /// acceleration is at most the master's plus this.
    pub max_accel_rad_s2: f64,
    /// Shortest transition, s, in (0, [`MAX_TRANSITION_S`]].
    pub min_transition_s: f64,
    /// Position residual above which the stream is discontinuous, rad, > 0.
    pub jump_tolerance_rad: f64,
    /// Velocity residual above which the stream is discontinuous, rad/s, > 0.
    pub jump_tolerance_rad_s: f64,
}

impl ReferenceShaping {
    /// 4.5 rad/s^2, 0.4 s, 1e-6 rad, 1e-6 rad/s: see docs/paper-reproduction.md for why.
    ///
    /// ```
    /// assert_eq!(rt_core::ReferenceShaping::DEFAULT.max_accel_rad_s2, 4.5);
    /// ```
    pub const DEFAULT: Self = Self {
        max_accel_rad_s2: 4.5,
        min_transition_s: 0.4,
        jump_tolerance_rad: 1e-6,
        jump_tolerance_rad_s: 1e-6,
    };

    /// Checks every field is finite and in range.
    ///
    /// ```
    /// use rt_core::ReferenceShaping;
    /// assert!(ReferenceShaping::DEFAULT.validate().is_ok());
    /// let bad = ReferenceShaping { min_transition_s: 0.0, ..ReferenceShaping::DEFAULT };
    /// assert!(bad.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), CoreError> {
        let positive = |parameter: &'static str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(CoreError::InvalidShaping {
                    parameter,
                    value,
                    allowed: "a finite number > 0",
                })
            }
        };
        positive("max_accel_rad_s2", self.max_accel_rad_s2)?;
        positive("jump_tolerance_rad", self.jump_tolerance_rad)?;
        positive("jump_tolerance_rad_s", self.jump_tolerance_rad_s)?;
        positive("min_transition_s", self.min_transition_s)?;
        if self.min_transition_s > MAX_TRANSITION_S {
            return Err(CoreError::InvalidShaping {
                parameter: "min_transition_s",
                value: self.min_transition_s,
                allowed: "at most MAX_TRANSITION_S = 10 s",
            });
        }
        Ok(())
    }
}

/// The correction `c, c', c''` of a transition `x` seconds after it started.
#[derive(Clone, Copy, Debug)]
struct Correction<const N: usize> {
    c: Vector<N>,
    c_d: Vector<N>,
    c_dd: Vector<N>,
}

/// The reference generator: delayed master samples in, a reference with continuous
/// position, velocity and acceleration out.
#[derive(Clone, Debug)]
pub struct SmoothReference<const N: usize> {
    shaping: ReferenceShaping,
    dt_s: f64,
    /// The previous target sample as used (`None` before the first).
    last_target: Option<MasterSample<N>>,
    /// The previous sample as given, and for how many ticks in a row it was given again.
    last_raw: Option<MasterSample<N>>,
    held_ticks: u32,
    /// Where the reference starts after a reset (the slave's state).
    start: Option<JointState<N>>,
    /// The running transition's `c0, c1, c2`, its age and length (`duration_s = 0`: none).
    c0: Vector<N>,
    c1: Vector<N>,
    c2: Vector<N>,
    elapsed_s: f64,
    duration_s: f64,
    last_output: Option<MasterSample<N>>,
    transitions: u64,
    /// Periods the coming update is after the previous one (1 unless cycles were skipped).
    elapsed_periods: u32,
}

impl<const N: usize> SmoothReference<N> {
    /// A generator for a loop ticking every `dt_s` seconds.
    ///
    /// ```
    /// use rt_core::{ReferenceShaping, SmoothReference};
    /// assert!(SmoothReference::<2>::new(ReferenceShaping::DEFAULT, 1e-3).is_ok());
    /// assert!(SmoothReference::<2>::new(ReferenceShaping::DEFAULT, 0.0).is_err());
    /// ```
    pub fn new(shaping: ReferenceShaping, dt_s: f64) -> Result<Self, CoreError> {
        shaping.validate()?;
        if !dt_s.is_finite() || dt_s <= 0.0 {
            return Err(CoreError::InvalidTimeStep { dt_s });
        }
        Ok(Self {
            shaping,
            dt_s,
            last_target: None,
            last_raw: None,
            held_ticks: 0,
            start: None,
            c0: Vector::zeros(),
            c1: Vector::zeros(),
            c2: Vector::zeros(),
            elapsed_s: 0.0,
            duration_s: 0.0,
            last_output: None,
            transitions: 0,
            elapsed_periods: 1,
        })
    }

    /// Starts afresh from the slave's `state`: the first reference after the reset is
    /// `(q_s, q'_s, 0)`, blended into the stream like any other discontinuity (none when
    /// the stream starts there).
    ///
    /// ```
    /// use rt_core::{JointState, MasterSample, ReferenceShaping, SmoothReference, Vector};
    /// let mut shaper = SmoothReference::<1>::new(ReferenceShaping::DEFAULT, 1e-3).expect("valid");
    /// shaper.reset(&JointState::at_rest(Vector::<1>::new(0.1)));
    /// let r = shaper.update(&MasterSample::at_rest(Vector::<1>::new(0.0)));
    /// assert_eq!(r.q[0], 0.1); // starts where the slave is
    /// ```
    pub fn reset(&mut self, state: &JointState<N>) {
        self.last_target = None;
        self.last_raw = None;
        self.held_ticks = 0;
        self.duration_s = 0.0;
        self.elapsed_s = 0.0;
        self.last_output = None;
        self.start = Some(*state);
    }

    /// How many transitions have started.
    ///
    /// ```
    /// use rt_core::{ReferenceShaping, SmoothReference};
    /// assert_eq!(SmoothReference::<2>::new(ReferenceShaping::DEFAULT, 1e-3).expect("valid").transitions(), 0);
    /// ```
    pub fn transitions(&self) -> u64 {
        self.transitions
    }

    /// Whether a transition is running (the reference is not the stream).
    ///
    /// ```
    /// use rt_core::{ReferenceShaping, SmoothReference};
    /// assert!(!SmoothReference::<2>::new(ReferenceShaping::DEFAULT, 1e-3).expect("valid").in_transition());
    /// ```
    pub fn in_transition(&self) -> bool {
        self.duration_s > 0.0
    }

    /// The shaping in use.
    ///
    /// ```
    /// use rt_core::{ReferenceShaping, SmoothReference};
    /// let shaper = SmoothReference::<2>::new(ReferenceShaping::DEFAULT, 1e-3).expect("valid");
    /// assert_eq!(*shaper.shaping(), ReferenceShaping::DEFAULT);
    /// ```
    pub fn shaping(&self) -> &ReferenceShaping {
        &self.shaping
    }

    /// Says that the next [`update`](Self::update) comes `periods` ticks after the previous
    /// one (the loop skipped `periods - 1` cycles), so the stream's advance over them is not
    /// taken for a jump. Applies to that update only; 0 counts as 1.
    ///
    /// ```
    /// use rt_core::{MasterSample, ReferenceShaping, SmoothReference, Vector};
    /// let h = 1e-3;
    /// let mut shaper = SmoothReference::<1>::new(ReferenceShaping::DEFAULT, h).expect("valid");
    /// let ramp = |k: u32| MasterSample { q: Vector::<1>::new(0.5 * h * f64::from(k)), qd: Vector::<1>::new(0.5), qdd: Vector::<1>::zeros() };
    /// shaper.update(&ramp(0));
    /// shaper.set_elapsed_periods(5);
    /// assert_eq!(shaper.update(&ramp(5)), ramp(5)); // five ticks on: no jump
    /// assert_eq!(shaper.transitions(), 0);
    /// ```
    pub fn set_elapsed_periods(&mut self, periods: u32) {
        self.elapsed_periods = periods.max(1);
    }

    /// One tick: the delayed sample `target` in, the reference to track out. A
    /// non-finite target is passed through unchanged (the controller faults on it) and
    /// leaves the generator's state as it was.
    ///
    /// ```
    /// use rt_core::{MasterSample, ReferenceShaping, SmoothReference, Vector};
    /// let mut shaper = SmoothReference::<1>::new(ReferenceShaping::DEFAULT, 1e-3).expect("valid");
    /// let moving = MasterSample { q: Vector::<1>::new(0.0), qd: Vector::<1>::new(0.5), qdd: Vector::<1>::zeros() };
    /// shaper.update(&MasterSample::at_rest(Vector::<1>::zeros()));
    /// let r = shaper.update(&moving); // the velocity steps from 0 to 0.5 rad/s
    /// assert_eq!(r.qd[0], 0.0); // the reference's does not
    /// assert!(shaper.in_transition());
    /// ```
    pub fn update(&mut self, target: &MasterSample<N>) -> MasterSample<N> {
        if !(all_finite(&target.q) && all_finite(&target.qd) && all_finite(&target.qdd)) {
            return *target;
        }
        let periods = core::mem::replace(&mut self.elapsed_periods, 1);
        let h = f64::from(periods) * self.dt_s;
        // The same sample again means nothing new arrived (a FIFO network's hold): the
        // target is the held sample advanced with its own velocity and acceleration
        // (dead reckoning), which is consistent with the stream so far, so a hold starts
        // no transition; the next fresh sample is then an ordinary discontinuity.
        if self.last_raw == Some(*target) {
            self.held_ticks = self.held_ticks.saturating_add(periods);
        } else {
            self.held_ticks = 0;
        }
        self.last_raw = Some(*target);
        let target = &if self.held_ticks > 0 {
            let t = f64::from(self.held_ticks) * self.dt_s;
            MasterSample {
                q: target.q + target.qd * t + target.qdd * (0.5 * t * t),
                qd: target.qd + target.qdd * t,
                qdd: target.qdd,
            }
        } else {
            *target
        };
        if self.in_transition() {
            self.elapsed_s += h;
        }
        let running = self.correction();
        // Where the reference was heading: the previous target one tick on (Taylor),
        // plus the running correction; after a reset, the slave's state.
        let (heading, event) = match (self.start.take(), self.last_target) {
            (Some(s), _) => (
                MasterSample {
                    q: s.q,
                    qd: s.qd,
                    qdd: Vector::zeros(),
                },
                true,
            ),
            (None, Some(last)) => {
                let predicted = MasterSample {
                    q: last.q + last.qd * h + last.qdd * (0.5 * h * h) + running.c,
                    qd: last.qd + last.qdd * h + running.c_d,
                    qdd: last.qdd + running.c_dd,
                };
                (predicted, self.discontinuous(&last, target, h))
            }
            (None, None) => (*target, false),
        };
        self.last_target = Some(*target);
        if event {
            let c0 = heading.q - target.q;
            let c1 = heading.qd - target.qd;
            let c2 = heading.qdd - target.qdd;
            if c0
                .iter()
                .chain(c1.iter())
                .chain(c2.iter())
                .any(|v| *v != 0.0)
            {
                self.start_transition(c0, c1, c2);
            } else {
                self.duration_s = 0.0;
            }
        }
        let c = self.correction();
        if self.in_transition() && self.elapsed_s + 0.5 * self.dt_s >= self.duration_s {
            // The last tick of the transition: from the next one on, the stream itself.
            self.duration_s = 0.0;
        }
        let out = MasterSample {
            q: target.q + c.c,
            qd: target.qd + c.c_d,
            qdd: target.qdd + c.c_dd,
        };
        self.last_output = Some(out);
        out
    }

    /// The last reference [`update`](Self::update) returned.
    ///
    /// ```
    /// use rt_core::{MasterSample, ReferenceShaping, SmoothReference, Vector};
    /// let mut shaper = SmoothReference::<1>::new(ReferenceShaping::DEFAULT, 1e-3).expect("valid");
    /// assert!(shaper.last().is_none());
    /// shaper.update(&MasterSample::at_rest(Vector::<1>::new(0.3)));
    /// assert_eq!(shaper.last().map(|r| r.q[0]), Some(0.3));
    /// ```
    pub fn last(&self) -> Option<&MasterSample<N>> {
        self.last_output.as_ref()
    }

    fn discontinuous(&self, last: &MasterSample<N>, now: &MasterSample<N>, h: f64) -> bool {
        (0..N).any(|j| {
            let dq = now.q[j] - last.q[j];
            let q_res =
                dq - h * 0.5 * (last.qd[j] + now.qd[j]) - h * h / 12.0 * (last.qdd[j] - now.qdd[j]);
            let v_res = now.qd[j] - last.qd[j] - h * 0.5 * (last.qdd[j] + now.qdd[j]);
            // NaN-safe: a NaN residual is not "within tolerance".
            !(q_res.abs() <= self.shaping.jump_tolerance_rad
                && v_res.abs() <= self.shaping.jump_tolerance_rad_s)
        })
    }

    fn correction(&self) -> Correction<N> {
        if !self.in_transition() {
            return Correction {
                c: Vector::zeros(),
                c_d: Vector::zeros(),
                c_dd: Vector::zeros(),
            };
        }
        let d = self.duration_s;
        let x = self.elapsed_s.min(d);
        let (s, s1, s2) = smoothstep(x / d);
        // c = P w with P = c0 + c1 x + c2 x^2 / 2 and w = 1 - s(x / D).
        let p = self.c0 + self.c1 * x + self.c2 * (0.5 * x * x);
        let p_d = self.c1 + self.c2 * x;
        let (w, w_d, w_dd) = (1.0 - s, -s1 / d, -s2 / (d * d));
        Correction {
            c: p * w,
            c_d: p_d * w + p * w_d,
            c_dd: self.c2 * w + p_d * (2.0 * w_d) + p * w_dd,
        }
    }

    fn start_transition(&mut self, c0: Vector<N>, c1: Vector<N>, c2: Vector<N>) {
        self.c0 = c0;
        self.c1 = c1;
        self.c2 = c2;
        self.elapsed_s = 0.0;
        self.duration_s = self.shortest_duration(&c0, &c1, &c2);
        self.transitions = self.transitions.saturating_add(1);
    }

    /// The shortest `D` whose correction keeps `|c''| <= max_accel` on the grid (or
    /// `2 G2 max|c2|`, if that is larger: the `c2` term alone reaches `G2 max|c2|` for any
    /// `D`, and a long `D` only lets `c2 x^2 / 2` grow).
    fn shortest_duration(&self, c0: &Vector<N>, c1: &Vector<N>, c2: &Vector<N>) -> f64 {
        let c2_max = c2.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let a = GRID_MARGIN * self.shaping.max_accel_rad_s2.max(2.0 * G2 * c2_max);
        let within = |d: f64| {
            (0..GRID).all(|i| {
                let u = i as f64 / (GRID - 1) as f64;
                let (s, s1, s2) = smoothstep(u);
                // c'' = c2 g2(u) + c1 g1(u) / D + c0 g0(u) / D^2.
                let g2 = 1.0 - s - 2.0 * u * s1 - 0.5 * u * u * s2;
                let g1 = -(2.0 * s1 + u * s2);
                let g0 = -s2;
                (0..N).all(|j| (c2[j] * g2 + (c1[j] * g1 + c0[j] * g0 / d) / d).abs() <= a)
            })
        };
        let (d_min, d_max) = (self.shaping.min_transition_s, MAX_TRANSITION_S);
        if within(d_min) {
            return d_min;
        }
        if !within(d_max) {
            return d_max;
        }
        // Bisection on 1/D: `hi` always passes, `lo` always fails.
        let (mut lo, mut hi) = (d_min, d_max);
        for _ in 0..BISECTION_STEPS {
            let mid = 2.0 / (1.0 / lo + 1.0 / hi);
            if within(mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        hi
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothstep_is_flat_at_both_ends() {
        let (s0, s0d, s0dd) = smoothstep(0.0);
        let (s1, s1d, s1dd) = smoothstep(1.0);
        assert_eq!((s0, s0d, s0dd), (0.0, 0.0, 0.0));
        assert!((s1 - 1.0).abs() < 1e-12 && s1d.abs() < 1e-9 && s1dd.abs() < 1e-8);
        let (half, _, _) = smoothstep(0.5);
        assert!((half - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_consistent_sine_stream_passes_through_exactly() {
        let h = 1e-3;
        let mut shaper = SmoothReference::<1>::new(ReferenceShaping::DEFAULT, h).expect("valid");
        for k in 0..5000 {
            let t = k as f64 * h;
            let m = MasterSample {
                q: Vector::<1>::new(0.5 * libm::sin(t)),
                qd: Vector::<1>::new(0.5 * libm::cos(t)),
                qdd: Vector::<1>::new(-0.5 * libm::sin(t)),
            };
            assert_eq!(shaper.update(&m), m);
        }
        assert_eq!(shaper.transitions(), 0);
    }

    #[test]
    fn a_velocity_step_is_smoothed_and_the_bound_holds() {
        let h = 1e-3;
        let shaping = ReferenceShaping::DEFAULT;
        let mut shaper = SmoothReference::<1>::new(shaping, h).expect("valid");
        shaper.reset(&JointState::at_rest(Vector::<1>::zeros()));
        let mut prev_qd = 0.0;
        let mut last = MasterSample::at_rest(Vector::<1>::zeros());
        for k in 0..3000 {
            let t = k as f64 * h;
            let m = MasterSample {
                q: Vector::<1>::new(0.5 * t),
                qd: Vector::<1>::new(0.5),
                qdd: Vector::<1>::zeros(),
            };
            last = shaper.update(&m);
            assert!((last.qd[0] - prev_qd).abs() <= shaping.max_accel_rad_s2 * h * 1.01);
            assert!(last.qdd[0].abs() <= shaping.max_accel_rad_s2 * 1.01);
            prev_qd = last.qd[0];
        }
        assert_eq!(last.qd[0], 0.5);
        assert!(!shaper.in_transition());
    }
}
