//! `[arm.nominal]` and `[arm.true]`: the two-link arm, field by field over its defaults.

use rt_core::TwoLinkArm;

use super::check::{Labels, Range, check_or};
use super::schema::ArmFile;
use super::{ScenarioError, ranges};

impl ArmFile {
    /// The arm of `section`, each field left out taken from `defaults`.
    pub(super) fn check(
        &self,
        labels: &Labels,
        section: &str,
        defaults: &TwoLinkArm,
    ) -> Result<TwoLinkArm, ScenarioError> {
        let field = |name: &str, value: Option<f64>, default: f64, range: Range| {
            check_or(labels, &format!("{section}.{name}"), value, range, default)
        };
        Ok(TwoLinkArm {
            m1_kg: field("m1_kg", self.m1_kg, defaults.m1_kg, ranges::ARM_MASS)?,
            m2_kg: field("m2_kg", self.m2_kg, defaults.m2_kg, ranges::ARM_MASS)?,
            l1_m: field("l1_m", self.l1_m, defaults.l1_m, ranges::ARM_LENGTH)?,
            l2_m: field("l2_m", self.l2_m, defaults.l2_m, ranges::ARM_LENGTH)?,
            g_mps2: field("g_mps2", self.g_mps2, defaults.g_mps2, ranges::ARM_GRAVITY)?,
        })
    }
}
