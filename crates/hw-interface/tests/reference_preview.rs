//! `/reference` messages: a version-1 message (an older log) reads as one
//! without a preview; a message with a preview round-trips every float, and
//! one without is written as version 1 wrote it.

use omnimpc_hw_interface::log::{PreviewSample, ReferenceMessage};

#[test]
fn old_messages_read_and_previews_round_trip() {
    let v1 = r#"{"timestamp_ns":12000000000,"vx_m_s":0.5,"vy_m_s":0.0,"wz_rad_s":0.0}"#;
    let old: ReferenceMessage = serde_json::from_str(v1).unwrap();
    assert!(old.preview.is_empty());
    assert_eq!(serde_json::to_string(&old).unwrap(), v1);
    let sample = |k: u32| PreviewSample {
        vx_m_s: 0.1 + f64::from(k) / 3.0,
        vy_m_s: -1e-17 * f64::from(k),
        wz_rad_s: (f64::from(k) * 0.7).sin(),
        position_m: (k % 2 == 1).then(|| [f64::from(k).sqrt(), -std::f64::consts::PI]),
    };
    let message = ReferenceMessage {
        timestamp_ns: 7,
        vx_m_s: sample(0).vx_m_s,
        vy_m_s: 0.0,
        wz_rad_s: sample(0).wz_rad_s,
        preview: (0..16).map(sample).collect(),
    };
    let text = serde_json::to_string(&message).unwrap();
    let back: ReferenceMessage = serde_json::from_str(&text).unwrap();
    assert_eq!(back, message);
    for (a, b) in back.preview.iter().zip(&message.preview) {
        assert_eq!(a.vx_m_s.to_bits(), b.vx_m_s.to_bits());
        assert_eq!(a.wz_rad_s.to_bits(), b.wz_rad_s.to_bits());
    }
    // an unknown field of a sample is refused, naming it
    let bad = r#"{"timestamp_ns":1,"vx_m_s":0,"vy_m_s":0,"wz_rad_s":0,"preview":[{"vx_m_s":0,"vy_m_s":0,"wz_rad_s":0,"x":1}]}"#;
    let e = serde_json::from_str::<ReferenceMessage>(bad).unwrap_err();
    assert!(e.to_string().contains("unknown field `x`"), "{e}");
}
