//! Issue 19, items 3 and 4, on the simulated Pepper:
//! - the quick push sweep's pushes on the nominal plant (8 directions, 8 /
//!   12 / 16 N·s for 0.15 s, every strategy) make the leg IK fail in no
//!   cycle (the MPC bounds `c - b` by the leg's reach box, the actuation
//!   clamps the target to it);
//! - an impact closer than one sample hands the tilting cycle over to the
//!   landing plan: every such cycle predicts the impact within one sampling
//!   period, and the true tilt is then small.
//!
//! `cargo test --release -p omnimpc-testbench --test reach_and_impacts`

use omnimpc_controller::Config;
use omnimpc_supervisor::RecoveryStrategy;
use omnimpc_testbench::push::{PushRun, PushSummary, run_push_observed};
use omnimpc_testbench::push_sweep::{SweepGrid, run_sweep};

#[test]
fn no_push_of_the_quick_sweep_makes_the_leg_ik_fail() {
    let mut grid = SweepGrid::quick();
    grid.variants = vec!["nominal".into()];
    let records = run_sweep(&grid, None, 2, |_| {}).expect("sweep");
    assert_eq!(records.len(), 8 * 3 * 4);
    let mut tilted = 0;
    for r in &records {
        let s: PushSummary = r.get().expect("summary");
        assert_eq!(s.leg_ik_failures, 0, "{}", r.case);
        tilted += usize::from(s.tilting_cycles > 0);
    }
    // The pushes do tilt the robot (the recovery modes, where the IK used
    // to fail, are exercised).
    assert!(tilted >= 30, "{tilted} pushes tilted");
}

#[test]
fn an_impact_closer_than_one_sample_hands_over_to_the_landing_plan() {
    let period_s = Config::default().mpc.horizon.sampling_period_s;
    let mut handovers = 0;
    for direction_deg in [0.0, 90.0, 135.0] {
        let run = PushRun::new(
            60.0,
            0.2,
            direction_deg,
            0.0,
            Some(RecoveryStrategy::Unified),
        );
        let mut largest_true_tilt_rad: f64 = 0.0;
        let summary = run_push_observed(&run, |controller, truth| {
            let Some(c) = controller else { return };
            let d = c.diagnostics();
            if d.landing_handover {
                assert_eq!(d.mode_name(), "tilting");
                assert!(
                    d.impact_time_s >= 0.0 && d.impact_time_s <= period_s,
                    "{direction_deg}°: predicted impact in {} s",
                    d.impact_time_s
                );
                largest_true_tilt_rad = largest_true_tilt_rad.max(truth.tilt_rad);
                handovers += 1;
            }
        })
        .expect("push");
        assert!(summary.recovered, "{direction_deg}°: {summary:?}");
        // Within one sample of the impact the tilt is a degree or two at most.
        assert!(
            largest_true_tilt_rad < 0.04,
            "{direction_deg}°: true tilt {largest_true_tilt_rad} rad at a handover"
        );
    }
    assert!(
        handovers > 0,
        "no tilting cycle was within a sample of its impact"
    );
}
