//! A yaw replan turns the rows of `C` in place: the updated problem equals
//! a fresh build for the same state, `constraint_pattern_changed` says
//! exactly whether an entry turned zero or nonzero, and a solver taking
//! the new values by `update_constraint_values` answers bit for bit as one
//! taking them by `update_constraints` (and as a fresh prepare, to
//! rounding), and one computing them from the bases by
//! `update_turned_rows` to rounding; a solver given the widest pattern's
//! table (`tabulate_turned_pattern`) and taking the rows as the controller
//! does (`load_turned_rows` on a new pattern) answers bit for bit as one
//! without the table.

use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{
    ActiveSetSolver, MpcProblem, MpcState, ProblemKind, QpSolver, Reference,
};

fn zero_pattern(problem: &MpcProblem) -> Vec<bool> {
    let c = &problem.qp().constraints;
    (0..c.ncols())
        .flat_map(|j| {
            c.col_as_slice(j)
                .iter()
                .map(|v| *v == 0.0)
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn yaw_replans_update_the_rows_in_place() {
    let model = RobotModel::pepper().expect("model");
    let config = MpcSettings::default();
    let gravity = model.flat_gravity();
    let mut problem =
        MpcProblem::new(&model, &config, ProblemKind::Balanced, gravity).expect("problem");
    let (mut values, mut full) = (ActiveSetSolver::default(), ActiveSetSolver::default());
    let mut turned = ActiveSetSolver::default();
    // the controller's way, with and without the widest pattern's table
    let (mut tabulated, mut loaded) = (ActiveSetSolver::default(), ActiveSetSolver::default());
    let mut by_bases = 0;
    let mut plan = problem.new_plan();
    let mut state = MpcState::at_rest(&model, model.base_mass_position_m(), 0.0);
    let mut previous = zero_pattern(&problem);
    let (mut in_place, mut new_pattern) = (0, 0);
    for k in 0..140 {
        // straight, a left turn, straight again, a right turn
        let yaw_rate_rad_s = match k {
            30..60 => 0.8,
            90..120 => -0.6,
            _ => 0.0,
        };
        let reference = Reference {
            velocity_m_s: [0.3, 0.05],
            yaw_rate_rad_s,
            position_m: None,
        };
        problem.update(&state, &reference).expect("update");
        if k == 0 {
            values.prepare(problem.qp()).expect("prepare");
            full.prepare(problem.qp()).expect("prepare");
            turned.prepare(problem.qp()).expect("prepare");
            tabulated.prepare(problem.qp()).expect("prepare");
            loaded.prepare(problem.qp()).expect("prepare");
            tabulated.tabulate_turned_pattern(problem.row_bases().expect("the bases"));
        } else if problem.constraints_changed() {
            // the rows equal those of a problem built for this state
            let mut fresh =
                MpcProblem::new(&model, &config, ProblemKind::Balanced, gravity).expect("fresh");
            fresh.update(&state, &reference).expect("fresh update");
            assert_eq!(
                fresh.planned_yaw_change_rad(),
                problem.planned_yaw_change_rad()
            );
            // to rounding: the turn forms each entry as `cos A + sin B` from
            // bases, the build as the rotated direction times the response
            // (a few ulps of the row's largest entry)
            let (a, b) = (&problem.qp().constraints, &fresh.qp().constraints);
            for r in 0..a.nrows() {
                let scale = (0..b.ncols()).fold(0.0f64, |s, j| s.max(b[(r, j)].abs()));
                for j in 0..a.ncols() {
                    let (x, y) = (a[(r, j)], b[(r, j)]);
                    assert!(
                        (x - y).abs() <= 1e-14 * scale,
                        "cycle {k}, row {r}, column {j}: {x} vs {y}"
                    );
                }
            }
            assert_eq!(problem.qp().upper, fresh.qp().upper, "cycle {k}");
            let pattern = zero_pattern(&problem);
            assert_eq!(
                problem.constraint_pattern_changed(),
                pattern != previous,
                "cycle {k}"
            );
            previous = pattern;
            let turn = problem.row_turn().expect("a replan turns the rows");
            for s in [&mut tabulated, &mut loaded] {
                if problem.constraint_pattern_changed() {
                    s.load_turned_rows(problem.qp(), turn).expect("load");
                } else {
                    s.update_turned_rows(problem.qp(), turn).expect("turn");
                }
            }
            if problem.constraint_pattern_changed() {
                new_pattern += 1;
                values.update_constraints(problem.qp()).expect("rows");
                turned.update_constraints(problem.qp()).expect("rows");
            } else {
                let turn = problem.row_turn().expect("a replan turns the rows");
                turned
                    .update_turned_rows(problem.qp(), turn)
                    .expect("turned rows");
                by_bases += 1;
                in_place += 1;
                values
                    .update_constraint_values(problem.qp())
                    .expect("values");
            }
            full.update_constraints(problem.qp()).expect("rows");
        }
        let (x, y) = (
            tabulated.solve(problem.qp()).expect("solve"),
            loaded.solve(problem.qp()).expect("solve"),
        );
        assert_eq!(x.objective.to_bits(), y.objective.to_bits(), "cycle {k}");
        assert_eq!(tabulated.solution(), loaded.solution(), "cycle {k}");
        let a = values.solve(problem.qp()).expect("solve");
        let b = full.solve(problem.qp()).expect("solve");
        assert_eq!(a.objective.to_bits(), b.objective.to_bits(), "cycle {k}");
        assert_eq!(values.solution(), full.solution(), "cycle {k}");
        // the rows from the bases: the same entries, the row norms (which
        // only rank violated rows) to rounding: the same answer to rounding
        let t = turned.solve(problem.qp()).expect("solve");
        assert!(
            (t.objective - a.objective).abs() <= 1e-9 * a.objective.abs().max(1.0),
            "cycle {k}: {} vs {}",
            t.objective,
            a.objective
        );
        for (x, y) in turned.solution().iter().zip(values.solution()) {
            assert!(
                (x - y).abs() <= 1e-9 * y.abs().max(1.0),
                "cycle {k}: {x} vs {y}"
            );
        }
        let mut fresh = ActiveSetSolver::default();
        fresh.prepare(problem.qp()).expect("fresh prepare");
        let c = fresh.solve(problem.qp()).expect("fresh solve");
        assert!(
            (a.objective - c.objective).abs() <= 1e-8 * c.objective.abs().max(1.0),
            "cycle {k}: {} vs {}",
            a.objective,
            c.objective
        );
        problem
            .decode(values.solution(), &state, &mut plan)
            .expect("decode");
        state = plan.next_state.clone();
    }
    // the turns replan in place; leaving yaw 0 (rows along an axis turn
    // off it) changes the pattern
    assert!(in_place >= 10, "{in_place} in-place replans");
    assert!(new_pattern >= 1, "{new_pattern} pattern changes");
    assert!(by_bases >= 10, "{by_bases} replans from the bases");
}
