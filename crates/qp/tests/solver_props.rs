//! Property tests of the active-set solver against clarabel on random strictly
//! convex QPs whose feasibility verdict is known by construction.
//!
//! Instances: `n` in 2..40, `m` in 0..80; `H = A'A + delta I`; rows of every
//! kind (lower only, upper only, two-sided, equalities), simple bounds, rows
//! duplicated (scaled by positive or negative factors) and nearly parallel
//! rows (relative perturbation [`PARALLEL`] = 1e-4), half of all rows active
//! at a known feasible point `x_f` (degenerate). Infeasible instances add a
//! contradiction: parallel rows `a'x >= c + 1`, `k a'x <= k c`; or
//! `a1'x >= 1`, `a2'x >= 1`, `(a1 + a2)'x <= 1`; or a bound contradicting a
//! row.
//!
//! Checks (tolerances in [`kkt_violation`] and [`objectives_agree`]): the
//! KKT conditions of the active-set solution (stationarity, primal
//! feasibility to 1e-8, dual sign, complementarity as a duality gap
//! <= 1e-7 relative); the objective equal to clarabel's to 1e-7 relative with
//! an absolute floor of 1e-7 (plus the first-order effect of clarabel's own
//! constraint violation); the same feasibility verdict. Where clarabel stops
//! without a verdict at 1e-9 (insufficient progress on duplicated equality
//! rows, or "almost infeasible" on a feasible instance) it runs again at 1e-8;
//! without a verdict there either, the case is discarded after the KKT check.
//!
//! Known limit (see docs/solver.md): with nearly parallel rows at relative
//! angles of 1e-5 and below, active in a zero-slack wedge, multipliers reach
//! 1e5..1e8 and warm and cold solves were seen to differ by ~5e-6 relative
//! in the objective (1e-5, 1e-6) and up to 6e-3 (1e-7); the tests use 1e-4.

use faer::Mat;
use omnimpc_qp::{ActiveSetSolver, ClarabelSettings, ClarabelSolver, DenseQp, QpError, QpSolver};
use proptest::prelude::*;

mod common;
use common::Rng;

/// Relative perturbation of the nearly parallel rows.
const PARALLEL: f64 = 1e-4;

/// How the instance is made infeasible (or not).
#[derive(Clone, Copy, Debug)]
enum Contradiction {
    None,
    ParallelRows,
    ThreeRows,
    BoundAndRow,
}

fn instance(n: usize, m: usize, seed: u64, contradiction: Contradiction) -> DenseQp {
    let mut rng = Rng(seed);
    let extra = match contradiction {
        Contradiction::None => 0,
        Contradiction::ParallelRows | Contradiction::BoundAndRow => 2,
        Contradiction::ThreeRows => 3,
    };
    let rows = m + extra;
    let mut qp = DenseQp::zeros(n, rows);
    let k = n + rng.below(n);
    let a = Mat::from_fn(k, n, |_, _| rng.sym());
    let delta = 1e-2 + rng.unit();
    qp.hessian = Mat::from_fn(n, n, |i, j| {
        let v: f64 = (0..k).map(|t| a[(t, i)] * a[(t, j)]).sum();
        if i == j { v + delta } else { v }
    });
    // symmetrise exactly
    for i in 0..n {
        for j in 0..i {
            let v = qp.hessian[(i, j)];
            qp.hessian[(j, i)] = v;
        }
    }
    let scale = 1.0 + 10.0 * rng.unit();
    qp.gradient = (0..n).map(|_| scale * rng.sym()).collect();
    let xf: Vec<f64> = (0..n).map(|_| rng.sym()).collect();
    let n_eq_max = n / 3;
    let mut n_eq = 0;
    let mut i = 0;
    while i < m {
        let kind = rng.below(10);
        if i > 0 && kind == 0 {
            // duplicate of an earlier row, scaled by +-(0.5..2)
            let src = rng.below(i);
            let f = (0.5 + 1.5 * rng.unit()) * if rng.below(2) == 0 { 1.0 } else { -1.0 };
            for j in 0..n {
                qp.constraints[(i, j)] = f * qp.constraints[(src, j)];
            }
        } else if i > 0 && kind == 1 {
            // nearly parallel to an earlier row
            let src = rng.below(i);
            for j in 0..n {
                let v = qp.constraints[(src, j)];
                qp.constraints[(i, j)] = v * (1.0 + PARALLEL * rng.sym());
            }
        } else {
            for j in 0..n {
                qp.constraints[(i, j)] = rng.sym();
            }
        }
        let v: f64 = (0..n).map(|j| qp.constraints[(i, j)] * xf[j]).sum();
        let slack = |rng: &mut Rng| {
            if rng.below(2) == 0 {
                0.0
            } else {
                0.5 * rng.unit()
            }
        };
        let side = rng.below(8);
        if side == 0 && n_eq < n_eq_max {
            n_eq += 1;
            qp.lower[i] = v;
            qp.upper[i] = v;
        } else if side <= 2 {
            qp.lower[i] = v - slack(&mut rng);
        } else if side <= 4 {
            qp.upper[i] = v + slack(&mut rng);
        } else if side <= 6 {
            qp.lower[i] = v - slack(&mut rng);
            qp.upper[i] = v + slack(&mut rng);
        } // else: free row (both sides infinite)
        i += 1;
    }
    for j in 0..n {
        match rng.below(4) {
            0 => qp.bounds_lower[j] = xf[j] - 0.3 * rng.unit(),
            1 => qp.bounds_upper[j] = xf[j] + 0.3 * rng.unit(),
            2 => {
                qp.bounds_lower[j] = xf[j] - 0.3 * rng.unit();
                qp.bounds_upper[j] = xf[j] + 0.3 * rng.unit();
            }
            _ => {}
        }
    }
    let row = |qp: &mut DenseQp, i: usize, coef: &[f64], l: f64, u: f64| {
        for j in 0..n {
            qp.constraints[(i, j)] = coef[j];
        }
        qp.lower[i] = l;
        qp.upper[i] = u;
    };
    let inf = f64::INFINITY;
    match contradiction {
        Contradiction::None => {}
        Contradiction::ParallelRows => {
            let a: Vec<f64> = (0..n).map(|_| rng.sym()).collect();
            let c = rng.sym();
            let f = 0.5 + rng.unit();
            let fa: Vec<f64> = a.iter().map(|v| f * v).collect();
            row(&mut qp, m, &a, c + 1.0, inf);
            row(&mut qp, m + 1, &fa, -inf, f * c);
        }
        Contradiction::ThreeRows => {
            let a1: Vec<f64> = (0..n).map(|_| rng.sym()).collect();
            let a2: Vec<f64> = (0..n).map(|_| rng.sym()).collect();
            let s: Vec<f64> = a1.iter().zip(&a2).map(|(x, y)| x + y).collect();
            row(&mut qp, m, &a1, 1.0, inf);
            row(&mut qp, m + 1, &a2, 1.0, inf);
            row(&mut qp, m + 2, &s, -inf, 1.0);
        }
        Contradiction::BoundAndRow => {
            // x_j <= 0.2 (tightening the bound) and 2 x_j >= 1
            let j = rng.below(n);
            qp.bounds_upper[j] = qp.bounds_upper[j].min(0.2);
            qp.bounds_lower[j] = qp.bounds_lower[j].min(0.0);
            let e: Vec<f64> = (0..n).map(|t| if t == j { 2.0 } else { 0.0 }).collect();
            row(&mut qp, m, &e, 1.0, inf);
            // and a harmless copy with a negative scale: -x_j <= 5
            let e2: Vec<f64> = (0..n).map(|t| if t == j { -1.0 } else { 0.0 }).collect();
            row(&mut qp, m + 1, &e2, -inf, 5.0);
        }
    }
    qp
}

fn same_objective(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-7 * a.abs().max(b.abs()).max(1.0)
}

/// KKT conditions of `x` with multipliers `y` (signed as
/// [`ActiveSetSolver::multipliers`]); returns a description of the first
/// failure. `objective` is the reported objective (for the gap scale).
///
/// * stationarity: `|Hx + g - y_b - C'y_r|_inf <= 1e-8 (1 + |g|_inf) +
///   1e-14 |y|_inf max|a| n` (the second term is the rounding of `C'y`);
/// * primal feasibility: every constraint within `1e-8 (1 + |b|)`, scaled by
///   the row norm;
/// * dual sign: `y_k > 0` only with a finite lower side, `y_k < 0` only with
///   a finite upper side;
/// * complementarity, as the duality gap it allows:
///   `sum_k |y_k| slack_k <= 1e-7 max(1, |f|)`.
///
/// Together these bound `f(x) - f* <= gap + |res| |x - x*|`: a point that
/// passes is optimal to about `1e-7` relative.
fn kkt_violation(qp: &DenseQp, x: &[f64], y: &[f64], objective: f64) -> Option<String> {
    let (n, m) = (qp.n(), qp.m());
    let ginf = qp.gradient.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let yinf = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let cmax = (0..m)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .fold(1.0f64, |a, (i, j)| a.max(qp.constraints[(i, j)].abs()));
    let stat_tol = 1e-8 * (1.0 + ginf) + 1e-14 * yinf * cmax * n as f64;
    for i in 0..n {
        let r = qp.stationarity_residual(i, x, y);
        if r.abs() > stat_tol {
            return Some(format!("stationarity {i}: residual {r:e} > {stat_tol:e}"));
        }
    }
    let mut gap = 0.0;
    for k in 0..n + m {
        let (v, l, u, norm) = if k < n {
            (x[k], qp.bounds_lower[k], qp.bounds_upper[k], 1.0)
        } else {
            let i = k - n;
            (
                qp.row_activity(i, x),
                qp.lower[i],
                qp.upper[i],
                qp.row_norm(i),
            )
        };
        let tol = |b: f64| 1e-8 * (1.0 + b.abs());
        if l.is_finite() && (l - v) / norm > tol(l) {
            return Some(format!("constraint {k} below lower: {v} < {l}"));
        }
        if u.is_finite() && (v - u) / norm > tol(u) {
            return Some(format!("constraint {k} above upper: {v} > {u}"));
        }
        let yk = y[k];
        if yk > 0.0 {
            if !l.is_finite() {
                return Some(format!("multiplier {k} = {yk} > 0 without a lower side"));
            }
            gap += yk * (v - l).abs();
        }
        if yk < 0.0 {
            if !u.is_finite() {
                return Some(format!("multiplier {k} = {yk} < 0 without an upper side"));
            }
            gap += -yk * (u - v).abs();
        }
    }
    let gap_tol = 1e-7 * objective.abs().max(1.0);
    if gap > gap_tol {
        return Some(format!(
            "complementarity gap {gap:e} > {gap_tol:e} (|y|_inf {yinf:e})"
        ));
    }
    None
}

/// Largest constraint violation of `x` (row-normalised).
fn max_violation(qp: &DenseQp, x: &[f64]) -> f64 {
    let n = qp.n();
    let mut worst = 0.0f64;
    for j in 0..n {
        worst = worst
            .max(qp.bounds_lower[j] - x[j])
            .max(x[j] - qp.bounds_upper[j]);
    }
    for i in 0..qp.m() {
        let (v, norm) = (qp.row_activity(i, x), qp.row_norm(i));
        worst = worst
            .max((qp.lower[i] - v) / norm)
            .max((v - qp.upper[i]) / norm);
    }
    worst
}

/// The objectives of the active-set solution `fa` (multipliers `y`) and of
/// clarabel's `fb` (at a point violating constraints by up to `vb`) agree:
/// `|fa - fb| <= 1e-7 max(|fa|, |fb|, 1) + |y|_1 max(vb, 0) * sqrt(n)`. The
/// second term is the first-order objective an infeasibility `vb` can buy
/// (it is zero in well-conditioned instances, where the check is the plain
/// 1e-7 relative one with an absolute floor of 1e-7).
fn objectives_agree(fa: f64, fb: f64, y: &[f64], vb: f64, n: usize) -> bool {
    let y1: f64 = y.iter().map(|v| v.abs()).sum();
    (fa - fb).abs() <= 1e-7 * fa.abs().max(fb.abs()).max(1.0) + y1 * vb.max(0.0) * (n as f64).sqrt()
}

fn contradiction() -> impl Strategy<Value = Contradiction> {
    prop_oneof![
        4 => Just(Contradiction::None),
        1 => Just(Contradiction::ParallelRows),
        1 => Just(Contradiction::ThreeRows),
        1 => Just(Contradiction::BoundAndRow),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 160, .. ProptestConfig::default() })]

    #[test]
    fn active_set_agrees_with_clarabel_and_satisfies_kkt(
        n in 2usize..40,
        m in 0usize..80,
        seed in any::<u64>(),
        kind in contradiction(),
    ) {
        let qp = instance(n, m, seed, kind);
        let mut active = ActiveSetSolver::default();
        let mut reference = ClarabelSolver::new(ClarabelSettings {
            accept_almost_solved: true,
            ..ClarabelSettings::default()
        })
        .unwrap();
        active.prepare(&qp).unwrap();
        reference.prepare(&qp).unwrap();
        let a = active.solve(&qp);
        let b = reference.solve(&qp);
        match kind {
            Contradiction::None => {
                let a = a.map_err(|e| TestCaseError::fail(format!("active set: {e}")))?;
                if let Some(why) =
                    kkt_violation(&qp, active.solution(), active.multipliers(), a.objective)
                {
                    return Err(TestCaseError::fail(why));
                }
                // Clarabel must not call a feasible QP infeasible; on the most
                // degenerate instances (duplicated equality rows, zero-slack
                // wedges) it may stop without a verdict (insufficient
                // progress) or, at 1e-9, "almost primal infeasible" (seen
                // with n = 24, m = 64: primal residual stuck at 3.3 while the
                // instance is feasible by construction); it then runs again
                // at 1e-8, and if that has no verdict either the KKT check
                // above is the only reference.
                let b = match b {
                    Ok(s) => Ok(s),
                    Err(_) => {
                        let mut looser = ClarabelSolver::new(ClarabelSettings {
                            accept_almost_solved: true,
                            tolerance: 1e-8,
                            ..ClarabelSettings::default()
                        })
                        .unwrap();
                        looser.prepare(&qp).unwrap();
                        let b = looser.solve(&qp);
                        if b.is_ok() {
                            reference = looser;
                        }
                        b
                    }
                };
                prop_assert!(!matches!(b, Err(QpError::Infeasible { .. })), "clarabel: {b:?}");
                prop_assume!(b.is_ok());
                let b = b.map_err(|e| TestCaseError::fail(format!("clarabel: {e}")))?;
                let vb = max_violation(&qp, reference.solution());
                prop_assert!(
                    objectives_agree(a.objective, b.objective, active.multipliers(), vb, n),
                    "objective {} vs clarabel {} (clarabel violation {vb:e})",
                    a.objective,
                    b.objective
                );
                let direct = qp.objective(active.solution());
                prop_assert!(same_objective(a.objective, direct), "{} vs {}", a.objective, direct);
                prop_assert!(active.solution().iter().all(|v| v.is_finite()));
            }
            _ => {
                prop_assert!(matches!(a, Err(QpError::Infeasible { .. })), "active set: {a:?}");
                // The verdict of clarabel at full accuracy (an "almost
                // solved" point of an infeasible QP is no verdict).
                let mut strict = ClarabelSolver::default();
                strict.prepare(&qp).unwrap();
                let b = strict.solve(&qp);
                prop_assert!(b.is_err(), "clarabel solved an infeasible QP: {b:?}");
                prop_assume!(matches!(b, Err(QpError::Infeasible { .. })));
            }
        }
    }

    #[test]
    fn warm_start_after_perturbation_matches_cold(
        n in 2usize..30,
        m in 0usize..60,
        seed in any::<u64>(),
        eps in 1e-4f64..1e-1,
    ) {
        let mut qp = instance(n, m, seed, Contradiction::None);
        let mut warm = ActiveSetSolver::default();
        let mut cold = ActiveSetSolver::default();
        warm.prepare(&qp).unwrap();
        cold.prepare(&qp).unwrap();
        warm.solve(&qp).unwrap();
        // Perturb g and relax l/u outwards so that the QP stays feasible.
        let mut rng = Rng(seed ^ 0x5555);
        for v in qp.gradient.iter_mut() {
            *v += eps * rng.sym();
        }
        for i in 0..qp.m() {
            if qp.lower[i] != qp.upper[i] {
                qp.lower[i] -= eps * rng.unit();
                qp.upper[i] += eps * rng.unit();
            }
        }
        let a = warm.solve(&qp).unwrap();
        let b = cold.solve(&qp).unwrap();
        if let Some(why) = kkt_violation(&qp, warm.solution(), warm.multipliers(), a.objective) {
            return Err(TestCaseError::fail(format!("warm: {why}")));
        }
        if let Some(why) = kkt_violation(&qp, cold.solution(), cold.multipliers(), b.objective) {
            return Err(TestCaseError::fail(format!("cold: {why}")));
        }
        prop_assert!(same_objective(a.objective, b.objective), "{} vs {}", a.objective, b.objective);
    }
}
