//! Posture: `c - b` and the upper body's height from the leg encoders, and the
//! backlash dead band.

mod common;

use common::{PERIOD_S, frame, pepper};
use omnimpc_observer::{AppliedCommand, EstimatedState, Observer, ObserverReset, ObserverSettings};

const LEVEL: [f64; 3] = [0.0, 0.0, 9.81];

fn run_posture(
    settings: ObserverSettings,
    yaw: f64,
    legs: impl Fn(u64) -> [f64; 3],
    steps: u64,
) -> Vec<EstimatedState> {
    let model = pepper();
    let mut observer = Observer::new(&model, settings).unwrap();
    observer.reset(&ObserverReset {
        yaw_rad: yaw,
        ..ObserverReset::default()
    });
    (0..=steps)
        .map(|k| {
            observer
                .update(
                    &frame(k, [0.0; 3], legs(k), LEVEL, [0.0; 3]),
                    &AppliedCommand::default(),
                )
                .unwrap()
        })
        .collect()
}

#[test]
fn static_posture_is_the_forward_kinematics() {
    let model = pepper();
    for (legs, yaw) in [
        ([0.0, 0.0, 0.0], 0.0),
        ([0.2, -0.4, 0.1], 0.0),
        ([-0.3, 0.5, -0.2], 1.2),
    ] {
        let (offset, height) = model.leg.body_offset(&legs);
        let com = model.leg.upper_body_com(&legs);
        let base = model.leg.base_com();
        let run = run_posture(ObserverSettings::default(), yaw, |_| legs, 5);
        let s = run.last().unwrap();
        for k in 0..2 {
            assert!(
                (s.body_offset_base_m[k] - offset[k]).abs() < 1e-12,
                "{legs:?}: {:?}",
                s.body_offset_base_m
            );
            assert!((s.body_offset_base_m[k] - (com[k] - base[k])).abs() < 1e-12);
        }
        assert!((s.upper_body_height_m - height).abs() < 1e-12);
        // World frame: rotated by the yaw.
        let (sy, cy) = yaw.sin_cos();
        let world = [
            cy * offset[0] - sy * offset[1],
            sy * offset[0] + cy * offset[1],
        ];
        for k in 0..2 {
            assert!((s.body_offset_m[k] - world[k]).abs() < 1e-12);
            assert!((s.upper_body.position_m[k] - s.base.position_m[k] - world[k]).abs() < 1e-12);
        }
    }
}

#[test]
fn leaning_back_moves_the_upper_body_backwards() {
    // docs/pepper.md: a positive HipPitch leans the upper body backward (-x), a positive
    // HipRoll to the left (+y).
    let zero = run_posture(ObserverSettings::default(), 0.0, |_| [0.0; 3], 2);
    let back = run_posture(ObserverSettings::default(), 0.0, |_| [0.0, 0.3, 0.0], 2);
    let left = run_posture(ObserverSettings::default(), 0.0, |_| [0.0, 0.0, 0.3], 2);
    let x0 = zero.last().unwrap().body_offset_base_m;
    assert!(back.last().unwrap().body_offset_base_m[0] < x0[0] - 0.05);
    // (HipRoll's axis is only 0.12 m below the upper body's CoM.)
    assert!(left.last().unwrap().body_offset_base_m[1] > x0[1] + 0.02);
}

/// Backlash: the measured joints oscillate about the true posture by less than
/// the play; the commanded (predicted) posture is constant.
#[test]
fn dead_band_suppresses_sub_threshold_backlash_oscillation() {
    let model = pepper();
    let q0 = [0.05, -0.1, 0.02];
    let play = [0.003, 0.003, 0.01]; // rad, per joint (HipRoll has the short lever)
    let legs = |k: u64| {
        let phase = 2.0 * std::f64::consts::PI * 3.0 * k as f64 * PERIOD_S; // 3 Hz
        if k == 0 {
            q0
        } else {
            [
                q0[0] + play[0] * phase.sin(),
                q0[1] + play[1] * phase.cos(),
                q0[2] - play[2] * phase.sin(),
            ]
        }
    };
    let (offset0, _) = model.leg.body_offset(&q0);
    // Precondition: the oscillation of the measured c - b is below the band on
    // both axes (and not negligible).
    let band = ObserverSettings::default().dead_band_m;
    let mut measured_amplitude = [0.0f64; 2];
    for k in 1..200 {
        let (o, _) = model.leg.body_offset(&legs(k));
        for i in 0..2 {
            measured_amplitude[i] = measured_amplitude[i].max((o[i] - offset0[i]).abs());
        }
    }
    for i in 0..2 {
        assert!(
            measured_amplitude[i] < band[i] && measured_amplitude[i] > 0.2 * band[i],
            "{measured_amplitude:?}"
        );
    }

    let with_band = run_posture(ObserverSettings::default(), 0.0, legs, 200);
    let without = run_posture(
        ObserverSettings {
            dead_band_m: [0.0, 0.0],
            ..ObserverSettings::default()
        },
        0.0,
        legs,
        200,
    );
    let amplitude = |run: &[EstimatedState]| {
        let mut a = [0.0f64; 2];
        for s in &run[1..] {
            for i in 0..2 {
                a[i] = a[i].max((s.body_offset_base_m[i] - offset0[i]).abs());
            }
        }
        a
    };
    let a_band = amplitude(&with_band);
    let a_free = amplitude(&without);
    for i in 0..2 {
        assert!(
            a_band[i] < 1e-12,
            "axis {i}: the estimate moved by {} m",
            a_band[i]
        );
        assert!(
            a_free[i] > 0.3 * measured_amplitude[i],
            "axis {i}: without the band it follows ({})",
            a_free[i]
        );
    }
    assert!(
        with_band[1..]
            .iter()
            .all(|s| s.flags.dead_band_active == [true, true])
    );
    assert!(
        without[1..]
            .iter()
            .all(|s| s.flags.dead_band_active == [false, false])
    );
    // The deviation the band ignored is reported.
    let reported = with_band[1..]
        .iter()
        .map(|s| s.diagnostics.body_offset_deviation_m[0].abs())
        .fold(0.0, f64::max);
    assert!((reported - measured_amplitude[0]).abs() < 1e-9);
}

#[test]
fn posture_changes_beyond_the_band_are_tracked_up_to_the_band() {
    let model = pepper();
    let q0 = [0.0, 0.0, 0.0];
    let q1 = [0.0, 0.15, 0.3]; // several centimetres of c - b
    // An unplanned posture step (no jerk applied): with the default feedback
    // (0.05, tuned for the closed loop) it settles in about 10 s; this test
    // checks the play operator's bound with a faster filter.
    let run = run_posture(
        ObserverSettings {
            upper_body_position_feedback: 0.5,
            ..ObserverSettings::default()
        },
        0.0,
        |k| if k < 10 { q0 } else { q1 },
        300,
    );
    let (target, _) = model.leg.body_offset(&q1);
    let band = ObserverSettings::default().dead_band_m;
    let s = run.last().unwrap();
    for i in 0..2 {
        let error = (s.body_offset_base_m[i] - target[i]).abs();
        // The play operator leaves at most the band uncorrected; the step itself
        // is far beyond it, so most of it is taken, and the filter settles (no
        // limit cycle inside the band).
        assert!(error <= band[i] + 1e-9, "axis {i}: {error}");
        assert!(
            s.upper_body.velocity_m_s[i].abs() < 1e-6
                && s.upper_body.acceleration_m_s2[i].abs() < 1e-4
        );
    }
    let (start, _) = model.leg.body_offset(&q0);
    assert!(
        (target[0] - start[0]).abs() > 5.0 * band[0]
            && (target[1] - start[1]).abs() > 5.0 * band[1]
    );
    // And with the band off, the step is tracked exactly (position-measured filter converges).
    let run = run_posture(
        ObserverSettings {
            dead_band_m: [0.0, 0.0],
            upper_body_position_feedback: 0.5,
            ..ObserverSettings::default()
        },
        0.0,
        |k| if k < 10 { q0 } else { q1 },
        300,
    );
    let s = run.last().unwrap();
    for i in 0..2 {
        assert!((s.body_offset_base_m[i] - target[i]).abs() < 1e-9);
        assert!(s.upper_body.velocity_m_s[i].abs() < 1e-6);
    }
}
