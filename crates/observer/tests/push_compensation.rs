//! What a push does to the sensors the controller did not command: the base
//! accelerates without a planned jerk (the wheels see it, the model does not),
//! and a wheel lifted off the ground spins at its motor's command. Readings are
//! generated from closed-form motions of the rigid base (`common`), never from
//! the observer's own code.

mod common;

use common::{BasePose, PERIOD_S, base_pose, deg, frame, imu_reading, pepper, wheel_speeds};
use omnimpc_model::BaseTwist;
use omnimpc_observer::{
    AccelerometerCompensation, AppliedCommand, EstimatedState, Observer, ObserverReset,
    ObserverSettings,
};

/// Flat ground, level base; from `start_s` the base accelerates sideways at
/// `accel_m_s2` for `duration_s` (a push the controller did not plan: the
/// applied jerk stays zero), then coasts. Returns the largest inclination the
/// observer reported during the run, rad.
fn unplanned_acceleration(
    compensation: AccelerometerCompensation,
    innovation_gate_rad: f64,
) -> f64 {
    let model = pepper();
    let (start_s, duration_s, accel_m_s2) = (0.5, 0.3, 0.8);
    // Position and velocity of the base along y (closed form of the motion).
    let motion = move |t: f64| -> (f64, f64) {
        let tau = (t - start_s).clamp(0.0, duration_s);
        let after = (t - start_s - duration_s).max(0.0);
        let v_end = accel_m_s2 * duration_s;
        (
            0.5 * accel_m_s2 * tau * tau + v_end * after,
            accel_m_s2 * tau,
        )
    };
    let pose = move |t: f64| -> BasePose {
        base_pose(
            (0.0, 0.0),
            [0.0, motion(t).0],
            0.0,
            [0.0; 2],
            [1.0, 0.0],
            0.0,
        )
    };
    let settings = ObserverSettings {
        accelerometer_compensation: compensation,
        accelerometer_innovation_gate_rad: innovation_gate_rad,
        ..ObserverSettings::default()
    };
    let mut observer = Observer::new(&model, settings).unwrap();
    observer.reset(&ObserverReset {
        slope: Some((0.0, 0.0)),
        ..ObserverReset::default()
    });
    let mut largest: f64 = 0.0;
    for k in 0..=150u64 {
        let t = k as f64 * PERIOD_S;
        // The acceleration is piecewise constant with its steps on sample
        // times: read the IMU inside the interval that ends at t, where the
        // closed form's second difference is exact.
        let (accel, gyro) = imu_reading(&pose, t - 0.5 * PERIOD_S, model.gravity_m_s2);
        let twist = BaseTwist {
            vx_m_s: 0.0,
            vy_m_s: motion(t).1,
            wz_rad_s: 0.0,
        };
        let applied = AppliedCommand {
            base_jerk_m_s3: [0.0; 2],
            upper_body_jerk_m_s3: [0.0; 2],
            base_twist: twist,
        };
        let f = frame(k, wheel_speeds(&model, twist), [0.0; 3], accel, gyro);
        let s = observer.update(&f, &applied).unwrap();
        let lean = s.diagnostics.inclination_lean_rad;
        largest = largest.max(lean[0].hypot(lean[1]));
    }
    largest
}

#[test]
fn an_unplanned_base_acceleration_seen_by_the_wheels_is_not_taken_for_an_inclination() {
    // 0.8 m/s² sideways for 0.3 s: uncompensated, the accelerometer would say
    // atan(0.8 / 9.81) = 4.7° of lean; the base stays level throughout.
    let gate = ObserverSettings::default().accelerometer_innovation_gate_rad;
    let with_odometry = unplanned_acceleration(AccelerometerCompensation::Odometry, gate);
    let with_model = unplanned_acceleration(AccelerometerCompensation::Model, 0.0);
    let with_model_gated = unplanned_acceleration(AccelerometerCompensation::Model, gate);
    println!(
        "largest false inclination: odometry {:.3}°, model {:.3}° (innovation gate off), \
         model {:.3}° (gate on)",
        with_odometry.to_degrees(),
        with_model.to_degrees(),
        with_model_gated.to_degrees()
    );
    // The odometry's finite difference is the mean acceleration over each
    // interval: exact here, the acceleration's steps fall on sample times.
    assert!(
        with_odometry < deg(0.1),
        "odometry compensation: {}°",
        with_odometry.to_degrees()
    );
    // The model's estimate lags (it corrects only the velocity): without the
    // innovation gate the push leaks into the inclination, as the setting's
    // documentation says.
    assert!(
        with_model > deg(0.5),
        "model compensation: {}°",
        with_model.to_degrees()
    );
    // With the gate the reading that disagrees with the (unrotated) gyro by
    // more than the gate is not taken: what leaks is what the model's lag
    // leaves below the gate, a fraction of the ungated leak.
    assert!(
        with_model_gated < 0.5 * with_model,
        "model compensation, innovation gate on: {}° against {}° without",
        with_model_gated.to_degrees(),
        with_model.to_degrees()
    );
}

#[test]
fn a_lifted_wheel_spinning_at_its_command_does_not_corrupt_the_odometry() {
    // Tilted 2° onto the front edge (WheelB, index 2, lifted) and rolling along
    // that edge at 0.3 m/s while turning at 0.2 rad/s about the vertical; the
    // lifted wheel reads 8 rad/s (its motor's command), the two others roll.
    let model = pepper();
    let lifted = 2;
    let edge = *model.support_triangle().edge_lifting(lifted).unwrap();
    let b0 = model.base_mass_position_m();
    let point = [edge.start_m[0] + b0[0], edge.start_m[1] + b0[1]];
    let psi = deg(2.0);
    let twist = BaseTwist {
        vx_m_s: 0.0,
        vy_m_s: 0.3,
        wz_rad_s: 0.2,
    };
    // The pose is tilted but still: the IMU's gyro reads the turn alone (the
    // tilt is constant), the wheels on the ground read the twist.
    let pose = move |_t: f64| base_pose((0.0, 0.0), [0.0; 2], 0.0, point, edge.normal, psi);
    // A tilt held still for a second is physically implausible, and the fast
    // slope filter would (by design) start taking it for slope after 0.5 s of
    // quiet gyro: it is switched off, this test is about the odometry.
    let settings = ObserverSettings {
        slope_quiet_rate_rad_s: 0.0,
        ..ObserverSettings::default()
    };
    let mut observer = Observer::new(&model, settings).unwrap();
    observer.reset(&ObserverReset {
        slope: Some((0.0, 0.0)),
        ..ObserverReset::default()
    });
    let mut last: Option<EstimatedState> = None;
    for k in 0..=100u64 {
        let t = k as f64 * PERIOD_S;
        let (accel, _) = imu_reading(&pose, t, model.gravity_m_s2);
        // Body rate of a turn about the world vertical, seen in the tilted base.
        let r = pose(t).rotation;
        let gyro = [0, 1, 2].map(|i| r[2][i] * twist.wz_rad_s);
        let mut wheels = wheel_speeds(&model, twist);
        wheels[lifted] = 8.0;
        let applied = AppliedCommand {
            base_twist: twist,
            ..AppliedCommand::default()
        };
        last = Some(
            observer
                .update(&frame(k, wheels, [0.0; 3], accel, gyro), &applied)
                .unwrap(),
        );
    }
    let s = last.unwrap();
    let tilt = s.tilt.expect("the 2° tilt is reported");
    assert_eq!(tilt.lifted_wheel, lifted);
    let t = s.base_twist;
    println!("odometry twist with the lifted wheel ignored: {t:?}");
    // The gyro's vertical component is wz cos(2°): 0.06 % off the true rate.
    assert!((t.wz_rad_s - twist.wz_rad_s).abs() < 2e-4, "{t:?}");
    assert!((t.vx_m_s - twist.vx_m_s).abs() < 1e-3, "{t:?}");
    assert!((t.vy_m_s - twist.vy_m_s).abs() < 1e-3, "{t:?}");
    // Reading the spinning wheel instead would give this twist: far off.
    let mut wheels = wheel_speeds(&model, twist);
    wheels[lifted] = 8.0;
    let naive = model.omniwheel.twist(&wheels);
    assert!((naive.wz_rad_s - twist.wz_rad_s).abs() > 0.5, "{naive:?}");
}
