//! Wheel-slip detection: the wheels' odometry against the IMU.
//!
//! Two residuals, both in the base frame:
//! - **velocity**: the base acceleration the accelerometer reads (its
//!   horizontal specific force minus gravity along the estimated attitude)
//!   minus the one the wheels' odometry differentiates to (with the turning
//!   frame's `w x v`), integrated with a leak: while the wheels grip it stays
//!   near zero; while a wheel slides it grows as the rim's speed departs from
//!   the ground's, and it is then the odometry's velocity error;
//! - **yaw rate**: the wheels' yaw rate minus the gyroscope's rate about the
//!   world's vertical, low-passed.
//!
//! Each is divided by its threshold; the larger is the slip score, and the
//! slip flag is raised while the score is at least 1 (and for `hold_s`
//! after). docs/observer.md "Wheel slip" gives the delay and the
//! false-positive figures.

use omnimpc_model::BaseTwist;
use serde::{Deserialize, Serialize};

use crate::error::ObserverError;
use crate::inclination::{dot, normalized};

/// Tuning of the slip detector (`[observer.slip]`).
///
/// ```
/// use omnimpc_observer::SlipSettings;
/// let s: SlipSettings = toml::from_str("velocity_threshold_m_s = 0.1")?;
/// assert_eq!(s.velocity_threshold_m_s, 0.1);
/// assert_eq!(s.hold_s, SlipSettings::default().hold_s);
/// assert!(s.validate().is_ok());
/// # Ok::<(), toml::de::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SlipSettings {
    /// The velocity residual (IMU-integrated minus odometry velocity change,
    /// base frame, either axis' magnitude) at which the wheels are taken to
    /// slip, m/s, > 0. Default `0.05`.
    pub velocity_threshold_m_s: f64,
    /// Leak of the velocity residual's integrator, s, > 0: the residual of an
    /// accelerometer bias `a` settles at `a` times this. Default `0.5`.
    pub velocity_time_constant_s: f64,
    /// The yaw-rate residual (wheels minus gyroscope) at which the wheels are
    /// taken to slip, rad/s, > 0. Default `0.1`.
    pub yaw_rate_threshold_rad_s: f64,
    /// Time constant of the yaw-rate residual's low-pass, s, > 0. Default `0.05`.
    pub yaw_rate_time_constant_s: f64,
    /// How long the flag stays raised after the score fell below 1, s, >= 0.
    /// Default `0.2`.
    pub hold_s: f64,
    /// After a (re)initialisation the detector waits this long, s, >= 0,
    /// before it integrates its residuals, taking the observer's attitude,
    /// which starts from one accelerometer sample and settles with
    /// `accelerometer_time_constant_s` (0.5 s: 2 % left after 2 s). Default `2.0`.
    pub settle_s: f64,
    /// Time constant of the detector's own attitude, s, > 0: the gyro's
    /// integral corrected by the accelerometer (less the wheels'
    /// acceleration), from the observer's at the end of `settle_s`. Slower than the
    /// observer's (`accelerometer_time_constant_s`, 0.5 s), which takes a
    /// lasting slip for a lean within a second. Default `3.0`.
    pub attitude_time_constant_s: f64,
    /// While slip is flagged, the measured twist takes the IMU: the
    /// odometry's velocity plus the velocity residual, the gyroscope's yaw
    /// rate. Default `false` (the flag and score are reported, the odometry
    /// is used as it is): on the push sweep's plants, whose encoders read
    /// the ground speed, the correction changed pushes the detector should
    /// not have touched (a wheel in the air, the base rotating), and it is
    /// not yet checked there (docs/observer.md "Wheel slip").
    pub correct_odometry: bool,
    /// While slip is flagged, the measured twist's yaw rate is the
    /// gyroscope's (the yaw and the pose then turn with the gyro); implied
    /// by `correct_odometry`. Default `true`.
    pub correct_yaw: bool,
}

impl Default for SlipSettings {
    fn default() -> Self {
        Self {
            velocity_threshold_m_s: 0.05,
            velocity_time_constant_s: 0.5,
            yaw_rate_threshold_rad_s: 0.1,
            yaw_rate_time_constant_s: 0.05,
            hold_s: 0.2,
            settle_s: 2.0,
            attitude_time_constant_s: 3.0,
            correct_odometry: false,
            correct_yaw: true,
        }
    }
}

impl SlipSettings {
    /// Check every field's range; the error names the offending field
    /// (`slip.velocity_threshold_m_s`).
    pub fn validate(&self) -> Result<(), ObserverError> {
        for (field, value) in [
            ("slip.velocity_threshold_m_s", self.velocity_threshold_m_s),
            (
                "slip.velocity_time_constant_s",
                self.velocity_time_constant_s,
            ),
            (
                "slip.yaw_rate_threshold_rad_s",
                self.yaw_rate_threshold_rad_s,
            ),
            (
                "slip.yaw_rate_time_constant_s",
                self.yaw_rate_time_constant_s,
            ),
            (
                "slip.attitude_time_constant_s",
                self.attitude_time_constant_s,
            ),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ObserverError::InvalidSetting {
                    field,
                    value,
                    expected: "a finite value > 0",
                });
            }
        }
        for (field, value) in [
            ("slip.hold_s", self.hold_s),
            ("slip.settle_s", self.settle_s),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ObserverError::InvalidSetting {
                    field,
                    value,
                    expected: "a finite time >= 0 s",
                });
            }
        }
        Ok(())
    }
}

/// One frame's readings for the detector.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SlipInput {
    /// Time since the previous frame, s (> 0).
    pub dt_s: f64,
    /// The wheels' base twist, if the wheel speeds were accepted.
    pub wheels: Option<BaseTwist>,
    /// Specific force, base frame, m/s², if accepted.
    pub accelerometer: Option<[f64; 3]>,
    /// Body rate, base frame, rad/s, if accepted.
    pub gyroscope: Option<[f64; 3]>,
    /// The world's up direction in the base frame (the observer's attitude:
    /// where the detector's own starts after a reset).
    pub up: [f64; 3],
    /// Gravity's magnitude, m/s².
    pub gravity_m_s2: f64,
    /// Whether the base rotates about a horizontal axis faster than the
    /// slope's freeze rate (a push, a tilt): the IMU then reads the
    /// rotation's own accelerations, so the detector holds.
    pub holding: bool,
}

/// The detector's verdict on one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct SlipOutput {
    /// The wheels slip (score >= 1 now or within `hold_s`).
    pub slipping: bool,
    /// The larger residual over its threshold.
    pub score: f64,
    /// IMU-integrated minus odometry velocity change, base frame, m/s.
    pub velocity_m_s: [f64; 2],
    /// Wheels' minus gyroscope's yaw rate, low-passed, rad/s.
    pub yaw_rate_rad_s: f64,
    /// The gyroscope's rate about the world's vertical, rad/s (if accepted).
    pub gyro_yaw_rate_rad_s: Option<f64>,
}

/// The detector's state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct SlipDetector {
    last_wheels: Option<BaseTwist>,
    velocity_m_s: [f64; 2],
    yaw_rate_rad_s: f64,
    /// Time since the score was last at least 1, s (`None`: not since the reset).
    since_detected_s: Option<f64>,
    /// Time since the reset, s (capped).
    since_reset_s: f64,
    /// The detector's attitude: the world's up in the base frame (`None`
    /// until the first update after a reset).
    up: Option<[f64; 3]>,
}

impl SlipDetector {
    /// Forget everything; `wheels` is the first frame's twist.
    pub(crate) fn reset(&mut self, wheels: Option<BaseTwist>) {
        *self = Self {
            last_wheels: wheels,
            ..Self::default()
        };
    }

    /// The detector's attitude after this frame: the last one turned by the
    /// gyro (`u' = u x w`), then pulled towards the accelerometer's up less
    /// the wheels' acceleration (unless the reading is far from `g`: 2 m/s²);
    /// the observer's while settling.
    fn attitude(
        &mut self,
        settings: &SlipSettings,
        input: &SlipInput,
        odometry_acceleration: Option<[f64; 2]>,
    ) -> [f64; 3] {
        if self.since_reset_s < settings.settle_s {
            // Settling: the observer's attitude (which the first
            // accelerometer sample started) converges; take it.
            self.up = Some(input.up);
            return input.up;
        }
        let mut up = self.up.unwrap_or(input.up);
        if let Some(w) = input.gyroscope {
            let dt = input.dt_s;
            let turn = [
                up[1] * w[2] - up[2] * w[1],
                up[2] * w[0] - up[0] * w[2],
                up[0] * w[1] - up[1] * w[0],
            ];
            for i in 0..3 {
                up[i] += turn[i] * dt;
            }
        }
        if let (Some(f), Some(a)) = (input.accelerometer, odometry_acceleration) {
            let measured = [f[0] - a[0], f[1] - a[1], f[2]];
            let magnitude = dot(measured, measured).sqrt();
            if let (true, Some(m)) = (
                (magnitude - input.gravity_m_s2).abs() <= 2.0,
                normalized(measured),
            ) {
                let k = 1.0 - (-input.dt_s / settings.attitude_time_constant_s).exp();
                for i in 0..3 {
                    up[i] += k * (m[i] - up[i]);
                }
            }
        }
        let up = normalized(up).unwrap_or(input.up);
        self.up = Some(up);
        up
    }

    /// One frame.
    pub(crate) fn update(&mut self, settings: &SlipSettings, input: &SlipInput) -> SlipOutput {
        let dt = input.dt_s;
        self.since_reset_s = (self.since_reset_s + dt).min(1e6);
        let gyro_yaw_rate = input.gyroscope.map(|w| dot(w, input.up));
        let leak = (-dt / settings.velocity_time_constant_s).exp();
        let k_yaw = 1.0 - (-dt / settings.yaw_rate_time_constant_s).exp();
        let mut odometry_acceleration = None;
        if let (Some(now), Some(before)) = (input.wheels, self.last_wheels) {
            // d/dt of the world velocity, in the turning base frame.
            let wz = 0.5 * (now.wz_rad_s + before.wz_rad_s);
            let v = [
                0.5 * (now.vx_m_s + before.vx_m_s),
                0.5 * (now.vy_m_s + before.vy_m_s),
            ];
            odometry_acceleration = Some([
                (now.vx_m_s - before.vx_m_s) / dt - wz * v[1],
                (now.vy_m_s - before.vy_m_s) / dt + wz * v[0],
            ]);
        }
        self.last_wheels = input.wheels;
        let up = self.attitude(settings, input, odometry_acceleration);
        for k in 0..2 {
            self.velocity_m_s[k] *= leak;
        }
        let settled = self.since_reset_s >= settings.settle_s;
        if !input.holding && settled {
            if let (Some(a_wheels), Some(f)) = (odometry_acceleration, input.accelerometer) {
                for k in 0..2 {
                    let a_imu = f[k] - input.gravity_m_s2 * up[k];
                    self.velocity_m_s[k] += (a_imu - a_wheels[k]) * dt;
                }
            }
            if let (Some(w), Some(rate)) = (input.wheels, gyro_yaw_rate) {
                self.yaw_rate_rad_s += k_yaw * (w.wz_rad_s - rate - self.yaw_rate_rad_s);
            }
        } else {
            self.yaw_rate_rad_s *= 1.0 - k_yaw;
        }
        if !(self.velocity_m_s.iter().all(|v| v.is_finite()) && self.yaw_rate_rad_s.is_finite()) {
            self.velocity_m_s = [0.0; 2];
            self.yaw_rate_rad_s = 0.0;
        }
        let velocity = self.velocity_m_s[0].hypot(self.velocity_m_s[1]);
        let score = (velocity / settings.velocity_threshold_m_s)
            .max(self.yaw_rate_rad_s.abs() / settings.yaw_rate_threshold_rad_s);
        self.since_detected_s = if score >= 1.0 && settled {
            Some(0.0)
        } else {
            self.since_detected_s.map(|t| (t + dt).min(1e6))
        };
        SlipOutput {
            slipping: self.since_detected_s.is_some_and(|t| t <= settings.hold_s),
            score,
            velocity_m_s: self.velocity_m_s,
            yaw_rate_rad_s: self.yaw_rate_rad_s,
            gyro_yaw_rate_rad_s: gyro_yaw_rate,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.01;
    const G: f64 = 9.81;

    fn twist(vx: f64, wz: f64) -> BaseTwist {
        BaseTwist {
            vx_m_s: vx,
            vy_m_s: 0.0,
            wz_rad_s: wz,
        }
    }

    fn input(wheels: BaseTwist, accel_x: f64, gyro_z: f64) -> SlipInput {
        SlipInput {
            dt_s: DT,
            wheels: Some(wheels),
            accelerometer: Some([accel_x, 0.0, G]),
            gyroscope: Some([0.0, 0.0, gyro_z]),
            up: [0.0, 0.0, 1.0],
            gravity_m_s2: G,
            holding: false,
        }
    }

    /// Frames at which the flag is first raised, when the base accelerates
    /// at `a_true` while the wheels' odometry reads `a_wheels` for 1 s.
    /// The defaults without the start-up settling (the tests start settled).
    fn settings() -> SlipSettings {
        SlipSettings {
            settle_s: 0.0,
            ..SlipSettings::default()
        }
    }

    fn first_flag(a_true: f64, a_wheels: f64) -> Option<usize> {
        let settings = settings();
        let mut detector = SlipDetector::default();
        detector.reset(Some(twist(0.0, 0.0)));
        (1..=100).find(|&k| {
            let wheels = twist(a_wheels * k as f64 * DT, 0.0);
            detector
                .update(&settings, &input(wheels, a_true, 0.0))
                .slipping
        })
    }

    #[test]
    fn gripping_wheels_raise_nothing_and_a_spinning_one_is_caught() {
        // The odometry and the accelerometer agree: never.
        assert_eq!(first_flag(1.0, 1.0), None);
        // The wheels spin up at 3 m/s^2 while the base makes 1: the residual
        // grows at 2 m/s^2 (less the leak), 0.05 m/s after 26 ms: 3 frames.
        assert_eq!(first_flag(1.0, 3.0), Some(3));
    }

    #[test]
    fn an_accelerometer_bias_is_learnt_into_the_attitude_not_taken_for_slip() {
        // 0.09 m/s^2 of bias from the start (the attitude starts level): the
        // residual rises to about bias x leak (0.045 m/s) while the
        // detector's attitude (3 s) learns the bias as a lean, then fades.
        let settings = settings();
        let mut detector = SlipDetector::default();
        detector.reset(Some(twist(0.3, 0.0)));
        let mut last = SlipOutput::default();
        let mut peak: f64 = 0.0;
        for _ in 0..1000 {
            last = detector.update(&settings, &input(twist(0.3, 0.0), 0.09, 0.0));
            assert!(!last.slipping, "score {}", last.score);
            peak = peak.max(last.velocity_m_s[0]);
        }
        assert!(peak > 0.03 && peak < 0.045, "peak {peak}");
        assert!(last.velocity_m_s[0].abs() < 0.003, "{last:?}");
    }

    #[test]
    fn a_yaw_rate_the_gyro_does_not_see_is_slip_and_the_flag_is_held() {
        let settings = settings();
        let mut detector = SlipDetector::default();
        detector.reset(Some(twist(0.0, 0.0)));
        // Turning in place at 0.5 rad/s by the wheels, centripetal-free.
        let mut frames = 0;
        while !detector
            .update(&settings, &input(twist(0.0, 0.5), 0.0, 0.3))
            .slipping
        {
            frames += 1;
            assert!(frames < 10);
        }
        // 0.2 rad/s of residual, low-passed at 50 ms: 0.1 after 35 ms.
        assert_eq!(frames, 3);
        // Agreement again: the flag stays for hold_s (0.2 s) after the
        // score falls below 1, then drops.
        let mut raised = 0;
        for _ in 0..100 {
            if detector
                .update(&settings, &input(twist(0.0, 0.3), 0.0, 0.3))
                .slipping
            {
                raised += 1;
            }
        }
        assert!((18..=22).contains(&raised), "{raised} frames");
    }

    #[test]
    fn a_turn_at_constant_speed_is_centripetal_not_slip() {
        // vx 0.5 m/s, wz 0.8 rad/s: the accelerometer reads 0.4 m/s^2 to the
        // left, the odometry's w x v gives the same.
        let settings = SlipSettings::default();
        let mut detector = SlipDetector::default();
        detector.reset(Some(twist(0.5, 0.8)));
        for _ in 0..300 {
            let mut i = input(twist(0.5, 0.8), 0.0, 0.8);
            i.accelerometer = Some([0.0, 0.4, G]);
            let out = detector.update(&settings, &i);
            assert!(out.score < 1e-9, "{out:?}");
        }
    }

    #[test]
    fn settings_name_the_bad_field() {
        let bad = SlipSettings {
            yaw_rate_threshold_rad_s: 0.0,
            ..SlipSettings::default()
        };
        match bad.validate() {
            Err(ObserverError::InvalidSetting { field, .. }) => {
                assert_eq!(field, "slip.yaw_rate_threshold_rad_s")
            }
            other => panic!("{other:?}"),
        }
        let bad = SlipSettings {
            hold_s: f64::NAN,
            ..SlipSettings::default()
        };
        assert!(bad.validate().is_err());
    }
}
