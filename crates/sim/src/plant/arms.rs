//! The arms as a body of their own while a gesture is scripted: on a joint
//! to the torso that holds every axis but the torso's x and y, along which
//! a stiff position servo (with the gesture's rate fed forward) moves them
//! as the script says. The torso feels the reaction of their acceleration,
//! so the plant's centre of mass and its dynamics move as with real arms.

use rapier3d_f64::prelude::*;

use super::PepperSim;
use crate::gesture::displacement_of;
use crate::robot::RobotDesc;

/// Natural frequency of the arms' position servo, rad/s (acceleration-based:
/// independent of the arms' mass); critically damped.
const SERVO_RATE_RAD_S: f64 = 60.0;

/// The arms' body and joint in the engine.
#[derive(Clone, Copy, Debug)]
pub(super) struct ArmsBody {
    pub body: RigidBodyHandle,
    pub joint: ImpulseJointHandle,
}

/// Insert the arms' body (at rest, `parent_pose` its parent's pose in the
/// world) and its joint, if the description has split them off.
pub(super) fn insert_arms(
    desc: &RobotDesc,
    parent_pose: Pose,
    parent: RigidBodyHandle,
    bodies: &mut RigidBodySet,
    impulse_joints: &mut ImpulseJointSet,
) -> Option<ArmsBody> {
    let arms = desc.arms.filter(|a| a.split)?;
    let body = bodies.insert(
        RigidBodyBuilder::dynamic()
            .pose(parent_pose * Pose::from_translation(arms.com_in_parent))
            .additional_mass_properties(arms.mass)
            .can_sleep(false)
            .linear_damping(0.0)
            .angular_damping(0.0)
            .build(),
    );
    let locked = JointAxesMask::LOCKED_FIXED_AXES & !(JointAxesMask::LIN_X | JointAxesMask::LIN_Y);
    let mut builder = GenericJointBuilder::new(locked)
        .local_frame1(Pose::from_translation(arms.com_in_parent))
        .local_frame2(Pose::IDENTITY)
        .contacts_enabled(false);
    for axis in [JointAxis::LinX, JointAxis::LinY] {
        builder = builder
            .motor_model(axis, MotorModel::AccelerationBased)
            .set_motor(
                axis,
                0.0,
                0.0,
                SERVO_RATE_RAD_S.powi(2),
                2.0 * SERVO_RATE_RAD_S,
            );
    }
    let joint = impulse_joints.insert(parent, body, builder.build(), true);
    Some(ArmsBody { body, joint })
}

impl PepperSim {
    /// The arms' servo targets at the end of the coming physics step.
    pub(super) fn drive_arms(&mut self, time_s: f64) {
        let Some(arms) = self.arms else {
            return;
        };
        let (p, v) = displacement_of(&self.settings.arm_gestures, time_s + self.params.dt);
        if let Some(joint) = self.impulse_joints.get_mut(arms.joint, false) {
            let (k, d) = (SERVO_RATE_RAD_S.powi(2), 2.0 * SERVO_RATE_RAD_S);
            joint.data.set_motor(JointAxis::LinX, p[0], v[0], k, d);
            joint.data.set_motor(JointAxis::LinY, p[1], v[1], k, d);
        }
    }

    /// The arms' mass and the world position of their centre of mass, if
    /// they are a body of their own.
    pub(super) fn arms_com(&self) -> Option<(f64, Vector)> {
        let arms = self.arms?;
        let mass = self.desc.arms?.mass.mass();
        Some((mass, self.bodies[arms.body].position().translation))
    }

    /// The arms' displacement from rest in the torso frame, m (zero without
    /// a gesture): what the gesture moved them by, as the plant has it.
    pub fn arm_displacement_m(&self) -> [f64; 2] {
        let (Some(arms), Some(desc)) = (self.arms, self.desc.arms) else {
            return [0.0; 2];
        };
        let parent = self.bodies[self.body_handles[desc.parent]].position();
        let at = parent.inverse_transform_point(self.bodies[arms.body].position().translation);
        let d = at - desc.com_in_parent;
        [d.x, d.y]
    }

    /// The mass of the arms' links ([`crate::ArmGesture`] moves them), kg
    /// (`None`: the URDF has no arms).
    pub fn arm_mass_kg(&self) -> Option<f64> {
        self.desc.arms.map(|a| a.mass.mass())
    }
}

#[cfg(test)]
mod tests {
    use omnimpc_hw_interface::CommandFrame;

    use crate::{ArmGesture, PepperSim, SimSettings};

    const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.urdf");

    /// The true CoM after `seconds` standing (zero commands) with `gestures`.
    fn com_after(gestures: Vec<ArmGesture>, seconds: f64) -> (PepperSim, [f64; 3]) {
        let settings = SimSettings {
            arm_gestures: gestures,
            ..SimSettings::default()
        };
        let mut sim = PepperSim::from_urdf_file(URDF, settings).unwrap();
        for _ in 0..(seconds / 0.01).round() as usize {
            sim.step(&CommandFrame::default()).unwrap();
        }
        let com = sim.ground_truth().com_m;
        (sim, com)
    }

    #[test]
    fn a_gesture_moves_the_true_com_by_the_arms_share() {
        let gesture = ArmGesture {
            start_s: 0.2,
            period_s: 2.0,
            cycles: 1,
            amplitude_m: [0.3, 0.1],
        };
        let (rest, rest_com) = com_after(Vec::new(), 1.2);
        let (moved, com) = com_after(vec![gesture], 1.2);
        let arms = moved.arm_mass_kg().unwrap();
        let total = rest.total_mass_kg();
        assert!((moved.total_mass_kg() - total).abs() < 1e-9);
        assert!((arms - 2.0 * 1.5341).abs() < 1e-9, "{arms}");
        // at mid-period the arms are out by the amplitude
        let d = moved.arm_displacement_m();
        assert!(
            (d[0] - 0.3).abs() < 0.01 && (d[1] - 0.1).abs() < 0.01,
            "{d:?}"
        );
        // the whole robot's CoM moves by the arms' share of it (the base is
        // held by its wheels; the torso recoils a little on its legs)
        for (axis, amplitude) in [(0, 0.3), (1, 0.1)] {
            let expected = arms * amplitude / total;
            let shift = com[axis] - rest_com[axis];
            assert!(
                (shift - expected).abs() < 0.15 * expected,
                "{axis}: {shift} {expected}"
            );
        }
        assert!(!moved.ground_truth().fallen);
    }
}
