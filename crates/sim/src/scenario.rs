//! Open-loop scenarios run by `cargo xtask sim` (no controller: fixed commands).

use omnimpc_hw_interface::{CommandFrame, RobotDriver, WHEEL_NAMES};
use serde::Serialize;

use crate::{PepperSim, Push, SimError, SimSettings};

/// Wheel speeds (rad/s) for the base twist `(vx, vy, wz)` (m/s, m/s, rad/s)
/// through docs/math.md §11's map for Pepper (rows FL, FR, B).
pub fn pepper_wheel_speeds_rad_s(vx_m_s: f64, vy_m_s: f64, wz_rad_s: f64) -> [f64; 3] {
    const K: [[f64; 3]; 3] = [
        [12.5667, -6.7940, -2.5593],
        [-12.5667, -6.7940, -2.5593],
        [0.0, 14.2857, -2.4286],
    ];
    K.map(|row| row[0] * vx_m_s + row[1] * vy_m_s + row[2] * wz_rad_s)
}

/// One open-loop scenario.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scenario {
    /// Zero wheel speeds and legs at zero on flat ground, 5 s.
    Stand,
    /// The same on a 5° slope (ground rising ahead), 5 s.
    StandSlope5,
    /// Standing 0.5 s, then a step to the wheel speeds of 0.5 m/s forward, until 4 s.
    Drive,
    /// Standing; at 1 s a 60 N forward push for 0.15 s at 0.9 m height; 4 s.
    Push,
}

impl Scenario {
    /// Every scenario, in the order `all` runs them.
    pub const ALL: [Scenario; 4] = [
        Scenario::Stand,
        Scenario::StandSlope5,
        Scenario::Drive,
        Scenario::Push,
    ];

    /// The scenario's command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Stand => "stand",
            Scenario::StandSlope5 => "stand-slope5",
            Scenario::Drive => "drive",
            Scenario::Push => "push",
        }
    }

    /// Look a scenario up by its command-line name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    /// Simulated duration, s.
    pub fn duration_s(self) -> f64 {
        match self {
            Scenario::Stand | Scenario::StandSlope5 => 5.0,
            Scenario::Drive | Scenario::Push => 4.0,
        }
    }

    /// The plant settings of the scenario (defaults plus its slope or push).
    pub fn settings(self) -> SimSettings {
        match self {
            Scenario::Stand | Scenario::Drive => SimSettings::default(),
            Scenario::StandSlope5 => SimSettings {
                slope_pitch_deg: 5.0,
                ..SimSettings::default()
            },
            // `Push::default()`: 60 N for 0.15 s at 0.9 m, forward, from 1 s.
            Scenario::Push => SimSettings {
                pushes: vec![Push::default()],
                ..SimSettings::default()
            },
        }
    }

    /// The open-loop command at simulated time `time_s`.
    pub fn command(self, time_s: f64, timestamp_ns: u64) -> CommandFrame {
        let wheels = match self {
            Scenario::Drive if time_s >= 0.5 => pepper_wheel_speeds_rad_s(0.5, 0.0, 0.0),
            _ => [0.0; 3],
        };
        CommandFrame {
            timestamp_ns,
            wheel_speed_targets_rad_s: wheels,
            leg_joint_targets_rad: [0.0; 3],
        }
    }
}

/// What a scenario run did (the `--json` line of `cargo xtask sim`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScenarioSummary {
    /// Scenario name.
    pub scenario: String,
    /// Largest base inclination from the ground normal, degrees.
    pub max_tilt_deg: f64,
    /// Wheels that lost contact at some control instant (after the first 0.1 s).
    pub wheels_lifted: Vec<String>,
    /// Horizontal distance between the base's start and end positions, m.
    pub displacement_m: f64,
    /// Whether the robot fell (latched).
    pub fallen: bool,
    /// Simulated duration, s.
    pub simulated_s: f64,
    /// Control cycles run.
    pub cycles: u64,
}

/// Run a scenario on a fresh plant built from the URDF at `urdf_path`.
pub fn run(scenario: Scenario, urdf_path: &std::path::Path) -> Result<ScenarioSummary, SimError> {
    let mut sim = PepperSim::from_urdf_file(urdf_path, scenario.settings())?;
    run_driver(scenario, &mut sim, |sim| sim)
}

/// Run a scenario through any driver that wraps a [`PepperSim`] built with
/// [`Scenario::settings`] (e.g. an MCAP recorder around it); `sim_of` gives
/// access to the plant for its ground truth.
pub fn run_driver<D: RobotDriver>(
    scenario: Scenario,
    driver: &mut D,
    sim_of: impl Fn(&D) -> &PepperSim,
) -> Result<ScenarioSummary, SimError> {
    let driver_error = |e: omnimpc_hw_interface::HwError| SimError::Driver(e.to_string());
    let start = sim_of(driver).ground_truth().base_position_m;
    let cycles = (scenario.duration_s() * 1e9 / driver.cycle_period_ns() as f64).round() as u64;
    let mut max_tilt_rad: f64 = 0.0;
    let mut lifted = [false; 3];
    for _ in 0..cycles {
        let sensors = driver.read_sensors().map_err(driver_error)?;
        let time_s = sim_of(driver).time_s();
        let command = scenario.command(time_s, sensors.timestamp_ns);
        driver.write_commands(&command).map_err(driver_error)?;
        let truth = sim_of(driver).ground_truth();
        max_tilt_rad = max_tilt_rad.max(truth.tilt_rad);
        if truth.time_s > 0.1 {
            for (l, touching) in lifted.iter_mut().zip(truth.wheels_touching) {
                *l |= !touching;
            }
        }
    }
    let truth = sim_of(driver).ground_truth();
    let dx = truth.base_position_m[0] - start[0];
    let dy = truth.base_position_m[1] - start[1];
    Ok(ScenarioSummary {
        scenario: scenario.name().to_owned(),
        max_tilt_deg: max_tilt_rad.to_degrees(),
        wheels_lifted: WHEEL_NAMES
            .iter()
            .zip(lifted)
            .filter(|(_, l)| *l)
            .map(|(n, _)| (*n).to_owned())
            .collect(),
        displacement_m: dx.hypot(dy),
        fallen: truth.fallen,
        simulated_s: truth.time_s,
        cycles,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for s in Scenario::ALL {
            assert_eq!(Scenario::from_name(s.name()), Some(s));
        }
        assert_eq!(Scenario::from_name("nope"), None);
    }

    #[test]
    fn forward_half_metre_per_second_is_plus_minus_two_pi() {
        let w = pepper_wheel_speeds_rad_s(0.5, 0.0, 0.0);
        assert!((w[0] - 6.28335).abs() < 1e-9 && (w[1] + 6.28335).abs() < 1e-9 && w[2] == 0.0);
    }
}
