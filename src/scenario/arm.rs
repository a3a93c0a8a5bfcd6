//! `[arm]`: the arm a scenario runs. Either a URDF arm (`builtin = "NAME"` or `urdf =
//! "FILE"`, a path relative to the scenario file, with the chain's `base_link` and
//! `tip_link`, `gravity_mps2` and the true arm's `true_mass_scale`), or, when neither is
//! given, the paper's two-link arm: `[arm.nominal]` and `[arm.true]`, field by field over
//! their defaults.

use std::fmt::Debug;
use std::path::{Path, PathBuf};

use rt_core::{Dynamics, RigidBody, SerialChain, TwoLinkArm};

use super::check::{Labels, Range, check, check_or, invalid, refuse_present};
use super::schema::{ArmFile, ArmsFile};
use super::{ArmPair, ScenarioError, defaults, ranges};
use crate::arm::{ArmModel, ArmSpec, BUILTIN_ARMS};

/// A dynamics model a scenario runs on: the paper's [`TwoLinkArm`] (`N = 2`) or a
/// [`SerialChain`] from URDF.
pub trait ArmDynamics<const N: usize>: Dynamics<N> + Copy + Debug + Send + Sync + 'static {
    /// The paper's two-link arm, if this is it: the tissue contacts and the surgeon's
    /// master arm are written for its planar kinematics, and only run with it.
    fn paper_arm(&self) -> Option<TwoLinkArm>;
}

impl ArmDynamics<2> for TwoLinkArm {
    fn paper_arm(&self) -> Option<TwoLinkArm> {
        Some(*self)
    }
}

impl<const N: usize> ArmDynamics<N> for SerialChain<N> {
    fn paper_arm(&self) -> Option<TwoLinkArm> {
        None
    }
}

/// The arm of `[arm]`, before the run's joint count is fixed.
pub(super) enum ArmChoice {
    /// The paper's two-link arm, nominal and true.
    Paper {
        nominal: TwoLinkArm,
        truth: TwoLinkArm,
    },
    /// A URDF arm: its name (built-in or file), the nominal model and the true one.
    Urdf {
        name: String,
        nominal: Box<ArmModel>,
        truth: Box<ArmModel>,
    },
}

impl ArmChoice {
    /// The arm's joint count.
    pub(super) fn joints(&self) -> usize {
        match self {
            Self::Paper { .. } => super::JOINTS,
            Self::Urdf { nominal, .. } => nominal.dof(),
        }
    }

    /// The nominal and the true `SerialChain<N>` of a URDF arm with `N` joints, named.
    pub(super) fn chains<const N: usize>(&self) -> Result<ArmPair<SerialChain<N>>, ScenarioError> {
        let chain = |m: &ArmModel| m.to_chain::<N>().map_err(|e| invalid("arm", e.to_string()));
        match self {
            Self::Urdf { nominal, truth, .. } => Ok(ArmPair {
                name: self.name(),
                nominal: chain(nominal)?,
                truth: chain(truth)?,
            }),
            Self::Paper { .. } => Err(invalid("arm", "the paper's arm is not a URDF chain")),
        }
    }

    /// How the summary names the arm: `paper-2link` or the built-in's name or file.
    pub(super) fn name(&self) -> String {
        match self {
            Self::Paper { .. } => "paper-2link".to_string(),
            Self::Urdf { name, .. } => name.clone(),
        }
    }
}

impl ArmsFile {
    /// The arm this section names; a `urdf` path is relative to `base_dir`.
    pub(super) fn resolve(
        &self,
        labels: &Labels,
        base_dir: Option<&Path>,
    ) -> Result<ArmChoice, ScenarioError> {
        let (arm, name) = match (&self.builtin, &self.urdf) {
            (Some(_), Some(_)) => {
                return Err(invalid(
                    "arm",
                    "give builtin or urdf, not both (builtin names a shipped arm, urdf a file)",
                ));
            }
            (None, None) => return self.paper(labels),
            (Some(b), None) => {
                if crate::arm::builtin(b).is_none() {
                    return Err(invalid(
                        "arm.builtin",
                        format!(
                            "unknown arm {b:?}: the built-in arms are {}",
                            builtin_list()
                        ),
                    ));
                }
                (b.clone(), b.clone())
            }
            (None, Some(file)) => {
                let path = match base_dir {
                    Some(dir) if Path::new(file).is_relative() => dir.join(file),
                    _ => PathBuf::from(file),
                };
                (path.display().to_string(), file.clone())
            }
        };
        refuse_present(
            &[
                (self.nominal.is_some(), "arm.nominal"),
                (self.true_arm.is_some(), "arm.true"),
            ],
            "is the paper's two-link arm: not used with arm.builtin or arm.urdf (the true URDF arm is arm.true_mass_scale)",
        )?;
        let gravity = match &self.gravity_mps2 {
            Some(g) => Some(gravity(labels, g)?),
            None => Some(defaults::URDF_GRAVITY_MPS2),
        };
        let spec = ArmSpec {
            arm,
            base_link: self.base_link.clone(),
            tip_link: self.tip_link.clone(),
            gravity_mps2: gravity,
        };
        let field = if self.urdf.is_some() {
            "arm.urdf"
        } else {
            "arm.builtin"
        };
        let nominal = crate::arm::load(&spec).map_err(|e| invalid(field, e.to_string()))?;
        if !ranges::URDF_JOINTS.contains(&nominal.dof()) {
            return Err(invalid(
                field,
                format!(
                    "{name} has {} moving joints between {:?} and {:?}: a URDF arm runs with {:?} joints (the 2-joint arm is the paper's: leave arm.builtin and arm.urdf out)",
                    nominal.dof(),
                    nominal.base_link,
                    nominal.tip_link,
                    ranges::URDF_JOINTS
                ),
            ));
        }
        let scale = check_or(
            labels,
            "arm.true_mass_scale",
            self.true_mass_scale,
            ranges::ARM_TRUE_MASS_SCALE,
            defaults::TRUE_MASS_SCALE,
        )?;
        let mut truth = nominal.clone();
        for b in &mut truth.bodies {
            *b = RigidBody::new(b.mass_kg * scale, b.com_m, b.inertia_com_kgm2 * scale);
        }
        Ok(ArmChoice::Urdf {
            name,
            nominal: Box::new(nominal),
            truth: Box::new(truth),
        })
    }

    /// The paper's arm; the URDF fields must be absent.
    fn paper(&self, labels: &Labels) -> Result<ArmChoice, ScenarioError> {
        refuse_present(
            &[
                (self.base_link.is_some(), "arm.base_link"),
                (self.tip_link.is_some(), "arm.tip_link"),
                (self.gravity_mps2.is_some(), "arm.gravity_mps2"),
                (self.true_mass_scale.is_some(), "arm.true_mass_scale"),
            ],
            "only used with arm.builtin or arm.urdf (the paper's arm is [arm.nominal] and [arm.true])",
        )?;
        let empty = ArmFile::default();
        let nominal = self.nominal.as_ref().unwrap_or(&empty).check(
            labels,
            "arm.nominal",
            &defaults::ARM_NOMINAL,
        )?;
        let truth = self
            .true_arm
            .as_ref()
            .unwrap_or(&empty)
            .check(labels, "arm.true", &nominal)?;
        Ok(ArmChoice::Paper { nominal, truth })
    }
}

/// `arm.gravity_mps2`: three components in the base frame.
fn gravity(labels: &Labels, g: &[f64]) -> Result<[f64; 3], ScenarioError> {
    if g.len() != 3 {
        return Err(invalid(
            "arm.gravity_mps2",
            format!(
                "has {} entries: exactly 3 are needed (x, y, z in the base frame)",
                g.len()
            ),
        ));
    }
    let mut out = [0.0; 3];
    for (i, v) in g.iter().enumerate() {
        out[i] = check(
            labels,
            &format!("arm.gravity_mps2[{i}]"),
            *v,
            ranges::ARM_GRAVITY_COMPONENT,
        )?;
    }
    Ok(out)
}

/// `paper-2link, puma560`.
fn builtin_list() -> String {
    BUILTIN_ARMS
        .iter()
        .map(|a| a.name)
        .collect::<Vec<_>>()
        .join(", ")
}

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
