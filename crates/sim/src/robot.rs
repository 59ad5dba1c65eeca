//! The rigid-body description of Pepper built from the URDF.
//!
//! Links joined by fixed joints (head, arms, `base_footprint`) and the
//! continuous wheel joints are merged into their parent body: the plant keeps
//! one rigid body per leg segment (torso, Hip, Pelvis, Tibia = the whole base
//! with its wheels). The wheels' spin inertia is neglected (0.003 kg·m² each):
//! each wheel's drive is a force at its contact (see [`crate::PepperSim`]).
//!
//! Note for later: `omnimpc-model` parses the same URDF for the controller;
//! this module keeps its own small reader so that the plant stays independent
//! of the model it is meant to check.

use std::collections::BTreeMap;

use omnimpc_hw_interface::{LEG_JOINT_NAMES, WHEEL_NAMES};
use rapier3d_f64::geometry::SharedShape;
use rapier3d_f64::glamx::EulerRot;
use rapier3d_f64::math::{Matrix, Pose, Rotation, Vector};
use rapier3d_f64::prelude::MassProperties;

use crate::SimError;

/// What a collider stands for (used for contact bookkeeping).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ColliderRole {
    /// The ball collider of wheel `i` (order [`WHEEL_NAMES`]).
    Wheel(usize),
    /// Any other collider (skirt, trunk): touching the ground means a fall.
    Hull,
}

/// A collider of a merged body, in that body's frame.
#[derive(Clone)]
pub(crate) struct ColliderDesc {
    pub shape: SharedShape,
    pub pose: Pose,
    pub role: ColliderRole,
}

/// A revolute joint between a body and its parent.
#[derive(Clone, Debug)]
pub(crate) struct JointDesc {
    /// Joint frame in the parent body's frame (URDF origin).
    pub origin: Pose,
    /// Joint frame in the child body's frame (a translation after re-centring).
    pub origin_in_child: Pose,
    /// Unit rotation axis in the joint frame.
    pub axis: Vector,
    pub lower_rad: f64,
    pub upper_rad: f64,
    pub effort_n_m: f64,
    pub velocity_rad_s: f64,
}

/// One rigid body of the plant (one or more merged URDF links).
#[derive(Clone)]
pub(crate) struct BodyDesc {
    /// Name of the URDF link heading the body.
    pub name: String,
    /// Mass properties in the body frame.
    pub mass: MassProperties,
    pub colliders: Vec<ColliderDesc>,
    /// Parent body index and the joint to it (`None` for the root).
    pub parent: Option<(usize, JointDesc)>,
    /// Body frame in the root frame, zero posture.
    pub pose_in_root: Pose,
}

/// One wheel, in the base body's frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct WheelDesc {
    pub centre_in_base: Vector,
    /// Unit spin axis (`a_i`), in the base frame.
    pub spin_axis_in_base: Vector,
    pub radius_m: f64,
    pub torque_limit_n_m: f64,
}

/// The URDF links that make the arms (moved by an [`crate::ArmGesture`]).
pub(crate) const ARM_LINKS: [&str; 2] = ["LArm", "RArm"];

/// The arms' links as one body (both move together in a gesture): merged
/// into their parent body until [`RobotDesc::split_arms`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct ArmsDesc {
    /// The body the arms hang from (the torso).
    pub parent: usize,
    /// Mass properties about the arms' centre of mass.
    pub mass: MassProperties,
    /// The arms' centre of mass at rest, in the parent body's frame.
    pub com_in_parent: Vector,
    /// Whether the arms are a body of their own (their mass out of the parent's).
    pub split: bool,
}

/// Pepper's bodies, joints and wheels, as the plant needs them.
#[derive(Clone)]
pub(crate) struct RobotDesc {
    pub bodies: Vec<BodyDesc>,
    /// Index of the body carrying the wheels (Tibia).
    pub base_body: usize,
    /// `base_footprint` in the base body's frame.
    pub footprint_in_base: Pose,
    pub wheels: [WheelDesc; 3],
    /// Body index whose parent joint is each leg joint, order [`LEG_JOINT_NAMES`].
    pub leg_joint_bodies: [usize; 3],
    /// The arms (`None`: the URDF has no [`ARM_LINKS`] with mass on one body).
    pub arms: Option<ArmsDesc>,
}

fn urdf_pose(pose: &urdf_rs::Pose) -> Pose {
    Pose::from_parts(
        Vector::new(pose.xyz[0], pose.xyz[1], pose.xyz[2]),
        Rotation::from_euler(EulerRot::ZYX, pose.rpy[2], pose.rpy[1], pose.rpy[0]),
    )
}

fn link_mass(link: &urdf_rs::Link, pose_in_body: &Pose) -> Option<MassProperties> {
    let inertial = &link.inertial;
    if inertial.mass.value <= 0.0 {
        return None;
    }
    let i = &inertial.inertia;
    let tensor = Matrix::from_cols(
        Vector::new(i.ixx, i.ixy, i.ixz),
        Vector::new(i.ixy, i.iyy, i.iyz),
        Vector::new(i.ixz, i.iyz, i.izz),
    );
    let local = MassProperties::with_inertia_matrix(Vector::ZERO, inertial.mass.value, tensor);
    Some(local.transform_by(&(*pose_in_body * urdf_pose(&inertial.origin))))
}

impl RobotDesc {
    /// Read and check a URDF file.
    pub fn from_urdf_file(path: &std::path::Path) -> Result<Self, SimError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SimError::UrdfRead {
            path: shown.clone(),
            reason: e.to_string(),
        })?;
        Self::from_urdf_str(&text, &shown)
    }

    /// Parse and check URDF text; `path` only names the source in errors.
    pub fn from_urdf_str(text: &str, path: &str) -> Result<Self, SimError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| SimError::UrdfRead {
            path: path.to_owned(),
            reason: e.to_string(),
        })?;
        Self::from_robot(&robot, path)
    }

    fn from_robot(robot: &urdf_rs::Robot, path: &str) -> Result<Self, SimError> {
        let content = |what: String| content_error(path, what);
        let tree = LinkTree::new(robot, path)?;
        let merge = BodyMerge::walk(&tree, path)?;
        let link_body = merge.link_body;
        let wheel_joint_info = merge.wheel_joints;
        let mut bodies = merge.bodies;
        for (body, list) in bodies.iter_mut().zip(merge.masses) {
            body.mass = list.into_iter().sum();
            if body.mass.mass() <= 0.0 {
                return Err(content(format!(
                    "body headed by link `{}` has no mass",
                    body.name
                )));
            }
        }
        let mut leg = [0usize; 3];
        for (i, slot) in merge.leg_joint_bodies.iter().enumerate() {
            leg[i] = slot.ok_or_else(|| {
                content(format!("missing revolute joint `{}`", LEG_JOINT_NAMES[i]))
            })?;
        }
        let (wheels, base_body) = find_wheels(robot, &mut bodies, &wheel_joint_info, path)?;
        let footprint_in_base = match link_body.get("base_footprint") {
            Some((body, pose)) if *body == base_body => *pose,
            _ => {
                return Err(content(
                    "link `base_footprint` must be fixed to the wheels' body".to_owned(),
                ));
            }
        };
        let arms = arms_of(robot, &link_body);
        let mut desc = Self {
            bodies,
            base_body,
            footprint_in_base,
            wheels,
            leg_joint_bodies: leg,
            arms,
        };
        desc.recentre_bodies();
        Ok(desc)
    }

    /// Move every body frame to the body's centre of mass (same orientation).
    ///
    /// The plant then knows each body's CoM from its pose alone: the engine's
    /// own mass properties are only valid after its first step, and the
    /// plant needs CoMs before that (ground truth, moments of applied forces).
    fn recentre_bodies(&mut self) {
        let offsets: Vec<Vector> = self.bodies.iter().map(|b| b.mass.local_com).collect();
        for (i, body) in self.bodies.iter_mut().enumerate() {
            let to_new = Pose::from_translation(-offsets[i]);
            body.mass = body.mass.transform_by(&to_new);
            for collider in &mut body.colliders {
                collider.pose = to_new * collider.pose;
            }
            if let Some((parent, joint)) = &mut body.parent {
                joint.origin = Pose::from_translation(-offsets[*parent]) * joint.origin;
                joint.origin_in_child = to_new;
            }
            body.pose_in_root = Pose::from_translation(-offsets[0])
                * body.pose_in_root
                * Pose::from_translation(offsets[i]);
        }
        if let Some(arms) = &mut self.arms {
            arms.com_in_parent -= offsets[arms.parent];
        }
        let base = Pose::from_translation(-offsets[self.base_body]);
        self.footprint_in_base = base * self.footprint_in_base;
        for wheel in &mut self.wheels {
            wheel.centre_in_base -= offsets[self.base_body];
        }
    }

    /// Total mass, kg.
    pub fn total_mass_kg(&self) -> f64 {
        let arms = self.arms.filter(|a| a.split).map_or(0.0, |a| a.mass.mass());
        self.bodies.iter().map(|b| b.mass.mass()).sum::<f64>() + arms
    }

    /// Take the arms' mass out of their parent body (re-centred on what is
    /// left): the plant then makes them a body of their own. Once only;
    /// `false` if the URDF has no arms.
    pub fn split_arms(&mut self) -> bool {
        let Some(arms) = self.arms.as_mut() else {
            return false;
        };
        if !arms.split {
            arms.split = true;
            let in_parent = arms
                .mass
                .transform_by(&Pose::from_translation(arms.com_in_parent));
            let parent = arms.parent;
            self.bodies[parent].mass -= in_parent;
            self.recentre_body(parent);
        }
        true
    }

    /// [`split_arms`](Self::split_arms) when `settings` script a gesture
    /// (an error if the URDF has no arms to move).
    pub fn split_arms_for(&mut self, settings: &crate::SimSettings) -> Result<(), SimError> {
        if settings.arm_gestures.is_empty() || self.split_arms() {
            return Ok(());
        }
        Err(SimError::InvalidSetting {
            field: "arm_gestures".into(),
            value: format!("{} gestures", settings.arm_gestures.len()),
            reason: format!("the URDF has no arm links {ARM_LINKS:?} on one body"),
        })
    }

    /// Move body `i`'s frame to its centre of mass again (after a change of
    /// its mass), as [`recentre_bodies`](Self::recentre_bodies) does for all.
    fn recentre_body(&mut self, i: usize) {
        let offset = self.bodies[i].mass.local_com;
        let to_new = Pose::from_translation(-offset);
        let body = &mut self.bodies[i];
        body.mass = body.mass.transform_by(&to_new);
        for collider in &mut body.colliders {
            collider.pose = to_new * collider.pose;
        }
        if let Some((_, joint)) = &mut body.parent {
            joint.origin_in_child = to_new * joint.origin_in_child;
        }
        body.pose_in_root *= Pose::from_translation(offset);
        let root_moved = self.bodies[i].parent.is_none();
        for other in &mut self.bodies {
            if let Some((parent, joint)) = &mut other.parent
                && *parent == i
            {
                joint.origin = to_new * joint.origin;
            }
            if root_moved {
                other.pose_in_root = to_new * other.pose_in_root;
            }
        }
        if i == self.base_body {
            self.footprint_in_base = to_new * self.footprint_in_base;
            for wheel in &mut self.wheels {
                wheel.centre_in_base -= offset;
            }
        }
        if let Some(arms) = &mut self.arms
            && arms.parent == i
        {
            arms.com_in_parent -= offset;
        }
    }
}

/// The arms' links ([`ARM_LINKS`], all of them on one body) as one mass.
fn arms_of(robot: &urdf_rs::Robot, link_body: &BTreeMap<&str, (usize, Pose)>) -> Option<ArmsDesc> {
    let mut parent = None;
    let mut total = MassProperties::default();
    for name in ARM_LINKS {
        let (body, pose) = link_body.get(name)?;
        if *parent.get_or_insert(*body) != *body {
            return None;
        }
        let link = robot.links.iter().find(|l| l.name == name)?;
        total += link_mass(link, pose)?;
    }
    let com = total.local_com;
    Some(ArmsDesc {
        parent: parent?,
        mass: total.transform_by(&Pose::from_translation(-com)),
        com_in_parent: com,
        split: false,
    })
}

/// An error in the content of the URDF `path`.
fn content_error(path: &str, what: String) -> SimError {
    SimError::UrdfContent {
        path: path.to_owned(),
        what,
    }
}

/// The URDF's links by name, the joints under each link, and its root link
/// (checked: every joint names existing links, exactly one root).
struct LinkTree<'a> {
    links: BTreeMap<&'a str, &'a urdf_rs::Link>,
    children: BTreeMap<&'a str, Vec<&'a urdf_rs::Joint>>,
    root: &'a str,
}

impl<'a> LinkTree<'a> {
    fn new(robot: &'a urdf_rs::Robot, path: &str) -> Result<Self, SimError> {
        let content = |what: String| content_error(path, what);
        let links: BTreeMap<&str, &urdf_rs::Link> =
            robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
        let mut children: BTreeMap<&str, Vec<&urdf_rs::Joint>> = BTreeMap::new();
        for joint in &robot.joints {
            if !links.contains_key(joint.parent.link.as_str()) {
                return Err(content(format!(
                    "joint `{}` names unknown parent link `{}`",
                    joint.name, joint.parent.link
                )));
            }
            if !links.contains_key(joint.child.link.as_str()) {
                return Err(content(format!(
                    "joint `{}` names unknown child link `{}`",
                    joint.name, joint.child.link
                )));
            }
            children
                .entry(joint.parent.link.as_str())
                .or_default()
                .push(joint);
        }
        let roots: Vec<&str> = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|name| !robot.joints.iter().any(|j| j.child.link == *name))
            .collect();
        let [root] = roots.as_slice() else {
            return Err(content(format!(
                "expected exactly one root link, found {roots:?}"
            )));
        };
        Ok(Self {
            links,
            children,
            root,
        })
    }
}

/// The merge of the URDF's links into the plant's bodies: a walk from the
/// root that starts a new body at each leg joint and merges every other
/// link into its parent's body.
struct BodyMerge<'a> {
    bodies: Vec<BodyDesc>,
    /// The mass properties of each body's links, in the body frame.
    masses: Vec<Vec<MassProperties>>,
    /// For each link: its body index and its pose in that body.
    link_body: BTreeMap<&'a str, (usize, Pose)>,
    /// For each wheel (order [`WHEEL_NAMES`]): its body, joint frame in that
    /// body, spin axis in that body and effort limit.
    wheel_joints: [Option<(usize, Pose, Vector, f64)>; 3],
    /// Body index whose parent joint is each leg joint, order [`LEG_JOINT_NAMES`].
    leg_joint_bodies: [Option<usize>; 3],
}

impl<'a> BodyMerge<'a> {
    fn walk(tree: &LinkTree<'a>, path: &str) -> Result<Self, SimError> {
        let content = |what: String| content_error(path, what);
        let mut merge = Self {
            bodies: vec![BodyDesc {
                name: tree.root.to_owned(),
                mass: MassProperties::default(),
                colliders: Vec::new(),
                parent: None,
                pose_in_root: Pose::IDENTITY,
            }],
            masses: vec![Vec::new()],
            link_body: BTreeMap::new(),
            wheel_joints: [None; 3],
            leg_joint_bodies: [None; 3],
        };
        let mut queue: Vec<(&str, usize, Pose)> = vec![(tree.root, 0, Pose::IDENTITY)];
        while let Some((link_name, body, pose_in_body)) = queue.pop() {
            if merge
                .link_body
                .insert(link_name, (body, pose_in_body))
                .is_some()
            {
                return Err(content(format!("link `{link_name}` is reached twice")));
            }
            let Some(link) = tree.links.get(link_name) else {
                return Err(content(format!("unknown link `{link_name}`")));
            };
            if let Some(mass) = link_mass(link, &pose_in_body) {
                merge.masses[body].push(mass);
            }
            for collision in &link.collision {
                let (shape, pose) = collider_shape(collision, &pose_in_body, link_name, path)?;
                merge.bodies[body].colliders.push(ColliderDesc {
                    shape,
                    pose,
                    role: ColliderRole::Hull,
                });
            }
            for joint in tree
                .children
                .get(link_name)
                .map(Vec::as_slice)
                .unwrap_or(&[])
            {
                let next = merge.follow(joint, body, &pose_in_body, path)?;
                queue.push(next);
            }
        }
        Ok(merge)
    }

    /// The child of `joint` (under `body`, the link at `pose_in_body`) to
    /// visit next: its body (a new one for a leg joint) and its pose there.
    fn follow(
        &mut self,
        joint: &'a urdf_rs::Joint,
        body: usize,
        pose_in_body: &Pose,
        path: &str,
    ) -> Result<(&'a str, usize, Pose), SimError> {
        let content = |what: String| content_error(path, what);
        let origin = *pose_in_body * urdf_pose(&joint.origin);
        let axis = Vector::new(joint.axis.xyz[0], joint.axis.xyz[1], joint.axis.xyz[2]);
        let wheel = WHEEL_NAMES.iter().position(|w| *w == joint.name);
        let leg = LEG_JOINT_NAMES.iter().position(|w| *w == joint.name);
        match (&joint.joint_type, wheel, leg) {
            (urdf_rs::JointType::Continuous, Some(w), _) => {
                if axis.length() < 1e-9 {
                    return Err(content(format!(
                        "wheel joint `{}` has a zero axis",
                        joint.name
                    )));
                }
                let spin = origin.rotation * axis.normalize();
                self.wheel_joints[w] = Some((body, origin, spin, joint.limit.effort));
                Ok((joint.child.link.as_str(), body, origin))
            }
            (urdf_rs::JointType::Fixed, None, None) => {
                Ok((joint.child.link.as_str(), body, origin))
            }
            (urdf_rs::JointType::Revolute, None, Some(l)) => {
                if axis.length() < 1e-9 {
                    return Err(content(format!("joint `{}` has a zero axis", joint.name)));
                }
                let lim = &joint.limit;
                if !(lim.lower < lim.upper) || lim.effort <= 0.0 || lim.velocity <= 0.0 {
                    return Err(content(format!(
                        "joint `{}`: limits need lower < upper, effort > 0, velocity > 0 (got {}, {}, {}, {})",
                        joint.name, lim.lower, lim.upper, lim.effort, lim.velocity
                    )));
                }
                let index = self.bodies.len();
                let pose_in_root = self.bodies[body].pose_in_root * origin;
                self.bodies.push(BodyDesc {
                    name: joint.child.link.clone(),
                    mass: MassProperties::default(),
                    colliders: Vec::new(),
                    parent: Some((
                        body,
                        JointDesc {
                            origin,
                            origin_in_child: Pose::IDENTITY,
                            axis: axis.normalize(),
                            lower_rad: lim.lower,
                            upper_rad: lim.upper,
                            effort_n_m: lim.effort,
                            velocity_rad_s: lim.velocity,
                        },
                    )),
                    pose_in_root,
                });
                self.masses.push(Vec::new());
                self.leg_joint_bodies[l] = Some(index);
                Ok((joint.child.link.as_str(), index, Pose::IDENTITY))
            }
            (kind, _, _) => Err(content(format!(
                "joint `{}` of type {kind:?} is not supported here (wheels {WHEEL_NAMES:?} must be continuous, leg joints {LEG_JOINT_NAMES:?} revolute, others fixed)",
                joint.name
            ))),
        }
    }
}

/// The engine's shape of one collision element of link `link_name` and its
/// pose in the body (`pose_in_body`: the link's pose there); meshes are
/// refused.
fn collider_shape(
    collision: &urdf_rs::Collision,
    pose_in_body: &Pose,
    link_name: &str,
    path: &str,
) -> Result<(SharedShape, Pose), SimError> {
    let local = *pose_in_body * urdf_pose(&collision.origin);
    Ok(match &collision.geometry {
        urdf_rs::Geometry::Sphere { radius } => (SharedShape::ball(*radius), local),
        urdf_rs::Geometry::Box { size } => (
            SharedShape::cuboid(size[0] / 2.0, size[1] / 2.0, size[2] / 2.0),
            local,
        ),
        // URDF cylinders run along z, the engine's along y.
        urdf_rs::Geometry::Cylinder { radius, length } => (
            SharedShape::cylinder(length / 2.0, *radius),
            local * Pose::rotation(Vector::X * std::f64::consts::FRAC_PI_2),
        ),
        urdf_rs::Geometry::Capsule { radius, length } => {
            (SharedShape::capsule_z(length / 2.0, *radius), local)
        }
        urdf_rs::Geometry::Mesh { filename, .. } => {
            return Err(content_error(
                path,
                format!(
                    "link `{link_name}`: mesh collider `{filename}` is not supported (use primitives)"
                ),
            ));
        }
    })
}

/// The three wheels, in the frame of the body carrying them (all on the
/// same body, returned too): each wheel link's sphere collider at its
/// origin (marked as the wheel's) gives its centre and radius, the joint
/// its spin axis and torque limit.
fn find_wheels(
    robot: &urdf_rs::Robot,
    bodies: &mut [BodyDesc],
    wheel_joint_info: &[Option<(usize, Pose, Vector, f64)>; 3],
    path: &str,
) -> Result<([WheelDesc; 3], usize), SimError> {
    let content = |what: String| content_error(path, what);
    let mut wheels = [WheelDesc {
        centre_in_base: Vector::ZERO,
        spin_axis_in_base: Vector::X,
        radius_m: 0.0,
        torque_limit_n_m: 0.0,
    }; 3];
    let mut base_body = None;
    for (i, info) in wheel_joint_info.iter().enumerate() {
        let Some((body, origin, spin, effort)) = info else {
            return Err(content(format!(
                "missing continuous joint `{}`",
                WHEEL_NAMES[i]
            )));
        };
        if *base_body.get_or_insert(*body) != *body {
            return Err(content(format!(
                "wheel joint `{}` is not on the same body as the other wheels",
                WHEEL_NAMES[i]
            )));
        }
        // The wheel link's sphere collider gives the radius and centre.
        let wheel_link = robot
            .joints
            .iter()
            .find(|j| j.name == WHEEL_NAMES[i])
            .map(|j| j.child.link.as_str())
            .unwrap_or_default();
        let pos = bodies[*body].colliders.iter().position(|c| {
            c.role == ColliderRole::Hull
                && c.shape.as_ball().is_some()
                && (c.pose.translation - origin.translation).length() < 0.05
        });
        let Some(pos) = pos else {
            return Err(content(format!(
                "wheel link `{wheel_link}` needs a sphere collider at its origin"
            )));
        };
        let collider = &mut bodies[*body].colliders[pos];
        collider.role = ColliderRole::Wheel(i);
        let radius = collider.shape.as_ball().map(|b| b.radius).unwrap_or(0.0);
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(content(format!(
                "wheel link `{wheel_link}` needs a sphere of positive radius (got {radius})"
            )));
        }
        if effort <= &0.0 {
            return Err(content(format!(
                "wheel joint `{}` needs a positive effort limit",
                WHEEL_NAMES[i]
            )));
        }
        wheels[i] = WheelDesc {
            centre_in_base: collider.pose.translation,
            spin_axis_in_base: *spin,
            radius_m: radius,
            torque_limit_n_m: *effort,
        };
    }
    Ok((wheels, base_body.unwrap_or(0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pepper() -> RobotDesc {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/pepper.urdf");
        RobotDesc::from_urdf_file(&path).unwrap()
    }

    #[test]
    fn merges_links_into_four_bodies_with_pepper_mass() {
        let desc = pepper();
        assert_eq!(desc.bodies.len(), 4);
        // docs/pepper.md: whole robot 28.6812 kg.
        assert!(
            (desc.total_mass_kg() - 28.6812).abs() < 2e-3,
            "{}",
            desc.total_mass_kg()
        );
        assert_eq!(desc.bodies[desc.base_body].name, "Tibia");
        // The wheel centres are one radius (0.07 m) above base_footprint.
        for wheel in &desc.wheels {
            let above = wheel.centre_in_base.z - desc.footprint_in_base.translation.z;
            assert!((above - 0.07).abs() < 1e-12, "{above}");
        }
        // Body frames sit at the bodies' centres of mass.
        for body in &desc.bodies {
            assert!(body.mass.local_com.length() < 1e-12);
        }
    }

    #[test]
    fn wheel_drive_directions_match_math_md() {
        let desc = pepper();
        // t_i = a_i x z with axle yaws +-1.07517 and pi.
        for (wheel, yaw) in desc
            .wheels
            .iter()
            .zip([1.07517f64, -1.07517, -std::f64::consts::PI])
        {
            let t = wheel.spin_axis_in_base.cross(Vector::Z);
            assert!((t.x - yaw.sin()).abs() < 1e-9 && (t.y + yaw.cos()).abs() < 1e-9);
            assert!((wheel.radius_m - 0.07).abs() < 1e-12);
            assert!((wheel.torque_limit_n_m - 3.25).abs() < 1e-12);
        }
    }

    #[test]
    fn zero_wheel_radius_is_rejected() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/pepper.urdf");
        let text = std::fs::read_to_string(path).unwrap();
        let broken = text.replacen("<sphere radius=\"0.07\"/>", "<sphere radius=\"0\"/>", 1);
        let err = RobotDesc::from_urdf_str(&broken, "r0.urdf")
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("r0.urdf") && err.contains("radius"), "{err}");
    }

    #[test]
    fn missing_wheel_is_named() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/pepper.urdf");
        let text = std::fs::read_to_string(path).unwrap();
        let broken = text.replace("name=\"WheelB\"", "name=\"WheelBack\"");
        let err = RobotDesc::from_urdf_str(&broken, "broken.urdf")
            .err()
            .unwrap()
            .to_string();
        assert!(
            err.contains("broken.urdf") && err.contains("WheelBack"),
            "{err}"
        );
    }
}
