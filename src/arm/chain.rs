//! From a URDF robot to the serial chain from `base_link` to `tip_link`.
//!
//! The moving (revolute, continuous, prismatic) joints on the path are the chain's joints,
//! base first. Each moving joint moves a *body*: its child link together with every link
//! attached to it through fixed joints (on the path or off it, recursively), merged by
//! [`RigidBody::merged_with`]. The base link's own fixed cluster is the fixed base: its mass
//! is ignored, its fixed joints still place the first moving joint. A joint origin that
//! follows fixed joints is composed with them, so the chain's joint `k` is placed directly
//! in body `k - 1`'s frame.
//!
//! Not modelled: subtrees behind a *moving* joint that is not on the path (another finger of
//! a gripper, a second arm): as in KDL's tree-to-chain extraction, they are not part of the
//! chain. On the path, floating, planar and spherical joints and mimic joints are errors.

use rt_core::{Joint as ChainJoint, JointKind, Matrix, RigidBody, Vector, rotation_from_rpy};

use super::error::{ArmError, Place};
use super::urdf::{Inertial, Joint as UrdfJoint, JointType, Robot};

/// URDF's gravity convention, m/s^2 in the base frame.
pub const URDF_GRAVITY_MPS2: [f64; 3] = [0.0, 0.0, -9.81];

/// A loaded arm whose joint count is only known at run time: what
/// [`to_chain`](Self::to_chain) turns into an `rt_core::SerialChain<N>`.
#[derive(Clone, Debug)]
pub struct ArmModel {
    /// `<robot name>`'s file or built-in name.
    pub source: String,
    /// The base and tip links the chain runs between.
    pub base_link: String,
    /// See `base_link`.
    pub tip_link: String,
    /// The moving joints' names, base first.
    pub joint_names: Vec<String>,
    /// The moving joints, base first.
    pub joints: Vec<ChainJoint>,
    /// Body `k` is moved by joint `k`.
    pub bodies: Vec<RigidBody>,
    /// Gravitational acceleration in the base frame, m/s^2.
    pub gravity_mps2: Vector<3>,
}

impl ArmModel {
    /// The number of moving joints.
    ///
    /// ```
    /// use teleop::arm::{ArmSpec, load};
    /// let arm = load(&ArmSpec { arm: "paper-2link".into(), ..ArmSpec::default() }).expect("built-in");
    /// assert_eq!(arm.dof(), 2);
    /// ```
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The rt-core model, for an `N` equal to [`dof`](Self::dof).
    ///
    /// ```
    /// use rt_core::{Dynamics, SerialChain, Vector};
    /// use teleop::arm::{ArmSpec, load};
    /// let arm = load(&ArmSpec { arm: "puma560".into(), ..ArmSpec::default() }).expect("built-in");
    /// assert!(arm.to_chain::<2>().is_err()); // it has 6 joints
    /// let chain: SerialChain<6> = arm.to_chain().expect("six joints");
    /// assert_eq!(chain.gravity(&Vector::<6>::zeros())[0], 0.0); // joint 1's axis is vertical
    /// ```
    pub fn to_chain<const N: usize>(&self) -> Result<rt_core::SerialChain<N>, ArmError> {
        if self.joints.len() != N {
            return Err(ArmError::JointCount {
                source: self.source.clone(),
                found: self.joints.len(),
                allowed: format!("{N} (the joint count this model was instantiated for)"),
            });
        }
        let joints: [ChainJoint; N] = core::array::from_fn(|k| self.joints[k]);
        let bodies: [RigidBody; N] = core::array::from_fn(|k| self.bodies[k]);
        // Joints and bodies were checked one by one while loading.
        rt_core::SerialChain::new(joints, bodies, self.gravity_mps2).map_err(|e| ArmError::Model {
            place: Place {
                source: self.source.clone(),
                line: 0,
                col: 0,
                element: "<robot>".into(),
            },
            message: e.to_string(),
        })
    }
}

/// A rigid transform: orientation (child to parent) and origin in the parent frame.
#[derive(Clone, Copy)]
struct Pose {
    rot: Matrix<3>,
    pos: Vector<3>,
}

impl Pose {
    const IDENTITY: Self = Self {
        rot: Matrix::<3>::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        pos: Vector::<3>::new(0.0, 0.0, 0.0),
    };

    fn urdf(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        Self {
            rot: rotation_from_rpy(rpy),
            pos: Vector::<3>::from(xyz),
        }
    }

    fn then(&self, child: &Self) -> Self {
        Self {
            rot: self.rot * child.rot,
            pos: self.pos + self.rot * child.pos,
        }
    }
}

/// The joints whose parent is `link`.
fn children_of<'r>(robot: &'r Robot, link: &'r str) -> impl Iterator<Item = &'r UrdfJoint> + 'r {
    robot.joints.iter().filter(move |j| j.parent == link)
}

/// The chain from `base` (default: the root link) to `tip` (default: the only leaf below
/// `base`) of `robot`, with `gravity_mps2` (default [`URDF_GRAVITY_MPS2`]).
pub(crate) fn extract(
    robot: &Robot,
    source: &str,
    base: Option<&str>,
    tip: Option<&str>,
    gravity_mps2: Option<[f64; 3]>,
) -> Result<ArmModel, ArmError> {
    let tree = Tree::new(robot)?;
    let path = tree.path(source, base, tip)?;
    let mut model = ArmModel {
        source: source.to_string(),
        base_link: path.base.clone(),
        tip_link: path.tip.clone(),
        joint_names: Vec::new(),
        joints: Vec::new(),
        bodies: Vec::new(),
        gravity_mps2: Vector::<3>::from(gravity_mps2.unwrap_or(URDF_GRAVITY_MPS2)),
    };
    if !model.gravity_mps2.iter().all(|g| g.is_finite()) {
        return Err(ArmError::InvalidGravity {
            gravity_mps2: model.gravity_mps2.into(),
        });
    }
    // The pose, in the current body's frame, of the link the next path joint hangs from.
    let mut attach = Pose::IDENTITY;
    for (step, &j) in path.joints.iter().enumerate() {
        let joint = &robot.joints[j];
        let origin = Pose::urdf(joint.xyz, joint.rpy);
        let Some(kind) = moving_kind(joint)? else {
            // Behind the first moving joint, fixed joints were folded with their body.
            if model.joints.is_empty() {
                attach = attach.then(&origin);
            }
            continue;
        };
        let chain_joint = placed_joint(joint, kind, attach.then(&origin), model.joints.len())?;
        let next_moving_parent = path.joints[step + 1..]
            .iter()
            .map(|&k| &robot.joints[k])
            .find(|k| k.kind != JointType::Fixed)
            .map(|k| k.parent.as_str());
        let (body, next_attach) = tree.body(joint, next_moving_parent)?;
        attach = next_attach;
        model.joint_names.push(joint.name.clone());
        model.joints.push(chain_joint);
        model.bodies.push(body);
    }
    if model.joints.is_empty() {
        return Err(no_path(
            source,
            &path.base,
            &path.tip,
            "the path has no moving joint".into(),
        ));
    }
    Ok(model)
}

/// The [`ArmError::NoPath`] for the chain from `base` to `tip` of `source`.
fn no_path(source: &str, base: &str, tip: &str, reason: String) -> ArmError {
    ArmError::NoPath {
        source: source.to_string(),
        base: base.to_string(),
        tip: tip.to_string(),
        reason,
    }
}

/// A robot whose joints were checked to form a tree: every joint names links of the robot,
/// and every link has at most one parent joint.
struct Tree<'r> {
    robot: &'r Robot,
    /// The joint above each link (by index into `robot.links`), `None` for a root.
    parent_joint: Vec<Option<usize>>,
}

/// The joints from a base link to a tip link, base first (indices into `robot.joints`).
struct Path {
    base: String,
    tip: String,
    joints: Vec<usize>,
}

impl<'r> Tree<'r> {
    /// Checks that `robot`'s joints join its links into a tree.
    fn new(robot: &'r Robot) -> Result<Self, ArmError> {
        let link_index = |name: &str| robot.links.iter().position(|l| l.name == name);
        for joint in &robot.joints {
            for (role, name) in [("parent", &joint.parent), ("child", &joint.child)] {
                if link_index(name).is_none() {
                    return Err(ArmError::Element {
                        place: joint.place.clone(),
                        message: format!("{role} link \"{name}\" is not a <link> of this robot"),
                    });
                }
            }
        }
        // Two joints above one link would be a closed chain.
        let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
        for (j, joint) in robot.joints.iter().enumerate() {
            let c = link_index(&joint.child).expect("checked above");
            if let Some(first) = parent_joint[c] {
                return Err(ArmError::UnsupportedJoint {
                    place: joint.place.clone(),
                    message: format!(
                        "link \"{}\" is already the child of joint \"{}\": a closed chain \
                         (a link has one parent in URDF)",
                        joint.child, robot.joints[first].name
                    ),
                });
            }
            parent_joint[c] = Some(j);
        }
        Ok(Self {
            robot,
            parent_joint,
        })
    }

    /// The index of the link called `name`; every joint's links have one ([`Tree::new`]).
    fn link_index(&self, name: &str) -> Option<usize> {
        self.robot.links.iter().position(|l| l.name == name)
    }

    /// The path from `base` (default: the only root) to `tip` (default: the only leaf below
    /// `base`).
    fn path(&self, source: &str, base: Option<&str>, tip: Option<&str>) -> Result<Path, ArmError> {
        let base = match base {
            Some(b) => b.to_string(),
            None => self.only_root(source, tip)?,
        };
        let base_index = self.link_index(&base).ok_or_else(|| {
            no_path(
                source,
                &base,
                tip.unwrap_or("?"),
                format!("there is no link \"{base}\""),
            )
        })?;
        let tip = match tip {
            Some(t) => t.to_string(),
            None => self.only_leaf(source, &base)?,
        };
        let tip_index = self
            .link_index(&tip)
            .ok_or_else(|| no_path(source, &base, &tip, format!("there is no link \"{tip}\"")))?;
        // Walk up from tip to base.
        let mut joints = Vec::new();
        let mut at = tip_index;
        while at != base_index {
            let Some(j) = self.parent_joint[at] else {
                return Err(no_path(
                    source,
                    &base,
                    &tip,
                    format!(
                        "\"{base}\" is not an ancestor of \"{tip}\" (walking up from the tip ends at root \"{}\")",
                        self.robot.links[at].name
                    ),
                ));
            };
            joints.push(j);
            at = self
                .link_index(&self.robot.joints[j].parent)
                .expect("checked in Tree::new");
        }
        joints.reverse();
        Ok(Path { base, tip, joints })
    }

    /// The default base link: the robot's only root (`tip` only names the error's chain).
    fn only_root(&self, source: &str, tip: Option<&str>) -> Result<String, ArmError> {
        let roots: Vec<&str> = self
            .robot
            .links
            .iter()
            .zip(&self.parent_joint)
            .filter(|(_, p)| p.is_none())
            .map(|(l, _)| l.name.as_str())
            .collect();
        match roots.as_slice() {
            [one] => Ok(one.to_string()),
            _ => Err(no_path(
                source,
                "?",
                tip.unwrap_or("?"),
                format!(
                    "the robot has {} root links ({}); name one with --base-link",
                    roots.len(),
                    roots.join(", ")
                ),
            )),
        }
    }

    /// The default tip link: the only leaf of the tree below `base`.
    fn only_leaf(&self, source: &str, base: &str) -> Result<String, ArmError> {
        let mut leaves = Vec::new();
        let mut stack = vec![base.to_string()];
        while let Some(l) = stack.pop() {
            let kids: Vec<String> = children_of(self.robot, &l)
                .map(|j| j.child.clone())
                .collect();
            if kids.is_empty() {
                leaves.push(l);
            }
            stack.extend(kids);
        }
        match leaves.as_slice() {
            [one] => Ok(one.clone()),
            _ => Err(no_path(
                source,
                base,
                "?",
                format!(
                    "the tree below it has {} leaves ({}); name one with --tip-link",
                    leaves.len(),
                    leaves.join(", ")
                ),
            )),
        }
    }

    /// The body moved by `joint`: its child link and every link fixed to it, merged in the
    /// child link's frame; and the pose in that frame of `next_moving_parent` (the link the
    /// next moving joint of the path hangs from; identity when there is none).
    fn body(
        &self,
        joint: &UrdfJoint,
        next_moving_parent: Option<&str>,
    ) -> Result<(RigidBody, Pose), ArmError> {
        let child = self.link_index(&joint.child).expect("checked in Tree::new");
        let mut body: Option<RigidBody> = None;
        let mut stack = vec![(child, Pose::IDENTITY)];
        let mut attach = Pose::IDENTITY;
        while let Some((l, pose)) = stack.pop() {
            let link = &self.robot.links[l];
            if Some(link.name.as_str()) == next_moving_parent {
                attach = pose;
            }
            if let Some(inertial) = &link.inertial {
                let rb = link_body(inertial)?;
                body = Some(match body {
                    None if pose.rot == Pose::IDENTITY.rot && pose.pos == Pose::IDENTITY.pos => rb,
                    None => RigidBody::point_mass(0.0, Vector::<3>::zeros())
                        .merged_with(&rb, &pose.rot, &pose.pos),
                    Some(b) => b.merged_with(&rb, &pose.rot, &pose.pos),
                });
            }
            for fixed in children_of(self.robot, &link.name).filter(|k| k.kind == JointType::Fixed)
            {
                let c = self.link_index(&fixed.child).expect("checked in Tree::new");
                stack.push((c, pose.then(&Pose::urdf(fixed.xyz, fixed.rpy))));
            }
        }
        let body = body.ok_or_else(|| ArmError::MissingInertial {
            place: self.robot.links[child].place.clone(),
            joint: joint.name.clone(),
        })?;
        Ok((body, attach))
    }
}

/// The chain joint kind of a path joint; `None` for a fixed joint. Floating, planar and
/// spherical joints and mimic joints are errors.
fn moving_kind(joint: &UrdfJoint) -> Result<Option<JointKind>, ArmError> {
    let kind = match joint.kind {
        JointType::Fixed => return Ok(None),
        JointType::Revolute | JointType::Continuous => JointKind::Revolute,
        JointType::Prismatic => JointKind::Prismatic,
        other => {
            return Err(ArmError::UnsupportedJoint {
                place: joint.place.clone(),
                message: format!(
                    "joint type {other:?} is not supported: a serial chain has revolute, \
                     continuous, prismatic and fixed joints"
                )
                .to_lowercase(),
            });
        }
    };
    if let Some(m) = &joint.mimic {
        return Err(ArmError::UnsupportedJoint {
            place: joint.place.clone(),
            message: format!(
                "a mimic joint (of \"{m}\") is not supported: every joint of the chain \
                 must be actuated independently"
            ),
        });
    }
    Ok(Some(kind))
}

/// The chain's joint `index`, of `kind`, placed at `placed` in the previous body's frame,
/// with `joint`'s axis normalised; checked by `rt_core::Joint::validate`.
fn placed_joint(
    joint: &UrdfJoint,
    kind: JointKind,
    placed: Pose,
    index: usize,
) -> Result<ChainJoint, ArmError> {
    let chain_joint = ChainJoint {
        kind,
        origin_rotation: placed.rot,
        origin_translation_m: placed.pos,
        axis: {
            let a = Vector::<3>::from(joint.axis);
            let n = a.norm();
            if n > 0.0 { a / n } else { a }
        },
    };
    chain_joint.validate(index).map_err(|e| ArmError::Model {
        place: joint.place.clone(),
        message: format!("{e} (an <axis xyz> must be non-zero)"),
    })?;
    Ok(chain_joint)
}

/// A link's `<inertial>` as a rigid body in the link frame, with its mass and inertia
/// checked.
fn link_body(inertial: &Inertial) -> Result<RigidBody, ArmError> {
    let rb = RigidBody::new(inertial.mass_kg, inertial.com_m, inertial.inertia_com_kgm2);
    if !inertial.mass_kg.is_finite() || inertial.mass_kg < 0.0 {
        return Err(ArmError::NegativeMass {
            place: inertial.mass_place.clone(),
            value_kg: inertial.mass_kg,
        });
    }
    rb.validate(0).map_err(|e| ArmError::BadInertia {
        place: inertial.inertia_place.clone(),
        reason: match e {
            rt_core::CoreError::InvalidInertia { reason, .. } => reason.to_string(),
            other => other.to_string(),
        },
    })?;
    Ok(rb)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::urdf::parse;
    use rt_core::Dynamics;

    const SPLIT: &str = r#"<robot name="split">
      <link name="base"/>
      <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
        <origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 0.5"/><axis xyz="0 1 1"/></joint>
      <link name="a"><inertial><origin xyz="0.1 0 0" rpy="0.2 0.1 0"/><mass value="2"/>
        <inertia ixx="0.1" ixy="0.01" ixz="0" iyy="0.2" iyz="0" izz="0.3"/></inertial></link>
      <joint name="weld" type="fixed"><parent link="a"/><child link="a2"/>
        <origin xyz="0.4 0 0.1" rpy="0 0.7 0"/></joint>
      <link name="a2"><inertial><origin xyz="0 0.1 0" rpy="0 0 0.4"/><mass value="1.5"/>
        <inertia ixx="0.05" ixy="0" ixz="0.002" iyy="0.04" iyz="0" izz="0.03"/></inertial></link>
      <joint name="j2" type="prismatic"><parent link="a2"/><child link="b"/>
        <origin xyz="0 0 0.2" rpy="0.1 0.2 0.3"/><axis xyz="1 0 0"/></joint>
      <link name="b"><inertial><mass value="1"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
    </robot>"#;

    #[test]
    fn links_fixed_off_the_path_are_folded_and_moving_branches_are_not() {
        // A camera welded to link a (off the path) adds its mass to body 0; a finger behind
        // a moving joint off the path is not part of the chain; the base's own fixed links
        // are the fixed base.
        let text = SPLIT.replace(
            "</robot>",
            r#"<joint name="cam_mount" type="fixed"><parent link="a"/><child link="cam"/>
                 <origin xyz="0 0.3 0"/></joint>
               <link name="cam"><inertial><mass value="0.25"/>
                 <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
               <joint name="finger" type="revolute"><parent link="a"/><child link="f"/></joint>
               <link name="f"><inertial><mass value="9"/>
                 <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
               <joint name="pedestal" type="fixed"><parent link="base"/><child link="ped"/></joint>
               <link name="ped"><inertial><mass value="50"/>
                 <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
             </robot>"#,
        );
        let robot = parse(&text, "branches").expect("parses");
        let model = extract(&robot, "branches", None, Some("b"), None).expect("chain to b");
        assert_eq!(model.joint_names, ["j1", "j2"]);
        assert_eq!(model.bodies[0].mass_kg, 2.0 + 1.5 + 0.25);
        assert_eq!(model.bodies[1].mass_kg, 1.0);
        // Without --tip-link there are several leaves: the error lists them.
        let err = extract(&robot, "branches", None, None, None)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("leaves") && err.contains("--tip-link"),
            "{err}"
        );
    }

    #[test]
    fn a_fixed_joint_folds_into_the_same_dynamics_as_one_merged_link() {
        // Folding is exact up to rounding: compare the folded model against rt-core built by
        // hand, where link a2's inertial is moved into a's frame by the fixed joint's pose.
        let model = extract(
            &parse(SPLIT, "split").expect("parses"),
            "split",
            None,
            None,
            None,
        )
        .expect("chain");
        assert_eq!(model.joint_names, ["j1", "j2"]);
        let chain = model.to_chain::<2>().expect("2 joints");
        let weld = Pose::urdf([0.4, 0.0, 0.1], [0.0, 0.7, 0.0]);
        let r = |rpy| rotation_from_rpy(rpy);
        let i_a = Matrix::<3>::new(0.1, 0.01, 0.0, 0.01, 0.2, 0.0, 0.0, 0.0, 0.3);
        let i_a2 = Matrix::<3>::new(0.05, 0.0, 0.002, 0.0, 0.04, 0.0, 0.002, 0.0, 0.03);
        let a = RigidBody::new(
            2.0,
            Vector::<3>::new(0.1, 0.0, 0.0),
            r([0.2, 0.1, 0.0]) * i_a * r([0.2, 0.1, 0.0]).transpose(),
        );
        let a2 = RigidBody::new(
            1.5,
            Vector::<3>::new(0.0, 0.1, 0.0),
            r([0.0, 0.0, 0.4]) * i_a2 * r([0.0, 0.0, 0.4]).transpose(),
        );
        let j2 = weld.then(&Pose::urdf([0.0, 0.0, 0.2], [0.1, 0.2, 0.3]));
        let by_hand = rt_core::SerialChain::new(
            [
                ChainJoint::from_urdf_origin(
                    JointKind::Revolute,
                    [0.1, 0.2, 0.3],
                    [0.3, -0.2, 0.5],
                    [0.0, 1.0, 1.0],
                ),
                ChainJoint {
                    kind: JointKind::Prismatic,
                    origin_rotation: j2.rot,
                    origin_translation_m: j2.pos,
                    axis: Vector::<3>::x(),
                },
            ],
            [
                a.merged_with(&a2, &weld.rot, &weld.pos),
                RigidBody::new(1.0, Vector::<3>::zeros(), Matrix::<3>::identity() * 0.01),
            ],
            Vector::<3>::new(0.0, 0.0, -9.81),
        )
        .expect("valid");
        for q in [[0.0, 0.0], [0.4, -0.3], [2.0, 0.5]] {
            let q = rt_core::Vector::<2>::from(q);
            let qd = rt_core::Vector::<2>::new(0.7, -1.1);
            assert!((chain.inertia(&q) - by_hand.inertia(&q)).norm() < 1e-14);
            assert!((chain.coriolis(&q, &qd) - by_hand.coriolis(&q, &qd)).norm() < 1e-14);
            assert!((chain.gravity(&q) - by_hand.gravity(&q)).norm() < 1e-13);
        }
    }
}
