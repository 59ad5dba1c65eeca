//! Simulator settings: slope, pushes, sensor defects, friction, servo gains, time steps.

use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::gesture::ArmGesture;

/// A horizontal push on the robot (a hand, a bump), in the ground frame.
///
/// The force is parallel to the ground plane, applied at a point fixed to the
/// body that is at `height_m` above the ground over the base centre when the
/// push starts. With `ramp_s > 0` the force rises linearly from 0 to `force_n`
/// over `ramp_s`, then stays until `duration_s` has elapsed from the start.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Push {
    /// Peak force magnitude, N. Default 60.
    pub force_n: f64,
    /// Total duration from the start, s (ramp included). Default 0.15.
    pub duration_s: f64,
    /// Height of the application point above the ground, m. Default 0.9.
    pub height_m: f64,
    /// Horizontal direction of the force in the ground frame, degrees
    /// (0 = +x forward, 90 = +y left). Default 0.
    pub direction_deg: f64,
    /// Simulated time at which the push starts, s. Default 1.0.
    pub start_s: f64,
    /// Linear ramp-up time from 0 to `force_n`, s (0 = a step). Default 0.
    pub ramp_s: f64,
}

impl Default for Push {
    fn default() -> Self {
        Self {
            force_n: 60.0,
            duration_s: 0.15,
            height_m: 0.9,
            direction_deg: 0.0,
            start_s: 1.0,
            ramp_s: 0.0,
        }
    }
}

impl Push {
    /// The force magnitude (N) at simulated time `time_s`.
    pub fn force_at_n(&self, time_s: f64) -> f64 {
        let since = time_s - self.start_s;
        if since < 0.0 || since >= self.duration_s {
            0.0
        } else if self.ramp_s > 0.0 && since < self.ramp_s {
            self.force_n * since / self.ramp_s
        } else {
            self.force_n
        }
    }
}

/// Standard deviations of the white Gaussian noise added to each sensor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorNoise {
    /// Wheel speed noise, rad/s. Default 0.
    pub wheel_speed_rad_s: f64,
    /// Leg joint position noise, rad. Default 0.
    pub leg_joint_rad: f64,
    /// Accelerometer noise per axis, m/s². Default 0.
    pub accelerometer_m_s2: f64,
    /// Gyroscope noise per axis, rad/s. Default 0.
    pub gyroscope_rad_s: f64,
    /// Seed of the deterministic noise generator (ChaCha8). Default 0.
    pub seed: u64,
}

impl SensorNoise {
    /// Encoder and IMU noise of the order of Pepper's sensors (assumed figures,
    /// docs/pepper.md gives none): wheel speeds 0.05 rad/s, leg joints 0.002 rad,
    /// accelerometer 0.05 m/s², gyroscope 0.005 rad/s, with `seed`.
    pub fn assumed_pepper(seed: u64) -> Self {
        Self {
            wheel_speed_rad_s: 0.05,
            leg_joint_rad: 0.002,
            accelerometer_m_s2: 0.05,
            gyroscope_rad_s: 0.005,
            seed,
        }
    }
}

impl Default for SensorNoise {
    fn default() -> Self {
        Self {
            wheel_speed_rad_s: 0.0,
            leg_joint_rad: 0.0,
            accelerometer_m_s2: 0.0,
            gyroscope_rad_s: 0.0,
            seed: 0,
        }
    }
}

/// A change of the ground's slope along the ground's x axis, for a slope that
/// changes along the path: over `start_x_m <= x <= start_x_m + length_m` of
/// the base's position the slope goes linearly from its value before the ramp
/// to that value plus the changes, and keeps it beyond.
///
/// Like the constant slope, it is simulated by turning gravity (the ground
/// plane stays `z = 0`), now as a function of where the base is; the IMU's
/// gyroscope also reads the rotation of the ground the robot drives over
/// (the rate of the slope change). Valid while the slope changes slowly over
/// the robot's size (a ramp longer than the wheelbase, about 0.3 m): the
/// ground under the three wheels is then a plane.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SlopeRamp {
    /// Ground x coordinate of the base where the change begins, m. Default 1.
    pub start_x_m: f64,
    /// Distance over which the slope changes, m, >= 0 (0: a step). Default 1.
    pub length_m: f64,
    /// Change of `slope_pitch_deg` over the ramp, degrees. Default 5.
    pub pitch_change_deg: f64,
    /// Change of `slope_roll_deg` over the ramp, degrees. Default 0.
    pub roll_change_deg: f64,
}

impl Default for SlopeRamp {
    fn default() -> Self {
        Self {
            start_x_m: 1.0,
            length_m: 1.0,
            pitch_change_deg: 5.0,
            roll_change_deg: 0.0,
        }
    }
}

impl SlopeRamp {
    /// How far through the ramp the base at ground x `x_m` is, in [0, 1].
    fn progress(&self, x_m: f64) -> f64 {
        if self.length_m > 0.0 {
            ((x_m - self.start_x_m) / self.length_m).clamp(0.0, 1.0)
        } else if x_m >= self.start_x_m {
            1.0
        } else {
            0.0
        }
    }
}

/// All the simulator's settings. The defaults reproduce Pepper on flat ground
/// with perfect sensors, a 10 ms control period and a 1 ms physics step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimSettings {
    /// Control period: the simulated time between two sensor frames, ns. Default 10 000 000 (10 ms).
    pub control_period_ns: u64,
    /// Physics step, ns; must divide the control period. Default 1 000 000 (1 ms).
    pub physics_step_ns: u64,
    /// Ground slope about the ground's y axis, degrees; positive: the ground
    /// rises towards +x (gravity pulls the robot backward). Default 0.
    pub slope_pitch_deg: f64,
    /// Ground slope about the ground's x axis, degrees; positive: the ground
    /// rises towards +y (gravity pulls the robot to the right). Default 0.
    pub slope_roll_deg: f64,
    /// Changes of the slope along the ground's x axis, added to
    /// `slope_pitch_deg` / `slope_roll_deg` where the base is ([`SlopeRamp`]).
    /// Default none (the slope is the same everywhere).
    pub slope_ramps: Vec<SlopeRamp>,
    /// Gravity magnitude, m/s². Default 9.81.
    pub gravity_m_s2: f64,
    /// Pushes applied during the run. Default none.
    pub pushes: Vec<Push>,
    /// Sensor noise. Default none.
    pub noise: SensorNoise,
    /// Sensor latency: a frame read at time t was acquired at t minus this, ns
    /// (rounded down to whole control periods). Default 0.
    pub sensor_latency_ns: u64,
    /// Leg gear backlash: total dead band between each leg servo and its link, rad. Default 0.
    pub leg_backlash_rad: f64,
    /// Wheel/ground friction coefficient capping each wheel's traction at
    /// `mu * normal force`. Default 0.8.
    pub wheel_friction_mu: f64,
    /// Wheel speed command limit (commands are clamped to ±this), rad/s. Default 6.28319.
    pub wheel_speed_limit_rad_s: f64,
    /// Wheel drive servo: stiffness on the integrated rim-speed error, N/m. Default 20 000.
    pub wheel_servo_stiffness_n_m: f64,
    /// Wheel drive servo: gain on the rim-speed error, N/(m/s). Default 800.
    pub wheel_servo_damping_n_s_m: f64,
    /// Roller friction: a viscous force against each grounded wheel's sliding
    /// across its drive direction (along the rollers), N/(m/s), capped with
    /// the traction at `wheel_friction_mu * normal force`. Default 0 (free rollers).
    pub wheel_roller_friction_n_s_m: f64,
    /// Compliant tyre: the traction a wheel's drive asks for reaches the
    /// ground through a first-order lag of this time constant (the tyre's
    /// deflection building up), s. Default 0 (a rigid tyre: no lag).
    pub wheel_tyre_relaxation_s: f64,
    /// Leg position servos' stiffness, N·m/rad. Default 2000.
    pub leg_servo_stiffness_n_m_rad: f64,
    /// Leg position servos' damping, N·m·s/rad. Default 100.
    pub leg_servo_damping_n_m_s_rad: f64,
    /// Initial leg joint positions (and servo targets), rad, order
    /// `KneePitch, HipPitch, HipRoll`. Default zeros.
    pub initial_leg_joint_positions_rad: [f64; 3],
    /// Tilt (base inclination from the ground normal) above which the robot
    /// counts as fallen, degrees. Default 25.
    pub fall_tilt_deg: f64,
    /// Scripted arm gestures ([`ArmGesture`]); with any, the arms are a body
    /// of their own that follows them. Default none (the arms rigid with
    /// the torso).
    pub arm_gestures: Vec<ArmGesture>,
    /// Each wheel's spin inertia about its axle (wheel and the motor's rotor
    /// as seen through the gear), kg·m², >= 0: how fast a wheel whose
    /// traction is friction-limited spins up under its servo (docs/sim.md
    /// "Wheel encoders"). Default 0.003 (the wheel alone; the rotor's
    /// reflected inertia is not known).
    pub wheel_spin_inertia_kg_m2: f64,
    /// A wheel whose traction is friction-limited slides with a spin state of
    /// its own, and its encoder reads its rim (docs/sim.md "Wheel encoders").
    /// Default `false`: the traction is clipped at `mu N` and the encoder
    /// reads the ground's speed under the contact (an ideal encoder that never
    /// shows slip). Off by default because the controller does not yet cope
    /// with encoders that read sliding rims under hard pushes (docs/sim.md).
    pub wheel_rim_slides: bool,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            control_period_ns: 10_000_000,
            physics_step_ns: 1_000_000,
            slope_pitch_deg: 0.0,
            slope_roll_deg: 0.0,
            slope_ramps: Vec::new(),
            gravity_m_s2: 9.81,
            pushes: Vec::new(),
            noise: SensorNoise::default(),
            sensor_latency_ns: 0,
            leg_backlash_rad: 0.0,
            wheel_friction_mu: 0.8,
            wheel_speed_limit_rad_s: 6.28319,
            wheel_servo_stiffness_n_m: 20_000.0,
            wheel_servo_damping_n_s_m: 800.0,
            wheel_roller_friction_n_s_m: 0.0,
            wheel_tyre_relaxation_s: 0.0,
            leg_servo_stiffness_n_m_rad: 2000.0,
            leg_servo_damping_n_m_s_rad: 100.0,
            initial_leg_joint_positions_rad: [0.0; 3],
            fall_tilt_deg: 25.0,
            arm_gestures: Vec::new(),
            wheel_spin_inertia_kg_m2: 0.003,
            wheel_rim_slides: false,
        }
    }
}

fn invalid(field: impl Into<String>, value: impl ToString, reason: &str) -> SimError {
    SimError::InvalidSetting {
        field: field.into(),
        value: value.to_string(),
        reason: reason.to_owned(),
    }
}

fn check_finite_range(field: &str, value: f64, min: f64, max: f64) -> Result<(), SimError> {
    if !value.is_finite() || value < min || value > max {
        return Err(invalid(
            field,
            value,
            &format!("must be finite and in [{min}, {max}]"),
        ));
    }
    Ok(())
}

impl SimSettings {
    /// Decode settings from TOML text (unknown keys are errors) and validate them.
    pub fn from_toml_str(text: &str) -> Result<Self, SimError> {
        let settings: Self =
            toml::from_str(text).map_err(|e| SimError::SettingsDecode(e.to_string()))?;
        settings.validate()?;
        Ok(settings)
    }

    /// Number of physics steps per control period.
    pub fn substeps(&self) -> u64 {
        self.control_period_ns / self.physics_step_ns.max(1)
    }

    /// Gravity in the ground frame (x forward along the slope, z normal to the ground), m/s².
    pub fn gravity_in_ground_m_s2(&self) -> [f64; 3] {
        self.gravity_for_slope_m_s2(self.slope_pitch_deg, self.slope_roll_deg)
    }

    /// The slope (pitch, roll), degrees, with the base at ground x `x_m`: the
    /// constant slope plus every [`SlopeRamp`]'s change so far.
    pub fn slope_at_deg(&self, x_m: f64) -> (f64, f64) {
        self.slope_ramps.iter().fold(
            (self.slope_pitch_deg, self.slope_roll_deg),
            |(pitch, roll), ramp| {
                let k = ramp.progress(x_m);
                (
                    pitch + k * ramp.pitch_change_deg,
                    roll + k * ramp.roll_change_deg,
                )
            },
        )
    }

    /// Gravity in the ground frame for a slope (pitch, roll) in degrees, m/s².
    pub fn gravity_for_slope_m_s2(&self, pitch_deg: f64, roll_deg: f64) -> [f64; 3] {
        let p = pitch_deg.to_radians();
        let r = roll_deg.to_radians();
        let g = self.gravity_m_s2;
        [-g * p.sin(), -g * p.cos() * r.sin(), -g * p.cos() * r.cos()]
    }

    /// Check every field; the error names the first invalid one.
    pub fn validate(&self) -> Result<(), SimError> {
        self.validate_timing()?;
        self.validate_ground()?;
        self.validate_pushes()?;
        for (i, gesture) in self.arm_gestures.iter().enumerate() {
            gesture.validate(i)?;
        }
        self.validate_sensors()?;
        self.validate_drives()
    }

    /// The control period and the physics step.
    fn validate_timing(&self) -> Result<(), SimError> {
        if self.control_period_ns == 0 || self.control_period_ns > 1_000_000_000 {
            return Err(invalid(
                "control_period_ns",
                self.control_period_ns,
                "must be in (0, 1e9] ns",
            ));
        }
        if self.physics_step_ns == 0 || self.physics_step_ns > 5_000_000 {
            return Err(invalid(
                "physics_step_ns",
                self.physics_step_ns,
                "must be in (0, 5e6] ns (at most 5 ms for a stable contact)",
            ));
        }
        if !self.control_period_ns.is_multiple_of(self.physics_step_ns) {
            return Err(invalid(
                "physics_step_ns",
                self.physics_step_ns,
                &format!("must divide control_period_ns = {}", self.control_period_ns),
            ));
        }
        Ok(())
    }

    /// The slope, gravity and the slope ramps.
    fn validate_ground(&self) -> Result<(), SimError> {
        check_finite_range("slope_pitch_deg", self.slope_pitch_deg, -30.0, 30.0)?;
        check_finite_range("slope_roll_deg", self.slope_roll_deg, -30.0, 30.0)?;
        check_finite_range("gravity_m_s2", self.gravity_m_s2, 0.0, 100.0)?;
        for (i, ramp) in self.slope_ramps.iter().enumerate() {
            check_finite_range(
                &format!("slope_ramps[{i}].start_x_m"),
                ramp.start_x_m,
                -1e4,
                1e4,
            )?;
            check_finite_range(
                &format!("slope_ramps[{i}].length_m"),
                ramp.length_m,
                0.0,
                1e4,
            )?;
            check_finite_range(
                &format!("slope_ramps[{i}].pitch_change_deg"),
                ramp.pitch_change_deg,
                -30.0,
                30.0,
            )?;
            check_finite_range(
                &format!("slope_ramps[{i}].roll_change_deg"),
                ramp.roll_change_deg,
                -30.0,
                30.0,
            )?;
        }
        let (mut pitch, mut roll) = (self.slope_pitch_deg, self.slope_roll_deg);
        for ramp in &self.slope_ramps {
            pitch += ramp.pitch_change_deg;
            roll += ramp.roll_change_deg;
            if pitch.abs() > 30.0 || roll.abs() > 30.0 {
                return Err(invalid(
                    "slope_ramps",
                    format!("pitch {pitch} deg, roll {roll} deg"),
                    "the slope after the ramps must stay within 30 degrees",
                ));
            }
        }
        Ok(())
    }

    /// The scripted pushes.
    fn validate_pushes(&self) -> Result<(), SimError> {
        for (i, push) in self.pushes.iter().enumerate() {
            check_finite_range(&format!("pushes[{i}].force_n"), push.force_n, 0.0, 1e4)?;
            check_finite_range(
                &format!("pushes[{i}].duration_s"),
                push.duration_s,
                0.0,
                1e6,
            )?;
            check_finite_range(&format!("pushes[{i}].height_m"), push.height_m, 0.0, 1.3)?;
            check_finite_range(
                &format!("pushes[{i}].direction_deg"),
                push.direction_deg,
                -360.0,
                360.0,
            )?;
            check_finite_range(&format!("pushes[{i}].start_s"), push.start_s, 0.0, 1e6)?;
            check_finite_range(&format!("pushes[{i}].ramp_s"), push.ramp_s, 0.0, 1e6)?;
        }
        Ok(())
    }

    /// The sensor noise and latency.
    fn validate_sensors(&self) -> Result<(), SimError> {
        check_finite_range(
            "noise.wheel_speed_rad_s",
            self.noise.wheel_speed_rad_s,
            0.0,
            100.0,
        )?;
        check_finite_range("noise.leg_joint_rad", self.noise.leg_joint_rad, 0.0, 1.0)?;
        check_finite_range(
            "noise.accelerometer_m_s2",
            self.noise.accelerometer_m_s2,
            0.0,
            100.0,
        )?;
        check_finite_range(
            "noise.gyroscope_rad_s",
            self.noise.gyroscope_rad_s,
            0.0,
            100.0,
        )?;
        if self.sensor_latency_ns > 10_000_000_000 {
            return Err(invalid(
                "sensor_latency_ns",
                self.sensor_latency_ns,
                "must be at most 1e10 ns (10 s)",
            ));
        }
        Ok(())
    }

    /// The leg backlash, the wheel and leg servos, the initial posture and the fall threshold.
    fn validate_drives(&self) -> Result<(), SimError> {
        check_finite_range("leg_backlash_rad", self.leg_backlash_rad, 0.0, 0.2)?;
        check_finite_range("wheel_friction_mu", self.wheel_friction_mu, 0.0, 5.0)?;
        check_finite_range(
            "wheel_speed_limit_rad_s",
            self.wheel_speed_limit_rad_s,
            0.0,
            1000.0,
        )?;
        check_finite_range(
            "wheel_servo_stiffness_n_m",
            self.wheel_servo_stiffness_n_m,
            0.0,
            1e6,
        )?;
        check_finite_range(
            "wheel_servo_damping_n_s_m",
            self.wheel_servo_damping_n_s_m,
            0.0,
            1e5,
        )?;
        check_finite_range(
            "wheel_roller_friction_n_s_m",
            self.wheel_roller_friction_n_s_m,
            0.0,
            1e5,
        )?;
        check_finite_range(
            "wheel_spin_inertia_kg_m2",
            self.wheel_spin_inertia_kg_m2,
            0.0,
            1.0,
        )?;
        check_finite_range(
            "wheel_tyre_relaxation_s",
            self.wheel_tyre_relaxation_s,
            0.0,
            1.0,
        )?;
        check_finite_range(
            "leg_servo_stiffness_n_m_rad",
            self.leg_servo_stiffness_n_m_rad,
            0.0,
            1e7,
        )?;
        check_finite_range(
            "leg_servo_damping_n_m_s_rad",
            self.leg_servo_damping_n_m_s_rad,
            0.0,
            1e6,
        )?;
        for (i, q) in self.initial_leg_joint_positions_rad.iter().enumerate() {
            check_finite_range(
                &format!("initial_leg_joint_positions_rad[{i}]"),
                *q,
                -std::f64::consts::PI,
                std::f64::consts::PI,
            )?;
        }
        check_finite_range("fall_tilt_deg", self.fall_tilt_deg, 0.0, 90.0)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert!(SimSettings::default().validate().is_ok());
    }

    #[test]
    fn step_must_divide_period() {
        let settings = SimSettings {
            physics_step_ns: 3_000_000,
            ..SimSettings::default()
        };
        let err = settings.validate().unwrap_err().to_string();
        assert!(err.contains("physics_step_ns"), "{err}");
    }

    #[test]
    fn bad_push_names_its_index() {
        let settings = SimSettings {
            pushes: vec![
                Push::default(),
                Push {
                    duration_s: f64::NAN,
                    ..Push::default()
                },
            ],
            ..SimSettings::default()
        };
        let err = settings.validate().unwrap_err().to_string();
        assert!(err.contains("pushes[1].duration_s"), "{err}");
    }

    #[test]
    fn unknown_toml_key_is_rejected() {
        let err = SimSettings::from_toml_str("slope_pich_deg = 5.0").unwrap_err();
        assert!(err.to_string().contains("slope_pich_deg"), "{err}");
        let ok = SimSettings::from_toml_str("slope_pitch_deg = 5.0\n[[pushes]]\nforce_n = 10.0")
            .unwrap();
        assert_eq!(ok.slope_pitch_deg, 5.0);
        assert_eq!(ok.pushes[0].force_n, 10.0);
        assert_eq!(ok.pushes[0].height_m, Push::default().height_m);
    }

    #[test]
    fn the_toml_in_docs_sim_md_is_the_defaults() {
        let doc = include_str!("../../../docs/sim.md");
        let start = doc.find("```toml\n").unwrap() + "```toml\n".len();
        let end = start + doc[start..].find("```").unwrap();
        let settings = SimSettings::from_toml_str(&doc[start..end]).unwrap();
        assert_eq!(
            settings,
            SimSettings {
                pushes: vec![Push::default()],
                slope_ramps: vec![SlopeRamp::default()],
                arm_gestures: vec![ArmGesture::default()],
                ..SimSettings::default()
            }
        );
    }

    #[test]
    fn slope_ramps_add_their_change_linearly_along_x() {
        let settings = SimSettings {
            slope_pitch_deg: 1.0,
            slope_ramps: vec![
                SlopeRamp {
                    start_x_m: 1.0,
                    length_m: 2.0,
                    pitch_change_deg: 4.0,
                    roll_change_deg: -2.0,
                },
                SlopeRamp {
                    start_x_m: 5.0,
                    length_m: 0.0,
                    pitch_change_deg: -5.0,
                    roll_change_deg: 0.0,
                },
            ],
            ..SimSettings::default()
        };
        settings.validate().unwrap();
        let close = |(p, r): (f64, f64), (ep, er): (f64, f64)| {
            assert!((p - ep).abs() < 1e-12 && (r - er).abs() < 1e-12, "{p}, {r}");
        };
        close(settings.slope_at_deg(0.0), (1.0, 0.0));
        close(settings.slope_at_deg(2.0), (3.0, -1.0));
        close(settings.slope_at_deg(4.0), (5.0, -2.0));
        close(settings.slope_at_deg(5.0), (0.0, -2.0));
        let too_steep = SimSettings {
            slope_pitch_deg: 20.0,
            slope_ramps: vec![SlopeRamp {
                pitch_change_deg: 15.0,
                ..SlopeRamp::default()
            }],
            ..SimSettings::default()
        };
        let err = too_steep.validate().unwrap_err();
        assert!(err.to_string().contains("slope_ramps"), "{err}");
        let negative = SimSettings {
            slope_ramps: vec![SlopeRamp {
                length_m: -1.0,
                ..SlopeRamp::default()
            }],
            ..SimSettings::default()
        };
        let err = negative.validate().unwrap_err();
        assert!(err.to_string().contains("slope_ramps[0].length_m"), "{err}");
    }

    #[test]
    fn slope_gravity_keeps_its_magnitude_and_pulls_downhill() {
        let settings = SimSettings {
            slope_pitch_deg: 5.0,
            slope_roll_deg: 3.0,
            ..SimSettings::default()
        };
        let g = settings.gravity_in_ground_m_s2();
        let norm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        assert!((norm - 9.81).abs() < 1e-12);
        assert!(g[0] < 0.0 && g[1] < 0.0 && g[2] < 0.0);
        assert!((g[0] / 9.81 + 5f64.to_radians().sin()).abs() < 1e-12);
    }

    #[test]
    fn push_ramp_profile() {
        let push = Push {
            force_n: 40.0,
            duration_s: 2.0,
            start_s: 1.0,
            ramp_s: 1.0,
            ..Push::default()
        };
        assert_eq!(push.force_at_n(0.5), 0.0);
        assert!((push.force_at_n(1.5) - 20.0).abs() < 1e-12);
        assert_eq!(push.force_at_n(2.5), 40.0);
        assert_eq!(push.force_at_n(3.0), 0.0);
    }
}
