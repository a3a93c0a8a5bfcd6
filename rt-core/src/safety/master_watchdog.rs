//! The master-stream watchdog: what reference the slave tracks when the master goes
//! quiet, and how it gets back to the live master without a jump.
//!
//! Fed once per control tick with the delayed master sample *and its send stamp*, it
//! passes the reference through while the stream is live and otherwise substitutes a
//! smooth, self-consistent one (`q'` is the derivative of `q`, `q''` of `q'`), so the
//! SMC-DOB's `M q''_sr` and `Lambda e` terms (eq. 14) never see a step.
//!
//! ```text
//!            stale view                  in Holding for stop_timeout
//!   Live ──────────────────► Holding ───────────────────────────────► SafeStop
//!    ▲                          │  ▲                                     │
//!    │ blend done               │  │ stale view                          │
//!    │                 fresh    ▼  │                        fresh        │
//!    └──────────────────── Resuming ◄───────────────────────────────────┘
//! ```
//!
//! - **Live**: the delayed sample; if it is older than the time it represents (a late or
//!   missing sample, or a view between two stamps), carried forward along its own `q'`
//!   and `q''` by its age, so a short gap does not freeze the position under a non-zero
//!   velocity. That age is at most `hold_timeout_ns`.
//! - **Stale view**: the delayed sample is older than `hold_timeout_ns` at the time it is
//!   meant to represent, `(now - T) - t_stamp > hold_timeout_ns` (or it is not finite).
//!   With a dead master at `t_d` this fires at `now = t_d + T + hold_timeout_ns`: the
//!   delayed data the slave still had is used to its end, then the watchdog acts. A gap in
//!   the middle of the delay line (a stall that already ended) is caught the same way when
//!   the view reaches it.
//! - **Holding**: starts from the last output `(q0, v0, a0)`. The velocity ramps to zero
//!   over `ramp_ns = Tr` as a quintic Hermite (`v(0) = v0`, `v'(0) = a0`, `v''(0) = 0`;
//!   `v = v' = v'' = 0` at the end), and the position is its exact integral, so `q, q',
//!   q''` stay continuous and so does the jerk, which the torque's rate of change follows
//!   through the law's `M q''_sr` term. The peak added jerk is about `5.8 |v0| / Tr^2`: a
//!   longer ramp is gentler. It ends at rest at `q0 + Tr v0 / 2 + Tr^2 a0 / 10`: size the
//!   joint limits with that margin.
//! - **SafeStop**: after `stop_timeout_ns` in Holding. The reference stays the held one; the
//!   shell switches to [`SafeStop`](crate::safety::SafeStop) (position hold with damping)
//!   and feeds the measured arm state to [`MasterWatchdog::follow_arm`], so that the
//!   resume starts from where the arm is.
//! - **Resuming**: from Holding or SafeStop, when the view is fresh again *and* the link is
//!   live now (`now - newest_stamp <= hold_timeout_ns`). At that tick the held output `h`
//!   and the live reference `l` differ by `(dq, dv, da)` in position, velocity and
//!   acceleration; the output is `l + o`, where the offset `o` decays from `(dq, dv, da)`
//!   to zero along a quintic Hermite over `Tb`: `o = dq H0(s) + Tb dv H1(s) +
//!   Tb^2 da H2(s)`, `s = (t - t0) / Tb`, so `q, q', q''` are continuous at both ends and
//!   the output follows the live master's motion throughout. `Tb` is chosen at the start:
//!   at least `blend_ns`; at least `1.875 |dq|_inf / blend_speed_radps`, so the decay adds
//!   no more than `blend_speed_radps` to the velocity beyond the initial `dv`; and at
//!   least the root of `a Tb^2 = 3.94 |dv|_inf Tb + 5.774 |dq|_inf` with
//!   `a = blend_accel_radps2`, so it adds no more than `a` to the acceleration beyond the
//!   initial `da` (1.875, 5.774, 3.94 are the peaks of `|H0'|`, `|H0''|`, `|H1''|`). The
//!   acceleration bound is what keeps the torque smooth: the law's `M q''_sr` term (eq.
//!   14) passes the reference's acceleration, and its rate of change, to the torque. Then
//!   Live.
//!
//! Each transition is returned with its timestamp ([`MasterTransition`]). At most one per
//! tick.
//!
//! ```
//! use rt_core::safety::{MasterMode, MasterWatchdog, MasterWatchdogConfig};
//! use rt_core::{MasterSample, Stamped, Vector};
//! let config = MasterWatchdogConfig { hold_timeout_ns: 50_000_000, ..MasterWatchdogConfig::DEFAULT };
//! let initial = MasterSample::at_rest(Vector::<2>::zeros());
//! let mut dog = MasterWatchdog::new(config, 0, initial).expect("valid config");
//! // The master's last sample was sent at 0; no delay. At 50 ms it is still fresh enough...
//! let last = Stamped { t_ns: 0, value: initial };
//! assert_eq!(dog.update(50_000_000, 0, 0, &last).mode, MasterMode::Live);
//! // ...one tick later it is not.
//! let out = dog.update(51_000_000, 0, 0, &last);
//! assert_eq!(out.mode, MasterMode::Holding);
//! assert_eq!(out.transition.map(|t| t.t_ns), Some(51_000_000));
//! ```

use crate::safety::SafetyConfigError;
use crate::safety::error::{require_positive_ns, require_positive_or_inf};
use crate::{JointState, MasterSample, Stamped, Vector};

/// Peak of `|H0'(s)|` of the quintic Hermite basis (`1 - 10 s^3 + 15 s^4 - 6 s^5`), at
/// `s = 1/2`.
const PEAK_H0_SLOPE: f64 = 1.875;
/// Peak of `|H0''(s)|`, `10 / sqrt(3)`, at `s = 1/2 -+ sqrt(3)/6`.
const PEAK_H0_CURVATURE: f64 = 5.773_502_691_896_258;
/// Peak of `|H1''(s)|` (`H1 = s - 6 s^3 + 8 s^4 - 3 s^5`), at `s = (16 - sqrt(76)) / 30`.
const PEAK_H1_CURVATURE: f64 = 3.940_233_952_969_7;

/// Timeouts and shaping times of the master watchdog, ns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MasterWatchdogConfig {
    /// How much older than the time it represents the delayed sample may be before the
    /// reference is held (> 0). A few master periods plus the expected jitter.
    pub hold_timeout_ns: i64,
    /// Time in Holding before SafeStop (> 0).
    pub stop_timeout_ns: i64,
    /// Duration of the velocity ramp to rest in Holding (> 0); at most `stop_timeout_ns`
    /// is sensible, so the arm is at rest when SafeStop takes over.
    pub ramp_ns: i64,
    /// Shortest duration of the blend back to the live reference (> 0).
    pub blend_ns: i64,
    /// Most velocity the blend adds on top of the master's, rad/s (> 0; `+inf` = no
    /// bound).
    pub blend_speed_radps: f64,
    /// Most acceleration the blend adds on top of the master's, rad/s^2 (> 0; `+inf` = no
    /// bound).
    pub blend_accel_radps2: f64,
}

impl MasterWatchdogConfig {
    /// 50 ms hold timeout, 500 ms to safe stop, 200 ms ramp, blend of at least 200 ms
    /// adding at most 0.5 rad/s and 1 rad/s^2.
    pub const DEFAULT: Self = Self {
        hold_timeout_ns: 50_000_000,
        stop_timeout_ns: 500_000_000,
        ramp_ns: 200_000_000,
        blend_ns: 200_000_000,
        blend_speed_radps: 0.5,
        blend_accel_radps2: 1.0,
    };

    /// Checks every field's range; the error names the field and value.
    ///
    /// ```
    /// use rt_core::safety::MasterWatchdogConfig;
    /// assert!(MasterWatchdogConfig::DEFAULT.validate().is_ok());
    /// let bad = MasterWatchdogConfig { blend_accel_radps2: 0.0, ..MasterWatchdogConfig::DEFAULT };
    /// assert_eq!(bad.validate().unwrap_err().parameter, "blend_accel_radps2");
    /// ```
    pub fn validate(&self) -> Result<(), SafetyConfigError> {
        require_positive_ns("hold_timeout_ns", self.hold_timeout_ns)?;
        require_positive_ns("stop_timeout_ns", self.stop_timeout_ns)?;
        require_positive_ns("ramp_ns", self.ramp_ns)?;
        require_positive_ns("blend_ns", self.blend_ns)?;
        require_positive_or_inf(
            "blend_speed_radps",
            self.blend_speed_radps,
            "> 0 rad/s (+inf = no bound)",
        )?;
        require_positive_or_inf(
            "blend_accel_radps2",
            self.blend_accel_radps2,
            "> 0 rad/s^2 (+inf = no bound)",
        )?;
        Ok(())
    }
}

impl Default for MasterWatchdogConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Which reference the watchdog is giving out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MasterMode {
    /// The delayed master sample, unchanged.
    Live,
    /// The last reference, coasting to rest.
    Holding,
    /// Held at rest; the controller should run the safe stop.
    SafeStop,
    /// Blending from the held reference to the live one.
    Resuming,
}

impl MasterMode {
    /// A short snake_case name for logs.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Live => "live",
            Self::Holding => "holding",
            Self::SafeStop => "safe_stop",
            Self::Resuming => "resuming",
        }
    }
}

/// A mode change and the tick time it happened at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MasterTransition {
    /// `now_ns` of the tick.
    pub t_ns: i64,
    /// Previous mode.
    pub from: MasterMode,
    /// New mode.
    pub to: MasterMode,
}

/// One tick's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MasterOutput<const N: usize> {
    /// The reference the controller tracks this tick: finite, `q'` and `q''` consistent
    /// with `q` across ticks.
    pub reference: MasterSample<N>,
    /// The mode after this tick.
    pub mode: MasterMode,
    /// The mode change of this tick, if any.
    pub transition: Option<MasterTransition>,
}

/// The held trajectory: from `(q0, v0, a0)` at `t0_ns`, velocity ramped to zero over `tr_s`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct HoldRamp<const N: usize> {
    t0_ns: i64,
    tr_s: f64,
    start: MasterSample<N>,
}

impl<const N: usize> HoldRamp<N> {
    /// Quintic Hermite velocity `v = v0 H0(s) + Tr a0 H1(s)` (`H0`: 1 at 0, `H1`: slope 1 at
    /// 0; both with zero second derivative at 0 and zero value, slope and second
    /// derivative at 1), its exact integral and derivative; `s = (t - t0) / Tr` clamped
    /// to `[0, 1]`.
    fn at(&self, t_ns: i64) -> MasterSample<N> {
        let tr = self.tr_s;
        let s = (seconds(t_ns.saturating_sub(self.t0_ns)) / tr).clamp(0.0, 1.0);
        let s2 = s * s;
        let (s3, s4) = (s2 * s, s2 * s2);
        let (s5, s6) = (s4 * s, s4 * s2);
        let (v0, a0) = (&self.start.qd, &self.start.qdd);
        let h0 = 1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5;
        let h1 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5;
        let dh0 = -30.0 * s2 + 60.0 * s3 - 30.0 * s4;
        let dh1 = 1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4;
        let ih0 = s - 2.5 * s4 + 3.0 * s5 - s6;
        let ih1 = 0.5 * s2 - 1.5 * s4 + 1.6 * s5 - 0.5 * s6;
        MasterSample {
            q: self.start.q + (v0 * ih0 + a0 * (tr * ih1)) * tr,
            qd: v0 * h0 + a0 * (tr * h1),
            qdd: v0 * (dh0 / tr) + a0 * dh1,
        }
    }
}

/// The return to the live reference, started at `t0_ns`: the offset of the held output
/// from the live reference at the start, `(dq, dv, da)`, decays to zero along a quintic
/// Hermite, `o = dq H0(s) + Tb dv H1(s) + Tb^2 da H2(s)`, and the output is `l + o`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Blend<const N: usize> {
    t0_ns: i64,
    tb_s: f64,
    offset: MasterSample<N>,
}

impl<const N: usize> Blend<N> {
    /// `l + o(t)`; `None` once the blend is over.
    fn mix(&self, t_ns: i64, l: &MasterSample<N>) -> Option<MasterSample<N>> {
        let tb = self.tb_s;
        let s = seconds(t_ns.saturating_sub(self.t0_ns)) / tb;
        if s >= 1.0 {
            return None;
        }
        let s = s.max(0.0);
        let u = 1.0 - s;
        let (s2, u2) = (s * s, u * u);
        let u3 = u2 * u;
        // Quintic Hermite basis on [0, 1] (value, slope, curvature at 0; all zero at 1),
        // with their first and second derivatives in s.
        let h0 = u3 * (1.0 + 3.0 * s + 6.0 * s2);
        let h1 = s * u3 * (1.0 + 3.0 * s);
        let h2 = 0.5 * s2 * u3;
        let dh0 = -30.0 * s2 * u2;
        let dh1 = u2 * (1.0 + 2.0 * s - 15.0 * s2);
        let dh2 = 0.5 * s * u2 * (2.0 - 5.0 * s);
        let ddh0 = -60.0 * s * u * (1.0 - 2.0 * s);
        let ddh1 = -12.0 * s * (3.0 - 8.0 * s + 5.0 * s2);
        let ddh2 = u * (1.0 - 8.0 * s + 10.0 * s2);
        let (dq, dv, da) = (&self.offset.q, &self.offset.qd, &self.offset.qdd);
        Some(MasterSample {
            q: l.q + dq * h0 + dv * (tb * h1) + da * (tb * tb * h2),
            qd: l.qd + dq * (dh0 / tb) + dv * dh1 + da * (tb * dh2),
            qdd: l.qdd + dq * (ddh0 / (tb * tb)) + dv * (ddh1 / tb) + da * ddh2,
        })
    }
}

/// The master-stream watchdog for `N` joints. See the module docs for the state machine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MasterWatchdog<const N: usize> {
    config: MasterWatchdogConfig,
    mode: MasterMode,
    mode_since_ns: i64,
    hold: HoldRamp<N>,
    blend: Blend<N>,
    last_output: MasterSample<N>,
    last_t_ns: i64,
}

impl<const N: usize> MasterWatchdog<N> {
    /// A watchdog in Live at `start_ns` whose last reference was `initial` (what the slave
    /// tracks before the first delayed sample: the master at rest). `initial` must be
    /// finite.
    pub fn new(
        config: MasterWatchdogConfig,
        start_ns: i64,
        initial: MasterSample<N>,
    ) -> Result<Self, SafetyConfigError> {
        config.validate()?;
        if let Some(i) = initial.q.iter().position(|x| !x.is_finite()) {
            return Err(SafetyConfigError::joint(
                "initial.q",
                i,
                initial.q[i],
                "finite",
            ));
        }
        if !(all_finite(&initial.qd) && all_finite(&initial.qdd)) {
            return Err(SafetyConfigError::new("initial.qd/qdd", f64::NAN, "finite"));
        }
        Ok(Self {
            config,
            mode: MasterMode::Live,
            mode_since_ns: start_ns,
            hold: HoldRamp {
                t0_ns: start_ns,
                tr_s: seconds(config.ramp_ns),
                start: MasterSample::at_rest(initial.q),
            },
            blend: Blend {
                t0_ns: start_ns,
                tb_s: seconds(config.blend_ns),
                offset: MasterSample::at_rest(Vector::zeros()),
            },
            last_output: initial,
            last_t_ns: start_ns,
        })
    }

    /// One control tick at `now_ns`.
    ///
    /// - `delay_ns`: the emulated delay `T(now)` used for the lookup.
    /// - `newest_stamp_ns`: the send stamp of the newest master sample accepted so far
    ///   (whether the link is live *now*; `DelayLine::newest()`, or the start time before
    ///   any sample).
    /// - `delayed`: the delay line's answer for `now - T` **with its send stamp** (store
    ///   `Stamped<MasterSample<N>>` in the delay line; its `initial` carries the start
    ///   time).
    ///
    /// Never panics, never allocates; the output reference is always finite.
    pub fn update(
        &mut self,
        now_ns: i64,
        delay_ns: i64,
        newest_stamp_ns: i64,
        delayed: &Stamped<MasterSample<N>>,
    ) -> MasterOutput<N> {
        let view_ns = now_ns.saturating_sub(delay_ns);
        let age_ns = view_ns.saturating_sub(delayed.t_ns);
        let live_now = is_finite(&delayed.value) && age_ns <= self.config.hold_timeout_ns;
        let link_alive = now_ns.saturating_sub(newest_stamp_ns) <= self.config.hold_timeout_ns;

        let from = self.mode;
        let (to, reference) = match self.mode {
            MasterMode::Live if live_now => (MasterMode::Live, advance(&delayed.value, age_ns)),
            MasterMode::Live | MasterMode::Resuming if !live_now => {
                self.start_hold();
                (MasterMode::Holding, self.hold.at(now_ns))
            }
            MasterMode::Resuming => {
                let l = advance(&delayed.value, age_ns);
                match self.blend.mix(now_ns, &l) {
                    Some(r) => (MasterMode::Resuming, r),
                    None => (MasterMode::Live, l),
                }
            }
            MasterMode::Holding | MasterMode::SafeStop if live_now && link_alive => {
                let h = self.hold.at(now_ns);
                self.start_blend(now_ns, &h, &advance(&delayed.value, age_ns));
                (MasterMode::Resuming, h)
            }
            MasterMode::Holding
                if now_ns.saturating_sub(self.mode_since_ns) >= self.config.stop_timeout_ns =>
            {
                (MasterMode::SafeStop, self.hold.at(now_ns))
            }
            MasterMode::Live | MasterMode::Holding | MasterMode::SafeStop => {
                (self.mode, self.hold.at(now_ns))
            }
        };
        // The hold and blend are finite whenever their inputs are; this is the last line.
        let reference = if is_finite(&reference) {
            reference
        } else {
            MasterSample::at_rest(self.last_output.q)
        };
        let transition = (to != from).then_some(MasterTransition {
            t_ns: now_ns,
            from,
            to,
        });
        if transition.is_some() {
            self.mode = to;
            self.mode_since_ns = now_ns;
        }
        self.last_output = reference;
        self.last_t_ns = now_ns;
        MasterOutput {
            reference,
            mode: to,
            transition,
        }
    }

    /// Starts the coast-to-rest from the previous tick's output, at the previous tick's
    /// time, so this tick already advances by one period along it.
    fn start_hold(&mut self) {
        self.hold = HoldRamp {
            t0_ns: self.last_t_ns,
            tr_s: seconds(self.config.ramp_ns),
            start: self.last_output,
        };
    }

    fn start_blend(&mut self, now_ns: i64, h: &MasterSample<N>, l: &MasterSample<N>) {
        let offset = MasterSample {
            q: h.q - l.q,
            qd: h.qd - l.qd,
            qdd: h.qdd - l.qdd,
        };
        let dq = offset.q.amax();
        let dv = offset.qd.amax();
        let by_speed = PEAK_H0_SLOPE * dq / self.config.blend_speed_radps;
        // a Tb^2 - b Tb - c = 0 with b = PEAK_H1_CURVATURE dv, c = PEAK_H0_CURVATURE dq:
        // the positive root.
        let a = self.config.blend_accel_radps2;
        let (b, c) = (PEAK_H1_CURVATURE * dv, PEAK_H0_CURVATURE * dq);
        let by_accel = (b + libm::sqrt(b * b + 4.0 * a * c)) / (2.0 * a);
        let tb_s = seconds(self.config.blend_ns).max(by_speed).max(by_accel);
        self.blend = Blend {
            t0_ns: now_ns,
            tb_s: if tb_s.is_finite() {
                tb_s
            } else {
                seconds(self.config.blend_ns)
            },
            offset,
        };
    }

    /// In SafeStop, makes the held reference the arm's measured state `(q, q', 0)`, so the
    /// blend at resume starts where the arm is, not where the reference was held: the
    /// tracking controller then takes over with `e = e' = 0` instead of the safe stop's
    /// residual error (whose `Lambda e'` term in eq. 14 would step the torque). Call it
    /// before [`update`](Self::update) on each tick in SafeStop; it does nothing in the
    /// other modes or with a non-finite state.
    ///
    /// ```
    /// use rt_core::safety::{MasterMode, MasterWatchdog, MasterWatchdogConfig};
    /// use rt_core::{JointState, MasterSample, Stamped, Vector};
    /// let initial = MasterSample::at_rest(Vector::<1>::zeros());
    /// let mut dog = MasterWatchdog::new(MasterWatchdogConfig::DEFAULT, 0, initial).expect("valid");
    /// let old = Stamped { t_ns: 0, value: initial };
    /// let mut k = 0;
    /// while dog.mode() != MasterMode::SafeStop {
    ///     k += 1;
    ///     dog.update(k * 1_000_000, 0, 0, &old);
    /// }
    /// let arm = JointState { q: Vector::<1>::new(0.01), qd: Vector::<1>::new(0.002) };
    /// dog.follow_arm(k * 1_000_000, &arm);
    /// let out = dog.update(k * 1_000_000, 0, 0, &old);
    /// assert_eq!((out.reference.q, out.reference.qd), (arm.q, arm.qd));
    /// ```
    pub fn follow_arm(&mut self, now_ns: i64, state: &JointState<N>) {
        let finite = all_finite(&state.q) && all_finite(&state.qd);
        if self.mode == MasterMode::SafeStop && finite {
            self.hold = HoldRamp {
                t0_ns: now_ns,
                tr_s: seconds(self.config.ramp_ns),
                start: MasterSample {
                    q: state.q,
                    qd: state.qd,
                    qdd: Vector::zeros(),
                },
            };
        }
    }

    /// The current mode.
    pub fn mode(&self) -> MasterMode {
        self.mode
    }

    /// `now_ns` of the tick the current mode was entered at.
    pub fn mode_since_ns(&self) -> i64 {
        self.mode_since_ns
    }

    /// The reference given out at the last tick.
    pub fn last_reference(&self) -> &MasterSample<N> {
        &self.last_output
    }

    /// The configuration.
    pub fn config(&self) -> &MasterWatchdogConfig {
        &self.config
    }
}

/// The sample carried forward by `age_ns` along its own velocity and acceleration,
/// `q + q' t + q'' t^2 / 2`, `q' + q'' t`: a late sample (up to `hold_timeout_ns`) then
/// still gives a reference whose `q'` is the derivative of its `q`, instead of a frozen
/// position with a non-zero velocity. Unchanged when `age_ns <= 0`.
fn advance<const N: usize>(m: &MasterSample<N>, age_ns: i64) -> MasterSample<N> {
    if age_ns <= 0 {
        return *m;
    }
    let t = seconds(age_ns);
    MasterSample {
        q: m.q + m.qd * t + m.qdd * (0.5 * t * t),
        qd: m.qd + m.qdd * t,
        qdd: m.qdd,
    }
}

fn seconds(ns: i64) -> f64 {
    ns as f64 * 1e-9
}

fn all_finite<const N: usize>(v: &Vector<N>) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn is_finite<const N: usize>(m: &MasterSample<N>) -> bool {
    all_finite(&m.q) && all_finite(&m.qd) && all_finite(&m.qdd)
}
