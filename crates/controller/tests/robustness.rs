//! Garbage in, safe commands out: non-finite and absurd sensor values, a
//! rejected frame stream (the defined fallback: hold the last plan, then stop
//! within the limits), an unsolvable QP.

use omnimpc_controller::{Config, Controller, CycleFault};
use omnimpc_hw_interface::{RobotDriver, SensorFrame};
use omnimpc_sim::{PepperSim, SimSettings};

fn sim() -> PepperSim {
    PepperSim::from_urdf_str(omnimpc_model::PEPPER_URDF, "pepper", SimSettings::default())
        .expect("sim")
}

fn finite_within_limits(controller: &Controller, commands: &omnimpc_hw_interface::CommandFrame) {
    let limit = controller.config().mpc.limits.wheel_speed_rad_s;
    for w in commands.wheel_speed_targets_rad_s {
        assert!(w.is_finite() && w.abs() <= limit + 1e-9, "wheel {w}");
    }
    let (lower, upper) = controller.model().leg.limits_rad();
    for (k, q) in commands.leg_joint_targets_rad.iter().enumerate() {
        assert!(
            q.is_finite() && *q >= lower[k] - 1e-12 && *q <= upper[k] + 1e-12,
            "joint {k} = {q}"
        );
    }
}

/// Drive at `speed` for `cycles`, returning the controller and sim.
fn driving(speed: f64, cycles: u32) -> (Controller, PepperSim) {
    let mut sim = sim();
    let mut controller = Controller::new(Config::default()).expect("controller");
    controller
        .set_velocity_reference(speed, 0.0, 0.0)
        .expect("finite");
    for _ in 0..cycles {
        let frame = sim.read_sensors().expect("sensors");
        let commands = controller.step(&frame);
        sim.write_commands(&commands).expect("step");
    }
    (controller, sim)
}

#[test]
fn every_garbage_value_in_every_field_gives_finite_commands() {
    let garbage = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300];
    let (mut controller, mut sim) = driving(0.2, 100);
    for field in 0..12 {
        for value in garbage {
            let mut frame = sim.read_sensors().expect("sensors");
            let slot = match field {
                0..=2 => &mut frame.wheel_speeds_rad_s[field],
                3..=5 => &mut frame.leg_joint_positions_rad[field - 3],
                6..=8 => &mut frame.imu_accelerometer_m_s2[field - 6],
                _ => &mut frame.imu_gyroscope_rad_s[field - 9],
            };
            *slot = value;
            let commands = controller.step(&frame);
            finite_within_limits(&controller, &commands);
            assert!(
                controller.diagnostics().sensor_rejected,
                "field {field} = {value} not flagged"
            );
            sim.write_commands(&commands).expect("step");
        }
    }
    // And it is still driving on its feet.
    let truth = sim.ground_truth();
    assert!(!truth.fallen && truth.wheels_touching.iter().all(|&t| t));
    assert!(
        truth.base_twist_in_heading[0] > 0.1,
        "{:?}",
        truth.base_twist_in_heading
    );
}

#[test]
fn a_rejected_frame_stream_holds_then_stops_within_the_limits() {
    let (mut controller, mut sim) = driving(0.3, 300);
    let frozen: SensorFrame = sim.read_sensors().expect("sensors");
    let mut commands = controller.step(&frozen);
    sim.write_commands(&commands).expect("step");
    let config = controller.config().clone();
    let k_forward = controller.model().omniwheel.twist_to_wheels[0][0];
    let mut previous_vx = commands.wheel_speed_targets_rad_s[0] / k_forward;
    let mut states = Vec::new();
    for _ in 0..150 {
        // The same timestamp again: the observer rejects every frame.
        let mut frame = sim.read_sensors().expect("sensors");
        frame.timestamp_ns = frozen.timestamp_ns;
        commands = controller.step(&frame);
        finite_within_limits(&controller, &commands);
        let d = controller.diagnostics();
        assert_eq!(d.fault, CycleFault::ObserverRejected);
        states.push(d.fallback.map(|f| f.name()));
        let vx = d.commanded_twist[0];
        // Never faster than the stop's deceleration (plus the held plan's own change).
        assert!(
            previous_vx - vx <= config.safety.stop_deceleration_m_s2 * 0.01 + 0.01,
            "{previous_vx} -> {vx}"
        );
        previous_vx = vx;
        sim.write_commands(&commands).expect("step");
    }
    let hold = config.safety.hold_cycles as usize;
    assert!(
        states[..hold].iter().all(|s| *s == Some("holding")),
        "{:?}",
        &states[..hold + 1]
    );
    assert!(states[hold..].iter().all(|s| *s == Some("stopping")));
    // 0.3 m/s at 0.5 m/s^2: stopped well within the 1.4 s that followed.
    assert_eq!(controller.diagnostics().commanded_twist[0], 0.0);
    let truth = sim.ground_truth();
    assert!(
        truth.base_twist_in_heading[0].abs() < 0.02,
        "{:?}",
        truth.base_twist_in_heading
    );
    assert!(!truth.fallen && truth.wheels_touching.iter().all(|&t| t));
}

#[test]
fn an_unsolvable_qp_falls_back_and_never_emits_nan() {
    // One active-set iteration and no clarabel fallback: most solves fail.
    let mut config = Config::default();
    config.solver.active_set.max_iterations = 1;
    config.solver.clarabel_fallback = false;
    let mut controller = Controller::new(config).expect("controller");
    controller
        .set_velocity_reference(0.4, 0.0, 0.0)
        .expect("finite");
    let mut sim = sim();
    let mut failures = 0;
    for _ in 0..200 {
        let frame = sim.read_sensors().expect("sensors");
        let commands = controller.step(&frame);
        finite_within_limits(&controller, &commands);
        if controller.diagnostics().fault == CycleFault::SolverFailed {
            failures += 1;
        }
        sim.write_commands(&commands).expect("step");
    }
    assert!(failures > 0, "the crippled solver never failed");
    let truth = sim.ground_truth();
    assert!(!truth.fallen && truth.wheels_touching.iter().all(|&t| t));
}

#[test]
fn non_finite_references_are_refused() {
    let mut controller = Controller::new(Config::default()).expect("controller");
    assert!(
        controller
            .set_velocity_reference(f64::NAN, 0.0, 0.0)
            .is_err()
    );
    assert!(controller.set_position_target(0.0, f64::INFINITY).is_err());
    assert_eq!(controller.reference().velocity_m_s, [0.0, 0.0]);
}
