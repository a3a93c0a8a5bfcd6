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
//! - **Stale view**: the delayed sample is older than `hold_timeout_ns` at the time it is
//!   meant to represent, `(now - T) - t_stamp > hold_timeout_ns` (or it is not finite).
//!   With a dead master at `t_d` this fires at `now = t_d + T + hold_timeout_ns`: the
//!   delayed data the slave still had is used to its end, then the watchdog acts. A gap in
//!   the middle of the delay line (a stall that already ended) is caught the same way when
//!   the view reaches it.
//! - **Holding**: starts from the last output `(q0, v0, a0)`. The velocity ramps to zero
//!   over `ramp_ns` as a cubic Hermite (`v(0) = v0`, `v'(0) = a0`, `v = v' = 0` at the end),
//!   and the position is its exact integral, so `q, q', q''` stay continuous. It ends at
//!   rest at `q0 + v0 Tr / 2 + a0 Tr^2 / 12`: size the joint limits with that margin.
//! - **SafeStop**: after `stop_timeout_ns` in Holding. The reference stays the held one; the
//!   shell switches to [`SafeStop`](crate::safety::SafeStop) (position hold with damping).
//! - **Resuming**: from Holding or SafeStop, when the view is fresh again *and* the link is
//!   live now (`now - newest_stamp <= hold_timeout_ns`). The output blends from the held
//!   trajectory `h` to the live reference `l` with the quintic smoothstep
//!   `w(s) = 10 s^3 - 15 s^4 + 6 s^5` (`w, w', w''` are 0 at `s = 0` and `1, 0, 0` at
//!   `s = 1`): `r = h + w (l - h)`, `r' = h' + w (l' - h') + w_t (l - h)`,
//!   `r'' = h'' + w (l'' - h'') + 2 w_t (l' - h') + w_tt (l - h)`. The blend lasts
//!   `max(blend_ns, 1.875 |l - h|_inf / blend_speed_radps)`, so a large offset is closed no
//!   faster than `blend_speed_radps` on top of the master's own motion (1.875 is the peak
//!   of `w'`). Then Live.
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

use crate::safety::{SafetyConfigError, error::require_positive_ns};
use crate::{MasterSample, Stamped, Vector};

/// Peak of the quintic smoothstep's derivative `w'(s)`, at `s = 1/2`.
const SMOOTHSTEP_PEAK_SLOPE: f64 = 1.875;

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
    /// Fastest rate the blend closes the held-to-live offset at, rad/s (> 0; `+inf` =
    /// always `blend_ns`).
    pub blend_speed_radps: f64,
}

impl MasterWatchdogConfig {
    /// 50 ms hold timeout, 500 ms to safe stop, 200 ms ramp, 200 ms blend, 0.5 rad/s.
    pub const DEFAULT: Self = Self {
        hold_timeout_ns: 50_000_000,
        stop_timeout_ns: 500_000_000,
        ramp_ns: 200_000_000,
        blend_ns: 200_000_000,
        blend_speed_radps: 0.5,
    };

    /// Checks every field's range; the error names the field and value.
    pub fn validate(&self) -> Result<(), SafetyConfigError> {
        require_positive_ns("hold_timeout_ns", self.hold_timeout_ns)?;
        require_positive_ns("stop_timeout_ns", self.stop_timeout_ns)?;
        require_positive_ns("ramp_ns", self.ramp_ns)?;
        require_positive_ns("blend_ns", self.blend_ns)?;
        let v = self.blend_speed_radps;
        if v.is_nan() || v <= 0.0 {
            return Err(SafetyConfigError::new(
                "blend_speed_radps",
                v,
                "> 0 rad/s (+inf = fixed blend_ns)",
            ));
        }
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
    /// Cubic Hermite velocity `v = v0 h00(s) + Tr a0 h10(s)` and its exact integral and
    /// derivative, `s = (t - t0) / Tr` clamped to `[0, 1]`.
    fn at(&self, t_ns: i64) -> MasterSample<N> {
        let tr = self.tr_s;
        let s = (seconds(t_ns.saturating_sub(self.t0_ns)) / tr).clamp(0.0, 1.0);
        let (s2, s3) = (s * s, s * s * s);
        let s4 = s2 * s2;
        let (v0, a0) = (&self.start.qd, &self.start.qdd);
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = s3 - 2.0 * s2 + s;
        let dh00 = 6.0 * s2 - 6.0 * s;
        let dh10 = 3.0 * s2 - 4.0 * s + 1.0;
        let ih00 = 0.5 * s4 - s3 + s;
        let ih10 = 0.25 * s4 - (2.0 / 3.0) * s3 + 0.5 * s2;
        MasterSample {
            q: self.start.q + (v0 * ih00 + a0 * (tr * ih10)) * tr,
            qd: v0 * h00 + a0 * (tr * h10),
            qdd: v0 * (dh00 / tr) + a0 * dh10,
        }
    }
}

/// The blend from the held trajectory to the live reference, started at `t0_ns`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Blend {
    t0_ns: i64,
    tb_s: f64,
}

impl Blend {
    /// `r = h + w (l - h)` with consistent derivatives; `None` once the blend is over.
    fn mix<const N: usize>(
        &self,
        t_ns: i64,
        h: &MasterSample<N>,
        l: &MasterSample<N>,
    ) -> Option<MasterSample<N>> {
        let tb = self.tb_s;
        let s = seconds(t_ns.saturating_sub(self.t0_ns)) / tb;
        if s >= 1.0 {
            return None;
        }
        let s = s.max(0.0);
        let (s2, s3) = (s * s, s * s * s);
        let w = s3 * (10.0 - 15.0 * s + 6.0 * s2);
        let w_t = 30.0 * s2 * (1.0 - s) * (1.0 - s) / tb;
        let w_tt = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (tb * tb);
        let dq = l.q - h.q;
        let dv = l.qd - h.qd;
        let da = l.qdd - h.qdd;
        Some(MasterSample {
            q: h.q + dq * w,
            qd: h.qd + dv * w + dq * w_t,
            qdd: h.qdd + da * w + dv * (2.0 * w_t) + dq * w_tt,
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
    blend: Blend,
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
            MasterMode::Live if live_now => (MasterMode::Live, delayed.value),
            MasterMode::Live | MasterMode::Resuming if !live_now => {
                self.start_hold();
                (MasterMode::Holding, self.hold.at(now_ns))
            }
            MasterMode::Resuming => {
                let h = self.hold.at(now_ns);
                match self.blend.mix(now_ns, &h, &delayed.value) {
                    Some(r) => (MasterMode::Resuming, r),
                    None => (MasterMode::Live, delayed.value),
                }
            }
            MasterMode::Holding | MasterMode::SafeStop if live_now && link_alive => {
                let h = self.hold.at(now_ns);
                self.start_blend(now_ns, &h, &delayed.value);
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
        let offset = (l.q - h.q).amax();
        let by_speed = SMOOTHSTEP_PEAK_SLOPE * offset / self.config.blend_speed_radps;
        let tb_s = seconds(self.config.blend_ns).max(by_speed);
        self.blend = Blend {
            t0_ns: now_ns,
            tb_s: if tb_s.is_finite() {
                tb_s
            } else {
                seconds(self.config.blend_ns)
            },
        };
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

fn seconds(ns: i64) -> f64 {
    ns as f64 * 1e-9
}

fn all_finite<const N: usize>(v: &Vector<N>) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn is_finite<const N: usize>(m: &MasterSample<N>) -> bool {
    all_finite(&m.q) && all_finite(&m.qd) && all_finite(&m.qdd)
}
