//! Setup shared by the formulation tests (each test crate uses a part of it).

#![allow(dead_code)]

use faer::Mat;
use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::scenario::{Scenario, run_scenario};
use omnimpc_qp_formulation::{
    ActiveSetSettings, ActiveSetSolver, DenseQp, MpcProblem, Plan, ProblemKind, QpSolver,
};

/// The balanced problem of the built-in Pepper on flat ground with the default
/// configuration: the model, the problem, a fresh active-set solver and an
/// empty plan.
pub fn balanced() -> (RobotModel, MpcProblem, ActiveSetSolver, Plan) {
    balanced_with(&MpcSettings::default())
}

/// [`balanced`] with `config`.
pub fn balanced_with(config: &MpcSettings) -> (RobotModel, MpcProblem, ActiveSetSolver, Plan) {
    let model = RobotModel::pepper().unwrap();
    let problem =
        MpcProblem::new(&model, config, ProblemKind::Balanced, model.flat_gravity()).unwrap();
    let plan = problem.new_plan();
    (model, problem, ActiveSetSolver::default(), plan)
}

/// splitmix64: a small deterministic generator for the instance data.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [-1, 1).
    pub fn sym(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn below(&mut self, k: usize) -> usize {
        (self.next() % k as u64) as usize
    }
}

/// A random symmetric positive definite `n x n` matrix `A'A + shift I`
/// (`A` uniform in [-1, 1), drawn column after column from `rng`).
pub fn random_spd(rng: &mut Rng, n: usize, shift: f64) -> Mat<f64> {
    let a = Mat::from_fn(n, n, |_, _| rng.sym());
    Mat::from_fn(n, n, |i, j| {
        let v: f64 = (0..n).map(|k| a[(k, i)] * a[(k, j)]).sum();
        v + if i == j { shift } else { 0.0 }
    })
}

/// The QP of every cycle of `scenario` at horizon `steps`, with its mode.
pub fn scenario_sequence(scenario: Scenario, steps: usize) -> Vec<(&'static str, DenseQp)> {
    let mut config = MpcSettings::default();
    config.horizon.steps = steps;
    let model = RobotModel::pepper().unwrap();
    let mut make = || -> Box<dyn QpSolver> { Box::new(ActiveSetSolver::default()) };
    let mut qps = Vec::new();
    run_scenario(scenario, &model, &config, &mut make, &mut |c| {
        qps.push((c.kind.name(), c.qp.clone()))
    })
    .unwrap();
    qps
}

/// Solve `qps` warm with a solver of settings `a` and one of settings `b`
/// (one pair per mode), calling `update_constraints` when a mode's rows
/// change; every solve must give the same iteration count and a
/// bit-identical solution (or the same error). Returns the number of solves
/// compared.
pub fn compare_solvers(
    qps: &[(&'static str, DenseQp)],
    a: &ActiveSetSettings,
    b: &ActiveSetSettings,
    what: &str,
) -> usize {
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
                let mut on = ActiveSetSolver::new(a.clone()).unwrap();
                let mut off = ActiveSetSolver::new(b.clone()).unwrap();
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
