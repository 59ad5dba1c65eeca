//! Issue 19, a push still acting when the tilt is confirmed
//! (docs/supervisor.md, "A push still acting"), on the simulated Pepper:
//! the disturbance estimated from the tilt's motion is there while the push
//! acts and gone once the robot is back on three wheels, and a 0.15 s push
//! at 135° of 80 % of the physical limit is recovered by the default
//! strategy.
//!
//! `cargo test --release -p omnimpc-testbench --test push_disturbance`

use omnimpc_supervisor::RecoveryStrategy;
use omnimpc_testbench::plant_variant::sweep_variants;
use omnimpc_testbench::push::{PushRun, run_push_observed};
use omnimpc_testbench::push_sweep::physical_limits;

#[test]
fn a_push_at_135_degrees_of_80_percent_of_the_limit_is_recovered() {
    let duration_s = 0.15;
    let variants = sweep_variants();
    let nominal = variants.iter().find(|v| v.name == "nominal").unwrap();
    let limit_n_s = physical_limits(nominal, duration_s, &[135.0]).unwrap()[0].0;
    let impulse_n_s = 0.8 * limit_n_s;
    let run = PushRun::new(
        impulse_n_s / duration_s,
        duration_s,
        135.0,
        0.0,
        Some(RecoveryStrategy::Unified),
    );
    let (mut during_push, mut after_landing): (f64, f64) = (0.0, 0.0);
    let summary = run_push_observed(&run, |controller, truth| {
        let Some(c) = controller else { return };
        let d = c.diagnostics().tilt_disturbance_rad_s2;
        assert!(
            d.is_finite() && d >= 0.0,
            "{d} rad/s² at {} s",
            truth.time_s
        );
        if truth.time_s <= 1.0 + duration_s {
            during_push = during_push.max(d);
        } else if truth.time_s > 3.0 {
            after_landing = after_landing.max(d);
        }
    })
    .expect("push");
    assert!(summary.recovered, "{impulse_n_s} N·s at 135°: {summary:?}");
    // The push's moment over the tilt inertia is some 10 rad/s²; the
    // estimate reaches a good part of it before the push ends.
    assert!(during_push > 3.0, "{during_push} rad/s² during the push");
    assert_eq!(after_landing, 0.0);
}
