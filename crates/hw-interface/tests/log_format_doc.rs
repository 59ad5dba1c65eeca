//! `docs/log-format.md` is the contract for other writers: its schemas must
//! be the ones the code writes, and its examples must be messages the code
//! reads and writes back identically.

use omnimpc_hw_interface::log::{
    COMMAND_FRAME_JSON_SCHEMA, COMMAND_FRAME_SCHEMA_NAME, COMMANDS_TOPIC, CONFIG_METADATA_NAME,
    CONFIG_TOML_KEY, DIAGNOSTICS_TOPIC, LOG_METADATA_NAME, REFERENCE_JSON_SCHEMA,
    REFERENCE_SCHEMA_NAME, REFERENCE_TOPIC, ReferenceMessage, SENSOR_FRAME_JSON_SCHEMA,
    SENSOR_FRAME_SCHEMA_NAME, SENSORS_TOPIC, command_frame_json, parse_command_frame_json,
    parse_sensor_frame_json, sensor_frame_json,
};
use serde_json::Value;

fn doc() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/log-format.md");
    std::fs::read_to_string(path).unwrap()
}

/// The ```json blocks of the document, in order.
fn json_blocks(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find("```json\n") {
        let body = &rest[start + 8..];
        let end = body.find("```").unwrap();
        out.push(body[..end].trim().to_owned());
        rest = &body[end + 3..];
    }
    out
}

#[test]
fn documented_schemas_are_the_written_schemas() {
    let blocks: Vec<Value> = json_blocks(&doc())
        .iter()
        .map(|b| serde_json::from_str(b).unwrap())
        .collect();
    for schema in [
        SENSOR_FRAME_JSON_SCHEMA,
        COMMAND_FRAME_JSON_SCHEMA,
        REFERENCE_JSON_SCHEMA,
    ] {
        let v: Value = serde_json::from_str(schema).unwrap();
        assert!(
            blocks.contains(&v),
            "schema {} not in docs/log-format.md",
            v["title"]
        );
    }
}

#[test]
fn documented_examples_parse_and_reencode_identically() {
    let blocks: Vec<String> = json_blocks(&doc())
        .into_iter()
        .filter(|b| !b.contains("$schema"))
        .collect();
    let sensors: Vec<&String> = blocks
        .iter()
        .filter(|b| b.contains("\"wheel_speeds_rad_s\":"))
        .collect();
    let commands: Vec<&String> = blocks
        .iter()
        .filter(|b| b.contains("\"wheel_speed_targets_rad_s\":"))
        .collect();
    assert_eq!(sensors.len(), 1);
    assert_eq!(commands.len(), 1);
    let s = parse_sensor_frame_json(sensors[0]).unwrap();
    assert!(s.imu_gyroscope_rad_s[2].is_nan());
    assert_eq!(s.wheel_speeds_rad_s[0], 0.1 + 0.2);
    assert_eq!(s.wheel_speeds_rad_s[2].to_bits(), 1);
    assert_eq!(&sensor_frame_json(&s), sensors[0]);
    let c = parse_command_frame_json(commands[0]).unwrap();
    assert_eq!(c.timestamp_ns, 12_000_000_000);
    assert_eq!(&command_frame_json(&c), commands[0]);
}

#[test]
fn every_topic_schema_and_metadata_record_is_documented() {
    let text = doc();
    for (topic, schema) in [
        (SENSORS_TOPIC, SENSOR_FRAME_SCHEMA_NAME),
        (COMMANDS_TOPIC, COMMAND_FRAME_SCHEMA_NAME),
        (REFERENCE_TOPIC, REFERENCE_SCHEMA_NAME),
    ] {
        let row = format!("| `{topic}` | `{schema}` |");
        assert!(
            text.contains(&row),
            "no channel row {row:?} in docs/log-format.md"
        );
        assert!(
            text.contains(&format!("### `{schema}`")),
            "no schema section for {schema}"
        );
    }
    assert!(text.contains(&format!("| `{DIAGNOSTICS_TOPIC}` |")));
    for name in [LOG_METADATA_NAME, CONFIG_METADATA_NAME] {
        assert!(
            text.contains(&format!("`{name}`")),
            "metadata {name} undocumented"
        );
    }
    assert!(text.contains(&format!("| `{CONFIG_TOML_KEY}` |")));
}

#[test]
fn documented_reference_example_is_a_reference_message() {
    let blocks = json_blocks(&doc());
    let examples: Vec<&String> = blocks
        .iter()
        .filter(|b| !b.contains("$schema") && !b.contains("\"title\"") && b.contains("\"vx_m_s\":"))
        .collect();
    assert_eq!(examples.len(), 1);
    let r: ReferenceMessage = serde_json::from_str(examples[0]).unwrap();
    assert_eq!(r.timestamp_ns, 12_000_000_000);
    assert_eq!(&serde_json::to_string(&r).unwrap(), examples[0]);
}
