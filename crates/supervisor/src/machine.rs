//! The mode state machine of docs/math.md §9:
//! `Balanced -> Tilting(edge) -> Landing -> Balanced`, plus `SafeStop`.
//!
//! Pure: time and every observation are inputs, nothing is read from a clock.

use omnimpc_model::WheelId;
use serde::{Deserialize, Serialize};

use crate::settings::{RecoveryStrategy, SupervisorSettings};

/// The controller's mode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Three wheels on the ground: the balanced QP (MATH 7.1).
    #[default]
    Balanced,
    /// On two wheels, `lifted_wheel` in the air: the tilt-recovery QPs (MATH 7.2, 8).
    Tilting {
        /// The wheel in the air (serialized as its driver index).
        lifted_wheel: WheelId,
    },
    /// Just back on three wheels: the landing QP (MATH 7.3).
    Landing,
    /// A fault or a fall: decelerate to a stop with the body upright.
    SafeStop,
}

impl Mode {
    /// Short name (`"balanced"`, `"tilting"`, `"landing"`, `"safe_stop"`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Balanced => "balanced",
            Self::Tilting { .. } => "tilting",
            Self::Landing => "landing",
            Self::SafeStop => "safe_stop",
        }
    }

    /// The lifted wheel while tilting, `None` otherwise.
    pub fn lifted_wheel(&self) -> Option<WheelId> {
        match self {
            Self::Tilting { lifted_wheel } => Some(*lifted_wheel),
            _ => None,
        }
    }

    /// A small integer code: 0 balanced, 1 tilting, 2 landing, 3 safe stop
    /// (the C ABI's `mode`).
    pub fn code(&self) -> u32 {
        match self {
            Self::Balanced => 0,
            Self::Tilting { .. } => 1,
            Self::Landing => 2,
            Self::SafeStop => 3,
        }
    }
}

/// The observer's tilt about one edge, as the machine sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TiltObservation {
    /// The wheel that lifts.
    pub lifted_wheel: WheelId,
    /// Tilt angle, rad (>= 0).
    pub angle_rad: f64,
    /// Tilt rate, rad/s (positive: tilting further).
    pub rate_rad_s: f64,
}

/// What the machine is told each cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MachineInput {
    /// Time of the sensor frame, s (any monotonic origin).
    pub time_s: f64,
    /// The observer's tilt (`None`: on three wheels).
    pub tilt: Option<TiltObservation>,
    /// Estimated base speed, m/s.
    pub base_speed_m_s: f64,
    /// The previous cycle ended in the controller's decelerating fallback
    /// (repeated faults): the machine goes to `SafeStop`.
    pub fault_stop: bool,
    /// The previous cycle planned normally.
    pub planning_ok: bool,
}

/// A mode change, for logs and tests.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// Time, s.
    pub time_s: f64,
    /// Mode left.
    pub from: Mode,
    /// Mode entered.
    pub to: Mode,
}

/// The state machine.
#[derive(Clone, Debug)]
pub struct ModeMachine {
    settings: SupervisorSettings,
    mode: Mode,
    entered_s: f64,
    started: bool,
    confirm_edge: Option<WheelId>,
    confirm_cycles: u32,
    transitions: u64,
    last_transition: Option<Transition>,
}

impl ModeMachine {
    /// Start in `Balanced`. `settings` should have been validated.
    pub fn new(settings: SupervisorSettings) -> Self {
        Self {
            settings,
            mode: Mode::Balanced,
            entered_s: 0.0,
            started: false,
            confirm_edge: None,
            confirm_cycles: 0,
            transitions: 0,
            last_transition: None,
        }
    }

    /// The settings.
    pub fn settings(&self) -> &SupervisorSettings {
        &self.settings
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Time the current mode was entered, s.
    pub fn entered_s(&self) -> f64 {
        self.entered_s
    }

    /// Number of transitions since construction or [`reset`](Self::reset).
    pub fn transitions(&self) -> u64 {
        self.transitions
    }

    /// The last transition, if any.
    pub fn last_transition(&self) -> Option<Transition> {
        self.last_transition
    }

    /// Back to `Balanced`, forgetting the history.
    pub fn reset(&mut self) {
        *self = Self::new(self.settings.clone());
    }

    fn enter(&mut self, to: Mode, time_s: f64) {
        if to != self.mode {
            self.last_transition = Some(Transition {
                time_s,
                from: self.mode,
                to,
            });
            self.transitions += 1;
            self.mode = to;
            self.entered_s = time_s;
        }
        self.confirm_edge = None;
        self.confirm_cycles = 0;
    }

    /// Whether `tilt` is a tilt to react to (angle threshold scaled by
    /// `factor`), counted over consecutive cycles on one edge.
    fn tilt_confirmed(&mut self, tilt: Option<TiltObservation>, factor: f64) -> Option<WheelId> {
        let s = &self.settings;
        let candidate = tilt.filter(|t| {
            t.angle_rad >= s.tilt_enter_angle_rad * factor
                && (t.rate_rad_s >= s.tilt_enter_rate_rad_s
                    || t.angle_rad >= s.tilt_certain_angle_rad * factor)
        });
        match candidate {
            Some(t) => {
                if self.confirm_edge == Some(t.lifted_wheel) {
                    self.confirm_cycles += 1;
                } else {
                    self.confirm_edge = Some(t.lifted_wheel);
                    self.confirm_cycles = 1;
                }
                (self.confirm_cycles >= self.settings.tilt_confirm_cycles).then_some(t.lifted_wheel)
            }
            None => {
                self.confirm_edge = None;
                self.confirm_cycles = 0;
                None
            }
        }
    }

    /// One cycle: the mode to plan in now.
    pub fn update(&mut self, input: &MachineInput) -> Mode {
        let t = input.time_s;
        if !self.started {
            self.started = true;
            self.entered_s = t;
        }
        if self.settings.strategy == RecoveryStrategy::BalancedOnly {
            // The comparison baseline: only faults change the mode.
            match self.mode {
                Mode::SafeStop
                    if !input.fault_stop
                        && input.planning_ok
                        && t - self.entered_s >= self.settings.safe_stop_release_s =>
                {
                    self.enter(Mode::Balanced, t);
                }
                Mode::SafeStop => {}
                _ if input.fault_stop => self.enter(Mode::SafeStop, t),
                _ => {}
            }
            return self.mode;
        }
        let dwell = t - self.entered_s;
        let angle = input.tilt.map_or(0.0, |o| o.angle_rad);
        if input.fault_stop || angle > self.settings.safe_stop_tilt_rad {
            if self.mode != Mode::SafeStop {
                self.enter(Mode::SafeStop, t);
            } else if input.fault_stop {
                // stay, and restart the release timer
                self.entered_s = t;
            }
            return self.mode;
        }
        match self.mode {
            Mode::Balanced => {
                if let Some(edge) = self.tilt_confirmed(input.tilt, 1.0) {
                    self.enter(Mode::Tilting { lifted_wheel: edge }, t);
                }
            }
            Mode::Tilting { lifted_wheel } => {
                let same_edge = input.tilt.filter(|o| o.lifted_wheel == lifted_wheel);
                let other_edge = input.tilt.filter(|o| o.lifted_wheel != lifted_wheel);
                let landed =
                    same_edge.is_none_or(|o| o.angle_rad < self.settings.landing_angle_rad);
                if let Some(edge) = self
                    .tilt_confirmed(other_edge, 1.0)
                    .filter(|_| dwell >= self.settings.min_tilting_dwell_s)
                {
                    self.enter(Mode::Tilting { lifted_wheel: edge }, t);
                } else if landed && dwell >= self.settings.min_tilting_dwell_s {
                    self.enter(Mode::Landing, t);
                }
            }
            Mode::Landing => {
                let factor = if dwell < self.settings.min_landing_dwell_s {
                    self.settings.retilt_angle_factor
                } else {
                    1.0
                };
                if let Some(edge) = self.tilt_confirmed(input.tilt, factor) {
                    self.enter(Mode::Tilting { lifted_wheel: edge }, t);
                } else if dwell >= self.settings.max_landing_duration_s
                    || (dwell >= self.settings.min_landing_dwell_s
                        && input.base_speed_m_s < self.settings.landing_settle_speed_m_s)
                {
                    self.enter(Mode::Balanced, t);
                }
            }
            Mode::SafeStop => {
                let on_three_wheels = input
                    .tilt
                    .is_none_or(|o| o.angle_rad < self.settings.landing_angle_rad);
                if !on_three_wheels || !input.planning_ok {
                    self.entered_s = t;
                } else if dwell >= self.settings.safe_stop_release_s
                    && input.base_speed_m_s < self.settings.landing_settle_speed_m_s
                {
                    self.enter(Mode::Balanced, t);
                }
            }
        }
        self.mode
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(time_s: f64, tilt: Option<(usize, f64, f64)>, speed: f64) -> MachineInput {
        MachineInput {
            time_s,
            tilt: tilt.map(|(w, a, r)| TiltObservation {
                lifted_wheel: WheelId::ALL[w],
                angle_rad: a,
                rate_rad_s: r,
            }),
            base_speed_m_s: speed,
            fault_stop: false,
            planning_ok: true,
        }
    }

    #[test]
    fn a_growing_tilt_is_confirmed_after_the_configured_cycles() {
        let mut m = ModeMachine::new(SupervisorSettings::default());
        assert_eq!(
            m.update(&input(0.00, Some((2, 0.015, 0.1)), 0.0)),
            Mode::Balanced
        );
        assert_eq!(
            m.update(&input(0.01, Some((2, 0.016, 0.1)), 0.0)),
            Mode::Tilting {
                lifted_wheel: WheelId::Back
            }
        );
    }

    #[test]
    fn a_small_or_shrinking_tilt_is_not_a_tilt() {
        let mut m = ModeMachine::new(SupervisorSettings::default());
        for k in 0..100 {
            let t = k as f64 * 0.01;
            // alternating edges, below the threshold or not growing
            let obs = match k % 3 {
                0 => Some((0, 0.011, 0.5)),
                1 => Some((1, 0.02, -0.1)),
                _ => Some((2, 0.02, 0.1)),
            };
            assert_eq!(m.update(&input(t, obs, 0.0)), Mode::Balanced, "cycle {k}");
        }
        assert_eq!(m.transitions(), 0);
    }

    #[test]
    fn the_full_cycle_respects_the_dwell_times() {
        let s = SupervisorSettings::default();
        let mut m = ModeMachine::new(s.clone());
        m.update(&input(0.0, Some((0, 0.03, 0.2)), 0.0));
        assert_eq!(
            m.update(&input(0.01, Some((0, 0.03, 0.2)), 0.0)),
            Mode::Tilting {
                lifted_wheel: WheelId::FrontLeft
            }
        );
        // the tilt vanishes at once: Tilting is held for its dwell
        assert_eq!(
            m.update(&input(0.02, None, 0.3)),
            Mode::Tilting {
                lifted_wheel: WheelId::FrontLeft
            }
        );
        assert_eq!(
            m.update(&input(0.01 + s.min_tilting_dwell_s, None, 0.3)),
            Mode::Landing
        );
        let landed = m.entered_s();
        // moving: landing holds past its dwell until the base settles
        assert_eq!(
            m.update(&input(landed + s.min_landing_dwell_s + 0.1, None, 0.3)),
            Mode::Landing
        );
        assert_eq!(
            m.update(&input(landed + s.min_landing_dwell_s + 0.2, None, 0.01)),
            Mode::Balanced
        );
        assert_eq!(m.transitions(), 3);
    }

    #[test]
    fn landing_ends_at_its_maximum_duration() {
        let s = SupervisorSettings::default();
        let mut m = ModeMachine::new(s.clone());
        m.update(&input(0.0, Some((1, 0.05, 0.1)), 0.0));
        m.update(&input(0.01, Some((1, 0.05, 0.1)), 0.0));
        m.update(&input(0.2, None, 0.4));
        assert_eq!(m.mode(), Mode::Landing);
        assert_eq!(
            m.update(&input(0.2 + s.max_landing_duration_s - 0.01, None, 0.4)),
            Mode::Landing
        );
        assert_eq!(
            m.update(&input(0.2 + s.max_landing_duration_s, None, 0.4)),
            Mode::Balanced
        );
    }

    #[test]
    fn a_bounce_right_after_landing_needs_a_larger_tilt() {
        let s = SupervisorSettings::default();
        let mut m = ModeMachine::new(s.clone());
        m.update(&input(0.0, Some((2, 0.05, 0.1)), 0.0));
        m.update(&input(0.01, Some((2, 0.05, 0.1)), 0.0));
        m.update(&input(0.2, None, 0.2));
        assert_eq!(m.mode(), Mode::Landing);
        // just above the normal threshold, growing, but inside the hysteresis
        let a = s.tilt_enter_angle_rad * 1.2;
        for k in 0..5 {
            assert_eq!(
                m.update(&input(0.21 + 0.01 * k as f64, Some((2, a, 0.1)), 0.2)),
                Mode::Landing
            );
        }
        // a real re-tilt is taken
        let a = s.tilt_enter_angle_rad * s.retilt_angle_factor * 1.1;
        m.update(&input(0.27, Some((2, a, 0.1)), 0.2));
        assert_eq!(
            m.update(&input(0.28, Some((2, a, 0.1)), 0.2)),
            Mode::Tilting {
                lifted_wheel: WheelId::Back
            }
        );
    }

    #[test]
    fn faults_and_falls_stop_and_release_only_when_calm() {
        let s = SupervisorSettings::default();
        let mut m = ModeMachine::new(s.clone());
        let mut i = input(0.0, None, 0.0);
        i.fault_stop = true;
        assert_eq!(m.update(&i), Mode::SafeStop);
        i.fault_stop = false;
        i.time_s = 0.5;
        assert_eq!(m.update(&i), Mode::SafeStop);
        i.time_s = s.safe_stop_release_s + 0.01;
        assert_eq!(m.update(&i), Mode::Balanced);
        // a tilt beyond the fall angle
        let mut m = ModeMachine::new(s.clone());
        assert_eq!(
            m.update(&input(
                0.0,
                Some((0, s.safe_stop_tilt_rad + 0.01, 1.0)),
                0.0
            )),
            Mode::SafeStop
        );
    }

    #[test]
    fn a_constant_tilt_below_the_tip_over_angle_is_not_entered() {
        // a robot started on a 5 deg slope with a flat belief
        let mut m = ModeMachine::new(SupervisorSettings::default());
        for k in 0..100 {
            let rate = if k % 2 == 0 { 0.005 } else { -0.005 };
            m.update(&input(k as f64 * 0.01, Some((1, 0.087, rate)), 0.0));
        }
        assert_eq!(m.mode(), Mode::Balanced);
    }

    #[test]
    fn balanced_only_never_tilts() {
        let s = SupervisorSettings {
            strategy: RecoveryStrategy::BalancedOnly,
            ..SupervisorSettings::default()
        };
        let mut m = ModeMachine::new(s);
        for k in 0..50 {
            m.update(&input(k as f64 * 0.01, Some((0, 0.2, 1.0)), 0.0));
        }
        assert_eq!(m.mode(), Mode::Balanced);
    }
}
