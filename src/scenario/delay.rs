//! `[delay]`: the one-way delay `T(t)` (`T_m = T_s`), constant, the paper's piecewise
//! profile, or steps, emulated on the patient side; or `network`: none emulated, the
//! samples used as they arrive and `T(t)` measured.

use rt_core::{DelayProfile, DelaySegment, MAX_DELAY_SEGMENTS};

use super::check::{Labels, check, invalid, out_of_range, seconds_to_ns};
use super::schema::DelayFile;
use super::{ScenarioError, ranges};

impl DelayFile {
    /// The profile and its label (`const:1s`, `paper-piecewise`, `steps(N)`, `network`:
    /// no emulated delay, the profile is 0 and the view is the newest sample arrived).
    pub(super) fn check(&self, labels: &Labels) -> Result<(DelayProfile, String), ScenarioError> {
        let range = ranges::DELAY_S;
        match self {
            Self::Constant { delay_s, .. } => {
                let delay_s = check(labels, "delay.delay_s", *delay_s, range)?;
                Ok((
                    DelayProfile::Constant {
                        delay_ns: seconds_to_ns(delay_s),
                    },
                    format!("const:{delay_s}s"),
                ))
            }
            Self::Network {} => Ok((DelayProfile::Constant { delay_ns: 0 }, "network".into())),
            Self::PaperPiecewise { .. } => {
                Ok((DelayProfile::PaperPiecewise, "paper-piecewise".into()))
            }
            Self::Steps { segments, .. } => {
                if segments.is_empty() || segments.len() > MAX_DELAY_SEGMENTS {
                    return Err(invalid(
                        "delay.segments",
                        format!(
                            "{} segments: allowed is 1 to {MAX_DELAY_SEGMENTS}",
                            segments.len()
                        ),
                    ));
                }
                let mut checked = Vec::with_capacity(segments.len());
                let mut previous = -1.0;
                for (i, s) in segments.iter().enumerate() {
                    let until_field = format!("delay.segments[{i}].until_s");
                    let until_s = check(labels, &until_field, s.until_s, ranges::SEGMENT_UNTIL_S)?;
                    if until_s <= previous {
                        return Err(out_of_range(
                            until_field,
                            until_s,
                            format!("> {previous} s (segments in increasing until_s)"),
                        ));
                    }
                    previous = until_s;
                    let delay_s = check(
                        labels,
                        &format!("delay.segments[{i}].delay_s"),
                        s.delay_s,
                        range,
                    )?;
                    checked.push(DelaySegment {
                        until_ns: seconds_to_ns(until_s),
                        delay_ns: seconds_to_ns(delay_s),
                    });
                }
                let profile = DelayProfile::steps(&checked)
                    .map_err(|e| invalid("delay.segments", e.to_string()))?;
                Ok((profile, format!("steps({})", segments.len())))
            }
        }
    }
}
