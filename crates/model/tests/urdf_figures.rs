//! The built-in URDF reproduces Pepper's published figures (docs/pepper.md).

use omnimpc_model::{MassModel, RobotModel, RobotSettings, SupportSettings};

fn within(value: f64, expected: f64, relative: f64) -> bool {
    (value - expected).abs() <= relative * expected.abs()
}

#[test]
fn total_mass_and_com_match_pepper() {
    let model = RobotModel::pepper().expect("built-in model");
    assert!(
        within(model.total_mass_kg, 28.68, 0.005),
        "total mass {}",
        model.total_mass_kg
    );
    assert!(
        within(model.com_m[2], 0.4145, 0.01),
        "CoM height {}",
        model.com_m[2]
    );
    assert!(
        (model.com_m[0] - 0.0095).abs() < 1e-3,
        "CoM x {}",
        model.com_m[0]
    );
    assert!(model.com_m[1].abs() < 1e-9);
    // The reduced model keeps the total: same mass and the same CoM height.
    assert!((model.reduced.total_mass_kg() - model.total_mass_kg).abs() < 1e-9);
    assert!((model.reduced.com_height_m() - model.com_m[2]).abs() < 1e-9);
}

#[test]
fn two_mass_model_matches_pepper() {
    let model = RobotModel::pepper().expect("built-in model");
    let base = &model.reduced.masses[0];
    let upper = &model.reduced.masses[1];
    assert!(within(base.mass_kg, 16.342, 0.01), "m_b {}", base.mass_kg);
    assert!(within(base.height_m, 0.1256, 0.01), "h_b {}", base.height_m);
    assert!(within(upper.mass_kg, 12.339, 0.01), "m_c {}", upper.mass_kg);
    assert!(
        within(upper.height_m, 0.797, 0.01),
        "h_c {}",
        upper.height_m
    );
}

#[test]
fn one_mass_model_is_the_whole_robot_at_its_com() {
    let settings = RobotSettings {
        mass_model: MassModel::One,
        ..RobotSettings::default()
    };
    let model = RobotModel::new(&settings, &SupportSettings::default()).expect("one-mass model");
    assert_eq!(model.reduced.len(), 1);
    assert!((model.reduced.masses[0].mass_kg - model.total_mass_kg).abs() < 1e-12);
    assert!((model.reduced.masses[0].height_m - model.com_m[2]).abs() < 1e-12);
}

#[test]
fn custom_partition_splits_the_arms_off_and_keeps_totals() {
    let settings = RobotSettings {
        mass_model: MassModel::Custom,
        mass_groups: vec![omnimpc_model::MassGroup {
            name: "arms".into(),
            links: vec!["LArm".into(), "RArm".into()],
        }],
        ..RobotSettings::default()
    };
    let model = RobotModel::new(&settings, &SupportSettings::default()).expect("three-mass model");
    assert_eq!(model.reduced.len(), 3);
    let arms = &model.reduced.masses[2];
    assert!((arms.mass_kg - 2.0 * 1.5341).abs() < 1e-9);
    // docs/pepper.md: arms' CoM at z = 0.9081 m, x = 0.0898 m in the zero posture.
    assert!((arms.height_m - 0.9081).abs() < 1e-4);
    assert!((arms.reference_position_m[0] - 0.0898).abs() < 1e-4);
    assert!((model.reduced.total_mass_kg() - model.total_mass_kg).abs() < 1e-9);
    assert!((model.reduced.com_height_m() - model.com_m[2]).abs() < 1e-12);
}

#[test]
fn wheel_contacts_angles_and_radius_match_pepper() {
    let model = RobotModel::pepper().expect("built-in model");
    let expected = [
        ("WheelFL", [0.09, 0.155], 59.86, 0.1792, 61.60),
        ("WheelFR", [0.09, -0.155], -59.86, 0.1792, -61.60),
        ("WheelB", [-0.17, 0.0], 180.0, 0.1700, 180.0),
    ];
    for (wheel, (name, xy, theta_deg, d, axle_deg)) in model.wheels.iter().zip(expected) {
        assert_eq!(wheel.name, name);
        assert!(
            (wheel.contact_m[0] - xy[0]).abs() < 1e-9 && (wheel.contact_m[1] - xy[1]).abs() < 1e-9
        );
        let angle_diff = |a: f64, b: f64| {
            let d = (a - b).rem_euclid(360.0);
            d.min(360.0 - d)
        };
        assert!(
            angle_diff(wheel.contact_angle_rad.to_degrees(), theta_deg) < 0.01,
            "{name} theta"
        );
        assert!((wheel.contact_distance_m - d).abs() < 1e-4, "{name} d");
        assert!(
            angle_diff(wheel.axle_yaw_rad.to_degrees(), axle_deg) < 0.01,
            "{name} axle yaw"
        );
    }
    assert!((model.omniwheel.radius_m - 0.070).abs() < 1e-12);
}
