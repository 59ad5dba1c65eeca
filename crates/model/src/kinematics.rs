//! Leg forward and inverse kinematics: where the upper body's centre of mass
//! is relative to the base for given KneePitch, HipPitch and HipRoll angles,
//! and the angles that put it at a target offset.
//!
//! At construction the URDF tree is reduced to a chain of *segments*: the
//! links rigidly connected between consecutive leg joints on the path from the
//! root link down to the ground frame. Links off that path (wheels, head,
//! arms) ride on the segment they hang from, with their own joints held at
//! zero. The per-cycle functions then only compose a handful of fixed-size
//! transforms and allocate nothing.

use crate::description::{JointKind, RobotDescription};
use crate::error::ModelError;
use crate::spatial::{Transform, Vec3, add, cross, mat_t_vec, scale, sub};

/// Largest number of movable joints on the path from the root to the ground frame.
pub const MAX_CHAIN_JOINTS: usize = 6;

/// Leg joint angles in driver order (KneePitch, HipPitch, HipRoll), rad.
pub type LegAngles = [f64; 3];

#[derive(Clone, Debug, PartialEq)]
struct ChainJoint {
    /// From the previous segment frame to this joint's frame (joint origin included).
    fixed_before: Transform,
    axis: Vec3,
    /// Index in driver order of this joint's angle.
    leg_index: usize,
}

#[derive(Clone, Debug, PartialEq)]
struct SegmentMass {
    segment: usize,
    mass_kg: f64,
    com_in_segment_m: Vec3,
    group: usize,
}

/// The result of a leg inverse-kinematics solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegSolution {
    /// Joint angles in driver order (rad).
    pub angles_rad: LegAngles,
    /// Height of the upper body's CoM above the ground frame at this solution (m).
    pub upper_body_height_m: f64,
    /// Newton iterations used.
    pub iterations: usize,
}

/// Forward and inverse kinematics of the leg chain.
#[derive(Clone, Debug, PartialEq)]
pub struct LegKinematics {
    chain: Vec<ChainJoint>,
    ground_fixed: Transform,
    masses: Vec<SegmentMass>,
    group_mass_kg: Vec<f64>,
    base_first_segment: usize,
    joint_names: [String; 3],
    lower_rad: LegAngles,
    upper_rad: LegAngles,
    base_com_m: Vec3,
    base_mass_kg: f64,
    upper_mass_kg: f64,
    /// Per segment above the base: the mass of its upper-body links (kg) and
    /// their first moment `sum m c` in the segment frame (kg m), so the
    /// upper body's CoM costs one transform per segment, not one per link.
    upper_segment_mass_kg: [f64; MAX_CHAIN_JOINTS + 1],
    upper_segment_moment: [Vec3; MAX_CHAIN_JOINTS + 1],
}

/// The IK residual, its Jacobian (columns in driver order) and the upper
/// body's CoM height at one posture.
#[derive(Debug)]
struct Evaluation {
    residual: [f64; 3],
    jacobian: [[f64; 3]; 3],
    height_m: f64,
}

/// The movable joints on the path from the root link to the ground frame,
/// root first, checked against the leg joints: at most
/// [`MAX_CHAIN_JOINTS`], every one a leg joint, every leg joint on it and
/// revolute.
fn leg_path(
    description: &RobotDescription,
    ground: usize,
    ground_frame: &str,
    leg_joints: &[String; 3],
    leg_joint_index: &[usize; 3],
) -> Result<Vec<usize>, ModelError> {
    // Movable joints on the path ground -> root, then reversed to root-first.
    let mut path: Vec<usize> = description
        .joints_to_root(ground)
        .into_iter()
        .filter(|&j| description.joints[j].kind != JointKind::Fixed)
        .collect();
    path.reverse();
    if path.len() > MAX_CHAIN_JOINTS {
        return Err(description.error(
            format!("link '{ground_frame}'"),
            format!(
                "more than {MAX_CHAIN_JOINTS} movable joints between the root and the ground frame"
            ),
        ));
    }
    for &j in &path {
        if !leg_joint_index.contains(&j) {
            return Err(description.error(
                format!("joint '{}'", description.joints[j].name),
                "moves the upper body relative to the ground frame but is not listed in robot.leg_joints",
            ));
        }
    }
    for (k, &j) in leg_joint_index.iter().enumerate() {
        if !path.contains(&j) {
            return Err(description.error(
                format!("joint '{}'", leg_joints[k]),
                format!("robot.leg_joints[{k}] is not on the path from the root link to '{ground_frame}'"),
            ));
        }
        if description.joints[j].kind != JointKind::Revolute {
            return Err(description.error(
                format!("joint '{}'", leg_joints[k]),
                "a leg joint must be revolute",
            ));
        }
    }
    Ok(path)
}

/// The base joint must be the last joint of `path` (the base is rigid with
/// the ground frame).
fn check_base_joint(
    description: &RobotDescription,
    path: &[usize],
    base_joint_index: usize,
    base_joint: &str,
    ground_frame: &str,
) -> Result<(), ModelError> {
    let base_position = path
        .iter()
        .position(|&j| j == base_joint_index)
        .ok_or_else(|| {
            description.error(
                format!("joint '{base_joint}'"),
                format!(
                    "robot.base_joint is not on the path from the root link to '{ground_frame}'"
                ),
            )
        })?;
    if base_position + 1 != path.len() {
        return Err(description.error(
            format!("joint '{base_joint}'"),
            "robot.base_joint must be the last leg joint above the ground frame (the base must be rigid)",
        ));
    }
    Ok(())
}

/// The chain's joints along `path`, and the segment frames at the zero
/// posture (root frame): the root, then each chain joint's child link.
fn chain_joints(
    description: &RobotDescription,
    path: &[usize],
    leg_joint_index: &[usize; 3],
    zero: &[Transform],
) -> (Vec<ChainJoint>, Vec<Transform>) {
    let mut segment_frames = vec![Transform::IDENTITY];
    let mut chain = Vec::with_capacity(path.len());
    for &j in path {
        let joint = &description.joints[j];
        let previous = segment_frames[segment_frames.len() - 1];
        let fixed_before = previous
            .inverse()
            .compose(&zero[joint.parent])
            .compose(&joint.origin);
        let leg_index = leg_joint_index.iter().position(|&x| x == j).unwrap_or(0);
        chain.push(ChainJoint {
            fixed_before,
            axis: joint.axis,
            leg_index,
        });
        segment_frames.push(zero[joint.child]);
    }
    (chain, segment_frames)
}

/// The links' masses placed on the chain's segments and split between the
/// base (the segment below the base joint) and the upper body.
struct MassSplit {
    masses: Vec<SegmentMass>,
    group_mass_kg: Vec<f64>,
    base_mass_kg: f64,
    upper_mass_kg: f64,
    /// The base links' first moment in the ground frame, kg m.
    base_moment: Vec3,
}

impl MassSplit {
    /// Every link with mass, on the segment it rides on (`segment_frames`
    /// and the link poses `zero` at the zero posture), in its group of
    /// `link_group` (`None`: 0 for the base, 1 for the upper body).
    fn new(
        description: &RobotDescription,
        path: &[usize],
        segment_frames: &[Transform],
        zero: &[Transform],
        ground: usize,
        link_group: Option<&[usize]>,
    ) -> Self {
        let base_first_segment = path.len();
        let mut masses = Vec::new();
        let mut group_count = 2usize;
        if let Some(groups) = link_group {
            group_count = groups.iter().copied().max().map_or(1, |g| g + 1).max(1);
        }
        let mut group_mass_kg = vec![0.0; group_count];
        let (mut base_mass, mut upper_mass) = (0.0, 0.0);
        let mut base_moment = [0.0; 3];
        for (l, link) in description.links.iter().enumerate() {
            if link.mass_kg == 0.0 {
                continue;
            }
            let segment = path
                .iter()
                .filter(|&&j| description.is_ancestor(description.joints[j].child, l))
                .count();
            let com_root = zero[l].apply(link.com_m);
            let com_in_segment_m = segment_frames[segment].apply_inverse(com_root);
            let is_base = segment >= base_first_segment;
            let group = match link_group {
                Some(groups) => groups
                    .get(l)
                    .copied()
                    .unwrap_or(if is_base { 0 } else { 1 }),
                None => usize::from(!is_base),
            };
            if group >= group_mass_kg.len() {
                group_mass_kg.resize(group + 1, 0.0);
            }
            group_mass_kg[group] += link.mass_kg;
            if is_base {
                base_mass += link.mass_kg;
                let in_ground = zero[ground].apply_inverse(com_root);
                base_moment = add(base_moment, scale(in_ground, link.mass_kg));
            } else {
                upper_mass += link.mass_kg;
            }
            masses.push(SegmentMass {
                segment,
                mass_kg: link.mass_kg,
                com_in_segment_m,
                group,
            });
        }
        Self {
            masses,
            group_mass_kg,
            base_mass_kg: base_mass,
            upper_mass_kg: upper_mass,
            base_moment,
        }
    }
}

impl LegKinematics {
    /// Reduce `description` to the leg chain.
    ///
    /// - `ground_frame`: the link that is the ground frame (on Pepper `base_footprint`);
    /// - `leg_joints`: the leg joints in driver order; they must be exactly the movable
    ///   joints on the path from the root link to the ground frame;
    /// - `base_joint`: the leg joint below which every link belongs to the base;
    /// - `link_group`: group index of each link for [`group_coms`](Self::group_coms)
    ///   (`None`: group 0 for base links, 1 for the rest).
    pub fn new(
        description: &RobotDescription,
        ground_frame: &str,
        leg_joints: &[String; 3],
        base_joint: &str,
        link_group: Option<&[usize]>,
    ) -> Result<Self, ModelError> {
        let ground = description.link(ground_frame, "robot.ground_frame")?;
        let mut leg_joint_index = [0usize; 3];
        for (k, name) in leg_joints.iter().enumerate() {
            leg_joint_index[k] = description.joint(name, &format!("robot.leg_joints[{k}]"))?;
        }
        let base_joint_index = description.joint(base_joint, "robot.base_joint")?;
        let path = leg_path(
            description,
            ground,
            ground_frame,
            leg_joints,
            &leg_joint_index,
        )?;
        check_base_joint(
            description,
            &path,
            base_joint_index,
            base_joint,
            ground_frame,
        )?;
        let zero = description.link_poses(|_| 0.0);
        let (chain, segment_frames) = chain_joints(description, &path, &leg_joint_index, &zero);
        let last = segment_frames[segment_frames.len() - 1];
        let ground_fixed = last.inverse().compose(&zero[ground]);
        let base_first_segment = path.len();
        let split = MassSplit::new(
            description,
            &path,
            &segment_frames,
            &zero,
            ground,
            link_group,
        );
        let (base_mass, upper_mass) = (split.base_mass_kg, split.upper_mass_kg);
        if base_mass <= 0.0 || upper_mass <= 0.0 {
            return Err(description.error(
                format!("joint '{base_joint}'"),
                format!("splitting at robot.base_joint leaves a massless part (base {base_mass} kg, upper body {upper_mass} kg)"),
            ));
        }
        let mut lower_rad = [0.0; 3];
        let mut upper_rad = [0.0; 3];
        for k in 0..3 {
            lower_rad[k] = description.joints[leg_joint_index[k]].lower_rad;
            upper_rad[k] = description.joints[leg_joint_index[k]].upper_rad;
        }
        let mut upper_segment_mass_kg = [0.0; MAX_CHAIN_JOINTS + 1];
        let mut upper_segment_moment = [[0.0; 3]; MAX_CHAIN_JOINTS + 1];
        for m in split
            .masses
            .iter()
            .filter(|m| m.segment < base_first_segment)
        {
            upper_segment_mass_kg[m.segment] += m.mass_kg;
            upper_segment_moment[m.segment] = add(
                upper_segment_moment[m.segment],
                scale(m.com_in_segment_m, m.mass_kg),
            );
        }
        Ok(Self {
            chain,
            ground_fixed,
            masses: split.masses,
            group_mass_kg: split.group_mass_kg,
            base_first_segment,
            joint_names: leg_joints.clone(),
            lower_rad,
            upper_rad,
            base_com_m: scale(split.base_moment, 1.0 / base_mass),
            base_mass_kg: base_mass,
            upper_mass_kg: upper_mass,
            upper_segment_mass_kg,
            upper_segment_moment,
        })
    }

    /// Segment frames in the root frame, and the ground frame in the root frame.
    fn frames(&self, angles: &LegAngles) -> ([Transform; MAX_CHAIN_JOINTS + 1], Transform) {
        let mut segments = [Transform::IDENTITY; MAX_CHAIN_JOINTS + 1];
        for (i, joint) in self.chain.iter().enumerate() {
            let motion = Transform::rotation_about(joint.axis, angles[joint.leg_index]);
            segments[i + 1] = segments[i].compose(&joint.fixed_before).compose(&motion);
        }
        let ground = segments[self.chain.len()].compose(&self.ground_fixed);
        (segments, ground)
    }

    /// Centre of mass of the upper body (every link above the base joint) in the
    /// ground frame (m).
    pub fn upper_body_com(&self, angles: &LegAngles) -> Vec3 {
        let (segments, ground) = self.frames(angles);
        ground.apply_inverse(scale(
            self.upper_moment(&segments, self.base_first_segment),
            1.0 / self.upper_mass_kg,
        ))
    }

    /// First moment `sum m p` (root frame, kg m) of the upper-body links on
    /// the segments `0..end`.
    fn upper_moment(&self, segments: &[Transform; MAX_CHAIN_JOINTS + 1], end: usize) -> Vec3 {
        let mut moment = [0.0; 3];
        for (s, t) in segments
            .iter()
            .enumerate()
            .take(end.min(self.base_first_segment))
        {
            moment = add(moment, self.segment_moment(s, t));
        }
        moment
    }

    /// First moment (root frame, kg m) of the upper-body links of segment `s`
    /// placed by `t`.
    fn segment_moment(&self, s: usize, t: &Transform) -> Vec3 {
        add(
            t.apply_direction(self.upper_segment_moment[s]),
            scale(t.translation, self.upper_segment_mass_kg[s]),
        )
    }

    /// Centre of mass of each mass group in the ground frame, written to `out`
    /// (length = number of groups; groups without mass get zeros).
    pub fn group_coms(&self, angles: &LegAngles, out: &mut [Vec3]) {
        let (segments, ground) = self.frames(angles);
        for v in out.iter_mut() {
            *v = [0.0; 3];
        }
        for m in &self.masses {
            if let Some(slot) = out.get_mut(m.group) {
                let p = ground.apply_inverse(segments[m.segment].apply(m.com_in_segment_m));
                *slot = add(*slot, scale(p, m.mass_kg));
            }
        }
        for (g, v) in out.iter_mut().enumerate() {
            let mass = self.group_mass_kg.get(g).copied().unwrap_or(0.0);
            if mass > 0.0 {
                *v = scale(*v, 1.0 / mass);
            }
        }
    }

    /// Mass of each group (kg).
    pub fn group_masses_kg(&self) -> &[f64] {
        &self.group_mass_kg
    }

    /// Centre of mass of the base (every link below the base joint) in the ground frame (m):
    /// constant, since the base is rigid with the ground frame.
    pub fn base_com(&self) -> Vec3 {
        self.base_com_m
    }

    /// Base mass (kg).
    pub fn base_mass_kg(&self) -> f64 {
        self.base_mass_kg
    }

    /// Upper-body mass (kg).
    pub fn upper_body_mass_kg(&self) -> f64 {
        self.upper_mass_kg
    }

    /// Horizontal offset `c - b` of the upper body's CoM from the base's CoM (m)
    /// and the upper body's CoM height (m).
    pub fn body_offset(&self, angles: &LegAngles) -> ([f64; 2], f64) {
        let c = self.upper_body_com(angles);
        ([c[0] - self.base_com_m[0], c[1] - self.base_com_m[1]], c[2])
    }

    /// The root link's (torso's) up axis in the ground frame, x and y components:
    /// `sin` of its forward and leftward lean for small roll.
    pub fn torso_lean(&self, angles: &LegAngles) -> [f64; 2] {
        let (_, ground) = self.frames(angles);
        // The root's z axis in the ground frame is the last row of ground.rotation.
        [ground.rotation[2][0], ground.rotation[2][1]]
    }

    /// Joint limits (lower, upper) in driver order (rad).
    pub fn limits_rad(&self) -> (LegAngles, LegAngles) {
        (self.lower_rad, self.upper_rad)
    }

    /// Leg joint names in driver order.
    pub fn joint_names(&self) -> &[String; 3] {
        &self.joint_names
    }

    /// The IK residual `(offset - target, lean_x - lean_target)` at `angles`,
    /// its exact Jacobian and the upper body's CoM height, from one pass
    /// over the chain (the same frames as [`frames`](Self::frames)).
    ///
    /// Rotating chain joint `i` (axis `w_i` through `o_i`, root frame) by
    /// `dq` turns everything downstream of it, the ground frame included,
    /// by `w_i dq` about `o_i`; seen from the ground frame the links upstream
    /// of it (segments `<= i`) turn by `-w_i dq`:
    /// `dp/dq_i = -R_G^T (w_i x (p - o_i))` for those links and 0 for the
    /// others, and the torso's up axis `R_G^T e_z` moves by `-R_G^T (w_i x e_z)`.
    fn evaluate(&self, angles: &LegAngles, target: [f64; 2], lean_target: f64) -> Evaluation {
        let mut segments = [Transform::IDENTITY; MAX_CHAIN_JOINTS + 1];
        let mut axes = [[0.0; 3]; MAX_CHAIN_JOINTS];
        let mut origins = [[0.0; 3]; MAX_CHAIN_JOINTS];
        for (i, joint) in self.chain.iter().enumerate() {
            let before = segments[i].compose(&joint.fixed_before);
            axes[i] = before.apply_direction(joint.axis);
            origins[i] = before.translation;
            let motion = Transform::rotation_about(joint.axis, angles[joint.leg_index]);
            segments[i + 1] = before.compose(&motion);
        }
        let ground = segments[self.chain.len()].compose(&self.ground_fixed);
        let r = &ground.rotation;
        let inverse_mass = 1.0 / self.upper_mass_kg;
        let com = ground.apply_inverse(scale(
            self.upper_moment(&segments, self.base_first_segment),
            inverse_mass,
        ));
        let residual = [
            com[0] - self.base_com_m[0] - target[0],
            com[1] - self.base_com_m[1] - target[1],
            r[2][0] - lean_target,
        ];
        let mut jacobian = [[0.0; 3]; 3];
        let mut moment = [0.0; 3];
        let mut mass = 0.0;
        for (i, joint) in self.chain.iter().enumerate() {
            if i < self.base_first_segment {
                moment = add(moment, self.segment_moment(i, &segments[i]));
                mass += self.upper_segment_mass_kg[i];
            }
            let w = axes[i];
            let d = mat_t_vec(r, cross(w, sub(moment, scale(origins[i], mass))));
            let k = joint.leg_index;
            jacobian[0][k] -= d[0] * inverse_mass;
            jacobian[1][k] -= d[1] * inverse_mass;
            // -(R^T (w x e_z))_x with w x e_z = (w_y, -w_x, 0)
            jacobian[2][k] -= r[0][0] * w[1] - r[1][0] * w[0];
        }
        Evaluation {
            residual,
            jacobian,
            height_m: com[2],
        }
    }

    /// Inverse kinematics: the joint angles that put the upper body's CoM at the
    /// horizontal offset `target_offset_m` = `c - b` from the base's CoM while the
    /// torso keeps the forward pitch `torso_pitch_rad` (0 = upright).
    ///
    /// Holding the torso's pitch (rather than the CoM height, which is maximal
    /// and stationary at the upright posture, so a height equation is singular
    /// there) gives a unique, well-conditioned solution; the CoM height then
    /// changes only to second order (see `docs/model.md`). Newton's method with
    /// the exact Jacobian (one pass over the chain per iterate), started from
    /// `initial` (the previous solution in a control loop), projected onto the
    /// joint limits. Allocation-free (except for the error text on failure).
    pub fn inverse(
        &self,
        target_offset_m: [f64; 2],
        torso_pitch_rad: f64,
        initial: LegAngles,
    ) -> Result<LegSolution, ModelError> {
        for (what, v) in [
            ("leg IK target x", target_offset_m[0]),
            ("leg IK target y", target_offset_m[1]),
            ("leg IK torso pitch", torso_pitch_rad),
        ] {
            if !v.is_finite() {
                return Err(ModelError::NotFinite {
                    what: what.to_string(),
                    value: v,
                });
            }
        }
        let lean_target = torso_pitch_rad.sin();
        let clamp = |q: &mut LegAngles| {
            for k in 0..3 {
                let v = if q[k].is_finite() { q[k] } else { 0.0 };
                q[k] = v.clamp(self.lower_rad[k], self.upper_rad[k]);
            }
        };
        let mut q = initial;
        clamp(&mut q);
        const TOLERANCE: f64 = 1e-13;
        const MAX_ITERATIONS: usize = 60;
        let norm = |r: &[f64; 3]| (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        let mut e = self.evaluate(&q, target_offset_m, lean_target);
        let out_of_reach = |reason: String| ModelError::OutOfReach {
            target_x_m: target_offset_m[0],
            target_y_m: target_offset_m[1],
            reason,
        };
        for iteration in 0..MAX_ITERATIONS {
            let r = e.residual;
            if norm(&r) < TOLERANCE {
                return Ok(LegSolution {
                    angles_rad: q,
                    upper_body_height_m: e.height_m,
                    iterations: iteration,
                });
            }
            let step = solve3(e.jacobian, [-r[0], -r[1], -r[2]]).ok_or_else(|| {
                out_of_reach("the leg Jacobian is singular at this posture".to_string())
            })?;
            // Backtracking on the residual norm, with projection onto the limits.
            let mut alpha = 1.0;
            let current = norm(&r);
            let mut accepted = false;
            for _ in 0..20 {
                let mut trial = [
                    q[0] + alpha * step[0],
                    q[1] + alpha * step[1],
                    q[2] + alpha * step[2],
                ];
                clamp(&mut trial);
                let et = self.evaluate(&trial, target_offset_m, lean_target);
                if norm(&et.residual) < current {
                    q = trial;
                    e = et;
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            if !accepted {
                let at_limit: Vec<&str> = (0..3)
                    .filter(|&k| q[k] <= self.lower_rad[k] || q[k] >= self.upper_rad[k])
                    .map(|k| self.joint_names[k].as_str())
                    .collect();
                let reason = if at_limit.is_empty() {
                    format!("no progress, residual {:.3e}", current)
                } else {
                    format!(
                        "joint(s) {} at their limit, residual {:.3e}",
                        at_limit.join(", "),
                        current
                    )
                };
                return Err(out_of_reach(reason));
            }
        }
        Err(out_of_reach(format!(
            "Newton did not converge in {MAX_ITERATIONS} iterations, residual {:.3e}",
            norm(&e.residual)
        )))
    }
}

/// Solve a 3x3 linear system by Gaussian elimination with partial pivoting.
pub(crate) fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> Option<[f64; 3]> {
    let scale_a = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(scale_a > 0.0) || !scale_a.is_finite() {
        return None;
    }
    for col in 0..3 {
        let pivot = (col..3).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-12 * scale_a {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..3 {
            let f = a[row][col] / a[col][col];
            for k in col..3 {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; 3];
    for row in (0..3).rev() {
        let mut s = b[row];
        for k in row + 1..3 {
            s -= a[row][k] * x[k];
        }
        x[row] = s / a[row][row];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_jacobian_matches_central_differences() {
        let model = crate::RobotModel::pepper().expect("model");
        let leg = &model.leg;
        let target = [0.01, -0.02];
        let lean_target = 0.05;
        for q in [[0.0; 3], [0.2, -0.3, 0.1], [-0.4, 0.5, -0.2]] {
            let e = leg.evaluate(&q, target, lean_target);
            let (offset, height) = leg.body_offset(&q);
            let lean = leg.torso_lean(&q);
            let expected = [
                offset[0] - target[0],
                offset[1] - target[1],
                lean[0] - lean_target,
            ];
            for i in 0..3 {
                assert!((e.residual[i] - expected[i]).abs() < 1e-15, "{e:?}");
            }
            assert!((e.height_m - height).abs() < 1e-15);
            const H: f64 = 1e-6;
            for k in 0..3 {
                let (mut qp, mut qm) = (q, q);
                qp[k] += H;
                qm[k] -= H;
                let rp = leg.evaluate(&qp, target, lean_target).residual;
                let rm = leg.evaluate(&qm, target, lean_target).residual;
                for i in 0..3 {
                    let fd = (rp[i] - rm[i]) / (2.0 * H);
                    assert!(
                        (e.jacobian[i][k] - fd).abs() < 1e-8,
                        "q {q:?}, d r{i} / d q{k}: {} vs {fd}",
                        e.jacobian[i][k]
                    );
                }
            }
        }
    }

    #[test]
    fn solve3_matches_known_solution() {
        let a = [[2.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 4.0]];
        let x = [1.0, -2.0, 0.5];
        let b = [
            a[0][0] * x[0] + a[0][1] * x[1] + a[0][2] * x[2],
            a[1][0] * x[0] + a[1][1] * x[1] + a[1][2] * x[2],
            a[2][0] * x[0] + a[2][1] * x[1] + a[2][2] * x[2],
        ];
        let s = solve3(a, b).expect("regular");
        for k in 0..3 {
            assert!((s[k] - x[k]).abs() < 1e-14);
        }
        assert!(
            solve3(
                [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]],
                [1.0, 2.0, 3.0]
            )
            .is_none()
        );
    }
}
