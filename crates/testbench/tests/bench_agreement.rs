//! The two QP backends agree on the QP sequences of every export scenario
//! (`ramp`, `infeasible`, `slope`, `tilt`) at N = 16, as solved by
//! `cargo xtask bench` (issue 4, "Must show").
//!
//! The active-set solver solves every cycle of a sequence warm-started (as
//! the bench does); clarabel, which has no warm start, solves only a
//! subsample to keep the test fast (about 10 ms per solve at N = 16): at most
//! about [`MAX_CLARABEL_SOLVES`] evenly spread cycles per scenario plus every
//! cycle that starts a new `H`/`C` (the active set's cold solves).
//!
//! The reference is clarabel at tightened tolerances ([`CLARABEL_TOLERANCE`])
//! with its polish ([`ClarabelSettings::polish`]): the equality-constrained
//! QP on the constraints clarabel finds active, solved exactly by a dense KKT
//! system, accepted only if feasible with correctly signed multipliers. An
//! interior-point point alone is not accurate enough for 1e-6 in `x`: the
//! jerks carry a weight of 1e-4, so `H` has eigenvalues near 1e-4 and an
//! objective excess `e` moves the solution by up to `sqrt(2 e / 1e-4)` (ramp:
//! 4e-5 at clarabel's tightest tolerance 1e-13 without the polish). The
//! polished point is computed independently of the active-set solver (its
//! working set comes from clarabel's duals and slacks).
//!
//! Checked on the subsample:
//! * every clarabel point was polished;
//! * objectives `|f_as - f_cl| / max(1, |f_cl|) <= 1e-7`;
//! * solutions `max |x_as - x_cl| <= 1e-6` ([`SOLUTION_TOLERANCE`]);
//! * the active-set solution satisfies the KKT conditions (with the solver's
//!   multipliers): it is the minimiser, independently of clarabel;
//! * `1/2 dx'H dx <= f_cl - f_as` (+ rounding), which holds when `x_as` is
//!   the minimiser and `x_cl` feasible.
//!
//! The measured figures are printed with `--nocapture`.

use omnimpc_controller::Config;
use omnimpc_qp_formulation::{ClarabelSettings, ClarabelSolver, DenseQp, QpSolver};
use omnimpc_supervisor::scenario::Scenario;
use omnimpc_testbench::qp_bench::{QpSequence, bench_active_set, compare};

/// Evenly spread clarabel solves per scenario (plus the structure starts).
const MAX_CLARABEL_SOLVES: usize = 50;
/// Largest accepted `max |x_as - x_cl|` (issue 4).
const SOLUTION_TOLERANCE: f64 = 1e-6;
/// Clarabel's gap and feasibility tolerance in this test.
const CLARABEL_TOLERANCE: f64 = 1e-10;

/// Largest KKT residuals of `x` with multipliers `y` (length n + m, bounds
/// first, `H x + g = y_b + C' y_r`, positive at a lower side):
/// (stationarity, primal violation, complementarity `|y| * slack` or wrong sign).
fn kkt(qp: &DenseQp, x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let (n, m) = (qp.n(), qp.m());
    let mut stationarity = 0.0f64;
    for i in 0..n {
        stationarity = stationarity.max(qp.stationarity_residual(i, x, y).abs());
    }
    let mut primal = 0.0f64;
    let mut complementarity = 0.0f64;
    let mut side = |value: f64, lower: f64, upper: f64, mult: f64| {
        primal = primal.max(lower - value).max(value - upper);
        let c = if mult > 0.0 {
            mult * (value - lower) // +inf (lower infinite): wrong side
        } else if mult < 0.0 {
            -mult * (upper - value)
        } else {
            0.0
        };
        complementarity = complementarity.max(c.abs());
    };
    for i in 0..n {
        side(x[i], qp.bounds_lower[i], qp.bounds_upper[i], y[i]);
    }
    for k in 0..m {
        side(qp.row_activity(k, x), qp.lower[k], qp.upper[k], y[n + k]);
    }
    (stationarity, primal, complementarity)
}

#[test]
fn backends_agree_on_every_export_scenario_at_n16() {
    let config = Config::default();
    let mut modes = std::collections::BTreeSet::new();
    for scenario in Scenario::ALL {
        let name = scenario.name();
        let sequence = QpSequence::generate(scenario, &config, 16).expect("sequence");
        assert!(sequence.len() >= 100, "{name}: {} cycles", sequence.len());
        let picks = sequence.subsample(MAX_CLARABEL_SOLVES);

        // active set: every cycle warm, KKT checked at the picks
        let mut active_set = bench_active_set().expect("settings");
        let all: Vec<usize> = (0..sequence.len()).collect();
        let as_run = sequence
            .solve_with(&mut active_set, &all, 1)
            .expect("active-set run");
        assert!(as_run.failures.is_empty(), "{name}: {:?}", as_run.failures);
        let mut warm = bench_active_set().expect("settings");
        let mut worst_kkt = (0.0f64, 0.0f64, 0.0f64);
        for position in 0..sequence.len() {
            let qp = sequence.qp(position).expect("qp");
            if sequence.starts_structure(position) {
                warm.prepare(&qp).expect("prepare");
            }
            warm.solve(&qp).expect("solve");
            if picks.binary_search(&position).is_ok() {
                modes.insert(sequence.mode(position).unwrap_or("?"));
                let scale = 1.0 + qp.gradient.iter().fold(0.0f64, |a, g| a.max(g.abs()));
                let (s, p, c) = kkt(&qp, warm.solution(), warm.multipliers());
                let cycle = sequence.cycle_index(position).unwrap_or(position);
                assert!(
                    s <= 1e-8 * scale && p <= 1e-8 && c <= 1e-8,
                    "{name} cycle {cycle}: KKT residuals stationarity {s:e}, primal {p:e}, complementarity {c:e}"
                );
                worst_kkt = (worst_kkt.0.max(s), worst_kkt.1.max(p), worst_kkt.2.max(c));
                // the warm run of the helper is the same computation
                let (_, _, x) = &as_run.solutions[position];
                assert_eq!(x.as_slice(), warm.solution(), "{name} cycle {cycle}");
            }
        }

        // clarabel on the picks
        let mut clarabel = ClarabelSolver::new(ClarabelSettings {
            tolerance: CLARABEL_TOLERANCE,
            polish: true,
            ..ClarabelSettings::default()
        })
        .expect("settings");
        let mut unpolished = Vec::new();
        for &position in &picks {
            let qp = sequence.qp(position).expect("qp");
            clarabel.prepare(&qp).expect("clarabel prepare");
            clarabel.solve(&qp).expect("clarabel solve");
            if !clarabel.polished() {
                unpolished.push(sequence.cycle_index(position).unwrap_or(position));
            }
        }
        assert!(
            unpolished.is_empty(),
            "{name}: not polished at cycles {unpolished:?}"
        );
        let cl_run = sequence
            .solve_with(&mut clarabel, &picks, 1)
            .expect("clarabel run");
        assert!(cl_run.failures.is_empty(), "{name}: {:?}", cl_run.failures);
        let agreement = compare(&sequence, &as_run, &cl_run).expect("compare");
        assert_eq!(agreement.compared, picks.len(), "{name}");
        println!(
            "{name}: {} cycles, {} compared, max rel objective diff {:.1e} (cycle {}), max |dx| {:.1e} (cycle {}, x[{}]), KKT {:.1e} / {:.1e} / {:.1e}",
            sequence.len(),
            agreement.compared,
            agreement.max_rel_objective_diff,
            agreement.objective_cycle,
            agreement.max_solution_diff,
            agreement.solution_cycle,
            agreement.solution_variable,
            worst_kkt.0,
            worst_kkt.1,
            worst_kkt.2
        );
        assert!(
            agreement.max_rel_objective_diff <= 1e-7,
            "{name}: relative objective difference {:e} at cycle {}",
            agreement.max_rel_objective_diff,
            agreement.objective_cycle
        );
        assert!(
            agreement.max_solution_diff <= SOLUTION_TOLERANCE,
            "{name}: solution difference {:e} at cycle {} (x[{}])",
            agreement.max_solution_diff,
            agreement.solution_cycle,
            agreement.solution_variable
        );
        // the solution difference is explained by clarabel's objective excess
        for (position, f_cl, x_cl) in &cl_run.solutions {
            let (_, f_as, x_as) = &as_run.solutions[*position];
            let qp = sequence.qp(*position).expect("qp");
            let dx: Vec<f64> = x_cl.iter().zip(x_as).map(|(a, b)| a - b).collect();
            let mut dhd = 0.0;
            for i in 0..dx.len() {
                for j in 0..dx.len() {
                    dhd += dx[i] * qp.hessian[(i, j)] * dx[j];
                }
            }
            let excess = f_cl - f_as;
            assert!(
                0.5 * dhd <= excess.max(0.0) + 1e-12 * f_cl.abs().max(1.0),
                "{name} position {position}: 1/2 dx'H dx = {:e} exceeds the objective excess {excess:e}",
                0.5 * dhd
            );
        }
    }
    assert!(
        modes.contains("balanced") && modes.contains("tilt_recovery") && modes.contains("landing"),
        "{modes:?}"
    );
}
