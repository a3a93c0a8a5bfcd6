//! `[safety]`: the watchdogs, the safe stop and the brake; the four period thresholds
//! default from the safety profile (`teleop::safety_profile`).

use rt_core::Vector;
use rt_core::safety::{FollowingErrorConfig, MasterWatchdogConfig, SafeStopGains};

use super::check::{
    Labels, check_or, check_vector, check_vector_or, count_field, invalid, out_of_range,
    seconds_field, seconds_to_ns,
};
use super::schema::SafetyFile;
use super::{Overrides, ProfileChoice, SafetyProfile, ScenarioError, defaults, ranges};

/// The `[safety]` section, in the units the core takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetySettings<const N: usize = { super::JOINTS }> {
    /// The profile the thresholds default from (resolved: `auto` is gone).
    pub profile: SafetyProfile,
    /// Periods a peer's stream may be silent before the peer counts as dead.
    pub peer_stale_periods: u32,
    /// Deadlines missed in a burst before the controller's safe stop (the sustained
    /// limit is this many per ten times as many cycles).
    pub escalation_periods: u32,
    /// The master watchdog's timeouts and shaping.
    pub master_watchdog: MasterWatchdogConfig,
    /// Periods without a plant state before the controller stops commanding.
    pub plant_missed_periods: u32,
    /// How far ahead of the receiver a send stamp may be, ns.
    pub future_tolerance_ns: i64,
    /// The safe stop's gains (its torque limit: `[limits] torque_nm`, else unlimited).
    pub safe_stop: SafeStopGains<N>,
    /// The plant's brake: periods without a torque command before it engages.
    pub brake_after_periods: u32,
    /// The plant's brake: viscous damping, N m s/rad.
    pub brake_damping_nm_s_per_rad: Vector<N>,
    /// Following-error supervision: per joint the window, and how long the measured
    /// error may stay beyond it.
    pub following_error: FollowingErrorConfig<N>,
    /// The plant's drive: how many periods old a torque command may be before the drive
    /// adds its joint damping to it (until the brake engages).
    pub drive_damping_after_periods: u32,
    /// The plant's drive: the joint damping `B_d` it adds to a stale command, N m s/rad.
    pub drive_damping_nm_s_per_rad: Vector<N>,
}

impl<const N: usize> SafetySettings<N> {
    /// The pipeline's master lookahead
    /// (`rt_core::pipeline::PipelineConfig::master_lookahead_periods`): the escalation
    /// threshold plus 4, since a controller cycle later than the threshold has switched
    /// to the safe stop.
    pub fn master_lookahead_periods(&self) -> u32 {
        self.escalation_periods.saturating_add(4)
    }

    /// The four thresholds in force (the profile's, or the file's where it sets them).
    pub fn thresholds(&self) -> crate::safety_profile::Thresholds {
        crate::safety_profile::Thresholds {
            plant_missed_periods: self.plant_missed_periods,
            brake_after_periods: self.brake_after_periods,
            peer_stale_periods: self.peer_stale_periods,
            escalation_periods: self.escalation_periods,
        }
    }

    /// `profile non-rt: plant state lost after ... ms, ...` at `rate_hz`: the line
    /// `teleop run` and `teleop soak` open with.
    pub fn describe(&self, rate_hz: f64) -> String {
        format!(
            "safety profile {}: {}",
            self.profile,
            self.thresholds().describe(rate_hz)
        )
    }
}

impl SafetyFile {
    /// The section, its thresholds defaulting from the resolved profile at `rate_hz`.
    pub(super) fn check<const N: usize>(
        &self,
        labels: &Labels,
        rate_hz: f64,
        overrides: &Overrides,
    ) -> Result<SafetySettings<N>, ScenarioError> {
        let profile = self.profile(labels, overrides)?;
        let thresholds = profile.thresholds(rate_hz);
        let master_watchdog = self.master_watchdog(labels)?;
        let future_tolerance_ns = seconds_to_ns(check_or(
            labels,
            "safety.future_tolerance_s",
            self.future_tolerance_s,
            ranges::FUTURE_TOLERANCE,
            defaults::FUTURE_TOLERANCE_S,
        )?);
        let safe_stop = self.safe_stop(labels)?;
        let brake_damping_nm_s_per_rad = self.brake_damping(labels)?;
        let following_error = self.following_error(labels)?;
        let drive_damping_nm_s_per_rad = match &self.drive_damping_nm_s_per_rad {
            Some(v) => check_vector(
                labels,
                "safety.drive_damping_nm_s_per_rad",
                v,
                ranges::DRIVE_DAMPING,
            )?,
            // The brake's own damping: the drive damps as its brake will, but with the
            // held torque still carrying the gravity compensation.
            None => brake_damping_nm_s_per_rad,
        };
        let count = |field: &str, value, default, max| {
            count_field(labels, &format!("safety.{field}"), value, default, max)
        };
        Ok(SafetySettings {
            profile,
            peer_stale_periods: count(
                "peer_stale_periods",
                self.peer_stale_periods,
                thresholds.peer_stale_periods,
                ranges::MAX_PEER_PERIODS,
            )?,
            escalation_periods: count(
                "escalation_periods",
                self.escalation_periods,
                thresholds.escalation_periods,
                ranges::MAX_PEER_PERIODS,
            )?,
            master_watchdog,
            plant_missed_periods: count(
                "plant_missed_periods",
                self.plant_missed_periods,
                thresholds.plant_missed_periods,
                ranges::MAX_PLANT_PERIODS,
            )?,
            future_tolerance_ns,
            safe_stop,
            brake_after_periods: count(
                "brake_after_periods",
                self.brake_after_periods,
                thresholds.brake_after_periods,
                ranges::MAX_PLANT_PERIODS,
            )?,
            brake_damping_nm_s_per_rad,
            drive_damping_after_periods: count(
                "drive_damping_after_periods",
                self.drive_damping_after_periods,
                profile.drive_damping_after_periods(rate_hz),
                ranges::MAX_PLANT_PERIODS,
            )?,
            drive_damping_nm_s_per_rad,
            following_error,
        })
    }

    /// `safety.following_error_rad` (one window per joint, or `inf` to leave a joint
    /// unchecked) and `safety.following_error_s`, over [`defaults::FOLLOWING_ERROR_RAD`]
    /// and [`defaults::FOLLOWING_ERROR_S`].
    fn following_error<const N: usize>(
        &self,
        labels: &Labels,
    ) -> Result<FollowingErrorConfig<N>, ScenarioError> {
        let window_rad = check_vector_or(
            labels,
            "safety.following_error_rad",
            self.following_error_rad.as_deref(),
            ranges::FOLLOWING_ERROR,
            Vector::repeat(defaults::FOLLOWING_ERROR_RAD),
        )?;
        let time_ns = seconds_to_ns(check_or(
            labels,
            "safety.following_error_s",
            self.following_error_s,
            ranges::FOLLOWING_ERROR_TIME,
            defaults::FOLLOWING_ERROR_S,
        )?);
        Ok(FollowingErrorConfig {
            window_rad,
            time_ns,
        })
    }

    /// `--safety-profile`, else `profile`, else `auto`; `auto` resolved.
    fn profile(
        &self,
        labels: &Labels,
        overrides: &Overrides,
    ) -> Result<SafetyProfile, ScenarioError> {
        let choice = match (overrides.safety_profile, &self.profile) {
            (Some(c), _) => c,
            (None, Some(text)) => text.parse::<ProfileChoice>().map_err(|e| {
                out_of_range(
                    labels.name("safety.profile"),
                    format!("{text:?}"),
                    e.split_once(": ")
                        .map_or(e.clone(), |(_, allowed)| allowed.to_string()),
                )
            })?,
            (None, None) => ProfileChoice::Auto,
        };
        Ok(match (choice, overrides.auto_profile) {
            (ProfileChoice::Auto, Some(p)) => p,
            (c, _) => c.resolve(),
        })
    }

    /// The master watchdog's timeouts and blend over [`defaults::MASTER_WATCHDOG`].
    fn master_watchdog(&self, labels: &Labels) -> Result<MasterWatchdogConfig, ScenarioError> {
        let d = defaults::MASTER_WATCHDOG;
        let seconds = |field: &str, value, default_ns, range| {
            seconds_field(labels, &format!("safety.{field}"), value, default_ns, range)
        };
        Ok(MasterWatchdogConfig {
            hold_timeout_ns: seconds(
                "hold_timeout_s",
                self.hold_timeout_s,
                d.hold_timeout_ns,
                ranges::HOLD_TIMEOUT,
            )?,
            stop_timeout_ns: seconds(
                "stop_timeout_s",
                self.stop_timeout_s,
                d.stop_timeout_ns,
                ranges::STOP_TIMEOUT,
            )?,
            ramp_ns: seconds("ramp_s", self.ramp_s, d.ramp_ns, ranges::RAMP)?,
            blend_ns: seconds("blend_s", self.blend_s, d.blend_ns, ranges::BLEND)?,
            blend_speed_radps: check_or(
                labels,
                "safety.blend_speed_rad_s",
                self.blend_speed_rad_s,
                ranges::BLEND_SPEED,
                d.blend_speed_radps,
            )?,
            blend_accel_radps2: check_or(
                labels,
                "safety.blend_accel_rad_s2",
                self.blend_accel_rad_s2,
                ranges::BLEND_ACCEL,
                d.blend_accel_radps2,
            )?,
        })
    }

    /// The safe stop's gains (its torque limit is `[limits] torque_nm`, applied later).
    /// `safety.brake_damping_nm_s_per_rad`: its default is the paper arm's, so an arm of
    /// another joint count must give it.
    fn brake_damping<const N: usize>(&self, labels: &Labels) -> Result<Vector<N>, ScenarioError> {
        let field = "safety.brake_damping_nm_s_per_rad";
        match &self.brake_damping_nm_s_per_rad {
            Some(v) => check_vector(labels, field, v, ranges::BRAKE_DAMPING),
            None if N == defaults::BRAKE_DAMPING_NM_S_PER_RAD.len() => {
                Ok(Vector::<N>::from_fn(|i, _| {
                    defaults::BRAKE_DAMPING_NM_S_PER_RAD[i]
                }))
            }
            None => Err(invalid(
                field,
                format!(
                    "required for an arm of {N} joints (the default {:?} is the paper arm's): one damping per joint",
                    defaults::BRAKE_DAMPING_NM_S_PER_RAD
                ),
            )),
        }
    }

    fn safe_stop<const N: usize>(
        &self,
        labels: &Labels,
    ) -> Result<SafeStopGains<N>, ScenarioError> {
        let gain = |field: &str, values: &Option<Vec<f64>>, range, default| {
            let field = format!("safety.safe_stop_{field}");
            check_vector_or(
                labels,
                &field,
                values.as_deref(),
                range,
                Vector::repeat(default),
            )
        };
        Ok(SafeStopGains {
            kp_nm_per_rad: gain(
                "kp_nm_per_rad",
                &self.safe_stop_kp_nm_per_rad,
                ranges::SAFE_STOP_KP,
                defaults::SAFE_STOP_KP_NM_PER_RAD,
            )?,
            kd_nm_s_per_rad: gain(
                "kd_nm_s_per_rad",
                &self.safe_stop_kd_nm_s_per_rad,
                ranges::SAFE_STOP_KD,
                defaults::SAFE_STOP_KD_NM_S_PER_RAD,
            )?,
            torque_limit_nm: Vector::repeat(f64::MAX),
        })
    }
}
