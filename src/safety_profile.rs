//! Safety profiles: the time-based thresholds of the safety layer, sized for the host the
//! run is on.
//!
//! Four thresholds decide when a silence is a fault:
//!
//! | threshold | who acts | what happens |
//! | --- | --- | --- |
//! | `plant_missed` | controller | no fresh plant state: stop commanding, brake request |
//! | `brake_after` | plant | no fresh torque command: brake engaged (latched) |
//! | `peer_stale` | every process | a peer's stream silent: that peer is dead, exit 1 |
//! | `escalation` | controller | a burst of missed deadlines: safe stop |
//!
//! On a PREEMPT_RT controller PC the worst wake-up latency is tens of microseconds, so a
//! few missed periods are already a fault: profile [`SafetyProfile::Rt`] counts periods.
//! A normal kernel, and above all a virtual machine, stalls a vCPU for milliseconds to
//! tens of milliseconds (docs/safety.md has the measurements): profile
//! [`SafetyProfile::NonRt`] sizes the thresholds in milliseconds from those stalls, each
//! at most [`MAX_NON_RT_THRESHOLD_MS`] (the dVRK's own upper bound on its watchdog).
//! `auto` picks `rt` on a PREEMPT_RT kernel and `non-rt` elsewhere. Explicit `[safety]`
//! values override the profile's.
//!
//! ```
//! use teleop::safety_profile::{ProfileChoice, SafetyProfile};
//! let rt = SafetyProfile::Rt.thresholds(4000.0);
//! assert_eq!(rt.brake_after_periods, 5);
//! let non_rt = SafetyProfile::NonRt.thresholds(1000.0);
//! assert!(non_rt.brake_after_periods > rt.brake_after_periods);
//! assert!(non_rt.peer_stale_periods as f64 <= 300.0);
//! assert_eq!("non-rt".parse::<ProfileChoice>(), Ok(ProfileChoice::NonRt));
//! ```

use std::fmt;
use std::str::FromStr;

/// What the user asked for: a profile, or `auto`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum ProfileChoice {
    /// `rt` on a PREEMPT_RT kernel (`/sys/kernel/realtime` reads 1), `non-rt` elsewhere.
    #[default]
    Auto,
    /// Thresholds of a few periods, for a PREEMPT_RT controller PC.
    Rt,
    /// Thresholds sized from the stalls of a normal kernel or a virtual machine.
    NonRt,
}

impl FromStr for ProfileChoice {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "auto" => Ok(Self::Auto),
            "rt" => Ok(Self::Rt),
            "non-rt" => Ok(Self::NonRt),
            _ => Err(format!(
                "`{s}`: allowed are \"auto\", \"rt\" and \"non-rt\""
            )),
        }
    }
}

impl ProfileChoice {
    /// `"auto"`, `"rt"` or `"non-rt"`: the flag's value, as [`FromStr`] parses it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Rt => "rt",
            Self::NonRt => "non-rt",
        }
    }

    /// The profile this choice means on the running kernel.
    pub fn resolve(self) -> SafetyProfile {
        match self {
            Self::Rt => SafetyProfile::Rt,
            Self::NonRt => SafetyProfile::NonRt,
            Self::Auto if kernel_is_preempt_rt() => SafetyProfile::Rt,
            Self::Auto => SafetyProfile::NonRt,
        }
    }
}

/// Whether the running kernel is PREEMPT_RT (`/sys/kernel/realtime` reads 1).
pub fn kernel_is_preempt_rt() -> bool {
    std::fs::read_to_string("/sys/kernel/realtime").is_ok_and(|s| s.trim() == "1")
}

/// A resolved profile.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SafetyProfile {
    /// PREEMPT_RT controller PC: thresholds in periods.
    Rt,
    /// Normal kernel or VM: thresholds in milliseconds.
    NonRt,
}

/// `rt`: periods without a plant state before the controller stops commanding.
pub const RT_PLANT_MISSED_PERIODS: u32 = rt_core::pipeline::DEFAULT_MAX_MISSED_STATE_PERIODS;
/// `rt`: periods without a torque command before the plant brakes.
pub const RT_BRAKE_AFTER_PERIODS: u32 = 5;
/// `rt`: periods a peer's stream may be silent before the peer counts as dead.
pub const RT_PEER_STALE_PERIODS: u32 = 20;
/// `rt`: deadlines missed in a burst before the controller escalates to the safe stop.
pub const RT_ESCALATION_PERIODS: u32 = 10;

/// The largest any `non-rt` threshold may be, ms: the dVRK's watchdog bound.
pub const MAX_NON_RT_THRESHOLD_MS: f64 = 300.0;
/// `non-rt`: no plant state for this long: the controller stops commanding, ms.
pub const NON_RT_PLANT_MISSED_MS: f64 = 150.0;
/// `non-rt`: no torque command for this long: the plant brakes, ms.
pub const NON_RT_BRAKE_AFTER_MS: f64 = 150.0;
/// `non-rt`: a peer silent for this long is dead, ms.
pub const NON_RT_PEER_STALE_MS: f64 = 250.0;
/// `non-rt`: this much time of deadlines missed in a burst escalates to the safe stop, ms.
pub const NON_RT_ESCALATION_MS: f64 = 150.0;

/// `rt`: periods a torque command may be old before the plant's drive adds its joint
/// damping to it (`[safety] drive_damping_after_periods`; docs/safety.md, section 3).
pub const RT_DRIVE_DAMPING_AFTER_PERIODS: u32 = 2;
/// `non-rt`: how old a torque command may be before the drive damps, ms: above the
/// longest ordinary torque silence measured on this host (8 ms at 1 kHz, 5.75 ms at
/// 4 kHz in twenty default runs), well below the brake's 150 ms.
pub const NON_RT_DRIVE_DAMPING_AFTER_MS: f64 = 10.0;

/// A profile's thresholds at one rate, in periods (what the safety layer counts).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Thresholds {
    /// Controller: periods without a plant state before it stops commanding.
    pub plant_missed_periods: u32,
    /// Plant: periods without a torque command before it brakes.
    pub brake_after_periods: u32,
    /// Every process: periods of silence after which a peer is dead.
    pub peer_stale_periods: u32,
    /// Controller: deadlines missed in a burst before the safe stop.
    pub escalation_periods: u32,
}

fn periods(ms: f64, rate_hz: f64, at_least: u32) -> u32 {
    ((ms * 1e-3 * rate_hz).ceil() as u32).max(at_least)
}

impl SafetyProfile {
    /// `"rt"` or `"non-rt"`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rt => "rt",
            Self::NonRt => "non-rt",
        }
    }

    /// The profile's thresholds at `rate_hz`. The `non-rt` ones are never fewer periods
    /// than the `rt` ones.
    pub fn thresholds(self, rate_hz: f64) -> Thresholds {
        let rt = Thresholds {
            plant_missed_periods: RT_PLANT_MISSED_PERIODS,
            brake_after_periods: RT_BRAKE_AFTER_PERIODS,
            peer_stale_periods: RT_PEER_STALE_PERIODS,
            escalation_periods: RT_ESCALATION_PERIODS,
        };
        match self {
            Self::Rt => rt,
            Self::NonRt => Thresholds {
                plant_missed_periods: periods(
                    NON_RT_PLANT_MISSED_MS,
                    rate_hz,
                    rt.plant_missed_periods,
                ),
                brake_after_periods: periods(
                    NON_RT_BRAKE_AFTER_MS,
                    rate_hz,
                    rt.brake_after_periods,
                ),
                peer_stale_periods: periods(NON_RT_PEER_STALE_MS, rate_hz, rt.peer_stale_periods),
                escalation_periods: periods(NON_RT_ESCALATION_MS, rate_hz, rt.escalation_periods),
            },
        }
    }
}

impl SafetyProfile {
    /// The periods a torque command may be old before the plant's drive adds its joint
    /// damping, at `rate_hz` (`[safety] drive_damping_after_periods` defaults to it). Not
    /// one of the four thresholds: it ends nothing, it changes the torque the drive
    /// applies while the brake's threshold runs.
    ///
    /// ```
    /// use teleop::safety_profile::SafetyProfile;
    /// assert_eq!(SafetyProfile::Rt.drive_damping_after_periods(4000.0), 2);
    /// assert_eq!(SafetyProfile::NonRt.drive_damping_after_periods(1000.0), 10);
    /// assert_eq!(SafetyProfile::NonRt.drive_damping_after_periods(4000.0), 40);
    /// ```
    pub fn drive_damping_after_periods(self, rate_hz: f64) -> u32 {
        match self {
            Self::Rt => RT_DRIVE_DAMPING_AFTER_PERIODS,
            Self::NonRt => periods(
                NON_RT_DRIVE_DAMPING_AFTER_MS,
                rate_hz,
                RT_DRIVE_DAMPING_AFTER_PERIODS,
            ),
        }
    }
}

impl fmt::Display for SafetyProfile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Thresholds {
    /// The thresholds in words, in ms at `rate_hz`: what the first line of `teleop run`
    /// and `teleop soak` says.
    ///
    /// ```
    /// use teleop::safety_profile::SafetyProfile;
    /// let text = SafetyProfile::Rt.thresholds(1000.0).describe(1000.0);
    /// assert!(text.contains("brake after 5.0 ms"), "{text}");
    /// ```
    pub fn describe(&self, rate_hz: f64) -> String {
        let ms = |p: u32| f64::from(p) * 1e3 / rate_hz;
        format!(
            "plant state lost after {:.1} ms, brake after {:.1} ms without a torque command, \
             peer dead after {:.1} ms, safe stop after {:.1} ms of missed deadlines",
            ms(self.plant_missed_periods),
            ms(self.brake_after_periods),
            ms(self.peer_stale_periods),
            ms(self.escalation_periods)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_rt_thresholds_respect_the_300_ms_bound_and_act_in_order() {
        for t in [
            NON_RT_PLANT_MISSED_MS,
            NON_RT_BRAKE_AFTER_MS,
            NON_RT_PEER_STALE_MS,
            NON_RT_ESCALATION_MS,
        ] {
            assert!(t <= MAX_NON_RT_THRESHOLD_MS);
        }
        for rate in [1000.0, 4000.0] {
            for p in [SafetyProfile::Rt, SafetyProfile::NonRt] {
                let t = p.thresholds(rate);
                // A dead controller is braked by the plant, a dead plant stopped by the
                // controller, before either declares its peer dead.
                assert!(t.brake_after_periods < t.peer_stale_periods, "{p} {rate}");
                assert!(t.plant_missed_periods < t.peer_stale_periods, "{p} {rate}");
                // The drive damps a stale command before the brake takes the arm.
                assert!(
                    p.drive_damping_after_periods(rate) < t.brake_after_periods,
                    "{p} {rate}"
                );
            }
        }
    }
}
