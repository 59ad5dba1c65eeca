//! Unit tests of the active-set solver (the private row data and scan included).

use super::kernels::dot;
use super::screening::next_open_row;
use super::*;
use crate::qp::{QpSolveInfo, QpSolver};
use faer::Mat;

fn spd(n: usize) -> Mat<f64> {
    // A fixed SPD matrix: tridiagonal 4 on the diagonal, 1 off it.
    Mat::from_fn(n, n, |i, j| {
        if i == j {
            4.0
        } else if i.abs_diff(j) == 1 {
            1.0
        } else {
            0.0
        }
    })
}

fn solve(qp: &DenseQp) -> (ActiveSetSolver, Result<QpSolveInfo, QpError>) {
    let mut s = ActiveSetSolver::default();
    s.prepare(qp).unwrap();
    let r = s.solve(qp);
    (s, r)
}

#[test]
fn unconstrained_minimum_is_minus_h_inverse_g() {
    let n = 5;
    let mut qp = DenseQp::zeros(n, 0);
    qp.hessian = spd(n);
    let xs = [1.0, -2.0, 0.5, 3.0, -1.0];
    // g = -H x*  so that x* = -H^{-1} g
    qp.gradient = (0..n)
        .map(|i| -(0..n).map(|j| qp.hessian[(i, j)] * xs[j]).sum::<f64>())
        .collect();
    let (s, r) = solve(&qp);
    let info = r.unwrap();
    for i in 0..n {
        assert!((s.solution()[i] - xs[i]).abs() < 1e-12, "{i}");
    }
    assert!((info.objective - qp.objective(&xs)).abs() < 1e-10);
    assert_eq!(info.iterations, 0);
}

#[test]
fn one_active_row_by_hand() {
    // min 1/2 |x - p|^2, p = (2, 1), s.t. x0 + 2 x1 <= 1.
    // Projection: x = p - t (1, 2), t = (p0 + 2 p1 - 1) / 5 = 3/5.
    let mut qp = DenseQp::zeros(2, 1);
    qp.hessian = Mat::identity(2, 2);
    qp.gradient = vec![-2.0, -1.0];
    qp.constraints = Mat::from_fn(1, 2, |_, j| [1.0, 2.0][j]);
    qp.upper = vec![1.0];
    let (s, r) = solve(&qp);
    r.unwrap();
    assert!((s.solution()[0] - (2.0 - 0.6)).abs() < 1e-12);
    assert!((s.solution()[1] - (1.0 - 1.2)).abs() < 1e-12);
    assert!((s.multipliers()[2] + 0.6).abs() < 1e-12);
    // The same row as a lower side with the opposite sign gives the same x.
    qp.constraints = Mat::from_fn(1, 2, |_, j| [-1.0, -2.0][j]);
    qp.upper = vec![f64::INFINITY];
    qp.lower = vec![-1.0];
    let (s, r) = solve(&qp);
    r.unwrap();
    assert!((s.solution()[1] - (1.0 - 1.2)).abs() < 1e-12);
    assert!((s.multipliers()[2] - 0.6).abs() < 1e-12);
}

#[test]
fn box_qp_with_diagonal_hessian_is_a_clamp() {
    let n = 6;
    let mut qp = DenseQp::zeros(n, 0);
    let h = [1.0, 2.0, 0.5, 3.0, 1.5, 4.0];
    qp.hessian = Mat::from_fn(n, n, |i, j| if i == j { h[i] } else { 0.0 });
    qp.gradient = vec![-3.0, 4.0, 0.1, -0.3, 6.0, 0.0];
    qp.bounds_lower = vec![-1.0; n];
    qp.bounds_upper = vec![1.0, 1.0, 1.0, 1.0, f64::INFINITY, 1.0];
    qp.bounds_lower[4] = -10.0;
    let (s, r) = solve(&qp);
    r.unwrap();
    for i in 0..n {
        let free = -qp.gradient[i] / h[i];
        let expect = free.clamp(qp.bounds_lower[i], qp.bounds_upper[i]);
        assert!((s.solution()[i] - expect).abs() < 1e-12, "{i}");
    }
}

#[test]
fn equality_row_and_two_sided_rows() {
    // min 1/2|x|^2 - x0 s.t. x0 + x1 + x2 = 3 (equality), 0 <= x1 - x2 <= 0.5
    // Without the two-sided row: x = p - t 1 with p = (1,0,0), t = -2/3
    // -> (5/3, 2/3, 2/3): x1 - x2 = 0 inside [0, 0.5].
    let mut qp = DenseQp::zeros(3, 2);
    qp.hessian = Mat::identity(3, 3);
    qp.gradient = vec![-1.0, 0.0, 0.0];
    qp.constraints = Mat::from_fn(2, 3, |i, j| [[1.0, 1.0, 1.0], [0.0, 1.0, -1.0]][i][j]);
    qp.lower = vec![3.0, 0.0];
    qp.upper = vec![3.0, 0.5];
    let (mut s, r) = solve(&qp);
    r.unwrap();
    let x = s.solution().to_vec();
    assert!((x[0] - 5.0 / 3.0).abs() < 1e-12 && (x[1] - 2.0 / 3.0).abs() < 1e-12);
    // Push x1 up: gradient -2 on x1 -> unconstrained in the plane would
    // give x1 - x2 = 2 > 0.5: the upper side becomes active.
    qp.gradient = vec![-1.0, -2.0, 0.0];
    s.solve(&qp).unwrap();
    let x = s.solution();
    assert!((x[0] + x[1] + x[2] - 3.0).abs() < 1e-12);
    assert!((x[1] - x[2] - 0.5).abs() < 1e-12);
    // closed form: minimise with both rows as equalities; stationarity
    // x = p + a e + b f, e = (1,1,1), f = (0,1,-1), p = (1,2,0):
    // e.x = 3 -> 3 + 3a = 3 -> a = 0; f.x = 0.5 -> 2 + 2b = 0.5 -> b = -0.75
    assert!((x[0] - 1.0).abs() < 1e-12);
    assert!((x[1] - 1.25).abs() < 1e-12);
    assert!((s.multipliers()[4] + 0.75).abs() < 1e-12);
}

#[test]
fn contradictory_rows_are_infeasible() {
    let mut qp = DenseQp::zeros(2, 2);
    qp.hessian = Mat::identity(2, 2);
    qp.constraints = Mat::from_fn(2, 2, |i, _| if i == 0 { 1.0 } else { 2.0 });
    qp.lower = vec![1.0, f64::NEG_INFINITY];
    qp.upper = vec![f64::INFINITY, 1.0]; // x0+x1 >= 1 and 2(x0+x1) <= 1
    let (_, r) = solve(&qp);
    assert!(matches!(r, Err(QpError::Infeasible { .. })), "{r:?}");
    // l > u directly
    qp.lower = vec![1.0, 2.0];
    qp.upper = vec![f64::INFINITY, 1.0];
    let (_, r) = solve(&qp);
    assert!(matches!(r, Err(QpError::Infeasible { .. })), "{r:?}");
}

#[test]
fn contradiction_below_the_infeasibility_tolerance_is_skipped() {
    // x0 + x1 >= 2 and x0 + x1 <= 2 - gap, H = I, g = 0.
    let make = |gap: f64| {
        let mut qp = DenseQp::zeros(2, 2);
        qp.hessian = Mat::identity(2, 2);
        qp.constraints = Mat::from_fn(2, 2, |_, _| 1.0);
        qp.lower = vec![2.0, f64::NEG_INFINITY];
        qp.upper = vec![f64::INFINITY, 2.0 - gap];
        qp
    };
    let gap = 1e-8 * 2f64.sqrt(); // scaled violation 1e-8 < 1e-6
    let (s, r) = solve(&make(gap));
    r.unwrap();
    assert_eq!(s.skipped_constraints(), 1);
    assert!((s.solution()[0] - 1.0).abs() < 1e-12);
    let (s, r) = solve(&make(1e-3));
    assert!(matches!(r, Err(QpError::Infeasible { .. })), "{r:?}");
    assert_eq!(s.skipped_constraints(), 0);
}

#[test]
fn duplicated_row_is_handled_by_the_dual_step() {
    // The same row three times (degenerate): x0 + x1 >= 2 with H = I, g = 0.
    let mut qp = DenseQp::zeros(2, 3);
    qp.hessian = Mat::identity(2, 2);
    qp.constraints = Mat::from_fn(3, 2, |i, _| 1.0 + i as f64);
    qp.lower = vec![2.0, 4.0, 6.0];
    let (s, r) = solve(&qp);
    r.unwrap();
    assert!((s.solution()[0] - 1.0).abs() < 1e-12);
    assert!((s.solution()[1] - 1.0).abs() < 1e-12);
    assert_eq!(s.active_set_size(), 1);
}

#[test]
fn iteration_cap_and_not_convex_and_bad_dimensions() {
    let mut qp = DenseQp::zeros(3, 0);
    qp.hessian = Mat::identity(3, 3);
    qp.gradient = vec![-5.0; 3];
    qp.bounds_upper = vec![1.0; 3];
    let mut s = ActiveSetSolver::new(ActiveSetSettings {
        max_iterations: 2,
        ..ActiveSetSettings::default()
    })
    .unwrap();
    s.prepare(&qp).unwrap();
    assert!(matches!(
        s.solve(&qp),
        Err(QpError::IterationLimit { iterations: 2, .. })
    ));
    let mut asym = qp.clone();
    asym.hessian[(0, 1)] = 1e-3;
    assert!(matches!(s.prepare(&asym), Err(QpError::InvalidData { .. })));
    let mut bad = qp.clone();
    bad.hessian[(2, 2)] = -1.0;
    assert!(matches!(s.prepare(&bad), Err(QpError::NotConvex { .. })));
    // after a failed prepare, solve is refused
    assert!(matches!(s.solve(&qp), Err(QpError::InvalidData { .. })));
    s.prepare(&qp).unwrap();
    let mut short = qp.clone();
    short.gradient.pop();
    assert!(matches!(s.solve(&short), Err(QpError::InvalidData { .. })));
    let mut nan = qp.clone();
    nan.bounds_upper[1] = f64::NAN;
    assert!(matches!(s.solve(&nan), Err(QpError::InvalidData { .. })));
}

#[test]
fn settings_validate_and_serde_defaults() {
    assert!(ActiveSetSettings::default().validate().is_ok());
    for bad in [
        ActiveSetSettings {
            max_iterations: 0,
            ..Default::default()
        },
        ActiveSetSettings {
            primal_tolerance: 0.0,
            ..Default::default()
        },
        ActiveSetSettings {
            dual_tolerance: f64::NAN,
            ..Default::default()
        },
    ] {
        assert!(matches!(bad.validate(), Err(QpError::Settings { .. })));
        assert!(ActiveSetSolver::new(bad).is_err());
    }
    let s: ActiveSetSettings = serde_json::from_str(r#"{"max_iterations": 7}"#).unwrap();
    assert_eq!(s.max_iterations, 7);
    assert_eq!(s.refactor_interval, 1000);
    assert!(serde_json::from_str::<ActiveSetSettings>(r#"{"max_iter": 7}"#).is_err());
}

#[test]
fn refactor_keeps_the_answer() {
    let n = 4;
    let mut qp = DenseQp::zeros(n, 2);
    qp.hessian = spd(n);
    qp.gradient = vec![-3.0, -1.0, 2.0, -4.0];
    qp.constraints = Mat::from_fn(2, n, |i, j| ((i + 1) * (j + 2)) as f64 * 0.1 + 0.3);
    qp.upper = vec![0.2, 0.1];
    qp.bounds_lower = vec![-0.5; n];
    let mut every = ActiveSetSolver::new(ActiveSetSettings {
        refactor_interval: 1,
        ..Default::default()
    })
    .unwrap();
    let mut never = ActiveSetSolver::new(ActiveSetSettings {
        refactor_interval: 0,
        ..Default::default()
    })
    .unwrap();
    every.prepare(&qp).unwrap();
    never.prepare(&qp).unwrap();
    for step in 0..5 {
        qp.gradient[0] += 0.3 * step as f64;
        qp.upper[1] -= 0.05;
        every.solve(&qp).unwrap();
        never.solve(&qp).unwrap();
        for i in 0..n {
            assert!((every.solution()[i] - never.solution()[i]).abs() < 1e-10);
        }
    }
}

#[test]
fn next_open_row_matches_a_plain_search() {
    // words with bits at word edges, an empty word and a full one
    let words = [1u64 << 63 | 1, 0, !0, 1 << 17];
    let set = |i: usize| words[i / 64] >> (i % 64) & 1 == 1;
    for from in 0..4 * 64 + 3 {
        let expect = (from..4 * 64).find(|&i| set(i)).unwrap_or(usize::MAX);
        assert_eq!(next_open_row(&words, from), expect, "from {from}");
    }
    assert_eq!(next_open_row(&[], 0), usize::MAX);
}

/// The runs, packed entries, norms and blocks equal those of a plain
/// row scan (the previous implementation), for rows over more than one
/// mask word, with short gaps (merged), more than `MAX_RUNS` runs, zero
/// rows and groups of equal rows; a non-finite entry is refused.
#[test]
fn row_runs_match_a_plain_row_scan() {
    let (n, m) = (150, 40);
    let entry = |i: usize, j: usize| -> f64 {
        let v = 0.5 + ((i * 7 + j * 13) % 11) as f64;
        match i % 8 {
            0 => 0.0, // zero row
            1 => {
                if j.is_multiple_of(9) {
                    v
                } else {
                    0.0
                }
            } // 17 runs
            2 => {
                if j.is_multiple_of(3) {
                    v
                } else {
                    0.0
                }
            } // gaps of 2
            3 | 4 => {
                if (60..70).contains(&j) || j > 140 {
                    1.0 + j as f64
                } else {
                    0.0
                }
            }
            5 => {
                if j == 63 || j == 64 || j == 149 {
                    v
                } else {
                    0.0
                }
            }
            6 => v, // dense
            _ => {
                if j <= i {
                    v
                } else {
                    0.0
                }
            }
        }
    };
    let mut qp = DenseQp::zeros(n, m);
    qp.hessian = spd(n);
    qp.constraints = Mat::from_fn(m, n, entry);
    let mut s = ActiveSetSolver::default();
    s.prepare(&qp).unwrap();
    // reference: the previous row scan
    let mut count_blocks = 0;
    let mut i = 0;
    while i < m {
        let row: Vec<f64> = (0..n).map(|j| entry(i, j)).collect();
        let mut runs: Vec<(usize, usize)> = Vec::new();
        let mut j = 0;
        while j < n {
            if row[j] == 0.0 {
                j += 1;
                continue;
            }
            let start = j;
            while j < n && row[j] != 0.0 {
                j += 1;
            }
            let full = runs.len() == ActiveSetSolver::MAX_RUNS;
            match runs.last_mut() {
                Some(last) if start - last.1 < ActiveSetSolver::RUN_GAP || full => last.1 = j,
                _ => runs.push((start, j)),
            }
        }
        let got = &s.segments[s.segment_start[i] as usize..s.segment_start[i + 1] as usize];
        assert_eq!(got.len(), runs.len(), "row {i}");
        let mut sq = 0.0;
        for (run, &(a, b)) in got.iter().zip(&runs) {
            assert_eq!((run.start as usize, run.end as usize), (a, b), "row {i}");
            let o = run.offset as usize;
            assert_eq!(&s.packed[o..o + b - a], &row[a..b], "row {i}");
            sq += dot(&row[a..b], &row[a..b]);
        }
        let inv = if sq > 0.0 { 1.0 / sq.sqrt() } else { 1.0 };
        assert_eq!(s.inv_norm[n + i], inv, "row {i}");
        // blocks: rows 3 and 4 of every 8 share their runs
        let b = s.blocks[count_blocks];
        assert_eq!(b.first as usize, i);
        let expect = if i % 8 == 3 { 2 } else { 1 };
        assert_eq!(b.count as usize, expect, "row {i}");
        for r in i..i + expect {
            assert_eq!(s.block_of_row[r] as usize, count_blocks, "row {r}");
        }
        count_blocks += 1;
        i += expect;
    }
    assert_eq!(s.n_blocks, count_blocks);
    // C x over blocks and runs equals the dense product
    s.x = (0..n).map(|j| 0.1 * j as f64 - 3.0).collect();
    s.scan_valid = false;
    s.most_violated(&qp);
    for i in 0..m {
        let dense: f64 = (0..n).map(|j| entry(i, j) * s.x[j]).sum();
        assert!(
            (s.cx[i] - dense).abs() <= 1e-9 * (1.0 + dense.abs()),
            "row {i}"
        );
    }
    for bad in [f64::NAN, f64::INFINITY] {
        let mut q2 = qp.clone();
        q2.constraints[(5, 77)] = bad;
        assert!(matches!(
            s.update_constraints(&q2),
            Err(QpError::InvalidData { .. })
        ));
        s.prepare(&qp).unwrap();
    }
}

#[test]
fn update_constraints_matches_a_fresh_solve() {
    // A box of rows around a shifted target; rotating some rows (as a
    // yaw replan does) keeps the working set (refactored for the new
    // rows) and must give the same answer as a solver prepared from
    // scratch.
    let n = 8;
    let m = 12;
    let mut qp = DenseQp::zeros(n, m);
    qp.hessian = spd(n);
    qp.gradient = (0..n).map(|i| -3.0 + 0.7 * i as f64).collect();
    let row = |i: usize, angle: f64, j: usize| -> f64 {
        let (s, c) = angle.sin_cos();
        match (j + i) % 4 {
            0 => c,
            1 => s,
            2 => -s * 0.5,
            _ => {
                if j <= i % n {
                    0.25
                } else {
                    0.0
                }
            }
        }
    };
    qp.constraints = Mat::from_fn(m, n, |i, j| row(i, 0.0, j));
    qp.upper = (0..m).map(|i| 0.1 + 0.05 * i as f64).collect();
    qp.bounds_lower = vec![-0.4; n];
    qp.bounds_upper = vec![0.6; n];
    let mut warm = ActiveSetSolver::default();
    warm.prepare(&qp).unwrap();
    warm.solve(&qp).unwrap();
    assert!(warm.active_set_size() >= 3, "{}", warm.active_set_size());
    for step in 1..6 {
        let angle = 0.15 * step as f64;
        // only the even rows turn
        qp.constraints = Mat::from_fn(m, n, |i, j| row(i, if i % 2 == 0 { angle } else { 0.0 }, j));
        qp.gradient[step] += 0.2;
        warm.update_constraints(&qp).unwrap();
        let info = warm.solve(&qp).unwrap();
        let mut fresh = ActiveSetSolver::default();
        fresh.prepare(&qp).unwrap();
        let cold = fresh.solve(&qp).unwrap();
        assert!(
            (info.objective - cold.objective).abs() <= 1e-10 * cold.objective.abs().max(1.0),
            "step {step}: {} vs {}",
            info.objective,
            cold.objective
        );
        for i in 0..n {
            assert!(
                (warm.solution()[i] - fresh.solution()[i]).abs() < 1e-9,
                "step {step} x[{i}]"
            );
        }
    }
}

/// A QP whose rows turn with `angle` without changing their pattern:
/// `n - slacks` core variables, `slacks` slack columns (bound `[0, inf)`,
/// decoupled in `H`), row pairs that are exact negatives on the core.
fn turning_qp(n: usize, slacks: usize, angle: f64) -> DenseQp {
    let m = 16;
    let core = n - slacks;
    let mut qp = DenseQp::zeros(n, m);
    qp.hessian = Mat::from_fn(n, n, |i, j| {
        if i >= core || j >= core {
            if i == j { 10.0 } else { 0.0 }
        } else {
            spd(core)[(i, j)]
        }
    });
    qp.gradient = (0..n).map(|i| -2.0 + 0.5 * i as f64).collect();
    let (s, c) = angle.sin_cos();
    qp.constraints = Mat::from_fn(m, n, |i, j| {
        let pair = i / 2;
        let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
        if j >= core {
            return if slacks > 0 && j - core == pair % slacks {
                -1.0
            } else {
                0.0
            };
        }
        // sample `pair % 4` touches columns 0..=k of two blocks
        let k = pair % 4;
        let half = core / 2;
        let (block, t) = (j / half, j % half);
        if t > k {
            0.0
        } else {
            let u = 0.5 + 0.1 * (k - t) as f64;
            sign * u * if block == 0 { c } else { s + 0.3 }
        }
    });
    qp.upper = (0..m).map(|i| 0.05 + 0.02 * i as f64).collect();
    qp.lower = vec![f64::NEG_INFINITY; m];
    for j in core..n {
        qp.bounds_lower[j] = 0.0;
    }
    qp
}

#[test]
fn update_constraint_values_equals_a_full_update() {
    for slacks in [0, 2] {
        let n = 10;
        let mut qp = turning_qp(n, slacks, 0.1);
        let mut values = ActiveSetSolver::default();
        values.prepare(&qp).unwrap();
        values.solve(&qp).unwrap();
        assert_eq!(values.elastic.is_some(), slacks > 0);
        let mut full = values.clone();
        for step in 1..8 {
            qp = turning_qp(n, slacks, 0.1 + 0.2 * step as f64);
            qp.gradient[step] += 0.3;
            values.update_constraint_values(&qp).unwrap();
            full.update_constraints(&qp).unwrap();
            // the row data a full load gives
            let (a, b) = match (&values.elastic, &full.elastic) {
                (Some(a), Some(b)) => (&a.hard, &b.hard),
                _ => (&values, &full),
            };
            assert_eq!(a.packed, b.packed, "slacks {slacks}, step {step}");
            assert_eq!(a.inv_norm, b.inv_norm);
            assert_eq!(a.interleaved, b.interleaved);
            assert_eq!(a.jt, b.jt);
            assert_eq!(a.r, b.r);
            let x = values.solve(&qp).unwrap();
            let y = full.solve(&qp).unwrap();
            assert_eq!(x.objective.to_bits(), y.objective.to_bits());
            assert_eq!(values.solution(), full.solution());
            // and the answer of a solver prepared from scratch
            let (fresh, info) = solve(&qp);
            let info = info.unwrap();
            assert!((x.objective - info.objective).abs() <= 1e-10 * info.objective.abs().max(1.0));
            for (p, q) in values.solution().iter().zip(fresh.solution()) {
                assert!((p - q).abs() < 1e-9, "slacks {slacks}, step {step}");
            }
        }
    }
}
