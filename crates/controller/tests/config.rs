//! The whole configuration file.

use omnimpc_controller::{Config, ControllerError};

#[test]
fn data_pepper_toml_holds_exactly_the_defaults() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.toml");
    let config = Config::from_toml_file(path).expect("data/pepper.toml");
    assert_eq!(config, Config::default());
}

#[test]
fn unknown_keys_and_bad_values_name_the_key() {
    let e =
        Config::from_toml_str("[observer]\nalpha = 0.3\n", "typo.toml").expect_err("unknown key");
    assert!(matches!(e, ControllerError::ConfigParse { .. }));
    assert!(
        e.to_string().contains("typo.toml") && e.to_string().contains("alpha"),
        "{e}"
    );
    let e = Config::from_toml_str("[safety]\nstop_deceleration_m_s2 = -1.0\n", "neg.toml")
        .expect_err("range");
    assert!(
        e.to_string().contains("safety.stop_deceleration_m_s2"),
        "{e}"
    );
    let e = Config::from_toml_str("[solver]\nbackend = \"simplex\"\n", "backend.toml")
        .expect_err("variant");
    assert!(e.to_string().contains("backend"), "{e}");
    let e = Config::from_toml_str(
        "[observer]\nupper_body_position_feedback = 0.0\n",
        "obs.toml",
    )
    .expect_err("range");
    assert!(e.to_string().contains("observer"), "{e}");
}
