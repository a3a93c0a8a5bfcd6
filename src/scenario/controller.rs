//! `[controller]`, `[controller.observer]` and `[controller.reference]`: the control law
//! and its tuning.

use rt_core::{Matrix, ReferenceShaping, SmcGains, Switching, TorqueLimit, Vector};
use serde::Deserialize;

use super::check::{Labels, check, check_or, check_vector, invalid, refuse_present};
use super::schema::{
    ControllerFile, ObserverFile, ReferenceFile, SwitchingGainFile, SwitchingKind, XLayout,
};
use super::{ScenarioError, defaults, ranges};

/// Which control law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// Eq. 10.
    Smc,
    /// Eq. 14 with the observer of eqs. 11-13.
    SmcDob,
    /// Beyond the paper: eq. 14 with `-K S`, on a reference that never jumps.
    RobustSmcDob,
}

impl ControllerKind {
    /// `"smc"`, `"smc-dob"` or `"robust-smc-dob"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Smc => "smc",
            Self::SmcDob => "smc-dob",
            Self::RobustSmcDob => "robust-smc-dob",
        }
    }
}

/// The control law's tuning, ready for `rt-core`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerSettings<const N: usize = { super::JOINTS }> {
    /// SMC or SMC-DOB.
    pub kind: ControllerKind,
    /// `Lambda`, the switching gain and function.
    pub gains: SmcGains<N>,
    /// The observer's `X` (SMC-DOB only), in the layout the file asked for.
    pub observer_x: Option<Matrix<N>>,
    /// The torque limit (off unless the file sets one).
    pub torque_limit: TorqueLimit<N>,
    /// The diagonal of `K` (robust SMC-DOB only), N m s/rad.
    pub reaching_gain: Option<Vector<N>>,
    /// `switching_gain` as a list: a gain per joint, N m (then `gains.switching_gain` is
    /// their largest, for the messages).
    pub switching_gains: Option<Vector<N>>,
    /// The reference generator's bounds (robust SMC-DOB only).
    pub shaping: Option<ReferenceShaping>,
}

impl ControllerFile {
    /// The law, its gains, the observer and the robust law's fields, each only where used.
    /// The settings for an `N`-joint arm whose nominal inertia at the initial state is
    /// `inertia0` (for `observer.x_inverse_inertia_s`).
    pub(super) fn check<const N: usize>(
        &self,
        labels: &Labels,
        inertia0: &Matrix<N>,
    ) -> Result<ControllerSettings<N>, ScenarioError> {
        let lambda = check_vector(labels, "controller.lambda", &self.lambda, ranges::LAMBDA)?;
        let field = "controller.switching_gain";
        let (switching_gain, switching_gains) = match &self.switching_gain {
            SwitchingGainFile::Scalar(g) => {
                (check(labels, field, *g, ranges::SWITCHING_GAIN)?, None)
            }
            SwitchingGainFile::PerJoint(g) => {
                let g = check_vector::<N>(labels, field, g, ranges::SWITCHING_GAIN)?;
                (g.max(), Some(g))
            }
        };
        let switching = self.switching(labels)?;
        let torque_limit = match &self.torque_limit_nm {
            Some(limit) => TorqueLimit::symmetric(check_vector(
                labels,
                "controller.torque_limit_nm",
                limit,
                ranges::CONTROLLER_TORQUE_LIMIT_NM,
            )?),
            None => TorqueLimit::off(),
        };
        let observer_x = self.observer(labels, inertia0)?;
        let (reaching_gain, shaping) = self.robust(labels)?;
        Ok(ControllerSettings {
            kind: self.kind,
            gains: SmcGains {
                lambda,
                switching_gain,
                switching,
            },
            observer_x,
            torque_limit,
            reaching_gain,
            switching_gains,
            shaping,
        })
    }

    /// `switching` and `boundary` (required by, and only allowed with, a smooth switch).
    fn switching(&self, labels: &Labels) -> Result<Switching, ScenarioError> {
        let boundary = |b| check(labels, "controller.boundary", b, ranges::BOUNDARY);
        Ok(match (self.switching, self.boundary) {
            (SwitchingKind::Sign, None) => Switching::Sign,
            (SwitchingKind::Sign, Some(_)) => {
                return Err(invalid(
                    "controller.boundary",
                    "only used with switching = \"saturation\" or \"tanh\"; remove it or change controller.switching",
                ));
            }
            (_, None) => {
                return Err(invalid(
                    "controller.boundary",
                    "required with switching = \"saturation\" (Delta of eq. 47) or \"tanh\" (its width)",
                ));
            }
            (SwitchingKind::Saturation, Some(b)) => Switching::Saturation {
                boundary: boundary(b)?,
            },
            (SwitchingKind::Tanh, Some(w)) => Switching::Tanh {
                width: boundary(w)?,
            },
        })
    }

    /// `[controller.observer]`: required by the DOB laws, not allowed for `smc`.
    fn observer<const N: usize>(
        &self,
        labels: &Labels,
        inertia0: &Matrix<N>,
    ) -> Result<Option<Matrix<N>>, ScenarioError> {
        match (self.kind, &self.observer) {
            (ControllerKind::Smc, Some(_)) => Err(invalid(
                "controller.observer",
                "only used with kind = \"smc-dob\" or \"robust-smc-dob\"; remove the section or change controller.kind",
            )),
            (ControllerKind::Smc, None) => Ok(None),
            (ControllerKind::SmcDob | ControllerKind::RobustSmcDob, None) => Err(invalid(
                "controller.observer",
                format!(
                    "required with kind = \"{}\": give x = [{} numbers] (X of eqs. 12-13) or x_inverse_inertia_s",
                    self.kind.as_str(),
                    N * N
                ),
            )),
            (ControllerKind::SmcDob | ControllerKind::RobustSmcDob, Some(obs)) => {
                Some(obs.check(labels, inertia0)).transpose()
            }
        }
    }

    /// `reaching_gain` and `[controller.reference]`: the robust law's, an error elsewhere.
    #[allow(clippy::type_complexity)]
    fn robust<const N: usize>(
        &self,
        labels: &Labels,
    ) -> Result<(Option<Vector<N>>, Option<ReferenceShaping>), ScenarioError> {
        if self.kind != ControllerKind::RobustSmcDob {
            refuse_present(
                &[
                    (self.reaching_gain.is_some(), "controller.reaching_gain"),
                    (self.reference.is_some(), "controller.reference"),
                ],
                "only used with kind = \"robust-smc-dob\"; remove it or change controller.kind",
            )?;
            return Ok((None, None));
        }
        let k = self.reaching_gain.as_ref().ok_or_else(|| {
            invalid(
                "controller.reaching_gain",
                "required with kind = \"robust-smc-dob\": give the diagonal of K, one entry per joint",
            )
        })?;
        let reaching_gain =
            check_vector(labels, "controller.reaching_gain", k, ranges::REACHING_GAIN)?;
        let shaping = self
            .reference
            .as_ref()
            .map_or(Ok(defaults::REFERENCE), |r| r.check(labels))?;
        Ok((Some(reaching_gain), Some(shaping)))
    }
}

impl ReferenceFile {
    /// The reference generator's bounds over [`defaults::REFERENCE`].
    fn check(&self, labels: &Labels) -> Result<ReferenceShaping, ScenarioError> {
        let d = defaults::REFERENCE;
        let field = |name: &str, value: Option<f64>, range, default| {
            check_or(
                labels,
                &format!("controller.reference.{name}"),
                value,
                range,
                default,
            )
        };
        Ok(ReferenceShaping {
            max_accel_rad_s2: field(
                "max_accel_rad_s2",
                self.max_accel_rad_s2,
                ranges::REFERENCE_MAX_ACCEL,
                d.max_accel_rad_s2,
            )?,
            min_transition_s: field(
                "min_transition_s",
                self.min_transition_s,
                ranges::REFERENCE_MIN_TRANSITION,
                d.min_transition_s,
            )?,
            jump_tolerance_rad: field(
                "jump_tolerance_rad",
                self.jump_tolerance_rad,
                ranges::REFERENCE_JUMP_RAD,
                d.jump_tolerance_rad,
            )?,
            jump_tolerance_rad_s: field(
                "jump_tolerance_rad_s",
                self.jump_tolerance_rad_s,
                ranges::REFERENCE_JUMP_RAD_S,
                d.jump_tolerance_rad_s,
            )?,
        })
    }
}

impl ObserverFile {
    /// `X`, 4 entries in `x_layout`, each bounded, invertible.
    /// `X`: the numbers of `x`, or `c M_o(q_s(0))^-1` (`inertia0` is `M_o(q_s(0))`).
    fn check<const N: usize>(
        &self,
        labels: &Labels,
        inertia0: &Matrix<N>,
    ) -> Result<Matrix<N>, ScenarioError> {
        let field = "controller.observer.x";
        let numbers = match (&self.x, self.x_inverse_inertia_s) {
            (Some(_), Some(_)) => {
                return Err(invalid(
                    "controller.observer",
                    "give x or x_inverse_inertia_s, not both",
                ));
            }
            (None, None) => {
                return Err(invalid(
                    "controller.observer",
                    format!(
                        "give x = [{} numbers] or x_inverse_inertia_s = SECONDS",
                        N * N
                    ),
                ));
            }
            (None, Some(c)) => {
                let c = check(
                    labels,
                    "controller.observer.x_inverse_inertia_s",
                    c,
                    ranges::OBSERVER_X_INVERSE_INERTIA,
                )?;
                let inverse = inertia0.try_inverse().ok_or_else(|| {
                    invalid(
                        "controller.observer.x_inverse_inertia_s",
                        "the nominal inertia at initial.q_s_rad is singular",
                    )
                })?;
                return Ok(inverse * c);
            }
            (Some(x), None) => x,
        };
        if numbers.len() != N * N {
            return Err(invalid(
                field,
                format!(
                    "has {} entries: exactly {} are needed (X is {N}x{N}, see x_layout)",
                    numbers.len(),
                    N * N
                ),
            ));
        }
        for (i, &v) in numbers.iter().enumerate() {
            check(labels, &format!("{field}[{i}]"), v, ranges::OBSERVER_X)?;
        }
        let x = match self.x_layout {
            XLayout::RowMajor => Matrix::<N>::from_row_slice(numbers),
            XLayout::ColumnMajor => Matrix::<N>::from_column_slice(numbers),
        };
        match x.try_inverse() {
            Some(inv) if inv.iter().all(|v| v.is_finite()) => Ok(x),
            _ => Err(invalid(
                field,
                format!("{numbers:?} is singular: X must be invertible (eqs. 12-13)",),
            )),
        }
    }
}
