//! The MCAP log reader on arbitrary bytes: never panics, names the damage in
//! readable text, and whatever it kept replays.
#![no_main]

use libfuzzer_sys::fuzz_target;
use omnimpc_fuzz::assert_readable;
use omnimpc_hw_interface::RobotDriver;
use omnimpc_hw_interface::log::{McapReplay, read_log_bytes};

fuzz_target!(|data: &[u8]| {
    let read = read_log_bytes(data, "fuzz.mcap");
    if let Some(e) = &read.error {
        assert_readable(e, "read_log_bytes");
    }
    if let Err(e) = read.log.cycle_period_ns() {
        assert_readable(&e, "cycle_period_ns");
    }
    let kept = read.log.sensor_frames.len();
    match McapReplay::from_log_read(read) {
        Ok(mut replay) => {
            // Every kept frame comes back out of the replay driver.
            for _ in 0..kept {
                let frame = replay.read_sensors().expect("a kept frame replays");
                let command = omnimpc_hw_interface::CommandFrame {
                    timestamp_ns: frame.timestamp_ns,
                    ..Default::default()
                };
                if let Err(e) = replay.write_commands(&command) {
                    assert_readable(&e, "McapReplay::write_commands");
                }
            }
        }
        Err(e) => assert_readable(&e, "McapReplay::from_log_read"),
    }
});
