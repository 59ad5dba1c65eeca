//! Warm start of the active-set solver: a sequence of slowly changing QPs
//! solves to the same answer warm and cold (and as clarabel), in fewer
//! iterations warm; the kept working set survives sides that vanish, rows
//! that become equalities and back.

#[path = "solver_mpc_like.rs"]
#[allow(clippy::duplicate_mod)]
mod mpc_like;

use faer::Mat;
use omnimpc_qp::{ActiveSetSolver, ClarabelSolver, DenseQp, QpSolver};

/// Relative objective agreement with an absolute floor of 1e-9.
fn same_objective(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-7 * a.abs().max(b.abs()) + 1e-9
}

#[test]
fn mpc_sequence_warm_equals_cold_and_clarabel_with_fewer_iterations() {
    let (mut qp, data) = mpc_like::closed_loop(16, 120).expect("closed loop");
    let mut warm = ActiveSetSolver::default();
    let mut cold = ActiveSetSolver::default();
    let mut reference = ClarabelSolver::default();
    warm.prepare(&qp).unwrap();
    cold.prepare(&qp).unwrap();
    reference.prepare(&qp).unwrap();
    let (mut it_warm, mut it_cold) = (0, 0);
    for (k, cycle) in data.iter().enumerate() {
        mpc_like::load(&mut qp, cycle);
        let iw = warm.solve(&qp).unwrap();
        cold.reset_warm_start();
        let ic = cold.solve(&qp).unwrap();
        it_warm += iw.iterations;
        it_cold += ic.iterations;
        for i in 0..qp.n() {
            let (a, b) = (warm.solution()[i], cold.solution()[i]);
            assert!(
                (a - b).abs() <= 1e-8 * (1.0 + b.abs()),
                "cycle {k} x[{i}]: {a} vs {b}"
            );
        }
        if k % 10 == 0 {
            let ir = reference.solve(&qp).unwrap();
            assert!(
                same_objective(iw.objective, ir.objective),
                "cycle {k}: {} vs clarabel {}",
                iw.objective,
                ir.objective
            );
        }
        // the reported objective is the objective of the reported solution
        let direct = qp.objective(warm.solution());
        assert!(
            same_objective(iw.objective, direct),
            "{} vs {direct}",
            iw.objective
        );
    }
    assert!(
        2 * it_warm < it_cold,
        "warm {it_warm} iterations vs cold {it_cold}"
    );
}

/// A fixed random-looking QP with two-sided rows whose data drifts.
fn drifting_qp(n: usize, m: usize, step: usize) -> DenseQp {
    let s = step as f64 * 0.02;
    let mut qp = DenseQp::zeros(n, m);
    let a = Mat::from_fn(n, n, |i, j| ((i * 7 + j * 13) % 11) as f64 / 11.0 - 0.5);
    qp.hessian = Mat::from_fn(n, n, |i, j| {
        let mut v: f64 = (0..n).map(|k| a[(k, i)] * a[(k, j)]).sum();
        if i == j {
            v += 0.5;
        }
        v
    });
    qp.gradient = (0..n).map(|i| (i as f64 + s).sin() * 3.0).collect();
    qp.constraints = Mat::from_fn(m, n, |i, j| ((i * 5 + j * 3) % 7) as f64 / 7.0 - 0.4);
    qp.lower = (0..m)
        .map(|i| -0.5 - 0.1 * (i as f64 + 2.0 * s).cos())
        .collect();
    qp.upper = (0..m)
        .map(|i| 0.3 + 0.1 * (i as f64 * 0.7 + s).sin())
        .collect();
    qp.bounds_lower = vec![-1.0; n];
    qp.bounds_upper = (0..n).map(|i| 0.8 + 0.05 * (i as f64 + s).cos()).collect();
    qp
}

#[test]
fn drifting_two_sided_rows_warm_equals_cold_and_clarabel() {
    let (n, m) = (12, 20);
    let mut warm = ActiveSetSolver::default();
    let mut cold = ActiveSetSolver::default();
    let mut reference = ClarabelSolver::default();
    let first = drifting_qp(n, m, 0);
    warm.prepare(&first).unwrap();
    cold.prepare(&first).unwrap();
    reference.prepare(&first).unwrap();
    let (mut it_warm, mut it_cold) = (0, 0);
    for step in 0..60 {
        let qp = drifting_qp(n, m, step);
        let iw = warm.solve(&qp).unwrap();
        cold.reset_warm_start();
        let ic = cold.solve(&qp).unwrap();
        let ir = reference.solve(&qp).unwrap();
        it_warm += iw.iterations;
        it_cold += ic.iterations;
        for i in 0..n {
            assert!((warm.solution()[i] - cold.solution()[i]).abs() < 1e-9);
        }
        assert!(
            same_objective(iw.objective, ir.objective),
            "step {step}: {} vs {}",
            iw.objective,
            ir.objective
        );
    }
    assert!(it_warm < it_cold, "warm {it_warm} vs cold {it_cold}");
}

#[test]
fn kept_set_survives_vanishing_sides_and_equality_changes() {
    // min 1/2|x|^2 - (2, 2, 2)'x with x0 <= 0.1 (bound), x0 + x1 + x2 <= 1 (row),
    // then the bound vanishes, then the row becomes an equality at 4, then an
    // inequality again (lower side only).
    let mut qp = DenseQp::zeros(3, 1);
    qp.hessian = Mat::identity(3, 3);
    qp.gradient = vec![-2.0; 3];
    qp.bounds_upper = vec![0.1, f64::INFINITY, f64::INFINITY];
    qp.constraints = Mat::from_fn(1, 3, |_, _| 1.0);
    qp.upper = vec![1.0];
    let mut warm = ActiveSetSolver::default();
    let mut reference = ClarabelSolver::default();
    warm.prepare(&qp).unwrap();
    reference.prepare(&qp).unwrap();
    let check = |warm: &mut ActiveSetSolver, reference: &mut ClarabelSolver, qp: &DenseQp| {
        let a = warm.solve(qp).unwrap();
        let b = reference.solve(qp).unwrap();
        assert!(same_objective(a.objective, b.objective), "{a:?} vs {b:?}");
        for i in 0..3 {
            assert!((warm.solution()[i] - reference.solution()[i]).abs() < 1e-6);
        }
    };
    check(&mut warm, &mut reference, &qp);
    // x0 = 0.1 active, row active: x1 = x2 = 0.45
    assert!((warm.solution()[1] - 0.45).abs() < 1e-12);
    assert_eq!(warm.active_set_size(), 2);
    qp.bounds_upper[0] = f64::INFINITY;
    check(&mut warm, &mut reference, &qp);
    assert!((warm.solution()[0] - 1.0 / 3.0).abs() < 1e-12);
    qp.lower = vec![4.0];
    qp.upper = vec![4.0];
    check(&mut warm, &mut reference, &qp);
    assert!((warm.solution()[0] - 4.0 / 3.0).abs() < 1e-12);
    // x - (2,2,2) = -2/3 (1,1,1) = y * row: the equality pulls down
    assert!((warm.multipliers()[3] + 2.0 / 3.0).abs() < 1e-12);
    qp.lower = vec![1.0];
    qp.upper = vec![f64::INFINITY];
    check(&mut warm, &mut reference, &qp);
    // unconstrained minimum x = (2, 2, 2) satisfies x0+x1+x2 >= 1
    assert!((warm.solution()[0] - 2.0).abs() < 1e-12);
    assert_eq!(warm.active_set_size(), 0);
}

#[test]
fn after_an_infeasible_solve_the_next_feasible_one_is_right() {
    let mut qp = DenseQp::zeros(2, 2);
    qp.hessian = Mat::identity(2, 2);
    qp.gradient = vec![1.0, -1.0];
    qp.constraints = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 0.5 });
    qp.lower = vec![2.0, f64::NEG_INFINITY];
    qp.upper = vec![f64::INFINITY, 0.0];
    let mut s = ActiveSetSolver::default();
    s.prepare(&qp).unwrap();
    // x0 + 0.5 x1 >= 2 and 0.5 x0 + x1 <= 0 are compatible (x0 large, x1 negative)
    let a = s.solve(&qp).unwrap();
    qp.bounds_upper = vec![1.0, 1.0];
    qp.bounds_lower = vec![-1.0, -1.0]; // now x0 + 0.5 x1 <= 1.5 < 2: infeasible
    assert!(s.solve(&qp).is_err());
    qp.bounds_upper = vec![f64::INFINITY; 2];
    qp.bounds_lower = vec![f64::NEG_INFINITY; 2];
    let b = s.solve(&qp).unwrap();
    assert!(same_objective(a.objective, b.objective));
}
