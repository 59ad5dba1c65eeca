//! The arms' gesture as a known disturbance, on the simulator: told ahead,
//! the controller keeps every wheel down and a larger true CoP margin than
//! when the gesture is unknown; a run with arm offsets records them and
//! replays bit for bit.

use omnimpc_hw_interface::log::{
    ARM_OFFSET_JSON_SCHEMA, ARM_OFFSET_TOPIC, ArmOffsetMessage, read_log_file,
};
use omnimpc_testbench::arms::{arms_experiment, forward_gesture_cop_shift, run_arms_case};
use omnimpc_testbench::closed_loop::CourseRun;
use omnimpc_testbench::replay::replay;

#[test]
fn told_the_gesture_the_controller_keeps_a_larger_cop_margin() {
    let base = CourseRun::default();
    let runs = arms_experiment(&base).expect("runs");
    let (none, unknown, told) = (&runs[0].summary, &runs[1].summary, &runs[2].summary);
    // The CoP shift the forward gesture causes at its peak (the two-mass
    // CoP of docs/math.md §4 with the upper body offset by share * A and
    // its acceleration share * A w^2 / 2 at mid-period): what it takes from
    // the margin when nothing compensates it.
    let (shift, d) = forward_gesture_cop_shift(&base).expect("shift");
    assert!(shift > 0.04, "{shift}");
    // unknown, the gesture takes the margin and more: a wheel lifts
    assert!(unknown.min_cop_margin_m < none.min_cop_margin_m - 0.5 * shift);
    assert!(unknown.cycles_with_a_wheel_lifted > 0);
    // told, every wheel stays down and the margin is larger
    assert_eq!(told.cycles_with_a_wheel_lifted, 0);
    assert!(
        told.min_cop_margin_m > unknown.min_cop_margin_m,
        "{} vs {}",
        told.min_cop_margin_m,
        unknown.min_cop_margin_m
    );
    assert!(told.max_tilt_deg < 0.5 * unknown.max_tilt_deg);
    assert!(!told.fallen && !unknown.fallen);
    // the same course, tracked as well (within 20 % of the unknown case's error)
    assert!(told.tracking_rms_m_s < 1.2 * unknown.tracking_rms_m_s);
    assert!(
        runs[2].max_told_offset_m > 0.9 * d,
        "{}",
        runs[2].max_told_offset_m
    );
}

#[test]
fn a_run_with_arm_offsets_records_them_and_replays_bit_for_bit() {
    let dir = std::env::temp_dir().join(format!("omnimpc-arms-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let log = dir.join("arms.mcap");
    run_arms_case(&CourseRun::default(), true, true, Some(&log)).expect("recorded run");
    let recorded = read_log_file(&log).expect("log").log;
    let offsets: Vec<ArmOffsetMessage> = recorded
        .messages_on(ARM_OFFSET_TOPIC)
        .map(|m| serde_json::from_slice(&m.data).expect("arm offset"))
        .collect();
    assert!(offsets.len() > 900, "{}", offsets.len());
    assert!(
        offsets
            .iter()
            .any(|m| m.offsets_m.iter().any(|d| d[0] > 0.05))
    );
    // the channel's schema is the one docs/log-format.md documents
    let doc = include_str!("../../../docs/log-format.md");
    let schema: serde_json::Value = serde_json::from_str(ARM_OFFSET_JSON_SCHEMA).expect("schema");
    let documented = doc.split("```json\n").skip(1).any(|block| {
        let end = block.find("```").unwrap_or(block.len());
        serde_json::from_str::<serde_json::Value>(block[..end].trim()).is_ok_and(|v| v == schema)
    });
    assert!(
        documented,
        "{ARM_OFFSET_JSON_SCHEMA} is not in docs/log-format.md"
    );
    let summary = replay(&log, None, None).expect("replay");
    assert!(summary.bit_identical, "{summary:?}");
    std::fs::remove_dir_all(&dir).ok();
}
