//! `docs/log-format.md` documents every channel and metadata record a
//! recorded run holds: the diagnostics schema written is the documented one,
//! and a recorded run holds exactly the documented topics and records.

use omnimpc_controller::{Config, Course, DIAGNOSTICS_SCHEMA_NAME, diagnostics_json_schema};
use omnimpc_hw_interface::log::{
    CONFIG_METADATA_NAME, DIAGNOSTICS_TOPIC, LOG_METADATA_NAME, REFERENCE_SCHEMA_NAME,
    REFERENCE_TOPIC, read_log_file,
};
use omnimpc_sim::SimSettings;
use omnimpc_testbench::closed_loop::{CourseRun, run_course};
use serde_json::Value;

fn doc() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/log-format.md");
    std::fs::read_to_string(path).unwrap()
}

fn json_blocks(text: &str) -> Vec<Value> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find("```json\n") {
        let body = &rest[start + 8..];
        let end = body.find("```").unwrap();
        out.push(serde_json::from_str(body[..end].trim()).unwrap());
        rest = &body[end + 3..];
    }
    out
}

#[test]
fn the_documented_diagnostics_schema_is_the_written_one() {
    let text = doc();
    let written: Value = serde_json::from_str(&diagnostics_json_schema()).unwrap();
    assert!(
        json_blocks(&text).contains(&written),
        "the diagnostics schema {DIAGNOSTICS_SCHEMA_NAME} written is not in docs/log-format.md"
    );
    let row = format!("| `{DIAGNOSTICS_TOPIC}` | `{DIAGNOSTICS_SCHEMA_NAME}` |");
    assert!(text.contains(&row), "no channel row {row:?}");
    assert!(text.contains(&format!("### `{DIAGNOSTICS_SCHEMA_NAME}`")));
}

#[test]
fn a_recorded_run_holds_the_documented_topics_and_records() {
    let dir = std::env::temp_dir().join(format!("omnimpc-doc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.mcap");
    let run = CourseRun {
        config: Config::default(),
        sim: SimSettings::default(),
        course: Course::step(0.2, 0.0, 0.05, 0.1),
    };
    run_course(&run, Some(&path)).unwrap();
    let log = read_log_file(&path).unwrap().into_result().unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let mut topics: Vec<(&str, &str)> = log
        .other_messages
        .iter()
        .map(|m| (m.topic.as_str(), m.schema_name.as_str()))
        .collect();
    topics.dedup();
    topics.sort();
    topics.dedup();
    assert_eq!(
        topics,
        vec![
            (DIAGNOSTICS_TOPIC, DIAGNOSTICS_SCHEMA_NAME),
            (REFERENCE_TOPIC, REFERENCE_SCHEMA_NAME),
        ]
    );
    let records: Vec<&str> = log.metadata.keys().map(String::as_str).collect();
    assert_eq!(records, vec![CONFIG_METADATA_NAME, LOG_METADATA_NAME]);
    let text = doc();
    for (topic, _) in &topics {
        assert!(
            text.contains(&format!("| `{topic}` |")),
            "{topic} undocumented"
        );
    }
    for name in records {
        assert!(text.contains(&format!("`{name}`")), "{name} undocumented");
    }
    assert_eq!(log.sensor_frames.len(), 10);
    assert_eq!(log.messages_on(REFERENCE_TOPIC).count(), 10);
}
