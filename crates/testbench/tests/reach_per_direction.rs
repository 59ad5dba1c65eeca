//! The reach of the default strategy per push direction (issue 19): on the
//! nominal plant, a push of 0.15 s at 0.9 m of 80 % of the physical limit
//! of its direction (`omnimpc_model::RecoveryLimit`, the time-optimal
//! motion of the model, independent of the controller) is recovered in each
//! of the eight directions (docs/supervisor.md, "The push sweep over plant
//! variants"), and the forward one falls without the choice of the last
//! impact sample when none is feasible.

use omnimpc_supervisor::RecoveryStrategy;
use omnimpc_testbench::plant_variant::select_variants;
use omnimpc_testbench::push::{PushRun, PushSummary, run_push};
use omnimpc_testbench::push_sweep::physical_limits;

const DURATION_S: f64 = 0.15;

fn push(direction_deg: f64, impulse_n_s: f64, latest: bool) -> PushRun {
    let mut run = PushRun::new(
        impulse_n_s / DURATION_S,
        DURATION_S,
        direction_deg,
        0.0,
        Some(RecoveryStrategy::Unified),
    );
    run.config.supervisor.infeasible_latest_impact = latest;
    run.time_planning = false;
    run
}

fn line(s: &PushSummary) -> String {
    format!(
        "{:.0} deg, {:.1} N s: max tilt {:.2} deg, {:.2} s on two wheels, modes {:?}, recovered {}, fallen {}, IK failures {}",
        s.direction_deg,
        s.force_n * DURATION_S,
        s.max_tilt_deg,
        s.time_on_two_wheels_s,
        s.modes,
        s.recovered,
        s.fallen,
        s.leg_ik_failures
    )
}

#[test]
fn pushes_of_80_percent_of_the_limit_are_recovered_in_every_direction_and_the_forward_one_needs_the_late_impact()
 {
    let nominal = &select_variants("nominal").expect("the nominal plant")[0];
    let directions = [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0];
    let limits = physical_limits(nominal, DURATION_S, &directions).expect("limits");
    let mut cases: Vec<(f64, f64, bool)> = directions
        .iter()
        .zip(&limits)
        .map(|(&d, &(limit, _))| (d, 0.8 * limit, true))
        .collect();
    cases.push((0.0, 0.8 * limits[0].0, false));
    let runs: Vec<PushRun> = cases.iter().map(|&(d, j, l)| push(d, j, l)).collect();
    let (a, b) = runs.split_at(runs.len().div_ceil(2));
    let summaries = std::thread::scope(|s| {
        let left = s.spawn(|| a.iter().map(|r| run_push(r).unwrap()).collect::<Vec<_>>());
        let right: Vec<_> = b.iter().map(|r| run_push(r).unwrap()).collect();
        let mut out = left.join().unwrap();
        out.extend(right);
        out
    });
    for (s, &(_, _, latest)) in summaries.iter().zip(cases.iter()) {
        println!("latest {latest}: {}", line(s));
        assert_eq!(s.leg_ik_failures, 0, "{}", line(s));
        if latest {
            assert!(s.recovered && !s.fallen, "not recovered: {}", line(s));
        } else {
            assert!(s.fallen, "recovered without the late impact: {}", line(s));
        }
    }
}
