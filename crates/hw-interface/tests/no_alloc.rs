//! The per-cycle path allocates nothing: recording a cycle (into a sink with
//! room) and replaying a cycle. Counted with `omnimpc-alloc-counter` (this thread only).

mod common;

use std::io::Cursor;

use common::{FakeDriver, awkward_frames, command_for};
use omnimpc_alloc_counter::count_allocations;
use omnimpc_hw_interface::RobotDriver;
use omnimpc_hw_interface::log::{McapRecorder, McapReplay};

omnimpc_alloc_counter::install!();

#[test]
fn recording_and_replaying_a_cycle_do_not_allocate() {
    const PERIOD_NS: u64 = 10_000_000;
    let frames = awkward_frames(200, PERIOD_NS);
    let mut driver = FakeDriver::new(frames, PERIOD_NS);
    driver.received.reserve(200);
    let sink = Cursor::new(Vec::with_capacity(1 << 20));
    let mut rec = McapRecorder::new(driver, sink, "alloc").unwrap();
    // Warm-up: the mcap crate batches data-section CRC input in a 32 KiB
    // buffer that grows (a few allocations) during the first 32 KiB written,
    // about 50 cycles here; after that it is reused.
    for _ in 0..100 {
        let s = rec.read_sensors().unwrap();
        rec.write_commands(&command_for(&s)).unwrap();
    }
    let ((), during_recording) = count_allocations(|| {
        for _ in 0..95 {
            let s = rec.read_sensors().unwrap();
            rec.write_commands(&command_for(&s)).unwrap();
        }
    });
    assert!(rec.log_error().is_none());
    let bytes = rec.finish().unwrap().into_inner();
    assert!(
        bytes.capacity() == 1 << 20,
        "the sink had to grow; the test sink is too small"
    );
    // The warm-up really passed the 32 KiB batch size (100 of 195 cycles).
    assert!(bytes.len() * 100 / 195 > 40 * 1024, "{} bytes", bytes.len());

    let mut replay = McapReplay::from_bytes(&bytes, "alloc").unwrap();
    let ((), during_replay) = count_allocations(|| {
        for _ in 0..195 {
            let s = replay.read_sensors().unwrap();
            replay.write_commands(&command_for(&s)).unwrap();
        }
    });
    assert_eq!(
        during_recording, 0,
        "recording allocated {during_recording} times in 95 cycles"
    );
    assert_eq!(
        during_replay, 0,
        "replay allocated {during_replay} times in 195 cycles"
    );
}
