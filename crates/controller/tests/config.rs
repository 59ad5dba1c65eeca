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

#[test]
fn the_model_and_mpc_tables_reject_typos_and_wrong_types() {
    let e = Config::from_toml_str("[horizon]\nstepz = 16\n", "typo.toml").expect_err("typo");
    assert!(matches!(e, ControllerError::ConfigParse { .. }));
    let text = e.to_string();
    assert!(
        text.contains("typo.toml") && text.contains("stepz"),
        "{text}"
    );
    let e =
        Config::from_toml_str("[horizon]\nsteps = \"sixteen\"\n", "type.toml").expect_err("type");
    let text = e.to_string();
    assert!(
        text.contains("type.toml") && text.contains("steps"),
        "{text}"
    );
    // A negative horizon length is not even a valid unsigned integer: a parse error naming the key.
    let e = Config::from_toml_str("[horizon]\nsteps = -3\n", "negative.toml").expect_err("neg");
    assert!(
        e.to_string().contains("steps") && e.to_string().contains("negative.toml"),
        "{e}"
    );
    // No `[mpc]` table: the MPC's settings are the three top-level tables.
    assert!(Config::from_toml_str("[mpc]\n", "mpc.toml").is_err());
}

#[test]
fn values_out_of_range_name_the_key_and_keep_the_layer_error() {
    use omnimpc_model::ModelError;
    use omnimpc_qp_formulation::FormulationError;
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
    ] {
        let e = Config::from_toml_str(text, "range.toml").expect_err(text);
        match e.cause() {
            ControllerError::InvalidSettings(FormulationError::Setting { key: k, .. }) => {
                assert_eq!(k, key, "{text}")
            }
            other => panic!("{text}: expected a formulation setting error, got {other:?}"),
        }
        assert!(
            e.to_string()
                .starts_with(&format!("range.toml: config key `{key}` = ")),
            "{e}"
        );
    }
    for (text, key) in [
        (
            "[support]\nedge_margins_m = [0.02, -0.01, 0.02]\n",
            "support.edge_margins_m[1]",
        ),
        ("[robot]\nwheel_radius_m = nan\n", "robot.wheel_radius_m"),
    ] {
        let e = Config::from_toml_str(text, "range.toml").expect_err(text);
        assert!(e.to_string().starts_with("range.toml: "), "{e}");
        match e.cause() {
            ControllerError::Model(ModelError::ConfigValue { key: k, .. }) => {
                assert_eq!(k, key, "{text}")
            }
            other => panic!("{text}: expected a model setting error, got {other:?}"),
        }
    }
    let e = Config::from_toml_str(
        "[observer]\nupper_body_position_feedback = 0.0\n",
        "obs.toml",
    )
    .expect_err("range");
    assert!(matches!(e.cause(), ControllerError::Observer(_)), "{e:?}");
    assert!(
        e.to_string().starts_with("obs.toml: config key `observer`"),
        "{e}"
    );
    assert!(std::error::Error::source(e.cause()).is_some());
}

#[test]
fn defaults_round_trip_through_toml() {
    let config = Config::default();
    let text = toml::to_string(&config).expect("serialize");
    let tables: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with('[') && !l.contains('.'))
        .collect();
    assert_eq!(
        tables,
        [
            "[robot]",
            "[horizon]",
            "[limits]",
            "[weights]",
            "[support]",
            "[observer]",
            "[solver]",
            "[safety]",
            "[supervisor]"
        ]
    );
    let back = Config::from_toml_str(&text, "<round trip>").expect("parse");
    assert_eq!(back, config);
    let partial = Config::from_toml_str("[horizon]\nsteps = 20\n", "n20.toml").expect("partial");
    assert_eq!(partial.mpc.horizon.steps, 20);
    assert_eq!(partial.mpc.horizon.sampling_period_s, 0.1);
}

/// Every key of data/pepper.toml left out alone (its table kept) must take
/// the same default: a table present with a key missing takes the default of
/// that table's own struct, which the whole-file test above cannot see (the
/// file writes every key out).
#[test]
fn each_key_of_data_pepper_toml_left_out_takes_the_same_default() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.toml");
    let text = std::fs::read_to_string(path).expect("data/pepper.toml");
    let full: toml::Table = text.parse().expect("data/pepper.toml is TOML");
    let mut keys = Vec::new();
    fn collect(table: &toml::Table, prefix: &[String], out: &mut Vec<Vec<String>>) {
        for (k, v) in table {
            let mut path = prefix.to_vec();
            path.push(k.clone());
            match v {
                toml::Value::Table(t) => collect(t, &path, out),
                _ => out.push(path),
            }
        }
    }
    collect(&full, &[], &mut keys);
    assert!(keys.len() > 50, "{} keys", keys.len());
    let mut differ = Vec::new();
    for key in &keys {
        let mut table = full.clone();
        let mut t = &mut table;
        for part in &key[..key.len() - 1] {
            t = t
                .get_mut(part)
                .and_then(|v| v.as_table_mut())
                .expect("table");
        }
        t.remove(&key[key.len() - 1]);
        let name = key.join(".");
        let text = toml::to_string(&table).expect("serialize");
        let config = Config::from_toml_str(&text, &name).expect("valid without the key");
        if config != Config::default() {
            differ.push(name);
        }
    }
    assert!(
        differ.is_empty(),
        "left out, these keys take another default: {differ:?}"
    );
}

#[test]
fn a_partial_active_set_table_keeps_the_controller_defaults_and_refuses_typos() {
    let config = Config::from_toml_str("[solver.active_set]\nprimal_tolerance = 1e-8\n", "p.toml")
        .expect("valid");
    assert_eq!(config.solver.active_set.max_iterations, 5000);
    assert_eq!(config.solver.active_set.primal_tolerance, 1e-8);
    let e = Config::from_toml_str("[solver.active_set]\nmax_iteration = 10\n", "typo.toml")
        .expect_err("unknown key");
    let text = e.to_string();
    assert!(
        text.contains("typo.toml") && text.contains("max_iteration"),
        "{text}"
    );
    let e = Config::from_toml_str("[solver.active_set]\nmax_iterations = \"x\"\n", "type.toml")
        .expect_err("wrong type");
    assert!(e.to_string().contains("type.toml"), "{e}");
}
