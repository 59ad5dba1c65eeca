//! A scripted arm gesture: the arms' centre of mass moved relative to the
//! torso along a smooth profile, so that the plant's true centre of mass
//! moves as a real gesture moves it.

use serde::{Deserialize, Serialize};

use crate::SimError;

/// One arm gesture: both arms' centre of mass moved together, in the torso
/// frame (x forward, y left), by `amplitude_m (1 - cos(2 pi s / period_s)) / 2`
/// at `s = t - start_s` for `cycles` periods from `start_s` (0 before and
/// after): out to `amplitude_m` and back once per period, with a continuous
/// position and velocity. Gestures add up. The arms are then a body of
/// their own on a position-driven joint (`PepperSim`; docs/sim.md, "Arm
/// gestures"), so the torso feels the reaction of their acceleration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArmGesture {
    /// Simulated time at which the gesture starts, s. Default 1.0.
    pub start_s: f64,
    /// Period of one out-and-back, s. Default 2.0.
    pub period_s: f64,
    /// Number of periods. Default 1.
    pub cycles: u32,
    /// Displacement of the arms' centre of mass at the middle of a period
    /// (torso frame, x forward, y left), m. Default [0.3, 0.0].
    pub amplitude_m: [f64; 2],
}

impl Default for ArmGesture {
    fn default() -> Self {
        Self {
            start_s: 1.0,
            period_s: 2.0,
            cycles: 1,
            amplitude_m: [0.3, 0.0],
        }
    }
}

impl ArmGesture {
    /// The displacement and its rate at `time_s`: `([x, y] m, [x, y] m/s)`.
    pub fn displacement_at(&self, time_s: f64) -> ([f64; 2], [f64; 2]) {
        let s = time_s - self.start_s;
        if s < 0.0 || s >= self.period_s * f64::from(self.cycles) {
            return ([0.0; 2], [0.0; 2]);
        }
        let w = 2.0 * std::f64::consts::PI / self.period_s;
        let (sin, cos) = (w * s).sin_cos();
        let a = self.amplitude_m;
        (
            [0.5 * a[0] * (1.0 - cos), 0.5 * a[1] * (1.0 - cos)],
            [0.5 * a[0] * w * sin, 0.5 * a[1] * w * sin],
        )
    }

    /// Check the fields; `index` names the gesture in the error.
    pub(crate) fn validate(&self, index: usize) -> Result<(), SimError> {
        let field = |name: &str| format!("arm_gestures[{index}].{name}");
        let bad = |name: &str, value: f64, reason: &str| SimError::InvalidSetting {
            field: field(name),
            value: value.to_string(),
            reason: reason.to_owned(),
        };
        if !(self.start_s.is_finite() && self.start_s >= 0.0) {
            return Err(bad("start_s", self.start_s, "must be finite and >= 0"));
        }
        if !(self.period_s.is_finite() && (0.2..=100.0).contains(&self.period_s)) {
            return Err(bad("period_s", self.period_s, "must be in [0.2, 100] s"));
        }
        for (axis, a) in ["amplitude_m[0]", "amplitude_m[1]"]
            .iter()
            .zip(self.amplitude_m)
        {
            if !(a.is_finite() && a.abs() <= 0.5) {
                return Err(bad(axis, a, "must be finite, at most 0.5 m either way"));
            }
        }
        Ok(())
    }
}

/// The summed displacement and rate of `gestures` at `time_s`.
pub(crate) fn displacement_of(gestures: &[ArmGesture], time_s: f64) -> ([f64; 2], [f64; 2]) {
    gestures.iter().fold(([0.0; 2], [0.0; 2]), |(p, v), g| {
        let (dp, dv) = g.displacement_at(time_s);
        ([p[0] + dp[0], p[1] + dp[1]], [v[0] + dv[0], v[1] + dv[1]])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_profile_goes_out_and_back_smoothly() {
        let g = ArmGesture {
            start_s: 1.0,
            period_s: 2.0,
            cycles: 2,
            amplitude_m: [0.3, -0.1],
        };
        assert_eq!(g.displacement_at(0.99), ([0.0; 2], [0.0; 2]));
        let (p, _) = g.displacement_at(2.0);
        assert!((p[0] - 0.3).abs() < 1e-12 && (p[1] + 0.1).abs() < 1e-12);
        let (p, v) = g.displacement_at(3.0);
        assert!(p[0].abs() < 1e-12 && v[0].abs() < 1e-12);
        assert_eq!(g.displacement_at(5.0), ([0.0; 2], [0.0; 2]));
        // the rate is the derivative of the position
        let h = 1e-6;
        let (a, _) = g.displacement_at(1.7 - h);
        let (b, _) = g.displacement_at(1.7 + h);
        let (_, v) = g.displacement_at(1.7);
        assert!(((b[0] - a[0]) / (2.0 * h) - v[0]).abs() < 1e-6);
    }

    #[test]
    fn a_bad_gesture_names_its_field() {
        let g = ArmGesture {
            amplitude_m: [0.0, 0.8],
            ..ArmGesture::default()
        };
        let err = g.validate(2).unwrap_err().to_string();
        assert!(err.contains("arm_gestures[2].amplitude_m[1]"), "{err}");
    }
}
