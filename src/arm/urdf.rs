//! The part of a URDF file that dynamics needs, read with `roxmltree`: links with their
//! `<inertial>`, joints with their type, parent, child, `<origin>`, `<axis>` and `<mimic>`.
//! Visuals, collisions, limits, transmissions and gazebo tags are skipped.
//!
//! URDF defaults apply: a missing `<origin>` (or `xyz`, `rpy`) is zero, a missing `<axis>` is
//! `1 0 0`. What the URDF specification requires (`name`, `type`, `<parent link>`,
//! `<child link>`, `<mass value>`, the six `<inertia>` attributes) is an error when missing.

use rt_core::{Matrix, Vector, rotation_from_rpy};

use super::error::{ArmError, Place};

/// A `<link>`.
#[derive(Clone, Debug)]
pub(crate) struct Link {
    pub name: String,
    pub place: Place,
    pub inertial: Option<Inertial>,
}

/// An `<inertial>`, turned into the link frame: centre of mass and inertia about it.
#[derive(Clone, Debug)]
pub(crate) struct Inertial {
    pub mass_kg: f64,
    pub com_m: Vector<3>,
    /// `R I R^T`, with `R` the inertial `<origin rpy>`.
    pub inertia_com_kgm2: Matrix<3>,
    pub mass_place: Place,
    pub inertia_place: Place,
}

/// What a `<joint type>` is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum JointType {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
    Floating,
    Planar,
    Spherical,
}

/// A `<joint>`.
#[derive(Clone, Debug)]
pub(crate) struct Joint {
    pub name: String,
    pub place: Place,
    pub kind: JointType,
    pub parent: String,
    pub child: String,
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
    pub axis: [f64; 3],
    /// `<mimic joint="...">`, if present.
    pub mimic: Option<String>,
}

/// The links and joints of a `<robot>`, in file order.
#[derive(Clone, Debug)]
pub(crate) struct Robot {
    pub links: Vec<Link>,
    pub joints: Vec<Joint>,
}

struct Reader<'a, 'input> {
    doc: &'a roxmltree::Document<'input>,
    source: &'a str,
}

impl<'a, 'input> Reader<'a, 'input> {
    fn place(&self, node: roxmltree::Node<'_, '_>) -> Place {
        let pos = self.doc.text_pos_at(node.range().start);
        let tag = node.tag_name().name();
        let element = match node.attribute("name") {
            Some(name) => format!("<{tag} name=\"{name}\">"),
            None => format!("<{tag}>"),
        };
        Place {
            source: self.source.to_string(),
            line: pos.row,
            col: pos.col,
            element,
        }
    }

    fn error(&self, node: roxmltree::Node<'_, '_>, message: impl Into<String>) -> ArmError {
        ArmError::Element {
            place: self.place(node),
            message: message.into(),
        }
    }

    fn required<'n>(
        &self,
        node: roxmltree::Node<'n, 'input>,
        attribute: &str,
    ) -> Result<&'n str, ArmError> {
        node.attribute(attribute)
            .ok_or_else(|| self.error(node, format!("missing attribute \"{attribute}\"")))
    }

    fn number(
        &self,
        node: roxmltree::Node<'_, '_>,
        attribute: &str,
        text: &str,
    ) -> Result<f64, ArmError> {
        match text.trim().parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(self.error(
                node,
                format!("{attribute}=\"{text}\": expected a finite number"),
            )),
        }
    }

    /// An attribute of three numbers (`xyz`, `rpy`), or `default` when absent.
    fn triple(
        &self,
        node: roxmltree::Node<'_, '_>,
        attribute: &str,
        default: [f64; 3],
    ) -> Result<[f64; 3], ArmError> {
        let Some(text) = node.attribute(attribute) else {
            return Ok(default);
        };
        let parts: Vec<&str> = text.split_whitespace().collect();
        if parts.len() != 3 {
            return Err(self.error(
                node,
                format!("{attribute}=\"{text}\": expected three numbers separated by spaces"),
            ));
        }
        let mut out = [0.0; 3];
        for (o, p) in out.iter_mut().zip(&parts) {
            *o = self.number(node, attribute, p)?;
        }
        Ok(out)
    }

    /// `<origin xyz rpy>` of `node`, zero when absent.
    fn origin(&self, node: roxmltree::Node<'_, '_>) -> Result<([f64; 3], [f64; 3]), ArmError> {
        match child(node, "origin") {
            Some(o) => Ok((
                self.triple(o, "xyz", [0.0; 3])?,
                self.triple(o, "rpy", [0.0; 3])?,
            )),
            None => Ok(([0.0; 3], [0.0; 3])),
        }
    }

    fn link(&self, node: roxmltree::Node<'_, 'input>) -> Result<Link, ArmError> {
        let name = self.required(node, "name")?.to_string();
        let inertial = match child(node, "inertial") {
            Some(i) => Some(self.inertial(i)?),
            None => None,
        };
        Ok(Link {
            name,
            place: self.place(node),
            inertial,
        })
    }

    fn inertial(&self, node: roxmltree::Node<'_, 'input>) -> Result<Inertial, ArmError> {
        let (xyz, rpy) = self.origin(node)?;
        let mass =
            child(node, "mass").ok_or_else(|| self.error(node, "missing <mass value=\"...\"/>"))?;
        let mass_kg = self.number(mass, "value", self.required(mass, "value")?)?;
        let inertia = child(node, "inertia").ok_or_else(|| {
            self.error(
                node,
                "missing <inertia ixx=... ixy=... ixz=... iyy=... iyz=... izz=.../>",
            )
        })?;
        let mut v = [0.0; 6];
        for (slot, key) in v.iter_mut().zip(["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]) {
            *slot = self.number(inertia, key, self.required(inertia, key)?)?;
        }
        let [ixx, ixy, ixz, iyy, iyz, izz] = v;
        let in_inertial_frame = Matrix::<3>::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
        let r = rotation_from_rpy(rpy);
        Ok(Inertial {
            mass_kg,
            com_m: Vector::<3>::from(xyz),
            inertia_com_kgm2: r * in_inertial_frame * r.transpose(),
            mass_place: self.place(mass),
            inertia_place: self.place(inertia),
        })
    }

    fn joint(&self, node: roxmltree::Node<'_, 'input>) -> Result<Joint, ArmError> {
        let name = self.required(node, "name")?.to_string();
        let kind = match self.required(node, "type")? {
            "revolute" => JointType::Revolute,
            "continuous" => JointType::Continuous,
            "prismatic" => JointType::Prismatic,
            "fixed" => JointType::Fixed,
            "floating" => JointType::Floating,
            "planar" => JointType::Planar,
            "spherical" => JointType::Spherical,
            other => {
                return Err(ArmError::UnsupportedJoint {
                    place: self.place(node),
                    message: format!(
                        "unknown joint type \"{other}\": URDF has revolute, continuous, \
                         prismatic, fixed, floating and planar"
                    ),
                });
            }
        };
        let link_of = |tag: &str| -> Result<String, ArmError> {
            let c = child(node, tag)
                .ok_or_else(|| self.error(node, format!("missing <{tag} link=\"...\"/>")))?;
            Ok(self.required(c, "link")?.to_string())
        };
        let (xyz, rpy) = self.origin(node)?;
        let axis = match child(node, "axis") {
            Some(a) => self.triple(a, "xyz", [1.0, 0.0, 0.0])?,
            None => [1.0, 0.0, 0.0],
        };
        let mimic = match child(node, "mimic") {
            Some(m) => Some(self.required(m, "joint")?.to_string()),
            None => None,
        };
        Ok(Joint {
            name,
            place: self.place(node),
            kind,
            parent: link_of("parent")?,
            child: link_of("child")?,
            xyz,
            rpy,
            axis,
            mimic,
        })
    }
}

fn child<'a, 'input>(
    node: roxmltree::Node<'a, 'input>,
    tag: &str,
) -> Option<roxmltree::Node<'a, 'input>> {
    node.children().find(|c| c.has_tag_name(tag))
}

/// Parses URDF `text`; `source` names it in errors.
pub(crate) fn parse(text: &str, source: &str) -> Result<Robot, ArmError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| ArmError::Xml {
        source: source.to_string(),
        message: e.to_string(),
    })?;
    let reader = Reader { doc: &doc, source };
    let root = doc.root_element();
    if !root.has_tag_name("robot") {
        return Err(reader.error(root, "the root element must be <robot>"));
    }
    let mut robot = Robot {
        links: Vec::new(),
        joints: Vec::new(),
    };
    for node in root.children().filter(|n| n.is_element()) {
        match node.tag_name().name() {
            "link" => robot.links.push(reader.link(node)?),
            "joint" => robot.joints.push(reader.joint(node)?),
            _ => {}
        }
    }
    for (i, link) in robot.links.iter().enumerate() {
        if robot.links[..i].iter().any(|l| l.name == link.name) {
            return Err(ArmError::Element {
                place: link.place.clone(),
                message: "a second link of this name: link names must be unique".into(),
            });
        }
    }
    Ok(robot)
}
