//! Exported QPs (JSON records) read back and solved independently give the
//! same objective, and the exported solution is feasible for the exported rows.

use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{ActiveSetSolver, ClarabelSolver, QpRecord, QpSolver};
use omnimpc_supervisor::SendSolver;
use omnimpc_supervisor::scenario::{Scenario, run_scenario};

#[test]
fn exported_records_solve_to_the_same_objective_with_the_other_solver() {
    let model = RobotModel::pepper().unwrap();
    let config = MpcSettings::default();
    let mut records = Vec::new();
    for scenario in Scenario::ALL {
        let mut make = || Box::new(ActiveSetSolver::default()) as SendSolver;
        run_scenario(scenario, &model, &config, &mut make, &mut |c| {
            if c.index % 40 == 0 {
                let text = QpRecord::to_json_string(c.qp, c.solution, c.kind.name()).unwrap();
                records.push((scenario.name(), c.index, text));
            }
        })
        .unwrap();
    }
    assert!(records.len() >= 30);
    let mut modes = std::collections::BTreeSet::new();
    let mut clarabel = ClarabelSolver::new(Default::default()).unwrap();
    for (scenario, index, text) in &records {
        let record = QpRecord::from_json_str(text).unwrap();
        modes.insert(record.mode.clone());
        let qp = &record.qp;
        // the exported solution satisfies the exported rows (bounds included)
        for i in 0..qp.m() {
            let cx: f64 = (0..qp.n())
                .map(|j| qp.constraints[(i, j)] * record.x[j])
                .sum();
            assert!(
                cx >= qp.lower[i] - 1e-7 && cx <= qp.upper[i] + 1e-7,
                "{scenario} cycle {index} row {i}: {cx} not in [{}, {}]",
                qp.lower[i],
                qp.upper[i]
            );
        }
        assert_eq!(record.objective, qp.objective(&record.x));
        clarabel.prepare(qp).unwrap();
        let info = clarabel.solve(qp).unwrap();
        let (a, b) = (record.objective, info.objective);
        assert!(
            (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0),
            "{scenario} cycle {index}: active set {a} vs clarabel {b}"
        );
    }
    assert!(
        modes.contains("balanced") && modes.contains("tilt_recovery") && modes.contains("landing"),
        "{modes:?}"
    );
}
