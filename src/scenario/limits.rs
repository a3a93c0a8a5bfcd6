//! `[limits]`: the bounds on master samples, slave states and torques; a field left out is
//! unchecked (only NaN and infinity are rejected).

use rt_core::pipeline::unchecked_limits;
use rt_core::safety::SampleLimits;

use super::check::{Labels, check_or, check_vector_or, invalid, out_of_range};
use super::schema::LimitsFile;
use super::{ScenarioError, ranges};

impl LimitsFile {
    /// The limits, over [`unchecked_limits`].
    pub(super) fn check<const N: usize>(
        &self,
        labels: &Labels,
    ) -> Result<SampleLimits<N>, ScenarioError> {
        let mut limits = unchecked_limits::<N>();
        for (field, values, limit) in [
            ("limits.q_min_rad", &self.q_min_rad, &mut limits.q_min_rad),
            ("limits.q_max_rad", &self.q_max_rad, &mut limits.q_max_rad),
        ] {
            let position = ranges::LIMIT_POSITION;
            *limit = check_vector_or(labels, field, values.as_deref(), position, *limit)?;
        }
        for i in 0..N {
            let (lo, hi) = (limits.q_min_rad[i], limits.q_max_rad[i]);
            if hi <= lo {
                return Err(out_of_range(
                    format!("limits.q_max_rad[{i}]"),
                    hi,
                    format!("> limits.q_min_rad[{i}] = {lo} rad"),
                ));
            }
        }
        for (field, values, range, limit) in [
            (
                "limits.qd_max_rad_s",
                &self.qd_max_rad_s,
                ranges::LIMIT_QD,
                &mut limits.qd_max_radps,
            ),
            (
                "limits.qdd_max_rad_s2",
                &self.qdd_max_rad_s2,
                ranges::LIMIT_QDD,
                &mut limits.qdd_max_radps2,
            ),
            (
                "limits.torque_nm",
                &self.torque_nm,
                ranges::LIMIT_TORQUE,
                &mut limits.tau_max_nm,
            ),
        ] {
            *limit = check_vector_or(labels, field, values.as_deref(), range, *limit)?;
        }
        limits.force_max_n = check_or(
            labels,
            "limits.force_n",
            self.force_n,
            ranges::LIMIT_FORCE,
            limits.force_max_n,
        )?;
        limits
            .validate()
            .map_err(|e| invalid("limits", e.to_string()))?;
        Ok(limits)
    }
}
