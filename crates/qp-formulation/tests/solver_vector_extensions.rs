//! `ActiveSetSettings::vector_extensions` lets the dense kernels run as AVX2
//! code when the CPU has it. The two builds of a kernel compute the same IEEE
//! operations in the same order, so the solver must do exactly the same with
//! the setting on and off: the same iteration counts and bit-identical
//! solutions, solve by solve, over the formulation's QP sequences (warm,
//! with `update_constraints` when the rows turn). On a CPU without AVX2 both
//! solvers run the baseline code and the test compares it with itself.

use omnimpc_qp_formulation::{ActiveSetSettings, ActiveSetSolver, QpSolver};
use omnimpc_supervisor::scenario::Scenario;

mod common;
use common::{compare_solvers, scenario_sequence};

#[test]
fn vector_extensions_change_nothing_on_the_formulation_scenarios() {
    let off = ActiveSetSettings {
        vector_extensions: false,
        ..ActiveSetSettings::default()
    };
    // which builds are compared (on a CPU without AVX2: the baseline twice)
    let (_, qp) = &scenario_sequence(Scenario::Ramp, 16)[0];
    let mut probe = ActiveSetSolver::new(off.clone()).unwrap();
    probe.prepare(qp).unwrap();
    assert!(
        !probe.uses_avx2(),
        "vector_extensions = false must force the baseline"
    );
    let mut probe = ActiveSetSolver::default();
    probe.prepare(qp).unwrap();
    eprintln!("comparing the AVX2 build: {}", probe.uses_avx2());
    for scenario in [
        Scenario::Ramp,
        Scenario::Slope,
        Scenario::Infeasible,
        Scenario::Tilt,
    ] {
        for steps in [16, 20] {
            let qps = scenario_sequence(scenario, steps);
            let what = format!("{} N = {steps}", scenario.name());
            let solves = compare_solvers(&qps, &ActiveSetSettings::default(), &off, &what);
            assert!(solves > 100, "{what}: only {solves} cycles");
        }
    }
}
