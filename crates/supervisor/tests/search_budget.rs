//! The anytime impact search (issue 19, bounded time): with a fake clock,
//! a budget that allows only some candidates keeps the best of those solved,
//! takes them best first, and one that is never reached changes nothing.

use std::sync::Arc;

use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::{
    ActiveSetSettings, ActiveSetSolver, MpcSettings, MpcState, QpError, TiltState,
};
use omnimpc_supervisor::{
    Deadline, FakeClock, ImpactSearch, RecoveryStrategy, SendSolver, SupervisorSettings,
};

fn tilted_state(model: &RobotModel, angle: f64, rate: f64) -> MpcState {
    let mut s = MpcState::at_rest(model, model.base_mass_position_m(), 0.0);
    s.tilt = Some(TiltState {
        lifted_wheel: 2,
        angle_rad: angle,
        rate_rad_s: rate,
    });
    s
}

fn search(model: &RobotModel, strategy: RecoveryStrategy, threads: usize) -> ImpactSearch {
    let config = SupervisorSettings::default().recovery_config(&MpcSettings::default());
    let mut make = || -> Result<SendSolver, QpError> {
        Ok(Box::new(
            ActiveSetSolver::new(ActiveSetSettings::default())?,
        ))
    };
    ImpactSearch::new(
        model,
        &config,
        model.flat_gravity(),
        strategy,
        threads,
        0.002,
        0.1,
        0.05,
        &mut make,
    )
    .expect("search")
}

/// A deadline on a fake clock that advances `step_ns` per read.
fn deadline(step_ns: u64, budget_ns: u64) -> Deadline {
    Deadline::new(Arc::new(FakeClock::new(0, step_ns)), budget_ns)
}

#[test]
fn a_budget_never_reached_gives_the_unbounded_search() {
    let model = RobotModel::pepper().unwrap();
    for strategy in [
        RecoveryStrategy::Unified,
        RecoveryStrategy::UnifiedSearch,
        RecoveryStrategy::Supervisor,
    ] {
        let (mut a, mut b) = (search(&model, strategy, 1), search(&model, strategy, 2));
        for k in 0..8 {
            let state = tilted_state(&model, 0.03 - 0.003 * k as f64, 0.2 - 0.05 * k as f64);
            let free = a.solve(&state);
            let bounded = b.solve_within(&state, Some(&deadline(1, u64::MAX / 2)));
            assert!(!bounded.budget_spent, "{strategy:?} cycle {k}");
            assert_eq!(
                (free.index, free.objective.to_bits(), free.qp_count),
                (bounded.index, bounded.objective.to_bits(), bounded.qp_count),
                "{strategy:?} cycle {k}"
            );
        }
    }
}

#[test]
fn a_spent_budget_keeps_the_best_of_the_candidates_solved_best_first() {
    let model = RobotModel::pepper().unwrap();
    let state = tilted_state(&model, 0.03, 0.3);
    // The reference: every candidate.
    let mut full = search(&model, RecoveryStrategy::Unified, 1);
    let all = full.solve(&state);
    assert_eq!(all.qp_count, 16);
    let outcome = |s: &ImpactSearch, i: usize| s.outcome(2, i).expect("candidate");

    // Each clock read advances 1 µs and a solve reads it twice: with a
    // budget of 9 µs the first candidate (always solved) and then those
    // that still fit are taken.
    for threads in [1, 2] {
        let mut cut = search(&model, RecoveryStrategy::Unified, threads);
        let first = cut.solve_within(&state, Some(&deadline(1_000, 9_000)));
        assert!(first.budget_spent, "{threads} threads");
        assert!(
            first.qp_count >= 1 && first.qp_count < 16,
            "{threads} threads: {}",
            first.qp_count
        );
        let solved: Vec<usize> = (0..16).filter(|&i| outcome(&cut, i).solved).collect();
        assert_eq!(solved.len() as u32, first.qp_count);
        // The chosen one is the best of those solved, with the full search's
        // cost for that candidate (each candidate's solve depends only on
        // its own history).
        assert!(solved.contains(&first.index));
        for &i in &solved {
            assert!(
                outcome(&cut, i).objective.to_bits() == outcome(&full, i).objective.to_bits(),
                "candidate {i}"
            );
            assert!(
                !outcome(&cut, i).feasible
                    || !outcome(&cut, first.index).feasible
                    || outcome(&cut, i).objective >= first.objective
            );
        }
        // Best first: without a previous choice the search starts from the
        // impact sample the state schedules and goes outward, so what was
        // solved is one contiguous run of samples.
        assert_eq!(solved.last().unwrap() - solved[0] + 1, solved.len());

        // Next cycle, the previous choice comes first: a budget that allows
        // a single solve returns it.
        let next = cut.solve_within(&state, Some(&deadline(1_000_000, 1)));
        assert!(next.budget_spent && next.qp_count == 1);
        assert_eq!(next.index, first.index);
    }
}

#[test]
fn the_descent_and_the_schedule_stop_at_the_budget_too() {
    let model = RobotModel::pepper().unwrap();
    let state = tilted_state(&model, 0.04, 0.4);
    for strategy in [
        RecoveryStrategy::UnifiedSearch,
        RecoveryStrategy::Supervisor,
    ] {
        let mut s = search(&model, strategy, 1);
        let free = s.solve(&state);
        let mut s = search(&model, strategy, 1);
        let cut = s.solve_within(&state, Some(&deadline(1_000_000, 1)));
        assert_eq!(cut.qp_count, 1, "{strategy:?}");
        assert!(cut.objective.is_finite());
        assert!(free.qp_count > 1 || !cut.budget_spent, "{strategy:?}");
    }
}

/// Time for `psi'' = w2 psi + u` from `(psi, rate)` to reach 0, by RK4 at
/// 0.1 ms (the reference for the search's closed form), within `max_s`.
fn integrated_impact_s(w2: f64, u: f64, psi: f64, rate: f64, max_s: f64) -> Option<f64> {
    let h = 1e-4;
    let f = |x: f64, v: f64| (v, w2 * x + u);
    let (mut t, mut x, mut v) = (0.0, psi, rate);
    while t < max_s {
        let (k1x, k1v) = f(x, v);
        let (k2x, k2v) = f(x + 0.5 * h * k1x, v + 0.5 * h * k1v);
        let (k3x, k3v) = f(x + 0.5 * h * k2x, v + 0.5 * h * k2v);
        let (k4x, k4v) = f(x + h * k3x, v + h * k3v);
        let nx = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let nv = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if nx <= 0.0 {
            return Some(t + h * x / (x - nx));
        }
        (t, x, v) = (t + h, nx, nv);
    }
    None
}

#[test]
fn an_impact_closer_than_one_sample_is_detected_from_the_tilt_model() {
    let model = RobotModel::pepper().unwrap();
    let s = search(&model, RecoveryStrategy::Unified, 1);
    let tilt = model.tilt_model(2, model.flat_gravity()).expect("edge");
    let period_s = MpcSettings::default().horizon.sampling_period_s;
    // At rest, posture at the reference: the input of TiltModel's equation
    // is its constant plus the position terms of the masses' offsets.
    let rest = tilted_state(&model, 0.0, 0.0);
    let n = tilt.edge.normal;
    let b = rest.masses[0].position_m;
    let u = tilt.constant
        + rest
            .masses
            .iter()
            .zip(&tilt.position_gain)
            .map(|(m, g)| g * (n[0] * (m.position_m[0] - b[0]) + n[1] * (m.position_m[1] - b[1])))
            .sum::<f64>();
    for (psi, rate) in [
        (0.01, -0.3),
        (0.02, -0.6),
        (0.004, 0.0),
        (0.03, -0.2),
        (0.02, 0.1),
    ] {
        let state = tilted_state(&model, psi, rate);
        let expected = integrated_impact_s(tilt.omega_sq, u, psi, rate, period_s);
        let got = s.sub_sample_impact_s(&state);
        match (expected, got) {
            (Some(e), Some(g)) => assert!((e - g).abs() < 1e-4, "{psi} {rate}: {e} vs {g}"),
            (None, None) => {}
            other => panic!("{psi} {rate}: integrated vs search {other:?}"),
        }
    }
    // Both kinds occur among the cases above.
    assert!(
        s.sub_sample_impact_s(&tilted_state(&model, 0.01, -0.3))
            .is_some()
    );
    assert!(
        s.sub_sample_impact_s(&tilted_state(&model, 0.02, 0.1))
            .is_none()
    );
    // Three wheels down: the impact is now.
    assert_eq!(
        s.sub_sample_impact_s(&tilted_state(&model, 0.0, 0.0)),
        Some(0.0)
    );
}
