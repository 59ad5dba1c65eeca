//! The previewed reference on the simulator: the stop at a marked point and
//! the announced turn track the reference as given better with the preview
//! than without, near the preview floor; a previewed run records its
//! preview and replays bit for bit.

use omnimpc_controller::Course;
use omnimpc_hw_interface::log::{REFERENCE_TOPIC, ReferenceMessage, read_log_file};
use omnimpc_testbench::closed_loop::CourseRun;
use omnimpc_testbench::preview::{preview_experiment, run_preview_case, stop_course};
use omnimpc_testbench::replay::replay;

#[test]
fn the_preview_lowers_the_tracking_error_of_a_stop_and_a_turn() {
    let runs = preview_experiment(&CourseRun::default()).expect("runs");
    for pair in runs.chunks(2) {
        let (plain, previewed) = (&pair[0], &pair[1]);
        assert!(!plain.previewed && previewed.previewed);
        let (a, b) = (&plain.summary, &previewed.summary);
        let name = plain.course;
        // at least a third lower, and within 1.3x of the preview floor
        assert!(
            b.raw_tracking_rms_m_s < 0.67 * a.raw_tracking_rms_m_s,
            "{name}: {} vs {}",
            b.raw_tracking_rms_m_s,
            a.raw_tracking_rms_m_s
        );
        assert!(
            b.raw_tracking_rms_m_s < 1.3 * previewed.preview_floor_rms_m_s,
            "{name}: {} vs floor {}",
            b.raw_tracking_rms_m_s,
            previewed.preview_floor_rms_m_s
        );
        // the floor knowing the reference is below the causal one
        assert!(previewed.preview_floor_rms_m_s < 0.7 * b.floor_rms_m_s);
        assert!(b.min_cop_margin_m > 0.02, "{name}: {}", b.min_cop_margin_m);
        assert_eq!(b.wheels_lifted, 0);
        assert!(!b.fallen);
    }
    // the turn's yaw rate: the announced turn starts in time
    let turn = &runs[3].summary;
    assert!(turn.raw_yaw_rate_rms_rad_s < 0.75 * runs[2].summary.raw_yaw_rate_rms_rad_s);
}

#[test]
fn a_previewed_run_records_its_preview_and_replays_bit_for_bit() {
    let dir = std::env::temp_dir().join(format!("omnimpc-preview-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let log = dir.join("previewed.mcap");
    let run = CourseRun {
        course: Course {
            duration_s: 4.0,
            ..stop_course()
        },
        ..CourseRun::default()
    };
    run_preview_case("stop", &run, true, false, Some(&log)).expect("recorded run");
    let recorded = read_log_file(&log).expect("log").log;
    let references: Vec<ReferenceMessage> = recorded
        .messages_on(REFERENCE_TOPIC)
        .map(|m| serde_json::from_slice(&m.data).expect("reference"))
        .collect();
    assert_eq!(references.len(), 400);
    let steps = run.config.mpc.horizon.steps;
    assert!(references.iter().all(|r| r.preview.len() == steps));
    // at 2.9 s the stop at 3.5 s is in the preview: sample 5 (3.5 s) is 0
    let r = &references[290];
    assert_eq!(
        (r.vx_m_s, r.preview[4].vx_m_s, r.preview[5].vx_m_s),
        (0.4, 0.4, 0.0)
    );
    let same = replay(&log, None, None).expect("replay");
    assert_eq!(same.frames, 400);
    assert!(same.bit_identical, "max diff {:?}", same.max_command_diff);
    // (a replay that dropped the preview would give the commands of the
    // run as it comes, far from these: the first test)
    let _ = std::fs::remove_dir_all(&dir);
}
