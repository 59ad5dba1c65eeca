//! `Controller::set_trajectory`: validated, kept until replaced, cleared by
//! a constant reference, and it changes the plan.

use omnimpc_controller::{Config, Controller, ControllerError};
use omnimpc_hw_interface::SensorFrame;
use omnimpc_qp_formulation::Reference;

fn forward(vx: f64) -> Reference {
    Reference {
        velocity_m_s: [vx, 0.0],
        ..Reference::default()
    }
}

#[test]
fn bad_trajectories_are_refused_and_the_reference_is_kept() {
    let mut c = Controller::new(Config::default()).unwrap();
    let steps = c.config().mpc.horizon.steps;
    c.set_trajectory(&[forward(0.1), forward(0.2)]).unwrap();
    let mut nan = vec![forward(0.3); 4];
    nan[2].yaw_rate_rad_s = f64::NAN;
    for (bad, key) in [
        (vec![], "trajectory length"),
        (vec![forward(0.1); steps + 1], "trajectory length"),
        (nan, "trajectory sample 2 wz_rad_s"),
    ] {
        match c.set_trajectory(&bad) {
            Err(ControllerError::Config { key: k, .. }) => assert_eq!(k, key),
            other => panic!("{key}: {other:?}"),
        }
        assert_eq!(c.trajectory(), &[forward(0.1), forward(0.2)]);
    }
    assert_eq!(c.reference(), &forward(0.1));
    c.set_velocity_reference(0.2, 0.0, 0.0).unwrap();
    assert!(c.trajectory().is_empty());
}

/// After 1 s towards 0.3 m/s (no plant: the frames stay at rest), a
/// one-sample trajectory gives the constant reference's commands exactly,
/// and a trajectory that stops 0.5 s ahead changes them.
#[test]
fn the_trajectory_reaches_the_plan() {
    let frame = SensorFrame {
        timestamp_ns: 10_000_000,
        imu_accelerometer_m_s2: [0.0, 0.0, 9.81],
        ..SensorFrame::default()
    };
    let run = |set: &dyn Fn(&mut Controller)| {
        let mut c = Controller::new(Config::default()).unwrap();
        let mut out = Vec::new();
        for k in 0..150u64 {
            if k < 100 {
                c.set_velocity_reference(0.3, 0.0, 0.0).unwrap();
            } else {
                set(&mut c);
            }
            let f = SensorFrame {
                timestamp_ns: frame.timestamp_ns + k * 10_000_000,
                ..frame
            };
            out.push(c.step(&f));
        }
        out
    };
    let constant = run(&|c| c.set_velocity_reference(0.3, 0.0, 0.0).unwrap());
    let one = run(&|c| c.set_trajectory(&[forward(0.3)]).unwrap());
    assert_eq!(constant, one);
    let mut stop = vec![forward(0.3); 16];
    stop[4..].iter_mut().for_each(|r| *r = forward(0.0));
    let previewed = run(&|c| c.set_trajectory(&stop).unwrap());
    // it reaches the plan (how much it helps: the testbench's preview
    // experiment, on the simulator)
    assert_ne!(previewed, constant);
}
