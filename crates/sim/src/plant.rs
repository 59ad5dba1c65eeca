//! The physics plant: Pepper's bodies on rapier3d-f64, wheel drives, leg servos, sensors.

use std::collections::VecDeque;
use std::path::Path;

use omnimpc_hw_interface::{CommandFrame, HwError, RobotDriver, SensorFrame};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rapier3d_f64::glamx::{DRot3, EulerRot};
use rapier3d_f64::prelude::*;

use crate::robot::RobotDesc;
use crate::truth::{GroundTruth, SupportEdge};

mod arms;
mod build;
mod spin;
use crate::{SimError, SimSettings};

/// Numerical floor on a contact's normal force for the wheel to count as touching, N.
const TOUCH_FORCE_N: f64 = 1e-6;

/// Height of the base IMU above the ground frame's origin (docs/pepper.md: about 7 cm), m.
const IMU_HEIGHT_M: f64 = 0.07;

/// A simulated Pepper: a free-floating chain of rigid bodies (torso, Hip, Pelvis, Tibia with
/// its three wheels) on a ground plane, driven through [`RobotDriver`].
///
/// The world frame is the ground frame of docs/math.md: origin on the ground, `z`
/// normal to it; a slope tilts gravity, not the ground.
///
/// ```
/// use omnimpc_hw_interface::{CommandFrame, RobotDriver};
/// use omnimpc_sim::{PepperSim, SimSettings};
///
/// let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.urdf");
/// let mut sim = PepperSim::from_urdf_file(urdf, SimSettings::default())?;
/// for _ in 0..10 {
///     let sensors = sim.read_sensors()?;
///     let commands = CommandFrame { timestamp_ns: sensors.timestamp_ns, ..CommandFrame::default() };
///     sim.write_commands(&commands)?;
/// }
/// assert_eq!(sim.time_ns(), 100_000_000);
/// assert!(!sim.ground_truth().fallen);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct PepperSim {
    settings: SimSettings,
    desc: RobotDesc,
    gravity: Vector,
    /// The slope (pitch, roll) where the base is, rad (as of the last step).
    slope_rad: [f64; 2],
    /// Rotation rate of the ground under the base (the slope changing along
    /// the path as the base moves), ground frame, rad/s.
    ground_rate_rad_s: Vector,
    /// The base's orientation before the last physics step: the gyroscope
    /// reads the rotation over that step (see `measure`).
    base_rotation_before_step: DRot3,
    params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    body_handles: Vec<RigidBodyHandle>,
    leg_joints: [ImpulseJointHandle; 3],
    leg_limits_rad: [(f64, f64); 3],
    leg_effort_n_m: [f64; 3],
    leg_velocity_rad_s: [f64; 3],
    wheel_colliders: [ColliderHandle; 3],
    hull_colliders: Vec<ColliderHandle>,
    ground: ColliderHandle,
    steps_done: u64,
    wheel_targets_rad_s: [f64; 3],
    leg_targets_rad: [f64; 3],
    leg_motor_rad: [f64; 3],
    /// The leg motors' (target, stiffness, damping, effort) last given to the
    /// engine (NaN before the first step: never equal).
    leg_motor_applied: [[f64; 4]; 3],
    wheel_slip_integral_m: [f64; 3],
    wheel_normal_force_n: [f64; 3],
    wheel_traction_n: [f64; 3],
    /// Each grounded wheel's sliding state (`None`: it grips).
    wheel_spin: [Option<spin::Spin>; 3],
    hull_touching: bool,
    push_anchors: Vec<Option<(usize, Vector)>>,
    imu_previous_velocity: Vector,
    frames: VecDeque<SensorFrame>,
    delay_frames: usize,
    rng: ChaCha8Rng,
    fallen: bool,
    /// The arms' body and joint while a gesture is scripted.
    arms: Option<arms::ArmsBody>,
}

impl PepperSim {
    /// Build the plant from a URDF file (e.g. `data/pepper.urdf`).
    pub fn from_urdf_file(path: impl AsRef<Path>, settings: SimSettings) -> Result<Self, SimError> {
        let mut desc = RobotDesc::from_urdf_file(path.as_ref())?;
        desc.split_arms_for(&settings)?;
        Self::from_description(desc, settings)
    }

    /// Build the plant from URDF text; `source` names it in error messages.
    pub fn from_urdf_str(
        text: &str,
        source: &str,
        settings: SimSettings,
    ) -> Result<Self, SimError> {
        let mut desc = RobotDesc::from_urdf_str(text, source)?;
        desc.split_arms_for(&settings)?;
        Self::from_description(desc, settings)
    }

    /// The settings the plant runs with.
    pub fn settings(&self) -> &SimSettings {
        &self.settings
    }

    /// Simulated time, ns since the start.
    pub fn time_ns(&self) -> u64 {
        self.steps_done * self.settings.physics_step_ns
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.time_ns() as f64 * 1e-9
    }

    /// Total mass of the simulated robot, kg.
    pub fn total_mass_kg(&self) -> f64 {
        self.desc.total_mass_kg()
    }

    fn base(&self) -> &RigidBody {
        &self.bodies[self.body_handles[self.desc.base_body]]
    }

    fn wheel_centre_world(&self, wheel: usize) -> Vector {
        self.base()
            .position()
            .transform_point(self.desc.wheels[wheel].centre_in_base)
    }

    /// Drive direction of a wheel in the world, projected on the ground plane.
    fn wheel_drive_world(&self, wheel: usize) -> Vector {
        let w = &self.desc.wheels[wheel];
        let t_base = w.spin_axis_in_base.cross(Vector::Z);
        let t = self.base().position().rotation * t_base;
        let flat = Vector::new(t.x, t.y, 0.0);
        if flat.length() > 1e-9 {
            flat.normalize()
        } else {
            t
        }
    }

    fn wheel_contact_world(&self, wheel: usize) -> Vector {
        self.wheel_centre_world(wheel) - Vector::Z * self.desc.wheels[wheel].radius_m
    }

    fn wheel_rim_speed_m_s(&self, wheel: usize) -> f64 {
        let p = self.wheel_contact_world(wheel);
        self.wheel_drive_world(wheel)
            .dot(self.base().velocity_at_point(p))
    }

    fn leg_joint_angle_rad(&self, k: usize) -> f64 {
        let Some(joint) = self.impulse_joints.get(self.leg_joints[k]) else {
            return 0.0;
        };
        let frame1 =
            self.bodies[joint.body1()].position().rotation * joint.data.local_frame1.rotation;
        let frame2 =
            self.bodies[joint.body2()].position().rotation * joint.data.local_frame2.rotation;
        // The joint rotates frame 2 about frame 1's x axis.
        let relative = frame1.inverse() * frame2;
        let (x, w) = if relative.w < 0.0 {
            (-relative.x, -relative.w)
        } else {
            (relative.x, relative.w)
        };
        2.0 * x.atan2(w)
    }

    fn pair_normal_force_n(&self, collider: ColliderHandle, dt: f64) -> f64 {
        self.narrow_phase
            .contact_pair(collider, self.ground)
            .map(|pair| pair.total_impulse_magnitude() / dt)
            .unwrap_or(0.0)
    }

    fn update_contacts(&mut self) {
        let dt = self.params.dt;
        for w in 0..3 {
            self.wheel_normal_force_n[w] = self.pair_normal_force_n(self.wheel_colliders[w], dt);
        }
        self.hull_touching = self
            .hull_colliders
            .iter()
            .any(|c| self.pair_normal_force_n(*c, dt) > TOUCH_FORCE_N);
    }

    fn apply_wheel_drives(&mut self) {
        let dt = self.params.dt;
        let kp = self.settings.wheel_servo_stiffness_n_m;
        let kd = self.settings.wheel_servo_damping_n_s_m;
        for w in 0..3 {
            let normal = self.wheel_normal_force_n[w];
            if normal <= TOUCH_FORCE_N {
                self.wheel_slip_integral_m[w] = 0.0;
                self.wheel_traction_n[w] = 0.0;
                self.wheel_spin[w] = None;
                continue;
            }
            let wheel = self.desc.wheels[w];
            let motor_cap = wheel.torque_limit_n_m / wheel.radius_m;
            let friction_cap = self.settings.wheel_friction_mu * normal;
            let ground = self.wheel_rim_speed_m_s(w);
            let target = wheel.radius_m * self.wheel_targets_rad_s[w];
            // A sliding wheel grips again once its rim is back at the ground's speed.
            if let Some(spin) = self.wheel_spin[w]
                && (spin.rim_m_s - ground) * spin.direction <= 0.0
            {
                self.wheel_spin[w] = None;
            }
            let force = match self.wheel_spin[w] {
                Some(spin) => self.slide(w, spin, friction_cap, motor_cap, target),
                None => {
                    let limit = motor_cap.min(friction_cap);
                    let slip = target - ground;
                    let mut integral = self.wheel_slip_integral_m[w] + slip * dt;
                    if kp > 0.0 {
                        integral = integral.clamp(-limit / kp, limit / kp);
                    }
                    self.wheel_slip_integral_m[w] = integral;
                    let demand = kp * integral + kd * slip;
                    if self.settings.wheel_rim_slides
                        && friction_cap < motor_cap
                        && demand.abs() > friction_cap
                    {
                        // Friction-limited: the rim starts sliding.
                        let spin = spin::Spin {
                            rim_m_s: ground,
                            direction: demand.signum(),
                        };
                        self.slide(w, spin, friction_cap, motor_cap, target)
                    } else {
                        let mut force = demand.clamp(-limit, limit);
                        let tau = self.settings.wheel_tyre_relaxation_s;
                        if tau > 0.0 {
                            let previous = self.wheel_traction_n[w];
                            force = previous + (force - previous) * dt / (tau + dt);
                        }
                        force
                    }
                }
            };
            self.wheel_traction_n[w] = force;
            let direction = self.wheel_drive_world(w);
            let point = self.wheel_contact_world(w);
            let handle = self.body_handles[self.desc.base_body];
            self.add_force_at(handle, direction * force, point);
            let roller = self.settings.wheel_roller_friction_n_s_m;
            if roller > 0.0 {
                let across = Vector::Z.cross(direction);
                let sliding = across.dot(self.base().velocity_at_point(point));
                let cap = self.settings.wheel_friction_mu * normal;
                let resist = (-roller * sliding).clamp(-cap, cap);
                self.add_force_at(handle, across * resist, point);
            }
        }
    }

    /// One physics step of wheel `w` sliding (`spin`): the servo spins the
    /// rim against kinetic friction (`friction_cap` against the sliding), which
    /// is also the traction on the base (returned, N).
    fn slide(
        &mut self,
        w: usize,
        spin: spin::Spin,
        friction_cap: f64,
        motor_cap: f64,
        target: f64,
    ) -> f64 {
        let radius = self.desc.wheels[w].radius_m;
        let friction = friction_cap * spin.direction;
        let step = spin::SpinStep {
            rim_mass_kg: self.settings.wheel_spin_inertia_kg_m2 / (radius * radius),
            dt_s: self.params.dt,
            kp: self.settings.wheel_servo_stiffness_n_m,
            kd: self.settings.wheel_servo_damping_n_s_m,
            motor_cap_n: motor_cap,
            target_m_s: target,
            friction_n: friction,
        };
        let (rim, integral) = step.advance(spin.rim_m_s, self.wheel_slip_integral_m[w]);
        self.wheel_slip_integral_m[w] = integral;
        self.wheel_spin[w] = Some(spin::Spin {
            rim_m_s: rim,
            ..spin
        });
        friction
    }

    /// The speed wheel `w`'s encoder reads at its rim, m/s: the ground's
    /// speed under it while it grips, its own while it slides.
    fn wheel_encoder_rim_m_s(&self, w: usize) -> f64 {
        match self.wheel_spin[w] {
            Some(spin) => spin.rim_m_s,
            None => self.wheel_rim_speed_m_s(w),
        }
    }

    /// Centre of mass of a body in the world: its frame's origin (the
    /// description puts every body frame at the body's centre of mass); valid
    /// before the engine's first step too.
    fn body_com(&self, handle: RigidBodyHandle) -> Vector {
        self.bodies[handle].position().translation
    }

    fn add_force_at(&mut self, handle: RigidBodyHandle, force: Vector, point: Vector) {
        let lever = point - self.body_com(handle);
        let body = &mut self.bodies[handle];
        body.add_force(force, false);
        body.add_torque(lever.cross(force), false);
    }

    /// The body containing height `h` over the base centre: the segment between its joints.
    fn body_at_height(&self, height_m: f64) -> usize {
        let mut best = self.desc.base_body;
        let mut best_gap = f64::INFINITY;
        for (i, body) in self.desc.bodies.iter().enumerate() {
            let pose = self.bodies[self.body_handles[i]].position();
            let com_z = self.body_com(self.body_handles[i]).z;
            let mut joint_heights = Vec::new();
            if let Some((parent, joint)) = &body.parent {
                let parent_pose = self.bodies[self.body_handles[*parent]].position();
                joint_heights.push((*parent_pose * joint.origin).translation.z);
            }
            for other in &self.desc.bodies {
                if let Some((parent, joint)) = &other.parent
                    && *parent == i
                {
                    joint_heights.push((*pose * joint.origin).translation.z);
                }
            }
            let lo_hi = match joint_heights.as_slice() {
                [] => (f64::NEG_INFINITY, f64::INFINITY),
                [h] if *h <= com_z => (*h, f64::INFINITY),
                [h] => (f64::NEG_INFINITY, *h),
                many => (
                    many.iter().copied().fold(f64::INFINITY, f64::min),
                    many.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                ),
            };
            let gap = if height_m >= lo_hi.0 && height_m <= lo_hi.1 {
                0.0
            } else {
                (com_z - height_m).abs()
            };
            if gap < best_gap {
                best_gap = gap;
                best = i;
            }
        }
        best
    }

    fn apply_pushes(&mut self, time_s: f64) {
        for p in 0..self.settings.pushes.len() {
            let push = self.settings.pushes[p].clone();
            let force = push.force_at_n(time_s);
            if force <= 0.0 {
                if time_s >= push.start_s + push.duration_s {
                    self.push_anchors[p] = None;
                }
                continue;
            }
            let anchor = match self.push_anchors[p] {
                Some(anchor) => anchor,
                None => {
                    let footprint = *self.base().position() * self.desc.footprint_in_base;
                    let point = Vector::new(
                        footprint.translation.x,
                        footprint.translation.y,
                        push.height_m,
                    );
                    let body = self.body_at_height(push.height_m);
                    let local = self.bodies[self.body_handles[body]]
                        .position()
                        .inverse_transform_point(point);
                    self.push_anchors[p] = Some((body, local));
                    (body, local)
                }
            };
            let handle = self.body_handles[anchor.0];
            let point = self.bodies[handle].position().transform_point(anchor.1);
            let dir = push.direction_deg.to_radians();
            let f = Vector::new(dir.cos(), dir.sin(), 0.0) * force;
            self.add_force_at(handle, f, point);
        }
    }

    fn apply_leg_servos(&mut self) {
        let dt = self.params.dt;
        let half_band = 0.5 * self.settings.leg_backlash_rad;
        let k = self.settings.leg_servo_stiffness_n_m_rad;
        let d = self.settings.leg_servo_damping_n_m_s_rad;
        for j in 0..3 {
            // The motor side moves to the target at the joint's velocity limit.
            let max_step = self.leg_velocity_rad_s[j] * dt;
            let error = self.leg_targets_rad[j] - self.leg_motor_rad[j];
            self.leg_motor_rad[j] += error.clamp(-max_step, max_step);
            let motor = self.leg_motor_rad[j];
            let link_angle = self.leg_joint_angle_rad(j);
            // Backlash: inside the dead band the link is free; outside it the
            // servo pulls the link to the band's edge.
            let effort = self.leg_effort_n_m[j];
            let (target, stiffness, damping, effort) = if half_band <= 0.0 {
                (motor, k, d, effort)
            } else if link_angle > motor + half_band {
                (motor + half_band, k, d, effort)
            } else if link_angle < motor - half_band {
                (motor - half_band, k, d, effort)
            } else {
                // A motor with zero gains still locks the velocity: free it by
                // giving it no torque at all.
                (link_angle, 0.0, 0.0, 0.0)
            };
            // Touching a joint invalidates the engine's joint assembly (it
            // is rebuilt in the next step): only when the motor changed.
            let motor_now = [target, stiffness, damping, effort];
            if self.leg_motor_applied[j].map(f64::to_bits) == motor_now.map(f64::to_bits) {
                continue;
            }
            if let Some(joint) = self.impulse_joints.get_mut(self.leg_joints[j], false) {
                joint
                    .data
                    .set_motor_position(JointAxis::AngX, target, stiffness, damping)
                    .set_motor_max_force(JointAxis::AngX, effort);
                self.leg_motor_applied[j] = motor_now;
            }
        }
    }

    /// Turn gravity to the slope where the base is now, and keep the rate at
    /// which the ground under the base turns (the gyroscope reads it: the
    /// robot's true rotation is the ground's plus its own on the ground).
    fn follow_slope_ramps(&mut self) {
        let footprint = *self.base().position() * self.desc.footprint_in_base;
        let (pitch_deg, roll_deg) = self.settings.slope_at_deg(footprint.translation.x);
        let slope = [pitch_deg.to_radians(), roll_deg.to_radians()];
        let dt = self.params.dt;
        // The ground turned by -d(pitch) about y and +d(roll) about x (small
        // changes per step: the rotations commute to first order).
        self.ground_rate_rad_s = Vector::new(
            (slope[1] - self.slope_rad[1]) / dt,
            -(slope[0] - self.slope_rad[0]) / dt,
            0.0,
        );
        self.slope_rad = slope;
        let g = self.settings.gravity_for_slope_m_s2(pitch_deg, roll_deg);
        self.gravity = Vector::new(g[0], g[1], g[2]);
    }

    fn physics_step(&mut self) -> Result<(), SimError> {
        let time_s = self.time_s();
        if self.steps_done == 0 {
            // later steps have them from the end of the step before
            self.update_contacts();
        }
        for handle in &self.body_handles {
            let body = &mut self.bodies[*handle];
            body.reset_forces(false);
            body.reset_torques(false);
        }
        self.apply_wheel_drives();
        self.apply_pushes(time_s);
        self.apply_leg_servos();
        self.drive_arms(time_s);
        if !self.settings.slope_ramps.is_empty() {
            self.follow_slope_ramps();
        }
        self.base_rotation_before_step = self.base().position().rotation;
        self.pipeline.step(
            self.gravity,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
        self.steps_done += 1;
        let base = self.base();
        let p = base.position().translation;
        if !(p.is_finite() && base.linvel().is_finite() && base.angvel().is_finite()) {
            return Err(SimError::Diverged {
                time_s: self.time_s(),
                what: "base pose or velocity".to_owned(),
            });
        }
        self.update_contacts();
        let tilt = self.tilt_rad();
        if self.hull_touching || tilt > self.settings.fall_tilt_deg.to_radians() {
            self.fallen = true;
        }
        Ok(())
    }

    /// Change the wheel/ground friction coefficient from now on (a patch of
    /// slippery floor: the fault runs' wheel slip); the other settings stay.
    pub fn set_wheel_friction_mu(&mut self, mu: f64) {
        self.settings.wheel_friction_mu = mu;
    }

    /// Advance one control period with the given commands (clamped to the
    /// wheel speed limit and the leg joints' URDF limits).
    pub fn step(&mut self, commands: &CommandFrame) -> Result<(), SimError> {
        for (i, v) in commands.wheel_speed_targets_rad_s.iter().enumerate() {
            if !v.is_finite() {
                return Err(SimError::NonFiniteCommand {
                    field: format!("wheel_speed_targets_rad_s[{i}]"),
                    value: *v,
                });
            }
        }
        for (i, v) in commands.leg_joint_targets_rad.iter().enumerate() {
            if !v.is_finite() {
                return Err(SimError::NonFiniteCommand {
                    field: format!("leg_joint_targets_rad[{i}]"),
                    value: *v,
                });
            }
        }
        let limit = self.settings.wheel_speed_limit_rad_s;
        for w in 0..3 {
            self.wheel_targets_rad_s[w] =
                commands.wheel_speed_targets_rad_s[w].clamp(-limit, limit);
        }
        for j in 0..3 {
            let (lo, hi) = self.leg_limits_rad[j];
            self.leg_targets_rad[j] = commands.leg_joint_targets_rad[j].clamp(lo, hi);
        }
        for _ in 0..self.settings.substeps() {
            self.physics_step()?;
        }
        let frame = self.measure();
        self.frames.push_back(frame);
        while self.frames.len() > self.delay_frames + 1 {
            self.frames.pop_front();
        }
        Ok(())
    }

    /// The sensor frame the controller sees now (delayed by the sensor latency).
    pub fn sensors(&self) -> SensorFrame {
        self.frames.front().copied().unwrap_or_default()
    }

    fn imu_point_world(&self) -> Vector {
        let imu_in_base =
            self.desc
                .footprint_in_base
                .transform_point(Vector::new(0.0, 0.0, IMU_HEIGHT_M));
        self.base().position().transform_point(imu_in_base)
    }

    fn gaussian(&mut self, std_dev: f64) -> f64 {
        if std_dev > 0.0 {
            let n: f64 = StandardNormal.sample(&mut self.rng);
            std_dev * n
        } else {
            0.0
        }
    }

    /// Take a sensor reading of the current state (noise included).
    fn measure(&mut self) -> SensorFrame {
        let period_s = self.settings.control_period_ns as f64 * 1e-9;
        let imu_velocity = self.base().velocity_at_point(self.imu_point_world());
        let acceleration = if self.steps_done == 0 {
            Vector::ZERO
        } else {
            (imu_velocity - self.imu_previous_velocity) / period_s
        };
        self.imu_previous_velocity = imu_velocity;
        let rotation = self.base().position().rotation;
        let specific_force = rotation.inverse() * (acceleration - self.gravity);
        // The gyroscope reads the rotation the base really went through over
        // the last physics step (body frame), not the solver's angular
        // velocity: rapier's contact position corrections turn the body without
        // showing in `angvel()`, and a real gyro integrates to the real
        // attitude (docs/sim.md).
        let gyro = body_rate_rad_s(self.base_rotation_before_step, rotation, self.params.dt)
            + rotation.inverse() * self.ground_rate_rad_s;
        let mut frame = SensorFrame {
            timestamp_ns: self.time_ns(),
            ..SensorFrame::default()
        };
        for w in 0..3 {
            frame.wheel_speeds_rad_s[w] = if self.wheel_normal_force_n[w] > TOUCH_FORCE_N {
                self.wheel_encoder_rim_m_s(w) / self.desc.wheels[w].radius_m
            } else {
                self.wheel_targets_rad_s[w]
            };
        }
        for j in 0..3 {
            frame.leg_joint_positions_rad[j] = self.leg_joint_angle_rad(j);
        }
        frame.imu_accelerometer_m_s2 = [specific_force.x, specific_force.y, specific_force.z];
        frame.imu_gyroscope_rad_s = [gyro.x, gyro.y, gyro.z];
        let noise = self.settings.noise.clone();
        for w in 0..3 {
            frame.wheel_speeds_rad_s[w] += self.gaussian(noise.wheel_speed_rad_s);
        }
        for j in 0..3 {
            frame.leg_joint_positions_rad[j] += self.gaussian(noise.leg_joint_rad);
        }
        for a in 0..3 {
            frame.imu_accelerometer_m_s2[a] += self.gaussian(noise.accelerometer_m_s2);
        }
        for a in 0..3 {
            frame.imu_gyroscope_rad_s[a] += self.gaussian(noise.gyroscope_rad_s);
        }
        frame
    }

    fn tilt_rad(&self) -> f64 {
        let z = self.base().position().rotation * Vector::Z;
        z.z.clamp(-1.0, 1.0).acos()
    }

    /// The ground slope (pitch, roll) where the base is, degrees: the constant
    /// slope plus the [`crate::SlopeRamp`]s passed so far.
    pub fn slope_here_deg(&self) -> (f64, f64) {
        (
            self.slope_rad[0].to_degrees(),
            self.slope_rad[1].to_degrees(),
        )
    }

    /// The true state of the robot, for tests and reports (never seen by a controller).
    pub fn ground_truth(&self) -> GroundTruth {
        let base = self.base();
        let footprint = *base.position() * self.desc.footprint_in_base;
        let (yaw, pitch, roll) = footprint.rotation.to_euler(EulerRot::ZYX);
        let v = base.velocity_at_point(footprint.translation);
        let w = base.angvel();
        let (s, c) = yaw.sin_cos();
        let touching = [0, 1, 2].map(|i| self.wheel_normal_force_n[i] > TOUCH_FORCE_N);
        let total_normal: f64 = self.wheel_normal_force_n.iter().sum();
        let cop = if total_normal > TOUCH_FORCE_N {
            let mut acc = Vector::ZERO;
            for i in 0..3 {
                acc += self.wheel_contact_world(i) * self.wheel_normal_force_n[i];
            }
            let p = acc / total_normal;
            Some([p.x, p.y])
        } else {
            None
        };
        let mut mass = 0.0;
        let mut moment = Vector::ZERO;
        for (i, handle) in self.body_handles.iter().enumerate() {
            let body_mass = self.desc.bodies[i].mass.mass();
            mass += body_mass;
            moment += self.body_com(*handle) * body_mass;
        }
        if let Some((arms_mass, arms_com)) = self.arms_com() {
            mass += arms_mass;
            moment += arms_com * arms_mass;
        }
        let com = moment / mass.max(f64::MIN_POSITIVE);
        let tilt_edge = match touching {
            [true, true, false] => Some(SupportEdge::Front),
            [true, false, true] => Some(SupportEdge::Left),
            [false, true, true] => Some(SupportEdge::Right),
            _ => None,
        };
        let wheel_contact_points_m = [0, 1, 2].map(|i| {
            let p = self.wheel_contact_world(i);
            [p.x, p.y, p.z]
        });
        GroundTruth {
            time_s: self.time_s(),
            base_position_m: footprint.translation.to_array(),
            base_yaw_rad: yaw,
            base_pitch_rad: pitch,
            base_roll_rad: roll,
            base_velocity_m_s: v.to_array(),
            base_angular_velocity_rad_s: w.to_array(),
            base_twist_in_heading: [c * v.x + s * v.y, -s * v.x + c * v.y, w.z],
            tilt_rad: self.tilt_rad(),
            tilt_edge,
            wheels_touching: touching,
            wheel_normal_forces_n: self.wheel_normal_force_n,
            wheel_traction_forces_n: self.wheel_traction_n,
            wheel_contact_points_m,
            cop_m: cop,
            com_m: com.to_array(),
            leg_joint_positions_rad: [0, 1, 2].map(|j| self.leg_joint_angle_rad(j)),
            hull_touching_ground: self.hull_touching,
            fallen: self.fallen,
            wheel_slip_m_s: [0, 1, 2].map(|w| {
                if self.wheel_normal_force_n[w] > TOUCH_FORCE_N {
                    self.desc.wheels[w].radius_m * self.wheel_targets_rad_s[w]
                        - self.wheel_rim_speed_m_s(w)
                } else {
                    0.0
                }
            }),
            wheel_sliding_m_s: [0, 1, 2]
                .map(|w| self.wheel_encoder_rim_m_s(w) - self.wheel_rim_speed_m_s(w)),
        }
    }
}

impl RobotDriver for PepperSim {
    fn cycle_period_ns(&self) -> u64 {
        self.settings.control_period_ns
    }

    fn read_sensors(&mut self) -> Result<SensorFrame, HwError> {
        Ok(self.sensors())
    }

    fn write_commands(&mut self, commands: &CommandFrame) -> Result<(), HwError> {
        self.step(commands).map_err(|error| match error {
            SimError::NonFiniteCommand { field, value } => HwError::OutOfRange {
                field,
                value,
                min: f64::MIN,
                max: f64::MAX,
            },
            other => HwError::Fault {
                device: "PepperSim".to_owned(),
                reason: other.to_string(),
            },
        })
    }
}

/// The mean body-frame rotation rate that takes the orientation `before` to
/// `after` in `dt_s`, rad/s: the rotation vector of `before^-1 after` over `dt_s`
/// (shortest way round; exact for a constant rate).
fn body_rate_rad_s(before: DRot3, after: DRot3, dt_s: f64) -> Vector {
    let mut q = before.inverse() * after;
    if q.w < 0.0 {
        q = -q;
    }
    let v = Vector::new(q.x, q.y, q.z);
    let s = v.length();
    // angle / s = 2 atan2(s, w) / s, which tends to 2 / w as s -> 0.
    let scale = if s > 1e-12 {
        2.0 * s.atan2(q.w) / s
    } else {
        2.0 / q.w.max(1e-12)
    };
    v * (scale / dt_s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Push;

    const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.urdf");

    #[test]
    fn the_gyro_rate_is_the_rotation_vector_of_the_step() {
        // A body yawed by 0.7 rad and tilted by 0.2 rad turns at a constant
        // body rate w for dt: after = before * exp(w dt).
        let before = DRot3::from_rotation_z(0.7) * DRot3::from_rotation_x(0.2);
        for w in [
            Vector::new(0.3, -0.2, 0.1),
            Vector::new(0.0, 1e-9, 0.0),
            Vector::new(-4.0, 0.0, 2.0),
        ] {
            let dt = 1e-3;
            let after = before * DRot3::from_scaled_axis(w * dt);
            let measured = body_rate_rad_s(before, after, dt);
            assert!(
                (measured - w).length() < 1e-9 * (1.0 + w.length()),
                "{measured:?} vs {w:?}"
            );
            // The same rotation with the quaternion's other sign.
            let measured = body_rate_rad_s(before, -after, dt);
            assert!((measured - w).length() < 1e-9 * (1.0 + w.length()));
        }
    }

    /// Largest distance between the two bodies' copies of a joint anchor, m.
    fn worst_joint_gap_m(sim: &PepperSim) -> f64 {
        sim.leg_joints
            .iter()
            .filter_map(|h| sim.impulse_joints.get(*h))
            .map(|joint| {
                let a = sim.bodies[joint.body1()]
                    .position()
                    .transform_point(joint.data.local_frame1.translation);
                let b = sim.bodies[joint.body2()]
                    .position()
                    .transform_point(joint.data.local_frame2.translation);
                (a - b).length()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn leg_joints_stay_assembled_standing_and_under_a_push() {
        let settings = SimSettings {
            pushes: vec![Push {
                force_n: 60.0,
                start_s: 0.5,
                ..Push::default()
            }],
            ..SimSettings::default()
        };
        let mut sim = PepperSim::from_urdf_file(URDF, settings).unwrap();
        let mut worst: f64 = 0.0;
        for _ in 0..150 {
            sim.step(&CommandFrame::default()).unwrap();
            worst = worst.max(worst_joint_gap_m(&sim));
        }
        assert!(
            sim.ground_truth().tilt_rad > 0.02,
            "the push should tilt the robot"
        );
        assert!(worst < 1e-4, "joint gap {worst} m");
        eprintln!("worst joint gap {worst} m");
    }

    #[test]
    fn push_goes_to_the_body_at_its_height() {
        let sim = PepperSim::from_urdf_file(URDF, SimSettings::default()).unwrap();
        let name = |h: f64| sim.desc.bodies[sim.body_at_height(h)].name.clone();
        // Joint heights: knee 0.334, HipPitch 0.602, HipRoll 0.681 m.
        assert_eq!(name(0.9), "torso");
        assert_eq!(name(0.65), "Hip");
        assert_eq!(name(0.45), "Pelvis");
        assert_eq!(name(0.1), "Tibia");
    }
}
