//! The log's channels, schema names, JSON schemas and the JSON wire form of
//! the frames (see `docs/log-format.md`).

use std::fmt;

use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use crate::{CommandFrame, SensorFrame};

/// Topic of the sensor frame channel.
pub const SENSORS_TOPIC: &str = "/sensors";
/// Topic of the command frame channel.
pub const COMMANDS_TOPIC: &str = "/commands";
/// Message encoding of every channel the crate writes.
pub const MESSAGE_ENCODING: &str = "json";
/// Schema encoding of every schema the crate writes.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// Schema name of [`SensorFrame`] messages, version 1.
pub const SENSOR_FRAME_SCHEMA_NAME: &str = "omnimpc.SensorFrame.v1";
/// Schema name of [`CommandFrame`] messages, version 1.
pub const COMMAND_FRAME_SCHEMA_NAME: &str = "omnimpc.CommandFrame.v1";
/// Name of the metadata record describing the log.
pub const LOG_METADATA_NAME: &str = "omnimpc.log";
/// Key of the format version in the [`LOG_METADATA_NAME`] record.
pub const FORMAT_VERSION_KEY: &str = "format_version";
/// The format version this crate writes and reads.
pub const FORMAT_VERSION: &str = "1";
/// Key of the control cycle period (decimal integer, ns) in the [`LOG_METADATA_NAME`] record.
pub const CYCLE_PERIOD_KEY: &str = "cycle_period_ns";
/// MCAP profile string written in the header.
pub const PROFILE: &str = "omnimpc";

/// Topic of the controller's per-cycle diagnostics (schema defined by the
/// controller: `omnimpc.Diagnostics.v5`).
pub const DIAGNOSTICS_TOPIC: &str = "/diagnostics";
/// Topic of the velocity reference in effect for each cycle (needed to replay a run).
pub const REFERENCE_TOPIC: &str = "/reference";
/// Schema name of [`ReferenceMessage`] (version 2: version 1 with the
/// optional `preview`; a version-1 message reads as one without a preview).
pub const REFERENCE_SCHEMA_NAME: &str = "omnimpc.Reference.v2";
/// JSON schema of [`ReferenceMessage`] (flat).
pub const REFERENCE_JSON_SCHEMA: &str = r#"{"title":"omnimpc.Reference.v2","type":"object","properties":{"timestamp_ns":{"type":"integer"},"vx_m_s":{"type":"number"},"vy_m_s":{"type":"number"},"wz_rad_s":{"type":"number"},"preview":{"type":"array","items":{"type":"object","properties":{"vx_m_s":{"type":"number"},"vy_m_s":{"type":"number"},"wz_rad_s":{"type":"number"},"position_m":{"type":"array","items":{"type":"number"},"minItems":2,"maxItems":2}},"required":["vx_m_s","vy_m_s","wz_rad_s"]}}},"required":["timestamp_ns","vx_m_s","vy_m_s","wz_rad_s"]}"#;
/// Metadata record holding the controller configuration of a recorded run.
pub const CONFIG_METADATA_NAME: &str = "omnimpc.config";
/// Key of the configuration (TOML text) in the [`CONFIG_METADATA_NAME`] record.
pub const CONFIG_TOML_KEY: &str = "toml";

/// The velocity reference of one cycle, as recorded on [`REFERENCE_TOPIC`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ReferenceMessage {
    /// The sensor frame's timestamp the reference applied to, ns.
    pub timestamp_ns: u64,
    /// Forward velocity, base frame, m/s.
    pub vx_m_s: f64,
    /// Leftward velocity, base frame, m/s.
    pub vy_m_s: f64,
    /// Yaw rate, rad/s.
    pub wz_rad_s: f64,
    /// The previewed reference in effect, sample `k` at `(k + 1) T` after
    /// the cycle (empty, and not written: the constant reference above;
    /// else its first sample is the one above).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub preview: Vec<PreviewSample>,
}

/// One sample of a previewed reference in a [`ReferenceMessage`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PreviewSample {
    /// Forward velocity, base frame at the sample, m/s.
    pub vx_m_s: f64,
    /// Leftward velocity, base frame at the sample, m/s.
    pub vy_m_s: f64,
    /// Yaw rate, rad/s.
    pub wz_rad_s: f64,
    /// World-frame position target of the base mass, m (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_m: Option<[f64; 2]>,
}

/// The `timestamp` property of the frame schemas (a string literal, for `concat!`).
macro_rules! timestamp_property {
    () => {
        r#"    "timestamp": {
      "type": "object",
      "description": "timestamp_ns split for plotting: sec * 1000000000 + nsec = timestamp_ns",
      "properties": {
        "sec": { "type": "integer", "minimum": 0 },
        "nsec": { "type": "integer", "minimum": 0, "maximum": 999999999 }
      },
      "required": ["sec", "nsec"],
      "additionalProperties": false
    },
"#
    };
}

/// JSON schema (draft 2020-12) of `omnimpc.SensorFrame.v1`.
pub const SENSOR_FRAME_JSON_SCHEMA: &str = concat!(
    r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "omnimpc.SensorFrame.v1",
  "description": "One reading of Pepper's sensors in driver units and driver order. Array elements are JSON numbers; a non-finite value is the string \"NaN\", \"Infinity\" or \"-Infinity\".",
  "type": "object",
  "properties": {
    "timestamp_ns": { "type": "integer", "minimum": 0, "maximum": 18446744073709551615, "description": "acquisition time, ns on the driver's monotonic clock; equals the message log_time and publish_time" },
"#,
    timestamp_property!(),
    r#"    "wheel_speeds_rad_s": { "type": "array", "items": { "type": ["number", "string"] }, "minItems": 3, "maxItems": 3, "description": "measured wheel speeds, rad/s, [WheelFL, WheelFR, WheelB], positive about each wheel's +x joint axis" },
    "leg_joint_positions_rad": { "type": "array", "items": { "type": ["number", "string"] }, "minItems": 3, "maxItems": 3, "description": "measured leg joint angles, rad, [KneePitch, HipPitch, HipRoll], URDF signs" },
    "imu_accelerometer_m_s2": { "type": "array", "items": { "type": ["number", "string"] }, "minItems": 3, "maxItems": 3, "description": "base IMU specific force, m/s^2, [x forward, y left, z up], about (0, 0, +9.81) at rest" },
    "imu_gyroscope_rad_s": { "type": "array", "items": { "type": ["number", "string"] }, "minItems": 3, "maxItems": 3, "description": "base IMU angular velocity, rad/s, [x, y, z] in the base frame" }
  },
  "required": ["timestamp_ns", "timestamp", "wheel_speeds_rad_s", "leg_joint_positions_rad", "imu_accelerometer_m_s2", "imu_gyroscope_rad_s"],
  "additionalProperties": false
}"#
);

/// JSON schema (draft 2020-12) of `omnimpc.CommandFrame.v1`.
pub const COMMAND_FRAME_JSON_SCHEMA: &str = concat!(
    r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "omnimpc.CommandFrame.v1",
  "description": "One set of Pepper's actuator targets in driver units and driver order. Array elements are JSON numbers; a non-finite value is the string \"NaN\", \"Infinity\" or \"-Infinity\".",
  "type": "object",
  "properties": {
    "timestamp_ns": { "type": "integer", "minimum": 0, "maximum": 18446744073709551615, "description": "time the command was computed for (the sensor frame's timestamp), ns; equals the message log_time and publish_time" },
"#,
    timestamp_property!(),
    r#"    "wheel_speed_targets_rad_s": { "type": "array", "items": { "type": ["number", "string"] }, "minItems": 3, "maxItems": 3, "description": "wheel speed targets, rad/s, [WheelFL, WheelFR, WheelB]" },
    "leg_joint_targets_rad": { "type": "array", "items": { "type": ["number", "string"] }, "minItems": 3, "maxItems": 3, "description": "leg joint position targets, rad, [KneePitch, HipPitch, HipRoll]" }
  },
  "required": ["timestamp_ns", "timestamp", "wheel_speed_targets_rad_s", "leg_joint_targets_rad"],
  "additionalProperties": false
}"#
);

/// A time split for JavaScript readers (integers above 2^53 lose precision there).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeJson {
    /// Whole seconds.
    pub sec: u64,
    /// Nanoseconds within the second, `0..=999_999_999`.
    pub nsec: u32,
}

impl TimeJson {
    /// Splits a nanosecond count.
    pub fn from_ns(ns: u64) -> Self {
        Self {
            sec: ns / 1_000_000_000,
            // Always < 1e9, fits in u32.
            nsec: (ns % 1_000_000_000) as u32,
        }
    }

    /// The nanosecond count, or `None` if `nsec` is out of range or the sum overflows.
    pub fn to_ns(self) -> Option<u64> {
        if self.nsec >= 1_000_000_000 {
            return None;
        }
        self.sec
            .checked_mul(1_000_000_000)?
            .checked_add(u64::from(self.nsec))
    }
}

/// An `f64` on the wire: a JSON number when finite (shortest round-trip form),
/// else the string `"NaN"`, `"Infinity"` or `"-Infinity"`.
#[derive(Clone, Copy, Debug)]
struct WireF64(f64);

impl Serialize for WireF64 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let v = self.0;
        if v.is_finite() {
            s.serialize_f64(v)
        } else if v.is_nan() {
            s.serialize_str("NaN")
        } else if v > 0.0 {
            s.serialize_str("Infinity")
        } else {
            s.serialize_str("-Infinity")
        }
    }
}

struct WireF64Visitor;

impl Visitor<'_> for WireF64Visitor {
    type Value = WireF64;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a number or one of \"NaN\", \"Infinity\", \"-Infinity\"")
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<WireF64, E> {
        Ok(WireF64(v))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<WireF64, E> {
        // Integers written by other programs; exact up to 2^53.
        Ok(WireF64(v as f64))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<WireF64, E> {
        Ok(WireF64(v as f64))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<WireF64, E> {
        match v {
            "NaN" => Ok(WireF64(f64::NAN)),
            "Infinity" => Ok(WireF64(f64::INFINITY)),
            "-Infinity" => Ok(WireF64(f64::NEG_INFINITY)),
            other => Err(E::invalid_value(de::Unexpected::Str(other), &self)),
        }
    }
}

impl<'de> Deserialize<'de> for WireF64 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(WireF64Visitor)
    }
}

fn wire3(v: [f64; 3]) -> [WireF64; 3] {
    [WireF64(v[0]), WireF64(v[1]), WireF64(v[2])]
}

fn unwire3(v: [WireF64; 3]) -> [f64; 3] {
    [v[0].0, v[1].0, v[2].0]
}

/// `omnimpc.SensorFrame.v1` on the wire.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorFrameV1 {
    timestamp_ns: u64,
    timestamp: TimeJson,
    wheel_speeds_rad_s: [WireF64; 3],
    leg_joint_positions_rad: [WireF64; 3],
    imu_accelerometer_m_s2: [WireF64; 3],
    imu_gyroscope_rad_s: [WireF64; 3],
}

/// `omnimpc.CommandFrame.v1` on the wire.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CommandFrameV1 {
    timestamp_ns: u64,
    timestamp: TimeJson,
    wheel_speed_targets_rad_s: [WireF64; 3],
    leg_joint_targets_rad: [WireF64; 3],
}

fn check_time(timestamp_ns: u64, timestamp: TimeJson) -> Result<(), String> {
    match timestamp.to_ns() {
        Some(ns) if ns == timestamp_ns => Ok(()),
        _ => Err(format!(
            "timestamp {{sec: {}, nsec: {}}} does not equal timestamp_ns {}",
            timestamp.sec, timestamp.nsec, timestamp_ns
        )),
    }
}

/// Appends the JSON of `frame` to `out` (no allocation once `out` has room).
pub(crate) fn encode_sensor_frame(
    frame: &SensorFrame,
    out: &mut Vec<u8>,
) -> serde_json::Result<()> {
    let wire = SensorFrameV1 {
        timestamp_ns: frame.timestamp_ns,
        timestamp: TimeJson::from_ns(frame.timestamp_ns),
        wheel_speeds_rad_s: wire3(frame.wheel_speeds_rad_s),
        leg_joint_positions_rad: wire3(frame.leg_joint_positions_rad),
        imu_accelerometer_m_s2: wire3(frame.imu_accelerometer_m_s2),
        imu_gyroscope_rad_s: wire3(frame.imu_gyroscope_rad_s),
    };
    serde_json::to_writer(out, &wire)
}

/// Appends the JSON of `frame` to `out` (no allocation once `out` has room).
pub(crate) fn encode_command_frame(
    frame: &CommandFrame,
    out: &mut Vec<u8>,
) -> serde_json::Result<()> {
    let wire = CommandFrameV1 {
        timestamp_ns: frame.timestamp_ns,
        timestamp: TimeJson::from_ns(frame.timestamp_ns),
        wheel_speed_targets_rad_s: wire3(frame.wheel_speed_targets_rad_s),
        leg_joint_targets_rad: wire3(frame.leg_joint_targets_rad),
    };
    serde_json::to_writer(out, &wire)
}

/// Parses an `omnimpc.SensorFrame.v1` message; the error text says what is wrong.
pub(crate) fn decode_sensor_frame(json: &[u8]) -> Result<SensorFrame, String> {
    let w: SensorFrameV1 = serde_json::from_slice(json).map_err(|e| e.to_string())?;
    check_time(w.timestamp_ns, w.timestamp)?;
    Ok(SensorFrame {
        timestamp_ns: w.timestamp_ns,
        wheel_speeds_rad_s: unwire3(w.wheel_speeds_rad_s),
        leg_joint_positions_rad: unwire3(w.leg_joint_positions_rad),
        imu_accelerometer_m_s2: unwire3(w.imu_accelerometer_m_s2),
        imu_gyroscope_rad_s: unwire3(w.imu_gyroscope_rad_s),
    })
}

/// Parses an `omnimpc.CommandFrame.v1` message; the error text says what is wrong.
pub(crate) fn decode_command_frame(json: &[u8]) -> Result<CommandFrame, String> {
    let w: CommandFrameV1 = serde_json::from_slice(json).map_err(|e| e.to_string())?;
    check_time(w.timestamp_ns, w.timestamp)?;
    Ok(CommandFrame {
        timestamp_ns: w.timestamp_ns,
        wheel_speed_targets_rad_s: unwire3(w.wheel_speed_targets_rad_s),
        leg_joint_targets_rad: unwire3(w.leg_joint_targets_rad),
    })
}

/// The JSON of one sensor frame as this crate writes it to `/sensors`.
///
/// ```
/// use omnimpc_hw_interface::{SensorFrame, log::sensor_frame_json};
/// let frame = SensorFrame { timestamp_ns: 1_500_000_000, ..SensorFrame::default() };
/// let json = sensor_frame_json(&frame);
/// assert!(json.starts_with(r#"{"timestamp_ns":1500000000,"timestamp":{"sec":1,"nsec":500000000}"#));
/// ```
pub fn sensor_frame_json(frame: &SensorFrame) -> String {
    let mut out = Vec::with_capacity(512);
    // Serializing plain numbers and strings into a Vec cannot fail.
    let _ = encode_sensor_frame(frame, &mut out);
    String::from_utf8_lossy(&out).into_owned()
}

/// The JSON of one command frame as this crate writes it to `/commands`.
pub fn command_frame_json(frame: &CommandFrame) -> String {
    let mut out = Vec::with_capacity(256);
    let _ = encode_command_frame(frame, &mut out);
    String::from_utf8_lossy(&out).into_owned()
}

/// Parses the JSON of one `/sensors` message (`omnimpc.SensorFrame.v1`).
pub fn parse_sensor_frame_json(json: &str) -> Result<SensorFrame, String> {
    decode_sensor_frame(json.as_bytes())
}

/// Parses the JSON of one `/commands` message (`omnimpc.CommandFrame.v1`).
pub fn parse_command_frame_json(json: &str) -> Result<CommandFrame, String> {
    decode_command_frame(json.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;

    fn keys(v: &Value) -> Vec<String> {
        let mut k: Vec<String> = v
            .as_object()
            .map(|o| o.keys().cloned().collect())
            .unwrap_or_default();
        k.sort();
        k
    }

    #[test]
    fn schemas_describe_exactly_the_encoded_fields() {
        let s = SensorFrame {
            timestamp_ns: 3,
            ..SensorFrame::default()
        };
        let c = CommandFrame {
            timestamp_ns: 3,
            ..CommandFrame::default()
        };
        for (schema, json, name) in [
            (
                SENSOR_FRAME_JSON_SCHEMA,
                sensor_frame_json(&s),
                SENSOR_FRAME_SCHEMA_NAME,
            ),
            (
                COMMAND_FRAME_JSON_SCHEMA,
                command_frame_json(&c),
                COMMAND_FRAME_SCHEMA_NAME,
            ),
        ] {
            let schema: Value = serde_json::from_str(schema).unwrap();
            let msg: Value = serde_json::from_str(&json).unwrap();
            assert_eq!(schema["title"], name);
            assert_eq!(keys(&schema["properties"]), keys(&msg));
            let mut required: Vec<String> = schema["required"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_str().unwrap().to_owned())
                .collect();
            required.sort();
            assert_eq!(required, keys(&msg));
            assert_eq!(
                keys(&schema["properties"]["timestamp"]["properties"]),
                keys(&msg["timestamp"])
            );
            // Flat: no references or alternatives anywhere.
            let text = schema.to_string();
            assert!(!text.contains("$ref") && !text.contains("oneOf") && !text.contains("anyOf"));
        }
    }

    #[test]
    fn time_split_is_exact_above_2_pow_53() {
        for ns in [0, 1, 999_999_999, 1_000_000_000, (1 << 53) + 1, u64::MAX] {
            let t = TimeJson::from_ns(ns);
            assert!(t.nsec < 1_000_000_000);
            assert_eq!(t.to_ns(), Some(ns));
            assert_eq!(
                u128::from(t.sec) * 1_000_000_000 + u128::from(t.nsec),
                u128::from(ns)
            );
        }
        assert_eq!(
            TimeJson {
                sec: 0,
                nsec: 1_000_000_000
            }
            .to_ns(),
            None
        );
        assert_eq!(
            TimeJson {
                sec: u64::MAX,
                nsec: 0
            }
            .to_ns(),
            None
        );
    }

    #[test]
    fn non_finite_values_use_strings_and_come_back() {
        let s = SensorFrame {
            timestamp_ns: 7,
            wheel_speeds_rad_s: [f64::NAN, f64::INFINITY, f64::NEG_INFINITY],
            ..SensorFrame::default()
        };
        let json = sensor_frame_json(&s);
        assert!(
            json.contains(r#""wheel_speeds_rad_s":["NaN","Infinity","-Infinity"]"#),
            "{json}"
        );
        let back = parse_sensor_frame_json(&json).unwrap();
        assert!(back.wheel_speeds_rad_s[0].is_nan());
        assert_eq!(back.wheel_speeds_rad_s[1], f64::INFINITY);
        assert_eq!(back.wheel_speeds_rad_s[2], f64::NEG_INFINITY);
    }

    #[test]
    fn malformed_messages_are_rejected_with_reason() {
        let ok = sensor_frame_json(&SensorFrame {
            timestamp_ns: 5,
            ..SensorFrame::default()
        });
        let wrong_time = ok.replace(r#""nsec":5"#, r#""nsec":6"#);
        assert!(
            parse_sensor_frame_json(&wrong_time)
                .unwrap_err()
                .contains("does not equal timestamp_ns 5")
        );
        let extra = ok.replacen('{', r#"{"extra":1,"#, 1);
        assert!(
            parse_sensor_frame_json(&extra)
                .unwrap_err()
                .contains("unknown field `extra`")
        );
        let short = ok.replace(
            r#""imu_gyroscope_rad_s":[0.0,0.0,0.0]"#,
            r#""imu_gyroscope_rad_s":[0.0,0.0]"#,
        );
        assert_ne!(short, ok);
        assert!(parse_sensor_frame_json(&short).is_err());
        let bad_str = ok.replace(
            r#""imu_gyroscope_rad_s":[0.0,"#,
            r#""imu_gyroscope_rad_s":["nan","#,
        );
        assert_ne!(bad_str, ok);
        assert!(
            parse_sensor_frame_json(&bad_str)
                .unwrap_err()
                .contains("nan")
        );
        // Integers and `-0` written by other programs are accepted.
        let ints = ok.replace(
            r#""imu_gyroscope_rad_s":[0.0,0.0,0.0]"#,
            r#""imu_gyroscope_rad_s":[1,-2,-0]"#,
        );
        let f = parse_sensor_frame_json(&ints).unwrap();
        assert_eq!(f.imu_gyroscope_rad_s[..2], [1.0, -2.0]);
        assert!(f.imu_gyroscope_rad_s[2] == 0.0 && f.imu_gyroscope_rad_s[2].is_sign_negative());
    }
}
