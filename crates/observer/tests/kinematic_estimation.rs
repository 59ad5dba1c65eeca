//! Velocities and accelerations of both masses from the model's prediction
//! corrected by the measurements, on a known cubic trajectory.

mod common;

use common::{PERIOD_S, frame, pepper, wheel_speeds};
use omnimpc_model::BaseTwist;
use omnimpc_observer::{AppliedCommand, EstimatedState, Observer, ObserverSettings};

/// The base mass on a cubic, x and y: position, velocity, acceleration at `t`.
struct Cubic {
    p0: [f64; 2],
    v0: [f64; 2],
    a0: [f64; 2],
    jerk: [f64; 2],
}

impl Cubic {
    fn at(&self, t: f64) -> [[f64; 3]; 2] {
        [0, 1].map(|k| {
            [
                self.p0[k]
                    + self.v0[k] * t
                    + self.a0[k] * t * t / 2.0
                    + self.jerk[k] * t * t * t / 6.0,
                self.v0[k] + self.a0[k] * t + self.jerk[k] * t * t / 2.0,
                self.a0[k] + self.jerk[k] * t,
            ]
        })
    }
}

const TRAJECTORY: Cubic = Cubic {
    p0: [0.0, 0.0],
    v0: [0.1, -0.05],
    a0: [0.0, 0.1],
    jerk: [0.1, -0.08],
};

/// Run the observer on the cubic trajectory (yaw 0, constant posture `legs`),
/// handing it `base_jerk` and `body_jerk` as the applied jerks; returns the estimates per frame.
fn run(
    base_jerk: [f64; 2],
    body_jerk: [f64; 2],
    seconds: f64,
    settings: ObserverSettings,
) -> Vec<(f64, EstimatedState)> {
    let model = pepper();
    let legs = [0.05, -0.1, 0.03];
    let mut observer = Observer::new(&model, settings).unwrap();
    // Start the ground frame's origin so that b(0) = p0.
    let b0 = model.leg.base_com();
    observer.reset(&omnimpc_observer::ObserverReset {
        ground_origin_m: [TRAJECTORY.p0[0] - b0[0], TRAJECTORY.p0[1] - b0[1]],
        ..Default::default()
    });
    let steps = (seconds / PERIOD_S).round() as u64;
    let mut out = Vec::new();
    for k in 0..=steps {
        let t = k as f64 * PERIOD_S;
        let s = TRAJECTORY.at(t);
        // Yaw 0: the ground frame's origin moves with b.
        let twist = BaseTwist {
            vx_m_s: s[0][1],
            vy_m_s: s[1][1],
            wz_rad_s: 0.0,
        };
        // The accelerometer sees the base's acceleration (flat ground).
        let accel = [s[0][2], s[1][2], 9.81];
        let applied = if k == 0 {
            AppliedCommand::default()
        } else {
            AppliedCommand {
                base_jerk_m_s3: base_jerk,
                upper_body_jerk_m_s3: body_jerk,
                base_twist: twist,
            }
        };
        let f = frame(k, wheel_speeds(&model, twist), legs, accel, [0.0; 3]);
        out.push((t, observer.update(&f, &applied).unwrap()));
    }
    out
}

/// Initial acceleration is unknown to the observer (it starts at 0), so the
/// tests start the cubic at zero acceleration on x and give y's offset as a
/// known transient: compare only once the transient has decayed, or start with
/// a0 = 0. Here a0_y != 0 is deliberately left to the feedback; `settle_s` skips it.
fn max_errors(run: &[(f64, EstimatedState)], settle_s: f64, body_offset: [f64; 2]) -> [f64; 6] {
    let mut e = [0.0f64; 6];
    for (t, s) in run.iter().filter(|(t, _)| *t >= settle_s) {
        let truth = TRAJECTORY.at(*t);
        for k in 0..2 {
            e[0] = e[0].max((s.base.position_m[k] - truth[k][0]).abs());
            e[1] = e[1].max((s.base.velocity_m_s[k] - truth[k][1]).abs());
            e[2] = e[2].max((s.base.acceleration_m_s2[k] - truth[k][2]).abs());
            e[3] = e[3].max((s.upper_body.position_m[k] - (truth[k][0] + body_offset[k])).abs());
            e[4] = e[4].max((s.upper_body.velocity_m_s[k] - truth[k][1]).abs());
            e[5] = e[5].max((s.upper_body.acceleration_m_s2[k] - truth[k][2]).abs());
        }
    }
    e
}

fn body_offset() -> [f64; 2] {
    pepper().leg.body_offset(&[0.05, -0.1, 0.03]).0
}

#[test]
fn correct_jerk_from_the_exact_initial_state_is_exact() {
    // With a0 = 0 the observer's initial state (velocity from the odometry,
    // acceleration 0) is the truth; with the true jerk applied the prediction is
    // the truth, so the estimate stays exact. The base position carries only the
    // odometry's trapezoidal error, -jerk dt^2 t / 12 (the wheel speeds are sampled).
    let settings = ObserverSettings::default();
    let model = pepper();
    let legs = [0.05, -0.1, 0.03];
    let mut observer = Observer::new(&model, settings).unwrap();
    let jerk = [0.3, -0.2];
    let cubic = Cubic {
        p0: [0.0, 0.0],
        v0: [0.1, -0.05],
        a0: [0.0, 0.0],
        jerk,
    };
    let b0 = model.leg.base_com();
    observer.reset(&omnimpc_observer::ObserverReset {
        ground_origin_m: [-b0[0], -b0[1]],
        ..Default::default()
    });
    let offset = body_offset();
    let seconds = 2.0;
    for k in 0..=200u64 {
        let t = k as f64 * PERIOD_S;
        let s = cubic.at(t);
        let twist = BaseTwist {
            vx_m_s: s[0][1],
            vy_m_s: s[1][1],
            wz_rad_s: 0.0,
        };
        let applied = AppliedCommand {
            base_jerk_m_s3: if k == 0 { [0.0; 2] } else { jerk },
            upper_body_jerk_m_s3: if k == 0 { [0.0; 2] } else { jerk },
            base_twist: twist,
        };
        let f = frame(
            k,
            wheel_speeds(&model, twist),
            legs,
            [s[0][2], s[1][2], 9.81],
            [0.0; 3],
        );
        let e = observer.update(&f, &applied).unwrap();
        for i in 0..2 {
            let trapezoid = jerk[i].abs() * PERIOD_S * PERIOD_S * t / 12.0;
            assert!(
                (e.base.position_m[i] - s[i][0]).abs() <= trapezoid + 1e-12,
                "t {t} axis {i}"
            );
            assert!(
                (e.base.velocity_m_s[i] - s[i][1]).abs() < 1e-12,
                "t {t} axis {i}"
            );
            assert!(
                (e.base.acceleration_m_s2[i] - s[i][2]).abs() < 1e-9,
                "t {t} axis {i}"
            );
            // The upper body is measured relative to the estimated base, so it
            // inherits the base's trapezoidal position error (filtered).
            // (The filter follows that slow ramp with a lag of ~ its rate times
            // the filter's time constant: < 1e-7 m here.)
            assert!((e.upper_body.position_m[i] - (s[i][0] + offset[i])).abs() <= trapezoid + 1e-7);
            assert!(
                (e.upper_body.velocity_m_s[i] - s[i][1]).abs() < 1e-5,
                "t {t} axis {i}"
            );
            assert!(
                (e.upper_body.acceleration_m_s2[i] - s[i][2]).abs() < 1e-3,
                "t {t} axis {i}"
            );
        }
        if t >= seconds {
            break;
        }
    }
}

#[test]
fn unknown_initial_acceleration_is_learnt_from_the_feedback() {
    // a0_y = 0.1 m/s^2 but the observer starts at 0: correct jerk, the error decays.
    // The base's acceleration correction is off by default (velocity-servoed
    // base); these tests exercise the filter with it on.
    let no_dead_band = ObserverSettings {
        base_acceleration_feedback: 1.0,
        // The plain filter: no velocity band (docs/observer.md).
        base_velocity_lag_band_s: 0.0,
        dead_band_m: [0.0, 0.0],
        ..ObserverSettings::default()
    };
    let run_a = run(TRAJECTORY.jerk, TRAJECTORY.jerk, 3.0, no_dead_band);
    let early = max_errors(&run_a[..5], 0.0, body_offset());
    let late = max_errors(&run_a, 1.0, body_offset());
    assert!(early[2] > 0.05, "the transient exists: {early:?}");
    assert!(late[1] < 1e-5 && late[2] < 1e-3, "base converged: {late:?}");
    assert!(
        late[3] < 1e-5 && late[4] < 1e-4 && late[5] < 2e-3,
        "upper body converged: {late:?}"
    );
    // The upper body is estimated relative to the base, so the base's learnt
    // acceleration carries it along: with the default dead band too, c - b stays
    // exact and the upper body has exactly the base's (odometry) position error.
    let run_b = run(
        TRAJECTORY.jerk,
        TRAJECTORY.jerk,
        3.0,
        ObserverSettings {
            base_acceleration_feedback: 1.0,
            base_velocity_lag_band_s: 0.0,
            ..ObserverSettings::default()
        },
    );
    let late = max_errors(&run_b, 1.5, body_offset());
    assert!(late[3] <= late[0] + 1e-12, "c - b exact: {late:?}");
    assert!(
        late[4] < 1e-4 && late[5] < 2e-3,
        "upper body rates converged: {late:?}"
    );
}

#[test]
fn wrong_jerk_converges_to_the_closed_form_bias_under_feedback() {
    // The base's acceleration correction is off by default (velocity-servoed
    // base); the closed form below is that of the full critically damped filter.
    let dj = 0.5; // m/s^3 error on both axes
    let wrong = [TRAJECTORY.jerk[0] + dj, TRAJECTORY.jerk[1] + dj];
    let settings = ObserverSettings {
        base_acceleration_feedback: 1.0,
        // The plain filter: no velocity band (docs/observer.md).
        base_velocity_lag_band_s: 0.0,
        upper_body_position_feedback: 0.5,
        ..ObserverSettings::default()
    };
    let model = pepper();
    let observer = Observer::new(&model, settings.clone()).unwrap();
    let (base_gains, body_gains) = observer.feedback_gains();
    let dt = PERIOD_S;
    // Open loop the acceleration error would be dj * t = 2 m/s^2 at 4 s; the
    // feedback leaves a constant bias. A steady state of prediction + correction
    // gives, for the velocity-measured base (gains alpha, beta):
    //   e_a = dj dt (alpha / beta - 1/2),  e_v = (1 - alpha) dj dt^2 / beta,
    // and for the position-measured c - b (alpha, beta, gamma):
    //   e_a = dj dt (beta / gamma - 1/2).
    let ea_base = dj * dt * (base_gains.measured / base_gains.first_derivative - 0.5);
    let ev_base = (1.0 - base_gains.measured) * dj * dt * dt / base_gains.first_derivative;
    let ea_body = dj * dt * (body_gains.first_derivative / body_gains.second_derivative - 0.5);

    // (a) Both jerks wrong by dj: the base carries the bias, c - b is exact, so
    // the upper body has the base's errors.
    let run_a = run(wrong, wrong, 4.0, settings.clone());
    let (t_end, last) = run_a.last().copied().unwrap();
    let truth = TRAJECTORY.at(t_end);
    for k in 0..2 {
        let ea = last.base.acceleration_m_s2[k] - truth[k][2];
        let ev = last.base.velocity_m_s[k] - truth[k][1];
        assert!(
            (ea - ea_base).abs() < 0.02 * ea_base.abs(),
            "axis {k}: base acc error {ea} vs {ea_base}"
        );
        assert!(
            (ev - ev_base).abs() < 0.02 * ev_base.abs(),
            "axis {k}: base vel error {ev} vs {ev_base}"
        );
        let eac = last.upper_body.acceleration_m_s2[k] - truth[k][2];
        assert!(
            (eac - ea).abs() < 1e-6,
            "axis {k}: upper body {eac} vs base {ea}"
        );
        assert!(ea.abs() < 0.1, "bounded, not the open loop's 2 m/s^2");
    }
    // Not drifting: the errors at 2 s and 4 s agree.
    let mid = max_errors(&run_a[190..=200], 0.0, body_offset());
    let end = max_errors(&run_a[390..], 0.0, body_offset());
    for i in [1, 2, 4, 5] {
        assert!(
            (mid[i] - end[i]).abs() < 0.02 * end[i].max(1e-6),
            "quantity {i}: {mid:?} vs {end:?}"
        );
    }

    // (b) Only the upper body's jerk wrong: the base is exact and c carries the
    // bias of the c - b filter (the posture reading is constant, so the dead
    // band holds it and changes nothing).
    let run_b = run(TRAJECTORY.jerk, wrong, 4.0, settings);
    let (t_end, last) = run_b.last().copied().unwrap();
    let truth = TRAJECTORY.at(t_end);
    for k in 0..2 {
        assert!((last.base.acceleration_m_s2[k] - truth[k][2]).abs() < 1e-9);
        let eac = last.upper_body.acceleration_m_s2[k] - truth[k][2];
        assert!(
            (eac - ea_body).abs() < 0.05 * ea_body.abs(),
            "axis {k}: body acc error {eac} vs {ea_body}"
        );
        assert!(eac.abs() < 0.1);
    }
}
