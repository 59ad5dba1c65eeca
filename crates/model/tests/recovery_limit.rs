//! The physical recovery limit over random settings: base motion never does
//! worse than the held wheels, the leg never worse than the base alone, and
//! bad input is a typed error, never a panic.

use omnimpc_model::{
    BaseMotion, ModelError, RecoveryLimit, RecoveryLimitSettings, RobotModel, table_directions_deg,
};
use proptest::prelude::*;

fn settings_strategy() -> impl Strategy<Value = RecoveryLimitSettings> {
    (
        (0.6f64..1.1, 0.08f64..0.25, 0.3f64..8.0, 0.5f64..6.0),
        (0.0f64..0.1, 0.0f64..0.07, 0.0f64..0.1, 1.0f64..5.0),
    )
        .prop_map(
            |((height, duration, torque, acceleration), (delay, rolling, reach, body))| {
                RecoveryLimitSettings {
                    push_height_m: height,
                    push_duration_s: duration,
                    wheel_torque_n_m: torque,
                    base_acceleration_m_s2: acceleration,
                    reaction_delay_s: delay,
                    wheel_rolling_radius_m: rolling,
                    body_offset_x_m: reach,
                    body_offset_y_m: 0.5 * reach,
                    body_acceleration_m_s2: body,
                    step_s: 0.002,
                    impulse_tolerance_n_s: 0.01,
                    ..RecoveryLimitSettings::default()
                }
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Tolerance: two bisection brackets plus 1 % (the held run may slide
    /// where the extreme one does not, so the two trajectories are compared
    /// through the bisection, not step by step).
    #[test]
    fn base_motion_never_lowers_the_passive_limit(
        settings in settings_strategy(),
        direction in 0usize..8,
    ) {
        let robot = RobotModel::pepper().unwrap();
        let limit = RecoveryLimit::new(&robot, &settings).unwrap();
        let direction = table_directions_deg()[direction];
        let tolerance = 2.0 * settings.impulse_tolerance_n_s;
        let held = limit.limit_n_s(direction, BaseMotion::Held).unwrap();
        let base = limit.limit_n_s(direction, BaseMotion::Extreme).unwrap();
        let leg = limit.limit_n_s(direction, BaseMotion::ExtremeWithLeg).unwrap();
        prop_assert!(held > 0.5, "{direction}°: passive limit {held} N s");
        prop_assert!(base >= 0.99 * held - tolerance, "{direction}°: base {base} < passive {held}");
        prop_assert!(leg >= base - tolerance, "{direction}°: leg {leg} < base {base}");
    }

    #[test]
    fn any_direction_or_impulse_gives_a_result_or_a_typed_error(
        direction in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), -720.0f64..720.0],
        impulse in prop_oneof![Just(f64::NAN), Just(-1.0), 0.0f64..50.0],
    ) {
        let robot = RobotModel::pepper().unwrap();
        let limit = RecoveryLimit::new(&robot, &RecoveryLimitSettings {
            step_s: 0.002,
            horizon_s: 1.5,
            ..RecoveryLimitSettings::default()
        }).unwrap();
        match limit.simulate(direction, impulse, BaseMotion::Extreme) {
            Ok(run) => prop_assert!(direction.is_finite() && impulse.is_finite() && run.max_tilt_rad >= 0.0),
            Err(ModelError::NotFinite { .. }) => prop_assert!(!direction.is_finite() || !impulse.is_finite()),
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
}

#[test]
fn every_setting_that_is_nan_is_rejected_with_its_key() {
    let robot = RobotModel::pepper().unwrap();
    let text = toml::to_string(&RecoveryLimitSettings::default()).unwrap();
    for line in text.lines() {
        let Some((key, _)) = line.split_once(" = ") else {
            continue;
        };
        let bad = text.replace(line, &format!("{key} = nan"));
        let settings: RecoveryLimitSettings = toml::from_str(&bad).unwrap();
        match RecoveryLimit::new(&robot, &settings) {
            Err(ModelError::ConfigValue { key: k, .. }) => {
                assert_eq!(k, format!("recovery_limit.{key}"))
            }
            other => panic!("{key} = nan: {other:?}"),
        }
    }
}
