//! The TOML configuration.

use omnimpc_model::ControllerConfig;

#[test]
fn data_pepper_toml_holds_exactly_the_model_defaults() {
    // data/pepper.toml is the whole controller's file; the model's sections
    // are these five (the controller crate checks the rest).
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.toml");
    let text = std::fs::read_to_string(path).expect("data/pepper.toml");
    let mut table: toml::Table = toml::from_str(&text).expect("TOML");
    table.retain(|key, _| matches!(key, "robot" | "horizon" | "limits" | "weights" | "support"));
    let config =
        ControllerConfig::from_toml_str(&toml::to_string(&table).expect("re-serialize"), path)
            .expect("model sections");
    assert_eq!(config, ControllerConfig::default());
}

#[test]
fn defaults_round_trip_through_toml() {
    let config = ControllerConfig::default();
    let text = config.to_toml_string().expect("serialize");
    let back = ControllerConfig::from_toml_str(&text, "<round trip>").expect("parse");
    assert_eq!(back, config);
}

#[test]
fn empty_file_gives_the_defaults_and_partial_files_override_one_key() {
    assert_eq!(
        ControllerConfig::from_toml_str("", "empty.toml").expect("empty"),
        ControllerConfig::default()
    );
    let c =
        ControllerConfig::from_toml_str("[horizon]\nsteps = 20\n", "n20.toml").expect("partial");
    assert_eq!(c.horizon.steps, 20);
    assert_eq!(c.horizon.sampling_period_s, 0.1);
}
