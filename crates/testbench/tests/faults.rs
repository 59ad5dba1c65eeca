//! The fault table (`cargo xtask faults`, docs/faults.md): every fault on
//! the course and at a standstill gives finite commands, no fall, and the
//! outcome and diagnostics docs/faults.md claims.

use omnimpc_controller::Config;
use omnimpc_testbench::faults::{Fault, FaultRow, Outcome, Scenario, run_fault};

/// Every row, on two threads (the runs are independent and deterministic).
fn rows() -> Vec<FaultRow> {
    let cases: Vec<(Fault, Scenario)> = Fault::all()
        .into_iter()
        .flat_map(|f| Scenario::ALL.map(|s| (f, s)))
        .collect();
    let (a, b) = cases.split_at(cases.len() / 2);
    let config = Config::default();
    let run = |cases: &[(Fault, Scenario)]| -> Vec<FaultRow> {
        cases
            .iter()
            .map(|&(f, s)| run_fault(f, s, &config).unwrap())
            .collect()
    };
    std::thread::scope(|scope| {
        let left = scope.spawn(|| run(a));
        let right = run(b);
        let mut rows = left.join().unwrap();
        rows.extend(right);
        rows
    })
}

fn row<'a>(rows: &'a [FaultRow], fault: &str, scenario: &str) -> &'a FaultRow {
    rows.iter()
        .find(|r| r.fault == fault && r.scenario == scenario)
        .unwrap_or_else(|| panic!("no row {fault} / {scenario}"))
}

fn said(r: &FaultRow, key: &str) -> u64 {
    r.diagnostics.get(key).copied().unwrap_or(0)
}

#[test]
fn every_fault_gives_finite_commands_no_fall_and_the_documented_outcome() {
    let rows = rows();
    assert_eq!(rows.len(), 2 * Fault::all().len());
    for r in &rows {
        println!("{r:?}");
        assert_eq!(r.non_finite_commands, 0, "non-finite command: {r:?}");
        // Every fault here leaves a safe stop possible: none may end in a fall.
        assert_ne!(r.outcome, Outcome::Fell, "fell: {r:?}");
        assert!(r.max_tilt_deg < 2.0, "tilted: {r:?}");
        assert!(r.resumed, "control did not resume: {r:?}");
        assert!(
            r.worst_wheel_command_rad_s.is_finite() && r.worst_leg_command_step_rad < 0.01,
            "{r:?}"
        );
        // The only safe stop: the capped solver failing while the robot drives.
        let expected = if r.fault == "solver_iteration_cap" && r.scenario == "course" {
            Outcome::SafeStop
        } else {
            Outcome::KeptGoing
        };
        assert_eq!(r.outcome, expected, "{r:?}");
    }
    for scenario in ["course", "standstill"] {
        let none = row(&rows, "none", scenario);
        assert!(none.diagnostics.is_empty(), "{none:?}");
        // Time faults: rejected, not the reference, resumed within the
        // documented cycles (docs/observer.md "Time faults").
        for (fault, key, rejected) in [
            ("clock_forward_10s", "frame_time:jump", 1),
            ("clock_back_1s", "frame_time:backwards", 1),
            ("driver_restart", "frame_time:resync_timeline", 3),
        ] {
            let r = row(&rows, fault, scenario);
            assert!(said(r, key) >= 1, "{r:?}");
            assert_eq!(said(r, "fault:observer_rejected"), rejected, "{r:?}");
            assert_eq!(r.last_fault_cycle, rejected, "{r:?}");
        }
        // A dropout beyond max_frame_interval_s re-initialises as a gap.
        assert_eq!(
            said(row(&rows, "dropout_50ms", scenario), "frame_time:gap"),
            0
        );
        for fault in ["dropout_200ms", "dropout_1000ms"] {
            let r = row(&rows, fault, scenario);
            assert_eq!(said(r, "frame_time:gap"), 1, "{r:?}");
            assert_eq!(r.fault_cycles, 0, "{r:?}");
        }
        // NaN bursts: each of the burst's 10 frames has a group rejected,
        // and the plan stays fresh.
        for group in ["wheels", "leg_joints", "accelerometer", "gyroscope"] {
            let r = row(&rows, &format!("nan_{group}"), scenario);
            assert_eq!(said(r, "sensor_rejected"), 10, "{r:?}");
            assert_eq!(r.fault_cycles, 0, "{r:?}");
        }
    }
    // The capped solver: failures, the hold, then the safe stop, on the
    // course; the standstill's warm-started solves stay under the cap.
    let capped = row(&rows, "solver_iteration_cap", "course");
    assert!(said(capped, "fault:solver_failed") > 0, "{capped:?}");
    assert!(said(capped, "fallback:stopping") > 0, "{capped:?}");
    assert!(capped.final_speed_m_s < 0.05, "{capped:?}");
    // The smallest limits keep the robot (nearly) in place.
    let smallest = row(&rows, "limits_smallest", "course");
    assert!(smallest.travel_m < 0.01, "{smallest:?}");
}
