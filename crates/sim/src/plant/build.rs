//! Building the plant: the physics world (ground, bodies, colliders, leg
//! joints with their servos) from the robot's description and the settings.

use std::collections::VecDeque;

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rapier3d_f64::glamx::DRot3;
use rapier3d_f64::prelude::*;

use super::PepperSim;
use crate::robot::{ColliderRole, RobotDesc};
use crate::{SimError, SimSettings};

fn axis_rotation(axis: Vector, angle: f64) -> Rotation {
    Rotation::from_axis_angle(axis, angle)
}

/// The engine's integration parameters for a physics step of `step_s`.
fn integration_parameters(step_s: f64) -> IntegrationParameters {
    let mut params = IntegrationParameters {
        dt: step_s,
        ..IntegrationParameters::default()
    };
    // 0.1 mm of allowed penetration (the default 5 mm would sink the wheels
    // into the ground and put the skirt, 1 mm above it, on the floor).
    params.normalized_allowed_linear_error = 1e-4;
    params.normalized_prediction_distance = 2e-3;
    params.num_solver_iterations = 4;
    params
}

/// Pose of every body relative to the root at the initial leg posture `q0`.
fn initial_body_poses(desc: &RobotDesc, q0: &[f64; 3]) -> Vec<Pose> {
    let mut rel: Vec<Pose> = Vec::with_capacity(desc.bodies.len());
    for (i, body) in desc.bodies.iter().enumerate() {
        let pose = match &body.parent {
            None => Pose::IDENTITY,
            Some((parent, joint)) => {
                let q = desc
                    .leg_joint_bodies
                    .iter()
                    .position(|b| *b == i)
                    .map(|k| q0[k])
                    .unwrap_or(0.0);
                rel[*parent]
                    * joint.origin
                    * Pose::from_rotation(axis_rotation(joint.axis, q))
                    * joint.origin_in_child.inverse()
            }
        };
        rel.push(pose);
    }
    rel
}

/// The robot's bodies and colliders as inserted in the engine.
struct PlacedBodies {
    body_handles: Vec<RigidBodyHandle>,
    wheel_colliders: [ColliderHandle; 3],
    hull_colliders: Vec<ColliderHandle>,
}

/// Insert every body of `desc` at `root_world * rel[i]` with its colliders
/// (frictionless wheel balls: the drives apply the traction; hull
/// colliders with friction). `ground` fills the wheel slots until set.
fn insert_bodies(
    desc: &RobotDesc,
    root_world: Pose,
    rel: &[Pose],
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
    ground: ColliderHandle,
) -> PlacedBodies {
    let mut body_handles = Vec::with_capacity(desc.bodies.len());
    let mut wheel_colliders = [ground; 3];
    let mut hull_colliders = Vec::new();
    for (i, body) in desc.bodies.iter().enumerate() {
        let handle = bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(root_world * rel[i])
                .additional_mass_properties(body.mass)
                .can_sleep(false)
                .linear_damping(0.0)
                .angular_damping(0.0)
                .build(),
        );
        for collider in &body.colliders {
            let (friction, rule) = match collider.role {
                ColliderRole::Wheel(_) => (0.0, CoefficientCombineRule::Min),
                ColliderRole::Hull => (0.5, CoefficientCombineRule::Average),
            };
            let c = colliders.insert_with_parent(
                ColliderBuilder::new(collider.shape.clone())
                    .position(collider.pose)
                    .density(0.0)
                    .friction(friction)
                    .friction_combine_rule(rule)
                    .restitution(0.0)
                    .build(),
                handle,
                bodies,
            );
            match collider.role {
                ColliderRole::Wheel(w) => wheel_colliders[w] = c,
                ColliderRole::Hull => hull_colliders.push(c),
            }
        }
        body_handles.push(handle);
    }
    PlacedBodies {
        body_handles,
        wheel_colliders,
        hull_colliders,
    }
}

/// The leg joints as inserted in the engine, in driver order, with their limits.
struct LegJoints {
    handles: [ImpulseJointHandle; 3],
    limits_rad: [(f64, f64); 3],
    effort_n_m: [f64; 3],
    velocity_rad_s: [f64; 3],
}

/// Insert a revolute joint with a position servo (the settings' stiffness
/// and damping, the joint's effort limit) between every body and its
/// parent; the leg joints' handles and limits in driver order.
fn insert_leg_joints(
    desc: &RobotDesc,
    settings: &SimSettings,
    body_handles: &[RigidBodyHandle],
    impulse_joints: &mut ImpulseJointSet,
) -> Result<LegJoints, SimError> {
    let mut leg_joint_handles: [Option<ImpulseJointHandle>; 3] = [None; 3];
    let mut leg_limits_rad = [(0.0, 0.0); 3];
    let mut leg_effort_n_m = [0.0; 3];
    let mut leg_velocity_rad_s = [0.0; 3];
    for (i, body) in desc.bodies.iter().enumerate() {
        let Some((parent, joint)) = &body.parent else {
            continue;
        };
        let basis = Pose::from_rotation(GenericJoint::complete_ang_frame(joint.axis));
        let data = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
            .local_frame1(joint.origin * basis)
            .local_frame2(joint.origin_in_child * basis)
            .contacts_enabled(false)
            .limits(JointAxis::AngX, [joint.lower_rad, joint.upper_rad])
            .motor_model(JointAxis::AngX, MotorModel::ForceBased)
            .motor_position(
                JointAxis::AngX,
                0.0,
                settings.leg_servo_stiffness_n_m_rad,
                settings.leg_servo_damping_n_m_s_rad,
            )
            .motor_max_force(JointAxis::AngX, joint.effort_n_m)
            .build();
        let handle = impulse_joints.insert(body_handles[*parent], body_handles[i], data, true);
        if let Some(k) = desc.leg_joint_bodies.iter().position(|b| *b == i) {
            leg_joint_handles[k] = Some(handle);
            leg_limits_rad[k] = (joint.lower_rad, joint.upper_rad);
            leg_effort_n_m[k] = joint.effort_n_m;
            leg_velocity_rad_s[k] = joint.velocity_rad_s;
        }
    }
    let mut handles = [ImpulseJointHandle::invalid(); 3];
    for (k, handle) in leg_joint_handles.iter().enumerate() {
        handles[k] = handle.ok_or_else(|| SimError::UrdfContent {
            path: String::from("<robot>"),
            what: format!(
                "leg joint `{}` was not created",
                omnimpc_hw_interface::LEG_JOINT_NAMES[k]
            ),
        })?;
    }
    Ok(LegJoints {
        handles,
        limits_rad: leg_limits_rad,
        effort_n_m: leg_effort_n_m,
        velocity_rad_s: leg_velocity_rad_s,
    })
}

impl PepperSim {
    /// The plant for `desc` with `settings` (validated), at rest with its
    /// footprint at the ground origin, the first sensor frame queued.
    pub(super) fn from_description(
        desc: RobotDesc,
        settings: SimSettings,
    ) -> Result<Self, SimError> {
        settings.validate()?;
        let step_s = settings.physics_step_ns as f64 * 1e-9;
        let params = integration_parameters(step_s);

        // The base starts with its footprint at the ground origin.
        let (pitch_deg, roll_deg) = settings.slope_at_deg(0.0);
        let g = settings.gravity_for_slope_m_s2(pitch_deg, roll_deg);
        let gravity = Vector::new(g[0], g[1], g[2]);

        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let multibody_joints = MultibodyJointSet::new();
        let mut impulse_joints = ImpulseJointSet::new();

        let ground_body = bodies.insert(RigidBodyBuilder::fixed().build());
        let ground = colliders.insert_with_parent(
            ColliderBuilder::cuboid(200.0, 200.0, 1.0)
                .translation(Vector::new(0.0, 0.0, -1.0))
                .friction(0.6)
                .restitution(0.0)
                .build(),
            ground_body,
            &mut bodies,
        );

        let q0 = settings.initial_leg_joint_positions_rad;
        let rel = initial_body_poses(&desc, &q0);
        // Put base_footprint at the ground origin, upright.
        let base_world = desc.footprint_in_base.inverse();
        let root_world = base_world * rel[desc.base_body].inverse();
        let placed = insert_bodies(&desc, root_world, &rel, &mut bodies, &mut colliders, ground);
        let legs = insert_leg_joints(&desc, &settings, &placed.body_handles, &mut impulse_joints)?;
        let arms = desc.arms.filter(|a| a.split).and_then(|a| {
            super::arms::insert_arms(
                &desc,
                root_world * rel[a.parent],
                placed.body_handles[a.parent],
                &mut bodies,
                &mut impulse_joints,
            )
        });

        let period_ns = settings.control_period_ns;
        let delay_frames = (settings.sensor_latency_ns / period_ns) as usize;
        let seed = settings.noise.seed;
        let push_count = settings.pushes.len();
        let mut sim = Self {
            settings,
            desc,
            gravity,
            slope_rad: [pitch_deg.to_radians(), roll_deg.to_radians()],
            ground_rate_rad_s: Vector::ZERO,
            base_rotation_before_step: DRot3::IDENTITY,
            params,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders,
            impulse_joints,
            multibody_joints,
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            body_handles: placed.body_handles,
            leg_joints: legs.handles,
            leg_limits_rad: legs.limits_rad,
            leg_effort_n_m: legs.effort_n_m,
            leg_velocity_rad_s: legs.velocity_rad_s,
            wheel_colliders: placed.wheel_colliders,
            hull_colliders: placed.hull_colliders,
            ground,
            steps_done: 0,
            wheel_targets_rad_s: [0.0; 3],
            leg_targets_rad: q0,
            leg_motor_rad: q0,
            leg_motor_applied: [[f64::NAN; 4]; 3],
            wheel_slip_integral_m: [0.0; 3],
            wheel_normal_force_n: [0.0; 3],
            wheel_traction_n: [0.0; 3],
            wheel_spin: [None; 3],
            hull_touching: false,
            push_anchors: vec![None; push_count],
            imu_previous_velocity: Vector::ZERO,
            frames: VecDeque::with_capacity(delay_frames + 2),
            delay_frames,
            rng: ChaCha8Rng::seed_from_u64(seed),
            fallen: false,
            arms,
        };
        sim.base_rotation_before_step = sim.base().position().rotation;
        let frame = sim.measure();
        sim.frames.push_back(frame);
        Ok(sim)
    }
}
