//! Bad input gives a typed error naming the file and what is wrong, never a panic.

use omnimpc_model::{
    ControllerConfig, ModelError, PEPPER_URDF, RobotDescription, RobotModel, RobotSettings,
    SupportSettings,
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
fn toml_with_an_unknown_key() {
    let e = ControllerConfig::from_toml_str("[horizon]\nstepz = 16\n", "typo.toml")
        .expect_err("must fail");
    let text = e.to_string();
    assert!(matches!(e, ModelError::ConfigParse { .. }));
    assert!(
        text.contains("typo.toml") && text.contains("stepz"),
        "{text}"
    );
}

#[test]
fn toml_with_a_value_of_the_wrong_type() {
    let e = ControllerConfig::from_toml_str("[horizon]\nsteps = \"sixteen\"\n", "type.toml")
        .expect_err("must fail");
    let text = e.to_string();
    assert!(
        text.contains("type.toml") && text.contains("steps"),
        "{text}"
    );
}

#[test]
fn toml_with_values_out_of_range() {
    for (text, key) in [
        (
            "[horizon]\nsampling_period_s = -0.1\n",
            "horizon.sampling_period_s",
        ),
        ("[horizon]\nsteps = 0\n", "horizon.steps"),
        (
            "[limits]\nbase_velocity_m_s = -1.0\n",
            "limits.base_velocity_m_s",
        ),
        ("[weights]\njerk = 0.0\n", "weights.jerk"),
        (
            "[support]\nedge_margins_m = [0.02, -0.01, 0.02]\n",
            "support.edge_margins_m[1]",
        ),
        ("[robot]\nwheel_radius_m = nan\n", "robot.wheel_radius_m"),
    ] {
        let e = ControllerConfig::from_toml_str(text, "range.toml").expect_err(text);
        match &e {
            ModelError::ConfigValue { key: k, .. } => assert_eq!(k, key, "{text}"),
            other => panic!("{text}: expected ConfigValue, got {other:?}"),
        }
    }
    // A negative horizon length is not even a valid unsigned integer: a parse error naming the key.
    let e = ControllerConfig::from_toml_str("[horizon]\nsteps = -3\n", "negative.toml")
        .expect_err("must fail");
    assert!(
        e.to_string().contains("steps") && e.to_string().contains("negative.toml"),
        "{e}"
    );
}

#[test]
fn margins_larger_than_the_triangle_are_rejected_when_the_model_is_built() {
    let config = ControllerConfig::from_toml_str(
        "[support]\nedge_margins_m = [0.15, 0.15, 0.15]\n",
        "big.toml",
    )
    .expect("in the per-key range");
    let e = RobotModel::from_config(&config).expect_err("no room left");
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
