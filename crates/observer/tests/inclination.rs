//! Inclination from the IMU, split into ground slope and tilt about an edge,
//! against closed-form motions of the rigid base (IMU readings generated from
//! the base's pose).

mod common;

use common::{BasePose, PERIOD_S, base_pose, deg, frame, imu_reading, pepper, wheel_speeds};
use omnimpc_hw_interface::WHEEL_NAMES;
use omnimpc_model::{BaseTwist, RobotModel, gravity_on_slope};
use omnimpc_observer::{AppliedCommand, EstimatedState, Observer, ObserverReset, ObserverSettings};

struct Scenario<'a> {
    pose: &'a dyn Fn(f64) -> BasePose,
    /// Base twist (base frame) at t, for the wheel speeds and the command.
    twist: &'a dyn Fn(f64) -> BaseTwist,
    /// Applied jerk of both masses at t (world frame).
    jerk: &'a dyn Fn(f64) -> [f64; 2],
    reset: ObserverReset,
    seconds: f64,
}

fn run(model: &RobotModel, settings: ObserverSettings, s: &Scenario) -> Vec<(f64, EstimatedState)> {
    let mut observer = Observer::new(model, settings).unwrap();
    observer.reset(&s.reset);
    let steps = (s.seconds / PERIOD_S).round() as u64;
    let g = model.gravity_m_s2;
    (0..=steps)
        .map(|k| {
            let t = k as f64 * PERIOD_S;
            let (accel, gyro) = imu_reading(s.pose, t, g);
            let twist = (s.twist)(t);
            let jerk = (s.jerk)(t - PERIOD_S);
            let applied = AppliedCommand {
                base_jerk_m_s3: jerk,
                upper_body_jerk_m_s3: jerk,
                base_twist: twist,
            };
            let f = frame(k, wheel_speeds(model, twist), [0.0; 3], accel, gyro);
            (t, observer.update(&f, &applied).unwrap())
        })
        .collect()
}

fn still(_: f64) -> BaseTwist {
    BaseTwist::default()
}

fn no_jerk(_: f64) -> [f64; 2] {
    [0.0; 2]
}

fn flat_known() -> ObserverReset {
    ObserverReset {
        slope: Some((0.0, 0.0)),
        ..ObserverReset::default()
    }
}

/// The settings with the adaptive slope filter enabled (its fast mode is off
/// by default; `docs/observer.md`).
fn adaptive() -> ObserverSettings {
    ObserverSettings {
        slope_quiet_rate_rad_s: 0.01,
        ..ObserverSettings::default()
    }
}

/// Standing still at `yaw` on a slope `(inclination, downhill heading)`.
fn standing(slope: (f64, f64), yaw: f64) -> impl Fn(f64) -> BasePose {
    move |_t: f64| base_pose(slope, [0.0; 2], yaw, [0.0; 2], [1.0, 0.0], 0.0)
}

#[test]
fn static_robot_on_a_five_degree_slope_learns_the_slope() {
    let model = pepper();
    let (inclination, heading, yaw) = (deg(5.0), deg(30.0), 0.4);
    let pose = standing((inclination, heading), yaw);
    let scenario = Scenario {
        pose: &pose,
        twist: &still,
        jerk: &no_jerk,
        // The observer believes it starts on flat ground: it must learn the slope.
        reset: ObserverReset {
            yaw_rad: yaw,
            ..flat_known()
        },
        seconds: 30.0,
    };
    let run = run(&model, adaptive(), &scenario);
    // The reset says flat: at first the accelerometer's unexplained
    // inclination is seen as a tilt (after 0.5 s, 63 % of it is in the attitude).
    let (_, first) = run[50];
    assert!(first.tilt.is_some(), "{first:?}");
    let (_, s) = *run.last().unwrap();
    assert!(
        (s.slope.inclination_rad - inclination).abs() < deg(0.05),
        "slope {}°",
        s.slope.inclination_rad.to_degrees()
    );
    assert!((s.slope.downhill_heading_rad - heading).abs() < deg(0.5));
    assert!(s.tilt.is_none(), "tilt {:?}", s.tilt);
    let tilt = s.diagnostics.tilt_lean_rad;
    assert!((tilt[0].hypot(tilt[1])) < deg(0.05));
    let g = gravity_on_slope(model.gravity_m_s2, inclination, heading);
    let g_base = gravity_on_slope(model.gravity_m_s2, inclination, heading - yaw);
    for k in 0..3 {
        assert!(
            (s.slope.gravity_m_s2[k] - g[k]).abs() < 0.01,
            "{:?} vs {g:?}",
            s.slope.gravity_m_s2
        );
        assert!((s.slope.gravity_base_m_s2[k] - g_base[k]).abs() < 0.01);
    }
    // Downhill is where gravity pulls in the plane.
    assert!(s.slope.gravity_m_s2[0] > 0.0 && s.slope.gravity_m_s2[1] > 0.0);
}

#[test]
fn unknown_slope_at_start_is_taken_from_the_first_frame() {
    let model = pepper();
    let pose = |_t: f64| {
        base_pose(
            (deg(4.0), deg(-120.0)),
            [0.0; 2],
            0.0,
            [0.0; 2],
            [1.0, 0.0],
            0.0,
        )
    };
    let scenario = Scenario {
        pose: &pose,
        twist: &still,
        jerk: &no_jerk,
        reset: ObserverReset::default(),
        seconds: 0.05,
    };
    for (_, s) in run(&model, adaptive(), &scenario) {
        assert!((s.slope.inclination_rad - deg(4.0)).abs() < 1e-9);
        assert!((s.slope.downhill_heading_rad - deg(-120.0)).abs() < 1e-9);
        assert!(s.tilt.is_none());
    }
}

#[test]
fn turning_in_place_on_a_slope_keeps_the_slope_in_the_world_frame() {
    let model = pepper();
    let (inclination, heading, wz) = (deg(5.0), deg(-60.0), 0.5);
    let pose = move |t: f64| {
        base_pose(
            (inclination, heading),
            [0.0; 2],
            wz * t,
            [0.0; 2],
            [1.0, 0.0],
            0.0,
        )
    };
    let twist = move |_t: f64| BaseTwist {
        vx_m_s: 0.0,
        vy_m_s: 0.0,
        wz_rad_s: wz,
    };
    let scenario = Scenario {
        pose: &pose,
        twist: &twist,
        jerk: &no_jerk,
        reset: ObserverReset {
            slope: Some((inclination, heading)),
            ..ObserverReset::default()
        },
        seconds: 10.0,
    };
    for (t, s) in run(&model, adaptive(), &scenario) {
        assert!(
            (s.slope.inclination_rad - inclination).abs() < deg(0.05),
            "t {t}"
        );
        assert!(
            (s.slope.downhill_heading_rad - heading).abs() < deg(0.5),
            "t {t}"
        );
        assert!(s.tilt.is_none(), "t {t}: {:?}", s.tilt);
        let g_base = gravity_on_slope(model.gravity_m_s2, inclination, heading - wz * t);
        for k in 0..3 {
            assert!(
                (s.slope.gravity_base_m_s2[k] - g_base[k]).abs() < 0.01,
                "t {t}"
            );
        }
    }
}

#[test]
fn the_base_acceleration_is_removed_from_the_accelerometer() {
    // Accelerating along x and y on flat ground, then on a 5° slope: the
    // accelerometer's horizontal reading would mean an inclination of
    // atan(a / g) (> 1.5°) without compensation.
    let model = pepper();
    let jerk = [0.4, -0.3];
    let position = move |t: f64| [jerk[0] * t * t * t / 6.0, jerk[1] * t * t * t / 6.0];
    for (slope, heading) in [(0.0, 0.0), (deg(5.0), deg(90.0))] {
        let pose = move |t: f64| {
            base_pose(
                (slope, heading),
                position(t),
                0.0,
                [0.0; 2],
                [1.0, 0.0],
                0.0,
            )
        };
        let twist = move |t: f64| BaseTwist {
            vx_m_s: jerk[0] * t * t / 2.0,
            vy_m_s: jerk[1] * t * t / 2.0,
            wz_rad_s: 0.0,
        };
        let jerk_of = move |_t: f64| jerk;
        let scenario = Scenario {
            pose: &pose,
            twist: &twist,
            jerk: &jerk_of,
            reset: ObserverReset {
                ground_origin_m: [0.0, 0.0],
                slope: Some((slope, heading)),
                ..ObserverReset::default()
            },
            seconds: 2.5,
        };
        let run = run(&model, adaptive(), &scenario);
        let (t, s) = *run.last().unwrap();
        let a = [jerk[0] * t, jerk[1] * t];
        // Without compensation: the lean the raw specific force implies.
        let raw_lean = (a[0].hypot(a[1]) / model.gravity_m_s2).atan();
        assert!(raw_lean > deg(1.5));
        for (t, s) in &run {
            assert!(
                (s.slope.inclination_rad - slope).abs() < deg(0.05),
                "t {t}: slope {}",
                s.slope.inclination_rad
            );
            assert!(s.tilt.is_none(), "t {t}: {:?}", s.tilt);
            assert!(!s.flags.accelerometer_gated);
        }
        assert!((s.base.acceleration_m_s2[0] - a[0]).abs() < 1e-6);
    }
}

/// A push: the robot tilts about one edge at 0.2 rad/s from t = 1 s.
fn tilt_ramp(
    model: &RobotModel,
    lifted_wheel: usize,
    rate: f64,
    start: f64,
    seconds: f64,
) -> Vec<(f64, f64, EstimatedState)> {
    tilt_ramp_on(model, (0.0, 0.0), lifted_wheel, rate, start, seconds)
}

/// The same push on a known slope `(inclination, downhill heading)`.
fn tilt_ramp_on(
    model: &RobotModel,
    slope: (f64, f64),
    lifted_wheel: usize,
    rate: f64,
    start: f64,
    seconds: f64,
) -> Vec<(f64, f64, EstimatedState)> {
    let edge = *model.support_triangle().edge_lifting(lifted_wheel).unwrap();
    let b0 = model.base_mass_position_m();
    // Edge point in ground-frame (base_footprint) coordinates.
    let point = [edge.start_m[0] + b0[0], edge.start_m[1] + b0[1]];
    let psi = move |t: f64| (rate * (t - start)).max(0.0);
    let pose = move |t: f64| base_pose(slope, [0.0; 2], 0.0, point, edge.normal, psi(t));
    let scenario = Scenario {
        pose: &pose,
        twist: &still,
        jerk: &no_jerk,
        reset: ObserverReset {
            slope: Some(slope),
            ..ObserverReset::default()
        },
        seconds,
    };
    run(model, adaptive(), &scenario)
        .into_iter()
        .map(|(t, s)| (t, psi(t), s))
        .collect()
}

#[test]
fn a_push_about_the_front_edge_is_a_tilt_lifting_wheel_b() {
    let model = pepper();
    assert_eq!(WHEEL_NAMES[2], "WheelB");
    let run = tilt_ramp(&model, 2, 0.2, 1.0, 1.5);
    let mut checked = 0;
    for (t, psi, s) in &run {
        assert!(
            s.slope.inclination_rad < deg(0.1),
            "t {t}: the slope moved to {}°",
            s.slope.inclination_rad.to_degrees()
        );
        if *psi < 0.01 {
            continue;
        }
        let tilt = s
            .tilt
            .unwrap_or_else(|| panic!("t {t}: psi {psi} not reported"));
        assert_eq!(tilt.lifted_wheel, 2, "t {t}");
        assert!(
            (tilt.angle_rad - psi).abs() < deg(0.5),
            "t {t}: psi {} vs {psi}",
            tilt.angle_rad
        );
        assert!(
            (tilt.rate_rad_s - 0.2).abs() < 0.01,
            "t {t}: rate {}",
            tilt.rate_rad_s
        );
        assert!(
            tilt.edge_normal[0] > 0.99,
            "front edge faces +x: {:?}",
            tilt.edge_normal
        );
        checked += 1;
    }
    assert!(checked > 40, "{checked} frames with a tilt");
    // Before the push: nothing.
    assert!(
        run.iter()
            .filter(|(t, _, _)| *t < 1.0)
            .all(|(_, _, s)| s.tilt.is_none())
    );
}

#[test]
fn pushes_about_each_edge_identify_the_lifted_wheel() {
    let model = pepper();
    for wheel in 0..3 {
        let run = tilt_ramp(&model, wheel, 0.2, 0.5, 1.0);
        let (t, psi, s) = run.last().unwrap();
        let tilt = s
            .tilt
            .unwrap_or_else(|| panic!("wheel {wheel}: no tilt at t {t}"));
        assert_eq!(tilt.lifted_wheel, wheel, "{} lifts", WHEEL_NAMES[wheel]);
        assert!((tilt.angle_rad - psi).abs() < deg(0.5));
        assert!(s.slope.inclination_rad < deg(0.1));
    }
}

#[test]
fn a_push_on_a_slope_is_told_apart_from_the_slope() {
    // On a 5° slope, downhill to the left and to the front; pushes about the
    // front edge and about the edge that lifts WheelFL, up to 0.1 rad (5.7°).
    let model = pepper();
    for (slope, wheel) in [
        ((deg(5.0), deg(90.0)), 2),
        ((deg(5.0), deg(0.0)), 2),
        ((deg(5.0), deg(45.0)), 0),
    ] {
        let run = tilt_ramp_on(&model, slope, wheel, 0.2, 0.5, 1.0);
        for (t, psi, s) in &run {
            assert!(
                (s.slope.inclination_rad - slope.0).abs() < deg(0.1),
                "t {t}: slope moved"
            );
            if *psi < 0.01 {
                continue;
            }
            let tilt = s.tilt.unwrap_or_else(|| panic!("{slope:?} t {t}: no tilt"));
            assert_eq!(tilt.lifted_wheel, wheel);
            // Slope and tilt add as lean vectors only to first order: allow 0.5°.
            assert!(
                (tilt.angle_rad - psi).abs() < deg(0.5),
                "{slope:?} t {t}: psi {} vs {psi}",
                tilt.angle_rad
            );
        }
    }
}

/// The documented failure mode (docs/math.md §10): a slow push is mistaken
/// for a slope. The robot tilts about its front edge at 0.002 rad/s (0.11°/s)
/// for 60 s, below the quiet rate (0.01 rad/s, low-passed): nothing
/// distinguishes it from standing on a slowly steepening ground, the base is
/// believed on its three wheels (the model's CoP stays inside) and the slope
/// follows the inclination with the fast filter's lag `rate * tau_fast`, while
/// the real tilt reaches 0.12 rad (6.9°).
#[test]
fn a_slow_push_is_absorbed_into_the_slope() {
    let model = pepper();
    let settings = adaptive();
    let rate = 0.002;
    assert!(rate < settings.slope_quiet_rate_rad_s);
    let tau = settings.slope_fast_time_constant_s;
    let run = tilt_ramp(&model, 2, rate, 0.0, 60.0);
    let (_, psi, s) = *run.last().unwrap();
    assert!((psi - 0.12).abs() < 1e-9);
    assert!(s.flags.slope_fast && !s.flags.slope_frozen, "{:?}", s.flags);
    // The slope carries the tilt, minus the first-order lag rate * tau.
    assert!(
        (s.slope.inclination_rad - (psi - rate * tau)).abs() < 0.1 * rate * tau,
        "slope {}",
        s.slope.inclination_rad
    );
    assert!(
        s.slope.downhill_heading_rad.abs() < deg(1.0),
        "'downhill' is the tilt direction"
    );
    // The tilt left is only the lag (0.0004 rad), below the report threshold:
    // the push is invisible.
    let lean = s.diagnostics.tilt_lean_rad;
    let seen = lean[0].hypot(lean[1]);
    assert!(
        (seen - rate * tau).abs() < 0.1 * rate * tau,
        "tilt lean {seen}"
    );
    assert!(s.tilt.is_none(), "{:?}", s.tilt);
    // What exposes it: the slope estimate drifts steadily at the push's rate
    // (on a real slope it decays to 0), the filtered gyro rate is the push's,
    // and the model's CoP margin shrinks as the "slope" steepens.
    assert!((s.diagnostics.slope_drift_rad_s - rate).abs() < 0.1 * rate);
    assert!((s.diagnostics.filtered_gyro_rate_rad_s - rate).abs() < 0.1 * rate);
    assert!(s.diagnostics.cop_margin_m < run[10].2.diagnostics.cop_margin_m - 0.04);

    // Faster than the quiet rate but slower than the freeze rate (0.02 rad/s):
    // the slow filter (3 s); the tilt is seen, short of the first-order lag of
    // a ramp, `rate tau_s (1 - exp(-t / tau_s))`.
    let rate = 0.02;
    let tau_s = settings.slope_time_constant_s;
    let run = tilt_ramp(&model, 2, rate, 0.0, 6.0);
    let (t, psi, s) = *run.last().unwrap();
    assert!((psi - 0.12).abs() < 1e-9);
    assert!(
        !s.flags.slope_fast && !s.flags.slope_frozen,
        "{:?}",
        s.flags
    );
    let lag = rate * tau_s * (1.0 - (-t / tau_s).exp());
    let tilt = s.tilt.expect("a tilt at 0.02 rad/s is reported");
    assert_eq!(tilt.lifted_wheel, 2);
    assert!(
        (tilt.angle_rad - lag).abs() < 0.05 * lag,
        "seen {} vs lag {lag}",
        tilt.angle_rad
    );

    // The same inclination reached by a fast push is a tilt (the freeze rate).
    let fast = tilt_ramp(&model, 2, 0.2, 0.0, 0.6);
    let (_, psi_fast, s_fast) = *fast.last().unwrap();
    assert!((psi_fast - 0.12).abs() < 1e-9);
    assert!(
        s_fast
            .tilt
            .is_some_and(|t| (t.angle_rad - psi_fast).abs() < deg(0.5))
    );
}

/// The adaptive slope filter from a flat belief on a 5° slope (standing still,
/// IMU signals from the closed-form pose): fast from the first frame, the
/// estimate follows the two first-order lags in cascade (accelerometer 0.5 s,
/// fast slope 0.2 s) and is within 0.3° after 1.7 s; with the fast filter
/// disabled (`slope_quiet_rate_rad_s = 0`) it is still 1.9° off at 2 s (the
/// 3 s filter).
#[test]
fn from_a_flat_belief_the_slope_is_learnt_within_2_s_when_no_tilt_is_plausible() {
    let model = pepper();
    let (inclination, heading) = (deg(5.0), deg(150.0));
    let pose = standing((inclination, heading), 0.0);
    let scenario = Scenario {
        pose: &pose,
        twist: &still,
        jerk: &no_jerk,
        reset: flat_known(),
        seconds: 4.0,
    };
    let settings = adaptive();
    let (ta, tf) = (
        settings.accelerometer_time_constant_s,
        settings.slope_fast_time_constant_s,
    );
    let cascade =
        |t: f64| inclination * (1.0 - (tf * (-t / tf).exp() - ta * (-t / ta).exp()) / (tf - ta));
    for (t, s) in run(&model, settings.clone(), &scenario).iter().skip(1) {
        assert!(s.flags.slope_fast, "t {t}: {:?}", s.flags);
        // The discrete filters follow the continuous law to a few cycles' lag.
        assert!(
            (s.slope.inclination_rad - cascade(*t)).abs() < deg(0.05),
            "t {t}: {}° vs the law's {}°",
            s.slope.inclination_rad.to_degrees(),
            cascade(*t).to_degrees()
        );
        if *t >= 2.0 {
            assert!(
                (s.slope.inclination_rad - inclination).abs() < deg(0.3),
                "t {t}"
            );
            assert!(
                (s.slope.downhill_heading_rad - heading).abs() < deg(0.5),
                "t {t}"
            );
            assert!(s.tilt.is_none(), "t {t}: {:?}", s.tilt);
        }
    }
    let slow = ObserverSettings {
        slope_quiet_rate_rad_s: 0.0,
        ..settings
    };
    let run_slow = run(&model, slow, &scenario);
    let (_, at_2s) = run_slow[200];
    assert!(!at_2s.flags.slope_fast);
    assert!(
        (at_2s.slope.inclination_rad - inclination).abs() > deg(1.5),
        "slow filter: {}°",
        at_2s.slope.inclination_rad.to_degrees()
    );
}

#[test]
fn imu_noise_neither_fakes_a_tilt_nor_moves_the_slope() {
    // Standing still on a 3° slope for 60 s with accelerometer noise 0.05 m/s²
    // and gyro noise 0.005 rad/s per axis (white, per sample): no tilt may be
    // reported (a false push) and the slope stays within 0.1°.
    let model = pepper();
    let slope = (deg(3.0), deg(-30.0));
    let mut observer = Observer::new(&model, adaptive()).unwrap();
    observer.reset(&ObserverReset {
        slope: Some(slope),
        ..ObserverReset::default()
    });
    let pose = move |_t: f64| base_pose(slope, [0.0; 2], 0.0, [0.0; 2], [1.0, 0.0], 0.0);
    let mut noise = common::Gaussian::new(11);
    let mut worst_tilt = 0.0f64;
    for k in 0..6000u64 {
        let (accel, gyro) = imu_reading(&pose, k as f64 * PERIOD_S, model.gravity_m_s2);
        let accel = accel.map(|a| a + 0.05 * noise.sample());
        let gyro = gyro.map(|w| w + 0.005 * noise.sample());
        let s = observer
            .update(
                &frame(k, [0.0; 3], [0.0; 3], accel, gyro),
                &AppliedCommand::default(),
            )
            .unwrap();
        assert!(s.tilt.is_none(), "frame {k}: false tilt {:?}", s.tilt);
        assert!(
            (s.slope.inclination_rad - slope.0).abs() < deg(0.1),
            "frame {k}"
        );
        let lean = s.diagnostics.tilt_lean_rad;
        worst_tilt = worst_tilt.max(lean[0].hypot(lean[1]));
    }
    // The noise did reach the estimate (the test is not vacuous).
    assert!(worst_tilt > 1e-5, "{worst_tilt}");
}
