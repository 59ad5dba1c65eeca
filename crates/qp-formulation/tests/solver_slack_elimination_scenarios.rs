//! Slack elimination (`ActiveSetSettings::eliminate_slacks`) on the
//! formulation's scenarios: the same solutions as the elimination-off solver.

use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{DenseQp, QpSolver};
use omnimpc_supervisor::SendSolver;
use omnimpc_supervisor::scenario::{Scenario, run_scenario};

mod common;
use common::max_abs_diff;
use common::slack_solver as solver;

/// The formulation's balanced scenarios at N = 16: the hard path answers
/// every cycle (no slack is ever positive there), with the solutions of the
/// elimination-off solver to 1e-8; the tilt scenario's landing phase too.
#[test]
fn formulation_scenarios_match_with_and_without_elimination() {
    let model = RobotModel::pepper().unwrap();
    let config = MpcSettings::default();
    for scenario in [Scenario::Ramp, Scenario::Infeasible, Scenario::Slope] {
        let mut sequence: Vec<DenseQp> = Vec::new();
        let mut make = || Box::new(solver(false)) as SendSolver;
        run_scenario(scenario, &model, &config, &mut make, &mut |c| {
            sequence.push(c.qp.clone())
        })
        .unwrap();
        let mut with = solver(true);
        let mut without = solver(false);
        with.prepare(&sequence[0]).unwrap();
        without.prepare(&sequence[0]).unwrap();
        let mut worst = 0.0f64;
        for qp in &sequence {
            with.solve(qp).unwrap();
            without.solve(qp).unwrap();
            worst = worst.max(max_abs_diff(with.solution(), without.solution()));
        }
        assert!(
            worst <= 1e-8,
            "{}: solutions differ by {worst:e}",
            scenario.name()
        );
        let report = with.slack_elimination().unwrap();
        // 4 N jerks kept, 4 + N slacks removed; the wheel, body and polygon
        // pairs merged
        assert_eq!(report.slacks, 16 + 4, "{}", scenario.name());
        assert!(report.hard_rows < sequence[0].m(), "{report:?}");
        assert_eq!(report.hard_solves as usize, sequence.len(), "{report:?}");
    }
}
