//! The observer's tuning, loadable from TOML.

use serde::{Deserialize, Serialize};

use crate::error::ObserverError;
use crate::slip::SlipSettings;

/// Tuning of the [`crate::Observer`].
///
/// Every field has a default (given in its doc) that suits Pepper at a 10 ms
/// control cycle; unknown keys are refused when loading from TOML.
///
/// The three `*_feedback` fields are the partial-feedback factors `alpha` of
/// docs/math.md §10, `x = alpha x_measured + (1 - alpha) x_predicted`, applied
/// to the measured quantity of each mass. The unmeasured derivatives are
/// corrected from the same innovation with the gains of a critically damped
/// fading-memory filter of the same bandwidth (see [`crate::FeedbackGains`] and
/// `docs/observer.md`), so one number per measured quantity tunes each loop.
///
/// ```
/// use omnimpc_observer::ObserverSettings;
/// let s: ObserverSettings = toml::from_str("sensor_latency_s = 0.02\ndead_band_m = [0.004, 0.003]")?;
/// assert_eq!(s.sensor_latency_s, 0.02);
/// assert_eq!(s.base_velocity_feedback, ObserverSettings::default().base_velocity_feedback);
/// assert!(s.validate().is_ok());
/// # Ok::<(), toml::de::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObserverSettings {
    /// Partial feedback of the base position on the odometry position, in (0, 1].
    /// Default `1.0`: the odometry position is already an integral of the wheel
    /// speeds (its noise is integrated, not raw), and the model has no
    /// independent information about the absolute position; a lower value only
    /// makes the estimate lag the odometry.
    pub base_position_feedback: f64,
    /// Partial feedback of the base velocity on the odometry velocity, in (0, 1],
    /// for the part of the innovation beyond `base_velocity_band_m_s`.
    /// Default `0.5`: halves the variance of the wheel-speed noise
    /// (`alpha / (2 - alpha)` = 1/3 of it in steady state) while a model error is
    /// absorbed within a few cycles (error time constant about 3 cycles, 30 ms
    /// at 10 ms). The seed (V.2.2) reports that the full sensor value is too noisy.
    pub base_velocity_feedback: f64,
    /// Partial feedback of the base velocity, in (0, 1], for the part of the
    /// innovation within `base_velocity_band_m_s`. Default `0.05`. The
    /// odometry lags the commanded velocity by the wheel servos' response,
    /// and a large share of that small, systematic difference pulls the MPC's
    /// initial state behind its own plan at every change of speed: with a band
    /// of 0.02 m/s a 0.5 m/s step stop reverses at 0.75 cm/s instead of
    /// 3.4 cm/s (docs/observer.md). The MPC's initial yaw rate takes this
    /// share of the odometry's difference from the plan (whatever the band).
    pub base_velocity_small_feedback: f64,
    /// Innovation of the base velocity (per axis) up to which
    /// `base_velocity_small_feedback` applies, m/s; beyond it a push or a
    /// model error is taken at `base_velocity_feedback`; widened by
    /// `base_velocity_lag_band_s`. Default `0.0` (only the widening): 0.02
    /// stops without reversing but lets a 3 N·s push lift a wheel by 0.03°
    /// (the experiments' push-recovery check), and so does 0.005.
    pub base_velocity_band_m_s: f64,
    /// Widening of the velocity band with the model's acceleration `a`, s, in
    /// [0, 0.1]: the part of the velocity innovation within
    /// `base_velocity_band_m_s + base_velocity_lag_band_s * |a|` is taken at
    /// `base_velocity_small_feedback`. The odometry runs ahead of or behind
    /// the model by a few milliseconds times `a` while the speed changes (the
    /// wheel servos' response, a sensor latency); standing or at a constant
    /// speed the band is `base_velocity_band_m_s`, so a push is taken at the
    /// full feedback from its first cycle. The widening is at most 0.025 m/s
    /// (a tilt recovery's accelerations do not hide a push). Default `0.04`: issue 23's 0.5 m/s
    /// step stop reverses at 0.85 cm/s (3.4 cm/s without), a 20 ms sensor
    /// latency tracks at 1.11x the causal floor (1.43x) (docs/observer.md).
    pub base_velocity_lag_band_s: f64,
    /// Share, in [0, 1], of the critically damped acceleration correction that the
    /// base velocity's innovation drives (1 = the full gain derived from
    /// `base_velocity_feedback`, 0 = the base acceleration is the model's).
    /// Default `0.0`: Pepper's base is velocity-servoed, so its acceleration is
    /// the commanded one; feeding back an acceleration differentiated from the
    /// wheel speeds closes a loop through the MPC's initial state (the command
    /// follows the estimate, which follows the command's servo lag) that
    /// overshot a 0.5 m/s stop by 0.48 m/s in closed loop on the simulator,
    /// against 0.04 m/s without it (`docs/observer.md`).
    pub base_acceleration_feedback: f64,
    /// Partial feedback of the upper-body position on the forward kinematics of
    /// the leg encoders, in (0, 1]. Default `0.05`: the leg joints are position
    /// servos that follow the planned posture up to a steady error (gravity load,
    /// backlash, encoder quantisation). Replanning each cycle from the full
    /// measurement integrates that error: on a 5° slope the servos' 0.4 mm sag
    /// per cycle ratcheted the body downhill until the robot rolled away in
    /// closed loop on the simulator; at 0.05 the body leans uphill and holds
    /// (`docs/observer.md`). The seed (V.2.2) reports the same: full feedback is
    /// too noisy.
    pub upper_body_position_feedback: f64,
    /// Backlash dead band, m, per axis of the base frame (x forward, y left).
    /// The measured `c - b` goes through a play (backlash) operator of this
    /// half-width: deviations of the reading from the held value smaller than the
    /// band are ignored, larger ones drag the held value along at the band's
    /// distance. The filter then corrects its prediction towards the held value.
    /// Default `[0.003, 0.003]` (about 0.4° of joint play at the 0.46 m from the
    /// knee to the upper body's CoM; Pepper's actual backlash is *unverified*).
    /// `0` disables the dead band. See `docs/observer.md` for why the band is not
    /// centred on the prediction.
    pub dead_band_m: [f64; 2],
    /// Time constant of the accelerometer correction of the gyro-integrated
    /// inclination (complementary filter), s, > 0. Default `0.5`: the gyro carries
    /// the motion below 0.5 s, the accelerometer removes gyro drift above.
    pub accelerometer_time_constant_s: f64,
    /// The accelerometer corrects the inclination only while its reading, after
    /// removing the base's own acceleration, differs from `g` by less than this,
    /// m/s², > 0. Default `2.0` (rejects impacts and unmodelled accelerations).
    pub accelerometer_gate_m_s2: f64,
    /// Which estimate of the base's own acceleration is removed from the
    /// accelerometer before it corrects the inclination. Default `"odometry"`:
    /// the change of the odometry's base velocity over the frame interval (what
    /// the wheels actually did, a push included); `"model"`: the filtered
    /// two-mass estimate (the commanded jerk corrected by odometry), which lags a
    /// push by a few tenths of a second and lets its acceleration into the
    /// inclination (0.9° of false tilt for a 40 N sideways push that truly
    /// tilts the robot by 0.2°; `docs/observer.md`). Without a valid odometry in
    /// this frame and the previous one, the model's acceleration is used.
    pub accelerometer_compensation: AccelerometerCompensation,
    /// Time constant of the low-pass that extracts the ground slope from the
    /// inclination while a tilt is physically plausible (the base rotated
    /// recently, or the model's CoP is near an edge), s, > 0. Default `3.0`.
    /// Longer: slower pushes are still seen as tilt, but a real change of slope
    /// takes longer to be learnt.
    pub slope_time_constant_s: f64,
    /// Time constant of the slope low-pass while a tilt is physically
    /// implausible: the gyroscope has been quiet for `slope_quiet_time_s` and the
    /// model's CoP is at least `slope_fast_min_cop_margin_m` inside the support
    /// triangle, so the base stands on its three wheels and its inclination *is*
    /// the ground's. s, > 0 and at most `slope_time_constant_s`. Default `0.2`:
    /// from a flat belief on a 5° slope the estimate is within 0.3° after 1.7 s
    /// (the accelerometer's own 0.5 s lag dominates), and IMU noise is still
    /// averaged over 20 cycles. See `docs/observer.md`.
    pub slope_fast_time_constant_s: f64,
    /// The gyroscope counts as quiet while its horizontal rate, low-passed with
    /// the time constant `slope_quiet_time_s`, is below this, rad/s, >= 0 and at
    /// most `slope_freeze_rate_rad_s`. Default `0.01` (0.57°/s; white gyro noise
    /// of 0.005 rad/s per sample averages to 0.0007 rad/s): from a flat belief on
    /// 5° the slope is within 0.3° after 1.65 s, 2 s after driving onto a 5° ramp
    /// within 0.005°. It was `0.0` (fast filter disabled) until the
    /// accelerometer's compensation used the odometry's acceleration: the model's
    /// lagging estimate let unmodelled accelerations through to the slope (an
    /// 80 N push that does not tip moved it 1.7°, now 0.15°; driving on a 5°
    /// slope 0.54°, now 0.01°; `docs/observer.md`). A tilt that builds up slower
    /// than this is absorbed into the slope within about
    /// `slope_fast_time_constant_s` (the documented failure mode); `0` never
    /// uses the fast slope filter (the 3 s filter throughout).
    pub slope_quiet_rate_rad_s: f64,
    /// How long the gyroscope must have been quiet before the fast slope filter
    /// is used, and the time constant of the rate's low-pass, s, > 0. Default
    /// `0.5`: a tilt without a holding force cannot stay still that long (the
    /// robot falls back onto its wheels within a few tenths of a second), and
    /// after a push the slope stays on the slow filter until about 2 s after the
    /// rotation stopped.
    pub slope_quiet_time_s: f64,
    /// The fast slope filter needs the model's centre of pressure (the two
    /// masses' estimated positions and accelerations, under the gravity of the
    /// current inclination) at least this far inside the unshrunk support
    /// triangle, m, >= 0. Default `0.02`: with the CoP nearer an edge the robot's
    /// own motion can lift a wheel, so a change of inclination may be a tilt.
    pub slope_fast_min_cop_margin_m: f64,
    /// The slope estimate is frozen while the gyroscope's horizontal rate (the
    /// base rotating about a horizontal axis) exceeds this, rad/s, >= 0.
    /// Default `0.05` (2.9°/s): a push tilts the robot faster than this, driving
    /// onto a ramp at walking speed also does (and is then first seen as tilt).
    /// `0` freezes the slope whenever the gyro reads any horizontal rate; a very
    /// large value never freezes it.
    pub slope_freeze_rate_rad_s: f64,
    /// The tilt is reported (`EstimatedState::tilt` is `Some`) from this angle
    /// about the best-matching edge, rad, >= 0. Default `0.004` (0.23°), above the
    /// inclination noise; the supervisor applies its own entry threshold.
    pub tilt_report_threshold_rad: f64,
    /// Sensor latency compensated by extrapolating the estimate with the model,
    /// s, in [0, 0.5]. Default `0.0` (Pepper's is *unverified*; the DCM cycle is
    /// 10–12 ms).
    pub sensor_latency_s: f64,
    /// Largest accepted time between two frames, s, > 0. Default `0.1`. A longer
    /// gap re-initialises the velocities, accelerations and inclination from the
    /// measurements (position, yaw and slope are held) and sets
    /// [`crate::ObserverFlags::reinitialized`].
    pub max_frame_interval_s: f64,
    /// Smallest accepted time between two frames, s, > 0 and below
    /// `max_frame_interval_s`. Default `0.001`. A frame sooner than this is
    /// rejected with [`crate::ObserverError::FrameIntervalTooShort`].
    pub min_frame_interval_s: f64,
    /// Largest plausible time between two frames, s, >= `max_frame_interval_s`.
    /// Default `5.0`. A frame further ahead of the last accepted one is a clock
    /// glitch: rejected ([`crate::ObserverError::TimeJump`]), and not the
    /// reference of the next frame (docs/observer.md, "Time faults").
    pub max_time_jump_s: f64,
    /// Regular intervals (within `[min_frame_interval_s, max_frame_interval_s]`)
    /// in a row between rejected frames after which their time base is taken as
    /// the new one (a driver restart, a stepped clock): the frame completing them
    /// is accepted and re-initialises the observer. >= 1. Default `3`.
    pub resync_regular_frames: u32,
    /// Frames rejected in a row (for their timestamps) after which the next
    /// frame is accepted whatever its timestamp (unless it repeats the last
    /// accepted one's: a frozen clock is never followed) and re-initialises the
    /// observer. >= 1. Default `5` (below `safety.hold_cycles`, so a time fault
    /// alone never brings the fallback to its stop).
    pub max_rejected_frames: u32,
    /// Largest accepted |wheel speed|, rad/s, > 0. Default `25.0` (as the
    /// hw-interface's sensor limits: 1.75 m/s at the rim).
    pub max_wheel_speed_rad_s: f64,
    /// Accepted excursion of a leg joint reading beyond the model's joint limits,
    /// rad, >= 0. Default `0.05`.
    pub leg_joint_tolerance_rad: f64,
    /// Largest accepted |accelerometer component|, m/s², > 0. Default `156.9064` (16 g).
    pub max_accelerometer_m_s2: f64,
    /// Largest accepted |gyroscope component|, rad/s, > 0. Default `35.0`.
    pub max_gyroscope_rad_s: f64,
    /// What the slow slope filter learns after the rate freeze
    /// (`slope_freeze_rate_rad_s`) lets go is taken back when the base
    /// rotates that fast again within this time, s, >= 0. Default `0.3`.
    /// At the apex of a rocking tilt the gyro rate passes zero between two
    /// fast rotations, and the slow filter took part of each tilt into the
    /// slope: after a 1.6 s episode (latency-20ms plant, 18 N s from
    /// behind) the robot back on three wheels was seen tilted by about 1°
    /// (docs/observer.md). A ramp driven onto stays quiet after its
    /// transition and keeps what it learnt. `0` never takes it back.
    pub slope_rollback_s: f64,
    /// The wheel-slip detector (`[observer.slip]`; docs/observer.md "Wheel slip").
    pub slip: SlipSettings,
    /// The accelerometer corrects the inclination only while the direction it
    /// reads (after removing the base's own acceleration, low-passed over
    /// `accelerometer_innovation_time_constant_s`) is within this angle of
    /// the gyro-propagated attitude, rad, >= 0, for at most
    /// `accelerometer_innovation_max_gate_s` in a row. Default `0.05` (2.9°).
    /// A disagreement that large, with the gyro seeing no rotation, is an
    /// acceleration the odometry did not see (a push sliding the wheels'
    /// rims: docs/observer.md "Innovation gate"), not a lean. The gate arms
    /// once the reading has agreed after a (re)initialisation, so a wrong
    /// starting attitude is still corrected. `0` disables it.
    pub accelerometer_innovation_gate_rad: f64,
    /// The longest run of frames the innovation gate rejects, s, >= 0; then
    /// the accelerometer is taken again until it agrees (a real change the
    /// gyro missed). Default `0.5`.
    pub accelerometer_innovation_max_gate_s: f64,
    /// Time constant of the low-pass of the accelerometer's direction that
    /// the innovation gate compares, s, > 0. Default `0.05`: the odometry's
    /// finite difference makes the compensated reading noisy (with 0.1 rad/s
    /// of wheel-speed noise, about 0.7 m/s² a frame), which a per-frame gate
    /// at 2.9° would cut one-sidedly; a push lasts tenths of a second.
    pub accelerometer_innovation_time_constant_s: f64,
}

/// The base acceleration removed from the accelerometer reading
/// ([`ObserverSettings::accelerometer_compensation`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AccelerometerCompensation {
    /// The finite difference of the odometry's base velocity (the default).
    #[default]
    Odometry,
    /// The filtered two-mass estimate of the base acceleration.
    Model,
}

impl Default for ObserverSettings {
    fn default() -> Self {
        Self {
            base_position_feedback: 1.0,
            base_velocity_feedback: 0.5,
            base_velocity_small_feedback: 0.05,
            base_velocity_band_m_s: 0.0,
            base_velocity_lag_band_s: 0.04,
            base_acceleration_feedback: 0.0,
            upper_body_position_feedback: 0.05,
            dead_band_m: [0.003, 0.003],
            accelerometer_time_constant_s: 0.5,
            accelerometer_gate_m_s2: 2.0,
            accelerometer_compensation: AccelerometerCompensation::Odometry,
            slope_time_constant_s: 3.0,
            slope_fast_time_constant_s: 0.2,
            slope_quiet_rate_rad_s: 0.01,
            slope_quiet_time_s: 0.5,
            slope_fast_min_cop_margin_m: 0.02,
            slope_freeze_rate_rad_s: 0.05,
            tilt_report_threshold_rad: 0.004,
            sensor_latency_s: 0.0,
            max_frame_interval_s: 0.1,
            min_frame_interval_s: 0.001,
            max_time_jump_s: 5.0,
            resync_regular_frames: 3,
            max_rejected_frames: 5,
            max_wheel_speed_rad_s: 25.0,
            leg_joint_tolerance_rad: 0.05,
            max_accelerometer_m_s2: 16.0 * 9.80665,
            max_gyroscope_rad_s: 35.0,
            slope_rollback_s: 0.3,
            slip: SlipSettings::default(),
            accelerometer_innovation_gate_rad: 0.05,
            accelerometer_innovation_max_gate_s: 0.5,
            accelerometer_innovation_time_constant_s: 0.05,
        }
    }
}

fn check(
    field: &'static str,
    value: f64,
    ok: bool,
    expected: &'static str,
) -> Result<(), ObserverError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ObserverError::InvalidSetting {
            field,
            value,
            expected,
        })
    }
}

impl ObserverSettings {
    /// The base velocity's band and shares (part of [`Self::validate`]).
    fn validate_velocity_feedback(&self) -> Result<(), ObserverError> {
        check(
            "base_velocity_small_feedback",
            self.base_velocity_small_feedback,
            self.base_velocity_small_feedback > 0.0 && self.base_velocity_small_feedback <= 1.0,
            "a partial-feedback factor in (0, 1]",
        )?;
        check(
            "base_velocity_band_m_s",
            self.base_velocity_band_m_s,
            (0.0..1.0).contains(&self.base_velocity_band_m_s),
            "a band in [0, 1) m/s",
        )?;
        check(
            "base_velocity_lag_band_s",
            self.base_velocity_lag_band_s,
            (0.0..=0.1).contains(&self.base_velocity_lag_band_s),
            "a time in [0, 0.1] s",
        )?;
        check(
            "base_acceleration_feedback",
            self.base_acceleration_feedback,
            (0.0..=1.0).contains(&self.base_acceleration_feedback),
            "a share in [0, 1]",
        )?;
        Ok(())
    }

    /// Check every field's range; the error names the first offending field.
    pub fn validate(&self) -> Result<(), ObserverError> {
        for (field, v) in [
            ("base_position_feedback", self.base_position_feedback),
            ("base_velocity_feedback", self.base_velocity_feedback),
            (
                "upper_body_position_feedback",
                self.upper_body_position_feedback,
            ),
        ] {
            check(
                field,
                v,
                v > 0.0 && v <= 1.0,
                "a partial-feedback factor in (0, 1]",
            )?;
        }
        self.validate_velocity_feedback()?;
        for (field, v) in [
            ("dead_band_m[0]", self.dead_band_m[0]),
            ("dead_band_m[1]", self.dead_band_m[1]),
        ] {
            check(
                field,
                v,
                (0.0..=0.1).contains(&v),
                "a finite dead band in [0, 0.1] m",
            )?;
        }
        for (field, v) in [
            (
                "accelerometer_time_constant_s",
                self.accelerometer_time_constant_s,
            ),
            ("accelerometer_gate_m_s2", self.accelerometer_gate_m_s2),
            ("slope_time_constant_s", self.slope_time_constant_s),
            (
                "slope_fast_time_constant_s",
                self.slope_fast_time_constant_s,
            ),
            ("slope_quiet_time_s", self.slope_quiet_time_s),
            ("max_frame_interval_s", self.max_frame_interval_s),
            ("min_frame_interval_s", self.min_frame_interval_s),
            ("max_time_jump_s", self.max_time_jump_s),
            ("max_wheel_speed_rad_s", self.max_wheel_speed_rad_s),
            ("max_accelerometer_m_s2", self.max_accelerometer_m_s2),
            ("max_gyroscope_rad_s", self.max_gyroscope_rad_s),
            (
                "accelerometer_innovation_time_constant_s",
                self.accelerometer_innovation_time_constant_s,
            ),
        ] {
            check(field, v, v > 0.0, "a finite value > 0")?;
        }
        for (field, v) in [
            ("slope_freeze_rate_rad_s", self.slope_freeze_rate_rad_s),
            ("slope_rollback_s", self.slope_rollback_s),
            (
                "accelerometer_innovation_gate_rad",
                self.accelerometer_innovation_gate_rad,
            ),
            (
                "accelerometer_innovation_max_gate_s",
                self.accelerometer_innovation_max_gate_s,
            ),
            ("tilt_report_threshold_rad", self.tilt_report_threshold_rad),
            ("leg_joint_tolerance_rad", self.leg_joint_tolerance_rad),
            ("slope_quiet_rate_rad_s", self.slope_quiet_rate_rad_s),
            (
                "slope_fast_min_cop_margin_m",
                self.slope_fast_min_cop_margin_m,
            ),
        ] {
            check(field, v, v >= 0.0, "a finite value >= 0")?;
        }
        check(
            "min_frame_interval_s",
            self.min_frame_interval_s,
            self.min_frame_interval_s < self.max_frame_interval_s,
            "less than max_frame_interval_s",
        )?;
        check(
            "max_time_jump_s",
            self.max_time_jump_s,
            self.max_time_jump_s >= self.max_frame_interval_s,
            "at least max_frame_interval_s",
        )?;
        self.slip.validate()?;
        for (field, v) in [
            ("resync_regular_frames", self.resync_regular_frames),
            ("max_rejected_frames", self.max_rejected_frames),
        ] {
            check(field, f64::from(v), v >= 1, "at least 1")?;
        }
        check(
            "slope_fast_time_constant_s",
            self.slope_fast_time_constant_s,
            self.slope_fast_time_constant_s <= self.slope_time_constant_s,
            "at most slope_time_constant_s",
        )?;
        check(
            "slope_quiet_rate_rad_s",
            self.slope_quiet_rate_rad_s,
            self.slope_quiet_rate_rad_s <= self.slope_freeze_rate_rad_s,
            "at most slope_freeze_rate_rad_s",
        )?;
        check(
            "sensor_latency_s",
            self.sensor_latency_s,
            (0.0..=0.5).contains(&self.sensor_latency_s),
            "a latency in [0, 0.5] s",
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(ObserverSettings::default().validate(), Ok(()));
    }

    #[test]
    fn each_bad_value_names_its_field() {
        type Spoil = fn(&mut ObserverSettings);
        let cases: [(Spoil, &str); 12] = [
            (
                |s| s.base_velocity_lag_band_s = 0.2,
                "base_velocity_lag_band_s",
            ),
            (|s| s.base_velocity_feedback = 0.0, "base_velocity_feedback"),
            (
                |s| s.upper_body_position_feedback = 1.5,
                "upper_body_position_feedback",
            ),
            (|s| s.dead_band_m[1] = -0.001, "dead_band_m[1]"),
            (
                |s| s.slope_time_constant_s = f64::NAN,
                "slope_time_constant_s",
            ),
            (|s| s.sensor_latency_s = 0.6, "sensor_latency_s"),
            (
                |s| s.slope_freeze_rate_rad_s = f64::INFINITY,
                "slope_freeze_rate_rad_s",
            ),
            (
                |s| s.slope_fast_time_constant_s = 0.0,
                "slope_fast_time_constant_s",
            ),
            (
                |s| s.slope_fast_time_constant_s = 4.0,
                "slope_fast_time_constant_s",
            ),
            (
                |s| s.slope_quiet_rate_rad_s = 0.06,
                "slope_quiet_rate_rad_s",
            ),
            (|s| s.slope_quiet_time_s = -1.0, "slope_quiet_time_s"),
            (
                |s| s.slope_fast_min_cop_margin_m = f64::NAN,
                "slope_fast_min_cop_margin_m",
            ),
        ];
        for (spoil, name) in cases {
            let mut s = ObserverSettings::default();
            spoil(&mut s);
            match s.validate() {
                Err(ObserverError::InvalidSetting { field, .. }) => assert_eq!(field, name),
                other => panic!("{name}: expected InvalidSetting, got {other:?}"),
            }
        }
    }

    #[test]
    fn unknown_keys_are_refused() {
        let r: Result<ObserverSettings, _> = toml::from_str("sensor_latency = 0.01");
        assert!(r.is_err());
    }
}
