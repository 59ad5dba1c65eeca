//! Replay is deterministic: a log recorded by the closed-loop runner (as
//! `cargo xtask demo --out` records it) replays to the recorded commands bit
//! for bit with the same configuration, and differs with another one.

use omnimpc_controller::{Config, Course};
use omnimpc_hw_interface::log::{ChunkCompression, compress_log, read_log_bytes};
use omnimpc_sim::SimSettings;
use omnimpc_testbench::closed_loop::{CourseRun, run_course};
use omnimpc_testbench::replay::replay;

fn temp_path(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("omnimpc-replay-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

#[test]
fn replaying_a_recorded_run_reproduces_its_commands_bit_for_bit() {
    let log = temp_path("course.mcap");
    let course = Course {
        duration_s: 5.0,
        ..Course::standard()
    };
    let run = CourseRun {
        config: Config::default(),
        sim: SimSettings::default(),
        course,
    };
    let summary = run_course(&run, Some(&log)).expect("recorded run");
    assert_eq!(summary.cycles, 500);
    let same = replay(&log, None, None).expect("replay");
    assert_eq!(same.frames, 500);
    assert_eq!(same.config_source, "log metadata");
    assert!(same.bit_identical, "max diff {:?}", same.max_command_diff);
    assert_eq!(same.max_command_diff, Some(0.0));
    assert_eq!(same.modes, vec!["balanced".to_string()]);
    // the set-up (reading the log, building the controller) is timed apart
    // from the loop the real-time factor is over
    assert!(same.setup_s > 0.0 && same.setup_s.is_finite());
    assert!(same.realtime_factor > 0.0 && same.realtime_factor.is_finite());
    // every step is timed: ordered statistics of positive times
    assert!(same.step_time_median_us > 0.0);
    assert!(same.step_time_median_us <= same.step_time_p99_us);
    assert!(same.step_time_p99_us <= same.step_time_max_us && same.step_time_max_us.is_finite());
    // The comparison can fail: another configuration gives other commands.
    let mut other = Config::default();
    other.mpc.weights.cop_centering *= 10.0;
    let different = replay(&log, Some(other), None).expect("replay with another config");
    assert!(!different.bit_identical);
    assert!(different.max_command_diff.is_some_and(|d| d > 1e-6));
    // Writing the recomputed stream gives a log that replays to itself.
    let out = temp_path("recomputed.mcap");
    replay(&log, None, Some(&out)).expect("replay with output");
    let again = replay(&out, Some(Config::default()), None).expect("replay the recomputed log");
    assert_eq!(again.frames, 500);
    // The same run, re-chunked by the mcap crate's writer and compressed with
    // zstd and lz4, replays to the same commands.
    let chunked = rechunk(&std::fs::read(&log).expect("log bytes"));
    for compression in [ChunkCompression::Zstd, ChunkCompression::Lz4] {
        let packed = compress_log(&chunked, "chunked", compression).expect("compress");
        let path = temp_path(&format!("course-{}.mcap", compression.name()));
        std::fs::write(&path, packed).expect("write");
        let r = replay(&path, None, None).expect("replay compressed");
        assert_eq!(r.frames, 500, "{compression:?}");
        assert_eq!(r.config_source, "log metadata");
        assert!(r.bit_identical, "{compression:?}: {:?}", r.max_command_diff);
    }
    let _ = std::fs::remove_dir_all(log.parent().expect("dir"));
}

/// The messages and metadata of `bytes`, written again by the `mcap` crate's
/// writer in uncompressed chunks of about 8 kB (indexed).
fn rechunk(bytes: &[u8]) -> Vec<u8> {
    let read = read_log_bytes(bytes, "course").into_result().expect("read");
    let options = mcap::WriteOptions::new()
        .compression(None)
        .chunk_size(Some(8192));
    let mut writer =
        mcap::Writer::with_options(std::io::Cursor::new(Vec::new()), options).expect("writer");
    for (name, entries) in &read.metadata {
        let record = mcap::records::Metadata {
            name: name.clone(),
            metadata: entries.clone(),
        };
        writer.write_metadata(&record).expect("metadata");
    }
    for message in mcap::MessageStream::new(bytes).expect("stream") {
        writer.write(&message.expect("message")).expect("write");
    }
    writer.finish().expect("finish");
    writer.into_inner().into_inner()
}
