//! Issue 23's acceptance: the closed loop tracks the reference as given close
//! to the causal floor of the configured limits (crates/testbench/src/meters/floor.rs),
//! stops without reversing, turns without yaw-rate overshoot or sideways
//! drift, and estimates the slope, on the nominal plant and every plant
//! variant, with the default configuration. Run with `--release` (about a
//! minute of simulation).
//!
//! The stops without reversing come from the observer's velocity band
//! widened with the model's acceleration (`observer.base_velocity_lag_band_s`,
//! 0.04 s): without it ([`no_lag_band`]) the 0.5 m/s step stop reverses at
//! 3.4 cm/s.

use omnimpc_controller::Config;
use omnimpc_sim::SimSettings;
use omnimpc_testbench::courses::{
    VariantRun, limits_course, loose_configuration, loose_limits, loose_plant, run_on_variant,
    slope_course,
};
use omnimpc_testbench::plant_variant::{NamedVariant, sweep_variants};

/// The defaults without the acceleration-widened velocity band.
fn no_lag_band() -> Config {
    let mut config = Config::default();
    config.observer.base_velocity_lag_band_s = 0.0;
    config
}

fn nominal() -> NamedVariant {
    sweep_variants().swap_remove(0)
}

fn slope_5_uphill(sim: &SimSettings) -> SimSettings {
    SimSettings {
        slope_pitch_deg: 5.0,
        ..sim.clone()
    }
}

fn check_balance(what: &str, run: &VariantRun, min_cop_margin_m: f64) {
    let s = &run.summary;
    assert!(!s.fallen && s.wheels_lifted == 0, "{what}: {s:?}");
    assert!(
        s.min_cop_margin_m >= min_cop_margin_m,
        "{what}: true CoP margin {} < {min_cop_margin_m}",
        s.min_cop_margin_m
    );
}

/// The floors themselves, against the issue's figures from another
/// implementation: about 0.11 m/s at the default limits (0.107 with the yaw
/// rate kept), 0.067 m/s at the looser ones.
#[test]
fn the_floors_are_the_issues() {
    let v = nominal();
    let course = limits_course();
    let default = run_on_variant(&v, &Config::default(), &v.sim, &course).unwrap();
    let f = default.summary.floor_rms_m_s;
    assert!((0.105..0.115).contains(&f), "default floor {f}");
    let loose_config = loose_limits(&Config::default());
    let loose = run_on_variant(&v, &loose_config, &loose_plant(&v.sim), &course).unwrap();
    let f = loose.summary.floor_rms_m_s;
    assert!((0.064..0.070).contains(&f), "loose floor {f}");
}

/// The defaults: near the floor, balanced, no yaw-rate overshoot, no
/// sideways drift beyond 1 cm/s, the step stop reverses below 1 cm/s (0.85
/// measured); without the widened band it reverses at 3.4 cm/s.
#[test]
fn the_limits_course_on_the_nominal_plant_is_near_the_floor_and_stops_without_reversing() {
    let v = nominal();
    let run = run_on_variant(&v, &Config::default(), &v.sim, &limits_course()).unwrap();
    let s = &run.summary;
    assert!(s.floor_ratio <= 1.15, "ratio {}", s.floor_ratio);
    check_balance("default limits", &run, 0.02);
    assert!(
        s.max_yaw_rate_overshoot_rad_s <= 0.01,
        "yaw overshoot {}",
        s.max_yaw_rate_overshoot_rad_s
    );
    assert!(
        s.max_sideways_drift_m_s <= 0.01,
        "{}",
        s.max_sideways_drift_m_s
    );
    assert!(
        s.max_overshoot_m_s <= 0.01,
        "reverse {}",
        s.max_overshoot_m_s
    );
    let before = run_on_variant(&v, &no_lag_band(), &v.sim, &limits_course()).unwrap();
    assert!(
        before.summary.max_overshoot_m_s > 0.02,
        "without the widened band: reverse {}",
        before.summary.max_overshoot_m_s
    );
}

/// The looser limits with their horizon and margins
/// ([`loose_configuration`]: 0.05 s jerk samples over the same 1.6 s, 4 cm
/// support margins): within 1.15x of the floor (1.10 measured), 2 cm of true
/// CoP margin, no lift. With only the limits changed (0.1 s samples, 2 cm
/// margins) the plan approaches each new reference as a first-order lag and
/// stays at about 1.22x: asserted worse, so the test shows what the sampling
/// buys.
#[test]
fn the_limits_course_at_looser_limits() {
    let v = nominal();
    let plant = loose_plant(&v.sim);
    let course = limits_course();
    let run = run_on_variant(
        &v,
        &loose_configuration(&Config::default()),
        &plant,
        &course,
    )
    .unwrap();
    let s = &run.summary;
    assert!(s.floor_ratio <= 1.15, "ratio {}", s.floor_ratio);
    check_balance("looser limits", &run, 0.02);
    assert!(
        s.max_overshoot_m_s <= 0.025,
        "reverse {}",
        s.max_overshoot_m_s
    );
    assert!(
        s.max_sideways_drift_m_s <= 0.01,
        "{}",
        s.max_sideways_drift_m_s
    );
    let coarse = run_on_variant(&v, &loose_limits(&Config::default()), &plant, &course).unwrap();
    assert!(
        coarse.summary.floor_ratio > s.floor_ratio + 0.05,
        "0.1 s samples {} against 0.05 s {}",
        coarse.summary.floor_ratio,
        s.floor_ratio
    );
    check_balance("looser limits, 0.1 s samples", &coarse, 0.02);
}

/// Slopes of 5° and 8° uphill, downhill and across (the slope rolled to
/// the left): within 1.2x of the floor, no lift, the slope estimate within
/// 0.3° from 0.5 s on, the stop reversing below 1 cm/s. The true CoP margin
/// is asserted at 2 cm except 8° downhill, where gravity alone takes most of
/// it (0.78 cm measured; a lift is still refused).
#[test]
fn the_slope_course_on_the_nominal_plant_up_down_and_across() {
    let v = nominal();
    for (pitch, roll, min_margin) in [
        (5.0, 0.0, 0.02),
        (8.0, 0.0, 0.02),
        (-8.0, 0.0, 0.005),
        (0.0, 8.0, 0.02),
    ] {
        let name = format!("pitch {pitch}°, roll {roll}°");
        let sim = SimSettings {
            slope_pitch_deg: pitch,
            slope_roll_deg: roll,
            ..v.sim.clone()
        };
        let run = run_on_variant(&v, &Config::default(), &sim, &slope_course()).unwrap();
        let s = &run.summary;
        assert!(s.floor_ratio <= 1.2, "{name}: ratio {}", s.floor_ratio);
        assert!(
            run.max_slope_error_rad <= 0.3f64.to_radians(),
            "{name}: slope error {}°",
            run.max_slope_error_rad.to_degrees()
        );
        check_balance(&name, &run, min_margin);
        assert!(
            s.max_overshoot_m_s <= 0.01,
            "{name}: {}",
            s.max_overshoot_m_s
        );
    }
}

/// Every plant variant with the defaults (without the widened band the 20
/// ms sensor latency gave 1.43x on the limits course): within 1.3x of the
/// floor on the limits course and 1.2x on the 5° slope course, no lift, the
/// slope estimate within 0.3° from 0.5 s on.
#[test]
fn every_plant_variant_tracks_near_the_floor() {
    let config = Config::default();
    let mut failures = Vec::new();
    for v in sweep_variants() {
        let flat = run_on_variant(&v, &config, &v.sim, &limits_course()).unwrap();
        let slope = run_on_variant(&v, &config, &slope_5_uphill(&v.sim), &slope_course()).unwrap();
        let (f, s) = (&flat.summary, &slope.summary);
        if f.floor_ratio > 1.3 || f.wheels_lifted > 0 || f.fallen {
            failures.push(format!("{}: limits course {f:?}", v.name));
        }
        if s.floor_ratio > 1.2 || s.wheels_lifted > 0 || s.fallen {
            failures.push(format!("{}: slope course {s:?}", v.name));
        }
        if slope.max_slope_error_rad > 0.3f64.to_radians() {
            failures.push(format!(
                "{}: slope error {}°",
                v.name,
                slope.max_slope_error_rad.to_degrees()
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
