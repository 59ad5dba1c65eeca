//! The controller runs with one, two and three point masses (issue 22, "n
//! masses in the closed loop") on the simulator: every cycle plans with
//! the model's mass count, the one-mass controller holds the leg at the
//! reference posture, and the three-mass one moves the leg to lean.

use omnimpc_controller::{Config, Controller, Course};
use omnimpc_hw_interface::RobotDriver;
use omnimpc_model::{MassModel, RobotSettings};
use omnimpc_sim::{PepperSim, SimSettings};

/// Cycles run: the standard course's start (to 0.5 m/s) and its first turn.
const CYCLES: u32 = 500;

/// Run [`CYCLES`] of the standard course; the leg targets of every cycle.
fn run(robot: RobotSettings, masses: usize) -> Vec<[f64; 3]> {
    let mut sim =
        PepperSim::from_urdf_str(omnimpc_model::PEPPER_URDF, "pepper", SimSettings::default())
            .expect("sim");
    let config = Config {
        robot,
        ..Config::default()
    };
    let mut controller = Controller::new(config).expect("controller");
    assert_eq!(controller.model().reduced.len(), masses);
    let course = Course::standard();
    let mut legs = Vec::new();
    for k in 0..CYCLES {
        let r = course.reference_at(f64::from(k) * 0.01);
        controller.set_velocity_reference(r[0], r[1], r[2]).unwrap();
        let frame = sim.read_sensors().expect("sensors");
        let commands = controller.step(&frame);
        let plan = controller.last_plan().expect("a fresh plan every cycle");
        assert!(plan.samples.iter().all(|s| s.masses.len() == masses));
        assert_eq!(plan.first_jerks_m_s3.len(), masses);
        assert!(
            commands
                .wheel_speed_targets_rad_s
                .iter()
                .chain(&commands.leg_joint_targets_rad)
                .all(|v| v.is_finite())
        );
        legs.push(commands.leg_joint_targets_rad);
        sim.write_commands(&commands).expect("step");
    }
    let speed = controller.estimate().base.velocity_m_s;
    assert!(
        speed[0].hypot(speed[1]) > 0.25,
        "{masses} masses: speed {speed:?}"
    );
    legs
}

/// Largest change of any leg target over the run, rad.
fn leg_travel(legs: &[[f64; 3]]) -> f64 {
    let first = legs[0];
    legs.iter()
        .flat_map(|l| (0..3).map(move |k| (l[k] - first[k]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn one_mass_drives_with_the_leg_held_at_the_reference_posture() {
    let legs = run(
        RobotSettings {
            mass_model: MassModel::One,
            ..RobotSettings::default()
        },
        1,
    );
    // The IK target is the same every cycle (the reference posture's
    // offset, turned with the base): its solution is the zero posture.
    for l in &legs {
        assert!(l.iter().all(|q| q.abs() < 1e-6), "leg targets {l:?}");
    }
}

#[test]
fn two_and_three_masses_lean_the_upper_body() {
    // The two-mass controller leans its upper body to move the CoP (the
    // standard course's start); the three-mass one plans the same lean on
    // its upper masses and the IK realises their weighted mean.
    let two = leg_travel(&run(RobotSettings::default(), 2));
    let three = leg_travel(&run(RobotSettings::pepper_three_masses(), 3));
    // Measured 5.3e-3 and 5.0e-3 rad (the one-mass leg: below 1e-6); the
    // bound is half of that.
    assert!(two > 2.5e-3, "two masses: the leg moved {two} rad");
    assert!(three > 2.5e-3, "three masses: the leg moved {three} rad");
}
