//! Closed-loop pushes on the simulated Pepper (issue 7's "Must show"): the
//! supervisor's tilt recovery against the plant's ground truth.

use omnimpc_supervisor::RecoveryStrategy;
use omnimpc_testbench::push::{PushRun, PushSummary, run_push};

/// Run `runs` on two threads (the cases are independent and deterministic).
fn run_all(runs: Vec<PushRun>) -> Vec<PushSummary> {
    let half = runs.len().div_ceil(2);
    let (a, b) = runs.split_at(half);
    std::thread::scope(|s| {
        let left = s.spawn(|| a.iter().map(|r| run_push(r).unwrap()).collect::<Vec<_>>());
        let right: Vec<_> = b.iter().map(|r| run_push(r).unwrap()).collect();
        let mut out = left.join().unwrap();
        out.extend(right);
        out
    })
}

fn line(s: &PushSummary) -> String {
    format!(
        "{} {:.0} N {:.0} deg slope {:.0}: max tilt {:.2} deg, {:.2} s on two wheels, impact {:.3} rad/s, travel {:.3} m, modes {:?}, {} transitions after landing, recovered {}, fallen {}",
        s.strategy,
        s.force_n,
        s.direction_deg,
        s.slope_deg,
        s.max_tilt_deg,
        s.time_on_two_wheels_s,
        s.impact_velocity_rad_s,
        s.base_travel_m,
        s.modes,
        s.transitions_after_landing,
        s.recovered,
        s.fallen
    )
}

fn assert_recovered(s: &PushSummary) {
    println!("{}", line(s));
    assert!(!s.fallen, "fell: {}", line(s));
    assert!(s.recovered, "not recovered within 3 s: {}", line(s));
    // a push that really tips the robot (beyond 1 deg) is seen as a tilt
    // (pushed backward, the rear wheel 0.17 m behind the base keeps it on
    // three wheels: the base just rolls with the push)
    assert!(
        s.max_tilt_deg < 1.0 || s.modes.iter().any(|m| m == "tilting"),
        "no tilt detected: {}",
        line(s)
    );
    // After landing: landing -> balanced, or at most one re-tilt (the
    // lifted wheel bouncing: landing -> tilting -> landing -> balanced); no
    // oscillation, and the run ends balanced.
    assert!(
        s.transitions_after_landing <= 3,
        "modes oscillated after landing: {}",
        line(s)
    );
    assert_eq!(s.final_mode, "balanced", "{}", line(s));
}

#[test]
fn sixty_newtons_from_eight_directions_are_recovered_by_the_supervisor_and_both_unified_strategies()
{
    let mut runs = Vec::new();
    for strategy in [
        RecoveryStrategy::Supervisor,
        RecoveryStrategy::Unified,
        RecoveryStrategy::UnifiedSearch,
    ] {
        for k in 0..8 {
            runs.push(PushRun::new(
                60.0,
                0.2,
                k as f64 * 45.0,
                0.0,
                Some(strategy),
            ));
        }
    }
    for s in run_all(runs) {
        assert_recovered(&s);
    }
}

#[test]
fn eighty_newtons_backward_is_recovered_and_fells_the_uncontrolled_robot_forward() {
    let runs = vec![
        PushRun::new(80.0, 0.2, 180.0, 0.0, Some(RecoveryStrategy::Unified)),
        PushRun::new(80.0, 0.2, 0.0, 0.0, None),
    ];
    let out = run_all(runs);
    assert_recovered(&out[0]);
    println!("{}", line(&out[1]));
    assert!(
        out[1].fallen,
        "the uncontrolled robot stood: {}",
        line(&out[1])
    );
}

#[test]
fn sixty_newtons_downhill_and_uphill_on_a_five_degree_slope_are_recovered() {
    // The ground rises towards +x: pushed towards 180 deg the robot is pushed
    // downhill, towards 0 deg uphill (it tips about the front edge; it stayed
    // on two wheels for 2.7 s while the impact row was wrong).
    let mut runs = Vec::new();
    for strategy in [RecoveryStrategy::Supervisor, RecoveryStrategy::Unified] {
        for direction in [180.0, 0.0] {
            runs.push(PushRun::new(60.0, 0.2, direction, 5.0, Some(strategy)));
        }
    }
    for s in run_all(runs) {
        assert_recovered(&s);
    }
}
