//! The robot model: everything derived from the URDF and the `[robot]` settings.

use crate::config::{MassModel, RobotSettings, SupportSettings};
use crate::description::RobotDescription;
use crate::error::ModelError;
use crate::kinematics::LegKinematics;
use crate::omniwheel::{OmniwheelKinematics, Wheel};
use crate::reach::LegReach;
use crate::reduced::{PointMass, ReducedModel};
use crate::spatial::{Vec3, add, scale};
use crate::support::SupportTriangle;
use crate::tilt::{TiltInertia, TiltModel};

/// Pepper (or any robot with the same structure) as the controller sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotModel {
    /// The validated URDF tree.
    pub description: RobotDescription,
    /// Leg forward/inverse kinematics.
    pub leg: LegKinematics,
    /// The reduced point-mass model (base first).
    pub reduced: ReducedModel,
    /// The wheels in driver order.
    pub wheels: [Wheel; 3],
    /// Base twist <-> wheel speeds.
    pub omniwheel: OmniwheelKinematics,
    /// Total mass, kg.
    pub total_mass_kg: f64,
    /// Whole-robot CoM at the reference posture, ground frame, m.
    pub com_m: Vec3,
    /// Gravity's magnitude, m/s².
    pub gravity_m_s2: f64,
    /// Inertia choice of the tilt model.
    pub tilt_inertia: TiltInertia,
    /// Torso pitch held by the leg IK, rad.
    pub torso_pitch_rad: f64,
    support: SupportTriangle,
    base_position_m: [f64; 2],
}

impl RobotModel {
    /// Pepper with the default settings and the built-in URDF.
    pub fn pepper() -> Result<Self, ModelError> {
        Self::new(&RobotSettings::default(), &SupportSettings::default())
    }

    /// Load the URDF the settings name (or the built-in one) and derive the model.
    pub fn new(settings: &RobotSettings, support: &SupportSettings) -> Result<Self, ModelError> {
        settings.validate()?;
        support.validate()?;
        let description = match &settings.urdf {
            Some(path) => RobotDescription::from_urdf_file(path)?,
            None => RobotDescription::pepper()?,
        };
        Self::from_description(description, settings, support)
    }

    /// Derive the model from an already loaded description (the `urdf` setting is ignored).
    pub fn from_description(
        description: RobotDescription,
        settings: &RobotSettings,
        support: &SupportSettings,
    ) -> Result<Self, ModelError> {
        settings.validate()?;
        support.validate()?;
        let ground = description.link(&settings.ground_frame, "robot.ground_frame")?;
        let base_joint = description.joint(&settings.base_joint, "robot.base_joint")?;
        let base_root = description.joints[base_joint].child;
        let link_group = link_groups(&description, settings, base_root)?;
        let leg = LegKinematics::new(
            &description,
            &settings.ground_frame,
            &settings.leg_joints,
            &settings.base_joint,
            Some(&link_group),
        )?;
        let (reduced, total_mass_kg, com_m) = point_masses(&description, settings, &leg)?;
        let wheels = read_wheels(&description, settings, ground, base_root)?;
        let radius = settings
            .wheel_radius_m
            .unwrap_or_else(|| wheels.iter().map(|w| w.centre_height_m).sum::<f64>() / 3.0);
        let omniwheel = OmniwheelKinematics::new(&wheels, radius)?;
        let base_position_m = reduced.masses[0].reference_position_m;
        let contacts = [0, 1, 2].map(|k| {
            [
                wheels[k].contact_m[0] - base_position_m[0],
                wheels[k].contact_m[1] - base_position_m[1],
            ]
        });
        let support_triangle =
            SupportTriangle::new(contacts, support.edge_margins_m).map_err(|e| match e {
                ModelError::DegenerateSupport(m) => ModelError::ConfigValue {
                    key: "support.edge_margins_m".into(),
                    value: format!("{:?}", support.edge_margins_m),
                    problem: m,
                },
                other => other,
            })?;
        Ok(Self {
            description,
            leg,
            reduced,
            wheels,
            omniwheel,
            total_mass_kg,
            com_m,
            gravity_m_s2: settings.gravity_m_s2,
            tilt_inertia: settings.tilt_inertia,
            torso_pitch_rad: settings.torso_pitch_rad,
            support: support_triangle,
            base_position_m,
        })
    }

    /// The support triangle in the base's yaw frame with its origin at the base
    /// mass `b` (the first point mass), with the configured margins. A ground-frame
    /// point `p` is inside when `R(-yaw) (p - b)` satisfies its rows.
    pub fn support_triangle(&self) -> &SupportTriangle {
        &self.support
    }

    /// The per-wheel traction and normal-force maps relative to the base
    /// mass ([`TractionModel`](crate::TractionModel)); fails only when the wheels cannot push every
    /// planar force and torque.
    pub fn traction(&self) -> Result<crate::TractionModel, ModelError> {
        crate::TractionModel::new(&self.wheels, self.base_position_m)
    }

    /// Position of the base mass in the ground frame (the origin of
    /// [`support_triangle`](Self::support_triangle)), m.
    pub fn base_mass_position_m(&self) -> [f64; 2] {
        self.base_position_m
    }

    /// The box of upper-body offsets `c - b` (base frame, around the
    /// reference offset) the leg reaches at the torso posture, no larger than
    /// `requested_half_widths_m` ([`LegReach::inscribed_box`]). For a model of
    /// more than two masses the requested box around the second mass's
    /// reference offset, unchecked (the leg IK places the whole upper body).
    pub fn leg_reach(&self, requested_half_widths_m: [f64; 2]) -> Result<LegReach, ModelError> {
        let centre = self
            .reference_offsets_m()
            .get(1)
            .copied()
            .unwrap_or([0.0; 2]);
        if self.reduced.len() == 2 {
            LegReach::inscribed_box(
                &self.leg,
                self.torso_pitch_rad,
                centre,
                requested_half_widths_m,
            )
        } else {
            Ok(LegReach::unchecked(centre, requested_half_widths_m))
        }
    }

    /// Reference horizontal offset of each point mass from the base mass, m (base first, 0).
    pub fn reference_offsets_m(&self) -> Vec<[f64; 2]> {
        self.reduced
            .masses
            .iter()
            .map(|m| {
                [
                    m.reference_position_m[0] - self.base_position_m[0],
                    m.reference_position_m[1] - self.base_position_m[1],
                ]
            })
            .collect()
    }

    /// Gravity on flat ground, ground frame, m/s².
    pub fn flat_gravity(&self) -> [f64; 3] {
        [0.0, 0.0, -self.gravity_m_s2]
    }

    /// The tilt model about the edge that `lifted_wheel` lifts off, at the
    /// reference posture, under `gravity_m_s2` (base yaw frame).
    pub fn tilt_model(&self, lifted_wheel: usize, gravity_m_s2: [f64; 3]) -> Option<TiltModel> {
        let edge = self.support.edge_lifting(lifted_wheel)?;
        Some(TiltModel::new(
            &self.reduced,
            edge,
            &self.reference_offsets_m(),
            gravity_m_s2,
            self.tilt_inertia,
        ))
    }
}

/// The mass group of each link: 0 for the base (the links below
/// `base_root`), 1 for the upper body, `2 + g` for the links of
/// `robot.mass_groups[g]` with the custom mass model (upper-body links only).
fn link_groups(
    description: &RobotDescription,
    settings: &RobotSettings,
    base_root: usize,
) -> Result<Vec<usize>, ModelError> {
    let is_base = |l: usize| description.is_ancestor(base_root, l);
    let mut link_group: Vec<usize> = (0..description.links.len())
        .map(|l| usize::from(!is_base(l)))
        .collect();
    if settings.mass_model == MassModel::Custom {
        for (g, group) in settings.mass_groups.iter().enumerate() {
            for name in &group.links {
                let l = description.link(name, &format!("robot.mass_groups[{g}].links"))?;
                if is_base(l) {
                    return Err(description.error(
                        format!("link '{name}'"),
                        format!("robot.mass_groups[{g}] may only take upper-body links; this one is part of the base"),
                    ));
                }
                link_group[l] = g + 2;
            }
        }
    }
    Ok(link_group)
}

/// The reduced model's point masses for the mass model of `settings`, at
/// the zero leg posture, with the total mass, kg, and the whole robot's CoM
/// (ground frame, m). Every point mass must have a positive mass and height.
fn point_masses(
    description: &RobotDescription,
    settings: &RobotSettings,
    leg: &LegKinematics,
) -> Result<(ReducedModel, f64, Vec3), ModelError> {
    let zero_angles = [0.0; 3];
    let group_count = leg.group_masses_kg().len();
    let mut group_com = vec![[0.0; 3]; group_count];
    leg.group_coms(&zero_angles, &mut group_com);
    let group_mass = leg.group_masses_kg().to_vec();
    let total_mass_kg: f64 = group_mass.iter().sum();
    let mut moment = [0.0; 3];
    for (c, m) in group_com.iter().zip(&group_mass) {
        moment = add(moment, scale(*c, *m));
    }
    let com_m = scale(moment, 1.0 / total_mass_kg);
    let point = |name: &str, mass: f64, c: Vec3| PointMass {
        name: name.to_string(),
        mass_kg: mass,
        height_m: c[2],
        reference_position_m: [c[0], c[1]],
    };
    let masses = match settings.mass_model {
        MassModel::One => vec![point("robot", total_mass_kg, com_m)],
        MassModel::Two => vec![
            point("base", leg.base_mass_kg(), leg.base_com()),
            point(
                "upper_body",
                leg.upper_body_mass_kg(),
                leg.upper_body_com(&zero_angles),
            ),
        ],
        MassModel::Custom => {
            let mut v = vec![point("base", group_mass[0], group_com[0])];
            v.push(point("upper_body", group_mass[1], group_com[1]));
            for (g, group) in settings.mass_groups.iter().enumerate() {
                let k = g + 2;
                if group_mass.get(k).copied().unwrap_or(0.0) <= 0.0 {
                    return Err(description.error(
                        format!("robot.mass_groups[{g}] '{}'", group.name),
                        "the group's links have no mass",
                    ));
                }
                v.push(point(&group.name, group_mass[k], group_com[k]));
            }
            v
        }
    };
    for m in &masses {
        if !(m.mass_kg > 0.0) || !(m.height_m > 0.0) {
            return Err(description.error(
                format!("point mass '{}'", m.name),
                format!(
                    "mass {} kg at height {} m: both must be > 0",
                    m.mass_kg, m.height_m
                ),
            ));
        }
    }
    Ok((ReducedModel { masses }, total_mass_kg, com_m))
}

/// The three wheels of `robot.wheel_joints`, in the ground frame at the
/// zero posture: each on the base (below `base_root`), with a spin axis not
/// vertical and its centre above the ground frame.
fn read_wheels(
    description: &RobotDescription,
    settings: &RobotSettings,
    ground: usize,
    base_root: usize,
) -> Result<[Wheel; 3], ModelError> {
    let zero = description.link_poses(|_| 0.0);
    let ground_pose = zero[ground];
    let mut wheels = Vec::with_capacity(3);
    for (k, name) in settings.wheel_joints.iter().enumerate() {
        let j = description.joint(name, &format!("robot.wheel_joints[{k}]"))?;
        let joint = &description.joints[j];
        if !description.is_ancestor(base_root, joint.child) {
            return Err(description.error(
                format!("joint '{name}'"),
                format!(
                    "robot.wheel_joints[{k}] is not part of the base (below '{}')",
                    settings.base_joint
                ),
            ));
        }
        let centre = ground_pose.apply_inverse(zero[joint.child].translation);
        let axis_root = zero[joint.child].apply_direction(joint.axis);
        let axis = crate::spatial::mat_t_vec(&ground_pose.rotation, axis_root);
        let horizontal = (axis[0] * axis[0] + axis[1] * axis[1]).sqrt();
        if horizontal < 1e-6 {
            return Err(description.error(format!("joint '{name}'"), "wheel spin axis is vertical"));
        }
        if !(centre[2] > 0.0) {
            return Err(description.error(
                format!("joint '{name}'"),
                format!(
                    "wheel centre height {} m is not above the ground frame",
                    centre[2]
                ),
            ));
        }
        let a = [axis[0] / horizontal, axis[1] / horizontal];
        wheels.push(Wheel {
            name: name.clone(),
            contact_m: [centre[0], centre[1]],
            centre_height_m: centre[2],
            axle_yaw_rad: a[1].atan2(a[0]),
            drive_direction: [a[1], -a[0]],
            contact_angle_rad: centre[1].atan2(centre[0]),
            contact_distance_m: (centre[0] * centre[0] + centre[1] * centre[1]).sqrt(),
        });
    }
    Ok([wheels[0].clone(), wheels[1].clone(), wheels[2].clone()])
}
