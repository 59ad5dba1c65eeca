//! Unit tests of the recovery limit.

use super::*;

fn pepper(settings: &RecoveryLimitSettings) -> RecoveryLimit {
    RecoveryLimit::new(&RobotModel::pepper().unwrap(), settings).unwrap()
}

#[test]
fn the_pivot_follows_the_ray_from_the_com() {
    let limit = pepper(&RecoveryLimitSettings::default());
    let lifted = |deg: f64| limit.tip_axis(deg).unwrap().kind;
    // Driver order FL, FR, B.
    assert_eq!(lifted(0.0), PivotKind::Edge { lifted_wheel: 2 });
    assert_eq!(lifted(45.0), PivotKind::Edge { lifted_wheel: 2 });
    assert_eq!(lifted(90.0), PivotKind::Edge { lifted_wheel: 1 });
    assert_eq!(lifted(135.0), PivotKind::Edge { lifted_wheel: 1 });
    assert_eq!(lifted(180.0), PivotKind::Vertex { wheel: 2 });
    assert_eq!(lifted(270.0), PivotKind::Edge { lifted_wheel: 0 });
    let front = limit.tip_axis(0.0).unwrap();
    // Two wheels of 3.25 N m at 0.07 m whose drive directions are 28.4° off the edge normal.
    assert!((front.traction_limit_n - 81.7).abs() < 0.1, "{front:?}");
    assert!((front.speed_limit_m_s - 0.50).abs() < 0.01, "{front:?}");
    assert!((front.push_fraction - 1.0).abs() < 1e-12);
    assert!((limit.tip_axis(45.0).unwrap().push_fraction - 0.5f64.sqrt()).abs() < 1e-12);
}

#[test]
fn the_passive_closed_form_agrees_with_the_integrator_within_one_percent() {
    let limit = pepper(&RecoveryLimitSettings::default());
    for direction in table_directions_deg() {
        let closed = limit.passive_limit_closed_form(direction).unwrap();
        let integrated = limit.limit_n_s(direction, BaseMotion::Pinned).unwrap();
        let error = (closed - integrated).abs() / integrated;
        assert!(
            error < 0.01,
            "{direction}°: closed form {closed} N s, integrator {integrated} N s"
        );
        assert!(closed > 5.0 && closed < 30.0, "{direction}°: {closed}");
    }
}

#[test]
fn the_closed_form_agrees_with_the_integrator_on_a_sharp_contact_too() {
    let limit = pepper(&RecoveryLimitSettings {
        wheel_rolling_radius_m: 0.0,
        ..RecoveryLimitSettings::default()
    });
    let rolling = pepper(&RecoveryLimitSettings::default());
    for direction in [0.0, 90.0, 135.0, 180.0] {
        let closed = limit.passive_limit_closed_form(direction).unwrap();
        let integrated = limit.limit_n_s(direction, BaseMotion::Pinned).unwrap();
        assert!(
            (closed - integrated).abs() < 0.01 * integrated,
            "{direction}°: closed form {closed} N s, integrator {integrated} N s"
        );
        // Rolling on round wheels moves the contact outwards: more stable.
        let rolling_limit = rolling.limit_n_s(direction, BaseMotion::Pinned).unwrap();
        assert!(
            rolling_limit > integrated,
            "{direction}°: {rolling_limit} vs {integrated}"
        );
    }
}

#[test]
fn held_wheels_hold_the_pivot_on_the_edges() {
    // The traction the held wheels need stays below their limit: Held = Pinned.
    let limit = pepper(&RecoveryLimitSettings::default());
    for direction in [0.0, 45.0, 90.0, 135.0] {
        let held = limit.limit_n_s(direction, BaseMotion::Held).unwrap();
        let pinned = limit.limit_n_s(direction, BaseMotion::Pinned).unwrap();
        assert_eq!(held, pinned, "{direction}°");
    }
}

#[test]
fn just_below_the_passive_limit_the_robot_lands_and_just_above_it_falls() {
    let limit = pepper(&RecoveryLimitSettings::default());
    let j = limit.limit_n_s(0.0, BaseMotion::Held).unwrap();
    let below = limit.simulate(0.0, 0.98 * j, BaseMotion::Held).unwrap();
    let above = limit.simulate(0.0, 1.02 * j, BaseMotion::Held).unwrap();
    assert!(
        below.recovered && below.lifted && below.landing_s.is_some(),
        "{below:?}"
    );
    assert!(below.max_tilt_rad > 0.1, "{below:?}");
    assert!(!above.recovered && above.max_tilt_rad >= 0.43, "{above:?}");
}

#[test]
fn base_motion_raises_the_limit_and_the_leg_raises_it_further() {
    let limit = pepper(&RecoveryLimitSettings::default());
    for direction in [0.0, 90.0, 135.0] {
        let passive = limit.limit_n_s(direction, BaseMotion::Held).unwrap();
        let base = limit.limit_n_s(direction, BaseMotion::Extreme).unwrap();
        let leg = limit
            .limit_n_s(direction, BaseMotion::ExtremeWithLeg)
            .unwrap();
        assert!(base > 1.3 * passive, "{direction}°: {base} vs {passive}");
        assert!(leg >= base, "{direction}°: {leg} vs {base}");
    }
}

#[test]
fn more_wheel_torque_never_lowers_the_limit_and_raises_it_where_the_torque_binds() {
    let limit_at = |torque: f64| {
        pepper(&RecoveryLimitSettings {
            wheel_torque_n_m: torque,
            ..RecoveryLimitSettings::default()
        })
        .limit_n_s(0.0, BaseMotion::Extreme)
        .unwrap()
    };
    let (weak, medium, nominal, strong) =
        (limit_at(0.3), limit_at(0.6), limit_at(3.25), limit_at(6.0));
    assert!(
        weak < medium && medium <= nominal && nominal <= strong,
        "{weak} {medium} {nominal} {strong}"
    );
}

#[test]
fn a_higher_push_lowers_the_limit() {
    let limit_at = |height: f64, motion: BaseMotion| {
        pepper(&RecoveryLimitSettings {
            push_height_m: height,
            ..RecoveryLimitSettings::default()
        })
        .limit_n_s(90.0, motion)
        .unwrap()
    };
    for motion in [BaseMotion::Held, BaseMotion::Extreme] {
        let (low, nominal, high) = (
            limit_at(0.7, motion),
            limit_at(0.9, motion),
            limit_at(1.1, motion),
        );
        assert!(
            low > nominal && nominal > high,
            "{motion:?}: {low} {nominal} {high}"
        );
    }
}

#[test]
fn mirrored_directions_have_the_same_limit() {
    let limit = pepper(&RecoveryLimitSettings::default());
    let tolerance = 2.0 * limit.settings().impulse_tolerance_n_s;
    for (left, right) in [(45.0, 315.0), (90.0, 270.0), (135.0, 225.0)] {
        for motion in [BaseMotion::Held, BaseMotion::Extreme] {
            let a = limit.limit_n_s(left, motion).unwrap();
            let b = limit.limit_n_s(right, motion).unwrap();
            assert!(
                (a - b).abs() <= tolerance,
                "{left}° {a} vs {right}° {b} ({motion:?})"
            );
        }
    }
}

#[test]
fn invalid_settings_name_their_key() {
    let robot = RobotModel::pepper().unwrap();
    let cases: [(&str, RecoveryLimitSettings); 5] = [
        (
            "recovery_limit.push_height_m",
            RecoveryLimitSettings {
                push_height_m: -0.9,
                ..Default::default()
            },
        ),
        (
            "recovery_limit.step_s",
            RecoveryLimitSettings {
                step_s: 0.5,
                ..Default::default()
            },
        ),
        (
            "recovery_limit.wheel_torque_n_m",
            RecoveryLimitSettings {
                wheel_torque_n_m: f64::NAN,
                ..Default::default()
            },
        ),
        (
            "recovery_limit.fall_tilt_rad",
            RecoveryLimitSettings {
                fall_tilt_rad: 2.0,
                ..Default::default()
            },
        ),
        (
            "recovery_limit.horizon_s",
            RecoveryLimitSettings {
                horizon_s: 0.1,
                ..Default::default()
            },
        ),
    ];
    for (key, settings) in cases {
        match RecoveryLimit::new(&robot, &settings) {
            Err(ModelError::ConfigValue { key: k, .. }) => assert_eq!(k, key),
            other => panic!("{key}: {other:?}"),
        }
    }
}

#[test]
fn nan_inputs_are_typed_errors() {
    let limit = pepper(&RecoveryLimitSettings::default());
    assert!(matches!(
        limit.tip_axis(f64::NAN),
        Err(ModelError::NotFinite { .. })
    ));
    assert!(matches!(
        limit.limit_n_s(f64::INFINITY, BaseMotion::Extreme),
        Err(ModelError::NotFinite { .. })
    ));
    assert!(matches!(
        limit.simulate(0.0, f64::NAN, BaseMotion::Held),
        Err(ModelError::NotFinite { .. })
    ));
    assert!(matches!(
        limit.passive_limit_closed_form(f64::NAN),
        Err(ModelError::NotFinite { .. })
    ));
}

#[test]
fn settings_reject_unknown_keys_and_default_missing_ones() {
    let parsed: RecoveryLimitSettings = toml::from_str("push_height_m = 1.0").unwrap();
    assert_eq!(parsed.push_height_m, 1.0);
    assert_eq!(
        parsed.push_duration_s,
        RecoveryLimitSettings::default().push_duration_s
    );
    assert!(toml::from_str::<RecoveryLimitSettings>("push_height = 1.0").is_err());
}

#[test]
fn weaker_or_later_base_motions_never_recover_above_the_extreme_limit() {
    // A family of other admissible motions: a lower acceleration, a later start.
    let limit = pepper(&RecoveryLimitSettings::default());
    for direction in [0.0, 90.0] {
        let j = limit.limit_n_s(direction, BaseMotion::Extreme).unwrap() + 0.05;
        for fraction in [0.25, 0.5, 0.75, 1.0] {
            for delay in [0.0, 0.05, 0.1] {
                let other = pepper(&RecoveryLimitSettings {
                    base_acceleration_m_s2: fraction * 4.0,
                    reaction_delay_s: delay,
                    ..RecoveryLimitSettings::default()
                });
                let run = other.simulate(direction, j, BaseMotion::Extreme).unwrap();
                assert!(
                    !run.recovered,
                    "{direction}° {fraction} × 4 m/s² after {delay} s: {run:?}"
                );
            }
        }
    }
}

#[test]
fn the_table_holds_the_eight_directions_in_order() {
    let limit = pepper(&RecoveryLimitSettings::default());
    let table = limit.table().unwrap();
    assert_eq!(table.len(), 8);
    for (row, direction) in table.iter().zip(table_directions_deg()) {
        assert_eq!(row.direction_deg, direction);
        assert!(
            row.passive_n_s <= row.base_motion_n_s && row.base_motion_n_s <= row.base_and_leg_n_s,
            "{row:?}"
        );
    }
    assert_eq!(table[1], limit.direction_limit(45.0).unwrap());
}

#[test]
fn an_oblique_push_at_its_limit_would_also_lift_the_second_wheel() {
    // The push's component along the edge loads one grounded wheel: at 45°
    // the CoP of the two reaches the front-left wheel, along the normal it
    // stays between them (the simulator stands 16 % more at 45°, 0.5 % less forward).
    let limit = pepper(&RecoveryLimitSettings::default());
    let margin = |direction: f64| {
        let j = limit.limit_n_s(direction, BaseMotion::Held).unwrap();
        limit
            .simulate(direction, j, BaseMotion::Held)
            .unwrap()
            .min_edge_cop_margin_m
    };
    assert!(margin(0.0) > 0.1, "{}", margin(0.0));
    assert!(margin(135.0) > 0.05, "{}", margin(135.0));
    assert!(margin(45.0) < 0.0, "{}", margin(45.0));
    assert_eq!(margin(180.0), f64::INFINITY);
}
