//! The defined behaviour when no fresh plan is available (MATH.md section 9's
//! Safe-stop; issue: "hold the last good plan for a few cycles, then decelerate
//! the base within its limits to a stop, body upright").

use serde::{Deserialize, Serialize};

use crate::error::ControllerError;

/// One instant of commanded motion: what the actuation stage needs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MotionSample {
    /// Base mass velocity, world frame, m/s.
    pub base_velocity_m_s: [f64; 2],
    /// Upper-body offset `c - b`, world frame, m.
    pub body_offset_m: [f64; 2],
    /// Base yaw, rad.
    pub yaw_rad: f64,
    /// Base yaw rate, rad/s.
    pub yaw_rate_rad_s: f64,
}

impl MotionSample {
    /// Whether every field is finite.
    pub fn is_finite(&self) -> bool {
        self.base_velocity_m_s
            .iter()
            .chain(self.body_offset_m.iter())
            .all(|v| v.is_finite())
            && self.yaw_rad.is_finite()
            && self.yaw_rate_rad_s.is_finite()
    }
}

/// Settings of the fallback.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafetySettings {
    /// Cycles during which the last good plan is followed after a failure. Default 10.
    pub hold_cycles: u32,
    /// Base deceleration of the safe stop, m/s². Default 0.5.
    pub stop_deceleration_m_s2: f64,
    /// Yaw-rate deceleration of the safe stop, rad/s². Default 1.5.
    pub stop_yaw_deceleration_rad_s2: f64,
    /// Speed at which the body returns upright during the safe stop, m/s. Default 0.05.
    pub body_return_speed_m_s: f64,
}

impl Default for SafetySettings {
    fn default() -> Self {
        Self {
            hold_cycles: 10,
            stop_deceleration_m_s2: 0.5,
            stop_yaw_deceleration_rad_s2: 1.5,
            body_return_speed_m_s: 0.05,
        }
    }
}

impl SafetySettings {
    /// Check ranges.
    pub fn validate(&self) -> Result<(), ControllerError> {
        for (key, v) in [
            ("safety.stop_deceleration_m_s2", self.stop_deceleration_m_s2),
            (
                "safety.stop_yaw_deceleration_rad_s2",
                self.stop_yaw_deceleration_rad_s2,
            ),
            ("safety.body_return_speed_m_s", self.body_return_speed_m_s),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(ControllerError::Config {
                    key: key.into(),
                    problem: format!("{v} must be > 0"),
                });
            }
        }
        Ok(())
    }
}

/// Where the fallback is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum FallbackState {
    /// Fresh plans are coming.
    #[default]
    Nominal,
    /// Following the last good plan; the count of cycles since it.
    Holding(u32),
    /// Decelerating to a stop with the body returning upright.
    Stopping,
}

/// Steps a [`MotionSample`] towards rest within the settings' limits.
///
/// Pure: no clock; `dt_s` is the control period.
pub fn decelerate(sample: &MotionSample, settings: &SafetySettings, dt_s: f64) -> MotionSample {
    let toward = |v: f64, step: f64| {
        if v.abs() <= step {
            0.0
        } else {
            v - step * v.signum()
        }
    };
    let speed = (sample.base_velocity_m_s[0].powi(2) + sample.base_velocity_m_s[1].powi(2)).sqrt();
    let dv = settings.stop_deceleration_m_s2 * dt_s;
    let base_velocity_m_s = if speed <= dv || !speed.is_finite() {
        [0.0; 2]
    } else {
        let k = (speed - dv) / speed;
        [
            sample.base_velocity_m_s[0] * k,
            sample.base_velocity_m_s[1] * k,
        ]
    };
    let offset = (sample.body_offset_m[0].powi(2) + sample.body_offset_m[1].powi(2)).sqrt();
    let dc = settings.body_return_speed_m_s * dt_s;
    let body_offset_m = if offset <= dc || !offset.is_finite() {
        [0.0; 2]
    } else {
        let k = (offset - dc) / offset;
        [sample.body_offset_m[0] * k, sample.body_offset_m[1] * k]
    };
    let yaw_rate = if sample.yaw_rate_rad_s.is_finite() {
        toward(
            sample.yaw_rate_rad_s,
            settings.stop_yaw_deceleration_rad_s2 * dt_s,
        )
    } else {
        0.0
    };
    MotionSample {
        base_velocity_m_s,
        body_offset_m,
        yaw_rad: if sample.yaw_rad.is_finite() {
            sample.yaw_rad + yaw_rate * dt_s
        } else {
            0.0
        },
        yaw_rate_rad_s: yaw_rate,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deceleration_reaches_rest_in_the_closed_form_time() {
        let settings = SafetySettings::default();
        let mut s = MotionSample {
            base_velocity_m_s: [0.3, 0.4],
            body_offset_m: [0.03, 0.0],
            yaw_rad: 0.0,
            yaw_rate_rad_s: 0.6,
        };
        let dt = 0.01;
        let mut cycles = 0;
        while s.base_velocity_m_s != [0.0; 2] {
            let before = s.base_velocity_m_s;
            s = decelerate(&s, &settings, dt);
            let dv = ((before[0] - s.base_velocity_m_s[0]).powi(2)
                + (before[1] - s.base_velocity_m_s[1]).powi(2))
            .sqrt();
            assert!(dv <= settings.stop_deceleration_m_s2 * dt + 1e-12);
            cycles += 1;
        }
        // 0.5 m/s at 0.5 m/s^2: 1 s = 100 cycles.
        assert_eq!(cycles, 100);
        assert_eq!(s.body_offset_m, [0.0; 2]);
        assert_eq!(s.yaw_rate_rad_s, 0.0);
    }

    #[test]
    fn non_finite_samples_come_out_finite() {
        let s = MotionSample {
            base_velocity_m_s: [f64::NAN, 0.0],
            body_offset_m: [f64::INFINITY, 0.0],
            yaw_rad: f64::NAN,
            yaw_rate_rad_s: f64::NAN,
        };
        assert!(decelerate(&s, &SafetySettings::default(), 0.01).is_finite());
    }
}
