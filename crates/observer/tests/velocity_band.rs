//! The velocity band widened with the model's acceleration
//! (`base_velocity_lag_band_s`): while the plan changes speed, a small
//! difference of the odometry from the model (the wheel servos' lead, a
//! sensor latency) is taken at `base_velocity_small_feedback`; standing, the
//! same difference (a push) is taken at the full `base_velocity_feedback`.
//! Expectations from the filter's one-step closed form: the base velocity
//! after one frame is the prediction plus the feedback share of the innovation.

mod common;

use common::{frame, pepper, wheel_speeds};
use omnimpc_model::BaseTwist;
use omnimpc_observer::{AppliedCommand, Observer, ObserverReset, ObserverSettings};

const DT_S: f64 = 0.01;
/// The odometry's difference from the model's predicted velocity, m/s.
const DIFFERENCE_M_S: f64 = 0.005;

/// The estimated forward velocity after one frame whose applied jerk is
/// `jerk_m_s3` (from rest) and whose odometry reads the predicted velocity
/// plus `difference_m_s`; and that predicted velocity.
fn one_frame(settings: ObserverSettings, jerk_m_s3: f64, difference_m_s: f64) -> (f64, f64) {
    let model = pepper();
    let mut observer = Observer::new(&model, settings).unwrap();
    observer.reset(&ObserverReset {
        slope: Some((0.0, 0.0)),
        ..ObserverReset::default()
    });
    let level = [0.0, 0.0, model.gravity_m_s2];
    let rest = wheel_speeds(&model, BaseTwist::default());
    for k in 0..5 {
        observer
            .update(
                &frame(k, rest, [0.0; 3], level, [0.0; 3]),
                &AppliedCommand::default(),
            )
            .unwrap();
    }
    // The exact prediction of a jerk held for one period from rest.
    let predicted = 0.5 * jerk_m_s3 * DT_S * DT_S;
    let twist = BaseTwist {
        vx_m_s: predicted + difference_m_s,
        ..BaseTwist::default()
    };
    let applied = AppliedCommand {
        base_jerk_m_s3: [jerk_m_s3, 0.0],
        ..AppliedCommand::default()
    };
    // The accelerometer reads the acceleration the wheels show over the
    // frame (gripping wheels: the slip detector stays quiet).
    let accelerometer = [twist.vx_m_s / DT_S, 0.0, level[2]];
    let f = frame(
        5,
        wheel_speeds(&model, twist),
        [0.0; 3],
        accelerometer,
        [0.0; 3],
    );
    let state = observer.update(&f, &applied).unwrap();
    (state.base.velocity_m_s[0], predicted)
}

fn without_lag_band() -> ObserverSettings {
    ObserverSettings {
        base_velocity_lag_band_s: 0.0,
        ..ObserverSettings::default()
    }
}

#[test]
fn while_the_plan_accelerates_a_small_odometry_lead_is_taken_at_the_small_share() {
    // 50 m/s³ for one period: the model accelerates at 0.5 m/s², the band is
    // 0.04 s x 0.5 m/s² = 0.02 m/s, wider than the 5 mm/s difference.
    let d = ObserverSettings::default();
    let (v, predicted) = one_frame(d.clone(), 50.0, DIFFERENCE_M_S);
    let expected = predicted + d.base_velocity_small_feedback * DIFFERENCE_M_S;
    assert!((v - expected).abs() < 1e-9, "{v} vs {expected}");
    // Without the widening the whole difference is outside the (zero) band.
    let (v, predicted) = one_frame(without_lag_band(), 50.0, DIFFERENCE_M_S);
    let expected = predicted + d.base_velocity_feedback * DIFFERENCE_M_S;
    assert!((v - expected).abs() < 1e-9, "{v} vs {expected}");
}

#[test]
fn standing_the_same_difference_is_taken_at_the_full_feedback() {
    let d = ObserverSettings::default();
    for settings in [d.clone(), without_lag_band()] {
        let (v, predicted) = one_frame(settings, 0.0, DIFFERENCE_M_S);
        assert_eq!(predicted, 0.0);
        let expected = d.base_velocity_feedback * DIFFERENCE_M_S;
        assert!((v - expected).abs() < 1e-9, "{v} vs {expected}");
    }
}

#[test]
fn the_widening_is_capped_for_large_accelerations() {
    // 5 m/s² (a tilt recovery's acceleration): 0.04 s would give 0.2 m/s of
    // band; the cap keeps it at 0.025 m/s, so a 0.1 m/s difference is taken
    // at the small share up to 0.025 and at the full feedback beyond.
    let d = ObserverSettings::default();
    let difference = 0.1;
    let (v, predicted) = one_frame(d.clone(), 500.0, difference);
    let cap = 0.025;
    let expected = predicted
        + d.base_velocity_small_feedback * cap
        + d.base_velocity_feedback * (difference - cap);
    assert!((v - expected).abs() < 1e-9, "{v} vs {expected}");
}
