//! Bad inputs: NaN, infinite and out-of-range sensor values, timestamps going
//! backwards or jumping, non-finite commands.

mod common;

use common::{PERIOD_NS, PERIOD_S, frame, pepper, wheel_speeds};
use omnimpc_hw_interface::SensorFrame;
use omnimpc_model::BaseTwist;
use omnimpc_observer::{
    AppliedCommand, EstimatedState, Observer, ObserverError, ObserverReset, ObserverSettings,
};
use proptest::prelude::*;

fn all_finite(s: &EstimatedState) -> bool {
    let d = &s.diagnostics;
    let mut v = vec![
        s.yaw_rad,
        s.yaw_rate_rad_s,
        s.base_twist.vx_m_s,
        s.base_twist.vy_m_s,
        s.base_twist.wz_rad_s,
        s.upper_body_height_m,
        s.slope.inclination_rad,
        s.slope.downhill_heading_rad,
        d.frame_interval_s,
        d.slope_drift_rad_s,
        d.odometry_twist.vx_m_s,
        d.odometry_twist.vy_m_s,
        d.odometry_twist.wz_rad_s,
    ];
    for m in [&s.base, &s.upper_body] {
        v.extend(m.position_m);
        v.extend(m.velocity_m_s);
        v.extend(m.acceleration_m_s2);
    }
    v.extend(s.ground_origin_m);
    v.extend(s.body_offset_m);
    v.extend(s.body_offset_base_m);
    v.extend(s.slope.gravity_m_s2);
    v.extend(s.slope.gravity_base_m_s2);
    v.extend(d.inclination_lean_rad);
    v.extend(d.tilt_lean_rad);
    v.extend(d.compensated_specific_force_m_s2);
    v.extend(d.measured_body_offset_m);
    v.extend(d.held_body_offset_m);
    v.extend(d.body_offset_deviation_m);
    if let Some(t) = s.tilt {
        v.extend([
            t.angle_rad,
            t.rate_rad_s,
            t.edge_normal[0],
            t.edge_normal[1],
        ]);
    }
    v.iter().all(|x| x.is_finite())
}

/// Constant forward motion at 0.2 m/s with a fixed posture: the clean frame at `k`.
fn clean_frame(k: u64) -> SensorFrame {
    let model = pepper();
    frame(
        k,
        wheel_speeds(&model, TWIST),
        [0.05, -0.1, 0.02],
        [0.0, 0.0, 9.81],
        [0.0; 3],
    )
}

const TWIST: BaseTwist = BaseTwist {
    vx_m_s: 0.2,
    vy_m_s: 0.0,
    wz_rad_s: 0.0,
};

fn applied() -> AppliedCommand {
    AppliedCommand {
        base_twist: TWIST,
        ..AppliedCommand::default()
    }
}

/// Run 100 frames, spoiling frames 40..43 with `spoil`; returns every estimate.
fn run_spoiled(spoil: impl Fn(&mut SensorFrame)) -> Vec<EstimatedState> {
    let model = pepper();
    let mut observer = Observer::new(&model, ObserverSettings::default()).unwrap();
    (0..100u64)
        .map(|k| {
            let mut f = clean_frame(k);
            if (40..43).contains(&k) {
                spoil(&mut f);
            }
            observer.update(&f, &applied()).unwrap()
        })
        .collect()
}

#[test]
fn each_bad_sensor_value_is_held_and_flagged_without_poisoning() {
    let clean = run_spoiled(|_| {});
    type Spoil = fn(&mut SensorFrame);
    type Flagged = fn(&EstimatedState) -> bool;
    let cases: [(&str, Spoil, Flagged); 8] = [
        (
            "wheel NaN",
            |f| f.wheel_speeds_rad_s[1] = f64::NAN,
            |s| s.flags.wheel_speeds_rejected,
        ),
        (
            "wheel too fast",
            |f| f.wheel_speeds_rad_s[2] = 1e3,
            |s| s.flags.wheel_speeds_rejected,
        ),
        (
            "knee NaN",
            |f| f.leg_joint_positions_rad[0] = f64::NAN,
            |s| s.flags.leg_joints_rejected,
        ),
        (
            "hip roll beyond its limit",
            |f| f.leg_joint_positions_rad[2] = 2.0,
            |s| s.flags.leg_joints_rejected,
        ),
        (
            "accelerometer inf",
            |f| f.imu_accelerometer_m_s2[2] = f64::INFINITY,
            |s| s.flags.accelerometer_rejected,
        ),
        (
            "accelerometer huge",
            |f| f.imu_accelerometer_m_s2[0] = -1e6,
            |s| s.flags.accelerometer_rejected,
        ),
        (
            "gyroscope NaN",
            |f| f.imu_gyroscope_rad_s[1] = f64::NAN,
            |s| s.flags.gyroscope_rejected,
        ),
        (
            "gyroscope huge",
            |f| f.imu_gyroscope_rad_s[0] = 1e4,
            |s| s.flags.gyroscope_rejected,
        ),
    ];
    for (name, spoil, flagged) in cases {
        let run = run_spoiled(spoil);
        for (k, (s, c)) in run.iter().zip(&clean).enumerate() {
            assert!(all_finite(s), "{name}: frame {k} not finite: {s:?}");
            assert_eq!(flagged(s), (40..43).contains(&k), "{name}: frame {k} flag");
            // The held prediction is the truth here (constant motion, exact
            // command), so the estimate matches the clean run.
            for i in 0..2 {
                assert!(
                    (s.base.position_m[i] - c.base.position_m[i]).abs() < 1e-9,
                    "{name}: frame {k}"
                );
                assert!(
                    (s.upper_body.position_m[i] - c.upper_body.position_m[i]).abs() < 1e-9,
                    "{name}: frame {k}"
                );
            }
            assert!(
                (s.slope.inclination_rad - c.slope.inclination_rad).abs() < 1e-9,
                "{name}: frame {k}"
            );
            assert_eq!(s.tilt.is_some(), c.tilt.is_some(), "{name}: frame {k}");
        }
    }
}

#[test]
fn rejected_wheels_advance_the_odometry_with_the_command() {
    let clean = run_spoiled(|_| {});
    let run = run_spoiled(|f| f.wheel_speeds_rad_s = [f64::NAN; 3]);
    let s = &run[42];
    assert!(s.flags.wheel_speeds_rejected);
    assert_eq!(s.base_twist, TWIST);
    assert!((s.ground_origin_m[0] - clean[42].ground_origin_m[0]).abs() < 1e-12);
    // 42 periods at 0.2 m/s.
    assert!((s.ground_origin_m[0] - 0.2 * 42.0 * PERIOD_S).abs() < 1e-9);
}

#[test]
fn a_timestamp_that_does_not_advance_is_an_error_and_changes_nothing() {
    let model = pepper();
    let mut a = Observer::new(&model, ObserverSettings::default()).unwrap();
    let mut b = Observer::new(&model, ObserverSettings::default()).unwrap();
    for k in 0..10 {
        a.update(&clean_frame(k), &applied()).unwrap();
        b.update(&clean_frame(k), &applied()).unwrap();
    }
    // Same timestamp again, then an older one.
    for stale in [9 * PERIOD_NS, 3 * PERIOD_NS] {
        let mut f = clean_frame(11);
        f.timestamp_ns = stale;
        assert_eq!(
            a.update(&f, &applied()),
            Err(ObserverError::NonIncreasingTimestamp {
                previous_ns: 9 * PERIOD_NS,
                current_ns: stale
            })
        );
    }
    let ea = a.update(&clean_frame(10), &applied()).unwrap();
    let eb = b.update(&clean_frame(10), &applied()).unwrap();
    assert_eq!(ea, eb);
}

#[test]
fn a_frame_too_soon_after_the_previous_is_rejected() {
    let model = pepper();
    let mut observer = Observer::new(&model, ObserverSettings::default()).unwrap();
    let mut reference = Observer::new(&model, ObserverSettings::default()).unwrap();
    for k in 0..5 {
        observer.update(&clean_frame(k), &applied()).unwrap();
        reference.update(&clean_frame(k), &applied()).unwrap();
    }
    let mut f = clean_frame(5);
    f.timestamp_ns = 4 * PERIOD_NS + 1_000; // 1 us later
    f.wheel_speeds_rad_s[0] += 5.0; // a noisy reading that 1/dt^2 would blow up
    assert_eq!(
        observer.update(&f, &applied()),
        Err(ObserverError::FrameIntervalTooShort {
            interval_ns: 1_000,
            minimum_ns: 1_000_000
        })
    );
    assert_eq!(
        observer.update(&clean_frame(5), &applied()),
        reference.update(&clean_frame(5), &applied())
    );
}

#[test]
fn a_non_finite_command_is_an_error_naming_the_field() {
    let model = pepper();
    let mut observer = Observer::new(&model, ObserverSettings::default()).unwrap();
    observer.update(&clean_frame(0), &applied()).unwrap();
    let mut bad = applied();
    bad.upper_body_jerk_m_s3[1] = f64::NAN;
    match observer.update(&clean_frame(1), &bad) {
        Err(ObserverError::NonFiniteCommand { field, index, .. }) => {
            assert_eq!((field, index), ("upper_body_jerk_m_s3", 1));
        }
        other => panic!("{other:?}"),
    }
    let mut bad = applied();
    bad.base_twist.wz_rad_s = f64::NEG_INFINITY;
    let err = observer.update(&clean_frame(1), &bad).unwrap_err();
    assert!(err.to_string().contains("base_twist[2]"), "{err}");
    // The rejected frames left no trace: frame 1 is still accepted.
    assert!(observer.update(&clean_frame(1), &applied()).is_ok());
}

#[test]
fn a_long_gap_reinitialises_and_keeps_pose_and_slope() {
    let model = pepper();
    let mut observer = Observer::new(&model, ObserverSettings::default()).unwrap();
    observer.reset(&ObserverReset {
        slope: Some((0.05, 1.0)),
        ..ObserverReset::default()
    });
    let mut before = EstimatedState::default();
    for k in 0..50 {
        before = observer.update(&clean_frame(k), &applied()).unwrap();
    }
    // 2 s of silence (more than max_frame_interval_s).
    let s = observer.update(&clean_frame(250), &applied()).unwrap();
    assert!(s.flags.reinitialized && !before.flags.reinitialized);
    assert_eq!(
        s.ground_origin_m, before.ground_origin_m,
        "pose held across the gap"
    );
    assert!((s.slope.inclination_rad - before.slope.inclination_rad).abs() < 1e-12);
    assert!(
        (s.base.velocity_m_s[0] - 0.2).abs() < 1e-9,
        "velocity from the odometry"
    );
    assert_eq!(s.base.acceleration_m_s2, [0.0, 0.0]);
    // And the next frame runs normally again.
    let next = observer.update(&clean_frame(251), &applied()).unwrap();
    assert!(!next.flags.reinitialized);
    assert!((next.diagnostics.frame_interval_s - PERIOD_S).abs() < 1e-12);
}

#[test]
fn invalid_settings_are_refused_at_construction() {
    let model = pepper();
    let settings = ObserverSettings {
        accelerometer_time_constant_s: 0.0,
        ..ObserverSettings::default()
    };
    assert!(matches!(
        Observer::new(&model, settings),
        Err(ObserverError::InvalidSetting {
            field: "accelerometer_time_constant_s",
            ..
        })
    ));
}

#[test]
fn a_non_finite_reset_is_sanitised() {
    let model = pepper();
    let mut observer = Observer::new(&model, ObserverSettings::default()).unwrap();
    observer.reset(&ObserverReset {
        ground_origin_m: [f64::NAN, 1.0],
        yaw_rad: f64::INFINITY,
        slope: Some((f64::NAN, 0.0)),
    });
    let s = observer.update(&clean_frame(0), &applied()).unwrap();
    assert!(all_finite(&s));
    assert_eq!(s.ground_origin_m, [0.0, 1.0]);
}

fn any_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -30.0f64..30.0,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => prop::num::f64::ANY,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Whatever the sensors say, and whatever finite command is applied, every
    /// output stays finite.
    #[test]
    fn the_estimate_is_always_finite(
        values in prop::collection::vec(any_value(), 12 * 8),
        jerks in prop::collection::vec(-1e200f64..1e200, 4 * 8),
        latency in 0.0f64..0.5,
    ) {
        let model = pepper();
        let settings = ObserverSettings { sensor_latency_s: latency, ..ObserverSettings::default() };
        let mut observer = Observer::new(&model, settings).unwrap();
        for k in 0..8usize {
            let v = &values[12 * k..12 * (k + 1)];
            let f = SensorFrame {
                timestamp_ns: k as u64 * PERIOD_NS,
                wheel_speeds_rad_s: [v[0], v[1], v[2]],
                leg_joint_positions_rad: [v[3], v[4], v[5]],
                imu_accelerometer_m_s2: [v[6], v[7], v[8]],
                imu_gyroscope_rad_s: [v[9], v[10], v[11]],
            };
            let j = &jerks[4 * k..4 * (k + 1)];
            let command = AppliedCommand {
                base_jerk_m_s3: [j[0], j[1]],
                upper_body_jerk_m_s3: [j[2], j[3]],
                base_twist: BaseTwist::default(),
            };
            let s = observer.update(&f, &command).unwrap();
            prop_assert!(all_finite(&s), "frame {k}: {s:?}");
        }
    }
}
