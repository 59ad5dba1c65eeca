//! Slack elimination (`ActiveSetSettings::eliminate_slacks`) gives the
//! softened problem's optimum, whichever path answers: checked against the
//! same solver with the elimination off and against clarabel, on random
//! softened QPs where the hard problem is feasible with an exact penalty (the
//! hard path answers), feasible with an inexact penalty and infeasible (the
//! softened path answers); and without allocating in `solve`, fallbacks
//! included. The formulation's scenarios are checked in
//! `crates/qp-formulation/tests/solver_slack_elimination_scenarios.rs`.

use omnimpc_alloc_counter::count_allocations;
use omnimpc_qp::{
    ActiveSetSettings, ActiveSetSolver, ClarabelSettings, ClarabelSolver, DenseQp, QpError,
    QpSolver,
};
use proptest::prelude::*;

mod common;
use common::slack_solver as solver;
use common::{Rng, max_abs_diff, random_spd};

omnimpc_alloc_counter::install!();

/// How the softened instance relates to its hard problem.
#[derive(Clone, Copy, Debug)]
enum Kind {
    /// Hard problem feasible, penalty large: the slacks stay at 0.
    Exact,
    /// Hard problem feasible, penalty small: some slack is positive.
    Inexact,
    /// A two-sided limit with crossed sides: the hard problem is infeasible.
    Infeasible,
}

/// `nc` core variables, `families` softened two-sided limits (two rows
/// `a x - s <= u`, `-a x - s <= -l`, adjacent, one slack per family), one
/// plain row and a box on the core variables. The slack variables come last.
fn instance(nc: usize, families: usize, seed: u64, kind: Kind) -> DenseQp {
    let mut rng = Rng(seed);
    let n = nc + families;
    let m = 2 * families + 1;
    let mut qp = DenseQp::zeros(n, m);
    let h = random_spd(&mut rng, nc, 0.1);
    for i in 0..nc {
        for j in 0..nc {
            qp.hessian[(i, j)] = h[(i, j)];
        }
        qp.gradient[i] = 3.0 * rng.sym();
        qp.bounds_lower[i] = -2.0;
        qp.bounds_upper[i] = 2.0;
    }
    let linear = match kind {
        Kind::Inexact => 1e-3,
        _ => 1e6,
    };
    // every band contains a(x_f) for this point inside the box: the hard
    // problem is feasible unless a band is crossed on purpose
    let feasible: Vec<f64> = (0..nc).map(|_| rng.sym()).collect();
    for f in 0..families {
        let s = nc + f;
        qp.hessian[(s, s)] = 1.0 + rng.sym().abs();
        qp.gradient[s] = linear;
        qp.bounds_lower[s] = 0.0;
        let row: Vec<f64> = (0..nc).map(|_| rng.sym()).collect();
        // a narrow band (the rows are active at the optimum) around a(x_f)
        let centre: f64 = row.iter().zip(&feasible).map(|(a, x)| a * x).sum();
        let half = if matches!(kind, Kind::Infeasible) && f == 0 {
            -0.05
        } else {
            0.05
        };
        for (r, sign) in [(2 * f, 1.0), (2 * f + 1, -1.0)] {
            for j in 0..nc {
                qp.constraints[(r, j)] = sign * row[j];
            }
            qp.constraints[(r, s)] = -1.0;
            qp.upper[r] = sign * centre + half;
        }
    }
    let mut at_feasible = 0.0;
    for j in 0..nc {
        let v = rng.sym();
        qp.constraints[(m - 1, j)] = v;
        at_feasible += v * feasible[j];
    }
    qp.lower[m - 1] = at_feasible - 0.5;
    qp.upper[m - 1] = at_feasible + 0.5;
    qp
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, .. ProptestConfig::default() })]

    /// Same optimum with and without the elimination (1e-9 relative in the
    /// objective, 1e-7 in the solution), and as clarabel (1e-6 relative),
    /// for every kind; the path taken is the one the kind implies.
    #[test]
    fn elimination_gives_the_softened_optimum(
        nc in 2usize..16,
        families in 1usize..6,
        seed in any::<u64>(),
        kind in prop_oneof![Just(Kind::Exact), Just(Kind::Inexact), Just(Kind::Infeasible)],
    ) {
        let families = families.min(nc - 1).max(1);
        let qp = instance(nc, families, seed, kind);
        let mut with = solver(true);
        let mut without = solver(false);
        with.prepare(&qp).unwrap();
        without.prepare(&qp).unwrap();
        let a = with.solve(&qp).unwrap();
        let b = without.solve(&qp).unwrap();
        let scale = a.objective.abs().max(b.objective.abs()).max(1.0);
        prop_assert!((a.objective - b.objective).abs() <= 1e-9 * scale,
            "objective {} vs {}", a.objective, b.objective);
        let dx = max_abs_diff(with.solution(), without.solution());
        prop_assert!(dx <= 1e-7, "solutions differ by {dx:e}");
        let mut clarabel = ClarabelSolver::new(ClarabelSettings::default()).unwrap();
        clarabel.prepare(&qp).unwrap();
        let c = clarabel.solve(&qp).unwrap();
        prop_assert!((a.objective - c.objective).abs() <= 1e-6 * scale,
            "objective {} vs clarabel {}", a.objective, c.objective);
        let report = with.slack_elimination().expect("the instance has slack variables");
        prop_assert_eq!(report.slacks, families);
        // every two-sided pair merged, the plain row kept
        prop_assert_eq!(report.hard_rows, families + 1);
        let slacks_positive = with.solution()[nc..].iter().any(|&s| s > 0.0);
        match kind {
            Kind::Exact => {
                prop_assert!(!slacks_positive);
                prop_assert_eq!((report.hard_solves, report.soft_solves), (1, 0));
            }
            Kind::Infeasible => {
                prop_assert!(slacks_positive);
                prop_assert_eq!((report.hard_solves, report.soft_solves), (0, 1));
            }
            Kind::Inexact => {
                // the softened path answers exactly when a slack is positive
                prop_assert_eq!(report.soft_solves == 1, slacks_positive);
            }
        }
        // the multipliers satisfy the softened problem's stationarity
        let (n, m) = (qp.n(), qp.m());
        let y = with.multipliers();
        for i in 0..n {
            let mut r = qp.gradient[i] - y[i];
            for j in 0..n {
                r += qp.hessian[(i, j)] * with.solution()[j];
            }
            for k in 0..m {
                r -= qp.constraints[(k, i)] * y[n + k];
            }
            prop_assert!(r.abs() <= 1e-7 * (1.0 + qp.gradient[i].abs()),
                "stationarity {i}: {r:e}");
        }
    }
}

/// A warm sequence that moves between the three kinds, with new rows now
/// and then: every solve agrees with the elimination-off solver, and neither
/// `solve` nor `update_constraints` allocates.
#[test]
fn warm_sequence_through_fallbacks_and_row_updates_agrees_and_does_not_allocate() {
    let (nc, families) = (10, 4);
    let base = instance(nc, families, 7, Kind::Exact);
    let mut with = solver(true);
    let mut without = solver(false);
    with.prepare(&base).unwrap();
    without.prepare(&base).unwrap();
    let mut qp = base.clone();
    for cycle in 0..60 {
        // shift the band of family 0: feasible, then crossed, then back;
        // the penalty drops below the multipliers in the middle third
        let t = cycle as f64 / 10.0;
        let half = 0.05 * (t * 1.3).cos();
        qp.upper[0] = base.upper[0] - 0.05 + half;
        qp.upper[1] = base.upper[1] - 0.05 + half;
        let linear = if (20..40).contains(&cycle) { 1e-3 } else { 1e3 };
        for f in 0..families {
            qp.gradient[nc + f] = linear;
        }
        for j in 0..nc {
            qp.gradient[j] = base.gradient[j] + 0.3 * (t + j as f64).sin();
        }
        if cycle % 15 == 10 {
            // new rows (same structure): family 1's pair turns a little;
            // the softened solver catches up only when it is next needed
            for j in 0..nc {
                let turn = 1.0 + 0.02 * ((cycle + j) as f64).cos();
                qp.constraints[(2, j)] *= turn;
                qp.constraints[(3, j)] *= turn;
            }
            let (result, allocations) = count_allocations(|| with.update_constraints(&qp));
            result.unwrap();
            assert_eq!(
                allocations, 0,
                "cycle {cycle}: update_constraints allocated"
            );
            without.update_constraints(&qp).unwrap();
        }
        let (result, allocations) = count_allocations(|| with.solve(&qp));
        let a = result.unwrap();
        assert_eq!(allocations, 0, "cycle {cycle}: solve allocated");
        let b = without.solve(&qp).unwrap();
        let scale = a.objective.abs().max(1.0);
        assert!(
            (a.objective - b.objective).abs() <= 1e-9 * scale,
            "cycle {cycle}: {} vs {}",
            a.objective,
            b.objective
        );
        let dx = max_abs_diff(with.solution(), without.solution());
        assert!(dx <= 1e-7, "cycle {cycle}: solutions differ by {dx:e}");
    }
    let report = with.slack_elimination().unwrap();
    assert!(
        report.hard_solves > 0 && report.soft_solves > 0,
        "{report:?}"
    );
    assert_eq!(report.hard_solves + report.soft_solves, 60);
}

/// The cap on add/drop steps holds for the hard attempt and the softened
/// solve together (the hard attempt gets at most half of it): with every cap
/// from 1 up, a solve that succeeds reports at most the cap, one that does
/// not is an iteration-limit error within it, and a large enough cap gives
/// the elimination-off solver's answer.
#[test]
fn iteration_cap_covers_the_hard_attempt_and_the_softened_solve() {
    let mut checked = 0;
    for seed in 0..20u64 {
        let qp = instance(8, 4, seed, Kind::Inexact);
        let mut reference = solver(false);
        reference.prepare(&qp).unwrap();
        let expected = reference.solve(&qp).unwrap();
        for cap in 1..=60 {
            let mut with = ActiveSetSolver::new(ActiveSetSettings {
                max_iterations: cap,
                ..ActiveSetSettings::default()
            })
            .unwrap();
            with.prepare(&qp).unwrap();
            match with.solve(&qp) {
                Ok(info) => {
                    assert!(info.iterations <= cap, "seed {seed} cap {cap}: {info:?}");
                    let scale = expected.objective.abs().max(1.0);
                    assert!((info.objective - expected.objective).abs() <= 1e-9 * scale);
                    if with.slack_elimination().unwrap().soft_solves == 1 {
                        checked += 1;
                    }
                }
                Err(QpError::IterationLimit { iterations, .. }) => {
                    assert!(iterations <= cap, "seed {seed} cap {cap}: {iterations}")
                }
                Err(e) => panic!("seed {seed} cap {cap}: {e}"),
            }
        }
    }
    // the softened solve answered after a hard attempt in many of them
    assert!(checked > 100, "{checked}");
}
