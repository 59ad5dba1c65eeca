//! Helpers shared by the integration tests: a tiny fake driver, awkward
//! frames, and an independent walk over MCAP record framing.
#![allow(dead_code)]

use std::io::Cursor;

use omnimpc_hw_interface::log::McapRecorder;
use omnimpc_hw_interface::{CommandFrame, HwError, RobotDriver, SensorFrame};

/// Plays a fixed list of sensor frames; advances one frame per `write_commands`.
pub struct FakeDriver {
    pub frames: Vec<SensorFrame>,
    pub next: usize,
    pub period_ns: u64,
    pub received: Vec<CommandFrame>,
}

impl FakeDriver {
    pub fn new(frames: Vec<SensorFrame>, period_ns: u64) -> Self {
        Self {
            frames,
            next: 0,
            period_ns,
            received: Vec::new(),
        }
    }
}

impl RobotDriver for FakeDriver {
    fn cycle_period_ns(&self) -> u64 {
        self.period_ns
    }

    fn read_sensors(&mut self) -> Result<SensorFrame, HwError> {
        self.frames
            .get(self.next)
            .copied()
            .ok_or_else(|| HwError::EndOfData("fake driver exhausted".into()))
    }

    fn write_commands(&mut self, commands: &CommandFrame) -> Result<(), HwError> {
        self.received.push(*commands);
        self.next += 1;
        Ok(())
    }
}

/// Values that break naive float printing/parsing.
pub const AWKWARD: [f64; 12] = [
    0.1 + 0.2,
    -0.0,
    5e-324,                                // smallest subnormal
    f64::from_bits(0x000F_FFFF_FFFF_FFFF), // largest subnormal
    f64::MIN_POSITIVE,
    f64::MAX,
    f64::MIN,
    1.0 / 3.0,
    -1e-300,
    123_456_789.125,
    std::f64::consts::PI,
    9_007_199_254_740_992.0, // 2^53
];

/// A deterministic sequence of frames, full of awkward values, with
/// timestamps above 2^53 spaced by `period_ns`.
pub fn awkward_frames(n: usize, period_ns: u64) -> Vec<SensorFrame> {
    let t0 = (1u64 << 53) + 7;
    let pick = |k: usize| AWKWARD[k % AWKWARD.len()];
    (0..n)
        .map(|i| SensorFrame {
            timestamp_ns: t0 + i as u64 * period_ns,
            wheel_speeds_rad_s: [pick(i), pick(i + 1), pick(i + 2)],
            leg_joint_positions_rad: [pick(i + 3), pick(i + 4) * 1e-300, -pick(i + 5)],
            imu_accelerometer_m_s2: [pick(i + 6), pick(i + 7), 9.81 + pick(i) * 1e-17],
            imu_gyroscope_rad_s: [pick(i + 8), pick(i + 9), pick(i + 10) / 7.0],
        })
        .collect()
}

/// The command a fake controller computes from a sensor frame (deterministic).
pub fn command_for(s: &SensorFrame) -> CommandFrame {
    CommandFrame {
        timestamp_ns: s.timestamp_ns,
        wheel_speed_targets_rad_s: [
            s.wheel_speeds_rad_s[0] * 0.5,
            -s.wheel_speeds_rad_s[1],
            s.imu_gyroscope_rad_s[2] + 0.1,
        ],
        leg_joint_targets_rad: [s.leg_joint_positions_rad[0], 0.1 + 0.2, -0.0],
    }
}

/// Runs `frames` through a recorder around a fake driver; returns the file bytes.
pub fn record(frames: &[SensorFrame], period_ns: u64) -> Vec<u8> {
    let driver = FakeDriver::new(frames.to_vec(), period_ns);
    let mut rec = McapRecorder::new(driver, Cursor::new(Vec::new()), "test").unwrap();
    while let Ok(s) = rec.read_sensors() {
        rec.write_commands(&command_for(&s)).unwrap();
    }
    rec.finish().unwrap().into_inner()
}

/// One record found by [`walk`]: `[start, end)` in the file and its opcode.
#[derive(Clone, Copy, Debug)]
pub struct Rec {
    pub start: usize,
    pub end: usize,
    pub opcode: u8,
}

/// Walks the MCAP framing of a complete, unchunked file (magic, then records of
/// `opcode: u8, length: u64 LE, body`), independently of the crate's reader.
/// Returns the records up to and including the Footer (opcode 0x02).
pub fn walk(bytes: &[u8]) -> Vec<Rec> {
    assert_eq!(&bytes[..8], b"\x89MCAP0\r\n");
    let mut out = Vec::new();
    let mut pos = 8;
    loop {
        let opcode = bytes[pos];
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        let end = pos + 9 + len;
        out.push(Rec {
            start: pos,
            end,
            opcode,
        });
        pos = end;
        if opcode == 0x02 {
            assert_eq!(&bytes[pos..], b"\x89MCAP0\r\n");
            return out;
        }
    }
}

/// Channel id of a Message record body (first two bytes, LE).
pub fn message_channel(bytes: &[u8], r: &Rec) -> u16 {
    u16::from_le_bytes([bytes[r.start + 9], bytes[r.start + 10]])
}

/// Message data starts after the record header (9) and the message header
/// (channel 2 + sequence 4 + log time 8 + publish time 8).
pub const MESSAGE_DATA_OFFSET: usize = 9 + 22;

/// Bit-level equality of two sensor frames (distinguishes -0.0 from 0.0).
pub fn same_sensor_bits(a: &SensorFrame, b: &SensorFrame) -> bool {
    let bits = |f: &SensorFrame| {
        let mut v = vec![f.timestamp_ns];
        for arr in [
            f.wheel_speeds_rad_s,
            f.leg_joint_positions_rad,
            f.imu_accelerometer_m_s2,
            f.imu_gyroscope_rad_s,
        ] {
            v.extend(arr.iter().map(|x| x.to_bits()));
        }
        v
    };
    bits(a) == bits(b)
}

/// Bit-level equality of two command frames.
pub fn same_command_bits(a: &CommandFrame, b: &CommandFrame) -> bool {
    let bits = |f: &CommandFrame| {
        let mut v = vec![f.timestamp_ns];
        for arr in [f.wheel_speed_targets_rad_s, f.leg_joint_targets_rad] {
            v.extend(arr.iter().map(|x| x.to_bits()));
        }
        v
    };
    bits(a) == bits(b)
}
