//! Delay compensation: the estimate is extrapolated over the sensor latency.

mod common;

use common::{PERIOD_S, base_pose, frame, imu_reading, pepper, wheel_speeds};
use omnimpc_model::BaseTwist;
use omnimpc_observer::{AppliedCommand, Observer, ObserverReset, ObserverSettings};

/// The base on a cubic (x) and a circle-free straight y motion, yaw turning at a
/// constant rate; the frames reach the observer `latency` after acquisition.
/// Returns the largest error of the estimated base position and yaw against the
/// truth at the time the estimate is used (acquisition + latency).
fn max_error(latency_s: f64, compensate: bool) -> (f64, f64, f64) {
    let model = pepper();
    let settings = ObserverSettings {
        sensor_latency_s: if compensate { latency_s } else { 0.0 },
        ..ObserverSettings::default()
    };
    let mut observer = Observer::new(&model, settings).unwrap();
    let jerk = [0.5, -0.3];
    let v0 = [0.1, 0.05];
    let b0 = model.leg.base_com();
    observer.reset(&ObserverReset {
        ground_origin_m: [-b0[0], -b0[1]],
        ..ObserverReset::default()
    });
    let truth = |t: f64| {
        [0, 1].map(|k| {
            [
                v0[k] * t + jerk[k] * t * t * t / 6.0,
                v0[k] + jerk[k] * t * t / 2.0,
                jerk[k] * t,
            ]
        })
    };
    let (mut e_pos, mut e_vel, mut e_acc) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..=150u64 {
        let t = k as f64 * PERIOD_S;
        let s = truth(t);
        let twist = BaseTwist {
            vx_m_s: s[0][1],
            vy_m_s: s[1][1],
            wz_rad_s: 0.0,
        };
        let applied = AppliedCommand {
            base_jerk_m_s3: jerk,
            upper_body_jerk_m_s3: jerk,
            base_twist: twist,
        };
        let f = frame(
            k,
            wheel_speeds(&model, twist),
            [0.0; 3],
            [s[0][2], s[1][2], 9.81],
            [0.0; 3],
        );
        let e = observer.update(&f, &applied).unwrap();
        // The estimate is used at acquisition + latency.
        let used_at = t + latency_s;
        assert_eq!(
            e.valid_at_ns,
            e.measured_at_ns
                + if compensate {
                    (latency_s * 1e9).round() as u64
                } else {
                    0
                }
        );
        let now = truth(used_at);
        if t > 0.1 {
            for i in 0..2 {
                e_pos = e_pos.max((e.base.position_m[i] - now[i][0]).abs());
                e_vel = e_vel.max((e.base.velocity_m_s[i] - now[i][1]).abs());
                e_acc = e_acc.max((e.base.acceleration_m_s2[i] - now[i][2]).abs());
                // The upper body is extrapolated consistently.
                assert!((e.upper_body.velocity_m_s[i] - e.base.velocity_m_s[i]).abs() < 1e-9);
            }
        }
    }
    (e_pos, e_vel, e_acc)
}

#[test]
fn latency_compensation_reduces_the_position_error() {
    let latency = 0.05;
    let (p0, v0, a0) = max_error(latency, false);
    let (p1, v1, a1) = max_error(latency, true);
    // Uncompensated the estimate is about v * latency behind (v up to 0.66 m/s).
    assert!(p0 > 0.01, "{p0}");
    assert!(p1 < 0.01 * p0, "compensated {p1} vs {p0}");
    assert!(v1 < 0.01 * v0 && a1 < 0.01 * a0, "{v1} {v0} {a1} {a0}");
}

#[test]
fn zero_latency_changes_nothing() {
    let (p0, _, _) = max_error(0.0, false);
    let (p1, _, _) = max_error(0.0, true);
    assert_eq!(p0, p1);
}

#[test]
fn yaw_is_extrapolated_too() {
    let model = pepper();
    let latency = 0.04;
    let settings = ObserverSettings {
        sensor_latency_s: latency,
        ..ObserverSettings::default()
    };
    let mut observer = Observer::new(&model, settings).unwrap();
    let wz = 0.8;
    let twist = BaseTwist {
        vx_m_s: 0.0,
        vy_m_s: 0.0,
        wz_rad_s: wz,
    };
    let applied = AppliedCommand {
        base_twist: twist,
        ..AppliedCommand::default()
    };
    let mut last = None;
    for k in 0..=100u64 {
        let f = frame(
            k,
            wheel_speeds(&model, twist),
            [0.0; 3],
            [0.0, 0.0, 9.81],
            [0.0, 0.0, wz],
        );
        last = Some(observer.update(&f, &applied).unwrap());
    }
    let s = last.unwrap();
    let t = 100.0 * PERIOD_S;
    assert!(
        (s.yaw_rad - wz * (t + latency)).abs() < 1e-9,
        "{}",
        s.yaw_rad
    );
}

#[test]
fn tilt_is_extrapolated_with_its_rate() {
    let model = pepper();
    let edge = *model.support_triangle().edge_lifting(2).unwrap();
    let b0 = model.base_mass_position_m();
    let point = [edge.start_m[0] + b0[0], edge.start_m[1] + b0[1]];
    let rate = 0.2;
    let pose = move |t: f64| {
        base_pose(
            (0.0, 0.0),
            [0.0; 2],
            0.0,
            point,
            edge.normal,
            (rate * (t - 0.1)).max(0.0),
        )
    };
    let latency = 0.04;
    let psi_at_end = |latency_s: f64| {
        let settings = ObserverSettings {
            sensor_latency_s: latency_s,
            ..ObserverSettings::default()
        };
        let mut observer = Observer::new(&model, settings).unwrap();
        observer.reset(&ObserverReset {
            slope: Some((0.0, 0.0)),
            ..ObserverReset::default()
        });
        let mut psi = 0.0;
        for k in 0..=40u64 {
            let (accel, gyro) = imu_reading(&pose, k as f64 * PERIOD_S, model.gravity_m_s2);
            let e = observer
                .update(
                    &frame(k, [0.0; 3], [0.0; 3], accel, gyro),
                    &AppliedCommand::default(),
                )
                .unwrap();
            psi = e.tilt.map_or(0.0, |t| t.angle_rad);
        }
        psi
    };
    let (now, later) = (psi_at_end(0.0), psi_at_end(latency));
    assert!(now > 0.05, "{now}");
    assert!(
        (later - now - rate * latency).abs() < 1e-4,
        "{later} - {now}"
    );
}
