//! Tilt detection on the simulated Pepper: sensor noise is not a tilt, and a
//! slow push is the documented failure mode (docs/supervisor.md).

use omnimpc_sim::{Push, SensorNoise};
use omnimpc_supervisor::RecoveryStrategy;
use omnimpc_testbench::push::{PushRun, run_push_observed};

#[test]
fn a_bump_in_sensor_noise_does_not_trigger_tilting() {
    // Twice the noise of the closed-loop tests, standing, no push (a
    // push of 0 N keeps the runner's timing).
    let mut run = PushRun::new(0.0, 0.2, 0.0, 0.0, Some(RecoveryStrategy::Unified));
    run.sim.noise = SensorNoise {
        wheel_speed_rad_s: 0.1,
        leg_joint_rad: 0.004,
        accelerometer_m_s2: 0.1,
        gyroscope_rad_s: 0.01,
        seed: 11,
    };
    run.after_s = 2.8;
    let mut largest_estimate: f64 = 0.0;
    let s = run_push_observed(&run, |c, _| {
        if let Some(c) = c {
            largest_estimate = largest_estimate.max(c.diagnostics().tilt_angle_rad);
        }
    })
    .unwrap();
    println!(
        "noise: modes {:?}, largest tilt estimate {:.3} deg, true max tilt {:.3} deg",
        s.modes,
        largest_estimate.to_degrees(),
        s.max_tilt_deg
    );
    assert!(s.max_tilt_deg < 0.2, "the robot really tilted: {s:?}");
    assert_eq!(s.modes, vec!["balanced".to_string()], "{s:?}");
}

#[test]
fn a_slow_push_is_recovered_and_not_taken_for_a_slope() {
    // 24 N ramped over 4 s at 0.9 m: about the static tip force (25 N), so
    // the back wheel lifts slowly. The observer's slope filter can absorb a
    // slow tilt as slope (docs/observer.md, "The failure mode"): the tilt
    // estimate then lags the true one and the recovery starts late. The
    // ground is flat, so the physics says: slope 0, tilt estimate close to
    // the true tilt, and (the push staying below the recovery limit) the
    // robot back on three wheels.
    let mut run = PushRun::new(24.0, 5.0, 0.0, 0.0, Some(RecoveryStrategy::Unified));
    run.push = Push {
        force_n: 24.0,
        duration_s: 5.0,
        height_m: 0.9,
        direction_deg: 0.0,
        start_s: 1.0,
        ramp_s: 4.0,
    };
    run.after_s = 2.0;
    let mut largest_slope: f64 = 0.0;
    let mut worst_lag: f64 = 0.0;
    let s = run_push_observed(&run, |c, truth| {
        if let Some(c) = c {
            let d = c.diagnostics();
            largest_slope = largest_slope.max(d.slope_rad);
            if !truth.wheels_touching.iter().all(|&w| w) {
                worst_lag = worst_lag.max(truth.tilt_rad - d.tilt_angle_rad);
            }
        }
    })
    .unwrap();
    println!(
        "slow push: modes {:?}, true max tilt {:.2} deg, largest slope estimate {:.2} deg on flat ground, tilt estimate lagging by up to {:.2} deg, fallen {}",
        s.modes,
        s.max_tilt_deg,
        largest_slope.to_degrees(),
        worst_lag.to_degrees(),
        s.fallen
    );
    assert!(!s.fallen, "the slow push was not recovered: {s:?}");
    assert!(
        largest_slope.to_degrees() < 0.5,
        "the slow tilt was taken for a {:.2} deg slope on flat ground",
        largest_slope.to_degrees()
    );
    assert!(
        worst_lag.to_degrees() < 1.0,
        "the tilt estimate lagged the true tilt by {:.2} deg",
        worst_lag.to_degrees()
    );
}
