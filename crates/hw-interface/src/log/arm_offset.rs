//! The channel of the planned upper-body offsets caused by the arms (the
//! controller's `set_arm_offsets`), needed to replay a run with gestures.

use serde::{Deserialize, Serialize};

/// Topic of the arm offsets in effect for a cycle: one message for every
/// cycle that has offsets (a cycle without one had none).
pub const ARM_OFFSET_TOPIC: &str = "/arm_offset";
/// Schema name of [`ArmOffsetMessage`], version 1.
pub const ARM_OFFSET_SCHEMA_NAME: &str = "omnimpc.ArmOffset.v1";
/// JSON schema of [`ArmOffsetMessage`].
pub const ARM_OFFSET_JSON_SCHEMA: &str = r#"{"title":"omnimpc.ArmOffset.v1","type":"object","properties":{"timestamp_ns":{"type":"integer"},"offsets_m":{"type":"array","items":{"type":"array","items":{"type":"number"},"minItems":2,"maxItems":2}}},"required":["timestamp_ns","offsets_m"]}"#;

/// The arm offsets of one cycle, as recorded on [`ARM_OFFSET_TOPIC`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmOffsetMessage {
    /// The sensor frame's timestamp the offsets applied to, ns.
    pub timestamp_ns: u64,
    /// The planned offset of the upper body's CoM per horizon sample
    /// (sample `k` at `(k + 1) T` after the cycle), `[x, y]` in the base
    /// frame at the sample, m.
    pub offsets_m: Vec<[f64; 2]>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_message_round_trips_exactly() {
        let m = ArmOffsetMessage {
            timestamp_ns: 30_000_000,
            offsets_m: vec![[0.1 + 0.2, -1e-17], [std::f64::consts::PI, 0.0]],
        };
        let text = serde_json::to_string(&m).unwrap();
        assert_eq!(serde_json::from_str::<ArmOffsetMessage>(&text).unwrap(), m);
        let bad =
            serde_json::from_str::<ArmOffsetMessage>(r#"{"timestamp_ns":1,"offsets_m":[[1.0]]}"#);
        assert!(bad.is_err());
    }
}
