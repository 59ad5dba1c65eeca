//! One balanced-mode MPC cycle (`MpcProblem::update` + solve) at N = 16 and
//! N = 20 with each backend. Each iteration takes the next state of a
//! recorded closed-loop ramp (accelerate to 0.5 m/s, then stop; 500 cycles of
//! 10 ms), so the active-set solver is warm-started from the previous cycle as
//! in the controller.
//!
//! At N = 16 also with the traction rows (`limits.traction_mu = 0.8`, on
//! the first 4 samples and on all 16).
//!
//! Run: `cargo bench -p omnimpc-qp-formulation --bench cycle -- --measurement-time 3 --warm-up-time 1`

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{
    ActiveSetSolver, ClarabelSolver, MpcProblem, MpcState, ProblemKind, QpSolver, Reference,
};
use omnimpc_supervisor::SendSolver;
use omnimpc_supervisor::scenario::{Scenario, run_scenario};

fn states(model: &RobotModel, config: &MpcSettings) -> Vec<(MpcState, Reference)> {
    let mut out = Vec::new();
    let mut make = || Box::new(ActiveSetSolver::default()) as SendSolver;
    if let Err(e) = run_scenario(Scenario::Ramp, model, config, &mut make, &mut |c| {
        out.push((c.state.clone(), *c.reference));
    }) {
        panic!("ramp scenario failed: {e}");
    }
    out
}

fn cycle(c: &mut Criterion) {
    let model = match RobotModel::pepper() {
        Ok(m) => m,
        Err(e) => panic!("model: {e}"),
    };
    let mut group = c.benchmark_group("balanced_cycle");
    // (N, limits.traction_mu, limits.traction_samples): the traction rows
    // (inactive on this flat ramp) at their default and at every sample
    for (steps, traction_mu, traction_samples) in
        [(16usize, 0.0, 4), (16, 0.8, 4), (16, 0.8, 16), (20, 0.0, 4)]
    {
        let mut config = MpcSettings::default();
        config.horizon.steps = steps;
        config.limits.traction_mu = traction_mu;
        config.limits.traction_samples = traction_samples;
        let sequence = states(&model, &config);
        let solvers: [(&str, Box<dyn QpSolver>); 2] = [
            ("active-set", Box::new(ActiveSetSolver::default())),
            (
                "clarabel",
                match ClarabelSolver::new(Default::default()) {
                    Ok(s) => Box::new(s),
                    Err(e) => panic!("clarabel: {e}"),
                },
            ),
        ];
        for (name, mut solver) in solvers {
            let mut problem =
                match MpcProblem::new(&model, &config, ProblemKind::Balanced, model.flat_gravity())
                {
                    Ok(p) => p,
                    Err(e) => panic!("problem: {e}"),
                };
            let (s0, r0) = &sequence[0];
            if let Err(e) = problem
                .update(s0, r0)
                .map(|_| ())
                .and_then(|_| solver.prepare(problem.qp()).map_err(Into::into))
            {
                panic!("prepare: {e}");
            }
            let mut k = 0usize;
            group.bench_function(
                BenchmarkId::new(
                    name,
                    format!("N={steps} n={} m={}", problem.qp().n(), problem.qp().m()),
                ),
                |b| {
                    b.iter(|| {
                        let (state, reference) = &sequence[k % sequence.len()];
                        k += 1;
                        if let Err(e) = problem.update(state, reference) {
                            panic!("update: {e}");
                        }
                        match solver.solve(problem.qp()) {
                            Ok(info) => black_box(info.objective),
                            Err(e) => panic!("solve: {e}"),
                        }
                    })
                },
            );
        }
    }
    group.finish();
}

criterion_group!(benches, cycle);
criterion_main!(benches);
