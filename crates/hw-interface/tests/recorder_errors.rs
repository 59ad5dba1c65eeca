//! A failing sink never interrupts control: the recorder keeps delivering
//! frames, remembers the first error (naming the message and channel), and
//! `finish` returns it.

mod common;

use std::io::{self, Cursor, Seek, SeekFrom, Write};

use common::{FakeDriver, awkward_frames, command_for};
use omnimpc_hw_interface::RobotDriver;
use omnimpc_hw_interface::log::{LogError, McapLogWriter, McapRecorder};

/// A sink that accepts `limit` bytes, then fails every write (a full disk).
#[derive(Debug)]
struct FullDisk {
    inner: Cursor<Vec<u8>>,
    limit: u64,
    fail_flush: bool,
}

impl Write for FullDisk {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if self.inner.position() + buf.len() as u64 > self.limit {
            return Err(io::Error::other("disk full"));
        }
        self.inner.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        if self.fail_flush {
            Err(io::Error::other("flush refused"))
        } else {
            Ok(())
        }
    }
}

impl Seek for FullDisk {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.inner.seek(pos)
    }
}

#[test]
fn a_full_disk_stops_recording_but_not_the_robot() {
    let frames = awkward_frames(50, 10_000_000);
    let sink = FullDisk {
        inner: Cursor::new(Vec::new()),
        limit: 12_000,
        fail_flush: false,
    };
    let mut rec = McapRecorder::new(
        FakeDriver::new(frames.clone(), 10_000_000),
        sink,
        "full.mcap",
    )
    .unwrap();
    let mut delivered = 0;
    while let Ok(s) = rec.read_sensors() {
        assert_eq!(s, frames[delivered]);
        rec.write_commands(&command_for(&s)).unwrap();
        delivered += 1;
    }
    assert_eq!(delivered, 50);
    assert_eq!(rec.driver().received.len(), 50);
    let text = rec
        .log_error()
        .expect("the write failure must be kept")
        .to_string();
    assert!(text.starts_with("full.mcap: writing message "), "{text}");
    assert!(
        text.contains("/sensors") || text.contains("/commands"),
        "{text}"
    );
    let err = rec.finish().unwrap_err();
    assert!(matches!(err, LogError::Write { .. }), "{err}");
}

#[test]
fn a_failing_header_write_or_flush_is_an_error() {
    let sink = FullDisk {
        inner: Cursor::new(Vec::new()),
        limit: 4,
        fail_flush: false,
    };
    let err = McapLogWriter::new(sink, "tiny.mcap", None).unwrap_err();
    assert!(
        err.to_string()
            .starts_with("tiny.mcap: writing header failed"),
        "{err}"
    );

    let sink = FullDisk {
        inner: Cursor::new(Vec::new()),
        limit: u64::MAX,
        fail_flush: true,
    };
    let log = McapLogWriter::new(sink, "flush.mcap", None).unwrap();
    // The mcap writer flushes while finishing, so the failure surfaces as a
    // Write (of the summary) or as a Flush; either way the OS error is named.
    let err = log.finish().unwrap_err();
    assert!(
        matches!(err, LogError::Write { .. } | LogError::Flush { .. }),
        "{err}"
    );
    let text = err.to_string();
    assert!(
        text.starts_with("flush.mcap: ") && text.contains("flush refused"),
        "{text}"
    );
}

#[test]
fn a_handle_from_another_writer_is_refused() {
    let mut a = McapLogWriter::new(Cursor::new(Vec::new()), "a", None).unwrap();
    let mut b = McapLogWriter::new(Cursor::new(Vec::new()), "b", None).unwrap();
    let h = a.register_channel("/diag", "x.Diag.v1", "{}").unwrap();
    let err = b.write_message(h, 0, &1.0).unwrap_err();
    assert!(
        matches!(err, LogError::UnknownChannelHandle { .. }),
        "{err}"
    );
    a.write_message(h, 0, &1.0).unwrap();
}
