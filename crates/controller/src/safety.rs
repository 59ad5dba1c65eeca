//! The defined behaviour when no fresh plan is available (docs/math.md §9's
//! Safe-stop; issue: "hold the last good plan for a few cycles, then decelerate
//! the base within its limits to a stop, body upright").

use omnimpc_qp_formulation::{MassState, Plan};
use serde::{Deserialize, Serialize};

use crate::diagnostics::CycleFault;
use crate::error::ControllerError;
use crate::masses::MassMap;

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
    /// The motion of the masses `masses` (base first, upper body second) at
    /// yaw `yaw_rad` and yaw rate `yaw_rate_rad_s`.
    pub fn at(masses: &[MassState], yaw_rad: f64, yaw_rate_rad_s: f64) -> Self {
        Self {
            base_velocity_m_s: masses[0].velocity_m_s,
            body_offset_m: [
                masses[1].position_m[0] - masses[0].position_m[0],
                masses[1].position_m[1] - masses[0].position_m[1],
            ],
            yaw_rad,
            yaw_rate_rad_s,
        }
    }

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

impl FallbackState {
    /// Short name (`"nominal"`, `"holding"`, `"stopping"`), as in the diagnostics.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Nominal => "nominal",
            Self::Holding(_) => "holding",
            Self::Stopping => "stopping",
        }
    }
}

/// Stage 4 of the cycle: the motion to command, the fresh plan's or the
/// fallback's.
pub(crate) struct Safety {
    settings: SafetySettings,
    control_period_s: f64,
    state: FallbackState,
    last_sample: MotionSample,
}

impl Safety {
    /// Nominal, with the fallback of `settings` at the control period `control_period_s`.
    pub fn new(settings: SafetySettings, control_period_s: f64) -> Self {
        Self {
            settings,
            control_period_s,
            state: FallbackState::Nominal,
            last_sample: MotionSample::default(),
        }
    }

    /// Where the fallback is (after the last cycle).
    pub fn state(&self) -> FallbackState {
        self.state
    }

    /// Cycles since the last fresh plan: 0 when nominal, `hold_cycles + 1` when stopping.
    pub fn cycles(&self) -> u32 {
        match self.state {
            FallbackState::Nominal => 0,
            FallbackState::Holding(n) => n,
            FallbackState::Stopping => self.settings.hold_cycles + 1,
        }
    }

    /// Back to nominal.
    pub fn reset(&mut self) {
        self.state = FallbackState::Nominal;
    }

    /// The motion of this cycle: the planner's when it produced one,
    /// otherwise the fallback's (`good_plan` the last good plan, if any);
    /// never a non-finite one. Returns the fault of the cycle.
    pub fn motion(
        &mut self,
        planned: Result<MotionSample, CycleFault>,
        good_plan: Option<&Plan>,
        masses: &MassMap,
    ) -> (MotionSample, CycleFault) {
        let (sample, fault) = match planned {
            Ok(sample) => {
                self.state = FallbackState::Nominal;
                (sample, CycleFault::None)
            }
            Err(fault) => (self.fallback_motion(good_plan, masses), fault),
        };
        if sample.is_finite() {
            (sample, fault)
        } else {
            (decelerate(&sample, &self.settings, 0.0), fault)
        }
    }

    /// The motion when no fresh plan is available: follow the last good plan
    /// for `safety.hold_cycles`, then decelerate to a stop with the body upright.
    fn fallback_motion(&mut self, good_plan: Option<&Plan>, masses: &MassMap) -> MotionSample {
        let dt = self.control_period_s;
        let hold = self.settings.hold_cycles;
        let next_state = match self.state {
            FallbackState::Nominal => FallbackState::Holding(1),
            FallbackState::Holding(n) if n < hold => FallbackState::Holding(n + 1),
            FallbackState::Holding(_) | FallbackState::Stopping => FallbackState::Stopping,
        };
        self.state = if good_plan.is_some() {
            next_state
        } else {
            FallbackState::Stopping
        };
        let sample = match (self.state, good_plan) {
            (FallbackState::Holding(n), Some(plan)) => {
                sample_plan(plan, n as f64 * dt + dt, self.control_period_s, masses)
            }
            _ => decelerate(&self.last_sample, &self.settings, dt),
        };
        self.last_sample = sample;
        sample
    }
}

/// `plan`'s motion at `time_s` after it was computed (linear interpolation
/// between its samples; its state after one control period at
/// `control_period_s`), its masses read by `masses`.
fn sample_plan(plan: &Plan, time_s: f64, control_period_s: f64, masses: &MassMap) -> MotionSample {
    let first = masses.motion(
        &plan.next_state.masses,
        plan.next_state.yaw_rad,
        plan.next_state.yaw_rate_rad_s,
    );
    let mut previous = (control_period_s, first);
    for s in &plan.samples {
        let here = masses.motion(&s.masses, s.yaw_rad, s.yaw_rate_rad_s);
        if time_s <= s.time_s {
            let span = s.time_s - previous.0;
            let w = if span > 0.0 {
                ((time_s - previous.0) / span).clamp(0.0, 1.0)
            } else {
                1.0
            };
            let mix = |a: f64, b: f64| a + w * (b - a);
            let p = previous.1;
            return MotionSample {
                base_velocity_m_s: [
                    mix(p.base_velocity_m_s[0], here.base_velocity_m_s[0]),
                    mix(p.base_velocity_m_s[1], here.base_velocity_m_s[1]),
                ],
                body_offset_m: [
                    mix(p.body_offset_m[0], here.body_offset_m[0]),
                    mix(p.body_offset_m[1], here.body_offset_m[1]),
                ],
                yaw_rad: mix(p.yaw_rad, here.yaw_rad),
                yaw_rate_rad_s: mix(p.yaw_rate_rad_s, here.yaw_rate_rad_s),
            };
        }
        previous = (s.time_s, here);
    }
    previous.1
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
