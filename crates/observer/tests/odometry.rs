//! Odometry: the ground frame's pose from wheel speeds, against closed-form motions.

mod common;

use common::{Gaussian, PERIOD_S, frame, pepper, wheel_speeds};
use omnimpc_model::{BaseTwist, RobotModel};
use omnimpc_observer::{AppliedCommand, EstimatedState, Observer, ObserverReset, ObserverSettings};
use proptest::prelude::*;

const LEVEL: [f64; 3] = [0.0, 0.0, 9.81];

/// Run `steps` periods of a constant twist with wheel speeds `wheels(k)`.
fn run(twist: BaseTwist, steps: u64, mut wheels: impl FnMut(u64) -> [f64; 3]) -> EstimatedState {
    let model = pepper();
    // No planned jerk is applied here, so the base's (centripetal) acceleration
    // on a circle is only known through the acceleration feedback: turn it on.
    let settings = ObserverSettings {
        base_acceleration_feedback: 1.0,
        ..ObserverSettings::default()
    };
    let mut observer = Observer::new(&model, settings).unwrap();
    // Already moving at the first frame: the attitude cannot come from the
    // accelerometer (it reads the turn's acceleration too), the floor is known flat.
    observer.reset(&ObserverReset {
        slope: Some((0.0, 0.0)),
        ..ObserverReset::default()
    });
    let applied = AppliedCommand {
        base_twist: twist,
        ..AppliedCommand::default()
    };
    let gyro = [0.0, 0.0, twist.wz_rad_s];
    // The accelerometer reads the turning base's centripetal acceleration
    // `w x v` (what the slip detector checks the wheels against).
    let (vx, vy, wz) = (twist.vx_m_s, twist.vy_m_s, twist.wz_rad_s);
    let accelerometer = [-wz * vy, wz * vx, LEVEL[2]];
    let mut last = EstimatedState::default();
    for k in 0..=steps {
        last = observer
            .update(
                &frame(k, wheels(k), [0.0; 3], accelerometer, gyro),
                &applied,
            )
            .unwrap();
    }
    last
}

/// The circle of the tests: 0.3 m/s forward while turning at 0.5 rad/s, a
/// circle of radius 0.6 m about (0, 0.6): `(v, w)`, the twist, its wheel speeds.
fn circle(model: &RobotModel) -> (f64, f64, BaseTwist, [f64; 3]) {
    let (v, w) = (0.3, 0.5);
    let twist = BaseTwist {
        vx_m_s: v,
        vy_m_s: 0.0,
        wz_rad_s: w,
    };
    (v, w, twist, wheel_speeds(model, twist))
}

#[test]
fn math_md_wheel_speeds_give_the_forward_twist() {
    // docs/math.md §11: vx = 0.5 m/s is (+6.283, -6.283, 0) rad/s.
    let state = run(BaseTwist::default(), 100, |_| [6.283185, -6.283185, 0.0]);
    assert!(
        (state.base_twist.vx_m_s - 0.5).abs() < 1e-4,
        "{:?}",
        state.base_twist
    );
    assert!(state.base_twist.vy_m_s.abs() < 1e-4 && state.base_twist.wz_rad_s.abs() < 1e-4);
    // 100 periods = 1 s at 0.5 m/s.
    assert!(
        (state.ground_origin_m[0] - 0.5).abs() < 1e-4,
        "{:?}",
        state.ground_origin_m
    );
}

#[test]
fn constant_twist_straight_line_is_exact() {
    let model = pepper();
    let twist = BaseTwist {
        vx_m_s: 0.3,
        vy_m_s: -0.2,
        wz_rad_s: 0.0,
    };
    let w = wheel_speeds(&model, twist);
    let state = run(twist, 500, |_| w);
    let t = 500.0 * PERIOD_S;
    assert!((state.ground_origin_m[0] - 0.3 * t).abs() < 1e-9 * t);
    assert!((state.ground_origin_m[1] + 0.2 * t).abs() < 1e-9 * t);
    assert!(state.yaw_rad.abs() < 1e-12);
    // The base mass sits at the model's base CoM, rigidly.
    let b0 = model.leg.base_com();
    assert!((state.base.position_m[0] - (0.3 * t + b0[0])).abs() < 1e-9);
    assert!(
        (state.base.velocity_m_s[0] - 0.3).abs() < 1e-9
            && (state.base.velocity_m_s[1] + 0.2).abs() < 1e-9
    );
}

#[test]
fn circle_drift_is_below_one_millionth() {
    let model = pepper();
    let (v, w, twist, speeds) = circle(&model);
    let steps = 2000; // 20 s, 1.6 turns
    let state = run(twist, steps, |_| speeds);
    let t = steps as f64 * PERIOD_S;
    let r = v / w;
    let expected = [r * (w * t).sin(), r * (1.0 - (w * t).cos())];
    let travelled = v * t;
    let error = ((state.ground_origin_m[0] - expected[0]).powi(2)
        + (state.ground_origin_m[1] - expected[1]).powi(2))
    .sqrt();
    assert!(
        error < 1e-6 * travelled,
        "error {error} m over {travelled} m"
    );
    assert!((state.yaw_rad - w * t).abs() < 1e-6 * w * t);
    // The base mass (off the origin) moves on its own circle: b = o + R(yaw) b0,
    // velocity R(yaw) (v + w x b0).
    let b0 = model.leg.base_com();
    let (s, c) = (w * t).sin_cos();
    let b_expected = [
        expected[0] + c * b0[0] - s * b0[1],
        expected[1] + s * b0[0] + c * b0[1],
    ];
    let local = [v - w * b0[1], w * b0[0]];
    let vb_expected = [c * local[0] - s * local[1], s * local[0] + c * local[1]];
    for k in 0..2 {
        assert!((state.base.position_m[k] - b_expected[k]).abs() < 1e-6 * travelled);
        assert!(
            (state.base.velocity_m_s[k] - vb_expected[k]).abs() < 1e-3,
            "{:?}",
            state.base
        );
    }
}

#[test]
fn circle_under_wheel_noise_stays_within_the_random_walk_bound() {
    let model = pepper();
    let (v, w, twist, speeds) = circle(&model);
    let sigma = 0.05; // rad/s per wheel
    let steps = 1000u64; // 10 s
    let mut noise = Gaussian::new(7);
    let state = run(twist, steps, |_| speeds.map(|s| s + sigma * noise.sample()));
    let t = steps as f64 * PERIOD_S;
    // Bound: per-step twist noise = |row of the inverse map| * sigma; a random
    // walk of N steps of dt; the yaw error turns the travelled distance.
    let inv = &model.omniwheel.wheels_to_twist;
    let row = |i: usize| (inv[i][0].powi(2) + inv[i][1].powi(2) + inv[i][2].powi(2)).sqrt() * sigma;
    let walk = (steps as f64).sqrt() * PERIOD_S;
    let yaw_sigma = row(2) * walk;
    let position_sigma = row(0).max(row(1)) * walk + v * t * yaw_sigma;
    let r = v / w;
    let expected = [r * (w * t).sin(), r * (1.0 - (w * t).cos())];
    let error = ((state.ground_origin_m[0] - expected[0]).powi(2)
        + (state.ground_origin_m[1] - expected[1]).powi(2))
    .sqrt();
    assert!(
        (state.yaw_rad - w * t).abs() < 5.0 * yaw_sigma,
        "yaw error vs sigma {yaw_sigma}"
    );
    assert!(
        error < 5.0 * position_sigma,
        "error {error} m, sigma {position_sigma} m"
    );
    // And the noise did move it: the bound is not vacuous.
    assert!(error > 1e-7);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn any_constant_twist_integrates_to_its_closed_form(
        vx in -0.5f64..0.5, vy in -0.4f64..0.4, wz in -1.5f64..1.5, steps in 10u64..300,
    ) {
        let model = pepper();
        let twist = BaseTwist { vx_m_s: vx, vy_m_s: vy, wz_rad_s: wz };
        let speeds = wheel_speeds(&model, twist);
        let state = run(twist, steps, |_| speeds);
        let t = steps as f64 * PERIOD_S;
        let yaw = wz * t;
        // Closed form of the constant-twist motion from the origin.
        let expected = if wz.abs() > 1e-9 {
            [(vx * yaw.sin() - vy * (1.0 - yaw.cos())) / wz, (vx * (1.0 - yaw.cos()) + vy * yaw.sin()) / wz]
        } else {
            [vx * t, vy * t]
        };
        let scale = (vx.abs() + vy.abs()) * t + 1e-3;
        prop_assert!((state.yaw_rad - yaw).abs() < 1e-9 * (1.0 + yaw.abs()));
        for k in 0..2 {
            prop_assert!((state.ground_origin_m[k] - expected[k]).abs() < 1e-8 * scale,
                "axis {k}: {} vs {}", state.ground_origin_m[k], expected[k]);
        }
    }
}
