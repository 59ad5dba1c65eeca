//! The robot description read from a URDF: a validated tree of links and joints.

use crate::error::ModelError;
use crate::spatial::{Transform, Vec3, norm, scale};

/// The URDF of Pepper written by this project (`data/pepper.urdf`), embedded.
pub const PEPPER_URDF: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/pepper.urdf"
));

/// Source name used in errors for the embedded URDF.
pub const BUILTIN_SOURCE: &str = "<built-in data/pepper.urdf>";

/// How a joint moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rigid.
    Fixed,
    /// Rotation about the axis within limits.
    Revolute,
    /// Rotation about the axis without limits (wheels).
    Continuous,
}

/// A link with its inertial properties.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkInfo {
    /// Link name.
    pub name: String,
    /// Mass (kg).
    pub mass_kg: f64,
    /// Centre of mass in the link frame (m).
    pub com_m: Vec3,
    /// Inertia about the CoM in the inertial frame: ixx, iyy, izz, ixy, ixz, iyz (kg m²).
    pub inertia_kg_m2: [f64; 6],
    /// Radius of the first sphere or cylinder collision shape, if any (m).
    pub collision_radius_m: Option<f64>,
}

/// A joint between two links.
#[derive(Clone, Debug, PartialEq)]
pub struct JointInfo {
    /// Joint name.
    pub name: String,
    /// Joint type.
    pub kind: JointKind,
    /// Index of the parent link in [`RobotDescription::links`].
    pub parent: usize,
    /// Index of the child link.
    pub child: usize,
    /// Joint frame in the parent link frame.
    pub origin: Transform,
    /// Unit rotation axis in the joint frame (irrelevant for fixed joints).
    pub axis: Vec3,
    /// Lower position limit (rad; `-inf` for continuous).
    pub lower_rad: f64,
    /// Upper position limit (rad; `+inf` for continuous).
    pub upper_rad: f64,
    /// Velocity limit (rad/s).
    pub velocity_rad_s: f64,
    /// Effort limit (N m).
    pub effort_n_m: f64,
}

/// A validated kinematic tree.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotDescription {
    /// Where it was read from (file name or `<built-in ...>`), used in errors.
    pub source_name: String,
    /// The URDF's robot name.
    pub robot_name: String,
    /// All links.
    pub links: Vec<LinkInfo>,
    /// All joints.
    pub joints: Vec<JointInfo>,
    /// Index of the root link.
    pub root: usize,
    /// For each link, the joint whose child it is (`None` for the root).
    pub parent_joint: Vec<Option<usize>>,
    /// Links in an order where every parent comes before its children.
    pub topological_order: Vec<usize>,
}

/// An error in the content of the URDF `source_name`.
fn content_error(source_name: &str, element: String, problem: String) -> ModelError {
    ModelError::UrdfContent {
        source_name: source_name.to_string(),
        element,
        problem,
    }
}

/// One link and its inertial properties, checked: mass, inertial origin and
/// inertia finite, mass and diagonal of the inertia non-negative, collision
/// shapes finite ([`check_collision`]).
fn read_link(link: &urdf_rs::Link, source_name: &str) -> Result<LinkInfo, ModelError> {
    let err = |element: String, problem: String| content_error(source_name, element, problem);
    let element = format!("link '{}'", link.name);
    let mass = link.inertial.mass.value;
    if !mass.is_finite() || mass < 0.0 {
        return Err(err(
            element,
            format!("mass {mass} kg is negative or not finite"),
        ));
    }
    let com = link.inertial.origin.xyz.0;
    let origin = &link.inertial.origin;
    for (field, v) in [("xyz", origin.xyz.0), ("rpy", origin.rpy.0)] {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(err(
                element,
                format!("inertial origin {field} {v:?} is not finite"),
            ));
        }
    }
    for (k, collision) in link.collision.iter().enumerate() {
        check_collision(collision, k).map_err(|problem| err(element.clone(), problem))?;
    }
    let i = &link.inertial.inertia;
    let inertia = [i.ixx, i.iyy, i.izz, i.ixy, i.ixz, i.iyz];
    if inertia.iter().any(|v| !v.is_finite()) || i.ixx < 0.0 || i.iyy < 0.0 || i.izz < 0.0 {
        return Err(err(
            element,
            "inertia has a negative or non-finite diagonal".into(),
        ));
    }
    let collision_radius_m = link.collision.iter().find_map(|c| match c.geometry {
        urdf_rs::Geometry::Sphere { radius } | urdf_rs::Geometry::Cylinder { radius, .. } => {
            Some(radius)
        }
        _ => None,
    });
    Ok(LinkInfo {
        name: link.name.clone(),
        mass_kg: mass,
        com_m: com,
        inertia_kg_m2: inertia,
        collision_radius_m,
    })
}

/// Collision element number `k`: a finite origin and finite, non-negative
/// sizes; the problem otherwise.
fn check_collision(collision: &urdf_rs::Collision, k: usize) -> Result<(), String> {
    let origin = &collision.origin;
    for (field, v) in [("xyz", origin.xyz.0), ("rpy", origin.rpy.0)] {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(format!("collision {k} origin {field} {v:?} is not finite"));
        }
    }
    let sizes: Vec<(&str, f64)> = match &collision.geometry {
        urdf_rs::Geometry::Sphere { radius } => vec![("radius", *radius)],
        urdf_rs::Geometry::Cylinder { radius, length }
        | urdf_rs::Geometry::Capsule { radius, length } => {
            vec![("radius", *radius), ("length", *length)]
        }
        urdf_rs::Geometry::Box { size } => size.0.iter().map(|&v| ("box size", v)).collect(),
        urdf_rs::Geometry::Mesh { scale, .. } => scale
            .iter()
            .flat_map(|s| s.0)
            .map(|v| ("mesh scale", v))
            .collect(),
    };
    match sizes.iter().find(|(_, v)| !v.is_finite() || *v < 0.0) {
        Some((field, v)) => Err(format!(
            "collision {k} {field} {v} is negative or not finite"
        )),
        None => Ok(()),
    }
}

/// Joint number `index`, checked: a supported type, links that exist, a child
/// without another parent joint (recorded in `parent_joint`), a finite
/// origin, a non-zero axis, finite ordered limits (revolute), finite
/// non-negative velocity and effort limits.
fn read_joint(
    joint: &urdf_rs::Joint,
    index: usize,
    links: &[LinkInfo],
    parent_joint: &mut [Option<usize>],
    source_name: &str,
) -> Result<JointInfo, ModelError> {
    let err = |element: String, problem: String| content_error(source_name, element, problem);
    let link_index = |name: &str| links.iter().position(|l| l.name == name);
    let element = format!("joint '{}'", joint.name);
    let kind = match joint.joint_type {
        urdf_rs::JointType::Fixed => JointKind::Fixed,
        urdf_rs::JointType::Revolute => JointKind::Revolute,
        urdf_rs::JointType::Continuous => JointKind::Continuous,
        ref other => {
            return Err(err(
                element,
                format!("joint type {other:?} is not supported (fixed, revolute, continuous)"),
            ));
        }
    };
    let parent = link_index(&joint.parent.link).ok_or_else(|| {
        err(
            element.clone(),
            format!("parent link '{}' does not exist", joint.parent.link),
        )
    })?;
    let child = link_index(&joint.child.link).ok_or_else(|| {
        err(
            element.clone(),
            format!("child link '{}' does not exist", joint.child.link),
        )
    })?;
    if parent_joint[child].is_some() {
        return Err(err(
            element,
            format!("link '{}' has two parent joints", joint.child.link),
        ));
    }
    parent_joint[child] = Some(index);
    let xyz = joint.origin.xyz.0;
    let rpy = joint.origin.rpy.0;
    if xyz.iter().chain(rpy.iter()).any(|v| !v.is_finite()) {
        return Err(err(element, "origin is not finite".into()));
    }
    let axis_raw = joint.axis.xyz.0;
    let axis_norm = norm(axis_raw);
    let axis = if kind == JointKind::Fixed {
        [1.0, 0.0, 0.0]
    } else if axis_norm.is_finite() && axis_norm > 1e-9 {
        scale(axis_raw, 1.0 / axis_norm)
    } else {
        return Err(err(element, format!("axis {axis_raw:?} has zero length")));
    };
    let (lower, upper) = match kind {
        JointKind::Revolute => (joint.limit.lower, joint.limit.upper),
        _ => (f64::NEG_INFINITY, f64::INFINITY),
    };
    if kind == JointKind::Revolute {
        for (field, v) in [("lower", lower), ("upper", upper)] {
            if !v.is_finite() {
                return Err(err(element, format!("limit {field} {v} is not finite")));
            }
        }
    }
    for (field, v) in [
        ("velocity", joint.limit.velocity),
        ("effort", joint.limit.effort),
    ] {
        if !v.is_finite() || v < 0.0 {
            return Err(err(
                element,
                format!("limit {field} {v} is negative or not finite"),
            ));
        }
    }
    if kind == JointKind::Revolute && !(lower <= upper) {
        return Err(err(
            element,
            format!("limits lower {lower} > upper {upper}"),
        ));
    }
    Ok(JointInfo {
        name: joint.name.clone(),
        kind,
        parent,
        child,
        origin: Transform::from_xyz_rpy(xyz, rpy),
        axis,
        lower_rad: lower,
        upper_rad: upper,
        velocity_rad_s: joint.limit.velocity,
        effort_n_m: joint.limit.effort,
    })
}

/// The root link (the tree must have exactly one) and an order of the
/// links with every parent before its children (checked: no cycle, no
/// disconnected link).
fn tree_order(
    links: &[LinkInfo],
    joints: &[JointInfo],
    parent_joint: &[Option<usize>],
    source_name: &str,
) -> Result<(usize, Vec<usize>), ModelError> {
    let err = |element: String, problem: String| content_error(source_name, element, problem);
    let roots: Vec<usize> = (0..links.len())
        .filter(|&l| parent_joint[l].is_none())
        .collect();
    if roots.len() != 1 {
        let names: Vec<&str> = roots.iter().map(|&r| links[r].name.as_str()).collect();
        return Err(err(
            "robot".into(),
            format!("must be one tree with one root link; roots: {names:?}"),
        ));
    }
    let root = roots[0];
    // Parents before children; a cycle leaves links unreached.
    let mut topological_order = vec![root];
    let mut k = 0;
    while k < topological_order.len() {
        let parent = topological_order[k];
        for j in joints {
            if j.parent == parent {
                topological_order.push(j.child);
            }
        }
        k += 1;
        if topological_order.len() > links.len() {
            break;
        }
    }
    if topological_order.len() != links.len() {
        return Err(err(
            "robot".into(),
            "joints form a cycle or leave links disconnected".into(),
        ));
    }
    Ok((root, topological_order))
}

impl RobotDescription {
    /// The embedded Pepper description.
    pub fn pepper() -> Result<Self, ModelError> {
        Self::from_urdf_str(PEPPER_URDF, BUILTIN_SOURCE)
    }

    /// Read a URDF file.
    pub fn from_urdf_file(path: impl AsRef<std::path::Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_urdf_str(&text, &path.display().to_string())
    }

    /// Parse URDF text; `source_name` names it in errors.
    pub fn from_urdf_str(text: &str, source_name: &str) -> Result<Self, ModelError> {
        // urdf-rs may panic on some malformed inputs deep in its XML layer;
        // catch that so the caller always gets a typed error.
        let parsed = std::panic::catch_unwind(|| urdf_rs::read_from_string(text));
        let robot = match parsed {
            Ok(Ok(robot)) => robot,
            Ok(Err(e)) => {
                return Err(ModelError::UrdfParse {
                    source_name: source_name.to_string(),
                    reason: e.to_string(),
                });
            }
            Err(_) => {
                return Err(ModelError::UrdfParse {
                    source_name: source_name.to_string(),
                    reason: "the XML parser failed on this input".to_string(),
                });
            }
        };
        Self::from_urdf(&robot, source_name)
    }

    fn content_error(&self, element: String, problem: impl Into<String>) -> ModelError {
        ModelError::UrdfContent {
            source_name: self.source_name.clone(),
            element,
            problem: problem.into(),
        }
    }

    /// Build from an already parsed urdf-rs robot.
    pub fn from_urdf(robot: &urdf_rs::Robot, source_name: &str) -> Result<Self, ModelError> {
        let err = |element: String, problem: String| content_error(source_name, element, problem);
        if robot.links.is_empty() {
            return Err(err("robot".into(), "has no links".into()));
        }
        let mut links = Vec::with_capacity(robot.links.len());
        for link in &robot.links {
            links.push(read_link(link, source_name)?);
        }
        for (i, a) in links.iter().enumerate() {
            if links[..i].iter().any(|b| b.name == a.name) {
                return Err(err(format!("link '{}'", a.name), "is defined twice".into()));
            }
        }
        let mut joints = Vec::with_capacity(robot.joints.len());
        let mut parent_joint: Vec<Option<usize>> = vec![None; links.len()];
        for joint in &robot.joints {
            let info = read_joint(joint, joints.len(), &links, &mut parent_joint, source_name)?;
            joints.push(info);
        }
        let (root, topological_order) = tree_order(&links, &joints, &parent_joint, source_name)?;
        Ok(Self {
            source_name: source_name.to_string(),
            robot_name: robot.name.clone(),
            links,
            joints,
            root,
            parent_joint,
            topological_order,
        })
    }

    /// Index of the link named `name`; the error names the setting that needed it.
    pub fn link(&self, name: &str, needed_for: &str) -> Result<usize, ModelError> {
        self.links
            .iter()
            .position(|l| l.name == name)
            .ok_or_else(|| ModelError::Missing {
                source_name: self.source_name.clone(),
                kind: "link",
                name: name.to_string(),
                needed_for: needed_for.to_string(),
            })
    }

    /// Index of the joint named `name`; the error names the setting that needed it.
    pub fn joint(&self, name: &str, needed_for: &str) -> Result<usize, ModelError> {
        self.joints
            .iter()
            .position(|j| j.name == name)
            .ok_or_else(|| ModelError::Missing {
                source_name: self.source_name.clone(),
                kind: "joint",
                name: name.to_string(),
                needed_for: needed_for.to_string(),
            })
    }

    /// Poses of every link in the root frame for the joint positions given by
    /// `position(joint_index)` (allocates; for construction and tests).
    pub fn link_poses(&self, position: impl Fn(usize) -> f64) -> Vec<Transform> {
        let mut poses = vec![Transform::IDENTITY; self.links.len()];
        for &link in self.topological_order.iter().skip(1) {
            if let Some(j) = self.parent_joint[link] {
                let joint = &self.joints[j];
                let motion = match joint.kind {
                    JointKind::Fixed => Transform::IDENTITY,
                    _ => Transform::rotation_about(joint.axis, position(j)),
                };
                poses[link] = poses[joint.parent].compose(&joint.origin).compose(&motion);
            }
        }
        poses
    }

    /// Whether `ancestor` is `link` or on the path from `link` to the root.
    pub fn is_ancestor(&self, ancestor: usize, link: usize) -> bool {
        let mut current = link;
        loop {
            if current == ancestor {
                return true;
            }
            match self.parent_joint[current] {
                Some(j) => current = self.joints[j].parent,
                None => return false,
            }
        }
    }

    /// Joints on the path from `link` up to the root, nearest first.
    pub fn joints_to_root(&self, link: usize) -> Vec<usize> {
        let mut out = Vec::new();
        let mut current = link;
        while let Some(j) = self.parent_joint[current] {
            out.push(j);
            current = self.joints[j].parent;
        }
        out
    }

    /// Total mass (kg).
    pub fn total_mass_kg(&self) -> f64 {
        self.links.iter().map(|l| l.mass_kg).sum()
    }

    /// An error about this description's content (for callers building on it).
    pub fn error(&self, element: String, problem: impl Into<String>) -> ModelError {
        self.content_error(element, problem)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pepper_description_parses_into_one_tree() {
        let d = RobotDescription::pepper().expect("built-in URDF");
        assert_eq!(d.links[d.root].name, "torso");
        assert_eq!(d.topological_order.len(), d.links.len());
        let knee = d.joint("KneePitch", "test").expect("knee");
        assert_eq!(d.joints[knee].kind, JointKind::Revolute);
        assert!((d.joints[knee].upper_rad - 0.514872).abs() < 1e-12);
    }
}
