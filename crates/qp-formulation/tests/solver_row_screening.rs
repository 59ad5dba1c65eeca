//! Row screening (`ActiveSetSettings::screen_rows`) skips row products that
//! cannot show a violation; it must not change what the solver does. Checked
//! against the same solver with the screening off, solve by solve: the same
//! iteration counts and bit-identical solutions, over the formulation's QP
//! sequences (warm, with `update_constraints` when the rows turn) and over
//! warm sequences of random QPs whose data drift from solve to solve.

use omnimpc_qp_formulation::{ActiveSetSettings, DenseQp};
use omnimpc_supervisor::scenario::Scenario;
use proptest::prelude::*;

mod common;
use common::{Rng, compare_solvers, random_spd, scenario_sequence};

#[test]
fn screening_changes_nothing_on_the_formulation_scenarios() {
    for scenario in [
        Scenario::Ramp,
        Scenario::Slope,
        Scenario::Infeasible,
        Scenario::Tilt,
    ] {
        let qps = scenario_sequence(scenario, 16);
        for eliminate_slacks in [true, false] {
            let what = format!(
                "{} N = 16, eliminate_slacks {eliminate_slacks}",
                scenario.name()
            );
            let settings = |screen_rows| ActiveSetSettings {
                screen_rows,
                eliminate_slacks,
                ..ActiveSetSettings::default()
            };
            let solves = compare_solvers(&qps, &settings(true), &settings(false), &what);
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
        let off = ActiveSetSettings { screen_rows: false, ..ActiveSetSettings::default() };
        compare_solvers(&qps, &ActiveSetSettings::default(), &off, &format!("n {n} m {m} seed {seed}"));
    }
}
