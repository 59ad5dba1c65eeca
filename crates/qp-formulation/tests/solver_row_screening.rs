//! Row screening (`ActiveSetSettings::screen_rows`) skips row products that
//! cannot show a violation; it must not change what the solver does. Checked
//! against the same solver with the screening off, solve by solve: the same
//! iteration counts and bit-identical solutions, over the formulation's QP
//! sequences (warm, with `update_constraints` when the rows turn) and over
//! warm sequences of random QPs whose data drift from solve to solve.

use omnimpc_model::{ControllerConfig, RobotModel};
use omnimpc_qp_formulation::scenario::{Scenario, run_scenario};
use omnimpc_qp_formulation::{ActiveSetSettings, ActiveSetSolver, DenseQp, QpSolver};
use proptest::prelude::*;

mod common;
use common::{Rng, random_spd};

fn solver(screen_rows: bool, eliminate_slacks: bool) -> ActiveSetSolver {
    ActiveSetSolver::new(ActiveSetSettings {
        screen_rows,
        eliminate_slacks,
        ..ActiveSetSettings::default()
    })
    .unwrap()
}

/// The QP of every cycle of `scenario` at horizon `steps`, with its mode.
fn sequence(scenario: Scenario, steps: usize) -> Vec<(&'static str, DenseQp)> {
    let mut config = ControllerConfig::default();
    config.horizon.steps = steps;
    let model = RobotModel::from_config(&config).unwrap();
    let mut make = || -> Box<dyn QpSolver> { Box::new(ActiveSetSolver::default()) };
    let mut qps = Vec::new();
    run_scenario(scenario, &model, &config, &mut make, &mut |c| {
        qps.push((c.kind.name(), c.qp.clone()))
    })
    .unwrap();
    qps
}

/// Solve `qps` warm with both solvers (one pair per mode), calling
/// `update_constraints` when a mode's rows change; compare every solve.
/// Returns the number of solves compared.
fn compare(qps: &[(&'static str, DenseQp)], eliminate_slacks: bool, what: &str) -> usize {
    let mut pairs: Vec<(&str, ActiveSetSolver, ActiveSetSolver, DenseQp)> = Vec::new();
    for (cycle, (mode, qp)) in qps.iter().enumerate() {
        let slot = match pairs.iter().position(|p| p.0 == *mode) {
            Some(i) => {
                let p = &mut pairs[i];
                if p.3.constraints != qp.constraints {
                    p.1.update_constraints(qp).unwrap();
                    p.2.update_constraints(qp).unwrap();
                    p.3 = qp.clone();
                }
                i
            }
            None => {
                let mut on = solver(true, eliminate_slacks);
                let mut off = solver(false, eliminate_slacks);
                on.prepare(qp).unwrap();
                off.prepare(qp).unwrap();
                pairs.push((mode, on, off, qp.clone()));
                pairs.len() - 1
            }
        };
        let (_, on, off, _) = &mut pairs[slot];
        let a = on.solve(qp);
        let b = off.solve(qp);
        match (a, b) {
            (Ok(a), Ok(b)) => {
                assert_eq!(
                    a.iterations, b.iterations,
                    "{what} cycle {cycle} ({mode}): iterations"
                );
                for (j, (x, y)) in on.solution().iter().zip(off.solution()).enumerate() {
                    assert_eq!(
                        x.to_bits(),
                        y.to_bits(),
                        "{what} cycle {cycle} ({mode}): x[{j}] = {x} vs {y}"
                    );
                }
            }
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{what} cycle {cycle}"),
            (a, b) => panic!("{what} cycle {cycle} ({mode}): {a:?} vs {b:?}"),
        }
    }
    qps.len()
}

#[test]
fn screening_changes_nothing_on_the_formulation_scenarios() {
    for scenario in [
        Scenario::Ramp,
        Scenario::Slope,
        Scenario::Infeasible,
        Scenario::Tilt,
    ] {
        let qps = sequence(scenario, 16);
        for eliminate_slacks in [true, false] {
            let what = format!(
                "{} N = 16, eliminate_slacks {eliminate_slacks}",
                scenario.name()
            );
            let solves = compare(&qps, eliminate_slacks, &what);
            assert!(solves > 100, "{what}: only {solves} cycles");
        }
    }
}

/// A strictly convex QP with `m` random rows (some sparse, as the
/// formulation's) and a box, and its data drifted by `t` (a smooth change
/// of `g`, `l`, `u`, as between MPC cycles).
fn drifting_qp(n: usize, m: usize, seed: u64) -> (DenseQp, Vec<f64>, Vec<f64>) {
    let mut rng = Rng(seed);
    let mut qp = DenseQp::zeros(n, m);
    qp.hessian = random_spd(&mut rng, n, 0.05);
    for i in 0..n {
        qp.gradient[i] = 4.0 * rng.sym();
        qp.bounds_lower[i] = -1.5;
        qp.bounds_upper[i] = 1.5;
    }
    for r in 0..m {
        // rows of "sample" k touch the first k + 1 variables
        let k = r % n;
        for j in 0..=k {
            qp.constraints[(r, j)] = rng.sym();
        }
        let half = 0.05 + rng.unit();
        let centre = 0.3 * rng.sym();
        qp.lower[r] = centre - half;
        qp.upper[r] = if r % 3 == 0 {
            f64::INFINITY
        } else {
            centre + half
        };
    }
    let dg: Vec<f64> = (0..n).map(|_| rng.sym()).collect();
    let dl: Vec<f64> = (0..m).map(|_| 0.2 * rng.sym()).collect();
    (qp, dg, dl)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]

    /// 30 warm solves of a drifting random QP: the same iterations and the
    /// same solution bit for bit with the screening on and off.
    #[test]
    fn screening_changes_nothing_on_drifting_random_qps(
        n in 3usize..24,
        rows_per_variable in 1usize..5,
        seed in any::<u64>(),
        speed in 0.01f64..0.5,
    ) {
        let m = n * rows_per_variable;
        let (base, dg, dl) = drifting_qp(n, m, seed);
        let mut qps = Vec::new();
        for step in 0..30 {
            let t = speed * (step as f64 * 0.7).sin();
            let mut qp = base.clone();
            for (g, d) in qp.gradient.iter_mut().zip(&dg) {
                *g += 3.0 * t * d;
            }
            for ((l, u), d) in qp.lower.iter_mut().zip(qp.upper.iter_mut()).zip(&dl) {
                *l += t * d;
                *u += t * d;
            }
            qps.push(("random", qp));
        }
        compare(&qps, true, &format!("n {n} m {m} seed {seed}"));
    }
}
