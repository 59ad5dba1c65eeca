//! The observer: one update per control cycle.

use omnimpc_hw_interface::SensorFrame;
use omnimpc_model::{BaseTwist, LegKinematics, OmniwheelKinematics, RobotModel, gravity_on_slope};
use omnimpc_predictive_model::JerkIntegrator;

use crate::error::ObserverError;
use crate::filter::{FeedbackGains, correct_position, correct_position_velocity, predict};
use crate::inclination::{InclinationFilter, InclinationOutput, InclinationSettings};
use crate::odometry::{PlanarPose, mean_twist, rotate};
use crate::settings::{AccelerometerCompensation, ObserverSettings};
use crate::slip::{SlipDetector, SlipInput};
use crate::state::{
    AppliedCommand, EstimatedState, MassState, ObserverDiagnostics, ObserverFlags, ObserverReset,
    SlopeEstimate, TiltEstimate,
};
use crate::timing::{FrameClock, FrameTime, Verdict};

/// The largest widening of the velocity band by the model's acceleration
/// (`ObserverSettings::base_velocity_lag_band_s`), m/s: a planned change of
/// speed at the configured 0.55 m/s² reaches it, a tilt recovery's
/// accelerations of several m/s² do not widen it further.
const LAG_BAND_MAX_M_S: f64 = 0.025;

/// State of both masses, per coordinate `[x, y]` of `[position, velocity, acceleration]`.
type MassAxes = [[f64; 3]; 2];

fn mass_state(axes: &MassAxes) -> MassState {
    MassState {
        position_m: [axes[0][0], axes[1][0]],
        velocity_m_s: [axes[0][1], axes[1][1]],
        acceleration_m_s2: [axes[0][2], axes[1][2]],
    }
}

/// One frame's accepted readings (a rejected reading is `None`).
#[derive(Clone, Copy, Debug)]
struct Readings {
    /// The base twist the wheel speeds measure (corrected by the slip
    /// detector while the wheels slip).
    measured_twist: Option<BaseTwist>,
    /// The wheels' own twist, never corrected: the accelerometer's
    /// compensation differentiates it (the slip detector's correction comes
    /// from the accelerometer: fed back, it would hide a wrong attitude).
    wheel_twist: Option<BaseTwist>,
    /// The measured twist, or the applied command's when the wheels are rejected.
    twist: BaseTwist,
    /// The upper body's offset from the base (base frame, m) and its height, m,
    /// from the leg joints.
    posture: Option<([f64; 2], f64)>,
    accelerometer: Option<[f64; 3]>,
    gyroscope: Option<[f64; 3]>,
}

fn all_finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

/// The state observer of docs/math.md §10.
///
/// Owns its state explicitly; [`update`](Self::update) is called once per
/// control cycle with the sensor frame and the command applied since the
/// previous frame, allocates nothing, and is deterministic (time comes only
/// from the frames' timestamps).
///
/// ```
/// use omnimpc_hw_interface::SensorFrame;
/// use omnimpc_model::RobotModel;
/// use omnimpc_observer::{AppliedCommand, Observer, ObserverSettings};
///
/// let model = RobotModel::pepper()?;
/// let mut observer = Observer::new(&model, ObserverSettings::default())?;
/// let mut frame = SensorFrame { imu_accelerometer_m_s2: [0.0, 0.0, 9.81], ..SensorFrame::default() };
/// for k in 0..10u64 {
///     frame.timestamp_ns = k * 10_000_000;
///     let state = observer.update(&frame, &AppliedCommand::default())?;
///     assert!(state.tilt.is_none());
///     assert!(state.slope.inclination_rad.abs() < 1e-12);
/// }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct Observer {
    settings: ObserverSettings,
    leg: LegKinematics,
    omniwheel: OmniwheelKinematics,
    joint_lower_rad: [f64; 3],
    joint_upper_rad: [f64; 3],
    /// The base mass's position in the base frame (constant), m.
    base_com_m: [f64; 2],
    /// The base mass, its height, and the upper body's mass, for the model's
    /// CoP: kg, m, kg.
    base_mass_kg: f64,
    base_height_m: f64,
    upper_body_mass_kg: f64,
    gravity_m_s2: f64,
    base_gains: FeedbackGains,
    upper_body_gains: FeedbackGains,
    inclination_settings: InclinationSettings,
    // --- state ---
    /// The frames' time base (the last accepted timestamp, the run of rejected ones).
    clock: FrameClock,
    /// Whether a slope has been learnt since the last reset (kept across frame gaps).
    started: bool,
    pending_slope_lean: Option<[f64; 2]>,
    pose: PlanarPose,
    twist: BaseTwist,
    /// The odometry's base velocity (world frame, m/s) of the previous frame,
    /// if that frame's wheel speeds were accepted: the accelerometer's
    /// compensation differentiates it.
    last_odometry_velocity_m_s: Option<[f64; 2]>,
    base: MassAxes,
    /// `c - b` in the world frame, filtered as its own triple integrator (jerk
    /// `j_c - j_b`): the base's corrections then carry the upper body along, and
    /// the dead band acts on the relative measurement only.
    body_offset: MassAxes,
    upper_body_height_m: f64,
    measured_offset_m: [f64; 2],
    /// The measured `c - b` after the backlash play operator, base frame, m.
    held_offset_m: [f64; 2],
    inclination: InclinationFilter,
    slip: SlipDetector,
    last: EstimatedState,
}

impl Observer {
    /// An observer for `model` with `settings` (validated), at the world origin
    /// with zero yaw, taking the first frame's inclination as the slope.
    pub fn new(model: &RobotModel, settings: ObserverSettings) -> Result<Self, ObserverError> {
        settings.validate()?;
        let base_com = model.leg.base_com();
        let (lower, upper) = model.leg.limits_rad();
        let (offset, height) = model.leg.body_offset(&[0.0; 3]);
        let inclination_settings = InclinationSettings {
            accelerometer_time_constant_s: settings.accelerometer_time_constant_s,
            accelerometer_gate_m_s2: settings.accelerometer_gate_m_s2,
            slope_time_constant_s: settings.slope_time_constant_s,
            slope_freeze_rate_rad_s: settings.slope_freeze_rate_rad_s,
            slope_fast_time_constant_s: settings.slope_fast_time_constant_s,
            slope_quiet_rate_rad_s: settings.slope_quiet_rate_rad_s,
            slope_quiet_time_s: settings.slope_quiet_time_s,
            slope_fast_min_cop_margin_m: settings.slope_fast_min_cop_margin_m,
            slope_rollback_s: settings.slope_rollback_s,
            innovation_gate_rad: settings.accelerometer_innovation_gate_rad,
            innovation_max_gate_s: settings.accelerometer_innovation_max_gate_s,
            innovation_time_constant_s: settings.accelerometer_innovation_time_constant_s,
        };
        let base_mass_kg = model.leg.base_mass_kg();
        let mut observer = Self {
            base_gains: FeedbackGains::velocity_measured(settings.base_velocity_feedback)
                .with_acceleration_share(settings.base_acceleration_feedback),
            upper_body_gains: FeedbackGains::position_measured(
                settings.upper_body_position_feedback,
            ),
            inclination_settings,
            settings,
            leg: model.leg.clone(),
            omniwheel: model.omniwheel.clone(),
            joint_lower_rad: lower,
            joint_upper_rad: upper,
            base_com_m: [base_com[0], base_com[1]],
            base_mass_kg,
            base_height_m: base_com[2],
            upper_body_mass_kg: model.leg.upper_body_mass_kg(),
            gravity_m_s2: model.gravity_m_s2,
            clock: FrameClock::default(),
            started: false,
            pending_slope_lean: None,
            pose: PlanarPose::default(),
            twist: BaseTwist::default(),
            last_odometry_velocity_m_s: None,
            base: [[0.0; 3]; 2],
            body_offset: [[0.0; 3]; 2],
            upper_body_height_m: height,
            measured_offset_m: offset,
            held_offset_m: offset,
            inclination: InclinationFilter::new(
                *model.support_triangle().edges(),
                model.gravity_m_s2,
            ),
            slip: SlipDetector::default(),
            last: EstimatedState::default(),
        };
        observer.reset(&ObserverReset::default());
        Ok(observer)
    }

    /// The settings in use.
    pub fn settings(&self) -> &ObserverSettings {
        &self.settings
    }

    /// The gains derived from the partial-feedback settings: (base, upper body).
    pub fn feedback_gains(&self) -> (FeedbackGains, FeedbackGains) {
        (self.base_gains, self.upper_body_gains)
    }

    /// The last estimate returned by [`update`](Self::update) (all zeros before the first).
    pub fn last_estimate(&self) -> &EstimatedState {
        &self.last
    }

    /// How the last frame given to [`update`](Self::update) was judged for its
    /// timestamp (also for a rejected one; `Regular` before the first).
    pub fn frame_time(&self) -> FrameTime {
        self.clock.last()
    }

    /// Frames rejected in a row for their timestamps, up to the last one given
    /// to [`update`](Self::update) (0 after an accepted frame).
    pub fn rejected_frames(&self) -> u32 {
        self.clock.rejected()
    }

    /// Restart from a known pose (and slope, if given): the next frame
    /// re-initialises the velocities, accelerations, posture and inclination
    /// from its measurements, and its timestamp becomes the time reference.
    /// Non-finite values in `reset` are replaced by 0 (and a non-finite slope by
    /// "unknown").
    pub fn reset(&mut self, reset: &ObserverReset) {
        let finite_or_zero = |v: f64| if v.is_finite() { v } else { 0.0 };
        self.pose = PlanarPose {
            position_m: reset.ground_origin_m.map(finite_or_zero),
            yaw_rad: finite_or_zero(reset.yaw_rad),
        };
        self.pending_slope_lean = reset.slope.and_then(|(inclination, heading)| {
            (inclination.is_finite() && heading.is_finite())
                .then(|| [inclination * heading.cos(), inclination * heading.sin()])
        });
        self.clock.reset();
        self.started = false;
        self.twist = BaseTwist::default();
    }

    fn wheels_ok(&self, frame: &SensorFrame) -> bool {
        frame
            .wheel_speeds_rad_s
            .iter()
            .all(|w| w.is_finite() && w.abs() <= self.settings.max_wheel_speed_rad_s)
    }

    fn legs_ok(&self, frame: &SensorFrame) -> bool {
        let tol = self.settings.leg_joint_tolerance_rad;
        frame
            .leg_joint_positions_rad
            .iter()
            .enumerate()
            .all(|(k, q)| {
                q.is_finite()
                    && *q >= self.joint_lower_rad[k] - tol
                    && *q <= self.joint_upper_rad[k] + tol
            })
    }

    fn accelerometer_ok(&self, frame: &SensorFrame) -> bool {
        frame
            .imu_accelerometer_m_s2
            .iter()
            .all(|a| a.is_finite() && a.abs() <= self.settings.max_accelerometer_m_s2)
    }

    fn gyroscope_ok(&self, frame: &SensorFrame) -> bool {
        frame
            .imu_gyroscope_rad_s
            .iter()
            .all(|w| w.is_finite() && w.abs() <= self.settings.max_gyroscope_rad_s)
    }

    fn check_command(applied: &AppliedCommand) -> Result<(), ObserverError> {
        let fields: [(&'static str, &[f64]); 3] = [
            ("base_jerk_m_s3", &applied.base_jerk_m_s3),
            ("upper_body_jerk_m_s3", &applied.upper_body_jerk_m_s3),
            (
                "base_twist",
                &[
                    applied.base_twist.vx_m_s,
                    applied.base_twist.vy_m_s,
                    applied.base_twist.wz_rad_s,
                ],
            ),
        ];
        for (field, values) in fields {
            if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(ObserverError::NonFiniteCommand {
                    field,
                    index,
                    value,
                });
            }
        }
        Ok(())
    }

    /// The base mass's position and velocity (world frame) for the ground
    /// frame's pose and twist.
    fn base_measurement(&self, pose: &PlanarPose, twist: &BaseTwist) -> ([f64; 2], [f64; 2]) {
        let offset = rotate(self.base_com_m, pose.yaw_rad);
        let position = [
            pose.position_m[0] + offset[0],
            pose.position_m[1] + offset[1],
        ];
        let local = [
            twist.vx_m_s - twist.wz_rad_s * self.base_com_m[1],
            twist.vy_m_s + twist.wz_rad_s * self.base_com_m[0],
        ];
        (position, rotate(local, pose.yaw_rad))
    }

    /// Process one sensor frame. `applied` is the command that was applied
    /// between the previous frame and this one (the previous cycle's first plan
    /// sample; all zeros on the first frame).
    ///
    /// The stages, in order: the frame interval, the sensor screening, then
    /// either a re-initialisation from the measurements (first frame, after a
    /// reset or a gap) or the tracking stages (odometry, base, upper body,
    /// inclination), the sanitizing of the state, and the estimate at
    /// measurement time + latency (delay compensation).
    ///
    /// Errors (the estimate is then unchanged): `applied` holds a non-finite
    /// value; the timestamp is implausible (not after the last accepted
    /// frame's, less than the minimum frame interval or more than
    /// `max_time_jump_s` after it) and does not end a run of rejected frames
    /// by the resynchronisation policy ([`FrameTime`], docs/observer.md "Time
    /// faults"). A rejected frame is not the reference of the next one. Bad
    /// sensor values are not errors: see [`ObserverFlags`].
    pub fn update(
        &mut self,
        frame: &SensorFrame,
        applied: &AppliedCommand,
    ) -> Result<EstimatedState, ObserverError> {
        Self::check_command(applied)?;
        let dt_s = match self.clock.judge(frame.timestamp_ns, &self.settings) {
            Verdict::Accept(_, dt) => dt,
            Verdict::Reject(_, error) => return Err(error),
        };

        let mut flags = self.screen(frame);
        flags.frame_time = self.clock.last();
        let mut readings = self.readings(frame, &flags, applied);
        let mut diagnostics = ObserverDiagnostics {
            odometry_twist: readings.twist,
            ..ObserverDiagnostics::default()
        };
        let inclination = match dt_s {
            None => {
                flags.reinitialized = true;
                self.reinitialize(&readings)
            }
            Some(dt) => {
                diagnostics.frame_interval_s = dt;
                self.detect_slip(dt, &mut readings, &mut flags, &mut diagnostics);
                self.advance_pose(&readings.twist, dt);
                let integrator = JerkIntegrator::new(dt);
                let odometry_acceleration = self.track_base(&integrator, dt, applied, &readings);
                self.track_body_offset(
                    &integrator,
                    dt,
                    applied,
                    readings.posture,
                    &mut flags,
                    &mut diagnostics,
                );
                self.track_inclination(
                    dt,
                    odometry_acceleration,
                    &readings,
                    &mut flags,
                    &mut diagnostics,
                )
            }
        };
        self.sanitize();
        diagnostics.inclination_lean_rad = inclination.inclination_lean_world;
        diagnostics.tilt_lean_rad = inclination.tilt_lean_base;
        diagnostics.slope_drift_rad_s = inclination.slope_drift_rad_s;
        diagnostics.measured_body_offset_m = self.measured_offset_m;
        diagnostics.held_body_offset_m = self.held_offset_m;
        let state = self.output(
            frame.timestamp_ns,
            applied,
            &inclination,
            flags,
            diagnostics,
        );
        self.last = state;
        Ok(state)
    }

    /// Sensor screening: which of the frame's readings are rejected.
    fn screen(&self, frame: &SensorFrame) -> ObserverFlags {
        ObserverFlags {
            wheel_speeds_rejected: !self.wheels_ok(frame),
            leg_joints_rejected: !self.legs_ok(frame),
            accelerometer_rejected: !self.accelerometer_ok(frame),
            gyroscope_rejected: !self.gyroscope_ok(frame),
            ..ObserverFlags::default()
        }
    }

    /// The accepted readings of `frame` (per `flags`), with the wheels'
    /// readings turned into the base twist and the leg joints' into the
    /// posture.
    fn readings(
        &self,
        frame: &SensorFrame,
        flags: &ObserverFlags,
        applied: &AppliedCommand,
    ) -> Readings {
        let measured_twist = (!flags.wheel_speeds_rejected)
            .then(|| self.wheel_odometry(frame, flags.gyroscope_rejected));
        Readings {
            measured_twist,
            wheel_twist: measured_twist,
            twist: measured_twist.unwrap_or(applied.base_twist),
            posture: (!flags.leg_joints_rejected)
                .then(|| self.leg.body_offset(&frame.leg_joint_positions_rad)),
            accelerometer: (!flags.accelerometer_rejected).then_some(frame.imu_accelerometer_m_s2),
            gyroscope: (!flags.gyroscope_rejected).then_some(frame.imu_gyroscope_rad_s),
        }
    }

    /// The base twist the wheel speeds of `frame` measure.
    fn wheel_odometry(&self, frame: &SensorFrame, gyroscope_rejected: bool) -> BaseTwist {
        let mut speeds = frame.wheel_speeds_rad_s;
        // A wheel off the ground spins at its motor's command and says
        // nothing of the base's motion: while the last estimate has the robot
        // tilted onto an edge, the lifted wheel's reading is replaced by the
        // one the two wheels on the ground and the gyro's yaw rate imply.
        if let (Some(tilt), false) = (self.last.tilt, gyroscope_rejected) {
            let m = &self.omniwheel.wheels_to_twist;
            let lifted = tilt.lifted_wheel.min(2);
            if m[2][lifted].abs() > 1e-12 {
                let others: f64 = (0..3)
                    .filter(|&j| j != lifted)
                    .map(|j| m[2][j] * speeds[j])
                    .sum();
                let implied = (frame.imu_gyroscope_rad_s[2] - others) / m[2][lifted];
                if implied.is_finite() {
                    speeds[lifted] = implied;
                }
            }
        }
        self.omniwheel.twist(&speeds)
    }

    /// The slip detector on this frame's readings; while the wheels slip the
    /// measured twist takes the IMU's velocity correction and the gyro's yaw
    /// rate (docs/observer.md "Wheel slip").
    fn detect_slip(
        &mut self,
        dt: f64,
        readings: &mut Readings,
        flags: &mut ObserverFlags,
        diagnostics: &mut ObserverDiagnostics,
    ) {
        let gyro = readings.gyroscope.unwrap_or([0.0; 3]);
        let rotating = gyro[0].hypot(gyro[1]) > self.settings.slope_freeze_rate_rad_s;
        let input = SlipInput {
            dt_s: dt,
            wheels: readings.measured_twist,
            accelerometer: readings.accelerometer,
            gyroscope: readings.gyroscope,
            up: self.inclination.up(),
            gravity_m_s2: self.gravity_m_s2,
            holding: rotating,
        };
        let slip = self.slip.update(&self.settings.slip, &input);
        flags.wheel_slip = slip.slipping;
        diagnostics.slip_score = slip.score;
        diagnostics.slip_velocity_m_s = slip.velocity_m_s;
        diagnostics.slip_yaw_rate_rad_s = slip.yaw_rate_rad_s;
        let velocity = self.settings.slip.correct_odometry;
        let yaw = velocity || self.settings.slip.correct_yaw;
        if let (true, true, Some(mut twist)) = (yaw, slip.slipping, readings.measured_twist) {
            if velocity {
                twist.vx_m_s += slip.velocity_m_s[0];
                twist.vy_m_s += slip.velocity_m_s[1];
            }
            if let Some(rate) = slip.gyro_yaw_rate_rad_s {
                twist.wz_rad_s = rate;
            }
            readings.measured_twist = Some(twist);
            readings.twist = twist;
        }
    }

    /// (Re)initialisation: pose held, everything else from the measurements.
    fn reinitialize(&mut self, readings: &Readings) -> InclinationOutput {
        self.slip.reset(readings.measured_twist);
        let twist = readings.twist;
        let measured = readings.measured_twist.is_some();
        self.twist = twist;
        let (b, vb) = self.base_measurement(&self.pose, &twist);
        let vb = if measured { vb } else { [0.0; 2] };
        if let Some((offset, height)) = readings.posture {
            self.measured_offset_m = offset;
            self.upper_body_height_m = height;
        }
        self.held_offset_m = self.measured_offset_m;
        let r = rotate(self.measured_offset_m, self.pose.yaw_rad);
        // A posture held fixed in the base frame turns with the yaw rate.
        let wz = if measured { twist.wz_rad_s } else { 0.0 };
        let vr = [-wz * r[1], wz * r[0]];
        for k in 0..2 {
            self.base[k] = [b[k], vb[k], 0.0];
            self.body_offset[k] = [r[k], vr[k], 0.0];
        }
        self.last_odometry_velocity_m_s = measured.then_some(vb);
        // A slope given by `reset` also gives the attitude (three wheels
        // on the ground); after a gap the slope learnt so far is kept and
        // the attitude comes from the accelerometer.
        let known = self.pending_slope_lean.take();
        let attitude_from_slope = known.is_some();
        let slope = known.or_else(|| self.started.then(|| self.inclination.slope_lean_world()));
        self.started = true;
        self.inclination.initialize(
            readings.accelerometer,
            readings.gyroscope,
            slope,
            attitude_from_slope,
            self.pose.yaw_rad,
            &self.inclination_settings,
        );
        self.inclination.current(self.pose.yaw_rad)
    }

    /// Odometry: the pose advanced over `dt` by the mean of the previous and
    /// the current twist.
    fn advance_pose(&mut self, twist: &BaseTwist, dt: f64) {
        let mean = mean_twist(&self.twist, twist);
        self.pose = self.pose.advanced(&mean, dt);
        self.twist = *twist;
    }

    /// The base mass: prediction under the applied jerk, corrected by the
    /// odometry. Returns the base's acceleration as the wheels saw it over
    /// the interval (world frame, m/s²), when this frame's and the previous
    /// frame's wheel speeds were both accepted.
    fn track_base(
        &mut self,
        integrator: &JerkIntegrator,
        dt: f64,
        applied: &AppliedCommand,
        readings: &Readings,
    ) -> Option<[f64; 2]> {
        let mut base_predicted = self.base;
        for k in 0..2 {
            base_predicted[k] = predict(integrator, self.base[k], applied.base_jerk_m_s3[k]);
        }
        let (b_measured, vb_measured) = self.base_measurement(&self.pose, &readings.twist);
        let vb_wheels = readings
            .wheel_twist
            .map(|twist| self.base_measurement(&self.pose, &twist).1);
        let odometry_acceleration = match (vb_wheels, self.last_odometry_velocity_m_s) {
            (Some(v), Some(last)) => Some([(v[0] - last[0]) / dt, (v[1] - last[1]) / dt]),
            _ => None,
        };
        let measured = readings.measured_twist.is_some();
        self.last_odometry_velocity_m_s = vb_wheels;
        for k in 0..2 {
            self.base[k] = if measured {
                let p = base_predicted[k];
                correct_position_velocity(
                    p,
                    b_measured[k],
                    self.settings.base_position_feedback,
                    p[1] + self.banded_innovation(vb_measured[k] - p[1], p[2]),
                    &self.base_gains,
                    dt,
                )
            } else {
                base_predicted[k]
            };
        }
        odometry_acceleration
    }

    /// The velocity innovation `e` as the base gains should see it: the part
    /// within `base_velocity_band_m_s` (the odometry's lag behind a planned
    /// change of speed), widened by `base_velocity_lag_band_s` times the
    /// model's |acceleration|, scaled to `base_velocity_small_feedback`, the
    /// rest (a push, a model error) at the full `base_velocity_feedback`.
    fn banded_innovation(&self, e: f64, acceleration_m_s2: f64) -> f64 {
        let s = &self.settings;
        let band = s.base_velocity_band_m_s;
        let band =
            band + (s.base_velocity_lag_band_s * acceleration_m_s2.abs()).min(LAG_BAND_MAX_M_S);
        let inside = e.clamp(-band, band);
        inside * (s.base_velocity_small_feedback / s.base_velocity_feedback) + (e - inside)
    }

    /// The upper body relative to the base: prediction under `j_c - j_b`,
    /// corrected by the forward kinematics (`posture`) through the backlash
    /// dead band.
    fn track_body_offset(
        &mut self,
        integrator: &JerkIntegrator,
        dt: f64,
        applied: &AppliedCommand,
        posture: Option<([f64; 2], f64)>,
        flags: &mut ObserverFlags,
        diagnostics: &mut ObserverDiagnostics,
    ) {
        let mut r_predicted = self.body_offset;
        for k in 0..2 {
            let relative_jerk = applied.upper_body_jerk_m_s3[k] - applied.base_jerk_m_s3[k];
            r_predicted[k] = predict(integrator, self.body_offset[k], relative_jerk);
        }
        self.body_offset = r_predicted;
        let Some((offset, height)) = posture else {
            return;
        };
        self.measured_offset_m = offset;
        self.upper_body_height_m = height;
        let yaw = self.pose.yaw_rad;
        let predicted_offset = rotate([r_predicted[0][0], r_predicted[1][0]], -yaw);
        for k in 0..2 {
            diagnostics.body_offset_deviation_m[k] = offset[k] - predicted_offset[k];
            // Backlash play operator: the held value moves only when the
            // reading is pushed farther than the band from it.
            let band = self.settings.dead_band_m[k];
            let held = self.held_offset_m[k];
            if (offset[k] - held).abs() <= band {
                flags.dead_band_active[k] = true;
            } else {
                self.held_offset_m[k] = held.clamp(offset[k] - band, offset[k] + band);
            }
        }
        let used = self.held_offset_m;
        let used_world = rotate(used, yaw);
        for k in 0..2 {
            self.body_offset[k] =
                correct_position(r_predicted[k], used_world[k], &self.upper_body_gains, dt);
        }
    }

    /// Inclination (tilt and slope), with the base's own acceleration
    /// (`odometry_acceleration` or the model's, per the settings) removed
    /// from the accelerometer (ground-plane acceleration in the base frame).
    fn track_inclination(
        &mut self,
        dt: f64,
        odometry_acceleration: Option<[f64; 2]>,
        readings: &Readings,
        flags: &mut ObserverFlags,
        diagnostics: &mut ObserverDiagnostics,
    ) -> InclinationOutput {
        let model_acceleration = [self.base[0][2], self.base[1][2]];
        let acceleration_world = match self.settings.accelerometer_compensation {
            AccelerometerCompensation::Odometry => {
                odometry_acceleration.unwrap_or(model_acceleration)
            }
            AccelerometerCompensation::Model => model_acceleration,
        };
        let acceleration_base = rotate(acceleration_world, -self.pose.yaw_rad);
        let compensated = readings.accelerometer.map(|f| {
            [
                f[0] - acceleration_base[0],
                f[1] - acceleration_base[1],
                f[2],
            ]
        });
        if let Some(f) = compensated {
            diagnostics.compensated_specific_force_m_s2 = f;
        }
        let cop_margin = self.model_cop_margin_m();
        diagnostics.cop_margin_m = cop_margin.unwrap_or(0.0);
        let inclination = self.inclination.update(
            &self.inclination_settings,
            dt,
            compensated,
            readings.gyroscope,
            self.pose.yaw_rad,
            cop_margin,
        );
        flags.accelerometer_gated = inclination.accelerometer_gated;
        flags.slope_frozen = inclination.slope_frozen;
        flags.slope_fast = inclination.slope_fast;
        diagnostics.filtered_gyro_rate_rad_s = inclination.filtered_rate_rad_s;
        inclination
    }

    /// The margin of the two-mass model's CoP inside the (unshrunk) support
    /// triangle, m, for the current estimate of both masses (positions and
    /// accelerations) under the gravity of the base's current inclination taken
    /// as ground slope (the hypothesis "three wheels on the ground" being
    /// tested). `None` if it is not finite or gravity does not push into the
    /// ground.
    fn model_cop_margin_m(&self) -> Option<f64> {
        let lean = self.inclination.lean_base();
        let inclination = lean[0].hypot(lean[1]);
        let heading = if inclination > 0.0 {
            lean[1].atan2(lean[0])
        } else {
            0.0
        };
        let g = gravity_on_slope(self.gravity_m_s2, inclination, heading);
        let gz = -g[2];
        let total = self.base_mass_kg + self.upper_body_mass_kg;
        if !(gz > 0.0 && total > 0.0) {
            return None;
        }
        let yaw = self.pose.yaw_rad;
        let a_b = rotate([self.base[0][2], self.base[1][2]], -yaw);
        let r = rotate([self.body_offset[0][0], self.body_offset[1][0]], -yaw);
        let a_r = rotate([self.body_offset[0][2], self.body_offset[1][2]], -yaw);
        let h_c = self.upper_body_height_m;
        let mut cop = [0.0; 2];
        for k in 0..2 {
            let a_c = a_b[k] + a_r[k];
            cop[k] = (-self.base_mass_kg * self.base_height_m * (a_b[k] - g[k])
                + self.upper_body_mass_kg * (gz * r[k] - h_c * (a_c - g[k])))
                / (total * gz);
        }
        let margin = self.inclination.support_margin_m(cop);
        margin.is_finite().then_some(margin)
    }

    /// Defence in depth: no state may become non-finite (e.g. a huge but
    /// accepted jerk overflowing). A non-finite coordinate is reset to the
    /// measured value or zero.
    fn sanitize(&mut self) {
        let b_origin = self.pose.position_m;
        for k in 0..2 {
            if !all_finite(&self.base[k]) {
                self.base[k] = [b_origin[k], 0.0, 0.0];
            }
            if !all_finite(&self.body_offset[k]) {
                let r = rotate(self.measured_offset_m, self.pose.yaw_rad);
                self.body_offset[k] = [r[k], 0.0, 0.0];
            }
        }
        if !(self.pose.position_m.iter().all(|v| v.is_finite()) && self.pose.yaw_rad.is_finite()) {
            self.pose = PlanarPose::default();
        }
    }

    /// Build the estimate at measurement time + latency.
    fn output(
        &self,
        measured_at_ns: u64,
        applied: &AppliedCommand,
        inclination: &InclinationOutput,
        flags: ObserverFlags,
        diagnostics: ObserverDiagnostics,
    ) -> EstimatedState {
        let latency_s = self.settings.sensor_latency_s;
        let (mut base, mut offset, mut pose) = (self.base, self.body_offset, self.pose);
        if latency_s > 0.0 {
            let integrator = JerkIntegrator::new(latency_s);
            for k in 0..2 {
                base[k] = predict(&integrator, base[k], applied.base_jerk_m_s3[k]);
                let relative_jerk = applied.upper_body_jerk_m_s3[k] - applied.base_jerk_m_s3[k];
                offset[k] = predict(&integrator, offset[k], relative_jerk);
            }
            pose = pose.advanced(&self.twist, latency_s);
        }
        for axes in [&mut base, &mut offset] {
            for k in 0..2 {
                if !all_finite(&axes[k]) {
                    axes[k] = [0.0; 3];
                }
            }
        }
        let mut upper_body = base;
        for k in 0..2 {
            for i in 0..3 {
                upper_body[k][i] += offset[k][i];
            }
        }
        let body_offset = [offset[0][0], offset[1][0]];
        let slope_lean = inclination.slope_lean_world;
        let inclination_rad =
            (slope_lean[0] * slope_lean[0] + slope_lean[1] * slope_lean[1]).sqrt();
        let downhill_heading_rad = if inclination_rad > 0.0 {
            slope_lean[1].atan2(slope_lean[0])
        } else {
            0.0
        };
        let slope = SlopeEstimate {
            inclination_rad,
            downhill_heading_rad,
            gravity_m_s2: gravity_on_slope(
                self.gravity_m_s2,
                inclination_rad,
                downhill_heading_rad,
            ),
            gravity_base_m_s2: gravity_on_slope(
                self.gravity_m_s2,
                inclination_rad,
                downhill_heading_rad - pose.yaw_rad,
            ),
        };
        let (lifted_wheel, edge_normal, psi, psi_rate) = inclination.edge;
        let psi_extrapolated = (psi + psi_rate * latency_s).max(0.0);
        let tilt = (psi_extrapolated >= self.settings.tilt_report_threshold_rad
            && psi_extrapolated > 0.0)
            .then_some(TiltEstimate {
                lifted_wheel,
                edge_normal,
                angle_rad: psi_extrapolated,
                rate_rad_s: psi_rate,
            });
        let latency_ns = (latency_s * 1e9).round() as u64;
        EstimatedState {
            measured_at_ns,
            valid_at_ns: measured_at_ns.saturating_add(latency_ns),
            base: mass_state(&base),
            upper_body: mass_state(&upper_body),
            ground_origin_m: pose.position_m,
            yaw_rad: pose.yaw_rad,
            yaw_rate_rad_s: self.twist.wz_rad_s,
            base_twist: self.twist,
            body_offset_m: body_offset,
            body_offset_base_m: rotate(body_offset, -pose.yaw_rad),
            upper_body_height_m: self.upper_body_height_m,
            slope,
            tilt,
            flags,
            diagnostics,
        }
    }
}
