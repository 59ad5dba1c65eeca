//! The replay loop allocates nothing per frame: the log is decoded before it
//! (into frames, references and the recorded commands) and every buffer the
//! loop fills (step times, QP times, written commands) is reserved for all
//! frames. Counted with `omnimpc-alloc-counter` between two consecutive
//! progress callbacks, i.e. over one frame's read, step, write and meters.

use omnimpc_alloc_counter::thread_allocations;
use omnimpc_controller::{Config, Course};
use omnimpc_sim::SimSettings;
use omnimpc_testbench::closed_loop::{CourseRun, run_course};
use omnimpc_testbench::replay::replay_observed;

omnimpc_alloc_counter::install!();

#[test]
fn replaying_a_frame_allocates_nothing() {
    assert!(omnimpc_alloc_counter::is_counting());
    let dir = std::env::temp_dir().join(format!("omnimpc-replay-alloc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let log = dir.join("course.mcap");
    // accelerating, turning (the yaw plan moves) and stopping
    let run = CourseRun {
        config: Config::default(),
        sim: SimSettings::default(),
        course: Course {
            duration_s: 8.0,
            ..Course::standard()
        },
    };
    run_course(&run, Some(&log)).expect("recorded run");
    let mut last: Option<usize> = None;
    let mut per_frame: Vec<usize> = Vec::with_capacity(1000);
    let summary = replay_observed(&log, None, None, |_, _| {
        let now = thread_allocations();
        if let Some(before) = last {
            per_frame.push(now.wrapping_sub(before));
        }
        // read after the push: its own allocation (none, reserved) is not counted
        last = Some(thread_allocations());
    })
    .expect("replay");
    assert!(summary.bit_identical, "{:?}", summary.max_command_diff);
    assert_eq!(per_frame.len() as u64 + 1, summary.frames);
    let total: usize = per_frame.iter().sum();
    let first = per_frame.iter().position(|&n| n > 0).map(|k| k + 1);
    assert_eq!(
        total, 0,
        "{total} allocation(s) over the frames; the first in frame {first:?} (0-based)"
    );
    std::fs::remove_dir_all(&dir).ok();
}
