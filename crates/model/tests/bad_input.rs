//! Bad input gives a typed error naming the file and what is wrong, never a panic.

use omnimpc_model::{
    ModelError, PEPPER_URDF, RobotDescription, RobotModel, RobotSettings, SupportSettings,
};

fn model_from(urdf: &str, name: &str) -> Result<RobotModel, ModelError> {
    let d = RobotDescription::from_urdf_str(urdf, name)?;
    RobotModel::from_description(d, &RobotSettings::default(), &SupportSettings::default())
}

#[test]
fn urdf_that_is_not_xml() {
    let e =
        RobotDescription::from_urdf_str("this is { not xml", "broken.urdf").expect_err("must fail");
    assert!(matches!(e, ModelError::UrdfParse { .. }), "{e:?}");
    assert!(e.to_string().contains("broken.urdf"), "{e}");
}

#[test]
fn urdf_file_that_does_not_exist() {
    let e = RobotDescription::from_urdf_file("/nonexistent/pepper.urdf").expect_err("must fail");
    assert!(matches!(e, ModelError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/pepper.urdf"), "{e}");
}

#[test]
fn urdf_without_the_named_joints() {
    let urdf = PEPPER_URDF.replace("name=\"KneePitch\"", "name=\"Knee\"");
    let e = model_from(&urdf, "renamed.urdf").expect_err("must fail");
    match &e {
        ModelError::Missing {
            source_name,
            kind,
            name,
            ..
        } => {
            assert_eq!(source_name, "renamed.urdf");
            assert_eq!(*kind, "joint");
            assert_eq!(name, "KneePitch");
        }
        other => panic!("expected Missing, got {other:?}"),
    }
    assert!(e.to_string().contains("KneePitch") && e.to_string().contains("renamed.urdf"));
    let no_wheel = PEPPER_URDF.replace("name=\"WheelB\"", "name=\"Back\"");
    let e = model_from(&no_wheel, "nowheel.urdf").expect_err("must fail");
    assert!(
        e.to_string().contains("WheelB") && e.to_string().contains("wheel_joints"),
        "{e}"
    );
}

#[test]
fn link_with_negative_mass() {
    let urdf = PEPPER_URDF.replace("<mass value=\"2.45917\"/>", "<mass value=\"-2.45917\"/>");
    let e = RobotDescription::from_urdf_str(&urdf, "negative.urdf").expect_err("must fail");
    let text = e.to_string();
    assert!(
        text.contains("negative.urdf") && text.contains("Pelvis") && text.contains("mass"),
        "{text}"
    );
}

#[test]
fn joint_pointing_at_a_missing_link() {
    let urdf = PEPPER_URDF.replace("<child link=\"Hip\"/>", "<child link=\"Hips\"/>");
    let e = RobotDescription::from_urdf_str(&urdf, "dangling.urdf").expect_err("must fail");
    assert!(
        e.to_string().contains("Hips") && e.to_string().contains("HipRoll"),
        "{e}"
    );
}

#[test]
fn settings_out_of_range_name_the_key() {
    // The TOML-level checks (unknown keys, wrong types) are the controller's
    // (`omnimpc_controller::Config`, crates/controller/tests/config.rs).
    let support = SupportSettings {
        edge_margins_m: [0.02, -0.01, 0.02],
    };
    let robot = RobotSettings {
        wheel_radius_m: Some(f64::NAN),
        ..RobotSettings::default()
    };
    for (e, key) in [
        (support.validate(), "support.edge_margins_m[1]"),
        (robot.validate(), "robot.wheel_radius_m"),
    ] {
        match e {
            Err(ModelError::ConfigValue { key: k, .. }) => assert_eq!(k, key),
            other => panic!("{key}: expected ConfigValue, got {other:?}"),
        }
    }
}

#[test]
fn margins_larger_than_the_triangle_are_rejected_when_the_model_is_built() {
    let support = SupportSettings {
        edge_margins_m: [0.15, 0.15, 0.15],
    };
    support.validate().expect("in the per-key range");
    let e = RobotModel::new(&RobotSettings::default(), &support).expect_err("no room left");
    assert!(e.to_string().contains("support.edge_margins_m"), "{e}");
}

#[test]
fn garbage_bytes_never_panic() {
    for text in [
        "",
        "<robot/>",
        "<robot name=\"x\"><link name=\"a\"/><link name=\"a\"/></robot>",
        "<<<>>>",
        "\u{0}\u{1}",
    ] {
        let _ = RobotDescription::from_urdf_str(text, "garbage.urdf").and_then(|d| {
            RobotModel::from_description(d, &RobotSettings::default(), &SupportSettings::default())
        });
    }
}
